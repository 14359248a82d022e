#include "lag_kernels.hpp"

#if defined(__x86_64__)
#include <immintrin.h>
#endif
#if defined(__ARM_FEATURE_DSP)
#include <arm_acle.h>
#endif

namespace bodyschema::dsp::detail {

Isa detected_isa() {
#if defined(__x86_64__)
  // Called from init(), never from an ifunc resolver, but the builtin needs this when a
  // static constructor gets here first.
  static const Isa isa = [] {
    __builtin_cpu_init();
    if (__builtin_cpu_supports("avx512f") && __builtin_cpu_supports("avx512bw") &&
        __builtin_cpu_supports("avx512dq") && __builtin_cpu_supports("avx512vl") &&
        __builtin_cpu_supports("avx512vnni")) {
      return Isa::avx512;
    }
    if (__builtin_cpu_supports("avx2")) {
      return Isa::avx2;
    }
    return Isa::sse2;
  }();
  return isa;
#elif defined(__ARM_FEATURE_DSP)
  return Isa::armv7em;
#else
  return Isa::scalar;
#endif
}

const char* isa_name(Isa isa) {
  switch (isa) {
    case Isa::avx512:
      return "avx512";
    case Isa::avx2:
      return "avx2";
    case Isa::sse2:
      return "sse2";
    case Isa::armv7em:
      return "armv7e-m";
    case Isa::scalar:
      break;
  }
  return "scalar";
}

void lag_kernel_scalar(std::int32_t* sums, std::size_t lags, const std::uint32_t* a,
                       std::size_t count, const std::uint32_t* b) {
  for (std::size_t l = 0; l < lags; ++l) {
    // Unsigned: partial sums of newest-first terms need not fit int32; the total does.
    auto acc = static_cast<std::uint32_t>(sums[l]);
    for (std::size_t r = 0; r < count; ++r) {
      acc += static_cast<std::uint32_t>(dot2(a[r], b[l + r]));
    }
    sums[l] = static_cast<std::int32_t>(acc);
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
    for (std::size_t r = 0; r < count; ++r) {
      const __m128i ar = _mm_set1_epi32(static_cast<int>(a[r]));
      const __m128i br = _mm_loadu_si128(reinterpret_cast<const __m128i*>(b + l + r));
      acc = _mm_add_epi32(acc, _mm_madd_epi16(ar, br));
    }
    _mm_storeu_si128(reinterpret_cast<__m128i*>(sums + l), acc);
  }
  lag_kernel_scalar(sums + l, lags - l, a, count, b + l);
}

// A group of kBlocks x 8 lags kept in registers while all `count` samples are applied.
// The last block of a tail group is masked: masked-off lanes are neither read nor written.
template <bool kMasked>
__attribute__((target("avx2"), always_inline)) inline __m256i load_avx2(const void* p,
                                                                        __m256i mask) {
  if constexpr (kMasked) {
    return _mm256_maskload_epi32(static_cast<const int*>(p), mask);
  } else {
    return _mm256_loadu_si256(static_cast<const __m256i*>(p));
  }
}

template <std::size_t kBlocks, bool kTail>
__attribute__((target("avx2"), always_inline)) inline void lag_group_avx2(
    std::int32_t* sums, const std::uint32_t* a, std::size_t count, const std::uint32_t* b,
    __m256i last) {
  __m256i acc[kBlocks];
#pragma GCC unroll 16
  for (std::size_t g = 0; g + 1 < kBlocks; ++g) {
    acc[g] = load_avx2<false>(sums + 8 * g, last);
  }
  acc[kBlocks - 1] = load_avx2<kTail>(sums + 8 * (kBlocks - 1), last);
  for (std::size_t r = 0; r < count; ++r) {
    const __m256i ar = _mm256_set1_epi32(static_cast<int>(a[r]));
    const std::uint32_t* br = b + r;
#pragma GCC unroll 16
    for (std::size_t g = 0; g + 1 < kBlocks; ++g) {
      acc[g] = _mm256_add_epi32(acc[g], _mm256_madd_epi16(ar, load_avx2<false>(br + 8 * g, last)));
    }
    acc[kBlocks - 1] = _mm256_add_epi32(
        acc[kBlocks - 1], _mm256_madd_epi16(ar, load_avx2<kTail>(br + 8 * (kBlocks - 1), last)));
  }
#pragma GCC unroll 16
  for (std::size_t g = 0; g + 1 < kBlocks; ++g) {
    _mm256_storeu_si256(reinterpret_cast<__m256i*>(sums + 8 * g), acc[g]);
  }
  if constexpr (kTail) {
    _mm256_maskstore_epi32(reinterpret_cast<int*>(sums + 8 * (kBlocks - 1)), last,
                           acc[kBlocks - 1]);
  } else {
    _mm256_storeu_si256(reinterpret_cast<__m256i*>(sums + 8 * (kBlocks - 1)), acc[kBlocks - 1]);
  }
}

__attribute__((target("avx2"))) void lag_kernel_avx2(std::int32_t* sums, std::size_t lags,
                                                     const std::uint32_t* a, std::size_t count,
                                                     const std::uint32_t* b) {
  constexpr std::size_t kBlocks = 6;
  std::size_t l = 0;
  const __m256i none = _mm256_setzero_si256();
  for (; l + 8 * kBlocks <= lags; l += 8 * kBlocks) {
    lag_group_avx2<kBlocks, false>(sums + l, a, count, b + l, none);
  }
  if (l == lags) {
    return;
  }
  const std::size_t rest = lags - l;
  const std::size_t blocks = (rest + 7) / 8;
  const auto lanes = static_cast<int>(rest - 8 * (blocks - 1));
  const __m256i last =
      _mm256_cmpgt_epi32(_mm256_set1_epi32(lanes), _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7));
  switch (blocks) {
    case 1:
      lag_group_avx2<1, true>(sums + l, a, count, b + l, last);
      break;
    case 2:
      lag_group_avx2<2, true>(sums + l, a, count, b + l, last);
      break;
    case 3:
      lag_group_avx2<3, true>(sums + l, a, count, b + l, last);
      break;
    case 4:
      lag_group_avx2<4, true>(sums + l, a, count, b + l, last);
      break;
    case 5:
      lag_group_avx2<5, true>(sums + l, a, count, b + l, last);
      break;
    default:
      lag_group_avx2<6, true>(sums + l, a, count, b + l, last);
      break;
  }
}

