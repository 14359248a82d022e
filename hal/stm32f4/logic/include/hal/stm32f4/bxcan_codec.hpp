// The register-free half of the bxCAN driver (bxcan.hpp): CAN frames to and from the
// bxCAN mailbox layout, the bit timing for a bit rate, and the queue between the
// receive interrupt and the main loop. Host-tested (tests/target/can_frame_packing_test.cpp).
//
// Frames are hal::can::CanFrame (hal/can_protocol/can_frame.hpp), the driver-independent
// frame the protocol codec and the SocketCAN backend use. bxCAN is classic CAN only: FD
// and error frames are refused.
//
// Register layouts: RM0390 32.9.3 (CAN_TIxR, CAN_TDTxR, CAN_TDLxR, CAN_TDHxR, CAN_RIxR,
// CAN_RDTxR, CAN_RDLxR, CAN_RDHxR) and 32.9.2 (CAN_BTR); bit time in 32.7.7.
#pragma once

#include <array>
#include <atomic>
#include <cstddef>
#include <cstdint>

#include "hal/can_protocol/can_frame.hpp"

namespace bodyschema::hal::stm32f4 {

/// The four words of a transmit mailbox or a receive FIFO mailbox.
struct BxcanMailbox {
  std::uint32_t ir = 0;   ///< TIxR / RIxR: identifier, IDE, RTR (TXRQ is bit 0 of TIxR)
  std::uint32_t dtr = 0;  ///< TDTxR / RDTxR: DLC [3:0] (RDTxR: FMI [15:8], TIME [31:16])
  std::uint32_t dlr = 0;  ///< data bytes 0-3, byte 0 in bits [7:0]
  std::uint32_t dhr = 0;  ///< data bytes 4-7
};

namespace bxcan_bits {
inline constexpr std::uint32_t kTxRequest = 1U << 0;  ///< TIxR.TXRQ
inline constexpr std::uint32_t kRemote = 1U << 1;     ///< RTR
inline constexpr std::uint32_t kExtended = 1U << 2;   ///< IDE
inline constexpr unsigned kStdIdShift = 21;           ///< STID [31:21]
inline constexpr unsigned kExtIdShift = 3;            ///< EXID [31:3]
}  // namespace bxcan_bits

/// `frame` in the transmit mailbox layout, without TXRQ (the driver sets it last).
/// false for what bxCAN cannot send: FD or error frames, len > 8, an id out of range.
[[nodiscard]] bool to_tx_mailbox(const can::CanFrame& frame, BxcanMailbox& out);

/// A received FIFO mailbox as a frame (len = DLC, at most 8; a DLC of 9-15 sent by a
/// classic node means 8 bytes and is kept in len8_dlc).
[[nodiscard]] can::CanFrame from_rx_mailbox(const BxcanMailbox& mailbox);

/// CAN_BTR for a bit rate: bit = (1 + TS1 + TS2) time quanta of (BRP + 1) / PCLK1.
struct BitTiming {
  std::uint32_t prescaler = 0;       ///< BRP + 1, 1..1024
  std::uint32_t seg1 = 0;            ///< TS1 + 1 quanta, 1..16 (propagation + phase 1)
  std::uint32_t seg2 = 0;            ///< TS2 + 1 quanta, 1..8
  std::uint32_t sjw = 0;             ///< SJW + 1 quanta, 1..4 (min(4, seg2))
  std::uint32_t sample_point_permille = 0;
  [[nodiscard]] constexpr std::uint32_t quanta() const { return 1 + seg1 + seg2; }
  /// The CAN_BTR value (LBKM and SILM clear).
  [[nodiscard]] constexpr std::uint32_t btr() const {
    return ((sjw - 1U) << 24) | ((seg2 - 1U) << 20) | ((seg1 - 1U) << 16) | (prescaler - 1U);
  }
};

/// The exact timing for `bitrate` from `pclk_hz` with 8 to 25 quanta per bit and the
/// sample point nearest `sample_point_permille` (CiA recommends 875); ties go to more
/// quanta. false when no prescaler divides the clock exactly.
[[nodiscard]] bool bit_timing_for(std::uint32_t pclk_hz, std::uint32_t bitrate,
                                  std::uint32_t sample_point_permille, BitTiming& out);

/// Single-producer single-consumer queue of frames: push() from one interrupt, pop()
/// from the main loop. Capacity a power of two. A full queue drops the new frame and
/// counts it. Memory: Capacity x 72 bytes + 12.
template <std::size_t Capacity>
class FrameQueue {
  static_assert(Capacity >= 2 && (Capacity & (Capacity - 1)) == 0, "capacity must be a power of two");

 public:
  bool push(const can::CanFrame& frame) {
    const std::uint32_t head = head_.load(std::memory_order_relaxed);
    if (head - tail_.load(std::memory_order_acquire) == Capacity) {
      dropped_.store(dropped_.load(std::memory_order_relaxed) + 1, std::memory_order_relaxed);
      return false;
    }
    slots_[head % Capacity] = frame;
    head_.store(head + 1, std::memory_order_release);
    return true;
  }
  bool pop(can::CanFrame& out) {
    const std::uint32_t tail = tail_.load(std::memory_order_relaxed);
    if (tail == head_.load(std::memory_order_acquire)) return false;
    out = slots_[tail % Capacity];
    tail_.store(tail + 1, std::memory_order_release);
    return true;
  }
  [[nodiscard]] std::size_t size() const {
    return head_.load(std::memory_order_acquire) - tail_.load(std::memory_order_acquire);
  }
  [[nodiscard]] std::uint32_t dropped() const { return dropped_.load(std::memory_order_relaxed); }

 private:
  std::array<can::CanFrame, Capacity> slots_{};
  std::atomic<std::uint32_t> head_{0};  // written by the producer only
  std::atomic<std::uint32_t> tail_{0};  // written by the consumer only
  std::atomic<std::uint32_t> dropped_{0};
};

}  // namespace bodyschema::hal::stm32f4
