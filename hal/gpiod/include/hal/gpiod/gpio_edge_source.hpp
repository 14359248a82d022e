// GpioEdgeSource: digital light-sensor modules (photodiode + LM393 comparator boards),
// one GPIO line per sensor, as the HAL's SampleSource.
//
// Each line is requested for both-edge events (active-low and bias from the config).
// The kernel timestamps every edge when its interrupt fires (CLOCK_MONOTONIC), so the
// moment a shadow edge crosses a sensor is known to the interrupt latency (a few us),
// however late the process reads it. The source turns the edges back into the uniformly
// sampled stream the estimator takes: instant k is at t0 + k * period, and sensor i's
// code at instant k is its level after every edge with timestamp <= t_k (held between
// edges): 0 or 2^adc_bits - 1 (logical 1 = full scale; active-low is applied by the
// kernel, so an LM393 module with active_low = true reads full scale in light).
//
// Safe emission: instant k is emitted only once the clock has passed t_k plus
// latency_margin_us and every pending event has been read, so events that arrive in a
// burst, or up to the margin late, still land on the right instant. Edge cases, all
// counted (EdgeStats), none fatal:
//   - late: an event older than an instant already emitted is applied at the next one;
//   - out of order: a timestamp older than the line's previous event is taken as equal
//     to it (the order of levels is kept);
//   - lost: two edges of the same kind in a row mean the kernel lost the one between
//     (uAPI v1 keeps 16 events per line and has no sequence numbers, so an even number
//     of lost events on one line cannot be seen; libgpiod 2's line_seqno would count
//     them); the level follows the newer event;
//   - backlog: if the reader falls more than max_backlog_samples behind, a gap is
//     counted and the instants it was behind are delivered with every sensor marked
//     missing (their events may have overflowed the kernel's queue).
// Several edges within one period collapse into the last level (a pulse shorter than a
// period is not seen in the stream; it is counted in edges).
//
// start_on_first_edge: the grid is phased on the first edge e1, t0 = e1 + period/2 -
// lead_in_samples * period: the first edge is sampled half a period after it, the most
// jitter either way a driver can have, and the stream starts lead_in_samples instants
// before it (levels held as read at open). Until the first edge read() gives
// no_data_yet. Otherwise t0 is the time of open().
//
// What the method gains from timestamped edges: a shadow edge's time is exact to the
// kernel timestamp (interrupt latency, ~1-10 us on a Raspberry Pi), not quantised to
// the read loop; the reconstructed stream is the ideal comparator output sampled on a
// perfect grid, whatever the process's scheduling jitter; and edges between samples
// could feed a sub-sample TDOA (last_edge_ns(): the differences of two sensors' edge
// times, divided by the period) instead of argmax over integer lags (eq. 3). What it
// loses: one bit per sensor, so the correlation (eq. 1) sees square waves; lag
// resolution is one period unless the edge times are used directly.
//
// Cost per read(): O(events + sensors). Memory: per line a queue of kQueueCapacity
// pending levels (16 bytes each): 64 KiB for 64 lines, plus a 1 KiB event batch.
// Allocates nothing after open(); not interrupt-safe.
#pragma once

#include <array>
#include <cstdint>

#include "hal/gpiod/gpio_chip_port.hpp"
#include "hal/gpiod/gpio_config.hpp"
#include "hal/gpiod/monotonic_clock.hpp"
#include "hal/sample_source.hpp"

namespace bodyschema::hal::gpiod {

struct EdgeStats {
  std::uint64_t edges = 0;           ///< events read
  std::uint64_t lost_events = 0;     ///< edges missing between two of the same kind
  std::uint64_t out_of_order = 0;    ///< timestamps older than the line's previous one
  std::uint64_t late_events = 0;     ///< events older than an instant already emitted
  std::uint64_t queue_overflows = 0; ///< a line's pending queue was full (level kept, timing shifted)
};

struct EdgeSourceOptions {
  std::uint32_t idle_end_ms = 0;          ///< end_of_stream after this long without edges; 0: never
  std::int64_t read_timeout_ns = 100'000'000;  ///< read() returns no_data_yet after this
};

class GpioEdgeSource final : public SampleSource {
 public:
  /// Pending levels held per line: latency margin + backlog (in samples) + 2 must fit.
  static constexpr std::size_t kQueueCapacity = 64;
  static constexpr std::size_t kEventBatch = 64;

  explicit GpioEdgeSource(GpioChipPort& port, MonotonicClock& clock = MonotonicClock::system())
      : port_(port), clock_(clock) {}
  ~GpioEdgeSource() = default;

  /// Opens the chip and requests every sensor line. False with last_error() naming the
  /// chip, the line, the cause and the fix.
  bool open(const GpioConfig& config, const EdgeSourceOptions& options = {});

  [[nodiscard]] std::uint16_t sensor_count() const override { return config_.sensor_count; }
  [[nodiscard]] std::uint32_t sample_period_us() const override { return config_.sample_period_us; }
  [[nodiscard]] std::uint8_t adc_bits() const override { return config_.adc_bits; }
  ReadStatus read(SampleFrame& out) override;
  [[nodiscard]] const SourceStats& stats() const override { return stats_; }
  [[nodiscard]] const char* last_error() const override { return error_; }

  [[nodiscard]] const EdgeStats& edge_stats() const { return edge_stats_; }
  /// Kernel time (CLOCK_MONOTONIC ns) of sensor i's latest edge; 0 before the first.
  [[nodiscard]] std::int64_t last_edge_ns(std::size_t sensor) const { return lines_[sensor].last_edge_ns; }
  /// The grid origin t0 (valid once started()).
  [[nodiscard]] std::int64_t t0_ns() const { return t0_ns_; }
  [[nodiscard]] bool started() const { return started_; }

 private:
  struct Pending {
    std::uint64_t instant = 0;  ///< first instant that has this level
    std::uint8_t level = 0;
  };
  struct Line {
    std::array<Pending, kQueueCapacity> queue{};
    std::size_t head = 0, count = 0;
    std::uint8_t level = 0;        ///< at the last emitted instant
    std::uint8_t edge_level = 0;   ///< after the newest event processed
    bool seen_event = false;
    std::int64_t last_edge_ns = 0;
  };

  bool drain(std::int64_t timeout_ns);
  void process(const EdgeEvent& e);
  void emit(SampleFrame& out, std::int64_t now_ns);
  bool fail_port(const char* role);

  GpioChipPort& port_;
  MonotonicClock& clock_;
  GpioConfig config_{};
  EdgeSourceOptions options_{};
  std::array<Line, kMaxSensors> lines_{};
  std::array<EdgeEvent, kEventBatch> batch_{};
  std::int64_t period_ns_ = 0;
  std::int64_t margin_ns_ = 0;
  std::int64_t t0_ns_ = 0;
  std::int64_t opened_ns_ = 0;
  std::int64_t last_activity_ns_ = 0;
  std::uint64_t next_instant_ = 0;
  std::uint64_t missing_until_ = 0;  ///< instants below this are delivered missing (a gap)
  bool started_ = false;
  bool ended_ = false;
  bool failed_ = false;
  SourceStats stats_{};
  EdgeStats edge_stats_{};
  char error_[512] = {};
};

}  // namespace bodyschema::hal::gpiod