#define BODYSCHEMA_AVX512 "avx512f,avx512bw,avx512dq,avx512vl,avx512vnni"

// GCC 12 reports its own _mm512_undefined_epi32() placeholders as maybe-uninitialized.
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"

// acc += dot2 lanes of a and b. Inline asm because GCC 12 copies the tied accumulator of
// the intrinsic to and from another register on every use, doubling the loop's uops.
__attribute__((target(BODYSCHEMA_AVX512), always_inline)) inline __m512i dpwssd(__m512i acc,
                                                                               __m512i a,
                                                                               __m512i b) {
  __asm__("vpdpwssd %2, %1, %0" : "+v"(acc) : "v"(a), "v"(b));
  return acc;
}

// VPDPWSSD does the dual multiply-add and the accumulation in one instruction, 16 lags
// at a time, wrapping like the scalar kernel. Sample r needs b shifted by r words; a
// misaligned 64-byte load (one per block and sample) costs more than the multiplies, so
// b is loaded aligned once per pass and shifted in registers with VALIGND, whose shift
// is an immediate: the sample loop is unrolled as a switch that falls through (the
// order of the wrapping sums does not matter). Up to four pairs share every shift.
// Requires b 64-byte aligned. Blocks past the end of the lags are masked: masked-off
// lanes are neither read nor written.
template <std::size_t kPairs, std::size_t kBlocks, int kShift>
__attribute__((target(BODYSCHEMA_AVX512), always_inline)) inline void lag_step_avx512(
    __m512i (&acc)[kPairs][kBlocks], const __m512i (&b)[kBlocks + 1],
    const std::uint32_t* const* a, std::size_t r) {
  __m512i shifted[kBlocks];
#pragma GCC unroll 16
  for (std::size_t g = 0; g < kBlocks; ++g) {
    shifted[g] = kShift == 0 ? b[g] : _mm512_alignr_epi32(b[g + 1], b[g], kShift);
  }
#pragma GCC unroll 16
  for (std::size_t p = 0; p < kPairs; ++p) {
    const __m512i ar = _mm512_set1_epi32(static_cast<int>(a[p][r]));
#pragma GCC unroll 16
    for (std::size_t g = 0; g < kBlocks; ++g) {
      acc[p][g] = dpwssd(acc[p][g], ar, shifted[g]);
    }
  }
}

[[nodiscard]] inline __mmask16 lanes_below(std::size_t first, std::size_t end) {
  const std::size_t n = first >= end ? 0 : (end - first < 16 ? end - first : 16);
  return static_cast<__mmask16>((1U << n) - 1U);
}

// Lanes [begin, end) of the 16 starting at `first`.
[[nodiscard]] inline __mmask16 lanes_within(std::size_t first, std::size_t begin,
                                            std::size_t end) {
  const std::size_t n = first >= end ? 0 : (end - first < 16 ? end - first : 16);
  const std::size_t skip = first >= begin ? 0 : begin - first;
  return static_cast<__mmask16>(((1U << n) - 1U) & ~((1U << (skip < 16 ? skip : 16)) - 1U));
}

