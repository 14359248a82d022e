#include "hal/gpiod/gpio_errors.hpp"

#include <cerrno>
#include <cstdio>
#include <cstring>

namespace bodyschema::hal::gpiod {

void describe_port_error(const PortError& e, const char* chip, const char* role, char* out, std::size_t size) {
  const int err = e.error_number;
  if (e.op == PortOp::open_chip) {
    if (err == ENOENT || err == ENODEV) {
      std::snprintf(out, size,
                    "gpio chip '%s': no such chip. List the chips with 'gpiodetect' (name, label, lines) and "
                    "give one as chip = \"gpiochipN\", \"/dev/gpiochipN\" or its label; a kernel without "
                    "CONFIG_GPIO_CDEV has none",
                    chip);
    } else if (err == EACCES || err == EPERM) {
      std::snprintf(out, size,
                    "gpio chip '%s': permission denied. Add your user to the group that owns /dev/gpiochip* "
                    "('sudo usermod -aG gpio $USER', then log in again), or add a udev rule "
                    "SUBSYSTEM==\"gpio\", KERNEL==\"gpiochip*\", GROUP=\"gpio\", MODE=\"0660\"",
                    chip);
    } else if (err == ENOTTY || err == EINVAL) {
      std::snprintf(out, size, "gpio chip '%s': not a GPIO character device (%s)", chip, std::strerror(err));
    } else {
      std::snprintf(out, size, "gpio chip '%s': cannot open it: %s", chip, std::strerror(err));
    }
    return;
  }
  char what[64];
  std::snprintf(what, sizeof what, "%s%sline %u", role != nullptr ? role : "", role != nullptr ? ": " : "",
                static_cast<unsigned>(e.offset));
  switch (e.op) {
    case PortOp::get_line:
      std::snprintf(out, size, "gpio chip '%s', %s: no such line (%s); 'gpioinfo %s' lists its lines", chip, what,
                    std::strerror(err), chip);
      return;
    case PortOp::request:
      if (err == EBUSY) {
        if (e.consumer[0] != '\0') {
          std::snprintf(out, size,
                        "gpio chip '%s', %s: busy, held by '%s'. Stop that program (or unload the driver), "
                        "or wire the sensor to a free line ('gpioinfo %s' shows which are unused)",
                        chip, what, e.consumer, chip);
        } else {
          std::snprintf(out, size,
                        "gpio chip '%s', %s: busy, held by another consumer. Stop it, or pick a free line "
                        "('gpioinfo %s')",
                        chip, what, chip);
        }
      } else if (err == EACCES || err == EPERM) {
        std::snprintf(out, size,
                      "gpio chip '%s', %s: permission denied. Add your user to the 'gpio' group or a udev rule "
                      "for /dev/gpiochip*",
                      chip, what);
      } else if (err == EINVAL || err == EOPNOTSUPP) {
        std::snprintf(out, size,
                      "gpio chip '%s', %s: the kernel refused the request (%s): bias settings need Linux 5.5+ "
                      "and a chip that has them (try bias = \"as-is\"), active-low/bias do not combine with "
                      "every driver",
                      chip, what, std::strerror(err));
      } else if (err == ENXIO || err == ENODEV) {
        std::snprintf(out, size,
                      "gpio chip '%s', %s: no edge events for this line (%s): the chip gives it no interrupt; "
                      "use another line or mode = \"spi_adc\"",
                      chip, what, std::strerror(err));
      } else if (err == ENOSPC) {
        std::snprintf(out, size, "gpio chip '%s', %s: more than %zu lines requested", chip, what,
                      GpioChipPort::kMaxLines);
      } else {
        std::snprintf(out, size, "gpio chip '%s', %s: request failed: %s", chip, what, std::strerror(err));
      }
      return;
    case PortOp::get_value:
    case PortOp::set_value:
      std::snprintf(out, size, "gpio chip '%s', %s: cannot %s the value: %s", chip, what,
                    e.op == PortOp::get_value ? "read" : "set", std::strerror(err));
      return;
    case PortOp::read_events:
      std::snprintf(out, size, "gpio chip '%s': reading edge events failed: %s", chip, std::strerror(err));
      return;
    case PortOp::none:
    case PortOp::open_chip:
      break;
  }
  std::snprintf(out, size, "gpio chip '%s': %s", chip, std::strerror(err));
}

}  // namespace bodyschema::hal::gpiod
