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
//   base + 0x03  Event      a morphology event (a cluster split or merge), multiplexed
//                           by [0] page; [1] event sequence number mod 256 in every page
//                           page 0: [2] bits 0-6 parts, bit 7 kind (0 split, 1 merge),
//                                   [3] label, [4..7] sample it was detected at u32
//                           page 1: [2..7] members, bit k = sensor k, sensors 0..47
//                           page 2: [2..3] members, sensors 48..63 (only when n > 48)
// One publication sends the events new since the previous one (oldest first), then
// positions, labels, estimator, link, and the heartbeat last: a receiver that has the
// heartbeat of publication p has everything of p. A gap in the event sequence numbers
// is an event lost (on the bus, or out of the estimator's ring before it was sent).
//
// Cost: O(sensors + events) per publication; no heap; no floating-point beyond one
// multiply and round per coordinate. Safe from any context that owns the snapshot.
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
  kMorphologyEvent = 0x03,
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

/// Event frame pages (byte 0 of a kMorphologyEvent frame, the DBC multiplexor).
enum class EventPage : std::uint8_t {
  header = 0,        ///< kind, parts, label, sample
  members_low = 1,   ///< member bits of sensors 0..47
  members_high = 2,  ///< member bits of sensors 48..63
};
inline constexpr std::size_t kEventMembersPerPage = 48;
/// At most this many events go out with one publication; later ones wait for the next.
inline constexpr std::size_t kMaxEventsPerPublication = 8;
inline constexpr std::uint8_t kEventKindMerge = 0x80;  ///< page 0, byte 2: bit 7
inline constexpr std::uint8_t kEventPartsMask = 0x7F;  ///< page 0, byte 2: bits 0-6

/// Frames one event takes: the header page and one member page per 48 sensors.
[[nodiscard]] constexpr std::size_t event_frame_count(std::size_t sensors) {
  return sensors > kEventMembersPerPage ? 3 : 2;
}
/// Frames one publication with events needs at most (encode_publication()).
[[nodiscard]] constexpr std::size_t publication_frame_capacity(std::size_t sensors) {
  return schema_frame_count(sensors) + kMaxEventsPerPublication * event_frame_count(sensors);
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

/// Encodes the snapshot's morphology events with a sequence number above `events_sent`,
/// oldest first, at most kMaxEventsPerPublication of them, then the publication
/// (encode_schema). On success `events_sent` becomes the last sequence number encoded
/// (or the snapshot's event count, when events left the ring unsent: the receiver sees
/// the gap). Returns the number of frames, or 0, with `events_sent` unchanged, when
/// `out` holds fewer than publication_frame_capacity(sensors).
std::size_t encode_publication(const SchemaSnapshot& snapshot, const LinkStatus& link,
                               std::uint8_t publication, std::uint32_t base_id, bool extended,
                               std::uint64_t& events_sent, std::span<CanFrame> out);

/// Encodes one event's frames (event_frame_count(sensors) of them) into `out`; returns
/// their number, or 0 when `out` is smaller.
std::size_t encode_event(const dsp::MorphologyEvent& event, std::size_t sensors, std::uint32_t base_id,
                         bool extended, std::span<CanFrame> out);

/// One event frame, decoded. Only the fields of its page are set.
struct EventFrame {
  EventPage page = EventPage::header;
  std::uint8_t sequence = 0;  ///< event sequence number mod 256
  dsp::MorphologyEvent::Kind kind = dsp::MorphologyEvent::Kind::split;
  std::uint8_t parts = 0;
  std::uint8_t label = 0;
  std::uint32_t sample = 0;   ///< samples pushed at detection, mod 2^32
  std::uint64_t members = 0;  ///< this page's member bits, already shifted to sensor k = bit k
};

enum class DecodeStatus : std::uint8_t {
  ok,
  other_id,   ///< not an event frame of this base id
  malformed,  ///< the event id, but not 8 bytes of data, or an unknown page
};

/// Decodes a frame if it is an event frame of `base_id` (standard or extended as given).
DecodeStatus decode_event_frame(const CanFrame& frame, std::uint32_t base_id, bool extended,
                                EventFrame& out);

/// Joins the pages of event frames into MorphologyEvents and counts the events a
/// receiver never got whole. Feed it every frame received, in order; push() returns
/// true when a frame completed an event (event() has it, with the sequence number
/// unwrapped from its 8 bits by counting forward from the previous one, and the sample
/// mod 2^32). An event whose pages stop coming is lost when a later event starts; a
/// jump in the sequence counts the events in between as lost (so a receiver that starts
/// listening late counts the events before it, mod 256). Memory: 64 bytes; no heap.
class EventReceiver {
 public:
  explicit EventReceiver(std::size_t sensors, std::uint32_t base_id = kDefaultSchemaBaseId,
                         bool extended = false)
      : sensors_(sensors), base_id_(base_id), extended_(extended) {}

  bool push(const CanFrame& frame);
  [[nodiscard]] const dsp::MorphologyEvent& event() const { return event_; }
  [[nodiscard]] std::uint64_t received() const { return received_; }
  [[nodiscard]] std::uint64_t lost() const { return lost_; }
  [[nodiscard]] std::uint64_t malformed() const { return malformed_; }

 private:
  std::size_t sensors_;
  std::uint32_t base_id_;
  bool extended_;
  dsp::MorphologyEvent event_{};    // the last one completed
  dsp::MorphologyEvent pending_{};  // pages of sequence `current_` so far
  std::uint64_t current_ = 0;       // unwrapped sequence of the event being joined
  std::uint8_t pages_ = 0;          // bit p: page p of `current_` arrived
  bool done_ = true;                // `current_` completed (or none yet)
  bool heard_ = false;              // any event frame yet
  std::uint64_t received_ = 0;
  std::uint64_t lost_ = 0;
  std::uint64_t malformed_ = 0;
};

}  // namespace bodyschema::hal::can