template <std::size_t kPairs, std::size_t kBlocks>
__attribute__((target(BODYSCHEMA_AVX512))) void lag_group_avx512(std::int32_t* const* sums,
                                                                 const std::uint32_t* const* a,
                                                                 std::size_t lags,
                                                                 std::size_t count,
                                                                 const std::uint32_t* b) {
  // Work from the 64-byte boundary at or below b: word m of b is word m + offset there,
  // so sample r is a shift by r + offset.
  const auto offset = static_cast<std::size_t>(reinterpret_cast<std::uintptr_t>(b) % 64 / 4);
  const std::uint32_t* base = b - offset;
  const std::size_t b_end = offset + lags - 1 + count;  // words of base the kernel may read
  for (std::size_t l = 0; l < lags; l += 16 * kBlocks) {
    __mmask16 mask[kBlocks];
    for (std::size_t g = 0; g < kBlocks; ++g) {
      mask[g] = lanes_within(l + 16 * g, 0, lags);
    }
    __m512i acc[kPairs][kBlocks];
#pragma GCC unroll 16
    for (std::size_t p = 0; p < kPairs; ++p) {
#pragma GCC unroll 16
      for (std::size_t g = 0; g < kBlocks; ++g) {
        acc[p][g] = _mm512_maskz_loadu_epi32(mask[g], sums[p] + l + 16 * g);
      }
    }
    for (std::size_t r = 0; r < count + offset; r += 16) {
      __m512i bv[kBlocks + 1];
#pragma GCC unroll 16
      for (std::size_t g = 0; g <= kBlocks; ++g) {
        const std::size_t first = l + r + 16 * g;
        bv[g] = _mm512_maskz_load_epi32(lanes_within(first, offset, b_end), base + first);
      }
      // Shifts [lo, hi) of this chunk are samples r + shift - offset.
      const std::size_t lo = r < offset ? offset - r : 0;
      const std::size_t hi = count + offset - r < 16 ? count + offset - r : 16;
      switch (hi) {
        case 16:
          if (15 >= lo) {
            lag_step_avx512<kPairs, kBlocks, 15>(acc, bv, a, r + 15 - offset);
          }
          [[fallthrough]];
        case 15:
          if (14 >= lo) {
            lag_step_avx512<kPairs, kBlocks, 14>(acc, bv, a, r + 14 - offset);
          }
          [[fallthrough]];
        case 14:
          if (13 >= lo) {
            lag_step_avx512<kPairs, kBlocks, 13>(acc, bv, a, r + 13 - offset);
          }
          [[fallthrough]];
        case 13:
          if (12 >= lo) {
            lag_step_avx512<kPairs, kBlocks, 12>(acc, bv, a, r + 12 - offset);
          }
          [[fallthrough]];
        case 12:
          if (11 >= lo) {
            lag_step_avx512<kPairs, kBlocks, 11>(acc, bv, a, r + 11 - offset);
          }
          [[fallthrough]];
        case 11:
          if (10 >= lo) {
            lag_step_avx512<kPairs, kBlocks, 10>(acc, bv, a, r + 10 - offset);
          }
          [[fallthrough]];
        case 10:
          if (9 >= lo) {
            lag_step_avx512<kPairs, kBlocks, 9>(acc, bv, a, r + 9 - offset);
          }
          [[fallthrough]];
        case 9:
          if (8 >= lo) {
            lag_step_avx512<kPairs, kBlocks, 8>(acc, bv, a, r + 8 - offset);
          }
          [[fallthrough]];
        case 8:
          if (7 >= lo) {
            lag_step_avx512<kPairs, kBlocks, 7>(acc, bv, a, r + 7 - offset);
          }
          [[fallthrough]];
        case 7:
          if (6 >= lo) {
            lag_step_avx512<kPairs, kBlocks, 6>(acc, bv, a, r + 6 - offset);
          }
          [[fallthrough]];
        case 6:
          if (5 >= lo) {
            lag_step_avx512<kPairs, kBlocks, 5>(acc, bv, a, r + 5 - offset);
          }
          [[fallthrough]];
        case 5:
          if (4 >= lo) {
            lag_step_avx512<kPairs, kBlocks, 4>(acc, bv, a, r + 4 - offset);
          }
          [[fallthrough]];
        case 4:
          if (3 >= lo) {
            lag_step_avx512<kPairs, kBlocks, 3>(acc, bv, a, r + 3 - offset);
          }
          [[fallthrough]];
        case 3:
          if (2 >= lo) {
            lag_step_avx512<kPairs, kBlocks, 2>(acc, bv, a, r + 2 - offset);
          }
          [[fallthrough]];
        case 2:
          if (1 >= lo) {
            lag_step_avx512<kPairs, kBlocks, 1>(acc, bv, a, r + 1 - offset);
          }
          [[fallthrough]];
        default:
          if (0 >= lo) {
            lag_step_avx512<kPairs, kBlocks, 0>(acc, bv, a, r + 0 - offset);
          }
          break;
      }
    }
#pragma GCC unroll 16
    for (std::size_t p = 0; p < kPairs; ++p) {
#pragma GCC unroll 16
      for (std::size_t g = 0; g < kBlocks; ++g) {
        // A masked store cannot forward to the curve's loads that follow: only the last
        // block pays for it.
        if (mask[g] == 0xFFFFU) {
          _mm512_storeu_si512(sums[p] + l + 16 * g, acc[p][g]);
        } else {
          _mm512_mask_storeu_epi32(sums[p] + l + 16 * g, mask[g], acc[p][g]);
        }
      }
    }
  }
}

