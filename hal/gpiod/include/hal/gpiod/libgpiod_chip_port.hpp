// LibgpiodChipPort: GpioChipPort on a real kernel GPIO chip through libgpiod 1.6 (the
// GPIO character device, uAPI v1). The only code that includes <gpiod.h>
// (src/libgpiod_chip_port.cpp); this header does not, so moving to libgpiod 2 touches
// that one file.
//
// Memory: about 1 KiB of handles, allocated by the constructor; libgpiod allocates
// when a chip is opened and lines are requested. read_events(), get_value() and
// set_value() allocate nothing (each is one ppoll/read/ioctl system call).
#pragma once

#include <memory>

#include "hal/gpiod/gpio_chip_port.hpp"

namespace bodyschema::hal::gpiod {

class LibgpiodChipPort final : public GpioChipPort {
 public:
  LibgpiodChipPort();
  ~LibgpiodChipPort();

  bool open_chip(const char* chip) override;
  void close() override;
  [[nodiscard]] const char* chip_name() const override;
  [[nodiscard]] const char* chip_label() const override;
  [[nodiscard]] std::uint32_t chip_line_count() const override;
  int request_line(const LineSettings& settings, const char* consumer) override;
  int get_value(int handle) override;
  bool set_value(int handle, int value) override;
  int read_events(std::int64_t timeout_ns, std::span<EdgeEvent> out) override;
  [[nodiscard]] const PortError& error() const override { return error_; }

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  PortError error_{};
};

}  // namespace bodyschema::hal::gpiod
