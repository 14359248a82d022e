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
  const auto in_map = [included](std::size_t k) { return ((included >> k) & 1U) != 0U; };
  float* const out = blended_.data();
  // Pass 1: g of each pair in the map, kept in the upper triangle of the output, and
  // the means of f and g.
  std::size_t pairs = 0;
  float sum_f = 0.0f;
  float sum_g = 0.0f;
  for (std::size_t i = 0; i < n; ++i) {
    if (!in_map(i)) continue;
    for (std::size_t j = i + 1; j < n; ++j) {
      if (!in_map(j)) continue;
      const float g = correlation_distance(similarities[i * n + j]);
      out[i * n + j] = g;
      sum_f += distances[i * n + j];
      sum_g += g;
      ++pairs;
    }
  }
  if (pairs < 3) return distances;
  const float count = static_cast<float>(pairs);
  const float mean_f = sum_f / count;
  const float mean_g = sum_g / count;
  // Pass 2: centred moments and the scale through the origin.
  float ff = 0.0f;
  float gg = 0.0f;
  float fg = 0.0f;
  float g2 = 0.0f;
  float fg0 = 0.0f;
  for (std::size_t i = 0; i < n; ++i) {
    if (!in_map(i)) continue;
    for (std::size_t j = i + 1; j < n; ++j) {
      if (!in_map(j)) continue;
      const float f = distances[i * n + j];
      const float g = out[i * n + j];
      const float df = f - mean_f;
      const float dg = g - mean_g;
      ff += df * df;
      gg += dg * dg;
      fg += df * dg;
      g2 += g * g;
      fg0 += f * g;
    }
  }
  if (!(ff > 0.0f && gg > 0.0f && g2 > 0.0f && fg > 0.0f)) return distances;  // also NaN
  const float r = fg / std::sqrt(ff * gg);
  if (!(r > 0.0f && r <= 1.0f + 1e-5f)) return distances;
  agreement_ = r;
  const float w = 0.5f * r * r;
  weight_ = w;
  const float beta = fg0 / g2;
  const float keep = 1.0f - w;
  const float scale = w * beta;
  // Pass 3: the blend of the pairs in the map, both triangles; the rest keep F-hat.
  for (std::size_t i = 0; i < n; ++i) {
    out[i * n + i] = distances[i * n + i];
    for (std::size_t j = i + 1; j < n; ++j) {
      const float v = in_map(i) && in_map(j) ? keep * distances[i * n + j] + scale * out[i * n + j]
                                             : distances[i * n + j];
      out[i * n + j] = v;
      out[j * n + i] = v;
    }
  }
  return blended_;
}

}  // namespace bodyschema::dsp