__attribute__((target(BODYSCHEMA_AVX512))) void lag_groups_avx512(
    std::int32_t* const* sums, const std::uint32_t* const* a, std::size_t pairs,
    std::size_t lags, std::size_t count, const std::uint32_t* b) {
  // Blocks per pass: enough independent accumulators, few enough for the registers.
  switch (pairs) {
    case 1:
      lag_group_avx512<1, 6>(sums, a, lags, count, b);
      break;
    case 2:
      lag_group_avx512<2, 6>(sums, a, lags, count, b);
      break;
    case 3:
      lag_group_avx512<3, 6>(sums, a, lags, count, b);
      break;
    default:
      lag_group_avx512<4, 4>(sums, a, lags, count, b);
      break;
  }
}

__attribute__((target(BODYSCHEMA_AVX512))) void lag_kernel_avx512(std::int32_t* sums,
                                                                  std::size_t lags,
                                                                  const std::uint32_t* a,
                                                                  std::size_t count,
                                                                  const std::uint32_t* b) {
  lag_group_avx512<1, 6>(&sums, &a, lags, count, b);
}

// acc += dot2 lanes of a and the aligned 64 bytes at p (same reason for the asm).
__attribute__((target(BODYSCHEMA_AVX512), always_inline)) inline __m512i dpwssd_mem(
    __m512i acc, __m512i a, const std::uint32_t* p) {
  __asm__("vpdpwssd %2, %1, %0" : "+v"(acc) : "v"(a), "m"(*reinterpret_cast<const __m512i*>(p)));
  return acc;
}

// All loads aligned; each row load feeds every pair of the group. kPairs x kBlocks
// accumulators per pass.
template <std::size_t kPairs, std::size_t kBlocks>
__attribute__((target(BODYSCHEMA_AVX512), always_inline)) inline void shifted_pass_avx512(
    std::int32_t* const* sums, std::size_t l, std::size_t lags, const std::uint32_t* const* a,
    std::size_t count, const std::uint32_t* shifted, std::size_t stride) {
  __mmask16 mask[kBlocks];
  __m512i acc[kPairs][kBlocks];
#pragma GCC unroll 16
  for (std::size_t g = 0; g < kBlocks; ++g) {
    mask[g] = lanes_within(l + 16 * g, 0, lags);
  }
#pragma GCC unroll 16
  for (std::size_t p = 0; p < kPairs; ++p) {
#pragma GCC unroll 16
    for (std::size_t g = 0; g < kBlocks; ++g) {
      acc[p][g] = _mm512_maskz_loadu_epi32(mask[g], sums[p] + l + 16 * g);
    }
  }
  for (std::size_t r = 0; r < count; ++r) {
    const std::uint32_t* row = shifted + r * stride + l;
    if constexpr (kPairs == 1) {
      const __m512i ar = _mm512_set1_epi32(static_cast<int>(a[0][r]));
#pragma GCC unroll 16
      for (std::size_t g = 0; g < kBlocks; ++g) {
        acc[0][g] = dpwssd_mem(acc[0][g], ar, row + 16 * g);
      }
    } else {
      __m512i ar[kPairs];
#pragma GCC unroll 16
      for (std::size_t p = 0; p < kPairs; ++p) {
        ar[p] = _mm512_set1_epi32(static_cast<int>(a[p][r]));
      }
#pragma GCC unroll 16
      for (std::size_t g = 0; g < kBlocks; ++g) {
        const __m512i bv = _mm512_load_si512(row + 16 * g);
#pragma GCC unroll 16
        for (std::size_t p = 0; p < kPairs; ++p) {
          acc[p][g] = dpwssd(acc[p][g], ar[p], bv);
        }
      }
    }
  }
#pragma GCC unroll 16
  for (std::size_t p = 0; p < kPairs; ++p) {
#pragma GCC unroll 16
    for (std::size_t g = 0; g < kBlocks; ++g) {
      if (mask[g] == 0xFFFFU) {
        _mm512_storeu_si512(sums[p] + l + 16 * g, acc[p][g]);
      } else {
        _mm512_mask_storeu_epi32(sums[p] + l + 16 * g, mask[g], acc[p][g]);
      }
    }
  }
}

