// PcSampler: a statistical profiler. The board's CMSDK APB TIMER0 (0x40000000, IRQ 8)
// counts the 25 MHz system clock (kCoreClockHz, like SysTick) and interrupts every
// `period_ticks`; the handler adds one to the histogram bin of the interrupted program
// counter. Under "qemu-system-arm -icount shift=0" (qemu-run.sh --icount) a tick is
// exactly 40 instructions, so the histogram is a reproducible sample of where the
// instructions go; the host maps bins to functions with the image's symbol table
// (tools/arm/profile.sh).
//
// The handler costs about 30 instructions per sample: a period of 29 ticks (1,160
// instructions) perturbs what it measures by ~3 %. Choose a prime period so that the
// samples do not alias with a hot loop's length. Memory: the caller's bins, 4 bytes
// each, plus 24 bytes. The bins are written from the interrupt: read them after stop().
#pragma once

#include <cstddef>
#include <cstdint>
#include <span>

namespace bodyschema::hal::mps2_an386::pc_sampler {

/// Starts sampling: a PC p in [base, base + bins.size() << shift) counts in
/// bins[(p - base) >> shift]; other PCs only in out_of_range(). Clears the bins.
void start(std::span<std::uint32_t> bins, std::uintptr_t base, unsigned shift,
           std::uint32_t period_ticks);
/// Stops the timer and its interrupt.
void stop();
/// Samples taken since start(), and those outside the binned range.
[[nodiscard]] std::uint32_t samples();
[[nodiscard]] std::uint32_t out_of_range();

}  // namespace bodyschema::hal::mps2_an386::pc_sampler
