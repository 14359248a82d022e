#include "smoothed_kernels.hpp"

#include <cstdint>
#include <initializer_list>

#include "bit_blocks.hpp"
#include "dsp/estimator_config.hpp"

#if defined(__x86_64__)
#include <immintrin.h>
#endif

namespace bodyschema::dsp::detail {

std::size_t smoothed_scalar(float* a, float* b, const float* r, const float* partner_sd,
                            float sd_i, float rate, std::size_t lags, std::size_t max_lag) {
  for (std::size_t l = 0; l < lags; ++l) {
    const float weight = sd_i * partner_sd[l];
    a[l] += rate * (weight * r[l] - a[l]);
    b[l] += rate * (weight - b[l]);
  }
  // The highest interior local maximum of a / b (compared by cross-multiplication,
  // b > 0 once folded). A curve that keeps rising to d = +-T has its maximum outside
  // the lags searched: slowly varying independent signals do that, a delay does not,
  // so the ends never count. Ties keep the lag nearest to d = 0, then the negative one.
  const auto above = [&](std::size_t x, std::size_t y) { return a[x] * b[y] > a[y] * b[x]; };
  const auto is_peak = [&](std::size_t l) {
    return l > 0 && l + 1 < lags && !above(l - 1, l) && !above(l + 1, l);
  };
  std::size_t best = lags;  // none yet
  for (std::size_t delta = 0; delta < max_lag; ++delta) {
    for (const std::size_t l : {max_lag - delta, max_lag + delta}) {
      if (is_peak(l) && (best == lags || above(l, best))) {
        best = l;
      }
      if (delta == 0) break;
    }
  }
  return best;
}

namespace {

#if defined(__x86_64__)
constexpr std::size_t kPeakWords = (lag_count(kMaxLag) + 63) / 64;

// The highest set bit at or below `from` (>= 1), or 0 when there is none (bit 0 is never
// a candidate).
inline std::size_t highest_at_or_below(const std::uint64_t* bits, std::size_t from) {
  std::size_t word = from / 64;
  std::uint64_t m = bits[word] & (from % 64 == 63 ? ~std::uint64_t{0}
                                                  : (std::uint64_t{1} << (from % 64 + 1)) - 1U);
  while (m == 0) {
    if (word == 0) return 0;
    m = bits[--word];
  }
  return word * 64 + 63 - static_cast<std::size_t>(__builtin_clzll(m));
}

// The lowest set bit at or above `from` and at most `last`, or `last + 1` when none.
inline std::size_t lowest_at_or_above(const std::uint64_t* bits, std::size_t from,
                                      std::size_t last) {
  if (from > last) return last + 1;
  std::size_t word = from / 64;
  std::uint64_t m = bits[word] & (~std::uint64_t{0} << (from % 64));
  while (m == 0) {
    if (++word > last / 64) return last + 1;
    m = bits[word];
  }
  const std::size_t l = word * 64 + static_cast<std::size_t>(__builtin_ctzll(m));
  return l <= last ? l : last + 1;
}

// AVX2 (no FMA: the products and sums round as the scalar variant's do). A and B 8 lags
// at a time; the local maxima 8 candidates at a time into a bit set; then the scalar
// variant's outward scan, visiting only the local maxima, in its order.
__attribute__((target("avx2"))) std::size_t smoothed_avx2(float* a, float* b, const float* r,
                                                          const float* partner_sd, float sd_i,
                                                          float rate, std::size_t lags,
                                                          std::size_t max_lag) {
  if (lags > lag_count(kMaxLag)) {  // the bit set below holds 2 kMaxLag + 1 lags
    return smoothed_scalar(a, b, r, partner_sd, sd_i, rate, lags, max_lag);
  }
  const __m256 sd = _mm256_set1_ps(sd_i);
  const __m256 k = _mm256_set1_ps(rate);
  std::size_t l = 0;
  for (; l + 8 <= lags; l += 8) {
    const __m256 weight = _mm256_mul_ps(sd, _mm256_loadu_ps(partner_sd + l));
    const __m256 av = _mm256_loadu_ps(a + l);
    const __m256 bv = _mm256_loadu_ps(b + l);
    const __m256 weighted = _mm256_mul_ps(weight, _mm256_loadu_ps(r + l));
    _mm256_storeu_ps(a + l, _mm256_add_ps(av, _mm256_mul_ps(k, _mm256_sub_ps(weighted, av))));
    _mm256_storeu_ps(b + l, _mm256_add_ps(bv, _mm256_mul_ps(k, _mm256_sub_ps(weight, bv))));
  }
  for (; l < lags; ++l) {
    const float weight = sd_i * partner_sd[l];
    a[l] += rate * (weight * r[l] - a[l]);
    b[l] += rate * (weight - b[l]);
  }
  if (lags < 3) return lags;  // no interior lag (T >= 1 gives 3 or more)

  // Candidates l in [1, lags - 2]: neither neighbour above l.
  std::uint64_t bits[kPeakWords] = {};
  l = 1;
  BlockBits blocks(bits);
  for (; l + 8 <= lags - 1; l += 8) {
    const __m256 a_before = _mm256_loadu_ps(a + l - 1);
    const __m256 a_here = _mm256_loadu_ps(a + l);
    const __m256 a_after = _mm256_loadu_ps(a + l + 1);
    const __m256 b_before = _mm256_loadu_ps(b + l - 1);
    const __m256 b_here = _mm256_loadu_ps(b + l);
    const __m256 b_after = _mm256_loadu_ps(b + l + 1);
    const __m256 before_above = _mm256_cmp_ps(_mm256_mul_ps(a_before, b_here),
                                              _mm256_mul_ps(a_here, b_before), _CMP_GT_OQ);
    const __m256 after_above = _mm256_cmp_ps(_mm256_mul_ps(a_after, b_here),
                                             _mm256_mul_ps(a_here, b_after), _CMP_GT_OQ);
    const auto either = static_cast<std::uint32_t>(
        _mm256_movemask_ps(_mm256_or_ps(before_above, after_above)));
    blocks.add(l, ~either & 0xFFU);
  }
  blocks.finish(l);
  for (; l + 1 < lags; ++l) {
    if (!(a[l - 1] * b[l] > a[l] * b[l - 1]) && !(a[l + 1] * b[l] > a[l] * b[l + 1])) {
      bits[l / 64] |= std::uint64_t{1} << (l % 64);
    }
  }

  // The scalar scan's order: l = T, then T - delta before T + delta for delta = 1 ..
  // T - 1 (candidates lie in [1, 2T - 1]).
  const std::size_t last = 2 * max_lag - 1;
  std::size_t down = highest_at_or_below(bits, max_lag);    // 0: none left
  std::size_t up = lowest_at_or_above(bits, max_lag + 1, last);  // last + 1: none left
  std::size_t best = lags;
  while (down != 0 || up <= last) {
    std::size_t c;
    if (up > last || (down != 0 && max_lag - down <= up - max_lag)) {
      c = down;
      down = down > 1 ? highest_at_or_below(bits, down - 1) : 0;
    } else {
      c = up;
      up = lowest_at_or_above(bits, up + 1, last);
    }
    if (best == lags || a[c] * b[best] > a[best] * b[c]) best = c;
  }
  return best;
}
#endif

}  // namespace

SmoothedKernel smoothed_kernel_for(Isa isa) {
  switch (isa) {
    case Isa::scalar:
    case Isa::armv7em:
    case Isa::sse2:
      return smoothed_scalar;
#if defined(__x86_64__)
    case Isa::avx2:
    case Isa::avx512:
      return detected_isa() >= isa ? smoothed_avx2 : nullptr;
#endif
    default:
      return nullptr;
  }
}

SmoothedKernel smoothed_kernel() {
#if defined(__x86_64__)
  static const SmoothedKernel kernel = smoothed_kernel_for(detected_isa());
  return kernel;
#else
  return smoothed_scalar;
#endif
}

}  // namespace bodyschema::dsp::detail
