// SysTick as a millisecond tick (PM0214 4.5): an interrupt every 1 ms increments a
// counter. 4 bytes of RAM; milliseconds() is one load and safe from any context.
#pragma once

#include <cstdint>

namespace bodyschema::hal::stm32f4::systick {

/// Starts a 1 kHz tick from the processor clock `hclk_hz` (as returned by
/// configure_180mhz()); hclk_hz / 1000 - 1 is the 24-bit reload value.
void start_1khz(std::uint32_t hclk_hz);
/// Milliseconds since start_1khz(); wraps after 49.7 days.
[[nodiscard]] std::uint32_t milliseconds();

}  // namespace bodyschema::hal::stm32f4::systick
