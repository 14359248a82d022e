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
// recomputed exactly from the history when a pair is evaluated (PartnerWindow), or taken
// from the window cache, which holds the same exact integers; so no per-sensor state can
// drift. Every sum is an integer that fits its type (checked by validate()), so the
// incremental sums equal a batch recomputation bit for bit.
//
// Lazy per-pair catch-up. A pair's sums are brought forward only when the pair is used:
// catch_up() applies all samples since its last update at once (at most K). The
// arithmetic is the same as updating every sample (2 multiply-adds per pair, lag and
// sample) but each pair's sums are read and written once per K samples instead of once
// per sample, which is what makes n = 64 fit in cache bandwidth on a host.
// catch_up_run() does a run of pairs sharing partner j together, up to kCatchUpGroup at
// a time, so every load of the partner's samples feeds several pairs.
//
// Window cache (LagCovarianceConfig::window_cache, off by default). push() also appends,
// for every sensor, the sums and 1 / sqrt(spread) of the window ending at the newest
// sample to a ring of the last 2T + 1 (one square root per sensor and sample, each slot
// stored twice so the last 2T + 1 are always contiguous); prepare_partner() then points
// the partner window there instead of recomputing 2T + 1 windows and square roots. On
// AVX-512 hosts, a partner used by kShiftedRun (8) or more pairs of a slice also gets K
// copies of its samples shifted by 0 .. K - 1 words, so the kernel loads them aligned
// (from n = 17 on at K = 10; below, no run is that long). The reference windows' inverse
// spreads are read from the ring (the slot of t = u - T) instead of computed again. With the
// cache push() packs each sensor's catch-up words once instead of once per pair (on
// x86-64 it always does: kReferenceRing). Results are identical with and without it. On
// the Cortex-M4F the cache's partner windows are not padded past 2T + 1, so its curve
// kernel takes its chunked path there (the images run without the cache).
//
// Memory (bytes): history n (w + 2T + K) 2 + sums P Ls 4 + P 8 + partner scratch about
// (w + 2T + K) 2 (not on the Cortex-M4F: kPartnerRaw) + (2T + K + 4) 4 + (Ls + 4) 16,
// with P = n(n-1)/2 pairs and Ls = 2T+1 rounded up to 8 (the 4 extra slots let a partner
// slide; kPartnerSlack); on x86-64 hosts also the reference ring, n 2K 4, and without the
// cache the reference inverse spreads, n 4 (kReferenceRing). The window cache adds
// cache_bytes(): on x86-64 n 2 (2T + 1) 16 (sums, exact sums, inverse spreads, each slot
// twice) + K (2T + 16) 4 for the shifted rows, less the n 4 of the reference inverse
// spreads it replaces (docs/DESIGN.md's memory table has it for each configuration).
// required_bytes() is exact.
// Cost: push O(n) (plus n square roots: the newest windows' with the cache, on x86-64
// the reference windows' without it); prepare_partner O(w + 2T + K)
// (2T + 1 square roots without the cache); catch_up O((2T+1) K). Not interrupt-safe;
// call from one thread.
#pragma once

#include <cstddef>
#include <cstdint>
#include <span>

#include "dsp/arena.hpp"
#include "dsp/estimator_config.hpp"
#include "dsp/sample_history.hpp"

