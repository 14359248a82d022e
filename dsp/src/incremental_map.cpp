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

void IncrementalMap::update(std::size_t i, std::size_t j, std::int16_t tdoa, float similarity) {
  update_replacing_similarity(i, j, tdoa, smoothed_similarity(i, j, similarity));
}

void IncrementalMap::update_replacing_similarity(std::size_t i, std::size_t j,
                                                 std::int16_t tdoa, float similarity) {
  const float magnitude = static_cast<float>(tdoa < 0 ? -tdoa : tdoa);
  set(i, j, tdoa, keep_ * distance_[i * n_ + j] + rate_ * magnitude, similarity);
}

void IncrementalMap::set(std::size_t i, std::size_t j, std::int16_t tdoa, float f,
                         float similarity) {
  distance_[i * n_ + j] = f;
  distance_[j * n_ + i] = f;
  similarity_[i * n_ + j] = similarity;
  similarity_[j * n_ + i] = similarity;
  last_tdoa_[i * n_ + j] = tdoa;
  last_tdoa_[j * n_ + i] = static_cast<std::int16_t>(-tdoa);
}

}  // namespace bodyschema::dsp
