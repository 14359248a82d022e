// Sample frames: packing and unpacking the 12-bit ADC codes of one sample instant
// (layout in can_map.hpp, docs/CAN.md).
//
// Cost: O(channels) per frame. No heap; safe from an interrupt (a sensor node can
// encode in its ADC-complete handler).
#pragma once

#include <cstddef>
#include <cstdint>

#include "hal/can_protocol/can_frame.hpp"
#include "hal/can_protocol/can_map.hpp"

namespace bodyschema::hal::can {

/// Writes a 12-bit code at channel `channel` of a sample payload (after the counter).
constexpr void pack12(std::uint8_t* samples, std::size_t channel, std::uint16_t code) {
  const std::size_t bit = 12 * channel;
  std::uint8_t* p = samples + bit / 8;
  const std::uint16_t v = code & 0x0FFFU;
  if (bit % 8 == 0) {
    p[0] = static_cast<std::uint8_t>(v & 0xFFU);
    p[1] = static_cast<std::uint8_t>((p[1] & 0xF0U) | (v >> 8));
  } else {
    p[0] = static_cast<std::uint8_t>((p[0] & 0x0FU) | ((v & 0x0FU) << 4));
    p[1] = static_cast<std::uint8_t>(v >> 4);
  }
}

/// Reads the 12-bit code at channel `channel` of a sample payload (after the counter).
[[nodiscard]] constexpr std::uint16_t unpack12(const std::uint8_t* samples, std::size_t channel) {
  const std::size_t bit = 12 * channel;
  const std::uint8_t* p = samples + bit / 8;
  const unsigned word = static_cast<unsigned>(p[0]) | (static_cast<unsigned>(p[1]) << 8);
  return static_cast<std::uint16_t>((bit % 8 == 0 ? word : word >> 4) & 0x0FFFU);
}

/// Fills `out` with frame `spec` of the instant whose counter is `counter`; `codes` is
/// indexed by sensor. Padding bytes (FD rounding) are zero.
void encode_sample_frame(const SampleFrameSpec& spec, std::uint8_t counter,
                         const std::uint16_t* codes, CanFrame& out);

enum class SampleFrameCheck : std::uint8_t {
  ok,
  wrong_length,  ///< len differs from spec.payload_len()
  wrong_kind,    ///< FD frame on a classic id or the reverse, remote or error frame
};

/// Checks `frame` against `spec` (same id assumed). O(1).
[[nodiscard]] SampleFrameCheck check_sample_frame(const SampleFrameSpec& spec, const CanFrame& frame);

}  // namespace bodyschema::hal::can
