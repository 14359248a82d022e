#include "correlation_kernels.hpp"

#include <bit>
#include <climits>
#include <cstddef>
#include <cstdint>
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

#if defined(__ARM_FEATURE_DSP) && defined(__ARM_FP)
// Cortex-M4F: the whole curve in about 13.4 instructions per lag at 2T + 1 = 181, 101 per
// block of 8 in the loop and ~105 a curve for the entry, the mean and the exact peak
// (against about 28 for curve_scalar's int64 and CLZ conversion), same bits.
//
// Exact numerator, rounded once, without a 64-bit shift or a CLZ: with W = 256 w and
// NS = -256 S_i, SMULL + SMLAL give 256 N = W P + NS S_j as (hi, lo). Then
// hi = floor(N / 2^24) (|hi| < 2^23, an exact float) and lo = 256 (N mod 2^24) (at most
// 24 significant bits, so lo / 2^32 is an exact float too, one fixed-point VCVT), and
// hi + lo / 2^32 = N / 2^24 exactly: the one VADD rounds it as float(N) would be
// rounded, scaled by 2^-24. Multiplying by inv_i 2^24 (exact) instead of inv_i gives the
// same product as float(N) inv_i, so R is bit for bit curve_scalar's. (|N| < 2^47 and
// |256 S_i| < 2^28 for every valid configuration; no intermediate is subnormal.)
//
// The maximum is found in two steps. The loop keeps the largest top 16 bits of R's bit
// patterns (SSUB16 + SEL on two lags at once) and lists the blocks of 8 lags that attain
// it. For R > 0 the bit pattern orders like the value, so the exact maximum is among the
// lags whose top half is the largest: only the listed blocks are compared exactly
// afterwards, with the tie rule. If every R is negative (about 2 % of the pairs on the
// I-a stream), the largest is the smallest pattern as unsigned, one pass over r; if the
// largest top half is 0 (R = +0 or below 2^-126, not seen), floats decide.
struct ArmCurveState {
  float acc[8];
  std::uint32_t top16;  // the largest top half, in both halves of the word
};

// Blocks of 8 lags; r0-r12 and lr are the loop's (see the register list below).
#define BODYSCHEMA_CURVE_LAG(SR, SJ, SACC, P, Q)                  \
  "smull " P ", r11, r5, " P "\n\t"                              \
  "smlal " P ", r11, r6, " Q "\n\t"                              \
  "vmov s26, s27, " P ", r11\n\t"                                \
  "vcvt.f32.u32 s26, s26, #32\n\t"                               \
  "vcvt.f32.s32 s27, s27\n\t"                                    \
  "vadd.f32 " SR ", s27, s26\n\t"                                \
  "vmul.f32 " SR ", " SR ", s24\n\t"                             \
  "vmul.f32 " SR ", " SR ", " SJ "\n\t"                          \
  "vadd.f32 " SACC ", " SACC ", " SR "\n\t"
#define BODYSCHEMA_CURVE_PAIR(SR0, SR1, SJ0, SJ1, SA0, SA1)       \
  "ldrd r7, r8, [r0], #8\n\t"                                    \
  "ldrd r9, r10, [r1], #8\n\t"                                   \
  BODYSCHEMA_CURVE_LAG(SR0, SJ0, SA0, "r7", "r9")                \
  BODYSCHEMA_CURVE_LAG(SR1, SJ1, SA1, "r8", "r10")

// One block of 8 lags. R is read back from r for the top halves (two LDMs, against four
// VMOVs from the FPU).
#define BODYSCHEMA_CURVE_BLOCK                                     \
  "vldmia r2!, {s8-s15}\n\t"                                     \
  BODYSCHEMA_CURVE_PAIR("s0", "s1", "s8", "s9", "s16", "s17")       \
  BODYSCHEMA_CURVE_PAIR("s2", "s3", "s10", "s11", "s18", "s19")     \
  BODYSCHEMA_CURVE_PAIR("s4", "s5", "s12", "s13", "s20", "s21")     \
  BODYSCHEMA_CURVE_PAIR("s6", "s7", "s14", "s15", "s22", "s23")     \
  "vstm r3, {s0-s7}\n\t"                                          \
  /* Top halves of lags 0-3 and 4-7 side by side, then their maximum per half. */ \
  "ldm r3!, {r7-r10}\n\t"                                         \
  "pkhtb r7, r8, r7, asr #16\n\t"                                 \
  "pkhtb r9, r10, r9, asr #16\n\t"                                \
  "ssub16 r8, r7, r9\n\t"                                         \
  "sel r7, r7, r9\n\t"                                            \
  "ldm r3!, {r8-r11}\n\t"                                         \
  "pkhtb r8, r9, r8, asr #16\n\t"                                 \
  "pkhtb r10, r11, r10, asr #16\n\t"                              \
  "ssub16 r9, r8, r10\n\t"                                        \
  "sel r8, r8, r10\n\t"                                           \
  "ssub16 r10, r7, r8\n\t"                                        \
  "sel r7, r7, r8\n\t"                                            \
  /* The block's maximum in both halves (so words compare like their halves); a    \
     block that reaches the maximum so far is listed, one that raises it restarts  \
     the list: at the end the list holds exactly the blocks that attain it. */     \
  "ror r9, r7, #16\n\t"                                           \
  "ssub16 r10, r7, r9\n\t"                                        \
  "sel r7, r7, r9\n\t"                                            \
  "cmp r7, r12\n\t"                                               \
  "blt 2f\n\t"                                                    \
  "itt gt\n\t"                                                    \
  "movgt r12, r7\n\t"                                             \
  "vmovgt lr, s29\n\t"                                            \
  "str r3, [lr], #4\n\t"                                          \
  "2:\n\t"