// Whole passes of kBlocks, then one pass of exactly the blocks left, so no row load
// leaves the padded row.
template <std::size_t kPairs, std::size_t kBlocks>
__attribute__((target(BODYSCHEMA_AVX512))) void shifted_group_avx512(
    std::int32_t* const* sums, const std::uint32_t* const* a, std::size_t lags,
    std::size_t count, const std::uint32_t* shifted, std::size_t stride) {
  std::size_t l = 0;
  for (; l + 16 * kBlocks <= lags; l += 16 * kBlocks) {
    shifted_pass_avx512<kPairs, kBlocks>(sums, l, lags, a, count, shifted, stride);
  }
  switch ((lags - l + 15) / 16) {  // 0 .. kBlocks
    case 0:
      break;
    case 1:
      if constexpr (1 <= kBlocks) {
        shifted_pass_avx512<kPairs, 1>(sums, l, lags, a, count, shifted, stride);
      }
      break;
    case 2:
      if constexpr (2 <= kBlocks) {
        shifted_pass_avx512<kPairs, 2>(sums, l, lags, a, count, shifted, stride);
      }
      break;
    case 3:
      if constexpr (3 <= kBlocks) {
        shifted_pass_avx512<kPairs, 3>(sums, l, lags, a, count, shifted, stride);
      }
      break;
    case 4:
      if constexpr (4 <= kBlocks) {
        shifted_pass_avx512<kPairs, 4>(sums, l, lags, a, count, shifted, stride);
      }
      break;
    case 5:
      if constexpr (5 <= kBlocks) {
        shifted_pass_avx512<kPairs, 5>(sums, l, lags, a, count, shifted, stride);
      }
      break;
    case 6:
      if constexpr (6 <= kBlocks) {
        shifted_pass_avx512<kPairs, 6>(sums, l, lags, a, count, shifted, stride);
      }
      break;
    case 7:
      if constexpr (7 <= kBlocks) {
        shifted_pass_avx512<kPairs, 7>(sums, l, lags, a, count, shifted, stride);
      }
      break;
    case 8:
      if constexpr (8 <= kBlocks) {
        shifted_pass_avx512<kPairs, 8>(sums, l, lags, a, count, shifted, stride);
      }
      break;
    case 9:
      if constexpr (9 <= kBlocks) {
        shifted_pass_avx512<kPairs, 9>(sums, l, lags, a, count, shifted, stride);
      }
      break;
    case 10:
      if constexpr (10 <= kBlocks) {
        shifted_pass_avx512<kPairs, 10>(sums, l, lags, a, count, shifted, stride);
      }
      break;
    case 11:
      if constexpr (11 <= kBlocks) {
        shifted_pass_avx512<kPairs, 11>(sums, l, lags, a, count, shifted, stride);
      }
      break;
    default:
      shifted_pass_avx512<kPairs, kBlocks>(sums, l, lags, a, count, shifted, stride);
      break;
  }
}

__attribute__((target(BODYSCHEMA_AVX512))) void shifted_kernel_avx512(
    std::int32_t* const* sums, const std::uint32_t* const* a, std::size_t pairs,
    std::size_t lags, std::size_t count, const std::uint32_t* shifted, std::size_t stride) {
  // Rows are padded to whole blocks, so a pass may run past the lags (masked).
  switch (pairs) {
    case 1:
      shifted_group_avx512<1, 12>(sums, a, lags, count, shifted, stride);
      break;
    case 2:
      shifted_group_avx512<2, 12>(sums, a, lags, count, shifted, stride);
      break;
    case 3:
      shifted_group_avx512<3, 8>(sums, a, lags, count, shifted, stride);
      break;
    default:
      shifted_group_avx512<4, 6>(sums, a, lags, count, shifted, stride);
      break;
  }
}

// Row r = b shifted by r words: aligned loads of b shifted with VALIGND (immediate
// shift, hence the switch).
template <int kShift>
__attribute__((target(BODYSCHEMA_AVX512), always_inline)) inline void shift_row_avx512(
    std::uint32_t* row, std::size_t stride, const std::uint32_t* from) {
  __m512i lo = _mm512_load_si512(from);
  for (std::size_t m = 0; m < stride; m += 16) {
    const __m512i hi = _mm512_load_si512(from + m + 16);
    _mm512_store_si512(row + m, kShift == 0 ? lo : _mm512_alignr_epi32(hi, lo, kShift));
    lo = hi;
  }
}

__attribute__((target(BODYSCHEMA_AVX512))) void build_shifted_avx512(std::uint32_t* shifted,
                                                                     std::size_t rows,
                                                                     std::size_t stride,
                                                                     const std::uint32_t* b) {
  for (std::size_t r = 0; r < rows; ++r) {
    std::uint32_t* row = shifted + r * stride;
    const std::uint32_t* from = b + 16 * (r / 16);
    switch (r % 16) {
#define BODYSCHEMA_SHIFT_CASE(n)             \
  case n:                                    \
    shift_row_avx512<n>(row, stride, from); \
    break;
      BODYSCHEMA_SHIFT_CASE(0)
      BODYSCHEMA_SHIFT_CASE(1)
      BODYSCHEMA_SHIFT_CASE(2)
      BODYSCHEMA_SHIFT_CASE(3)
      BODYSCHEMA_SHIFT_CASE(4)
      BODYSCHEMA_SHIFT_CASE(5)
      BODYSCHEMA_SHIFT_CASE(6)
      BODYSCHEMA_SHIFT_CASE(7)
      BODYSCHEMA_SHIFT_CASE(8)
      BODYSCHEMA_SHIFT_CASE(9)
      BODYSCHEMA_SHIFT_CASE(10)
      BODYSCHEMA_SHIFT_CASE(11)
      BODYSCHEMA_SHIFT_CASE(12)
      BODYSCHEMA_SHIFT_CASE(13)
      BODYSCHEMA_SHIFT_CASE(14)
      default:
        shift_row_avx512<15>(row, stride, from);
        break;
#undef BODYSCHEMA_SHIFT_CASE
    }
  }
}
#pragma GCC diagnostic pop
#endif

