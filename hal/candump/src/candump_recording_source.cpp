#include "hal/candump/candump_recording_source.hpp"

#include "hal/can_protocol/sample_codec.hpp"

namespace bodyschema::hal::candump {

std::size_t write_instant(const can::CanMap& map, const SampleFrame& frame, std::uint8_t counter,
                          std::uint64_t t_us, CandumpWriter& out) {
  std::size_t written = 0;
  for (std::size_t f = 0; f < map.frame_count; ++f) {
    const can::SampleFrameSpec& spec = map.frames[f];
    bool complete = true;
    for (std::size_t c = 0; c < spec.channels; ++c) complete = complete && !frame.is_missing(spec.sensor[c]);
    if (!complete) continue;
    can::CanFrame cf;
    can::encode_sample_frame(spec, counter, frame.codes.data(), cf);
    if (out.write(cf, t_us)) ++written;
  }
  return written;
}

CandumpRecordingSource::CandumpRecordingSource(SampleSource& inner, const can::CanMap& map,
                                               CandumpWriter& out, std::uint64_t epoch_us)
    : inner_(inner), map_(map), out_(out), epoch_us_(epoch_us),
      ok_(map.sensor_count == inner.sensor_count() && can::validate(map) == can::MapStatus::ok) {}

ReadStatus CandumpRecordingSource::read(SampleFrame& frame) {
  const ReadStatus s = inner_.read(frame);
  if (s == ReadStatus::ok && ok_) {
    write_instant(map_, frame, static_cast<std::uint8_t>(instant_ & 0xFFU), frame.t_us + epoch_us_, out_);
    ++instant_;
  }
  return s;
}

}  // namespace bodyschema::hal::candump
