// The few STM32F446RE registers the board support touches, written out by hand instead
// of including ST's CMSIS device header. Section numbers are RM0390 Rev 6 (STM32F446xx
// reference manual) unless marked PM0214 (STM32F4 Cortex-M4 programming manual).
#pragma once

#include <cstdint>

namespace bodyschema::hal::stm32f4 {

/// A memory-mapped 32-bit register.
[[nodiscard]] inline volatile std::uint32_t& mmio32(std::uintptr_t address) {
  return *reinterpret_cast<volatile std::uint32_t*>(address);
}

/// Reads a register and discards the value: after enabling a peripheral clock in RCC
/// the clock needs a bus cycle before the peripheral may be accessed (STM32F446xC/E errata
/// sheet, "Delay after an RCC peripheral clock enabling"); the read provides it.
inline void read_back(std::uintptr_t address) {
  [[maybe_unused]] const std::uint32_t value = mmio32(address);
}

/// Memory map (RM0390 2.2.2, Table 1).
inline constexpr std::uintptr_t kFlashBase = 0x0800'0000;  ///< 512 KB main flash
inline constexpr std::uintptr_t kSramBase = 0x2000'0000;   ///< 112 KB SRAM1 + 16 KB SRAM2

/// Flash interface: FLASH_ACR (RM0390 3.8.1), wait states per HCLK in 3.4.1 Table 5.
namespace flash {
inline constexpr std::uintptr_t kAcr = 0x4002'3C00;
inline constexpr std::uint32_t kAcrLatencyMask = 0xFU << 0;
inline constexpr std::uint32_t kAcrPrefetchEnable = 1U << 8;
inline constexpr std::uint32_t kAcrInstructionCacheEnable = 1U << 9;
inline constexpr std::uint32_t kAcrDataCacheEnable = 1U << 10;
}  // namespace flash

/// Power controller: PWR_CR (RM0390 5.4.1), PWR_CSR (5.4.2).
namespace pwr {
inline constexpr std::uintptr_t kCr = 0x4000'7000;
inline constexpr std::uintptr_t kCsr = 0x4000'7004;
inline constexpr std::uint32_t kCrVosMask = 3U << 14;
inline constexpr std::uint32_t kCrVosScale1 = 3U << 14;              ///< needed above 168 MHz
inline constexpr std::uint32_t kCrOverDriveEnable = 1U << 16;        ///< ODEN
inline constexpr std::uint32_t kCrOverDriveSwitchEnable = 1U << 17;  ///< ODSWEN
inline constexpr std::uint32_t kCsrOverDriveReady = 1U << 16;        ///< ODRDY
inline constexpr std::uint32_t kCsrOverDriveSwitchReady = 1U << 17;  ///< ODSWRDY
}  // namespace pwr

/// Reset and clock control (RM0390 6.3).
namespace rcc {
inline constexpr std::uintptr_t kBase = 0x4002'3800;
inline constexpr std::uintptr_t kCr = kBase + 0x00;       ///< 6.3.1
inline constexpr std::uintptr_t kPllCfgr = kBase + 0x04;  ///< 6.3.2
inline constexpr std::uintptr_t kCfgr = kBase + 0x08;     ///< 6.3.3
inline constexpr std::uintptr_t kAhb1Enr = kBase + 0x30;  ///< 6.3.10
inline constexpr std::uintptr_t kApb1Enr = kBase + 0x40;  ///< 6.3.13

inline constexpr std::uint32_t kCrHsiOn = 1U << 0;
inline constexpr std::uint32_t kCrHsiReady = 1U << 1;
inline constexpr std::uint32_t kCrPllOn = 1U << 24;
inline constexpr std::uint32_t kCrPllReady = 1U << 25;

// PLLCFGR fields: M [5:0], N [14:6], P [17:16] (0 = /2), source [22] (0 = HSI),
// Q [27:24], R [30:28].
[[nodiscard]] constexpr std::uint32_t pllcfgr(std::uint32_t m, std::uint32_t n, std::uint32_t p,
                                              std::uint32_t q, std::uint32_t r) {
  return (m << 0) | (n << 6) | (((p / 2U) - 1U) << 16) | (0U << 22) | (q << 24) | (r << 28);
}

inline constexpr std::uint32_t kCfgrSwMask = 3U << 0;
inline constexpr std::uint32_t kCfgrSwPllP = 2U << 0;
inline constexpr std::uint32_t kCfgrSwsMask = 3U << 2;
inline constexpr std::uint32_t kCfgrSwsPllP = 2U << 2;
inline constexpr std::uint32_t kCfgrHpreMask = 0xFU << 4;  ///< AHB prescaler; 0 = /1
inline constexpr std::uint32_t kCfgrPpre1Mask = 7U << 10;  ///< APB1 prescaler
inline constexpr std::uint32_t kCfgrPpre1Div4 = 5U << 10;
inline constexpr std::uint32_t kCfgrPpre2Mask = 7U << 13;  ///< APB2 prescaler
inline constexpr std::uint32_t kCfgrPpre2Div2 = 4U << 13;

inline constexpr std::uint32_t kAhb1EnrGpioA = 1U << 0;
inline constexpr std::uint32_t kApb1EnrPwr = 1U << 28;
}  // namespace rcc

/// General-purpose I/O (RM0390 7.4); ports are 0x400 apart starting at GPIOA.
namespace gpio {
inline constexpr std::uintptr_t kPortA = 0x4002'0000;
inline constexpr std::uintptr_t kModer = 0x00;   ///< 7.4.1, 2 bits per pin, 01 = output
inline constexpr std::uintptr_t kOtyper = 0x04;  ///< 7.4.2, 0 = push-pull
inline constexpr std::uintptr_t kOdr = 0x14;     ///< 7.4.6
inline constexpr std::uintptr_t kBsrr = 0x18;    ///< 7.4.7, set [15:0], reset [31:16]
}  // namespace gpio

/// Cortex-M4 core peripherals (PM0214 4.4 SCB, 4.5 SysTick, 4.6 FPU).
namespace core {
inline constexpr std::uintptr_t kVtor = 0xE000'ED08;   ///< PM0214 4.4.4
inline constexpr std::uintptr_t kCpacr = 0xE000'ED88;  ///< PM0214 4.6.1
inline constexpr std::uintptr_t kSysTickCsr = 0xE000'E010;
inline constexpr std::uintptr_t kSysTickRvr = 0xE000'E014;
inline constexpr std::uintptr_t kSysTickCvr = 0xE000'E018;
inline constexpr std::uint32_t kSysTickEnable = 1U << 0;
inline constexpr std::uint32_t kSysTickInterrupt = 1U << 1;
inline constexpr std::uint32_t kSysTickProcessorClock = 1U << 2;  ///< else HCLK / 8
}  // namespace core

}  // namespace bodyschema::hal::stm32f4
