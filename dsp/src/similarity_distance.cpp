#include "dsp/similarity_distance.hpp"

#include <cmath>

namespace bodyschema::dsp {

bool SimilarityDistance::init(std::size_t sensors, Arena& arena) {
  if (sensors < 2 || sensors > kMaxSensors) return false;
  blended_ = arena.take<float>(sensors * sensors);
  if (arena.failed()) return false;
  for (float& v : blended_) v = 0.0f;
  n_ = sensors;
  agreement_ = 0.0f;
  weight_ = 0.0f;
  return true;
}

float SimilarityDistance::correlation_distance(float similarity) {
  const float s = similarity > 1.0f ? 1.0f : (similarity < -1.0f ? -1.0f : similarity);
  return std::sqrt(1.0f - s);  // NaN in: NaN out of the clamp's comparisons, kept
}

std::span<const float> SimilarityDistance::blend(std::span<const float> distances,
                                                 std::span<const float> similarities,
                                                 std::uint64_t included) {
  const std::size_t n = n_;
  agreement_ = 0.0f;
  weight_ = 0.0f;
  if (n == 0 || distances.size() < n * n || similarities.size() < n * n) return distances;
  // A pair takes part when both sensors are in the map and it has a distance (F-hat > 0:
  // a pair without evidence is 0, and path completion gives it one later).
  const auto in_map = [included](std::size_t k) { return ((included >> k) & 1U) != 0U; };
  const auto counted = [&](std::size_t i, std::size_t j) {
    return in_map(i) && in_map(j) && distances[i * n + j] > 0.0f;
  };
  float* const out = blended_.data();
  // Calls visit(f, g slot) for each counted pair i < j, in a fixed order.
  const auto each_counted = [&](auto&& visit) {
    for (std::size_t i = 0; i < n; ++i) {
      for (std::size_t j = i + 1; j < n; ++j) {
        if (counted(i, j)) visit(distances[i * n + j], out[i * n + j], similarities[i * n + j]);
      }
    }
  };
  // Pass 1: g of each counted pair, kept in the upper triangle of the output; the means
  // and ranges of f and g.
  std::size_t pairs = 0;
  float sum_f = 0.0f;
  float sum_g = 0.0f;
  float min_f = 0.0f;
  float max_f = 0.0f;
  float min_g = 0.0f;
  float max_g = 0.0f;
  each_counted([&](float f, float& g_slot, float similarity) {
    const float g = correlation_distance(similarity);
    g_slot = g;
    min_f = pairs == 0 || f < min_f ? f : min_f;
    max_f = pairs == 0 || f > max_f ? f : max_f;
    min_g = pairs == 0 || g < min_g ? g : min_g;
    max_g = pairs == 0 || g > max_g ? g : max_g;
    sum_f += f;
    sum_g += g;
    ++pairs;
  });
  // No variation in either cue (a constant g: pure time shifts), too few pairs, or a
  // NaN (every comparison with it is false): nothing to fit.
  if (pairs < 3 || !(max_f > min_f) || !(max_g > min_g)) return distances;
  const float count = static_cast<float>(pairs);
  const float mean_f = sum_f / count;
  const float mean_g = sum_g / count;
  // Pass 2: centred moments and the scale through the origin.
  float ff = 0.0f;
  float gg = 0.0f;
  float fg = 0.0f;
  float g2 = 0.0f;
  float fg0 = 0.0f;
  each_counted([&](float f, float& g_slot, float) {
    const float g = g_slot;
    const float df = f - mean_f;
    const float dg = g - mean_g;
    ff += df * df;
    gg += dg * dg;
    fg += df * dg;
    g2 += g * g;
    fg0 += f * g;
  });
  if (!(ff > 0.0f && gg > 0.0f && g2 > 0.0f)) return distances;  // also NaN, Inf
  float r = fg / (std::sqrt(ff) * std::sqrt(gg));
  r = r > 1.0f ? 1.0f : (r < -1.0f ? -1.0f : r);
  agreement_ = r;
  if (!(r > kMinAgreement)) return distances;
  const float w = 0.5f * r * r;
  weight_ = w;
  const float beta = fg0 / g2;
  const float keep = 1.0f - w;
  const float scale = w * beta;
  // Pass 3: the blend of the counted pairs, both triangles; the rest keep F-hat.
  for (std::size_t i = 0; i < n; ++i) {
    out[i * n + i] = distances[i * n + i];
    for (std::size_t j = i + 1; j < n; ++j) {
      const float v = counted(i, j) ? keep * distances[i * n + j] + scale * out[i * n + j]
                                    : distances[i * n + j];
      out[i * n + j] = v;
      out[j * n + i] = v;
    }
  }
  return blended_;
}

}  // namespace bodyschema::dsp
