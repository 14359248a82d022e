#include "correlation_kernels.hpp"

#include <type_traits>

#include "exact_float.hpp"

#if defined(__x86_64__)
#include <immintrin.h>
#endif

namespace bodyschema::dsp::detail {

namespace {

// Exact numerator w P - S_i S_j rounded once to float. With a hardware double unit the
// products are exact in double (|w P|, |S_i S_j| < 2^41); elsewhere int64. Both give the
// correctly rounded float of the same integer.
inline float numerator(std::int32_t w, std::int32_t p, std::int32_t si, std::int32_t sj) {
#if defined(__x86_64__) || defined(__aarch64__)
  return static_cast<float>(static_cast<double>(w) * static_cast<double>(p) -
                            static_cast<double>(si) * static_cast<double>(sj));
#else
  return exact_float(std::int64_t{w} * p - std::int64_t{si} * sj);
#endif
}

inline float combine_lanes(const float* acc, std::size_t lags) {
  const float total =
      ((acc[0] + acc[1]) + (acc[2] + acc[3])) + ((acc[4] + acc[5]) + (acc[6] + acc[7]));
  return total / static_cast<float>(lags);
}

}  // namespace

std::size_t nearest_set_bit(const std::uint64_t* equal, std::size_t lags) {
  const std::size_t centre = (lags - 1) / 2;
  const std::size_t words = (lags + 63) / 64;
  // Nearest at or below the centre: the highest set bit <= centre.
  std::size_t below = lags;  // none
  for (std::size_t k = centre / 64 + 1; k-- > 0;) {
    std::uint64_t bits = equal[k];
    if (k == centre / 64) {
      const std::size_t keep = centre % 64;  // bits 0..keep
      bits &= keep == 63 ? ~std::uint64_t{0} : (std::uint64_t{1} << (keep + 1)) - 1U;
    }
    if (bits != 0) {
      below = 64 * k + 63 - static_cast<std::size_t>(__builtin_clzll(bits));
      break;
    }
  }
  if (below == centre) {
    return centre;
  }
  // Nearest above: the lowest set bit > centre, no farther than the one below.
  const std::size_t first = centre + 1;
  for (std::size_t k = first / 64; k < words; ++k) {
    std::uint64_t bits = equal[k];
    if (k == first / 64) {
      bits &= ~std::uint64_t{0} << (first % 64);
    }
    if (bits != 0) {
      const std::size_t above = 64 * k + static_cast<std::size_t>(__builtin_ctzll(bits));
      if (below == lags || above - centre < centre - below) {
        return above;
      }
      return below;
    }
    if (below != lags && 64 * (k + 1) - centre > centre - below) {
      break;  // everything further up is farther than `below`
    }
  }
  return below == lags ? centre : below;  // no bit set cannot happen for a real maximum
}

CurvePeak curve_scalar(const CurveInput& in, float* r) {
  const std::size_t lags = in.lags;
  const float inv_i = in.reference_inv;
  // One pass, 8 lanes (l % 8) written out so that a core without SIMD keeps the eq. 8
  // partial sums and the running maxima in registers; each lane adds in increasing l.
  float acc[8] = {0.f, 0.f, 0.f, 0.f, 0.f, 0.f, 0.f, 0.f};
  float top[8] = {-2.f, -2.f, -2.f, -2.f, -2.f, -2.f, -2.f, -2.f};
  const auto lag = [&](std::size_t l, std::size_t lane) {
    const float v =
        (numerator(in.window, in.sums[l], in.reference_sum, in.partner_sums[l]) * inv_i) *
        in.partner_inv[l];
    r[l] = v;
    top[lane] = v > top[lane] ? v : top[lane];
    acc[lane] += v;
  };
  std::size_t l = 0;
  for (; l + 8 <= lags; l += 8) {
#pragma GCC unroll 8
    for (std::size_t lane = 0; lane < 8; ++lane) {
      lag(l + lane, lane);
    }
  }
  for (std::size_t lane = 0; l < lags; ++l, ++lane) {
    lag(l, lane);
  }
  float best = top[0];
  for (std::size_t lane = 1; lane < 8; ++lane) {
    best = top[lane] > best ? top[lane] : best;
  }
  // Nearest lag to the centre attaining the maximum; the lower (negative) lag first.
  const std::size_t centre = (lags - 1) / 2;
  std::size_t best_l = centre;
  for (std::size_t delta = 0; delta <= centre; ++delta) {
    if (r[centre - delta] == best) {
      best_l = centre - delta;
      break;
    }
    if (r[centre + delta] == best) {
      best_l = centre + delta;
      break;
    }
  }
  return {r[best_l], best_l, combine_lanes(acc, lags)};
}

namespace {

#if defined(__x86_64__)
static_assert(std::is_same_v<ExactSum, double>, "the x86 kernels take the exact sums in double");


// R for 8 lags: exact w P - S_i S_j in double, rounded once to float, then scaled.
__attribute__((target("avx2"), always_inline)) inline __m256 curve8_avx2(
    __m256i p, __m256i s, __m256 inv_j, __m256d w, __m256d si, __m256 inv_i) {
  const __m256d n_lo =
      _mm256_sub_pd(_mm256_mul_pd(w, _mm256_cvtepi32_pd(_mm256_castsi256_si128(p))),
                    _mm256_mul_pd(si, _mm256_cvtepi32_pd(_mm256_castsi256_si128(s))));
  const __m256d n_hi =
      _mm256_sub_pd(_mm256_mul_pd(w, _mm256_cvtepi32_pd(_mm256_extracti128_si256(p, 1))),
                    _mm256_mul_pd(si, _mm256_cvtepi32_pd(_mm256_extracti128_si256(s, 1))));
  const __m256 n = _mm256_set_m128(_mm256_cvtpd_ps(n_hi), _mm256_cvtpd_ps(n_lo));
  return _mm256_mul_ps(_mm256_mul_ps(n, inv_i), inv_j);
}

__attribute__((target("avx2"), always_inline)) inline float max8_avx2(__m256 v) {
  __m128 t = _mm_max_ps(_mm256_castps256_ps128(v), _mm256_extractf128_ps(v, 1));
  t = _mm_max_ps(t, _mm_movehl_ps(t, t));
  t = _mm_max_ss(t, _mm_shuffle_ps(t, t, 1));
  return _mm_cvtss_f32(t);
}

// R for 8 lags from partner sums already in double.
__attribute__((target("avx2"), always_inline)) inline __m256 curve8_exact_avx2(
    __m256i p, const double* s, __m256 inv_j, __m256d w, __m256d si, __m256 inv_i) {
  const __m256d n_lo =
      _mm256_sub_pd(_mm256_mul_pd(w, _mm256_cvtepi32_pd(_mm256_castsi256_si128(p))),
                    _mm256_mul_pd(si, _mm256_loadu_pd(s)));
  const __m256d n_hi =
      _mm256_sub_pd(_mm256_mul_pd(w, _mm256_cvtepi32_pd(_mm256_extracti128_si256(p, 1))),
                    _mm256_mul_pd(si, _mm256_loadu_pd(s + 4)));
  const __m256 n = _mm256_set_m128(_mm256_cvtpd_ps(n_hi), _mm256_cvtpd_ps(n_lo));
  return _mm256_mul_ps(_mm256_mul_ps(n, inv_i), inv_j);
}

// AVX2 (no FMA needed): exact double products, 4 lags per double vector, 8 per float vector.
template <bool kExact>
__attribute__((target("avx2"))) CurvePeak curve_avx2(const CurveInput& in, float* r) {
  const std::size_t lags = in.lags;
  const __m256d w = _mm256_set1_pd(static_cast<double>(in.window));
  const __m256d si = _mm256_set1_pd(static_cast<double>(in.reference_sum));
  const __m256 inv_i = _mm256_set1_ps(in.reference_inv);
  __m256 acc = _mm256_setzero_ps();
  __m256 top = _mm256_set1_ps(-2.0f);
  const std::int32_t* sums = in.sums;
  const std::int32_t* partner_sums = in.partner_sums;
  const double* partner_exact = in.partner_exact_sums;
  const float* partner_inv = in.partner_inv;
  std::size_t l = 0;
  for (; l + 8 <= lags; l += 8) {
    const __m256i p = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(sums + l));
    const __m256 inv_j = _mm256_loadu_ps(partner_inv + l);
    __m256 rr;
    if constexpr (kExact) {
      rr = curve8_exact_avx2(p, partner_exact + l, inv_j, w, si, inv_i);
    } else {
      rr = curve8_avx2(
          p, _mm256_loadu_si256(reinterpret_cast<const __m256i*>(partner_sums + l)), inv_j, w,
          si, inv_i);
    }
    _mm256_storeu_ps(r + l, rr);
    top = _mm256_max_ps(top, rr);
    acc = _mm256_add_ps(acc, rr);
  }
  if (l < lags) {
    const __m256i m = _mm256_cmpgt_epi32(_mm256_set1_epi32(static_cast<int>(lags - l)),
                                         _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7));
    const __m256 rr = curve8_avx2(_mm256_maskload_epi32(sums + l, m),
                                  _mm256_maskload_epi32(partner_sums + l, m),
                                  _mm256_maskload_ps(partner_inv + l, m), w, si, inv_i);
    _mm256_maskstore_ps(r + l, m, rr);
    const __m256 mf = _mm256_castsi256_ps(m);
    top = _mm256_blendv_ps(top, _mm256_max_ps(top, rr), mf);
    acc = _mm256_blendv_ps(acc, _mm256_add_ps(acc, rr), mf);
  }
  const __m256 peak = _mm256_set1_ps(max8_avx2(top));

