// Lag kernels: the inner loop of the incremental cross-covariance (eq. 2).
//
// For one sensor pair, brings the lag sums forward by `count` samples:
//
//   sums[l] += sum_{k < count} dot2(a[k], b[count - 1 - k + l]),   l in [0, lags)
//
// where dot2(p, q) = lo16(p) lo16(q) + hi16(p) hi16(q) on signed 16-bit halves.
// The caller packs a[k] = (x_i(tau_k), -x_i(tau_k - w)) and b[m] = (x_j(s), x_j(s - w))
// so that one dot2 adds the sample entering the window and removes the one leaving it
// (the SMLAD / PMADDWD instruction does exactly this). All variants are exact integer
// arithmetic and give bit-identical sums; which one runs is chosen once at init.
//
// Cost: lags x count dual multiply-adds. Memory: none.
#pragma once

#include <cstddef>
#include <cstdint>

namespace bodyschema::dsp::detail {

using LagKernel = void (*)(std::int32_t* sums, std::size_t lags, const std::uint32_t* a,
                           std::size_t count, const std::uint32_t* b);

[[nodiscard]] constexpr std::uint32_t pack16(std::int32_t lo, std::int32_t hi) {
  return static_cast<std::uint32_t>(static_cast<std::uint16_t>(lo)) |
         (static_cast<std::uint32_t>(static_cast<std::uint16_t>(hi)) << 16U);
}

[[nodiscard]] constexpr std::int32_t dot2(std::uint32_t p, std::uint32_t q) {
  const auto lo = [](std::uint32_t v) {
    return static_cast<std::int32_t>(static_cast<std::int16_t>(v & 0xFFFFU));
  };
  const auto hi = [](std::uint32_t v) {
    return static_cast<std::int32_t>(static_cast<std::int16_t>(v >> 16U));
  };
  return lo(p) * lo(q) + hi(p) * hi(q);
}

/// Portable reference variant; every other variant must match it bit for bit.
void lag_kernel_scalar(std::int32_t* sums, std::size_t lags, const std::uint32_t* a,
                       std::size_t count, const std::uint32_t* b);

/// The fastest variant this processor runs (chosen at run time on x86-64).
LagKernel select_lag_kernel();

/// Name of the variant select_lag_kernel() returns ("avx2", "sse2", "armv7e-m", "scalar").
const char* lag_kernel_name();

}  // namespace bodyschema::dsp::detail
