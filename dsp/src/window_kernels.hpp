// Window kernels: the per-partner preparation of LagCovariance, from the partner's
// samples newest first (x[m] = x_j(u - m)).
//
//   pack:   packed[m] = pack16(lo[m], hi[m])   (lo = x, hi = x + w)  m < count
//           (pack_reference: pack16(lo[m], -hi[m]), for the reference sensor)
//   stats:  S(l) = sum_{m<w} x[l + m],  Q(l) = sum_{m<w} x[l + m]^2  l < lags
//           sums[l] = S(l),  inv[l] = inverse_spread(w Q(l) - S(l)^2)
//
// S and Q are exact integers (prefix sums, or a running sum one sample at a time), the
// spread is exact in double or int64 and is rounded to float once; so every variant
// gives bit-identical results. Chosen once at run time on x86-64.
//
// Cost: O(count) and O(lags + w); stats does one square root and one division per lag.
// Memory: none.
#pragma once

#include <cstddef>
#include <cstdint>

#include "dsp/lag_covariance.hpp"
#include "lag_kernels.hpp"

namespace bodyschema::dsp::detail {

using PackKernel = void (*)(std::uint32_t* packed, const std::int16_t* lo,
                            const std::int16_t* hi, std::size_t count);
/// Returns the number of flat windows (spread <= 0, inv = 0). x holds lags - 1 + w
/// samples; packed[l] = pack16(x[l], x[l + w]) for l < lags, and at least the low half
/// x[l] for lags <= l < w (the pack kernel's output, which a variant may read instead of
/// x: WindowKernels::stats_from_packed; such a variant reads words up to lags rounded up
/// to 8 and writes sums and inv that far). exact (nullptr when unused) receives the sums
/// as ExactSum; sq_sum0 receives Q(0).
using StatsKernel = std::size_t (*)(std::int32_t* sums, ExactSum* exact, float* inv,
                                    std::int32_t* sq_sum0, const std::int16_t* x,
                                    const std::uint32_t* packed, std::size_t lags,
                                    std::size_t window);
struct WindowKernels {
  PackKernel pack = nullptr;
  /// packed[m] = pack16(lo[m], -hi[m]): the reference words of a catch-up.
  PackKernel pack_reference = nullptr;
  StatsKernel stats = nullptr;
  /// stats reads only `packed` (its raw samples argument may be nullptr).
  bool stats_from_packed = false;
};

/// The variants for `isa` (members nullptr when this build or processor has none).
[[nodiscard]] WindowKernels window_kernels_for(Isa isa);

}  // namespace bodyschema::dsp::detail
