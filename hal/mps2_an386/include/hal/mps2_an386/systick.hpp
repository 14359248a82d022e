// SysTick as a free-running 64-bit tick counter, for measuring how long code takes.
//
// SysTick counts the processor clock (CLKSOURCE = 1): kCoreClockHz = 25 MHz on QEMU's
// mps2-an386, i.e. one tick is 40 ns. Under "qemu-system-arm -icount shift=0"
// (qemu-run.sh --icount) virtual time advances exactly 1 ns per instruction, so a tick
// is 40 instructions and measurements are reproducible run to run; without -icount
// they follow the host's wall clock and are noisy. Timing never goes into a pass/fail
// test (CONVENTIONS.md).
//
// The 24-bit hardware counter wraps every 2^24 ticks (0.67 s); SysTick_Handler counts
// the wraps. now_ticks() is only right if the SysTick interrupt is not masked for
// longer than one wrap. Cost: a few register reads. Memory: 4 bytes.
#pragma once

#include <cstdint>

#include "hal/mps2_an386/board.hpp"

namespace bodyschema::hal::mps2_an386::systick {

/// Starts (or restarts) the counter at zero with the wrap interrupt enabled.
void start();
/// Stops the counter and its interrupt.
void stop();
/// Ticks since start().
[[nodiscard]] std::uint64_t now_ticks();

[[nodiscard]] constexpr std::uint64_t ticks_to_ns(std::uint64_t ticks) {
  return ticks * (1'000'000'000U / kCoreClockHz);
}

}  // namespace bodyschema::hal::mps2_an386::systick