// r[l], the 8 lanes' sums and the largest top half for l < 8 blocks (blocks > 0); lists
// the end (in r) of every block that attains it and returns how many.
// W = 256 w, ns = -256 S_i, inv_i24 = inv_i 2^24; p, sj, inv_j from lag 8 k; fresh: the
// lanes start at +0 instead of st.acc.
[[gnu::noinline]] std::size_t curve_blocks_armv7em(const std::int32_t* p_begin,
                                                   const std::int32_t* sj_begin,
                                                   const float* inv_j_begin, float* r,
                                                   std::size_t blocks, std::int32_t w,
                                                   std::int32_t ns_i, float inv_i24,
                                                   float** block_end, ArmCurveState& st,
                                                   bool fresh) {
  register const std::int32_t* p __asm__("r0") = p_begin;
  register const std::int32_t* sj __asm__("r1") = sj_begin;
  register const float* inv_j __asm__("r2") = inv_j_begin;
  register float* out __asm__("r3") = r;
  register const std::int32_t* p_end __asm__("r4") = p_begin + 8 * blocks;
  register std::int32_t w256 __asm__("r5") = w;
  register std::int32_t ns __asm__("r6") = ns_i;
  register std::uint32_t top __asm__("r12") = st.top16;
  register float** tops __asm__("lr") = block_end;
  register std::uintptr_t acc __asm__("r7") =
      reinterpret_cast<std::uintptr_t>(st.acc) | (fresh ? 1U : 0U);
  register float inv_i __asm__("s24") = inv_i24;
  __asm__ volatile(
      // The lanes' address, bit 0 set: start them at +0 (the first chunk; cheaper than
      // zeroing st.acc in C++, which becomes a memset call).
      "tst r7, #1\n\t"
      "bic r7, r7, #1\n\t"
      "vmov s28, r7\n\t"  // the lanes' address, for the end
      "vmov s29, lr\n\t"  // the start of the list
      "beq 4f\n\t"
      "mov r8, #0\n\t"
      "vmov s16, s17, r8, r8\n\t"
      "vmov s18, s19, r8, r8\n\t"
      "vmov s20, s21, r8, r8\n\t"
      "vmov s22, s23, r8, r8\n\t"
      "b 5f\n\t"
      "4:\n\t"
      "vldm r7, {s16-s23}\n\t"
      "5:\n\t"
      "sub r7, r4, r0\n\t"
      "tst r7, #32\n\t"  // an odd number of blocks enters at the second
      "bne 3f\n\t"
      "1:\n\t" BODYSCHEMA_CURVE_BLOCK
      "3:\n\t" BODYSCHEMA_CURVE_BLOCK
      "cmp r0, r4\n\t"
      "bne 1b\n\t"
      "vmov r7, s28\n\t"
      "vstm r7, {s16-s23}\n\t"
      : "+r"(p), "+r"(sj), "+r"(inv_j), "+r"(out), "+r"(top), "+r"(tops), "+r"(acc)
      : "r"(p_end), "r"(w256), "r"(ns), "t"(inv_i)
      : "r8", "r9", "r10", "r11", "s0", "s1", "s2", "s3", "s4", "s5", "s6", "s7", "s8", "s9",
        "s10", "s11", "s12", "s13", "s14", "s15", "s16", "s17", "s18", "s19", "s20", "s21",
        "s22", "s23", "s26", "s27", "s28", "s29", "cc", "memory");
  st.top16 = top;
  return static_cast<std::size_t>(tops - block_end);
}

