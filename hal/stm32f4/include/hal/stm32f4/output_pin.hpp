// A GPIO pin driven as a push-pull output (RM0390 7.4), e.g. LD2 on PA5 of the
// NUCLEO-F446RE. Set and clear go through BSRR, so they are single stores and safe
// from interrupts; toggle() is a read-modify-write of ODR and is not.
#pragma once

#include <cstdint>

#include "hal/stm32f4/registers.hpp"

namespace bodyschema::hal::stm32f4 {

class OutputPin {
 public:
  /// `port` is 0 for GPIOA, 1 for GPIOB, ...; `pin` is 0..15. Enables the port clock
  /// and makes the pin a low push-pull output.
  OutputPin(unsigned port, unsigned pin);

  void set() const { mmio32(base_ + gpio::kBsrr) = 1U << pin_; }
  void clear() const { mmio32(base_ + gpio::kBsrr) = 1U << (pin_ + 16U); }
  void toggle() const { mmio32(base_ + gpio::kOdr) ^= 1U << pin_; }

 private:
  std::uintptr_t base_;
  unsigned pin_;
};

/// LD2, the green user LED of the NUCLEO-F446RE (PA5, active high).
inline constexpr unsigned kLed2Port = 0;
inline constexpr unsigned kLed2Pin = 5;

}  // namespace bodyschema::hal::stm32f4
