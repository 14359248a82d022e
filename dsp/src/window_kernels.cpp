#include "window_kernels.hpp"

#include <cmath>
#include <cstring>
#include <type_traits>

#include "dsp/lag_covariance.hpp"

#if defined(__x86_64__)
#include <immintrin.h>
#endif
#if defined(__ARM_FEATURE_DSP)
#include <arm_acle.h>
#endif

namespace bodyschema::dsp::detail {

namespace {

void pack_scalar(std::uint32_t* packed, const std::int16_t* lo, const std::int16_t* hi,
                 std::size_t count) {
  for (std::size_t m = 0; m < count; ++m) {
    packed[m] = pack16(lo[m], hi[m]);
  }
}

void pack_reference_scalar(std::uint32_t* packed, const std::int16_t* lo,
                           const std::int16_t* hi, std::size_t count) {
  for (std::size_t m = 0; m < count; ++m) {
    packed[m] = pack16(lo[m], -hi[m]);
  }
}

// One window at a time; the portable path (and the only one on a microcontroller,
// where there is nothing to vectorise).
std::size_t stats_scalar(std::int32_t* sums, ExactSum* exact, float* inv,
                         std::int32_t* sq_sum0, const std::int16_t* x,
                         const std::uint32_t* /*packed*/, std::size_t lags,
                         std::size_t window) {
  std::int32_t s = 0;
  std::int32_t q = 0;
  for (std::size_t m = 0; m < window; ++m) {
    s += x[m];
    q += x[m] * x[m];
  }
  *sq_sum0 = q;
  const auto w = static_cast<std::int64_t>(window);
  std::size_t flat = 0;
  for (std::size_t l = 0;; ++l) {
    sums[l] = s;
    if (exact != nullptr) {
      exact[l] = static_cast<ExactSum>(s);
    }
    inv[l] = inverse_spread(w * q - std::int64_t{s} * s);
    flat += inv[l] == 0.0f ? 1U : 0U;
    if (l + 1 == lags) {
      break;
    }
    const std::int32_t in = x[l + window];
    const std::int32_t out = x[l];
    s += in - out;
    q += in * in - out * out;
  }
  return flat;
}

#if defined(__ARM_FEATURE_DSP) && defined(__ARM_FP)
// Cortex-M4F.
//
// pack: two samples per (possibly unaligned) word load, two words per PKHBT + PKHTB.
inline std::uint32_t load_pair(const std::int16_t* p) {
  std::uint32_t v;
  std::memcpy(&v, p, sizeof v);
  return v;
}


void pack_armv7em(std::uint32_t* packed, const std::int16_t* lo, const std::int16_t* hi,
                  std::size_t count) {
  std::size_t m = count / 8 * 8;
  if (m != 0) {
    // 8 words a turn: single LDRs (the samples need not be word aligned), PKHBT/PKHTB,
    // one STM per 4 words: 20 instructions against 28 from the C++ below.
    const std::int16_t* l = lo;
    const std::int16_t* h = hi;
    std::uint32_t* out = packed;
    const std::uint32_t* end = packed + m;
    __asm__ volatile(
        "1:\n\t"
        ".rept 2\n\t"
        "ldr r4, [%[l]], #4\n\t"
        "ldr r5, [%[l]], #4\n\t"
        "ldr r6, [%[h]], #4\n\t"
        "ldr r7, [%[h]], #4\n\t"
        "pkhbt r8, r4, r6, lsl #16\n\t"
        "pkhtb r9, r6, r4, asr #16\n\t"
        "pkhbt r10, r5, r7, lsl #16\n\t"
        "pkhtb r11, r7, r5, asr #16\n\t"
        "stmia %[out]!, {r8-r11}\n\t"
        ".endr\n\t"
        "cmp %[out], %[end]\n\t"
        "bne 1b\n\t"
        : [l] "+r"(l), [h] "+r"(h), [out] "+r"(out)
        : [end] "r"(end)
        : "r4", "r5", "r6", "r7", "r8", "r9", "r10", "r11", "cc", "memory");
  }
  for (; m + 4 <= count; m += 4) {
    const std::uint32_t l0 = load_pair(lo + m);  // x[m] | x[m + 1] << 16
    const std::uint32_t h0 = load_pair(hi + m);
    const std::uint32_t l1 = load_pair(lo + m + 2);
    const std::uint32_t h1 = load_pair(hi + m + 2);
    packed[m] = low_halves(l0, h0);
    packed[m + 1] = high_halves(l0, h0);
    packed[m + 2] = low_halves(l1, h1);
    packed[m + 3] = high_halves(l1, h1);
  }
  pack_scalar(packed + m, lo + m, hi + m, count - m);
}

// The same with the high halves negated (SSUB16 from 0: modulo 2^16 like pack16).
void pack_reference_armv7em(std::uint32_t* packed, const std::int16_t* lo,
                            const std::int16_t* hi, std::size_t count) {
  const auto two = [&](std::size_t m) {
    const std::uint32_t l2 = load_pair(lo + m);
    const auto h2 = static_cast<std::uint32_t>(
        __ssub16(0, static_cast<std::int32_t>(load_pair(hi + m))));
    packed[m] = low_halves(l2, h2);
    packed[m + 1] = high_halves(l2, h2);
  };
  if (count == 10) {  // a whole round pending (the schedule's usual case): unrolled
#pragma GCC unroll 5
    for (std::size_t m = 0; m < 10; m += 2) {
      two(m);
    }
    return;
  }
  std::size_t m = 0;
  for (; m + 2 <= count; m += 2) {
    two(m);
  }
  pack_reference_scalar(packed + m, lo + m, hi + m, count - m);
}

// stats: 11.5 instructions per lag, from the packed words p[l] = (x[l], x[l + w]) =
// (leaving, entering): S += in - out is one SMLAD with (-1, 1), -Q += out^2 - in^2 one
// SMLSD, and -256 S one more SMLAD with (256, -256). Then 256 spread = (-256 w)(-Q) +
// S (-256 S) in SMULL + SMLAL, and spread / 2^24 is formed exactly and rounded once as in
// curve_armv7em (dsp/src/correlation_kernels.cpp). 1 / sqrt(spread) =
// 2^-12 / sqrt(spread / 2^24): the square root and the quotient are the correctly rounded
// ones of the unscaled values scaled by powers of two, so the result is bit for bit
// inverse_spread(spread). A flat window (spread 0) divides by zero: the sticky DZC flag
// says so and a fix-up pass writes its 0 (rare: a dead or saturated sensor).
// Blocks of 8 lags; returns FPSCR after the loop.
[[gnu::noinline]] std::uint32_t stats_blocks_armv7em(const std::uint32_t* packed_begin,
                                                     std::int32_t* sums_out, float* inv_out,
                                                     std::size_t blocks, std::int32_t& s_io,
                                                     std::int32_t& neg_q_io,
                                                     std::int32_t window) {
  register const std::uint32_t* p __asm__("r0") = packed_begin;
  register std::int32_t* sums __asm__("r1") = sums_out;
  register float* inv __asm__("r2") = inv_out;
  register const std::uint32_t* p_end __asm__("r3") = packed_begin + 8 * blocks;
  register std::int32_t s __asm__("r4") = s_io;
  register std::int32_t neg_q __asm__("r5") = neg_q_io;
  register std::int32_t neg_s256 __asm__("r6") = s_io * -256;
  register std::int32_t neg_w256 __asm__("r7") = window * -256;
  register std::uint32_t step_s __asm__("r8") = 0x0001FFFFU;     // (-1, 1)
  register std::uint32_t step_s256 __asm__("r9") = 0xFF000100U;  // (256, -256)
  register std::uint32_t fpscr __asm__("r12");
  register float scale __asm__("s12") = 0x1p-12f;
// One lag: S in S (stored by the pair), the next S into SN (P's register or S's: P is
// read last by that SMLAD).
#define BODYSCHEMA_STATS_LAG(P, S, SN, SINV)                      \
  "smull r12, lr, r7, r5\n\t"                                    \
  "smlal r12, lr, " S ", r6\n\t"                                 \
  "vmov s8, s9, r12, lr\n\t"                                     \
  "vcvt.f32.u32 s8, s8, #32\n\t"                                 \
  "vcvt.f32.s32 s9, s9\n\t"                                      \
  "vadd.f32 s10, s9, s8\n\t"                                     \
  "vsqrt.f32 s11, s10\n\t"                                       \
  "vdiv.f32 " SINV ", s12, s11\n\t"                              \
  "smlsd r5, " P ", " P ", r5\n\t"                               \
  "smlad r6, " P ", r9, r6\n\t"                                  \
  "smlad " SN ", " P ", r8, " S "\n\t"
// Two lags: S(l) in r4, S(l + 1) in r10 (over P(l)), both stored at once, S(l + 2) in r4.
#define BODYSCHEMA_STATS_PAIR(SINV0, SINV1)                       \
  "ldrd r10, r11, [r0], #8\n\t"                                  \
  BODYSCHEMA_STATS_LAG("r10", "r4", "r10", SINV0)                 \
  "strd r4, r10, [r1], #8\n\t"                                   \
  BODYSCHEMA_STATS_LAG("r11", "r10", "r4", SINV1)
  __asm__ volatile(
      "vmrs r12, fpscr\n\t"
      "bic r12, r12, #2\n\t"  // DZC
      "vmsr fpscr, r12\n\t"
      "1:\n\t"
      BODYSCHEMA_STATS_PAIR("s0", "s1")
      BODYSCHEMA_STATS_PAIR("s2", "s3")
      BODYSCHEMA_STATS_PAIR("s4", "s5")
      BODYSCHEMA_STATS_PAIR("s6", "s7")
      "vstmia r2!, {s0-s7}\n\t"
      "cmp r0, r3\n\t"
      "bne 1b\n\t"
      "vmrs r12, fpscr\n\t"
      : "+r"(p), "+r"(sums), "+r"(inv), "+r"(s), "+r"(neg_q), "+r"(neg_s256), "=r"(fpscr)
      : "r"(p_end), "r"(neg_w256), "r"(step_s), "r"(step_s256), "t"(scale)
      : "r10", "r11", "lr", "s0", "s1", "s2", "s3", "s4", "s5", "s6", "s7", "s8", "s9", "s10",
        "s11", "cc", "memory");
#undef BODYSCHEMA_STATS_PAIR
#undef BODYSCHEMA_STATS_LAG
  s_io = s;
  neg_q_io = neg_q;
  return fpscr;
}

// From the packed words alone (x[m] is the low half of packed[m], x[m + w] the high
// half), so the partner needs no raw copy (kPartnerRaw); x is not read. packed holds
// lags rounded up to 8 words (LagCovariance::packed_length): the last block runs whole,
// its windows past the lags are written to sums and inv (their padding) but not counted.
std::size_t stats_armv7em(std::int32_t* sums, ExactSum* /*exact*/, float* inv,
                          std::int32_t* sq_sum0, const std::int16_t* /*x*/,
                          const std::uint32_t* packed, std::size_t lags, std::size_t window) {
  // The first window: S += the low half (SXTAH), Q += its square (SMLABB).
  // Four words a turn: one LDM, two low halves side by side (PKHBT), then S and Q two
  // samples at a time with SMLAD by (1, 1) and by themselves (integers: the same sums).
  std::int32_t s = 0;
  std::int32_t q = 0;
  std::size_t m = window / 4 * 4;
  if (m != 0) {
    const std::uint32_t* p = packed;
    const std::uint32_t* end = packed + m;
    const std::uint32_t ones = 0x00010001U;
    __asm__ volatile(
        "1:\n\t"
        "ldmia %[p]!, {r4-r7}\n\t"
        "pkhbt r4, r4, r5, lsl #16\n\t"
        "pkhbt r6, r6, r7, lsl #16\n\t"
        "smlad %[s], r4, %[ones], %[s]\n\t"
        "smlad %[q], r4, r4, %[q]\n\t"
        "smlad %[s], r6, %[ones], %[s]\n\t"
        "smlad %[q], r6, r6, %[q]\n\t"
        "cmp %[p], %[end]\n\t"
        "bne 1b\n\t"
        : [s] "+r"(s), [q] "+r"(q), [p] "+r"(p)
        : [end] "r"(end), [ones] "r"(ones)
        : "r4", "r5", "r6", "r7", "cc", "memory");
  }
  for (; m < window; ++m) {
    __asm__("sxtah %0, %0, %2\n\tsmlabb %1, %2, %2, %1" : "+r"(s), "+r"(q) : "r"(packed[m]));
  }
  *sq_sum0 = q;
  const std::size_t blocks = (lags + 7) / 8;
  std::size_t flat = 0;
  {
    std::int32_t neg_q = -q;
    const std::uint32_t fpscr = stats_blocks_armv7em(packed, sums, inv, blocks, s, neg_q,
                                                     static_cast<std::int32_t>(window));
    if ((fpscr & 2U) != 0) {
      for (std::size_t l = 0; l < 8 * blocks; ++l) {
        if (inv[l] > 1.0f) {  // +inf: the division by a zero spread
          inv[l] = 0.0f;
          flat += l < lags ? 1U : 0U;
        }
      }
    }
  }
  return flat;
}
#endif

#if defined(__x86_64__)
static_assert(std::is_same_v<ExactSum, double>, "the x86 kernels take the exact sums in double");

__attribute__((target("avx2"))) void pack_avx2(std::uint32_t* packed, const std::int16_t* low,
                                               const std::int16_t* high, std::size_t count) {
  std::size_t m = 0;
  for (; m + 16 <= count; m += 16) {
    const __m256i lo = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(low + m));
    const __m256i hi = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(high + m));
    // unpack works within 128-bit lanes: fix the order of the two halves afterwards.
    const __m256i a = _mm256_unpacklo_epi16(lo, hi);  // m 0-3, 8-11
    const __m256i b = _mm256_unpackhi_epi16(lo, hi);  // m 4-7, 12-15
    _mm256_storeu_si256(reinterpret_cast<__m256i*>(packed + m),
                        _mm256_permute2x128_si256(a, b, 0x20));
    _mm256_storeu_si256(reinterpret_cast<__m256i*>(packed + m + 8),
                        _mm256_permute2x128_si256(a, b, 0x31));
  }
  pack_scalar(packed + m, low + m, high + m, count - m);
}