// The exact pass for one key of a listed block (register RK, lag K of the block ending
// at r2): most are below the best so far (r12), one compare and branch; a larger one is
// taken at label 2K, an equal one (a tie) leaves the decision to C++.
#define BODYSCHEMA_CURVE_KEY(RK, K) \
  "cmp " RK ", r12\n\t"             \
  "bge 2" K "f\n\t"                 \
  "3" K ":\n\t"
#define BODYSCHEMA_CURVE_TAKE(RK, K, OFFSET) \
  "2" K ":\n\t"                              \
  "beq 8f\n\t"                               \
  "mov r12, " RK "\n\t"                      \
  "sub r3, r2, #" OFFSET "\n\t"              \
  "b 3" K "b\n\t"

constexpr std::size_t kArmListBlocks = 64;  // curve_armv7em: blocks of one pass (T <= 255)
constexpr std::size_t kArmNoLag = ~std::size_t{0};

struct ArmCurvePass {
  std::size_t lag;      // the peak's l, or kArmNoLag: C++ decides it from r (see below)
  std::int32_t top16;   // with kArmNoLag: <= 0 the largest top half, > 0 a tie
  std::uint32_t peak;   // R at the peak, as bits (with a lag)
  float mean;
};

// A padded curve of at most kArmListBlocks blocks in one asm block, with no C++ between
// the block loop, the mean and the peak (the driver's entry, the call with ten
// arguments, the lanes' store and reload and the exact pass in C++ cost ~235
// instructions a pair; with this ~105): the block loop above over all blocks, the lanes
// starting at +0; the eq. 8 mean from the lanes in s16-s23, in combine_lanes' order,
// divided by 2T + 1 (s25); then the exact peak among the listed blocks (the list holds
// at most every block: `listed`, kArmListBlocks entries). With M the largest top half
// (> 0: R > 0 there), every lag of R's maximum has a key (R's bits as int32) of at least
// M 2^16, so the best starts just below that; keys order like the values, and the
// first, largest key is the peak unless another lag has the same key: then (and when
// M <= 0: every R <= +0) the lag is left to C++, which applies the tie rule.
// Padded: R = -0 past the lags (key INT32_MIN), never taken.
[[gnu::always_inline]] inline ArmCurvePass curve_pass_armv7em(const CurveInput& in, float* r,
                                                              float** listed) {
  const std::size_t blocks = (in.lags + 7) / 8;
  register const std::int32_t* p __asm__("r0") = in.sums;
  register const std::int32_t* sj __asm__("r1") = in.partner_sums;
  register const float* inv_j __asm__("r2") = in.partner_inv;
  register std::uintptr_t r_lag __asm__("r3") = reinterpret_cast<std::uintptr_t>(r);
  register const std::int32_t* p_end __asm__("r4") = in.sums + 8 * blocks;
  register std::int32_t w_top __asm__("r5") = in.window * 256;
  register std::int32_t ns __asm__("r6") = in.reference_sum * -256;
  register std::uint32_t top __asm__("r12");
  register float** list __asm__("lr") = listed;
  register float inv_i __asm__("s24") = in.reference_inv * 0x1p24f;
  register float lags_f __asm__("s25") = static_cast<float>(in.lags);
  register float mean __asm__("s16");
  __asm__ volatile(
      "vmov s28, r3\n\t"  // r, for the peak's lag
      "vmov s29, lr\n\t"  // the start of the list
      "mov r12, #0x80008000\n\t"  // the largest top half so far: none
      "mov r8, #0\n\t"  // the lanes start at +0
      "vmov s16, s17, r8, r8\n\t"
      "vmov s18, s19, r8, r8\n\t"
      "vmov s20, s21, r8, r8\n\t"
      "vmov s22, s23, r8, r8\n\t"
      "sub r7, r4, r0\n\t"
      "tst r7, #32\n\t"  // an odd number of blocks enters at the second
      "bne 3f\n\t"
      "1:\n\t" BODYSCHEMA_CURVE_BLOCK
      "3:\n\t" BODYSCHEMA_CURVE_BLOCK
      "cmp r0, r4\n\t"
      "bne 1b\n\t"
      // Eq. 8: ((a0 + a1) + (a2 + a3)) + ((a4 + a5) + (a6 + a7)), over 2T + 1.
      "vadd.f32 s16, s16, s17\n\t"
      "vadd.f32 s18, s18, s19\n\t"
      "vadd.f32 s20, s20, s21\n\t"
      "vadd.f32 s22, s22, s23\n\t"
      "vadd.f32 s16, s16, s18\n\t"
      "vadd.f32 s20, s20, s22\n\t"
      "vadd.f32 s16, s16, s20\n\t"
      "vdiv.f32 s16, s16, s25\n\t"
      // The peak: M = the largest top half; not positive, C++ decides.
      "asr r5, r12, #16\n\t"
      "cmp r5, #0\n\t"
      "ble 9f\n\t"
      "lsl r12, r5, #16\n\t"
      "sub r12, r12, #1\n\t"  // the best key so far: just below M 2^16
      "vmov r0, s29\n\t"
      "6:\n\t"  // each listed block: its 8 keys in r4-r11
      "ldr r2, [r0], #4\n\t"
      "ldmdb r2, {r4-r11}\n\t"
      BODYSCHEMA_CURVE_KEY("r4", "0") BODYSCHEMA_CURVE_KEY("r5", "1")
      BODYSCHEMA_CURVE_KEY("r6", "2") BODYSCHEMA_CURVE_KEY("r7", "3")
      BODYSCHEMA_CURVE_KEY("r8", "4") BODYSCHEMA_CURVE_KEY("r9", "5")
      BODYSCHEMA_CURVE_KEY("r10", "6") BODYSCHEMA_CURVE_KEY("r11", "7")
      "cmp r0, lr\n\t"
      "bne 6b\n\t"
      "vmov r2, s28\n\t"  // the lag: (&r[l] - r) / 4
      "sub r3, r3, r2\n\t"
      "lsr r3, r3, #2\n\t"
      "b 10f\n\t"
      BODYSCHEMA_CURVE_TAKE("r4", "0", "32") BODYSCHEMA_CURVE_TAKE("r5", "1", "28")
      BODYSCHEMA_CURVE_TAKE("r6", "2", "24") BODYSCHEMA_CURVE_TAKE("r7", "3", "20")
      BODYSCHEMA_CURVE_TAKE("r8", "4", "16") BODYSCHEMA_CURVE_TAKE("r9", "5", "12")
      BODYSCHEMA_CURVE_TAKE("r10", "6", "8") BODYSCHEMA_CURVE_TAKE("r11", "7", "4")
      "8:\n\t"
      "mov r5, #1\n\t"  // a tie (M > 0)
      "9:\n\t"
      "mvn r3, #0\n\t"  // kArmNoLag
      "10:\n\t"
      : "+r"(p), "+r"(sj), "+r"(inv_j), "+r"(r_lag), "+r"(p_end), "+r"(w_top), "=r"(top),
        "+r"(list), "=t"(mean)
      : "r"(ns), "t"(inv_i), "t"(lags_f)
      : "r7", "r8", "r9", "r10", "r11", "s0", "s1", "s2", "s3", "s4", "s5", "s6", "s7", "s8",
        "s9", "s10", "s11", "s12", "s13", "s14", "s15", "s17", "s18", "s19", "s20", "s21",
        "s22", "s23", "s26", "s27", "s28", "s29", "cc", "memory");
  return {static_cast<std::size_t>(r_lag), w_top, top, mean};
}
#undef BODYSCHEMA_CURVE_TAKE
#undef BODYSCHEMA_CURVE_KEY
#undef BODYSCHEMA_CURVE_BLOCK
#undef BODYSCHEMA_CURVE_PAIR
#undef BODYSCHEMA_CURVE_LAG

