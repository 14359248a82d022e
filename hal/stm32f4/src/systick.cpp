#include "hal/stm32f4/systick.hpp"

#include <atomic>

#include "hal/stm32f4/registers.hpp"

namespace bodyschema::hal::stm32f4::systick {
namespace {
std::atomic<std::uint32_t> g_milliseconds{0};  // written by SysTick_Handler only
}  // namespace

void start_1khz(std::uint32_t hclk_hz) {
  mmio32(core::kSysTickCsr) = 0;
  mmio32(core::kSysTickRvr) = hclk_hz / 1000U - 1U;  // period = reload + 1 cycles
  mmio32(core::kSysTickCvr) = 0;
  mmio32(core::kSysTickCsr) =
      core::kSysTickProcessorClock | core::kSysTickInterrupt | core::kSysTickEnable;
}

std::uint32_t milliseconds() { return g_milliseconds.load(std::memory_order_relaxed); }

}  // namespace bodyschema::hal::stm32f4::systick

extern "C" void SysTick_Handler() {
  using bodyschema::hal::stm32f4::systick::g_milliseconds;
  g_milliseconds.fetch_add(1, std::memory_order_relaxed);
}
