#include "dsp/stress_refinement.hpp"

#include <cmath>

namespace bodyschema::dsp {

bool StressRefinement::init(std::size_t sensors, std::size_t dims, Arena& arena) {
  if (sensors < 2 || sensors > kMaxSensors || dims < 1 || dims > kMaxDims) return false;
  distances_ = arena.take<float>(sensors * sensors);
  // kMaxDims columns reserved whatever dims is, as required_bytes() says (and as
  // PowerIterationMds does): the size depends on n only.
  const std::span<float> positions = arena.take<float>(sensors * kMaxDims);
  const std::span<float> next = arena.take<float>(sensors * kMaxDims);
  const std::span<float> published = arena.take<float>(sensors * kMaxDims);
  if (arena.failed()) return false;
  positions_ = positions.first(sensors * dims);
  next_ = next.first(sensors * dims);
  published_ = published.first(sensors * dims);
  remaining_ = 0;
  sensors_in_map_ = 0;
  n_ = sensors;
  dims_ = dims;
  included_ = ~std::uint64_t{0};
  published_included_ = ~std::uint64_t{0};
  for (float& v : distances_) v = 0.0f;
  for (float& v : positions_) v = 0.0f;
  return true;
}

void StressRefinement::begin(std::span<const float> distances, std::uint64_t included) {
  const std::size_t count = n_ * n_ < distances.size() ? n_ * n_ : distances.size();
  for (std::size_t k = 0; k < count; ++k) distances_[k] = distances[k];
  included_ = included;
}

void StressRefinement::refine(std::span<const float> start, std::size_t steps) {
  this->start(start, steps);
  step(steps);
}

void StressRefinement::start(std::span<const float> start, std::size_t steps) {
  const std::size_t n = n_;
  const std::size_t dims = dims_;
  remaining_ = 0;
  if (start.size() < n * dims) return;
  std::size_t m = 0;
  for (std::size_t i = 0; i < n; ++i) {
    const bool in = in_map(i);
    m += in ? 1U : 0U;
    for (std::size_t k = 0; k < dims; ++k) positions_[i * dims + k] = in ? start[i * dims + k] : 0.0f;
  }
  sensors_in_map_ = m;
  remaining_ = m < 2 ? 0 : steps;
  if (remaining_ == 0) {
    for (std::size_t k = 0; k < n * dims; ++k) published_[k] = positions_[k];
    published_included_ = included_;
  }
}

void StressRefinement::step(std::size_t count) {
  if (remaining_ == 0) return;
  const std::size_t n = n_;
  const std::size_t dims = dims_;
  const float inv_m = 1.0f / static_cast<float>(sensors_in_map_);
  const std::size_t steps = count < remaining_ ? count : remaining_;
  for (std::size_t s = 0; s < steps; ++s) {
    for (float& v : next_) v = 0.0f;
    for (std::size_t i = 0; i < n; ++i) {
      if (!in_map(i)) continue;
      const float* xi = &positions_[i * dims];
      float* ni = &next_[i * dims];
      for (std::size_t j = i + 1; j < n; ++j) {
        if (!in_map(j)) continue;
        const float* xj = &positions_[j * dims];
        float diff[kMaxDims] = {0.0f, 0.0f, 0.0f};
        float sq = 0.0f;
        for (std::size_t k = 0; k < dims; ++k) {
          diff[k] = xi[k] - xj[k];
          sq += diff[k] * diff[k];
        }
        if (!(sq > 0.0f)) continue;  // coincident: the transform's B(X) has 0 there
        const float ratio = distances_[i * n + j] / std::sqrt(sq);
        float* nj = &next_[j * dims];
        for (std::size_t k = 0; k < dims; ++k) {
          const float t = ratio * diff[k];
          ni[k] += t;
          nj[k] -= t;
        }
      }
    }
    for (std::size_t i = 0; i < n; ++i) {
      if (!in_map(i)) continue;
      for (std::size_t k = 0; k < dims; ++k) positions_[i * dims + k] = next_[i * dims + k] * inv_m;
    }
  }
  remaining_ -= steps;
  if (remaining_ == 0) {
    for (std::size_t k = 0; k < n * dims; ++k) published_[k] = positions_[k];
    published_included_ = included_;
  }
}

float StressRefinement::stress(std::span<const float> distances, std::span<const float> positions,
                               std::size_t sensors, std::size_t dims, std::uint64_t included) {
  if (distances.size() < sensors * sensors || positions.size() < sensors * dims) return 0.0f;
  const auto in = [included](std::size_t k) { return ((included >> k) & 1U) != 0U; };
  float sum = 0.0f;
  for (std::size_t i = 0; i < sensors; ++i) {
    if (!in(i)) continue;
    for (std::size_t j = i + 1; j < sensors; ++j) {
      if (!in(j)) continue;
      float sq = 0.0f;
      for (std::size_t k = 0; k < dims; ++k) {
        const float d = positions[i * dims + k] - positions[j * dims + k];
        sq += d * d;
      }
      const float e = distances[i * sensors + j] - std::sqrt(sq);
      sum += e * e;
    }
  }
  return sum;
}

}  // namespace bodyschema::dsp
