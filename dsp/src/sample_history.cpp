#include "dsp/sample_history.hpp"

namespace bodyschema::dsp {

bool SampleHistory::init(std::size_t sensors, std::size_t depth, std::uint8_t adc_bits,
                         Arena& arena) {
  samples_ = arena.take<std::int16_t>(sensors * depth);
  if (arena.failed()) {
    return false;
  }
  sensors_ = sensors;
  depth_ = depth;
  head_ = depth - 1;  // the first push lands in slot 0
  newest_ = -1;
  offset_ = std::int32_t{1} << (adc_bits - 1U);
  max_code_ = static_cast<std::uint16_t>((std::uint32_t{1} << adc_bits) - 1U);
  return true;
}

std::size_t SampleHistory::push(std::span<const std::uint16_t> codes) {
  head_ = (head_ + 1 == depth_) ? 0 : head_ + 1;
  ++newest_;
  std::size_t clamped = 0;
  for (std::size_t k = 0; k < sensors_; ++k) {
    std::uint16_t code = codes[k];
    if (code > max_code_) {
      code = max_code_;
      ++clamped;
    }
    samples_[k * depth_ + head_] = static_cast<std::int16_t>(std::int32_t{code} - offset_);
  }
  return clamped;
}

void SampleHistory::copy_newest_first(std::size_t sensor, std::span<std::int16_t> out) const {
  copy_back_from(sensor, newest_, out);
}

void SampleHistory::copy_back_from(std::size_t sensor, std::int64_t end,
                                   std::span<std::int16_t> out) const {
  const std::int16_t* ring = samples_.data() + sensor * depth_;
  std::size_t pos = slot(end);
  std::size_t m = 0;
  // Two contiguous runs: from pos down to slot 0, then from the top of the ring.
  while (m < out.size()) {
    const std::size_t run = (pos + 1 < out.size() - m) ? pos + 1 : out.size() - m;
    for (std::size_t r = 0; r < run; ++r) {
      out[m + r] = ring[pos - r];
    }
    m += run;
    pos = depth_ - 1;
  }
}

}  // namespace bodyschema::dsp