#if defined(__ARM_FEATURE_DSP)
// Cortex-M4/M7: one SMLAD per lag and sample does both halves of the update (it wraps
// like the scalar kernel; only the sticky Q flag notes an intermediate overflow).
//
// The pass below keeps 4 lags' sums in r3-r6 and a window of 5 partner words in r7-r11
// while it runs through up to 10 samples: each pair of samples needs one LDRD of new
// partner words and the two reference words (held in s0-s9, one VMOV for both), then 8
// SMLADs. The window is never moved: each sample pair names the registers rotated, so
// the code is written out for every pair (BODYSCHEMA_PAIRn). Per block of 4 lags x 10
// samples: 40 SMLAD and 13 other instructions (1.325 per multiply-add, against about 3
// for the compiler's best schedule of the same C++, which spills).
[[gnu::always_inline]] inline std::int32_t smlad(std::uint32_t p, std::uint32_t q,
                                                 std::int32_t acc) {
  return __smlad(static_cast<std::int32_t>(p), static_cast<std::int32_t>(q), acc);
}

#define BODYSCHEMA_SMLAD4(A, X0, X1, X2, X3)  \
  "smlad r3, " A ", " X0 ", r3\n\t"           \
  "smlad r4, " A ", " X1 ", r4\n\t"           \
  "smlad r5, " A ", " X2 ", r5\n\t"           \
  "smlad r6, " A ", " X3 ", r6\n\t"
// Samples 2k and 2k + 1 of a block: reference words s(2k), s(2k+1); partner window
// b[l + 2k .. l + 2k + 4] in X0 .. X4.
#define BODYSCHEMA_PAIR(SA, X0, X1, X2, X3, X4) \
  "vmov r12, lr, " SA "\n\t"                    \
  BODYSCHEMA_SMLAD4("r12", X0, X1, X2, X3) BODYSCHEMA_SMLAD4("lr", X1, X2, X3, X4)
// After pair k the two oldest window words are free and take b[l + 2k + 5 ..]: r1 points
// at b[l + 5] when a block starts (its LDMDB takes b[l .. l + 4]), and the first of these
// loads moves it on to b[l + 9], the next block's b[l' + 5] (l' = l + 4).
#define BODYSCHEMA_PAIR0 BODYSCHEMA_PAIR("s0, s1", "r7", "r8", "r9", "r10", "r11")
#define BODYSCHEMA_NEXT0 "ldrd r7, r8, [r1], #16\n\t"
#define BODYSCHEMA_PAIR1 BODYSCHEMA_PAIR("s2, s3", "r9", "r10", "r11", "r7", "r8")
#define BODYSCHEMA_NEXT1 "ldrd r9, r10, [r1, #-8]\n\t"
#define BODYSCHEMA_PAIR2 BODYSCHEMA_PAIR("s4, s5", "r11", "r7", "r8", "r9", "r10")
#define BODYSCHEMA_NEXT2 "ldrd r11, r7, [r1]\n\t"
#define BODYSCHEMA_PAIR3 BODYSCHEMA_PAIR("s6, s7", "r8", "r9", "r10", "r11", "r7")
#define BODYSCHEMA_NEXT3 "ldrd r8, r9, [r1, #8]\n\t"
#define BODYSCHEMA_PAIR4 BODYSCHEMA_PAIR("s8, s9", "r10", "r11", "r7", "r8", "r9")

// One block: r0 sums (4 per block), r1 b + l + 5.
#define BODYSCHEMA_LAG_BLOCK(PAIRS) \
  "ldm r0, {r3-r6}\n\t"           \
  "ldmdb r1, {r7-r11}\n\t" PAIRS  \
  "stm r0!, {r3-r6}\n\t"