  // Equality bitmap, 64 lags per word, from the same 32-byte blocks the loop stored.
  std::uint64_t equal[(kMaxLags + 63) / 64];
  const std::size_t full = lags / 8;
  std::size_t b = 0;
  for (std::size_t k = 0; 64 * k < lags; ++k) {
    std::uint64_t word = 0;
    for (std::size_t q = 0; q < 8 && b < full; ++q, ++b) {
      const auto bits = static_cast<unsigned>(
          _mm256_movemask_ps(_mm256_cmp_ps(_mm256_loadu_ps(r + 8 * b), peak, _CMP_EQ_OQ)));
      word |= static_cast<std::uint64_t>(bits) << (8 * q);
    }
    equal[k] = word;
  }
  if (full * 8 < lags) {
    // r holds whole blocks (lag_stride); lanes past the lags are cleared.
    const auto bits = static_cast<unsigned>(
        _mm256_movemask_ps(_mm256_cmp_ps(_mm256_loadu_ps(r + 8 * full), peak, _CMP_EQ_OQ)));
    equal[full / 8] |= static_cast<std::uint64_t>(bits & ((1U << (lags % 8)) - 1U))
                       << (8 * (full % 8));
  }
  const std::size_t best = nearest_set_bit(equal, lags);
  alignas(32) float lanes[8];
  _mm256_store_ps(lanes, acc);
  return {r[best], best, combine_lanes(lanes, lags)};
}

