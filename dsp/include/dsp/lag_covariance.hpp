// LagCovariance: exact windowed cross-covariance sums for every sensor pair and every
// lag, kept incrementally (the paper's eq. 2, section 2.2).
//
// Reference instant. Lags d in [-T, T] pair x_i(t - m) with x_j(t - m - d); negative lags
// need samples newer than t, so the estimate is made at t = newest - T. Every output of
// the estimator therefore describes the signals T samples (T x sample period) ago:
// 5.76 s at the paper's I-a setting (T = 90, 64 ms).
//
// What is kept, for unordered pairs i < j and l = d + T in [0, 2T]:
//   P_ij[l] = sum_{m=0}^{w-1} x_i(t - m) x_j(t - m - d)           (exact int32)
// with x the centred codes of SampleHistory. Means and variances of each window are
// recomputed exactly from the history when a pair is evaluated (PartnerWindow), so no
// per-sensor state can drift. Every sum is an integer that fits its type (checked by
// validate()), so the incremental sums equal a batch recomputation bit for bit.
//
// Lazy per-pair catch-up. A pair's sums are brought forward only when the pair is used:
// catch_up() applies all samples since its last update at once (at most K). The
// arithmetic is the same as updating every sample (2 multiply-adds per pair, lag and
// sample) but each pair's sums are read and written once per K samples instead of once
// per sample, which is what makes n = 64 fit in cache bandwidth on a host.
//
// Memory (bytes): history n (w + 2T + K) 2 + sums P Ls 4 + P 8 + scratch, with
// P = n(n-1)/2 pairs and Ls = 2T+1 rounded up to 8. required_bytes() is exact.
// Cost: push O(n); prepare_partner O(w + 2T + K); catch_up O((2T+1) K). Not
// interrupt-safe; call from one thread.
#pragma once

#include <cstddef>
#include <cstdint>
#include <span>

#include "dsp/arena.hpp"
#include "dsp/estimator_config.hpp"
#include "dsp/sample_history.hpp"

namespace bodyschema::dsp {

namespace detail {
using LagKernel = void (*)(std::int32_t*, std::size_t, const std::uint32_t*, std::size_t,
                           const std::uint32_t*);
}

/// Index of the unordered pair (i, j), i < j: pairs are ordered by j, then i, so all
/// pairs sharing a partner j are adjacent.
[[nodiscard]] constexpr std::size_t pair_index(std::size_t i, std::size_t j) {
  return j * (j - 1) / 2 + i;
}

/// Lag sums of a pair are stored with this stride (a multiple of 8 for SIMD).
[[nodiscard]] constexpr std::size_t lag_stride(std::size_t max_lag) {
  return (lag_count(max_lag) + 7) / 8 * 8;
}

/// Exact sums of one sensor's window ending at the reference instant.
struct WindowStats {
  std::int32_t sum = 0;       ///< sum x
  std::int32_t sq_sum = 0;    ///< sum x^2
  std::int64_t spread = 0;    ///< w sum x^2 - (sum x)^2 = w^2 C_ii(t, 0)
  float inv_sd = 0.0f;        ///< 1 / sqrt(spread), 0 when the window is flat
};

/// The partner j of a pair, at the current reference instant: its packed history and,
/// for every lag, the exact sums of its shifted window (eq. 1's C_jj(t, d)).
struct PartnerWindow {
  std::size_t sensor = 0;
  std::int64_t reference = 0;        ///< t at which this was built
  bool has_statistics = false;       ///< sums/inv_sd filled (only once the history is full)
  bool flat = false;                 ///< some shifted window has zero variance
  std::span<const std::uint32_t> packed;   ///< newest first: (x_j(u-m), x_j(u-m-w))
  std::span<const std::int32_t> sums;      ///< [l]: sum over the window ending at t - d
  std::span<const float> inv_sd;           ///< [l]: 1 / sqrt(w^2 C_jj(t, d))
};

struct LagCovarianceConfig {
  std::size_t sensors = 0;
  std::size_t window = 0;
  std::size_t max_lag = 0;
  std::size_t every = 0;   ///< K: the most samples a pair may be behind
  std::uint8_t adc_bits = 12;
};

class LagCovariance {
 public:
  /// Stack scratch of the per-pair loops (int16 each, so 128 bytes of stack).
  static constexpr std::size_t kReferenceChunk = 64;

