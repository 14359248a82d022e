// SmoothedCorrelation: a similarity that tells bodies apart (beyond the paper; issue 7).
//
// The paper's similarity (eq. 8) averages R over all lags of one window and smooths
// that number over time (eq. 9). Any per-window score smoothed over time converges to
// its expectation, and for smooth, rectified light signals two independent sensors
// already have a high expected peak; so no threshold separates two robots
// (docs/REPRODUCTION.md, Experiment II). What does: smooth the correlation curve itself
// over time, lag by lag, and take the peak of the smoothed curve. Each window is
// weighted by the product of the two window standard deviations, which is the same as
// smoothing the cross-covariance at every lag and dividing by the smoothed product of
// the standard deviations:
//
//   A_ij(d) <- A_ij(d) + lambda_s (sd_i sd_j(d) R_ij(t, d) - A_ij(d))   (= EMA of w^2 C_ij)
//   B_ij(d) <- B_ij(d) + lambda_s (sd_i sd_j(d)            - B_ij(d))   (= EMA of w^2 sd sd)
//   S_ij    = max_d A_ij(d) / B_ij(d)
//
// with sd = sqrt(w sum x^2 - (sum x)^2) of each window (LagCovariance's spreads). As a
// ratio of two EMAs started at zero it needs no start-up correction: after one
// evaluation S is that window's peak R. Independent signals average towards 0 at every
// lag; signals that keep a consistent delay build a peak that stays. A window with a
// flat sensor is not folded in (the caller skips it, as for eq. 8).
//
// The argmax of A/B over d is a smoothed TDOA too (peak_lag), but it is not used for
// distances: the delay's sign flips whenever the motion reverses.
//
// Coarser lags (EstimatorConfig::similarity_lag_step s): the curve keeps only the points
// d = -k s, ..., 0, ..., k s, k = floor(T / s). The fold is lag by lag, so each point
// kept holds exactly what it holds at s = 1; the peak is searched over the points kept
// (the same rule, on 2k + 1 points), and peak_lag() is in samples, a multiple of s.
//
// Memory, required_bytes(): 2 floats per pair and point, pair_count(n) lag_stride(k)
// 8 bytes, plus one row of the partner's sd, one gathered row of R when s > 1, and a
// float and an int16 per pair. I-a (n 12, T 90): 98,336 B at s = 1, 26,176 B at s = 4;
// II (n 24, T 120): 550,272 B and 143,520 B; n 64, T 90: 2.98 MB and 0.79 MB. Even at
// s = 8 (13,312 B) the estimator is then above the 64 KiB of the I-a microcontroller
// image, which keeps the paper's method (docs/FIRMWARE.md).
// Cost per pair evaluation: O(2k+1): about 14 float operations per point for the fold
// and the local maxima, plus one comparison per local maximum (dsp/src/
// smoothed_kernels.hpp: the scalar definition and its bit-identical AVX2 variant,
// chosen at run time), and at s > 1 one copy per point to gather R; one division per
// point of a partner per reference instant (the partner's standard deviations).
// Not interrupt-safe.
#pragma once

#include <cstddef>
#include <cstdint>
#include <span>

#include "dsp/arena.hpp"
#include "dsp/estimator_config.hpp"
#include "dsp/lag_covariance.hpp"

namespace bodyschema::dsp {

class SmoothedCorrelation {
 public:
  /// k: the curve's points are d = -k s .. k s (s = lag_step, 1 <= s <= max_lag; an
  /// invalid s = 0, which init() and validate() refuse, counts as 1 here so that sizing
  /// a bad configuration cannot divide by zero).
  [[nodiscard]] static constexpr std::size_t half_points(std::size_t max_lag,
                                                         std::size_t lag_step) {
    return lag_step > 0 ? max_lag / lag_step : max_lag;
  }
  [[nodiscard]] static constexpr std::size_t required_bytes(std::size_t sensors,
                                                            std::size_t max_lag,
                                                            std::size_t lag_step = 1) {
    const std::size_t stride = lag_stride(half_points(max_lag, lag_step));
    const std::size_t rows = pair_count(sensors) * stride;
    return 2 * arena_bytes<float>(rows) +                 // A and B per pair and point
           arena_bytes<float>(stride) +                   // the partner's sd_j(d)
           (lag_step > 1 ? arena_bytes<float>(stride) : 0) +  // R(d) at the points
           arena_bytes<float>(pair_count(sensors)) +      // S per pair
           arena_bytes<std::int16_t>(pair_count(sensors));  // peak lag per pair
  }

  /// lag_step: s in [1, max_lag] (EstimatorConfig::similarity_lag_step; the estimator
  /// validates it). False when the arena is too small or s is outside that range.
  bool init(std::size_t sensors, std::size_t max_lag, std::size_t lag_step, float rate,
            Arena& arena);

  /// Folds one evaluation of pair (i, j) into its smoothed curve and returns the new
  /// S_ij. `r` is R(d) of this evaluation (index d + T, 2T + 1 values), `reference_inv`
  /// the reference window's 1 / sd_i, `partner` the partner window it was computed from
  /// (valid, not flat).
  float update(std::size_t i, std::size_t j, std::span<const float> r, float reference_inv,
               const PartnerWindow& partner);

  /// S_ij (0 before the first evaluation).
  [[nodiscard]] float value(std::size_t i, std::size_t j) const {
    return similarity_[pair_index(i, j)];
  }
  /// d at the peak of the smoothed curve (sign as for the TDOA, eq. 3).
  [[nodiscard]] std::int16_t peak_lag(std::size_t i, std::size_t j) const {
    return peak_lag_[pair_index(i, j)];
  }
  /// A(0) / B(0): the smoothed correlation at d = 0 (0 before the first evaluation;
  /// ZeroLagDistance's cue).
  [[nodiscard]] float zero_lag(std::size_t i, std::size_t j) const;
  /// The smoothed curve A(d) / B(d) of pair (i, j) into `out`: points() values, for
  /// d = -k s, ..., k s (at s = 1 all 2T + 1 lags; tools).
  void curve(std::size_t i, std::size_t j, std::span<float> out) const;
  /// 2k + 1: the points of each curve.
  [[nodiscard]] std::size_t points() const { return lags_; }
  /// s: lags between the points.
  [[nodiscard]] std::size_t lag_step() const { return lag_step_; }

 private:
  void prepare_partner(const PartnerWindow& partner);

  std::span<float> numerator_{};
  std::span<float> denominator_{};
  std::span<float> partner_sd_{};
  std::span<float> similarity_{};
  std::span<std::int16_t> peak_lag_{};
  std::span<float> gathered_{};  // R(d) at the points, s > 1 only
  std::size_t lags_ = 0;         // 2k + 1 points
  std::size_t stride_ = 0;
  std::size_t half_ = 0;         // k: the point of d = 0
  std::size_t max_lag_ = 0;      // T: R's index of d = 0
  std::size_t lag_step_ = 1;     // s
  std::size_t first_ = 0;        // T - k s: R's index of point 0 (point l is d = (l - k) s)
  float rate_ = 0.0f;
  std::size_t partner_sensor_ = 0;
  std::int64_t partner_reference_ = -1;
};

}  // namespace bodyschema::dsp
