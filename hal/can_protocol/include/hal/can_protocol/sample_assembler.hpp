// SampleAssembler: received sample frames -> one hal::SampleFrame per sample instant.
//
// Frames carrying the same sequence counter belong to one instant. An instant is
// delivered as soon as every frame of the map has arrived, or when a frame of a later
// instant arrives; sensors whose frame never came are marked missing. Instants whose
// frames were all lost are delivered too, every sensor marked missing, so time is never
// silently joined.
//
// How far a counter moved: the counter wraps at 256, so a frame whose counter is d
// ahead (mod 256) may be d, d + 256, ... instants later, or, for d > 256 - 16, a late
// frame 256 - d instants behind. With receive timestamps and a period, the candidate
// nearest to elapsed / period is taken, so an outage longer than 256 instants is
// measured, not joined; without them, a frame is ahead by d unless it is in the late
// window. The period for this is the long-run mean spacing of instants,
// (t - t0) / instants, once 16 instants have passed (robust to bursty senders), before
// that the map's. Limit: a node must not deliver frames more than 128 periods late
// (queued, then flushed), or the time would count that delay as lost instants.
//
// Time: with the map's period, t_us of instant k is t0 + k * period, t0 the receive
// time of the first frame of the first instant. When the map gives none, the period is
// the measured one (above), an instant carries its first frame's receive time, and a
// lost one the previous time plus the period.
//
// Cost: push() O(frames in map) for the id lookup plus O(channels); pop() O(sensors).
// Memory: 3 SampleFrames plus counters, 688 bytes on x86-64. No heap. Not interrupt-safe:
// feed it from one context (an RX interrupt should queue raw frames instead).
#pragma once

#include <cstdint>

#include "hal/can_protocol/can_frame.hpp"
#include "hal/can_protocol/can_map.hpp"
#include "hal/sample_source.hpp"

namespace bodyschema::hal::can {


struct AssemblerStats {
  std::uint64_t frames_received = 0;   ///< sample frames accepted
  std::uint64_t frames_lost = 0;       ///< sample frames of delivered instants that never came
  std::uint64_t malformed = 0;         ///< frames on a sample id with a wrong length or kind
  std::uint64_t unknown_id = 0;        ///< frames whose id is not in the map
  std::uint64_t late = 0;              ///< frames of an instant already delivered
  std::uint64_t duplicates = 0;        ///< a second copy of a frame of the open instant
  std::uint64_t instants = 0;          ///< instants decided (complete, partial or lost)
  std::uint64_t instants_partial = 0;  ///< delivered with some sensors missing
  std::uint64_t instants_lost = 0;     ///< delivered with every sensor missing
  std::uint64_t gaps = 0;              ///< loss events (one per discontinuity found)
  std::uint64_t samples_missing = 0;   ///< sensor samples marked missing
  std::uint64_t fill_capped = 0;       ///< gaps longer than kMaxFill: only kMaxFill filled
};

enum class Verdict : std::uint8_t {
  accepted,
  unknown_id,
  malformed,
  late,
  duplicate,
  not_data,   ///< an error frame (the caller counts those); nothing changed
  busy,       ///< an instant is waiting: pop() first; nothing changed
};

class SampleAssembler {
 public:
  /// Longest run of lost instants filled with missing frames (about 17 min at 1 kHz).
  static constexpr std::uint64_t kMaxFill = 1U << 20;
  /// Counter values behind the current instant that count as a late frame.
  static constexpr unsigned kLateWindow = 16;
  /// Instants before the measured period is used.
  static constexpr std::uint64_t kMinInstantsForPeriod = 16;

  /// Starts over with `map` (validated by the caller; it must outlive the assembler).
  void reset(const CanMap& map);

  /// Offers one received frame with its receive time (kNoTime: unknown). Requires
  /// !ready(); returns busy otherwise.
  Verdict push(const CanFrame& frame, std::uint64_t t_us);

  /// True when an instant is waiting for pop().
  [[nodiscard]] bool ready() const { return have_a_ || fill_left_ > 0 || have_b_; }

  /// Takes the next decided instant. False when none is waiting.
  bool pop(SampleFrame& out);

  /// Decides the instant being assembled now (end of a log, or the bus went quiet):
  /// whatever has not arrived is missing. No-op when nothing is open.
  void flush();

  [[nodiscard]] const AssemblerStats& stats() const { return stats_; }
  /// The period in use: the map's, the inferred one, or 0 while unknown.
  [[nodiscard]] std::uint32_t period_us() const { return period_us_; }
  /// True while frames of an instant are waiting for the rest.
  [[nodiscard]] bool assembling() const { return open_; }

 private:
  // How many instants after the reference a frame with counter delta `d` belongs to;
  // negative: late.
  std::int64_t resolve(unsigned d, std::uint64_t ref_t_us, std::uint64_t t_us) const;
  void close_open(SampleFrame& out);
  void start(std::uint64_t index, std::uint8_t counter, std::uint64_t t_us);
  std::uint64_t time_of(std::uint64_t index, std::uint64_t first_frame_t_us) const;
  void observe(std::uint64_t index, std::uint64_t t_us);
  [[nodiscard]] double period_for_time() const;

  const CanMap* map_ = nullptr;
  AssemblerStats stats_{};
  std::uint32_t period_us_ = 0;
  bool measure_period_ = false;  // the map gives none: report the measured one
  double measured_period_us_ = 0.0;
  bool started_ = false;
  std::uint64_t t0_us_ = 0;

  bool open_ = false;                 // an instant is being assembled
  std::uint8_t cur_counter_ = 0;
  std::uint64_t cur_index_ = 0;
  std::uint64_t cur_t_us_ = kNoTime;  // receive time of its first frame
  std::uint64_t cur_mask_ = 0;        // frames received
  SampleFrame cur_{};

  bool have_last_ = false;            // the last decided real instant
  std::uint8_t last_counter_ = 0;
  std::uint64_t last_index_ = 0;
  std::uint64_t last_t_us_ = kNoTime;
  std::uint64_t last_out_t_us_ = 0;

  // Output, in this order: a_, then fill_left_ lost instants, then b_.
  bool have_a_ = false;
  SampleFrame a_{};
  std::uint64_t fill_left_ = 0;
  std::uint64_t fill_index_ = 0;
  bool have_b_ = false;
  SampleFrame b_{};
};

}  // namespace bodyschema::hal::can