// Top 16 bits of R's bit pattern.
inline std::int32_t top16(float v) {
  return static_cast<std::int16_t>(std::bit_cast<std::uint32_t>(v) >> 16U);
}

// Per 16-bit half, the smaller as unsigned (USUB16 sets GE where a >= b, SEL takes b there).
[[gnu::always_inline]] inline std::uint32_t min_halves(std::uint32_t a, std::uint32_t b) {
  std::uint32_t d;
  std::uint32_t m;
  __asm__("usub16 %0, %2, %3\n\tsel %1, %3, %2" : "=&r"(d), "=r"(m) : "r"(a), "r"(b) : "cc");
  return m;
}

// R's bit patterns, read in place (as unsigned, and as signed keys that order R > 0).
using AliasedWord [[gnu::may_alias]] = std::uint32_t;
using AliasedKey [[gnu::may_alias]] = std::int32_t;

constexpr std::size_t kArmChunkBlocks = 32;  // block maxima kept on the stack at a time

// The largest R compared as floats, the nearest to the centre attaining it (the lower
// lag first): for a largest R of +0 or below 2^-126 (not seen in practice), and ties.
std::size_t float_peak(const float* r, std::size_t lags) {
  const std::size_t centre = (lags - 1) / 2;
  float best = r[0];
  for (std::size_t l = 1; l < lags; ++l) {
    best = r[l] > best ? r[l] : best;
  }
  for (std::size_t delta = 0; delta <= centre; ++delta) {
    if (r[centre - delta] == best) return centre - delta;
    if (r[centre + delta] == best) return centre + delta;
  }
  return centre;
}

