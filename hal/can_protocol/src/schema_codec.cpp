#include "hal/can_protocol/schema_codec.hpp"

namespace bodyschema::hal::can {

namespace {

void put16(std::uint8_t* p, std::uint16_t v) {
  p[0] = static_cast<std::uint8_t>(v & 0xFFU);
  p[1] = static_cast<std::uint8_t>(v >> 8);
}

void put32(std::uint8_t* p, std::uint32_t v) {
  put16(p, static_cast<std::uint16_t>(v & 0xFFFFU));
  put16(p + 2, static_cast<std::uint16_t>(v >> 16));
}

CanFrame frame_at(std::uint32_t base_id, std::uint32_t offset, bool extended) {
  CanFrame f;
  f.id = base_id + offset;
  f.flags = extended ? static_cast<std::uint8_t>(kExtended) : std::uint8_t{0};
  f.len = 8;
  return f;
}

void status_frames(const SchemaSnapshot& s, const LinkStatus& link, std::uint8_t publication,
                   std::uint32_t base_id, bool extended, CanFrame* out) {
  CanFrame& est = out[0];
  est = frame_at(base_id, kEstimatorCounters, extended);
  put32(est.data.data(), static_cast<std::uint32_t>(s.counters.evaluations));
  put16(est.data.data() + 4, static_cast<std::uint16_t>(s.counters.mds_updates));
  put16(est.data.data() + 6, static_cast<std::uint16_t>(s.counters.frames_missing));

  CanFrame& lk = out[1];
  lk = frame_at(base_id, kLinkCounters, extended);
  put32(lk.data.data(), static_cast<std::uint32_t>(link.frames_received));
  put16(lk.data.data() + 4, static_cast<std::uint16_t>(link.frames_lost));
  put16(lk.data.data() + 6, static_cast<std::uint16_t>(link.malformed));

  CanFrame& hb = out[2];
  hb = frame_at(base_id, kHeartbeat, extended);
  std::uint8_t bits = link.status_bits & static_cast<std::uint8_t>(kInputDegraded | kOutputDelayed | kLinkDown);
  if (s.counters.mds_updates > 0) bits |= kEstimateReady;
  if (s.dims == 3) bits |= kThreeDims;
  hb.data[0] = publication;
  hb.data[1] = bits;
  hb.data[2] = static_cast<std::uint8_t>(s.sensor_count);
  hb.data[3] = static_cast<std::uint8_t>(s.cluster_count > 255 ? 255 : s.cluster_count);
  put32(hb.data.data() + 4, static_cast<std::uint32_t>(s.counters.samples));
}

}  // namespace

std::size_t encode_schema(const SchemaSnapshot& s, const LinkStatus& link, std::uint8_t publication,
                          std::uint32_t base_id, bool extended, std::span<CanFrame> out) {
  const std::size_t n = s.sensor_count;
  if (out.size() < schema_frame_count(n)) return 0;
  std::size_t k = 0;
  const std::size_t dims = s.dims;
  const bool have_positions = s.positions.size() >= n * dims && dims >= 2;
  for (std::size_t i = 0; i < n; ++i) {
    CanFrame& f = out[k++];
    f = frame_at(base_id, kPosition, extended);
    f.data[0] = publication;
    f.data[1] = static_cast<std::uint8_t>(i);
    for (std::size_t d = 0; d < 3; ++d) {
      std::int16_t v = 0;
      if (!have_positions || s.counters.mds_updates == 0) {
        v = kPositionNone;
      } else if (d < dims) {
        v = position_to_fixed(s.positions[i * dims + d]);
      }
      put16(f.data.data() + 2 + 2 * d, static_cast<std::uint16_t>(v));
    }
  }
  for (std::size_t first = 0; first < n; first += kLabelsPerFrame) {
    CanFrame& f = out[k++];
    f = frame_at(base_id, kLabels, extended);
    f.data[0] = publication;
    f.data[1] = static_cast<std::uint8_t>(first);
    for (std::size_t j = 0; j < kLabelsPerFrame; ++j) {
      const std::size_t i = first + j;
      f.data[2 + j] = i < n && i < s.labels.size() ? s.labels[i] : kNoLabel;
    }
  }
  status_frames(s, link, publication, base_id, extended, &out[k]);
  return k + 3;
}

std::size_t encode_status(const SchemaSnapshot& s, const LinkStatus& link, std::uint8_t publication,
                          std::uint32_t base_id, bool extended, std::span<CanFrame> out) {
  if (out.size() < 3) return 0;
  status_frames(s, link, publication, base_id, extended, out.data());
  return 3;
}

}  // namespace bodyschema::hal::can