// Inclusive prefix sum of 8 int32 lanes.
__attribute__((target("avx2"), always_inline)) inline __m256i scan8_avx2(__m256i v) {
  __m256i low_up = _mm256_permute2x128_si256(v, v, 0x08);  // [0, v0..v3]
  v = _mm256_add_epi32(v, _mm256_alignr_epi8(v, low_up, 12));
  low_up = _mm256_permute2x128_si256(v, v, 0x08);
  v = _mm256_add_epi32(v, _mm256_alignr_epi8(v, low_up, 8));
  return _mm256_add_epi32(v, _mm256_permute2x128_si256(v, v, 0x08));
}

__attribute__((target("avx2"), always_inline)) inline __m256 spread8_avx2(__m256i s, __m256i q,
                                                                          __m256d w) {
  const __m256d s_lo = _mm256_cvtepi32_pd(_mm256_castsi256_si128(s));
  const __m256d s_hi = _mm256_cvtepi32_pd(_mm256_extracti128_si256(s, 1));
  const __m256d q_lo = _mm256_cvtepi32_pd(_mm256_castsi256_si128(q));
  const __m256d q_hi = _mm256_cvtepi32_pd(_mm256_extracti128_si256(q, 1));
  const __m256d v_lo = _mm256_sub_pd(_mm256_mul_pd(w, q_lo), _mm256_mul_pd(s_lo, s_lo));
  const __m256d v_hi = _mm256_sub_pd(_mm256_mul_pd(w, q_hi), _mm256_mul_pd(s_hi, s_hi));
  return _mm256_set_m128(_mm256_cvtpd_ps(v_hi), _mm256_cvtpd_ps(v_lo));
}