#define BODYSCHEMA_AVX512 "avx512f,avx512bw,avx512dq,avx512vl,avx512vnni"

// GCC 12 reports its own _mm512_undefined_pd() placeholders as maybe-uninitialized.
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"

// w P - S_i S_j is exact in double, so the fused form rounds to the same value.
__attribute__((target(BODYSCHEMA_AVX512), always_inline)) inline __m256 curve8_avx512(
    __m256i p, __m256i s, __m256 inv_j, __m512d w, __m512d si, __m256 inv_i) {
  const __m512d n =
      _mm512_fmsub_pd(w, _mm512_cvtepi32_pd(p), _mm512_mul_pd(si, _mm512_cvtepi32_pd(s)));
  return _mm256_mul_ps(_mm256_mul_ps(_mm512_cvtpd_ps(n), inv_i), inv_j);
}

__attribute__((target(BODYSCHEMA_AVX512), always_inline)) inline __m256 curve8_exact_avx512(
    __m256i p, __m512d s, __m256 inv_j, __m512d w, __m512d si, __m256 inv_i) {
  const __m512d n = _mm512_fmsub_pd(w, _mm512_cvtepi32_pd(p), _mm512_mul_pd(si, s));
  return _mm256_mul_ps(_mm256_mul_ps(_mm512_cvtpd_ps(n), inv_i), inv_j);
}

