// Bring-up image for the NUCLEO-F446RE: clock to 180 MHz, then blink LD2 (PA5) at 1 Hz
// from the SysTick millisecond tick, sleeping between ticks. If the clock set-up fails
// the core stays on the 16 MHz HSI and the LED blinks at 5 Hz instead, so the board
// says which clock it runs on. Temporary: the application main loop replaces it.
#include <cstdint>

#include "hal/stm32f4/clock.hpp"
#include "hal/stm32f4/output_pin.hpp"
#include "hal/stm32f4/systick.hpp"

namespace board = bodyschema::hal::stm32f4;

int main() {
  const std::uint32_t hclk_hz = board::configure_180mhz();
  board::systick::start_1khz(hclk_hz);
  const std::uint32_t half_period_ms = hclk_hz == board::kMaxSysclkHz ? 500U : 100U;

  const board::OutputPin led(board::kLed2Port, board::kLed2Pin);
  std::uint32_t last_toggle_ms = board::systick::milliseconds();
  for (;;) {
    asm volatile("wfi");  // the next SysTick interrupt wakes the core
    if (board::systick::milliseconds() - last_toggle_ms >= half_period_ms) {
      last_toggle_ms += half_period_ms;
      led.toggle();
    }
  }
}