// Window sums 8 lags at a time: S(l + 1) - S(l) = x[l + w] - x[l], so a block is the
// previous block's last sum plus a prefix sum of those differences; likewise Q with
// x[l + w]^2 - x[l]^2 = (x[l + w] + x[l]) (x[l + w] - x[l]).
__attribute__((target("avx2"))) std::size_t stats_avx2(std::int32_t* sums, ExactSum* exact,
                                                       float* inv, std::int32_t* sq_sum0,
                                                       const std::int16_t* x,
                                                       const std::uint32_t* /*packed*/,
                                                       std::size_t lags, std::size_t window) {
  std::int32_t s0 = 0;
  std::int32_t q0 = 0;
  for (std::size_t m = 0; m < window; ++m) {
    s0 += x[m];
    q0 += x[m] * x[m];
  }
  *sq_sum0 = q0;
  const __m256d w = _mm256_set1_pd(static_cast<double>(window));
  const __m256 one = _mm256_set1_ps(1.0f);
  const __m256 zero = _mm256_setzero_ps();
  const __m256i last = _mm256_set1_epi32(7);
  const __m256i iota = _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7);
  __m256i carry_s = _mm256_set1_epi32(s0);  // S at the first lag of the block
  __m256i carry_q = _mm256_set1_epi32(q0);
  std::size_t flat = 0;
  for (std::size_t l = 0; l < lags; l += 8) {
    const std::size_t n = lags - l < 8 ? lags - l : 8;
    const __m256i valid = _mm256_cmpgt_epi32(_mm256_set1_epi32(static_cast<int>(n)), iota);
    // Differences leading from lag l + k to l + k + 1; the last valid lane's difference
    // is never used, so the lanes past the data may read zeros.
    __m128i in16;
    __m128i out16;
    if (n == 8 && l + 8 + window <= lags - 1 + window) {
      in16 = _mm_loadu_si128(reinterpret_cast<const __m128i*>(x + l + window));
      out16 = _mm_loadu_si128(reinterpret_cast<const __m128i*>(x + l));
    } else {
      alignas(16) std::int16_t in_buf[8] = {0, 0, 0, 0, 0, 0, 0, 0};
      alignas(16) std::int16_t out_buf[8] = {0, 0, 0, 0, 0, 0, 0, 0};
      for (std::size_t k = 0; k + 1 < n; ++k) {
        in_buf[k] = x[l + k + window];
        out_buf[k] = x[l + k];
      }
      in16 = _mm_load_si128(reinterpret_cast<const __m128i*>(in_buf));
      out16 = _mm_load_si128(reinterpret_cast<const __m128i*>(out_buf));
    }
    const __m256i in = _mm256_cvtepi16_epi32(in16);
    const __m256i out = _mm256_cvtepi16_epi32(out16);
    const __m256i ds = _mm256_sub_epi32(in, out);
    const __m256i dq = _mm256_mullo_epi32(_mm256_add_epi32(in, out), ds);
    const __m256i inc_s = scan8_avx2(ds);
    const __m256i inc_q = scan8_avx2(dq);
    const __m256i s = _mm256_add_epi32(carry_s, _mm256_sub_epi32(inc_s, ds));
    const __m256i q = _mm256_add_epi32(carry_q, _mm256_sub_epi32(inc_q, dq));
    carry_s = _mm256_add_epi32(carry_s, _mm256_permutevar8x32_epi32(inc_s, last));
    carry_q = _mm256_add_epi32(carry_q, _mm256_permutevar8x32_epi32(inc_q, last));
    const __m256 f = spread8_avx2(s, q, w);
    const __m256 positive = _mm256_cmp_ps(f, zero, _CMP_GT_OQ);
    const __m256 r = _mm256_div_ps(one, _mm256_sqrt_ps(_mm256_blendv_ps(one, f, positive)));
    const __m256 result = _mm256_and_ps(r, positive);
    _mm256_maskstore_epi32(sums + l, valid, s);
    _mm256_maskstore_ps(inv + l, valid, result);
    if (exact != nullptr) {
      // Whole vectors: the exact array is padded to lag_stride, a multiple of 8.
      _mm256_storeu_pd(exact + l, _mm256_cvtepi32_pd(_mm256_castsi256_si128(s)));
      _mm256_storeu_pd(exact + l + 4, _mm256_cvtepi32_pd(_mm256_extracti128_si256(s, 1)));
    }
    const auto flat_lanes = static_cast<unsigned>(
        _mm256_movemask_ps(_mm256_andnot_ps(positive, _mm256_castsi256_ps(valid))));
    flat += static_cast<std::size_t>(__builtin_popcount(flat_lanes));
  }
  return flat;
}

