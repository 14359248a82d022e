// The QEMU mps2-an386 board: what the start-up code and drivers agree on.
//
// Cortex-M4 with FPv4-SP at 25 MHz (QEMU's SYSCLK for every MPS2 image), 4 MB of code
// memory at 0x00000000 and 4 MB of RAM at 0x20000000 (see mps2_an386.ld). Output goes
// through Arm semihosting (hal/semihost/semihosting.hpp), so the image only runs under
// QEMU with -semihosting-config enable=on,target=native (tools/arm/qemu-run.sh), or
// under a debugger that implements semihosting.
//
// Start-up (src/startup.cpp), in order: enable the FPU (CPACR, before any floating-point
// instruction), paint the stack (stack_usage.hpp), copy .data, zero .bss, run static
// constructors, call main(), report main's return value to the host as the exit status.
// Static destructors never run. A fault, abort(), a failed assert() or a pure virtual
// call prints what happened and exits with kExitCodeFault.
#pragma once

#include <cstdint>

namespace bodyschema::hal::mps2_an386 {

/// Processor clock; SysTick counts it when CLKSOURCE = 1 (QEMU hw/arm/mps2.c SYSCLK_FRQ).
inline constexpr std::uint32_t kCoreClockHz = 25'000'000;

/// Exit status of an image that faulted, aborted or failed an assertion. main() should
/// return small codes (the host keeps only the low 8 bits of any exit status).
inline constexpr int kExitCodeFault = 240;

/// A memory-mapped 32-bit register.
[[nodiscard]] inline volatile std::uint32_t& mmio32(std::uintptr_t address) {
  return *reinterpret_cast<volatile std::uint32_t*>(address);
}

/// Cortex-M4 system control space (ARMv7-M Architecture Reference Manual, B3.2).
namespace scb {
inline constexpr std::uintptr_t kIcsr = 0xE000'ED04;   ///< interrupt control and state
inline constexpr std::uintptr_t kCpacr = 0xE000'ED88;  ///< coprocessor access (B3.2.20)
inline constexpr std::uintptr_t kCfsr = 0xE000'ED28;   ///< configurable fault status
inline constexpr std::uintptr_t kHfsr = 0xE000'ED2C;   ///< HardFault status
inline constexpr std::uintptr_t kMmfar = 0xE000'ED34;  ///< MemManage fault address
inline constexpr std::uintptr_t kBfar = 0xE000'ED38;   ///< BusFault address
}  // namespace scb

}  // namespace bodyschema::hal::mps2_an386