namespace bodyschema::dsp {

/// Index of the unordered pair (i, j), i < j: pairs are ordered by j, then i, so all
/// pairs sharing a partner j are adjacent.
[[nodiscard]] constexpr std::size_t pair_index(std::size_t i, std::size_t j) {
  return j * (j - 1) / 2 + i;
}

/// Lag sums of a pair are stored with this stride (a multiple of 8 for SIMD).
[[nodiscard]] constexpr std::size_t lag_stride(std::size_t max_lag) {
  return (lag_count(max_lag) + 7) / 8 * 8;
}

/// Where a hardware double unit exists, correlate() forms w P - S_i S_j exactly in double
/// (it vectorises); the partner's window sums are then kept in double too, converted once
/// per partner instead of once per pair. Elsewhere the arithmetic is int64.
#if defined(__x86_64__) || defined(__aarch64__)
inline constexpr bool kExactSums = true;
using ExactSum = double;
#else
inline constexpr bool kExactSums = false;
using ExactSum = std::int32_t;
#endif

/// The x86-64 lag kernels load the partner's packed words 64-byte aligned, so there they
/// are packed afresh for every partner; elsewhere they slide with the partner's window
/// statistics (LagCovariance::prepare_partner).
#if defined(__x86_64__)
inline constexpr bool kSlidePackedPartner = false;
#else
inline constexpr bool kSlidePackedPartner = true;
#endif

/// On x86-64 push() packs every sensor's catch-up words once per sample into a ring
/// (2 K words per sensor) instead of once per pair and catch-up, as the window cache
/// does everywhere; the Cortex-M4 packs them per pair (in assembly) and saves the RAM.
#if defined(__x86_64__)
inline constexpr bool kReferenceRing = true;
#else
inline constexpr bool kReferenceRing = false;
#endif

/// The Cortex-M4F window statistics read the partner's packed words only; elsewhere they
/// read a newest-first copy of its raw samples, kept for that (w + 2T + K samples).
#if defined(__ARM_FEATURE_DSP) && defined(__ARM_FP)
inline constexpr bool kPartnerRaw = false;
#else
inline constexpr bool kPartnerRaw = true;
#endif

/// On the Cortex-M4F the curve kernel runs its last, partial block of 8 lags through the
/// block loop when the inputs past 2T + 1 (up to lag_stride) are neutral: the pair sums
/// there are 0 (the lag kernel never writes them), and prepare_partner writes S_j = 0 and
/// inv_j = -0 there (PartnerWindow::padded), so that R = -0.
#if defined(__ARM_FEATURE_DSP) && defined(__ARM_FP)
inline constexpr bool kPaddedPartner = true;
#else
inline constexpr bool kPaddedPartner = false;
#endif

namespace detail {
using LagKernel = void (*)(std::int32_t*, std::size_t, const std::uint32_t*, std::size_t,
                           const std::uint32_t*);
using LagGroupKernel = void (*)(std::int32_t* const*, const std::uint32_t* const*, std::size_t,
                                std::size_t, std::size_t, const std::uint32_t*);
using ShiftedLagKernel = void (*)(std::int32_t* const*, const std::uint32_t* const*, std::size_t,
                                  std::size_t, std::size_t, const std::uint32_t*, std::size_t);
using ShiftBuilder = void (*)(std::uint32_t*, std::size_t, std::size_t, const std::uint32_t*);
using PackKernel = void (*)(std::uint32_t*, const std::int16_t*, const std::int16_t*,
                            std::size_t);
using StatsKernel = std::size_t (*)(std::int32_t*, ExactSum*, float*, std::int32_t*,
                                    const std::int16_t*, const std::uint32_t*, std::size_t,
                                    std::size_t);
}  // namespace detail

/// Exact sums of one sensor's window ending at the reference instant.
struct WindowStats {
  std::int32_t sum = 0;       ///< sum x
  std::int32_t sq_sum = 0;    ///< sum x^2
  std::int64_t spread = 0;    ///< w sum x^2 - (sum x)^2 = w^2 C_ii(t, 0)
  float inv_sd = 0.0f;        ///< 1 / sqrt(spread), 0 when the window is flat
};

/// The partner j of a pair, at the current reference instant: its packed history and,
/// for every lag, the exact sums of its shifted window (eq. 1's C_jj(t, d)). The spans
/// point into LagCovariance's own buffers (with the window cache, into its rings): valid
/// until the next push() or prepare_partner().
struct PartnerWindow {
  std::size_t sensor = 0;
  std::int64_t reference = 0;        ///< t at which this was built
  bool has_statistics = false;       ///< sums/inv_sd filled (only once the history is full)
  bool flat = false;                 ///< some shifted window has zero variance
  bool padded = false;  ///< sums 0, inv_sd -0 from 2T + 1 to lag_stride (kPaddedPartner)
  std::span<const std::uint32_t> packed;   ///< newest first: (x_j(u-m), x_j(u-m-w))
  std::span<const std::int32_t> sums;      ///< [l]: sum over the window ending at t - d
  std::span<const ExactSum> exact_sums;    ///< the same as ExactSum, when kExactSums (or empty)
  std::span<const float> inv_sd;           ///< [l]: 1 / sqrt(w^2 C_jj(t, d))
};

struct LagCovarianceConfig {
  std::size_t sensors = 0;
  std::size_t window = 0;
  std::size_t max_lag = 0;
  std::size_t every = 0;   ///< K: the most samples a pair may be behind
  std::uint8_t adc_bits = 12;
  bool window_cache = false;  ///< trade memory for speed; identical results (see below)
};

class LagCovariance {
 public:
  /// Pairs caught up together by catch_up_run() (they share each partner load).
  static constexpr std::size_t kCatchUpGroup = 4;
  /// Partner statistics slid forward in place (see prepare_partner) before a rebuild.
  static constexpr std::size_t kPartnerSlack = 4;
  /// With the window cache, a run of at least this many pairs sharing a partner gets the
  /// shifted rows (AVX-512); shorter runs read the partner's words unaligned, which
  /// measured faster (docs/BENCHMARKS.md, session 9).
  static constexpr std::size_t kShiftedRun = 8;

