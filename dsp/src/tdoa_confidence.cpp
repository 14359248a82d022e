#include "dsp/tdoa_confidence.hpp"

#include <cstddef>

namespace bodyschema::dsp {

namespace {

std::size_t distance_from_zero(std::size_t index, std::size_t centre) {
  return index > centre ? index - centre : centre - index;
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
  const std::size_t dc = distance_from_zero(out.lag, centre);
  if (dm < dc || (dm == dc && m < out.lag)) {
    out.lag = m;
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
        float hi = r[m];
        float lo = r[m];
        for (std::size_t k = 1; k < kBlock; ++k) {
          hi = r[m + k] > hi ? r[m + k] : hi;
          lo = r[m + k] < lo ? r[m + k] : lo;
        }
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
        float hi = r[m - 1];
        float lo = r[m - 1];
        for (std::size_t k = 2; k <= kBlock; ++k) {
          hi = r[m - k] > hi ? r[m - k] : hi;
          lo = r[m - k] < lo ? r[m - k] : lo;
        }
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

}  // namespace

PeakAssessment assess_peak(std::span<const float> r, std::size_t best, float dip, float ratio) {
  PeakAssessment out;
  const std::size_t n = r.size();
  if (n < 3 || best >= n) return out;
  out.lag = best;
  out.value = r[best];
  const float floor = r[best] > 0.0f ? ratio * r[best] : r[best];
  scan_side(r, best, false, dip, floor, out);
  scan_side(r, best, true, dip, floor, out);
  const std::size_t l = out.lag;
  out.interior = l > 0 && l + 1 < n;
  if (out.interior) {
    const float a = r[l - 1];
    const float b = r[l];
    const float c = r[l + 1];
    const float curvature = a - 2.0f * b + c;
    if (curvature < 0.0f) {
      float offset = 0.5f * (a - c) / curvature;
      offset = offset > 0.5f ? 0.5f : (offset < -0.5f ? -0.5f : offset);
      out.offset = offset;
    }
  }
  return out;
}

ConfidentTdoa confident_tdoa(std::span<const float> r, std::int16_t tdoa, float mean) {
  ConfidentTdoa out;
  const std::size_t max_lag = r.size() / 2;
  const auto best = static_cast<std::size_t>(std::int32_t{tdoa} + static_cast<std::int32_t>(max_lag));
  const PeakAssessment a = assess_peak(r, best, kAmbiguityDip, kAmbiguityRatio);
  out.lag = static_cast<std::int16_t>(static_cast<std::int32_t>(a.lag) -
                                      static_cast<std::int32_t>(max_lag));
  out.ambiguous = a.ambiguous;
  const float position = static_cast<float>(out.lag) + a.offset;
  out.magnitude = position < 0.0f ? -position : position;
  const float prominence = a.value - mean;
  float c = prominence > 0.0f ? prominence : 0.0f;
  c = c > 1.0f ? 1.0f : c;
  out.confidence = a.ambiguous ? c * kAmbiguityWeight : c;
  return out;
}

bool ConfidentDistance::init(std::size_t sensors, float learning_rate, Arena& arena) {
  sum_ = arena.take<float>(pair_count(sensors));
  weight_ = arena.take<float>(pair_count(sensors));
  path_ = arena.take<float>(sensors * sensors);
  if (arena.failed()) return false;
  n_ = sensors;
  for (float& v : sum_) v = 0.0f;
  for (float& v : weight_) v = 0.0f;
  rate_ = learning_rate;
  return true;
}

float ConfidentDistance::update(std::size_t i, std::size_t j, float magnitude, float c) {
  const std::size_t k = index(i, j);
  if (c > 0.0f) {
    const float g = rate_ * c;
    sum_[k] += g * (magnitude - sum_[k]);
    weight_[k] += g * (1.0f - weight_[k]);
  }
  return weight_[k] > 0.0f ? sum_[k] / weight_[k] : 0.0f;
}

float ConfidentDistance::distance(std::size_t i, std::size_t j) const {
  const std::size_t k = index(i, j);
  return weight_[k] > 0.0f ? sum_[k] / weight_[k] : 0.0f;
}

std::size_t ConfidentDistance::complete(std::span<float> distances) {
  const std::size_t n = n_;
  const std::size_t pairs = weight_.size();
  std::size_t missing = 0;
  for (const float w : weight_) missing += w > 0.0f ? 0U : 1U;
  if (missing == 0 || missing == pairs) return 0;
  constexpr float kNone = 3.0e38f;
  float largest = 0.0f;
  for (std::size_t i = 0; i < n; ++i) {
    path_[i * n + i] = 0.0f;
    for (std::size_t j = i + 1; j < n; ++j) {
      const std::size_t k = pair_index(i, j);
      const float d = weight_[k] > 0.0f ? sum_[k] / weight_[k] : kNone;
      if (d < kNone) largest = d > largest ? d : largest;
      path_[i * n + j] = d;
      path_[j * n + i] = d;
    }
  }
  for (std::size_t k = 0; k < n; ++k) {
    for (std::size_t i = 0; i < n; ++i) {
      const float ik = path_[i * n + k];
      if (ik >= kNone) continue;
      for (std::size_t j = 0; j < n; ++j) {
        const float via = ik + path_[k * n + j];
        if (via < path_[i * n + j]) path_[i * n + j] = via;
      }
    }
  }
  for (std::size_t i = 0; i < n; ++i) {
    for (std::size_t j = i + 1; j < n; ++j) {
      if (weight_[pair_index(i, j)] > 0.0f) continue;
      const float d = path_[i * n + j] < kNone ? path_[i * n + j] : largest;
      distances[i * n + j] = d;
      distances[j * n + i] = d;
    }
  }
  return missing;
}

}  // namespace bodyschema::dsp
