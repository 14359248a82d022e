#include "dsp/path_completion.hpp"

namespace bodyschema::dsp {

Status complete_through_paths(std::span<const float> distances,
                              std::span<const PairEvidence> evidence, std::size_t sensors,
                              std::uint64_t included, std::span<float> out,
                              PathCompletionCounts& counts) {
  const std::size_t n = sensors;
  if (n < 2) return Status::too_few_sensors;
  if (n > kMaxSensors) return Status::too_many_sensors;
  if (distances.size() < n * n || out.size() < n * n || evidence.size() < pair_count(n)) {
    return Status::arena_too_small;
  }
  const auto in_map = [included](std::size_t k) { return ((included >> k) & 1U) != 0; };
  constexpr float kNone = 3.0e38f;
  float largest = 0.0f;
  // Pairs with a sensor outside the map start (and stay) at kNone, so they relax
  // nothing and the inner loop needs no test: a plain min of sums, which vectorises.
  for (std::size_t i = 0; i < n; ++i) {
    out[i * n + i] = 0.0f;
    for (std::size_t j = i + 1; j < n; ++j) {
      const bool relax = in_map(i) && in_map(j);
      const bool measured = evidence[pair_index(i, j)] == PairEvidence::measured;
      const float d = distances[i * n + j];
      const float start = relax && measured ? d : kNone;
      if (relax && measured) largest = d > largest ? d : largest;
      out[i * n + j] = start;
      out[j * n + i] = start;
    }
  }
  // Shortest paths through the sensors in the map only, over the measured pairs
  // (Floyd-Warshall; kNone + kNone is +inf, which compares as it should).
  for (std::size_t k = 0; k < n; ++k) {
    if (!in_map(k)) continue;
    const float* through = out.data() + k * n;
    for (std::size_t i = 0; i < n; ++i) {
      const float ik = out[i * n + k];
      if (i == k || ik >= kNone) continue;
      float* row = out.data() + i * n;
      for (std::size_t j = 0; j < n; ++j) {
        const float via = ik + through[j];
        row[j] = via < row[j] ? via : row[j];
      }
    }
  }
  // Measured pairs keep their own distance (a path may be shorter: noise, or a
  // non-Euclidean F-hat); the others take the rule in the header.
  for (std::size_t i = 0; i < n; ++i) {
    for (std::size_t j = i + 1; j < n; ++j) {
      const float d = distances[i * n + j];
      const float path = out[i * n + j];
      float v = d;
      if (in_map(i) && in_map(j)) {
        switch (evidence[pair_index(i, j)]) {
          case PairEvidence::measured: break;
          case PairEvidence::lower_bound:
            if (path < kNone && path > d) {
              v = path;
              ++counts.raised;
            }
            break;
          case PairEvidence::none:
            v = path < kNone ? path : largest;
            ++counts.filled;
            break;
        }
      }
      out[i * n + j] = v;
      out[j * n + i] = v;
    }
  }
  return Status::ok;
}

}  // namespace bodyschema::dsp