  /// Bytes the window cache adds (0 without it): the ring of window statistics and the
  /// shifted partner rows.
  [[nodiscard]] static constexpr std::size_t cache_bytes(const LagCovarianceConfig& c) {
    if (!c.window_cache) {
      return 0;
    }
    const std::size_t ends = lag_count(c.max_lag);
    return arena_bytes<std::int32_t>(2 * c.sensors * ends) +  // ring: window sums (twice)
           arena_bytes<ExactSum>(kExactSums ? 2 * c.sensors * ends : 0) +  // the same, exact
           arena_bytes<float>(2 * c.sensors * ends) +         // ring: inverse spreads
           arena_bytes<float>(c.sensors) +                    // newest inverse spreads
           3 * arena_bytes<std::int32_t>(c.sensors) +         // newest-window sums, flat count
           (kReferenceRing ? 0 : reference_ring_bytes(c)) +   // packed reference samples
           arena_bytes<std::uint32_t>(c.every * shifted_stride(c.max_lag) + 16);  // rows
  }

  /// Bytes of the ring of packed reference samples (kReferenceRing or the window cache).
  [[nodiscard]] static constexpr std::size_t reference_ring_bytes(const LagCovarianceConfig& c) {
    return arena_bytes<std::uint32_t>(2 * c.every * c.sensors);
  }

  /// Words per shifted partner row: 2T + 1 rounded up to 16.
  [[nodiscard]] static constexpr std::size_t shifted_stride(std::size_t max_lag) {
    return (lag_count(max_lag) + 15) / 16 * 16;
  }

  /// Partner words kept: the packed samples, padded for the shifted rows' whole-line reads.
  [[nodiscard]] static constexpr std::size_t packed_words(const LagCovarianceConfig& c) {
    const std::size_t rows = c.every + shifted_stride(c.max_lag) + 16;
    return c.window_cache && rows > packed_length(c) ? rows : packed_length(c);
  }

  /// Words in front of the partner's packed words, for sliding them (see prepare_partner).
  [[nodiscard]] static constexpr std::size_t packed_slack_words() {
    return kSlidePackedPartner ? kPartnerSlack : 0;
  }

  /// Partner words packed: what a catch-up can read, 2T lags plus K pending samples; and
  /// without the raw copy (kPartnerRaw) at least w, for the first window's statistics,
  /// and lag_stride(T), for their last block of 8 lags.
  [[nodiscard]] static constexpr std::size_t packed_length(const LagCovarianceConfig& c) {
    const std::size_t catch_up = 2 * c.max_lag + c.every;
    if (kPartnerRaw) return catch_up;
    const std::size_t stats = c.window > lag_stride(c.max_lag) ? c.window : lag_stride(c.max_lag);
    return stats > catch_up ? stats : catch_up;
  }

