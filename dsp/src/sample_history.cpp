#include "dsp/sample_history.hpp"

#include <cstring>

namespace bodyschema::dsp {

bool SampleHistory::init(std::size_t sensors, std::size_t depth, std::uint8_t adc_bits,
                         Arena& arena) {
  samples_ = arena.take<std::int16_t>(sensors * depth);
  if (arena.failed()) {
    return false;
  }
  sensors_ = sensors;
  depth_ = depth;
  head_ = 0;  // the first push lands in slot depth - 1
  newest_ = -1;
  offset_ = std::int32_t{1} << (adc_bits - 1U);
  max_code_ = static_cast<std::uint16_t>((std::uint32_t{1} << adc_bits) - 1U);
  return true;
}

std::size_t SampleHistory::push(std::span<const std::uint16_t> codes) {
  head_ = (head_ == 0 ? depth_ : head_) - 1;
  ++newest_;
  std::size_t clamped = 0;
  std::int16_t* column = samples_.data() + head_;
  for (std::size_t k = 0; k < sensors_; ++k) {
    std::uint16_t code = codes[k];
    if (code > max_code_) {
      code = max_code_;
      ++clamped;
    }
    column[k * depth_] = static_cast<std::int16_t>(std::int32_t{code} - offset_);
  }
  return clamped;
}

void SampleHistory::copy_newest_first(std::size_t sensor, std::span<std::int16_t> out) const {
  copy_back_from(sensor, newest_, out);
}

void SampleHistory::copy_back_from(std::size_t sensor, std::int64_t end,
                                   std::span<std::int16_t> out) const {
  const std::span<const std::int16_t> first = run_back_from(sensor, end);
  if (first.size() >= out.size()) {
    std::memcpy(out.data(), first.data(), out.size_bytes());
    return;
  }
  // The ring wraps: the rest continues from slot 0.
  std::memcpy(out.data(), first.data(), first.size_bytes());
  std::memcpy(out.data() + first.size(), samples_.data() + sensor * depth_,
              (out.size() - first.size()) * sizeof(std::int16_t));
}

}  // namespace bodyschema::dsp
