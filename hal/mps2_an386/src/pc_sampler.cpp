#include "hal/mps2_an386/pc_sampler.hpp"

#include "hal/mps2_an386/board.hpp"

namespace bodyschema::hal::mps2_an386::pc_sampler {
namespace {

// CMSDK APB timer (Arm DDI 0479, Cortex-M System Design Kit TRM, 4.5); TIMER0 of AN386.
constexpr std::uintptr_t kTimer0 = 0x4000'0000;
constexpr std::uintptr_t kCtrl = kTimer0 + 0x00;       // bit 0 enable, bit 3 interrupt enable
constexpr std::uintptr_t kValue = kTimer0 + 0x04;
constexpr std::uintptr_t kReload = kTimer0 + 0x08;
constexpr std::uintptr_t kIntClear = kTimer0 + 0x0C;   // write 1 to clear
constexpr std::uint32_t kCtrlEnable = 1U << 0;
constexpr std::uint32_t kCtrlInterruptEnable = 1U << 3;
constexpr unsigned kIrq = 8;                            // AN386: TIMER0 is IRQ 8
constexpr std::uintptr_t kNvicIser0 = 0xE000'E100;      // ARMv7-M ARM B3.4.4
constexpr std::uintptr_t kNvicIcer0 = 0xE000'E180;
constexpr std::uintptr_t kNvicIcpr0 = 0xE000'E280;

// Written by the interrupt only while running; read by the main loop after stop().
std::uint32_t* volatile g_bins = nullptr;
volatile std::size_t g_bin_count = 0;
volatile std::uintptr_t g_base = 0;
volatile unsigned g_shift = 0;
volatile std::uint32_t g_samples = 0;
volatile std::uint32_t g_out_of_range = 0;

}  // namespace

void start(std::span<std::uint32_t> bins, std::uintptr_t base, unsigned shift,
           std::uint32_t period_ticks) {
  stop();
  for (std::uint32_t& bin : bins) bin = 0;
  g_bins = bins.data();
  g_bin_count = bins.size();
  g_base = base;
  g_shift = shift;
  g_samples = 0;
  g_out_of_range = 0;
  // The timer counts down from RELOAD, interrupts on reaching 0 and reloads.
  mmio32(kReload) = period_ticks;
  mmio32(kValue) = period_ticks;
  mmio32(kIntClear) = 1;
  mmio32(kNvicIcpr0) = 1U << kIrq;
  mmio32(kNvicIser0) = 1U << kIrq;
  mmio32(kCtrl) = kCtrlEnable | kCtrlInterruptEnable;
}

void stop() {
  mmio32(kCtrl) = 0;
  mmio32(kIntClear) = 1;
  mmio32(kNvicIcer0) = 1U << kIrq;
  mmio32(kNvicIcpr0) = 1U << kIrq;
}

std::uint32_t samples() { return g_samples; }
std::uint32_t out_of_range() { return g_out_of_range; }

}  // namespace bodyschema::hal::mps2_an386::pc_sampler

// `frame` is the exception frame the core stacked: r0 r1 r2 r3 r12 lr pc xpsr (the FP
// registers of an extended frame follow and do not move pc).
extern "C" void bodyschema_pc_sample(const std::uint32_t* frame) {
  namespace s = bodyschema::hal::mps2_an386::pc_sampler;
  using bodyschema::hal::mps2_an386::mmio32;
  mmio32(s::kIntClear) = 1;
  s::g_samples = s::g_samples + 1;
  const std::uintptr_t pc = frame[6];
  const std::uintptr_t offset = pc - s::g_base;  // wraps for pc < base: out of range
  const std::size_t bin = offset >> s::g_shift;
  if (pc >= s::g_base && bin < s::g_bin_count) {
    s::g_bins[bin] = s::g_bins[bin] + 1;
  } else {
    s::g_out_of_range = s::g_out_of_range + 1;
  }
}

// Which stack the frame is on is bit 2 of EXC_RETURN (lr), as in the fault handler.
extern "C" __attribute__((naked)) void TIMER0_IRQHandler() noexcept {
  asm volatile(
      "tst lr, #4\n\t"
      "ite eq\n\t"
      "mrseq r0, msp\n\t"
      "mrsne r0, psp\n\t"
      "b bodyschema_pc_sample");
}
