// Smoothed-curve kernels: one evaluation folded into a pair's smoothed curve and the
// peak of the result (SmoothedCorrelation::update, dsp/smoothed_correlation.hpp):
//
//   w(l)  = sd_i * sd_j(l)
//   A(l) += rate * (w(l) * R(l) - A(l))        B(l) += rate * (w(l) - B(l))
//   peak  = the interior local maximum of A / B (l in [1, 2T - 1], neither neighbour
//           above it) that is above every such maximum nearer to d = 0, scanned
//           outward from l = T, the negative lag first at equal distance; "x above y"
//           is A(x) B(y) > A(y) B(x) (cross-multiplied, in float)
//
// The scan's result is defined by its order (cross-multiplied comparisons of floats need
// not be transitive), so every variant visits the candidates in that order and makes the
// same comparisons; the vector variants only find the candidates (the local maxima) a
// vector at a time. Every variant gives bit-identical A, B and peak lag; which one runs is
// chosen once, at run time on x86-64 (the Cortex-M4F and other targets: the scalar one).
//
// Cost: O(2T + 1) per pair evaluation: 8 float operations a lag for A and B (the weight
// 1, A 4, B 3), 4 products and 2 comparisons a lag for the local maxima, one
// cross-multiplied comparison a local maximum for the scan. Memory: none (the AVX2
// variant keeps a bit set of 2 kMaxLag + 1 bits, 264 B, on the stack; longer curves,
// which validate() rejects, would go to the scalar variant).
#pragma once

#include <cstddef>

#include "lag_kernels.hpp"

namespace bodyschema::dsp::detail {

/// Folds R into A and B (lags = 2k + 1 points each, max_lag = k, the point of d = 0;
/// k = T without a lag step, SmoothedCorrelation) and returns the l of the peak, or
/// `lags` when the curve has no interior local maximum.
using SmoothedKernel = std::size_t (*)(float* a, float* b, const float* r,
                                       const float* partner_sd, float sd_i, float rate,
                                       std::size_t lags, std::size_t max_lag);

/// Portable reference variant.
std::size_t smoothed_scalar(float* a, float* b, const float* r, const float* partner_sd,
                            float sd_i, float rate, std::size_t lags, std::size_t max_lag);

/// The variant for `isa`, or nullptr when this build or processor has none.
[[nodiscard]] SmoothedKernel smoothed_kernel_for(Isa isa);

/// The fastest variant this processor runs (selected once, then cached).
[[nodiscard]] SmoothedKernel smoothed_kernel();

}  // namespace bodyschema::dsp::detail
