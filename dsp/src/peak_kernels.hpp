// Peak assessment variants (assess_peak, dsp/confident_distance.hpp): the scalar
// definition and, on x86-64 with AVX2, a bit-identical variant chosen once at run time.
// The Cortex-M4F and other targets run the scalar one.
#pragma once

#include <cstddef>
#include <span>

#include "dsp/confident_distance.hpp"
#include "lag_kernels.hpp"

namespace bodyschema::dsp::detail {

/// The portable definition: walks from `best` to each end (see assess_peak).
PeakAssessment assess_peak_scalar(std::span<const float> r, std::size_t best, float dip,
                                  float ratio);

/// The AVX2 variant where this processor runs it, else the scalar one (for tests).
PeakAssessment assess_peak_avx2_for_test(std::span<const float> r, std::size_t best, float dip,
                                         float ratio);

}  // namespace bodyschema::dsp::detail
