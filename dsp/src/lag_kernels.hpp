// Lag kernels: the inner loop of the incremental cross-covariance (eq. 2).
//
// For one sensor pair, brings the lag sums forward by `count` samples:
//
//   sums[l] += sum_{r < count} dot2(a[r], b[l + r])   (mod 2^32),   l in [0, lags)
//
// where dot2(p, q) = lo16(p) lo16(q) + hi16(p) hi16(q) on signed 16-bit halves.
// The caller packs, newest sample first, a[r] = (x_i(t - r), -x_i(t - r - w)) and
// b[m] = (x_j(u - m), x_j(u - m - w)) with u = t + T, so that one dot2 adds the sample
// entering the window and removes the one leaving it (the SMLAD / PMADDWD / VPDPWSSD
// instruction does exactly this). The arithmetic is modulo 2^32 in every variant, so
// the order of the terms does not matter and the result is the exact sum whenever it
// fits int32 (validate() guarantees it for the final sums). All variants give
// bit-identical sums; which one runs is chosen once, at run time on x86-64.
//
// Cost: lags x count dual multiply-adds (AVX-512 VNNI: 16 lags per instruction).
// Memory: none. Reads b[0 .. lags + count - 2]; masked loads never touch beyond it.
#pragma once

#include <cstddef>
#include <cstdint>

namespace bodyschema::dsp::detail {

using LagKernel = void (*)(std::int32_t* sums, std::size_t lags, const std::uint32_t* a,
                           std::size_t count, const std::uint32_t* b);

/// Several pairs sharing partner b and pending count at once (each b load feeds every
/// pair): sums[p], a[p] for p < pairs, pairs <= kMaxGroup. Same result as one call of
/// LagKernel per pair.
using LagGroupKernel = void (*)(std::int32_t* const* sums, const std::uint32_t* const* a,
                                std::size_t pairs, std::size_t lags, std::size_t count,
                                const std::uint32_t* b);
inline constexpr std::size_t kMaxGroup = 4;

/// The group update (pairs <= kMaxGroup) from copies of b already shifted and aligned:
/// row r of `shifted`
/// (stride words apart) holds b[m + r] for m < stride, stride >= lags rounded up to 16
/// and 64-byte aligned rows; count <= the rows built. Aligned loads only.
using ShiftedLagKernel = void (*)(std::int32_t* const* sums, const std::uint32_t* const* a,
                                  std::size_t pairs, std::size_t lags, std::size_t count,
                                  const std::uint32_t* shifted, std::size_t stride);

/// Builds the rows of `shifted` (see ShiftedLagKernel) from b: b 64-byte aligned and
/// readable for rows + stride + 16 words (words past the data only reach lanes past the
/// lags, which the kernel never stores).
using ShiftBuilder = void (*)(std::uint32_t* shifted, std::size_t rows, std::size_t stride,
                              const std::uint32_t* b);

[[nodiscard]] constexpr std::uint32_t pack16(std::int32_t lo, std::int32_t hi) {
  return static_cast<std::uint32_t>(static_cast<std::uint16_t>(lo)) |
         (static_cast<std::uint32_t>(static_cast<std::uint16_t>(hi)) << 16U);
}

#if defined(__ARM_FEATURE_DSP)
/// Two words' low halves side by side (PKHBT): lo2's in the low half, hi2's in the high
/// one. (The compiler writes these as UXTH/AND + ORR: two instructions each.)
[[gnu::always_inline]] inline std::uint32_t low_halves(std::uint32_t lo2, std::uint32_t hi2) {
  std::uint32_t v;
  __asm__("pkhbt %0, %1, %2, lsl #16" : "=r"(v) : "r"(lo2), "r"(hi2));
  return v;
}
/// Their high halves side by side (PKHTB).
[[gnu::always_inline]] inline std::uint32_t high_halves(std::uint32_t lo2, std::uint32_t hi2) {
  std::uint32_t v;
  __asm__("pkhtb %0, %1, %2, asr #16" : "=r"(v) : "r"(hi2), "r"(lo2));
  return v;
}
#endif

[[nodiscard]] constexpr std::int32_t dot2(std::uint32_t p, std::uint32_t q) {
  const auto lo = [](std::uint32_t v) {
    return static_cast<std::int32_t>(static_cast<std::int16_t>(v & 0xFFFFU));
  };
  const auto hi = [](std::uint32_t v) {
    return static_cast<std::int32_t>(static_cast<std::int16_t>(v >> 16U));
  };
  return lo(p) * lo(q) + hi(p) * hi(q);
}

/// Instruction-set level of the kernels in use. x86-64 levels are detected at run time;
/// avx512 means AVX-512 F, BW, DQ, VL and VNNI.
enum class Isa : std::uint8_t { scalar, armv7em, sse2, avx2, avx512 };

/// The best level this processor runs (cached after the first call).
[[nodiscard]] Isa detected_isa();
[[nodiscard]] const char* isa_name(Isa isa);

/// Portable reference variant; every other variant must match it bit for bit.
void lag_kernel_scalar(std::int32_t* sums, std::size_t lags, const std::uint32_t* a,
                       std::size_t count, const std::uint32_t* b);

/// The variant for `isa`, or nullptr when this build or processor has none (tests use
/// this to check every variant the machine runs against the scalar one).
[[nodiscard]] LagKernel lag_kernel_for(Isa isa);

/// The group variant for `isa`, or nullptr when this build or processor has none.
[[nodiscard]] LagGroupKernel lag_group_kernel_for(Isa isa);

/// The shifted-copy pair, or nullptrs where it does not pay (only AVX-512 has one).
struct ShiftedKernels {
  ShiftBuilder build = nullptr;
  ShiftedLagKernel kernel = nullptr;
};
[[nodiscard]] ShiftedKernels shifted_kernels_for(Isa isa);

/// The fastest variant this processor runs.
LagKernel select_lag_kernel();

/// Name of the variant select_lag_kernel() returns ("avx512", "avx2", "sse2",
/// "armv7e-m", "scalar").
const char* lag_kernel_name();

}  // namespace bodyschema::dsp::detail