// least_pattern_armv7em's exact pass, as the curve's but for the least pattern (as
// unsigned): a pattern at most the least so far (r12) is taken at label 2K, or is a tie.
#define BODYSCHEMA_LEAST_KEY(RK, K) \
  "cmp " RK ", r12\n\t"             \
  "bls 2" K "f\n\t"                 \
  "3" K ":\n\t"
#define BODYSCHEMA_LEAST_TAKE(RK, K, OFFSET) \
  "2" K ":\n\t"                              \
  "beq 8f\n\t"                               \
  "mov r12, " RK "\n\t"                      \
  "sub r3, r1, #" OFFSET "\n\t"              \
  "b 3" K "b\n\t"

// The least bit pattern (as unsigned) among the lags of `blocks` whole blocks of r, for
// all_negative_peak: per block of 8 lags the least top half (four PKHTB put two lags' in
// a word, three USUB16 + SEL the least per half, one more after a rotation the least of
// the two), 18 instructions a block; the blocks that attain the least so far are listed
// (a smaller one restarts the list). Then each listed block's 8 patterns are compared
// with the least so far, starting just below (T + 1) 2^16 for the least top half T: the
// first, least pattern is the answer (*best its pattern) unless another lag has the same
// one, a tie: nullptr, for the tie rule in C++. 1 <= blocks <= kArmListBlocks, the
// entries of `listed`.
[[gnu::noinline]] const float* least_pattern_armv7em(const float* r, std::size_t blocks,
                                                     std::uint32_t* best, float** listed) {
  register const float* at __asm__("r0") = r;
  register const float* end __asm__("r1") = r + 8 * blocks;
  register float** list_start __asm__("r2") = listed;
  register const float* least __asm__("r3") = nullptr;
  register std::uint32_t least_bits __asm__("r12");
  register float** list __asm__("lr") = listed;
  __asm__ volatile(
      "mvn r12, #0\n\t"  // the least top half so far: none (0xFFFF in both halves)
      "1:\n\t"
      "ldm r0!, {r4-r11}\n\t"
      "pkhtb r4, r5, r4, asr #16\n\t"  // top halves of lags 1 and 0
      "pkhtb r6, r7, r6, asr #16\n\t"
      "pkhtb r8, r9, r8, asr #16\n\t"
      "pkhtb r10, r11, r10, asr #16\n\t"
      "usub16 r5, r4, r6\n\t"  // GE where r4 >= r6: take r6 there
      "sel r4, r6, r4\n\t"
      "usub16 r5, r8, r10\n\t"
      "sel r8, r10, r8\n\t"
      "usub16 r5, r4, r8\n\t"
      "sel r4, r8, r4\n\t"
      "ror r5, r4, #16\n\t"
      "usub16 r6, r4, r5\n\t"
      "sel r4, r5, r4\n\t"  // the block's least top half, in both halves
      "cmp r4, r12\n\t"
      "bhi 2f\n\t"
      "itt lo\n\t"  // a new least: the list restarts
      "movlo r12, r4\n\t"
      "movlo lr, r2\n\t"
      "str r0, [lr], #4\n\t"  // the block's end
      "2:\n\t"
      "cmp r0, r1\n\t"
      "bne 1b\n\t"
      "lsr r12, r12, #16\n\t"  // T
      "add r12, r12, #1\n\t"
      "lsl r12, r12, #16\n\t"  // the least pattern so far: (T + 1) 2^16
      "6:\n\t"
      "ldr r1, [r2], #4\n\t"
      "ldmdb r1, {r4-r11}\n\t"
      BODYSCHEMA_LEAST_KEY("r4", "0") BODYSCHEMA_LEAST_KEY("r5", "1")
      BODYSCHEMA_LEAST_KEY("r6", "2") BODYSCHEMA_LEAST_KEY("r7", "3")
      BODYSCHEMA_LEAST_KEY("r8", "4") BODYSCHEMA_LEAST_KEY("r9", "5")
      BODYSCHEMA_LEAST_KEY("r10", "6") BODYSCHEMA_LEAST_KEY("r11", "7")
      "cmp r2, lr\n\t"
      "bne 6b\n\t"
      "b 10f\n\t"
      BODYSCHEMA_LEAST_TAKE("r4", "0", "32") BODYSCHEMA_LEAST_TAKE("r5", "1", "28")
      BODYSCHEMA_LEAST_TAKE("r6", "2", "24") BODYSCHEMA_LEAST_TAKE("r7", "3", "20")
      BODYSCHEMA_LEAST_TAKE("r8", "4", "16") BODYSCHEMA_LEAST_TAKE("r9", "5", "12")
      BODYSCHEMA_LEAST_TAKE("r10", "6", "8") BODYSCHEMA_LEAST_TAKE("r11", "7", "4")
      "8:\n\t"
      "mov r3, #0\n\t"  // a tie
      "10:\n\t"
      : "+r"(at), "+r"(end), "+r"(list_start), "+r"(least), "=r"(least_bits), "+r"(list)
      :
      : "r4", "r5", "r6", "r7", "r8", "r9", "r10", "r11", "cc", "memory");
  *best = least_bits;
  return least;
}

