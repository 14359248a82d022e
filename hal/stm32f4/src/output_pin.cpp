#include "hal/stm32f4/output_pin.hpp"

namespace bodyschema::hal::stm32f4 {

OutputPin::OutputPin(unsigned port, unsigned pin) : base_(gpio::kPortA + 0x400U * port), pin_(pin) {
  // GPIOxEN are bits 0..8 of RCC_AHB1ENR, one per port (RM0390 6.3.10).
  mmio32(rcc::kAhb1Enr) |= rcc::kAhb1EnrGpioA << port;
  read_back(rcc::kAhb1Enr);
  clear();
  mmio32(base_ + gpio::kOtyper) &= ~(1U << pin_);
  mmio32(base_ + gpio::kModer) =
      (mmio32(base_ + gpio::kModer) & ~(3U << (2U * pin_))) | (1U << (2U * pin_));
}

}  // namespace bodyschema::hal::stm32f4
