#include "dsp/noise_monitor.hpp"

#include <algorithm>

#include "dsp/estimator_config.hpp"

namespace bodyschema::dsp {

bool NoiseMonitor::init(std::size_t sensors, std::uint16_t full_scale, Arena& arena) {
  if (sensors < 1 || sensors > kMaxSensors) return false;
  level_ = arena.take<float>(sensors);
  previous_ = arena.take<std::uint16_t>(sensors);
  if (arena.failed()) return false;
  for (float& q : level_) q = 1.0f;
  for (std::uint16_t& c : previous_) c = 0;
  samples_ = 0;
  full_scale_ = full_scale;
  return true;
}

void NoiseMonitor::push(std::span<const std::uint16_t> codes) {
  if (codes.size() != level_.size()) return;
  if (samples_ > 0) {
    for (std::size_t k = 0; k < codes.size(); ++k) {
      const std::uint16_t code = codes[k] > full_scale_ ? full_scale_ : codes[k];
      const int diff = int{code} - int{previous_[k]};
      const auto change = static_cast<float>(diff < 0 ? -diff : diff);
      float q = level_[k];
      if (change > q) {
        q *= kStep;
      } else if (change < q) {
        q *= kInverseStep;  // a multiply, not a division per sensor and sample
      }
      level_[k] = q < kFloor ? kFloor : q;
    }
  }
  for (std::size_t k = 0; k < codes.size(); ++k) {
    previous_[k] = codes[k] > full_scale_ ? full_scale_ : codes[k];
  }
  if (samples_ < kWarmup) ++samples_;
}

std::uint64_t NoiseMonitor::noisy(std::uint64_t candidates) const {
  if (samples_ < kWarmup) return 0;
  float judged[kMaxSensors];
  std::size_t m = 0;
  for (std::size_t k = 0; k < level_.size(); ++k) {
    if (((candidates >> k) & 1U) != 0U) judged[m++] = level_[k];
  }
  if (m < 3) return 0;
  const std::size_t middle = (m - 1) / 2;  // the lower median
  std::nth_element(judged, judged + middle, judged + m);
  const float median = judged[middle] > 1.0f ? judged[middle] : 1.0f;
  const float limit = kNoisyRatio * median;
  std::uint64_t out = 0;
  for (std::size_t k = 0; k < level_.size(); ++k) {
    if (((candidates >> k) & 1U) != 0U && level_[k] > limit) out |= std::uint64_t{1} << k;
  }
  return out;
}

}  // namespace bodyschema::dsp