#undef BODYSCHEMA_LEAST_TAKE
#undef BODYSCHEMA_LEAST_KEY

// Every R is negative (or -0): the largest is the smallest magnitude, i.e. the smallest
// bit pattern as unsigned, and equal values have equal patterns. Per block of 8 lags the
// least top half (two lags per USUB16 + SEL); a block whose least top half is at most the
// least so far is compared exactly (the least pattern, nearest the centre, the lower lag
// first), and a smaller top half drops what was compared before. Up to kArmListBlocks
// whole blocks in least_pattern_armv7em, given `listed` (kArmListBlocks entries).
std::size_t all_negative_peak(const float* r, std::size_t lags, float** listed) {
  const std::size_t centre = (lags - 1) / 2;
  const auto distance = [centre](std::size_t l) { return l > centre ? l - centre : centre - l; };
  const auto bits = [r](std::size_t at) { return std::bit_cast<std::uint32_t>(r[at]); };
  std::size_t best_l = centre;
  std::uint32_t run = 0xFFFFU;
  std::uint32_t best = ~0U;  // no R has this pattern (a NaN)
  const auto exact = [&](std::size_t begin, std::size_t end) {
    for (std::size_t l = begin; l < end; ++l) {
      const std::uint32_t b = bits(l);
      if (b < best || (b == best && distance(l) < distance(best_l))) {
        best = b;
        best_l = l;
      }
    }
  };
  std::size_t l = 0;
  if (listed != nullptr && lags >= 8 && lags / 8 <= kArmListBlocks) {
    const float* least = least_pattern_armv7em(r, lags / 8, &best, listed);
    if (least == nullptr) return float_peak(r, lags);  // a tie among the whole blocks
    best_l = static_cast<std::size_t>(least - r);
    l = lags / 8 * 8;
  }
  for (; l + 8 <= lags; l += 8) {
    const AliasedWord* w = reinterpret_cast<const AliasedWord*>(r + l);
    const std::uint32_t m4 =
        min_halves(min_halves(high_halves(w[0], w[1]), high_halves(w[2], w[3])),
                   min_halves(high_halves(w[4], w[5]), high_halves(w[6], w[7])));
    const std::uint32_t m = min_halves(m4, m4 >> 16U) & 0xFFFFU;
    if (m <= run) {
      if (m < run) {
        run = m;
        best = ~0U;
      }
      exact(l, l + 8);
    }
  }
  exact(l, lags);  // the lags past the last block, always compared exactly
  return best_l;
}

