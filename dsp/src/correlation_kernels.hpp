// Correlation kernels: one pass over a pair's lag sums that gives the whole curve R(d)
// (eq. 1), its peak and TDOA (eqs. 3, 5) and the eq. 8 mean, in the exact arithmetic
// and fixed summation order documented in dsp/cross_correlation.hpp:
//
//   N(l)   = w P(l) - S_i S_j(l)                    exact (double on hosts, int64 else)
//   R(l)   = (float(N(l)) * inv_i) * inv_j(l)
//   peak   = max_l R(l); lag = the l attaining it nearest to T, the smaller l on a tie
//   mean   = (((a0+a1)+(a2+a3))+((a4+a5)+(a6+a7))) / float(2T+1),  a_k = sum_{l%8=k} R(l)
//            accumulated for increasing l
//
// Every variant returns bit-identical R, lag and mean (the peak compares equal; its
// sign when it is zero may differ). Chosen once at run time on x86-64; the Cortex-M4F
// variant (curve_armv7em, inline assembly, about 13.4 instructions per lag) is the only
// one on that target and is tested against curve_scalar on the board
// (tests/target/dsp_kernels_image.cpp).
//
// Cost: O(2T+1) per pair (AVX-512: 8 lags per double step). Memory: none; r must hold
// `lags` floats, rounded up to a multiple of 8 when padded.
#pragma once

#include <cstddef>
#include <cstdint>

#include "dsp/estimator_config.hpp"
#include "dsp/lag_covariance.hpp"
#include "lag_kernels.hpp"

namespace bodyschema::dsp::detail {

struct CurveInput {
  const std::int32_t* sums = nullptr;          ///< P(l), l in [0, lags)
  const std::int32_t* partner_sums = nullptr;  ///< S_j(l)
  const ExactSum* partner_exact_sums = nullptr;  ///< S_j(l) as ExactSum, or nullptr
  const float* partner_inv = nullptr;          ///< inv_j(l)
  std::size_t lags = 0;                        ///< 2T + 1
  std::int32_t window = 0;                     ///< w
  std::int32_t reference_sum = 0;              ///< S_i
  float reference_inv = 0.0f;                  ///< inv_i
  /// sums and partner_sums 0, partner_inv -0 from lags up to the next multiple of 8 (read
  /// by the Cortex-M4F variant instead of finishing the curve one lag at a time).
  bool padded = false;
};

struct CurvePeak {
  float peak = 0.0f;
  std::size_t lag = 0;  ///< l = d + T of the peak
  float mean = 0.0f;
};

using CurveKernel = CurvePeak (*)(const CurveInput& in, float* r);

/// Portable reference variant.
CurvePeak curve_scalar(const CurveInput& in, float* r);

/// The variant for `isa`, or nullptr when this build or processor has none.
[[nodiscard]] CurveKernel curve_kernel_for(Isa isa);

/// The fastest variant this processor runs (selected once, then cached).
[[nodiscard]] CurveKernel curve_kernel();

}  // namespace bodyschema::dsp::detail
