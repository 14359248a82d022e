#include "hal/can_protocol/sample_codec.hpp"

namespace bodyschema::hal::can {

void encode_sample_frame(const SampleFrameSpec& spec, std::uint8_t counter,
                         const std::uint16_t* codes, CanFrame& out) {
  out = CanFrame{};
  out.id = spec.id;
  out.flags = spec.flags;
  out.len = spec.payload_len();
  out.data[0] = counter;
  for (std::size_t c = 0; c < spec.channels; ++c) {
    pack12(out.data.data() + 1, c, codes[spec.sensor[c]]);
  }
}

SampleFrameCheck check_sample_frame(const SampleFrameSpec& spec, const CanFrame& frame) {
  if ((frame.flags & (kRemote | kError)) != 0 || frame.fd() != ((spec.flags & kFd) != 0)) {
    return SampleFrameCheck::wrong_kind;
  }
  if (frame.len != spec.payload_len() || frame.len8_dlc != 0) {
    return SampleFrameCheck::wrong_length;
  }
  return SampleFrameCheck::ok;
}

}  // namespace bodyschema::hal::can
