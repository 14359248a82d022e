#include "hal/stm32f4/bxcan_codec.hpp"

namespace bodyschema::hal::stm32f4 {

namespace {

std::uint32_t pack_le(const std::uint8_t* bytes, std::size_t count) {
  std::uint32_t word = 0;
  for (std::size_t k = 0; k < count; ++k) word |= std::uint32_t{bytes[k]} << (8U * k);
  return word;
}

void unpack_le(std::uint32_t word, std::uint8_t* bytes, std::size_t count) {
  for (std::size_t k = 0; k < count; ++k) bytes[k] = static_cast<std::uint8_t>(word >> (8U * k));
}

std::size_t min_size(std::size_t a, std::size_t b) { return a < b ? a : b; }

}  // namespace

bool to_tx_mailbox(const can::CanFrame& frame, BxcanMailbox& out) {
  if (frame.fd() || frame.error() || frame.len > can::kClassicMaxLen) return false;
  out = BxcanMailbox{};
  if (frame.extended()) {
    if (frame.id > can::kExtendedIdMask) return false;
    out.ir = (frame.id << bxcan_bits::kExtIdShift) | bxcan_bits::kExtended;
  } else {
    if (frame.id > can::kStandardIdMask) return false;
    out.ir = frame.id << bxcan_bits::kStdIdShift;
  }
  if (frame.remote()) out.ir |= bxcan_bits::kRemote;
  // A classic frame of 8 bytes may carry a raw DLC of 9-15 (len8_dlc); else DLC = len.
  const std::uint32_t dlc = frame.len == 8 && frame.len8_dlc > 8 && frame.len8_dlc <= 15
                                ? frame.len8_dlc
                                : frame.len;
  out.dtr = dlc;
  if (!frame.remote()) {
    out.dlr = pack_le(frame.data.data(), min_size(frame.len, 4));
    out.dhr = frame.len > 4 ? pack_le(frame.data.data() + 4, frame.len - 4U) : 0;
  }
  return true;
}

can::CanFrame from_rx_mailbox(const BxcanMailbox& mailbox) {
  can::CanFrame frame;
  if ((mailbox.ir & bxcan_bits::kExtended) != 0) {
    frame.flags |= can::kExtended;
    frame.id = (mailbox.ir >> bxcan_bits::kExtIdShift) & can::kExtendedIdMask;
  } else {
    frame.id = (mailbox.ir >> bxcan_bits::kStdIdShift) & can::kStandardIdMask;
  }
  if ((mailbox.ir & bxcan_bits::kRemote) != 0) frame.flags |= can::kRemote;
  const std::uint32_t dlc = mailbox.dtr & 0xFU;
  frame.len = static_cast<std::uint8_t>(dlc > 8 ? 8 : dlc);
  if (dlc > 8) frame.len8_dlc = static_cast<std::uint8_t>(dlc);
  if (!frame.remote()) {
    unpack_le(mailbox.dlr, frame.data.data(), min_size(frame.len, 4));
    if (frame.len > 4) unpack_le(mailbox.dhr, frame.data.data() + 4, frame.len - 4U);
  }
  return frame;
}

bool bit_timing_for(std::uint32_t pclk_hz, std::uint32_t bitrate, std::uint32_t sample_point_permille,
                    BitTiming& out) {
  if (bitrate == 0 || pclk_hz == 0) return false;
  bool found = false;
  std::uint32_t best_error = ~0U;
  for (std::uint32_t quanta = 25; quanta >= 8; --quanta) {
    const std::uint64_t per_bit = std::uint64_t{bitrate} * quanta;
    if (pclk_hz % per_bit != 0) continue;
    const std::uint64_t prescaler = pclk_hz / per_bit;
    if (prescaler < 1 || prescaler > 1024) continue;
    // Sample point = (1 + seg1) / quanta: the seg1 nearest the requested one that keeps
    // both segments in range.
    for (std::uint32_t seg2 = 1; seg2 <= 8; ++seg2) {
      const std::uint32_t seg1 = quanta - 1 - seg2;
      if (seg1 < 1 || seg1 > 16) continue;
      const std::uint32_t point = 1000U * (1 + seg1) / quanta;
      const std::uint32_t error = point > sample_point_permille ? point - sample_point_permille
                                                                : sample_point_permille - point;
      if (error < best_error) {
        best_error = error;
        out.prescaler = static_cast<std::uint32_t>(prescaler);
        out.seg1 = seg1;
        out.seg2 = seg2;
        out.sjw = seg2 < 4 ? seg2 : 4;
        out.sample_point_permille = point;
        found = true;
      }
    }
  }
  return found;
}

}  // namespace bodyschema::hal::stm32f4