// The block loop, two blocks per turn (an odd count enters at the second): r2 is the end
// of the sums, r3 a on entry.
#define BODYSCHEMA_LAG_PASS(LOAD_A, PAIRS)                        \
  __asm__ volatile(LOAD_A                                         \
                   "sub r4, r2, r0\n\t"                           \
                   "tst r4, #16\n\t"                              \
                   "bne 2f\n\t"                                   \
                   "1:\n\t" BODYSCHEMA_LAG_BLOCK(PAIRS)            \
                   "2:\n\t" BODYSCHEMA_LAG_BLOCK(PAIRS)            \
                   "cmp r0, r2\n\t"                               \
                   "bne 1b\n\t"                                   \
                   : "+r"(s), "+r"(bp), "+r"(ap)                  \
                   : "r"(end)                                     \
                   : "r4", "r5", "r6", "r7", "r8", "r9", "r10", "r11", "r12", "lr", "s0", \
                     "s1", "s2", "s3", "s4", "s5", "s6", "s7", "s8", "s9", "cc", "memory")

// sums[l] += sum_{r < 2 kPairs} dot2(a[r], b[l + r]) for l < 4 blocks; blocks > 0.
template <int kPairs>
void lag_pass_armv7em(std::int32_t* sums, std::size_t blocks, const std::uint32_t* a,
                      const std::uint32_t* b) {
  register std::int32_t* s __asm__("r0") = sums;
  register const std::uint32_t* bp __asm__("r1") = b + 5;
  register std::int32_t* end __asm__("r2") = sums + 4 * blocks;
  register const std::uint32_t* ap __asm__("r3") = a;
  if constexpr (kPairs == 1) {
    BODYSCHEMA_LAG_PASS("vldm r3, {s0-s1}\n\t", BODYSCHEMA_PAIR0 "add r1, r1, #16\n\t");
  } else if constexpr (kPairs == 2) {
    BODYSCHEMA_LAG_PASS("vldm r3, {s0-s3}\n\t", BODYSCHEMA_PAIR0 BODYSCHEMA_NEXT0 BODYSCHEMA_PAIR1);
  } else if constexpr (kPairs == 3) {
    BODYSCHEMA_LAG_PASS("vldm r3, {s0-s5}\n\t", BODYSCHEMA_PAIR0 BODYSCHEMA_NEXT0 BODYSCHEMA_PAIR1
                                                    BODYSCHEMA_NEXT1 BODYSCHEMA_PAIR2);
  } else if constexpr (kPairs == 4) {
    BODYSCHEMA_LAG_PASS("vldm r3, {s0-s7}\n\t",
                        BODYSCHEMA_PAIR0 BODYSCHEMA_NEXT0 BODYSCHEMA_PAIR1 BODYSCHEMA_NEXT1
                            BODYSCHEMA_PAIR2 BODYSCHEMA_NEXT2 BODYSCHEMA_PAIR3);
  } else {
    static_assert(kPairs == 5);
    BODYSCHEMA_LAG_PASS("vldm r3, {s0-s9}\n\t",
                        BODYSCHEMA_PAIR0 BODYSCHEMA_NEXT0 BODYSCHEMA_PAIR1 BODYSCHEMA_NEXT1
                            BODYSCHEMA_PAIR2 BODYSCHEMA_NEXT2 BODYSCHEMA_PAIR3 BODYSCHEMA_NEXT3
                                BODYSCHEMA_PAIR4);
  }
}
#undef BODYSCHEMA_LAG_PASS
#undef BODYSCHEMA_LAG_BLOCK
#undef BODYSCHEMA_PAIR0
#undef BODYSCHEMA_PAIR1
#undef BODYSCHEMA_PAIR2
#undef BODYSCHEMA_PAIR3
#undef BODYSCHEMA_PAIR4
#undef BODYSCHEMA_NEXT0
#undef BODYSCHEMA_NEXT1
#undef BODYSCHEMA_NEXT2
#undef BODYSCHEMA_NEXT3
#undef BODYSCHEMA_PAIR
#undef BODYSCHEMA_SMLAD4

// sum += dot2(a[k], b[k]) for k < 10, a whole round pending (the schedule's usual case),
// for a lag past the last block of 4: two samples per pair of LDRDs (22 instructions
// against about 45 from the C++).
[[gnu::always_inline]] inline void lag_tail10_armv7em(std::int32_t* sum, const std::uint32_t* a,
                                                      const std::uint32_t* b) {
  std::int32_t acc = *sum;
  const std::uint32_t* pa = a;
  const std::uint32_t* pb = b;
  std::uint32_t a0;
  std::uint32_t a1;
  std::uint32_t b0;
  std::uint32_t b1;
  __asm__(
      ".rept 5\n\t"
      "ldrd %[a0], %[a1], [%[pa]], #8\n\t"
      "ldrd %[b0], %[b1], [%[pb]], #8\n\t"
      "smlad %[acc], %[a0], %[b0], %[acc]\n\t"
      "smlad %[acc], %[a1], %[b1], %[acc]\n\t"
      ".endr"
      : [acc] "+r"(acc), [pa] "+r"(pa), [pb] "+r"(pb), [a0] "=&r"(a0), [a1] "=&r"(a1),
        [b0] "=&r"(b0), [b1] "=&r"(b1)
      : "m"(*reinterpret_cast<const std::uint32_t(*)[10]>(a)),
        "m"(*reinterpret_cast<const std::uint32_t(*)[10]>(b)));
  *sum = acc;
}