#define BODYSCHEMA_AVX512 "avx512f,avx512bw,avx512dq,avx512vl,avx512vnni"

#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"

__attribute__((target(BODYSCHEMA_AVX512))) void pack_avx512(std::uint32_t* packed,
                                                            const std::int16_t* low,
                                                            const std::int16_t* high,
                                                            std::size_t count) {
  for (std::size_t m = 0; m < count; m += 16) {
    const std::size_t n = count - m < 16 ? count - m : 16;
    const auto mask = static_cast<__mmask16>((1U << n) - 1U);
    const __m512i lo = _mm512_cvtepu16_epi32(_mm256_maskz_loadu_epi16(mask, low + m));
    const __m512i hi = _mm512_cvtepu16_epi32(_mm256_maskz_loadu_epi16(mask, high + m));
    _mm512_mask_storeu_epi32(packed + m, mask, _mm512_or_si512(lo, _mm512_slli_epi32(hi, 16)));
  }
}

// Inclusive prefix sum of 16 int32 lanes: shifts across lanes by 1, 2, 4, 8 elements.
__attribute__((target(BODYSCHEMA_AVX512), always_inline)) inline __m512i scan16_avx512(
    __m512i v) {
  const __m512i zero = _mm512_setzero_si512();
  v = _mm512_add_epi32(v, _mm512_alignr_epi32(v, zero, 15));
  v = _mm512_add_epi32(v, _mm512_alignr_epi32(v, zero, 14));
  v = _mm512_add_epi32(v, _mm512_alignr_epi32(v, zero, 12));
  return _mm512_add_epi32(v, _mm512_alignr_epi32(v, zero, 8));
}