// Curves of any length, in chunks of kArmChunkBlocks blocks, padded or not.
[[gnu::noinline]] CurvePeak curve_chunked_armv7em(const CurveInput& in, float* r) {
  const std::size_t lags = in.lags;
  const std::size_t centre = (lags - 1) / 2;
  const std::int32_t w256 = in.window * 256;
  const std::int32_t ns = in.reference_sum * -256;
  const float inv_i24 = in.reference_inv * 0x1p24f;
  ArmCurveState st;  // the lanes start at +0 in the first chunk's block loop
  float* block_end[kArmChunkBlocks];
  // The exact maximum so far among lags whose top half is `run16`, the largest so far;
  // ties to the lag nearest the centre, the lower one first (lags come in order).
  std::int32_t run16 = INT16_MIN;
  std::int32_t best_key = INT32_MIN;
  std::size_t best_l = centre;
  const auto distance = [centre](std::size_t l) { return l > centre ? l - centre : centre - l; };
  const auto take = [&](std::size_t l, std::int32_t key) {
    if (key > best_key || distance(l) < distance(best_l)) {
      best_key = key;
      best_l = l;
    }
  };
  const auto consider = [&](std::size_t begin, std::size_t end) {
    // Most lags are below the best so far: one load, compare and branch each.
    const auto* key = reinterpret_cast<const AliasedKey*>(r);
    if (end - begin == 8) {
#pragma GCC unroll 8
      for (std::size_t k = 0; k < 8; ++k) {
        if (key[begin + k] >= best_key) take(begin + k, key[begin + k]);
      }
      return;
    }
    for (std::size_t l = begin; l < end; ++l) {
      if (key[l] >= best_key) take(l, key[l]);
    }
  };
  // True when lags with this top half count. A negative top means every lag it covers is
  // negative (or -0): those matter only if all are, and that case is decided afresh
  // below, so they are not compared here.
  const auto enter = [&](std::int32_t top) {
    if (top < run16) {
      return false;
    }
    if (top > run16) {
      run16 = top;
      best_key = INT32_MIN;
    }
    return top >= 0;
  };
  // Padded inputs give R = -0 past the lags (N = 0, inv_j = -0): that leaves every lane's
  // sum as it is (x + -0 = x) and has the least top half, so the last block needs no
  // separate pass; its R land in r's padding.
  const std::size_t blocks = in.padded ? (lags + 7) / 8 : lags / 8;
  for (std::size_t b0 = 0; b0 < blocks; b0 += kArmChunkBlocks) {
    const std::size_t nb = blocks - b0 < kArmChunkBlocks ? blocks - b0 : kArmChunkBlocks;
    const std::size_t l0 = 8 * b0;
    st.top16 = 0x80008000U;
    const std::size_t listed =
        curve_blocks_armv7em(in.sums + l0, in.partner_sums + l0, in.partner_inv + l0, r + l0,
                             nb, w256, ns, inv_i24, block_end, st, b0 == 0);
    if (enter(static_cast<std::int16_t>(st.top16 & 0xFFFFU))) {
      for (std::size_t k = 0; k < listed; ++k) {
        const auto begin = static_cast<std::size_t>(block_end[k] - r) - 8;
        consider(begin, begin + 8 < lags ? begin + 8 : lags);
      }
    }
  }
  if (blocks == 0) {
    for (float& a : st.acc) a = 0.0f;
  }
  std::int32_t tail16 = INT16_MIN;
  for (std::size_t l = 8 * blocks; l < lags; ++l) {
    // Not padded: the block loop's arithmetic, one lag at a time.
    const std::int64_t n256 =
        std::int64_t{w256} * in.sums[l] + std::int64_t{ns} * in.partner_sums[l];
    const auto hi = static_cast<std::int32_t>(n256 >> 32U);
    const auto lo = static_cast<std::uint32_t>(static_cast<std::uint64_t>(n256) & 0xFFFFFFFFU);
    const float f = static_cast<float>(hi) + static_cast<float>(lo) * 0x1p-32f;
    const float v = (f * inv_i24) * in.partner_inv[l];
    r[l] = v;
    st.acc[l % 8] += v;
    tail16 = top16(v) > tail16 ? top16(v) : tail16;
  }
  if (8 * blocks < lags && enter(tail16)) {
    consider(8 * blocks, lags);
  }
  if (run16 < 0) {
    best_l = all_negative_peak(r, lags, nullptr);
  } else if (run16 == 0) {
    best_l = float_peak(r, lags);
  }
  return {r[best_l], best_l, combine_lanes(st.acc, lags)};
}

CurvePeak curve_armv7em(const CurveInput& in, float* r) {
  if (!in.padded || in.lags > 8 * kArmListBlocks) {
    return curve_chunked_armv7em(in, r);
  }
  float* listed[kArmListBlocks];  // the blocks to compare exactly
  const ArmCurvePass pass = curve_pass_armv7em(in, r, listed);
  if (pass.lag != kArmNoLag) {
    return {std::bit_cast<float>(pass.peak), pass.lag, pass.mean};
  }
  const std::size_t lag =
      pass.top16 < 0 ? all_negative_peak(r, in.lags, listed) : float_peak(r, in.lags);
  return {r[lag], lag, pass.mean};
}

#endif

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

// Bit b set when r[first + b] == peak, for b < count (count <= 8; nothing else is read).
__attribute__((target("avx2"), always_inline)) inline unsigned hits8_avx2(
    const float* r, std::ptrdiff_t first, std::ptrdiff_t count, __m256 peak) {
  const __m256i m = _mm256_cmpgt_epi32(_mm256_set1_epi32(static_cast<int>(count)),
                                       _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7));
  const __m256 v = _mm256_maskload_ps(r + first, m);
  return static_cast<unsigned>(_mm256_movemask_ps(
      _mm256_and_ps(_mm256_cmp_ps(v, peak, _CMP_EQ_OQ), _mm256_castsi256_ps(m))));
}