template <bool kExact>
__attribute__((target(BODYSCHEMA_AVX512))) CurvePeak curve_avx512(const CurveInput& in,
                                                                 float* r) {
  const std::size_t lags = in.lags;
  const __m512d w = _mm512_set1_pd(static_cast<double>(in.window));
  const __m512d si = _mm512_set1_pd(static_cast<double>(in.reference_sum));
  const __m256 inv_i = _mm256_set1_ps(in.reference_inv);
  __m256 acc = _mm256_setzero_ps();
  __m256 top = _mm256_set1_ps(-2.0f);
  const std::int32_t* sums = in.sums;
  const std::int32_t* partner_sums = in.partner_sums;
  const double* partner_exact = in.partner_exact_sums;
  const float* partner_inv = in.partner_inv;
  std::size_t l = 0;
  for (; l + 8 <= lags; l += 8) {
    const __m256i p = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(sums + l));
    const __m256 inv_j = _mm256_loadu_ps(partner_inv + l);
    __m256 rr;
    if constexpr (kExact) {
      rr = curve8_exact_avx512(p, _mm512_loadu_pd(partner_exact + l), inv_j, w, si, inv_i);
    } else {
      rr = curve8_avx512(
          p, _mm256_loadu_si256(reinterpret_cast<const __m256i*>(partner_sums + l)), inv_j, w,
          si, inv_i);
    }
    _mm256_storeu_ps(r + l, rr);
    top = _mm256_max_ps(top, rr);
    acc = _mm256_add_ps(acc, rr);
  }
  if (l < lags) {
    const auto m = static_cast<__mmask8>((1U << (lags - l)) - 1U);
    const __m256 rr = curve8_avx512(_mm256_maskz_loadu_epi32(m, sums + l),
                                    _mm256_maskz_loadu_epi32(m, partner_sums + l),
                                    _mm256_maskz_loadu_ps(m, partner_inv + l), w, si, inv_i);
    _mm256_mask_storeu_ps(r + l, m, rr);
    top = _mm256_mask_max_ps(top, m, top, rr);
    acc = _mm256_mask_add_ps(acc, m, acc, rr);
  }
  const __m512 peak = _mm512_set1_ps(max8_avx2(top));

  std::uint64_t equal[(kMaxLags + 63) / 64];
  const std::size_t words = (lags + 63) / 64;
  for (std::size_t k = 0; k < words; ++k) {
    std::uint64_t word = 0;
    for (std::size_t q = 0; q < 4; ++q) {
      const std::size_t base = 64 * k + 16 * q;
      if (base >= lags) {
        break;
      }
      const std::size_t n = lags - base < 16 ? lags - base : 16;
      const auto m = static_cast<__mmask16>((1U << n) - 1U);
      const __mmask16 eq =
          _mm512_mask_cmp_ps_mask(m, _mm512_maskz_loadu_ps(m, r + base), peak, _CMP_EQ_OQ);
      word |= static_cast<std::uint64_t>(eq) << (16 * q);
    }
    equal[k] = word;
  }
  const std::size_t best = nearest_set_bit(equal, lags);
  alignas(32) float lanes[8];
  _mm256_store_ps(lanes, acc);
  return {r[best], best, combine_lanes(lanes, lags)};
}
#pragma GCC diagnostic pop

__attribute__((target("avx2"))) CurvePeak curve_avx2_any(const CurveInput& in, float* r) {
  return in.partner_exact_sums != nullptr ? curve_avx2<true>(in, r) : curve_avx2<false>(in, r);
}

__attribute__((target(BODYSCHEMA_AVX512))) CurvePeak curve_avx512_any(const CurveInput& in,
                                                                      float* r) {
  return in.partner_exact_sums != nullptr ? curve_avx512<true>(in, r)
                                          : curve_avx512<false>(in, r);
}
#endif

}  // namespace

CurveKernel curve_kernel_for(Isa isa) {
  switch (isa) {
    case Isa::scalar:
    case Isa::armv7em:
    case Isa::sse2:
      return curve_scalar;
#if defined(__x86_64__)
    case Isa::avx2:
      return detected_isa() >= Isa::avx2 ? curve_avx2_any : nullptr;
    case Isa::avx512:
      return detected_isa() >= Isa::avx512 ? curve_avx512_any : nullptr;
#endif
    default:
      return nullptr;
  }
}

CurveKernel curve_kernel() {
#if defined(__x86_64__)
  static const CurveKernel kernel = curve_kernel_for(detected_isa());
  return kernel;
#else
  return curve_scalar;
#endif
}

}  // namespace bodyschema::dsp::detail
