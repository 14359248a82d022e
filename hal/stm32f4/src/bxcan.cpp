#include "hal/stm32f4/bxcan.hpp"

#include "hal/stm32f4/registers.hpp"

namespace bodyschema::hal::stm32f4 {
namespace {

Bxcan* g_active = nullptr;  // the instance CAN1_RX0_IRQHandler serves

constexpr unsigned kRxPin = 11;  // PA11
constexpr unsigned kTxPin = 12;  // PA12
constexpr std::uint32_t kAfCan1 = 9;
constexpr int kModeWait = 200'000;  // polls: ~10 ms at 180 MHz, > 11 recessive bits at 10 kbit/s

bool wait_for(std::uintptr_t reg, std::uint32_t mask, std::uint32_t value) {
  for (int k = 0; k < kModeWait; ++k) {
    if ((mmio32(reg) & mask) == value) return true;
  }
  return false;
}

}  // namespace

bool Bxcan::start(const Config& config, std::uint32_t pclk1_hz) {
  if (!bit_timing_for(pclk1_hz, config.bitrate, config.sample_point_permille, timing_)) {
    error_ = "Bxcan: no exact bit timing for this bit rate from PCLK1";
    return false;
  }
  g_active = this;
  mmio32(rcc::kAhb1Enr) |= rcc::kAhb1EnrGpioA;
  mmio32(rcc::kApb1Enr) |= rcc::kApb1EnrCan1;
  read_back(rcc::kApb1Enr);

  // PA11/PA12 alternate function 9.
  for (const unsigned pin : {kRxPin, kTxPin}) {
    const std::uintptr_t afr = gpio::kPortA + gpio::kAfrh;
    const unsigned shift = 4U * (pin - 8U);
    mmio32(afr) = (mmio32(afr) & ~(0xFU << shift)) | (kAfCan1 << shift);
    const std::uintptr_t moder = gpio::kPortA + gpio::kModer;
    mmio32(moder) = (mmio32(moder) & ~(3U << (2U * pin))) | (2U << (2U * pin));
  }

  // Initialisation mode (RM0390 32.4.1): request it, leave sleep, wait for INAK.
  mmio32(can1::kMcr) = (mmio32(can1::kMcr) & ~can1::kMcrSleep) | can1::kMcrInitRequest;
  if (!wait_for(can1::kMsr, can1::kMsrInitAck | can1::kMsrSleepAck, can1::kMsrInitAck)) {
    error_ = "Bxcan: CAN1 does not enter initialisation mode";
    return false;
  }
  mmio32(can1::kMcr) = can1::kMcrInitRequest | can1::kMcrAutoBusOff | can1::kMcrTxFifoPriority;
  mmio32(can1::kBtr) = timing_.btr() | (config.loopback ? can1::kBtrLoopback : 0U) |
                       (config.silent ? can1::kBtrSilent : 0U);

  // Filter bank 0: 32-bit mask mode, mask 0 (accept all), to FIFO 0 (RM0390 32.7.4).
  mmio32(can1::kFmr) |= can1::kFmrInit;
  mmio32(can1::kFa1r) &= ~1U;
  mmio32(can1::kFs1r) |= 1U;
  mmio32(can1::kFm1r) &= ~1U;
  mmio32(can1::kFfa1r) &= ~1U;
  mmio32(can1::filter_r1(0)) = 0;
  mmio32(can1::filter_r2(0)) = 0;
  mmio32(can1::kFa1r) |= 1U;
  mmio32(can1::kFmr) &= ~can1::kFmrInit;

  // Normal mode: INAK clears after 11 recessive bits on CAN_RX (immediately in loopback).
  mmio32(can1::kMcr) &= ~can1::kMcrInitRequest;
  if (!wait_for(can1::kMsr, can1::kMsrInitAck, 0)) {
    error_ = "Bxcan: CAN1 does not join the bus (no transceiver, or CAN_RX held dominant)";
    return false;
  }
  mmio32(can1::kIer) = can1::kIerFifo0Pending | can1::kIerFifo0Overrun;
  core::enable_irq(can1::kRx0Irq);
  error_ = nullptr;
  return true;
}

Bxcan::SendStatus Bxcan::send(const can::CanFrame& frame) {
  BxcanMailbox box;
  if (!to_tx_mailbox(frame, box)) return SendStatus::invalid;
  const std::uint32_t empty = (mmio32(can1::kTsr) >> can1::kTsrMailboxEmptyShift) & 7U;
  if (empty == 0) return SendStatus::busy;
  const unsigned k = static_cast<unsigned>(__builtin_ctz(empty));
  const std::uintptr_t base = can1::tx_mailbox(k);
  mmio32(base + 0x4) = box.dtr;
  mmio32(base + 0x8) = box.dlr;
  mmio32(base + 0xC) = box.dhr;
  mmio32(base + 0x0) = box.ir | bxcan_bits::kTxRequest;  // last: starts the transmission
  ++sent_;
  return SendStatus::ok;
}

std::uint32_t Bxcan::error_status() const { return mmio32(can1::kEsr); }

void Bxcan::on_rx_interrupt() {
  std::uint32_t rf0r = mmio32(can1::kRf0r);
  if ((rf0r & can1::kRf0rOverrun) != 0) {
    fifo_overruns_ = fifo_overruns_ + 1;
    mmio32(can1::kRf0r) = can1::kRf0rOverrun;  // write 1 to clear
  }
  while ((rf0r & can1::kRf0rPending) != 0) {
    BxcanMailbox box;
    box.ir = mmio32(can1::kRx0Mailbox + 0x0);
    box.dtr = mmio32(can1::kRx0Mailbox + 0x4);
    box.dlr = mmio32(can1::kRx0Mailbox + 0x8);
    box.dhr = mmio32(can1::kRx0Mailbox + 0xC);
    mmio32(can1::kRf0r) = can1::kRf0rRelease;
    (void)rx_.push(from_rx_mailbox(box));
    rf0r = mmio32(can1::kRf0r);
  }
}

}  // namespace bodyschema::hal::stm32f4

extern "C" void CAN1_RX0_IRQHandler() {
  if (bodyschema::hal::stm32f4::g_active != nullptr) bodyschema::hal::stm32f4::g_active->on_rx_interrupt();
}
