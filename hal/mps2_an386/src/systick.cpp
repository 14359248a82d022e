#include "hal/mps2_an386/systick.hpp"

#include <atomic>

namespace bodyschema::hal::mps2_an386::systick {
namespace {

// SysTick registers (ARMv7-M Architecture Reference Manual, B3.3.2).
constexpr std::uintptr_t kCsr = 0xE000'E010;  // control and status
constexpr std::uintptr_t kRvr = 0xE000'E014;  // reload value
constexpr std::uintptr_t kCvr = 0xE000'E018;  // current value; any write clears it
constexpr std::uint32_t kCsrEnable = 1U << 0;
constexpr std::uint32_t kCsrTickInt = 1U << 1;
constexpr std::uint32_t kCsrClkSourceCpu = 1U << 2;
constexpr std::uint32_t kReload = 0x00FF'FFFF;  // full 24-bit range: period 2^24 ticks
constexpr unsigned kCounterBits = 24;

std::atomic<std::uint32_t> g_wraps{0};  // written by SysTick_Handler only

}  // namespace

void start() {
  mmio32(kCsr) = 0;
  mmio32(kRvr) = kReload;
  mmio32(kCvr) = 0;
  g_wraps.store(0, std::memory_order_relaxed);
  mmio32(kCsr) = kCsrClkSourceCpu | kCsrTickInt | kCsrEnable;
  // The cleared counter reads 0 until the first tick reloads it; wait for that tick
  // (40 ns) so that now_ticks() starts from 0 instead of from a full period.
  for (int i = 0; i < 1000 && mmio32(kCvr) == 0; ++i) {
  }
}

void stop() { mmio32(kCsr) = 0; }

std::uint64_t now_ticks() {
  for (;;) {
    const std::uint32_t wraps = g_wraps.load(std::memory_order_acquire);
    const std::uint32_t down = mmio32(kCvr);
    // A wrap between the two reads would pair an old wrap count with a new counter
    // value: read again until the wrap count did not change around the counter read.
    if (g_wraps.load(std::memory_order_acquire) == wraps) {
      return (std::uint64_t{wraps} << kCounterBits) + (kReload - down);
    }
  }
}

}  // namespace bodyschema::hal::mps2_an386::systick

extern "C" void SysTick_Handler() {
  using bodyschema::hal::mps2_an386::systick::g_wraps;
  g_wraps.fetch_add(1, std::memory_order_release);
}
