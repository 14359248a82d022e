// Cross-correlation of one pair from its exact sums: R_ij(t, d) (eq. 1), the TDOA
// (eq. 3), the peak value and the paper's similarity (eq. 8).
//
//   N(d)  = w P_ij(d) - S_i S_j(d)          = w^2 C_ij(t, d)          (exact, int64)
//   R(d)  = float(N(d)) * inv_sd_i * inv_sd_j(d)                      (eq. 1)
//
// N is exact and is rounded to float once, so R is reproducible bit for bit on every
// target (the host computes N in double, which holds it exactly; the MCU in int64).
//
// TDOA sign convention: tdoa = argmax_d R(d) (eq. 3). tdoa > 0 means x_i(t) best
// matches x_j(t - tdoa): sensor j saw the change tdoa samples BEFORE sensor i. Ties go
// to the smallest |d|, then to the negative d, so the result is deterministic.
//
// Similarity (eq. 8): the mean of R over the 2T+1 lags, summed in a fixed order
// (8 partial sums by l mod 8, combined pairwise) so that every target rounds alike.
//
// A flat window (zero variance in the reference window or in any shifted window of the
// partner) gives no estimate: valid = false, and nothing else is written.
//
// The curve, its maximum and the eq. 8 lanes are formed in one pass (AVX2 / AVX-512
// variants chosen at run time on x86-64; see dsp/src/correlation_kernels.hpp), then the
// equality bitmap of the maximum gives the tie-broken lag.
// Cost: O(2T+1) per pair (about 190 cycles at 2T+1 = 181 with AVX-512). Memory: the
// caller's scratch of lag_stride(T) floats.
#pragma once

#include <cstddef>
#include <cstdint>
#include <span>

#include "dsp/lag_covariance.hpp"

namespace bodyschema::dsp {

struct PairEstimate {
  bool valid = false;
  std::int16_t tdoa = 0;    ///< Delta T_ij, lag samples (eq. 3)
  float peak = 0.0f;        ///< R_ij(t, Delta T_ij) (eq. 5)
  float similarity = 0.0f;  ///< script-R_ij(t) (eq. 8)
};

/// Evaluates one pair. `sums` are the pair's lag sums (LagCovariance::pair_sums) at
/// the reference instant of `partner`; `r` receives R(d) at index d + T and must hold
/// lag_stride(max_lag) floats (the padding is used as scratch).
PairEstimate correlate(std::span<const std::int32_t> sums, const WindowStats& reference,
                       const PartnerWindow& partner, std::size_t window, std::size_t max_lag,
                       std::span<float> r);

/// The order-fixed eq. 8 mean of `r` (2T+1 values), exposed for tests and references.
float lag_mean(std::span<const float> r);

}  // namespace bodyschema::dsp