  [[nodiscard]] static constexpr std::size_t required_bytes(const LagCovarianceConfig& c) {
    const std::size_t pairs = pair_count(c.sensors);
    const std::size_t stride = lag_stride(c.max_lag);
    const std::size_t packed_len = 2 * c.max_lag + c.every;
    return SampleHistory::required_bytes(c.sensors,
                                         history_length(c.window, c.max_lag, c.every)) +
           arena_bytes<std::int32_t>(pairs * stride) +           // lag sums
           arena_bytes<std::int64_t>(pairs) +                    // per-pair reference time
           2 * arena_bytes<std::int32_t>(c.sensors) +            // reference-window sums
           arena_bytes<std::int16_t>(packed_len + c.window) +    // partner raw, newest first
           arena_bytes<std::uint32_t>(packed_len) +              // partner packed
           2 * arena_bytes<std::int32_t>(2 * c.max_lag + c.window + 1) +  // prefix sums
           arena_bytes<std::int32_t>(stride) +                   // partner window sums
           arena_bytes<float>(stride) +                          // partner inverse spreads
           arena_bytes<std::uint32_t>(c.every);                  // reference packed samples
  }

  /// Caller has validated the configuration; false when the arena is too small.
  bool init(const LagCovarianceConfig& config, Arena& arena);

  /// Appends one frame; returns the number of codes clamped to full scale. O(n).
  std::size_t push(std::span<const std::uint16_t> codes);

  /// t = newest - T: the instant the sums describe once caught up.
  [[nodiscard]] std::int64_t reference_time() const {
    return history_.newest() - static_cast<std::int64_t>(max_lag_);
  }
  /// True once every window at every lag holds real samples (newest >= w + 2T - 1).
  [[nodiscard]] bool ready() const {
    return history_.newest() >= static_cast<std::int64_t>(window_ + 2 * max_lag_) - 1;
  }

  /// Builds the partner window of sensor j at the current reference instant.
  /// with_statistics: also compute the shifted-window sums (needed to evaluate).
  const PartnerWindow& prepare_partner(std::size_t j, bool with_statistics);
  [[nodiscard]] const PartnerWindow& partner() const { return partner_; }

  /// Brings pair (i, j) to the current reference instant; prepare_partner(j) first.
  /// At most K samples may be pending (the estimator's schedule guarantees it).
  void catch_up(std::size_t i, std::size_t j);

  /// Brings every pair forward (tests and tools; O(pairs x lags x pending)).
  void sync_all();

  /// Window of sensor i ending at the reference instant.
  [[nodiscard]] WindowStats reference_window(std::size_t i) const;

  /// Lag sums of pair (i, j), index l = d + T; current after catch_up(i, j).
  [[nodiscard]] std::span<const std::int32_t> pair_sums(std::size_t i, std::size_t j) const {
    return {sums_.data() + pair_index(i, j) * stride_, lag_count(max_lag_)};
  }
  [[nodiscard]] std::int64_t pair_reference(std::size_t i, std::size_t j) const {
    return synced_[pair_index(i, j)];
  }

  [[nodiscard]] const SampleHistory& history() const { return history_; }
  [[nodiscard]] std::size_t window() const { return window_; }
  [[nodiscard]] std::size_t max_lag() const { return max_lag_; }
  [[nodiscard]] std::size_t sensors() const { return history_.sensors(); }

 private:
  SampleHistory history_;
  std::span<std::int32_t> sums_{};
  std::span<std::int64_t> synced_{};
  std::span<std::int32_t> reference_sum_{};     // per sensor: sum x over the window ending at t
  std::span<std::int32_t> reference_sq_sum_{};  // per sensor: sum x^2, same window
  std::span<std::int16_t> partner_raw_{};
  std::span<std::int32_t> prefix_{};
  std::span<std::int32_t> prefix_sq_{};
  std::span<std::uint32_t> partner_packed_{};
  std::span<std::int32_t> partner_sums_{};
  std::span<float> partner_inv_sd_{};
  std::span<std::uint32_t> reference_packed_{};
  PartnerWindow partner_{};
  detail::LagKernel kernel_ = nullptr;
  std::size_t window_ = 0;
  std::size_t max_lag_ = 0;
  std::size_t every_ = 0;
  std::size_t stride_ = 0;
};

/// 1 / sqrt(spread) in float, 0 for a flat window. One definition, so the reference
/// and the core round identically.
[[nodiscard]] float inverse_spread(std::int64_t spread);

}  // namespace bodyschema::dsp