__attribute__((target(BODYSCHEMA_AVX512), always_inline)) inline __m256 spread8_avx512(
    __m256i s, __m256i q, __m512d w, double* exact) {
  const __m512d sd = _mm512_cvtepi32_pd(s);
  if (exact != nullptr) {
    _mm512_storeu_pd(exact, sd);  // the exact array is padded to lag_stride (8 | stride)
  }
  // w Q and S^2 are exact in double, so the fused form rounds to the same value.
  return _mm512_cvtpd_ps(_mm512_fmsub_pd(w, _mm512_cvtepi32_pd(q), _mm512_mul_pd(sd, sd)));
}

__attribute__((target(BODYSCHEMA_AVX512))) std::size_t stats_avx512(std::int32_t* sums,
                                                                    ExactSum* exact,
                                                                    float* inv,
                                                                    std::int32_t* sq_sum0,
                                                                    const std::int16_t* x,
                                                                    const std::uint32_t* /*packed*/,
                                                                    std::size_t lags,
                                                                    std::size_t window) {
  std::int32_t s0 = 0;
  std::int32_t q0 = 0;
  for (std::size_t m = 0; m < window; ++m) {
    s0 += x[m];
    q0 += x[m] * x[m];
  }
  *sq_sum0 = q0;
  const __m512d w = _mm512_set1_pd(static_cast<double>(window));
  const __m512 one = _mm512_set1_ps(1.0f);
  const __m512i last = _mm512_set1_epi32(15);
  __m512i carry_s = _mm512_set1_epi32(s0);
  __m512i carry_q = _mm512_set1_epi32(q0);
  std::size_t flat = 0;
  for (std::size_t l = 0; l < lags; l += 16) {
    const std::size_t n = lags - l < 16 ? lags - l : 16;
    const auto valid = static_cast<__mmask16>((1U << n) - 1U);
    // The difference out of the last lag is never used: do not read past the data.
    const auto step = static_cast<__mmask16>(valid >> 1U | (n == 16 && l + 16 < lags ? 0x8000U : 0U));
    const __m512i in = _mm512_cvtepi16_epi32(_mm256_maskz_loadu_epi16(step, x + l + window));
    const __m512i out = _mm512_cvtepi16_epi32(_mm256_maskz_loadu_epi16(step, x + l));
    const __m512i ds = _mm512_sub_epi32(in, out);
    const __m512i dq = _mm512_mullo_epi32(_mm512_add_epi32(in, out), ds);
    const __m512i inc_s = scan16_avx512(ds);
    const __m512i inc_q = scan16_avx512(dq);
    const __m512i s = _mm512_add_epi32(carry_s, _mm512_sub_epi32(inc_s, ds));
    const __m512i q = _mm512_add_epi32(carry_q, _mm512_sub_epi32(inc_q, dq));
    carry_s = _mm512_add_epi32(carry_s, _mm512_permutexvar_epi32(last, inc_s));
    carry_q = _mm512_add_epi32(carry_q, _mm512_permutexvar_epi32(last, inc_q));
    const __m256 f_lo = spread8_avx512(_mm512_castsi512_si256(s), _mm512_castsi512_si256(q),
                                       w, exact == nullptr ? nullptr : exact + l);
    const __m256 f_hi =
        spread8_avx512(_mm512_extracti64x4_epi64(s, 1), _mm512_extracti64x4_epi64(q, 1), w,
                       exact == nullptr || n <= 8 ? nullptr : exact + l + 8);
    const __m512 f = _mm512_insertf32x8(_mm512_castps256_ps512(f_lo), f_hi, 1);
    const __mmask16 positive = _mm512_cmp_ps_mask(f, _mm512_setzero_ps(), _CMP_GT_OQ);
    const __m512 r = _mm512_div_ps(one, _mm512_sqrt_ps(_mm512_mask_blend_ps(positive, one, f)));
    _mm512_mask_storeu_epi32(sums + l, valid, s);
    _mm512_mask_storeu_ps(inv + l, valid, _mm512_maskz_mov_ps(positive, r));
    flat += static_cast<std::size_t>(
        __builtin_popcount(static_cast<unsigned>(valid & static_cast<__mmask16>(~positive))));
  }
  return flat;
}

#pragma GCC diagnostic pop
#endif

}  // namespace

WindowKernels window_kernels_for(Isa isa) {
  switch (isa) {
    case Isa::scalar:
    case Isa::sse2:
      return {pack_scalar, pack_reference_scalar, stats_scalar};
#if defined(__ARM_FEATURE_DSP) && defined(__ARM_FP)
    case Isa::armv7em:
      return {pack_armv7em, pack_reference_armv7em, stats_armv7em, true};
#endif
#if defined(__x86_64__)
    case Isa::avx2:
      return detected_isa() >= Isa::avx2
                 ? WindowKernels{pack_avx2, pack_reference_scalar, stats_avx2}
                 : WindowKernels{};
    case Isa::avx512:
      return detected_isa() >= Isa::avx512
                 ? WindowKernels{pack_avx512, pack_reference_scalar, stats_avx512}
                 : WindowKernels{};
#endif
    default:
      return {};
  }
}

}  // namespace bodyschema::dsp::detail
