// Messages for GpioChipPort failures: each names the chip and the line, the cause and
// the fix (no such chip, not a GPIO chip, permission denied, line out of range, line
// busy and who holds it, bias or edge events not supported). Shared by both backends.
#pragma once

#include <cstddef>

#include "hal/gpiod/gpio_chip_port.hpp"

namespace bodyschema::hal::gpiod {

/// Writes the message for `error` on `chip` into out (truncated to size). `role` says
/// what the line is for ("sensor 3", "CLK"); may be null for chip errors.
void describe_port_error(const PortError& error, const char* chip, const char* role, char* out, std::size_t size);

}  // namespace bodyschema::hal::gpiod