  [[nodiscard]] static constexpr std::size_t required_bytes(const LagCovarianceConfig& c) {
    const std::size_t pairs = pair_count(c.sensors);
    const std::size_t stride = lag_stride(c.max_lag);
    const std::size_t depth = history_length(c.window, c.max_lag, c.every);
    return cache_bytes(c) +
           (kReferenceRing ? reference_ring_bytes(c) : 0) +
           // reference inverse spreads (the cache holds them already)
           arena_bytes<float>(kReferenceRing && !c.window_cache ? c.sensors : 0) +
           SampleHistory::required_bytes(c.sensors, depth) +
           arena_bytes<std::int32_t>(pairs * stride) +              // lag sums
           arena_bytes<std::int64_t>(pairs) +                       // per-pair reference time
           2 * arena_bytes<std::int32_t>(c.sensors) +               // reference-window sums
           arena_bytes<std::int16_t>(kPartnerRaw ? depth : 0) +     // partner raw, newest first
           arena_bytes<std::uint32_t>(packed_words(c) + 8 + packed_slack_words()) +  // partner
                                                                    // packed, 64-aligned
           arena_bytes<std::int32_t>(stride + kPartnerSlack) +      // partner window sums
           arena_bytes<ExactSum>(kExactSums ? stride + kPartnerSlack : 0) +  // the same, exact
           arena_bytes<float>(stride + kPartnerSlack) +             // partner inverse spreads
           arena_bytes<std::uint32_t>(kCatchUpGroup * c.every);     // reference packed samples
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
  /// The same partner one sample later (the schedule's slices often end and start with
  /// the same j) keeps 2T of its 2T + 1 window statistics: they describe the windows
  /// ending at u - l, and only the newest window is new (O(w) instead of O(w + 2T)).
  const PartnerWindow& prepare_partner(std::size_t j, bool with_statistics);
  [[nodiscard]] const PartnerWindow& partner() const { return partner_; }

  /// Brings pair (i, j) to the current reference instant; prepare_partner(j) first.
  /// At most K samples may be pending (the estimator's schedule guarantees it).
  void catch_up(std::size_t i, std::size_t j) { catch_up_run(i, i + 1, j); }
  /// catch_up(i, j) for every i in [first, last), first < last <= j; faster than one
  /// call per pair.
  void catch_up_run(std::size_t first, std::size_t last, std::size_t j);

  /// Brings every pair forward (tests and tools; O(pairs x lags x pending)).
  void sync_all();

  /// Window of sensor i ending at the reference instant.
  [[nodiscard]] WindowStats reference_window(std::size_t i) const;
  /// Its spread alone, w sum x^2 - (sum x)^2 (0: flat), without the inverse. O(1).
  [[nodiscard]] std::int64_t reference_spread(std::size_t i) const {
    return static_cast<std::int64_t>(window_) * reference_sq_sum_[i] -
           std::int64_t{reference_sum_[i]} * reference_sum_[i];
  }

  /// Its sum x alone (reference_window(i).sum). O(1).
  [[nodiscard]] std::int32_t reference_sum(std::size_t i) const { return reference_sum_[i]; }
  /// reference_window(i).inv_sd, given spread = reference_spread(i).
  [[nodiscard]] float reference_inv_sd(std::size_t i, std::int64_t spread) const;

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
  // The reference words of pair (i, j)'s `pending` samples into a (every_ words).
  void pack_reference_words(std::uint32_t* a, std::size_t i, std::size_t pending) const;
#if defined(__ARM_FEATURE_DSP)
  // catch_up_run without the window cache, pair by pair.
  void catch_up_each(std::size_t first, std::size_t last, std::size_t j);
#endif

  SampleHistory history_;
  std::span<std::int32_t> sums_{};
  std::span<std::int64_t> synced_{};
  std::span<std::int32_t> reference_sum_{};     // per sensor: sum x over the window ending at t
  std::span<std::int32_t> reference_sq_sum_{};  // per sensor: sum x^2, same window
  std::span<float> reference_inv_{};  // kReferenceRing without the cache: 1 / sqrt(spread)
  std::span<std::int16_t> partner_raw_{};
  std::span<std::uint32_t> partner_packed_{};
  std::span<std::int32_t> partner_sums_{};
  std::span<ExactSum> partner_exact_sums_{};
  std::span<float> partner_inv_sd_{};
  std::size_t partner_offset_ = 0;  // partner_{sums,exact_sums,inv_sd}_ start here
  std::size_t partner_flat_ = 0;    // flat windows among the partner's 2T + 1
  std::int32_t partner_sq_sum0_ = 0;  // sum x^2 of the partner's newest window (l = 0)
  std::size_t packed_length_ = 0;   // packed_length(config)
  bool partner_ready_ = false;      // partner_ describes partner_.sensor at partner_.reference
  std::span<std::uint32_t> reference_packed_{};
  PartnerWindow partner_{};
  // Window cache (config.window_cache): per sensor, the statistics of the windows ending
  // at u - l for l in [0, 2T], newest first from ring_head_; and K copies of the
  // partner's packed samples shifted by 0 .. K-1 words, so the kernel loads aligned.
  std::span<std::int32_t> ring_sums_{};  // per sensor 2 (2T + 1): each slot twice
  std::span<ExactSum> ring_exact_{};     // the same as ExactSum (kExactSums)
  std::span<float> ring_inv_sd_{};
  std::span<float> newest_inv_{};        // per sensor, this sample's (scratch)
  std::span<std::int32_t> newest_sum_{};
  std::span<std::int32_t> newest_sq_sum_{};
  std::span<std::uint32_t> ring_flat_{};  // per sensor: flat windows among the 2T + 1
  // Per sensor, the catch-up words (x(t - r), -x(t - r - w)) of the last K reference
  // instants, newest first from reference_head_, written twice (slots s and s + K) so
  // that any K of them are contiguous.
  std::span<std::uint32_t> reference_ring_{};
  std::size_t reference_head_ = 0;
  bool shifted_ready_ = false;            // shifted_ holds the current partner
  std::span<std::uint32_t> shifted_{};
  std::size_t ring_head_ = 0;
  detail::LagGroupKernel kernel_ = nullptr;
  detail::LagKernel pair_kernel_ = nullptr;  // one pair: catch_up_each (Cortex-M4)
  detail::ShiftedLagKernel shifted_kernel_ = nullptr;
  detail::ShiftBuilder shift_builder_ = nullptr;
  detail::PackKernel pack_ = nullptr;
  detail::PackKernel pack_reference_ = nullptr;  // (lo, -hi): the catch-up's reference words
  detail::StatsKernel stats_ = nullptr;
  std::size_t window_ = 0;
  std::size_t max_lag_ = 0;
  std::size_t every_ = 0;
  std::size_t stride_ = 0;
};

/// 1 / sqrt(spread) in float, 0 for a flat window. One definition, so the reference
/// and the core round identically.
[[nodiscard]] float inverse_spread(std::int64_t spread);

inline float LagCovariance::reference_inv_sd(std::size_t i, std::int64_t spread) const {
  if (kReferenceRing && !reference_inv_.empty()) {
    return reference_inv_[i];  // push() inverted every sensor's spread, a vector at a time
  }
  // With the cache there is no reference_inv_: the ring has the same floats.
  if (!ring_inv_sd_.empty()) {
    // The reference window ends at t = u - T: ring slot head + T, already inverted.
    return ring_inv_sd_[2 * lag_count(max_lag_) * i + ring_head_ + max_lag_];
  }
  return inverse_spread(spread);
}

}  // namespace bodyschema::dsp
