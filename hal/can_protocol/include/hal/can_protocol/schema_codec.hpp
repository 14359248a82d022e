// Schema frames: the estimated body schema as classic CAN frames (docs/CAN.md).
//
//   base + 0x10  Position   [0] publication counter, [1] sensor, [2..7] x, y, z as
//                           int16 LE in 1/32 lag sample (z = 0 in 2D; -32768: none)
//   base + 0x11  Labels     [0] publication counter, [1] first sensor, [2..7] cluster
//                           labels of the next six sensors (0xFF past the last)
//   base + 0x02  Estimator  [0..3] pair evaluations u32, [4..5] MDS updates u16,
//                           [6..7] samples held (missing) u16, all modulo 2^n
//   base + 0x01  Link       [0..3] frames received u32, [4..5] frames lost u16,
//                           [6..7] frames malformed u16, all modulo 2^n
//   base + 0x00  Heartbeat  [0] publication counter, [1] status bits, [2] sensors,
//                           [3] clusters, [4..7] samples pushed u32
// One publication sends positions, labels, estimator, link, and the heartbeat last:
// a receiver that has the heartbeat of publication p has everything of p.
//
// Cost: O(sensors) per publication; no heap; no floating-point beyond one multiply and
// round per coordinate. Safe from any context that owns the snapshot.
#pragma once

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <span>

#include "hal/can_protocol/can_frame.hpp"
#include "hal/can_protocol/can_map.hpp"
#include "hal/schema_sink.hpp"

namespace bodyschema::hal::can {

enum SchemaOffset : std::uint32_t {
  kHeartbeat = 0x00,
  kLinkCounters = 0x01,
  kEstimatorCounters = 0x02,
  kPosition = 0x10,
  kLabels = 0x11,
};

inline constexpr float kPositionLsbPerSample = 32.0F;   ///< 1/32 lag sample per LSB
inline constexpr std::int16_t kPositionNone = -32768;  ///< NaN or no estimate yet
inline constexpr std::size_t kLabelsPerFrame = 6;
inline constexpr std::uint8_t kNoLabel = 0xFF;

/// Heartbeat status bits.
enum StatusBit : std::uint8_t {
  kEstimateReady = 1U << 0,   ///< at least one MDS solution: positions are meaningful
  kThreeDims = 1U << 1,       ///< positions have a z coordinate
  kInputDegraded = 1U << 2,   ///< samples were missing since the previous publication
  kOutputDelayed = 1U << 3,   ///< the transmit queue was full since the previous one
  kLinkDown = 1U << 4,        ///< the sample input interface is down
};

/// What the transport adds to a snapshot.
struct LinkStatus {
  std::uint64_t frames_received = 0;
  std::uint64_t frames_lost = 0;
  std::uint64_t malformed = 0;
  std::uint8_t status_bits = 0;  ///< kInputDegraded, kOutputDelayed, kLinkDown
};

/// Anything that can report link counters to a schema sink (the CAN sources).
class LinkMonitor {
 public:
  [[nodiscard]] virtual LinkStatus link_status() const = 0;

 protected:
  LinkMonitor() = default;
  ~LinkMonitor() = default;
  LinkMonitor(const LinkMonitor&) = default;
  LinkMonitor& operator=(const LinkMonitor&) = default;
};

/// Frames one publication needs: n positions, ceil(n / 6) label frames, 3 status.
[[nodiscard]] constexpr std::size_t schema_frame_count(std::size_t sensors) {
  return sensors + (sensors + kLabelsPerFrame - 1) / kLabelsPerFrame + 3;
}

/// A position in lag samples to the wire's fixed point, rounded to nearest and
/// saturated to [-32767, 32767]; NaN gives kPositionNone.
[[nodiscard]] inline std::int16_t position_to_fixed(float samples) {
  if (std::isnan(samples)) return kPositionNone;
  const float v = std::nearbyint(samples * kPositionLsbPerSample);
  if (v >= 32767.0F) return 32767;
  if (v <= -32767.0F) return -32767;
  return static_cast<std::int16_t>(v);
}
[[nodiscard]] constexpr float position_from_fixed(std::int16_t v) {
  return static_cast<float>(v) / kPositionLsbPerSample;
}

/// Encodes one publication into `out`; returns the number of frames, or 0 when `out`
/// holds fewer than schema_frame_count(sensors). `publication` is the counter (mod 256).
std::size_t encode_schema(const SchemaSnapshot& snapshot, const LinkStatus& link,
                          std::uint8_t publication, std::uint32_t base_id, bool extended,
                          std::span<CanFrame> out);

/// Encodes the three status frames only (estimator, link, heartbeat): a heartbeat
/// between publications. Returns 3, or 0 when `out` is smaller.
std::size_t encode_status(const SchemaSnapshot& snapshot, const LinkStatus& link,
                          std::uint8_t publication, std::uint32_t base_id, bool extended,
                          std::span<CanFrame> out);

}  // namespace bodyschema::hal::can