// The lag nearest the centre c = (lags - 1) / 2 whose R equals `peak`, the lower one on
// a tie, scanned outward from the centre in rings of 8 distances: c - d - 7 .. c - d
// below and c + d .. c + d + 7 above. A hit in one ring is nearer than anything in a
// later ring, so the scan stops at the first. (nearest_equal_avx512 is the same scan
// with 16-lane masked compares; kept as two functions because each needs its own
// target attribute and load intrinsics.)
__attribute__((target("avx2"))) inline std::size_t nearest_equal_avx2(const float* r,
                                                                     std::size_t lags,
                                                                     float peak) {
  const __m256 p = _mm256_set1_ps(peak);
  const auto c = static_cast<std::ptrdiff_t>((lags - 1) / 2);
  const auto n = static_cast<std::ptrdiff_t>(lags);
  for (std::ptrdiff_t d = 0; c + d < n; d += 8) {
    const std::ptrdiff_t lo = c - d - 7 > 0 ? c - d - 7 : 0;
    const unsigned below = c - d < 0 ? 0U : hits8_avx2(r, lo, c - d - lo + 1, p);
    const unsigned above = hits8_avx2(r, c + d, n - (c + d) < 8 ? n - (c + d) : 8, p);
    if ((below | above) == 0) {
      continue;
    }
    const std::ptrdiff_t below_distance =
        below != 0 ? c - (lo + 31 - __builtin_clz(below)) : PTRDIFF_MAX;
    const std::ptrdiff_t above_distance = above != 0 ? d + __builtin_ctz(above) : PTRDIFF_MAX;
    return static_cast<std::size_t>(below_distance <= above_distance ? c - below_distance
                                                                    : c + above_distance);
  }
  return static_cast<std::size_t>(c);  // no lag equal to the peak cannot happen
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
  const std::size_t best = nearest_equal_avx2(r, lags, max8_avx2(top));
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

// The lag nearest the centre c = (lags - 1) / 2 whose R equals `peak`, the lower one on
// a tie. Scanned outward from the centre in rings of 16 distances, c - 16k - 15 .. c - 16k
// below and c + 16k .. c + 16k + 15 above: a hit in ring k is nearer than anything in a
// later ring, so the scan stops at the first ring with one (the peak is usually within a
// few rings of the centre).
__attribute__((target(BODYSCHEMA_AVX512))) inline std::size_t nearest_equal_avx512(
    const float* r, std::size_t lags, float peak) {
  const __m512 p = _mm512_set1_ps(peak);
  const auto c = static_cast<std::ptrdiff_t>((lags - 1) / 2);
  const auto n = static_cast<std::ptrdiff_t>(lags);
  for (std::ptrdiff_t d = 0; c + d < n; d += 16) {
    // Below: lags [max(0, c - d - 15), c - d]; bit b is lag lo + b.
    const std::ptrdiff_t lo = c - d - 15 > 0 ? c - d - 15 : 0;
    const auto below_mask =
        static_cast<__mmask16>(c - d < 0 ? 0U : (1U << (c - d - lo + 1)) - 1U);
    const auto below = static_cast<unsigned>(_mm512_mask_cmp_ps_mask(
        below_mask, _mm512_maskz_loadu_ps(below_mask, r + lo), p, _CMP_EQ_OQ));
    // Above: lags [c + d, min(n, c + d + 16)); bit b is lag c + d + b.
    const std::ptrdiff_t hi_count = n - (c + d) < 16 ? n - (c + d) : 16;
    const auto above_mask = static_cast<__mmask16>((1U << hi_count) - 1U);
    const auto above = static_cast<unsigned>(_mm512_mask_cmp_ps_mask(
        above_mask, _mm512_maskz_loadu_ps(above_mask, r + c + d), p, _CMP_EQ_OQ));
    if ((below | above) == 0) {
      continue;
    }
    // Distances from the centre: below c - (lo + top bit), above the lowest bit + d.
    const std::ptrdiff_t below_distance =
        below != 0 ? c - (lo + 31 - __builtin_clz(below)) : PTRDIFF_MAX;
    const std::ptrdiff_t above_distance =
        above != 0 ? d + __builtin_ctz(above) : PTRDIFF_MAX;
    return static_cast<std::size_t>(below_distance <= above_distance ? c - below_distance
                                                                    : c + above_distance);
  }
  return static_cast<std::size_t>(c);  // no lag equal to the peak cannot happen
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
  const std::size_t best = nearest_equal_avx512(r, lags, max8_avx2(top));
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
    case Isa::sse2:
      return curve_scalar;
#if defined(__ARM_FEATURE_DSP) && defined(__ARM_FP)
    case Isa::armv7em:
      return curve_armv7em;
#endif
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
#elif defined(__ARM_FEATURE_DSP) && defined(__ARM_FP)
  return curve_armv7em;
#else
  return curve_scalar;
#endif
}

}  // namespace bodyschema::dsp::detail
