#include "lag_kernels.hpp"

#if defined(__x86_64__)
#include <immintrin.h>
#endif
#if defined(__ARM_FEATURE_DSP)
#include <arm_acle.h>
#endif

namespace bodyschema::dsp::detail {

void lag_kernel_scalar(std::int32_t* sums, std::size_t lags, const std::uint32_t* a,
                       std::size_t count, const std::uint32_t* b) {
  for (std::size_t l = 0; l < lags; ++l) {
    std::int32_t acc = sums[l];
    for (std::size_t k = 0; k < count; ++k) {
      acc += dot2(a[k], b[count - 1 - k + l]);
    }
    sums[l] = acc;
  }
}

namespace {

#if defined(__x86_64__)
// PMADDWD on 4 lags at once; SSE2 is part of the x86-64 baseline.
void lag_kernel_sse2(std::int32_t* sums, std::size_t lags, const std::uint32_t* a,
                     std::size_t count, const std::uint32_t* b) {
  std::size_t l = 0;
  for (; l + 4 <= lags; l += 4) {
    __m128i acc = _mm_loadu_si128(reinterpret_cast<const __m128i*>(sums + l));
    for (std::size_t k = 0; k < count; ++k) {
      const __m128i ak = _mm_set1_epi32(static_cast<int>(a[k]));
      const __m128i bk =
          _mm_loadu_si128(reinterpret_cast<const __m128i*>(b + (count - 1 - k) + l));
      acc = _mm_add_epi32(acc, _mm_madd_epi16(ak, bk));
    }
    _mm_storeu_si128(reinterpret_cast<__m128i*>(sums + l), acc);
  }
  lag_kernel_scalar(sums + l, lags - l, a, count, b + l);
}

__attribute__((target("avx2"))) void lag_kernel_avx2(std::int32_t* sums, std::size_t lags,
                                                     const std::uint32_t* a, std::size_t count,
                                                     const std::uint32_t* b) {
  std::size_t l = 0;
  // Two independent accumulators per iteration hide the add latency.
  for (; l + 16 <= lags; l += 16) {
    __m256i acc0 = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(sums + l));
    __m256i acc1 = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(sums + l + 8));
    for (std::size_t k = 0; k < count; ++k) {
      const __m256i ak = _mm256_set1_epi32(static_cast<int>(a[k]));
      const std::uint32_t* bk = b + (count - 1 - k) + l;
      acc0 = _mm256_add_epi32(
          acc0, _mm256_madd_epi16(ak, _mm256_loadu_si256(reinterpret_cast<const __m256i*>(bk))));
      acc1 = _mm256_add_epi32(
          acc1,
          _mm256_madd_epi16(ak, _mm256_loadu_si256(reinterpret_cast<const __m256i*>(bk + 8))));
    }
    _mm256_storeu_si256(reinterpret_cast<__m256i*>(sums + l), acc0);
    _mm256_storeu_si256(reinterpret_cast<__m256i*>(sums + l + 8), acc1);
  }
  lag_kernel_sse2(sums + l, lags - l, a, count, b + l);
}
#endif

#if defined(__ARM_FEATURE_DSP)
// Cortex-M4/M7: one SMLAD per lag and sample does both halves of the update.
void lag_kernel_armv7em(std::int32_t* sums, std::size_t lags, const std::uint32_t* a,
                        std::size_t count, const std::uint32_t* b) {
  for (std::size_t l = 0; l < lags; ++l) {
    std::int32_t acc = sums[l];
    const std::uint32_t* bl = b + (count - 1) + l;
    for (std::size_t k = 0; k < count; ++k) {
      acc = __smlad(static_cast<std::int32_t>(a[k]),
                    static_cast<std::int32_t>(bl[-static_cast<std::ptrdiff_t>(k)]), acc);
    }
    sums[l] = acc;
  }
}
#endif

}  // namespace

LagKernel select_lag_kernel() {
#if defined(__x86_64__)
  if (__builtin_cpu_supports("avx2")) {
    return lag_kernel_avx2;
  }
  return lag_kernel_sse2;
#elif defined(__ARM_FEATURE_DSP)
  return lag_kernel_armv7em;
#else
  return lag_kernel_scalar;
#endif
}

const char* lag_kernel_name() {
#if defined(__x86_64__)
  return __builtin_cpu_supports("avx2") ? "avx2" : "sse2";
#elif defined(__ARM_FEATURE_DSP)
  return "armv7e-m";
#else
  return "scalar";
#endif
}

}  // namespace bodyschema::dsp::detail
