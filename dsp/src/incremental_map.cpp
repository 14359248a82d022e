#include "dsp/incremental_map.hpp"

namespace bodyschema::dsp {

bool IncrementalMap::init(std::size_t sensors, float learning_rate, float initial_distance,
                          float initial_similarity, Arena& arena) {
  distance_ = arena.take<float>(sensors * sensors);
  similarity_ = arena.take<float>(sensors * sensors);
  last_tdoa_ = arena.take<std::int16_t>(sensors * sensors);
  if (arena.failed()) {
    return false;
  }
  n_ = sensors;
  rate_ = learning_rate;
  keep_ = 1.0f - learning_rate;
  for (std::size_t i = 0; i < n_; ++i) {
    for (std::size_t j = 0; j < n_; ++j) {
      distance_[i * n_ + j] = i == j ? 0.0f : initial_distance;
      similarity_[i * n_ + j] = i == j ? 1.0f : initial_similarity;
    }
  }
  return true;
}

}  // namespace bodyschema::dsp