// Any number of lags and pending samples.
[[gnu::noinline]] void lag_kernel_any_armv7em(std::int32_t* sums, std::size_t lags,
                                              const std::uint32_t* a, std::size_t count,
                                              const std::uint32_t* b) {
  // The sum over samples splits into passes of at most 10 (the r-range of a pass is
  // independent of the others), then one odd sample and the lags past the last block.
  const std::size_t blocks = lags / 4;
  std::size_t r = 0;
  if (blocks > 0) {
    for (; count - r >= 10; r += 10) {
      lag_pass_armv7em<5>(sums, blocks, a + r, b + r);
    }
    switch ((count - r) / 2) {
      case 4:
        lag_pass_armv7em<4>(sums, blocks, a + r, b + r);
        break;
      case 3:
        lag_pass_armv7em<3>(sums, blocks, a + r, b + r);
        break;
      case 2:
        lag_pass_armv7em<2>(sums, blocks, a + r, b + r);
        break;
      case 1:
        lag_pass_armv7em<1>(sums, blocks, a + r, b + r);
        break;
      default:
        break;
    }
    r += (count - r) / 2 * 2;
    for (; r < count; ++r) {
      const std::uint32_t ar = a[r];
      for (std::size_t l = 0; l < 4 * blocks; ++l) {
        sums[l] = smlad(ar, b[l + r], sums[l]);
      }
    }
  }
  for (std::size_t l = 4 * blocks; l < lags; ++l) {
    if (count == 10) {
      lag_tail10_armv7em(sums + l, a, b + l);
      continue;
    }
    std::int32_t acc = sums[l];
    for (std::size_t k = 0; k < count; ++k) {
      acc = smlad(a[k], b[l + k], acc);
    }
    sums[l] = acc;
  }
}

void lag_kernel_armv7em(std::int32_t* sums, std::size_t lags, const std::uint32_t* a,
                        std::size_t count, const std::uint32_t* b) {
  if (count != 10 || lags < 4) {
    lag_kernel_any_armv7em(sums, lags, a, count, b);
    return;
  }
  // A whole round pending (the schedule's usual case): one 10-sample pass and the lags
  // past the last block, with nothing of the general case's bookkeeping around them.
  const std::size_t blocks = lags / 4;
  lag_pass_armv7em<5>(sums, blocks, a, b);
  for (std::size_t l = 4 * blocks; l < lags; ++l) {
    lag_tail10_armv7em(sums + l, a, b + l);
  }
}
#endif

template <LagKernel kKernel>
void lag_groups_of(std::int32_t* const* sums, const std::uint32_t* const* a, std::size_t pairs,
                   std::size_t lags, std::size_t count, const std::uint32_t* b) {
  for (std::size_t p = 0; p < pairs; ++p) {
    kKernel(sums[p], lags, a[p], count, b);
  }
}

}  // namespace

LagGroupKernel lag_group_kernel_for(Isa isa) {
  switch (isa) {
    case Isa::scalar:
      return lag_groups_of<lag_kernel_scalar>;
#if defined(__x86_64__)
    case Isa::sse2:
      return lag_groups_of<lag_kernel_sse2>;
    case Isa::avx2:
      return detected_isa() >= Isa::avx2 ? lag_groups_of<lag_kernel_avx2> : nullptr;
    case Isa::avx512:
      return detected_isa() >= Isa::avx512 ? lag_groups_avx512 : nullptr;
#endif
#if defined(__ARM_FEATURE_DSP)
    case Isa::armv7em:
      return lag_groups_of<lag_kernel_armv7em>;
#endif
    default:
      return nullptr;
  }
}

ShiftedKernels shifted_kernels_for(Isa isa) {
#if defined(__x86_64__)
  if (isa == Isa::avx512 && detected_isa() >= Isa::avx512) {
    return {build_shifted_avx512, shifted_kernel_avx512};
  }
#endif
  (void)isa;
  return {};
}

LagKernel lag_kernel_for(Isa isa) {
  switch (isa) {
    case Isa::scalar:
      return lag_kernel_scalar;
#if defined(__x86_64__)
    case Isa::sse2:
      return lag_kernel_sse2;
    case Isa::avx2:
      return detected_isa() >= Isa::avx2 ? lag_kernel_avx2 : nullptr;
    case Isa::avx512:
      return detected_isa() >= Isa::avx512 ? lag_kernel_avx512 : nullptr;
#endif
#if defined(__ARM_FEATURE_DSP)
    case Isa::armv7em:
      return lag_kernel_armv7em;
#endif
    default:
      return nullptr;
  }
}

LagKernel select_lag_kernel() { return lag_kernel_for(detected_isa()); }

const char* lag_kernel_name() { return isa_name(detected_isa()); }

}  // namespace bodyschema::dsp::detail
