#include "dsp/confident_distance.hpp"

#include "bit_blocks.hpp"
#include "peak_kernels.hpp"

#include <cmath>

#include <cstddef>
#include <cstdint>

#if defined(__x86_64__)
#include <immintrin.h>
#endif

namespace bodyschema::dsp {

namespace {

std::size_t distance_from_zero(std::size_t index, std::size_t centre) {
  return index > centre ? index - centre : centre - index;
}

inline float larger(float a, float b) { return a > b ? a : b; }
inline float smaller(float a, float b) { return a < b ? a : b; }

// Maximum and minimum of 8 consecutive values, as a tree (no dependency chain).
inline void block_range(const float* q, float& hi, float& lo) {
  hi = larger(larger(larger(q[0], q[1]), larger(q[2], q[3])),
              larger(larger(q[4], q[5]), larger(q[6], q[7])));
  lo = smaller(smaller(smaller(q[0], q[1]), smaller(q[2], q[3])),
               smaller(smaller(q[4], q[5]), smaller(q[6], q[7])));
}

// Checks lag m as a secondary peak (the valley so far already includes r[m]).
inline void consider(std::span<const float> r, std::size_t m, float valley, float dip,
                     float floor, PeakAssessment& out) {
  const std::size_t n = r.size();
  const float v = r[m];
  if (v < floor || m == 0 || m + 1 >= n) return;
  if (!(v >= r[m - 1] && v > r[m + 1] && v - valley >= dip)) return;
  out.ambiguous = true;
  const std::size_t centre = n / 2;
  const std::size_t dm = distance_from_zero(m, centre);
  const std::size_t dc = distance_from_zero(out.index, centre);
  if (dm < dc || (dm == dc && m < out.index)) {
    out.index = m;
    out.value = v;
  }
}

// Walks from `best` to one end of the curve; for every separated secondary peak at least
// `floor`, flags ambiguity and keeps the one nearest d = 0 in `out`. Blocks of 8 lags
// whose maximum is under the floor hold no candidate: only their minimum matters (the
// valley), so they are taken whole.
void scan_side(std::span<const float> r, std::size_t best, bool right, float dip, float floor,
               PeakAssessment& out) {
  constexpr std::size_t kBlock = 8;
  const std::size_t n = r.size();
  float valley = r[best];
  if (right) {
    std::size_t m = best + 1;
    while (m < n) {
      if (m + kBlock <= n) {
        float hi = 0.0f;
        float lo = 0.0f;
        block_range(r.data() + m, hi, lo);
        if (hi < floor) {
          valley = lo < valley ? lo : valley;
          m += kBlock;
          continue;
        }
      }
      const std::size_t end = m + kBlock < n ? m + kBlock : n;
      for (; m < end; ++m) {
        valley = r[m] < valley ? r[m] : valley;
        consider(r, m, valley, dip, floor, out);
      }
    }
  } else {
    std::size_t m = best;  // one past the next lag to look at
    while (m > 0) {
      if (m >= kBlock) {
        float hi = 0.0f;
        float lo = 0.0f;
        block_range(r.data() + (m - kBlock), hi, lo);
        if (hi < floor) {
          valley = lo < valley ? lo : valley;
          m -= kBlock;
          continue;
        }
      }
      const std::size_t end = m >= kBlock ? m - kBlock : 0;
      while (m > end) {
        --m;
        valley = r[m] < valley ? r[m] : valley;
        consider(r, m, valley, dip, floor, out);
      }
    }
  }
}

// Where the chosen peak sits: interior or not, and its sub-sample offset (a parabola
// through it and its neighbours).
void finish(std::span<const float> r, PeakAssessment& out) {
  const std::size_t n = r.size();
  const std::size_t l = out.index;
  out.interior = l > 0 && l + 1 < n;
  if (out.interior) {
    const float a = r[l - 1];
    const float b = r[l];
    const float c = r[l + 1];
    const float curvature = a - 2.0f * b + c;
    if (curvature < 0.0f) {
      float offset = 0.5f * (a - c) / curvature;
      offset = offset > 0.5f ? 0.5f : (offset < -0.5f ? -0.5f : offset);
      out.offset_lags = offset;
    }
  }
}

}  // namespace

PeakAssessment detail::assess_peak_scalar(std::span<const float> r, std::size_t best, float dip,
                                          float ratio) {
  PeakAssessment out;
  const std::size_t n = r.size();
  out.index = best;
  if (best >= n) return out;
  out.value = r[best];
  if (n < 3) return out;
  const float floor = r[best] > 0.0f ? ratio * r[best] : r[best];
  // Most curves have nothing outside the main lobe (the run of lags >= floor around the
  // maximum) that reaches the floor: then there is no secondary peak, as long as the lobe
  // itself cannot hold a dip of `dip` (r[best] - floor < dip: always so for R <= 1 at
  // kAmbiguityRatio). The count is a plain compare-and-add loop, which compilers
  // vectorise.
  std::size_t lo = best;
  while (lo > 0 && r[lo - 1] >= floor) --lo;
  std::size_t hi = best;
  while (hi + 1 < n && r[hi + 1] >= floor) ++hi;
  std::size_t reaching = 0;
  for (std::size_t l = 0; l < lo; ++l) reaching += r[l] >= floor ? 1U : 0U;
  for (std::size_t l = hi + 1; l < n; ++l) reaching += r[l] >= floor ? 1U : 0U;
  if (reaching != 0 || !(r[best] - floor < dip)) {
    scan_side(r, best, false, dip, floor, out);
    scan_side(r, best, true, dip, floor, out);
  }
  finish(r, out);
  return out;
}

namespace {

#if defined(__x86_64__)
constexpr std::size_t kMaxCurve = lag_count(kMaxLag);
constexpr std::size_t kCurveWords = (kMaxCurve + 63) / 64;

inline bool bit(const std::uint64_t* bits, std::size_t l) {
  return ((bits[l / 64] >> (l % 64)) & 1U) != 0;
}

// The scalar variant's rule without its branchy walks: which lags reach the floor as a
// bit set (8 lags a compare), the lobe and the count from it, the valleys as running
// minima, and the secondary peaks' four tests 8 lags at a time. The peak chosen is the
// least (|m - centre|, m) over the maximum and the secondary peaks, which is what the
// scalar walk keeps whatever the order it meets them in. Curves longer than 2 kMaxLag + 1
// or shorter than 16 lags go to the scalar variant.
__attribute__((target("avx2"))) PeakAssessment assess_peak_avx2(std::span<const float> r,
                                                                std::size_t best, float dip,
                                                                float ratio) {
  const std::size_t n = r.size();
  if (n < 16 || n > kMaxCurve || best >= n) {
    return detail::assess_peak_scalar(r, best, dip, ratio);
  }
  PeakAssessment out;
  out.index = best;
  out.value = r[best];
  const float* v = r.data();
  const float floor = v[best] > 0.0f ? ratio * v[best] : v[best];
  const __m256 f = _mm256_set1_ps(floor);
  std::uint64_t ge[kCurveWords] = {};
  const std::size_t words = (n + 63) / 64;
  {
    std::size_t l = 0;
    detail::BlockBits blocks(ge);
    for (; l + 8 <= n; l += 8) {
      blocks.add(l, static_cast<std::uint64_t>(_mm256_movemask_ps(
                        _mm256_cmp_ps(_mm256_loadu_ps(v + l), f, _CMP_GE_OQ))));
    }
    blocks.finish(l);
    for (; l < n; ++l) {
      if (v[l] >= floor) ge[l / 64] |= std::uint64_t{1} << (l % 64);
    }
  }
  std::size_t lo = best;
  while (lo > 0 && bit(ge, lo - 1)) --lo;
  std::size_t hi = best;
  while (hi + 1 < n && bit(ge, hi + 1)) ++hi;
  std::size_t reaching = 0;
  for (std::size_t w = 0; w < words; ++w) {
    reaching += static_cast<std::size_t>(__builtin_popcountll(ge[w]));
  }
  for (std::size_t l = lo; l <= hi; ++l) reaching -= bit(ge, l) ? 1U : 0U;
  if (reaching != 0 || !(v[best] - floor < dip)) {
    // valley[m]: the least R from best to m, both included (the scalar walk's valley
    // when it considers m).
    float valley[kMaxCurve];
    float low = v[best];
    valley[best] = low;
    for (std::size_t m = best; m-- > 0;) {
      low = v[m] < low ? v[m] : low;
      valley[m] = low;
    }
    low = v[best];
    for (std::size_t m = best + 1; m < n; ++m) {
      low = v[m] < low ? v[m] : low;
      valley[m] = low;
    }
    // Secondary peaks: m in [1, n - 2], m != best, R(m) >= floor, R(m) >= R(m - 1),
    // R(m) > R(m + 1), R(m) - valley(m) >= dip.
    const __m256 d = _mm256_set1_ps(dip);
    std::uint64_t peaks[kCurveWords] = {};
    std::size_t m = 1;
    detail::BlockBits blocks(peaks);
    for (; m + 8 <= n - 1; m += 8) {
      const __m256 here = _mm256_loadu_ps(v + m);
      const __m256 above_floor = _mm256_cmp_ps(here, f, _CMP_GE_OQ);
      const __m256 not_below_left = _mm256_cmp_ps(here, _mm256_loadu_ps(v + m - 1), _CMP_GE_OQ);
      const __m256 above_right = _mm256_cmp_ps(here, _mm256_loadu_ps(v + m + 1), _CMP_GT_OQ);
      const __m256 deep = _mm256_cmp_ps(_mm256_sub_ps(here, _mm256_loadu_ps(valley + m)), d,
                                        _CMP_GE_OQ);
      const auto bits = static_cast<std::uint64_t>(_mm256_movemask_ps(_mm256_and_ps(
          _mm256_and_ps(above_floor, not_below_left), _mm256_and_ps(above_right, deep))));
      blocks.add(m, bits);
    }
    blocks.finish(m);
    for (; m + 1 < n; ++m) {
      const float x = v[m];
      if (x >= floor && x >= v[m - 1] && x > v[m + 1] && x - valley[m] >= dip) {
        peaks[m / 64] |= std::uint64_t{1} << (m % 64);
      }
    }
    peaks[best / 64] &= ~(std::uint64_t{1} << (best % 64));
    const std::size_t centre = n / 2;
    std::size_t chosen = best;
    std::size_t chosen_distance = distance_from_zero(best, centre);
    for (std::size_t w = 0; w < words; ++w) {
      for (std::uint64_t bitsw = peaks[w]; bitsw != 0; bitsw &= bitsw - 1U) {
        const std::size_t p = w * 64 + static_cast<std::size_t>(__builtin_ctzll(bitsw));
        out.ambiguous = true;
        const std::size_t dp = distance_from_zero(p, centre);
        if (dp < chosen_distance || (dp == chosen_distance && p < chosen)) {
          chosen = p;
          chosen_distance = dp;
        }
      }
    }
    out.index = chosen;
    out.value = v[chosen];
  }
  finish(r, out);
  return out;
}
#endif

using PeakKernel = PeakAssessment (*)(std::span<const float>, std::size_t, float, float);

PeakKernel peak_kernel() {
#if defined(__x86_64__)
  static const PeakKernel kernel = detail::detected_isa() >= detail::Isa::avx2
                                       ? assess_peak_avx2
                                       : detail::assess_peak_scalar;
  return kernel;
#else
  return detail::assess_peak_scalar;
#endif
}

}  // namespace

PeakAssessment assess_peak(std::span<const float> r, std::size_t best, float dip, float ratio) {
  return peak_kernel()(r, best, dip, ratio);
}

PeakAssessment detail::assess_peak_avx2_for_test(std::span<const float> r, std::size_t best,
                                                 float dip, float ratio) {
#if defined(__x86_64__)
  if (detail::detected_isa() >= detail::Isa::avx2) return assess_peak_avx2(r, best, dip, ratio);
#endif
  return detail::assess_peak_scalar(r, best, dip, ratio);
}

ConfidentTdoa confident_tdoa(std::span<const float> r, std::size_t max_lag, std::int16_t tdoa,
                             float mean, float full_prominence) {
  ConfidentTdoa out;
  const std::size_t lags = lag_count(max_lag);
  const std::int32_t index = std::int32_t{tdoa} + static_cast<std::int32_t>(max_lag);
  if (r.size() < lags || index < 0 || index >= static_cast<std::int32_t>(lags)) return out;
  const PeakAssessment a = assess_peak(r.first(lags), static_cast<std::size_t>(index),
                                       kAmbiguityDip, kAmbiguityRatio);
  out.lag = static_cast<std::int16_t>(static_cast<std::int32_t>(a.index) -
                                      static_cast<std::int32_t>(max_lag));
  out.ambiguous = a.ambiguous;
  out.at_edge = !a.interior;
  const float position = static_cast<float>(out.lag) + a.offset_lags;
  out.magnitude_lags = position < 0.0f ? -position : position;
  const float prominence = a.value - mean;
  float c = prominence > 0.0f ? prominence / full_prominence : 0.0f;
  c = c > 1.0f || !(full_prominence > 0.0f) ? (prominence > 0.0f ? 1.0f : 0.0f) : c;
  // The censoring evidence keeps the prominence itself as its weight (see the header).
  float e = prominence > 0.0f ? prominence : 0.0f;
  e = e > 1.0f ? 1.0f : e;
  out.edge_weight = a.ambiguous ? e * kAmbiguityWeight : e;
  out.confidence = a.ambiguous ? c * kAmbiguityWeight : c;
  return out;
}

bool ConfidentDistance::init(std::size_t sensors, float learning_rate, Arena& arena) {
  if (sensors < 2 || sensors > kMaxSensors) return false;  // complete() masks 64 bits
  sum_ = arena.take<float>(pair_count(sensors));
  weight_ = arena.take<float>(pair_count(sensors));
  edge_ = arena.take<float>(pair_count(sensors));
  edge_weight_ = arena.take<float>(pair_count(sensors));
  evidence_ = arena.take<PairEvidence>(pair_count(sensors));
  path_ = arena.take<float>(sensors * sensors);
  if (arena.failed()) return false;
  n_ = sensors;
  for (float& v : sum_) v = 0.0f;
  for (float& v : weight_) v = 0.0f;
  for (float& v : edge_) v = 0.0f;
  for (float& v : edge_weight_) v = 0.0f;
  ambiguous_ = 0;
  completed_ = 0;
  raised_ = 0;
  larger_than_lags_ = false;
  rate_ = learning_rate;
  return true;
}

float full_confidence_prominence(std::size_t window) {
  return window == 0 ? 1.0f
                     : kFullConfidenceErrors / std::sqrt(static_cast<float>(window));
}

float ConfidentDistance::fold(std::size_t i, std::size_t j, const ConfidentTdoa& t) {
  if (i == j) return 0.0f;
  const std::size_t k = index(i, j);
  ambiguous_ += t.ambiguous ? 1U : 0U;
  if (t.confidence > 0.0f) {
    const float g = rate_ * t.confidence;
    sum_[k] += g * (t.magnitude_lags - sum_[k]);
    weight_[k] += g * (1.0f - weight_[k]);
  }
  if (t.edge_weight > 0.0f) {
    const float g = rate_ * t.edge_weight;
    edge_[k] += g * ((t.at_edge ? 1.0f : 0.0f) - edge_[k]);
    edge_weight_[k] += g * (1.0f - edge_weight_[k]);
  }
  return weight_[k] > 0.0f ? sum_[k] / weight_[k] : 0.0f;
}

float ConfidentDistance::distance(std::size_t i, std::size_t j) const {
  if (i == j) return 0.0f;
  const std::size_t k = index(i, j);
  return weight_[k] > 0.0f ? sum_[k] / weight_[k] : 0.0f;
}

float ConfidentDistance::edge_share(std::size_t i, std::size_t j) const {
  if (i == j) return 0.0f;
  const std::size_t k = index(i, j);
  return edge_weight_[k] > 0.0f ? edge_[k] / edge_weight_[k] : 0.0f;
}

ConfidentDistance::Censoring ConfidentDistance::scan_censoring(std::uint64_t included,
                                                              std::size_t& pairs,
                                                              std::size_t& missing) {
  const std::size_t n = n_;
  const auto in_map = [included](std::size_t k) { return ((included >> k) & 1U) != 0; };
  bool censored = false;
  bool held = false;
  bool decided = true;
  // The EMA of the weights stays below 1: above a rate of 0.025, kCensoredEvidence
  // evaluations' worth is capped at half (else censoring and `decided` could never be
  // reached).
  const float evidence = kCensoredEvidence * rate_;
  const float min_weight = evidence < 0.5f ? evidence : 0.5f;
  for (std::size_t j = 1; j < n; ++j) {
    if (!in_map(j)) continue;
    for (std::size_t i = 0; i < j; ++i) {
      if (!in_map(i)) continue;
      const std::size_t k = pair_index(i, j);
      ++pairs;
      missing += weight_[k] > 0.0f ? 0U : 1U;
      // edge / weight >= share without the division.
      const bool weighty = edge_weight_[k] >= min_weight && edge_weight_[k] > 0.0f;
      decided = decided && weighty;
      censored = censored || (weighty && edge_[k] >= kCensoredShare * edge_weight_[k]);
      held = held || (weighty && edge_[k] >= kCensoredRelease * edge_weight_[k]);
    }
  }
  larger_than_lags_ = censored || (larger_than_lags_ && held);
  return {larger_than_lags_, decided};
}

ConfidentDistance::Censoring ConfidentDistance::assess_censoring(std::uint64_t included) {
  std::size_t pairs = 0;
  std::size_t missing = 0;
  return scan_censoring(included, pairs, missing);
}

std::span<const float> ConfidentDistance::complete(std::span<const float> distances,
                                                   std::uint64_t included) {
  const std::size_t n = n_;
  // Two passes over the pairs: whether the body is larger than T spans, then what
  // each pair is worth. It is once some pair with the evidence of kCensoredEvidence
  // full-confidence evaluations is censored (edge share >= kCensoredShare), and stays
  // so while some pair's share is at least kCensoredRelease (hysteresis: near the
  // boundary the largest share wanders about 0.5). Until then every pair with evidence
  // is taken as measured (I-a (b) and (c), a ring about the size of T, get there only
  // briefly before 2,000 steps: their saturated far pairs measured better than paths
  // along the rim); while it is, a pair with even kPathShare of its weight at the edge
  // is a lower bound, and only the pairs below that are steps of a path.
  std::size_t pairs = 0;
  std::size_t missing = 0;
  (void)scan_censoring(included, pairs, missing);
  if (missing == pairs || (missing == 0 && !larger_than_lags_)) return distances;
  const float share = larger_than_lags_ ? kPathShare : 2.0f;  // 2: no pair is a bound
  for (std::size_t k = 0; k < pair_count(n); ++k) {
    if (!(weight_[k] > 0.0f)) {
      evidence_[k] = PairEvidence::none;
    } else {
      evidence_[k] = edge_[k] >= share * edge_weight_[k] ? PairEvidence::lower_bound
                                                     : PairEvidence::measured;
    }
  }
  PathCompletionCounts counts;
  if (complete_through_paths(distances, evidence_, n, included, path_, counts) != Status::ok) {
    return distances;  // unreachable: n and the spans are checked at init
  }
  completed_ += counts.filled;
  raised_ += counts.raised;
  return path_;
}

}  // namespace bodyschema::dsp
