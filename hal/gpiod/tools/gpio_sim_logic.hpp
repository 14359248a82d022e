// The pure logic of the gpio-sim helper programs (bodyschema-gpio-sim-driver and
// bodyschema-mcp3008-model), apart from their sysfs I/O so the unit tests
// (tests/gpio/gpio_tools_test.cpp) check it through fakes. No heap.
#pragma once

#include <array>
#include <cstdint>
#include <optional>

#include "hal/gpiod/mcp3x08.hpp"
#include "hal/sample_source.hpp"

namespace bodyschema::hal::gpiod::sim {

/// The comparator a digital light-sensor module is: sensor k's line is 1 when its code
/// is >= threshold (2048, mid-scale of 12 bits, by default), else 0. A missing sample
/// keeps the line's previous level (a real comparator has no "missing"). The
/// thresholded stream codes each level as 0 or full_code (4095), so replaying it gives
/// exactly what GpioEdgeSource reconstructs from the lines.
class Thresholder {
 public:
  explicit Thresholder(std::uint16_t threshold = 2048, std::uint16_t full_code = 4095)
      : threshold_(threshold), full_(full_code) {}

  /// Levels for this frame; returns a bit mask of the sensors whose level changed.
  std::uint64_t apply(const SampleFrame& frame) {
    std::uint64_t changed = 0;
    for (std::size_t k = 0; k < frame.sensor_count; ++k) {
      if (frame.is_missing(k)) continue;
      const std::uint8_t level = frame.codes[k] >= threshold_ ? 1 : 0;
      if (!started_ || level != levels_[k]) changed |= std::uint64_t{1} << k;
      levels_[k] = level;
    }
    started_ = true;
    return changed;
  }
  [[nodiscard]] std::uint8_t level(std::size_t k) const { return levels_[k]; }
  [[nodiscard]] std::uint16_t code(std::size_t k) const { return levels_[k] != 0 ? full_ : std::uint16_t{0}; }

 private:
  std::uint16_t threshold_;
  std::uint16_t full_;
  std::array<std::uint8_t, kMaxSensors> levels_{};
  bool started_ = false;
};

/// The simulated pull that puts `level` on the line a consumer reads. Active-low
/// consumers (an LM393 module's DO is low in light) want the pin inverted: invert.
[[nodiscard]] inline const char* pull_for(std::uint8_t level, bool invert) {
  return (level != 0) != invert ? "pull-up" : "pull-down";
}

/// The MCP3x08 model on polled pins: feeds the pins to the model and says when MISO's
/// pull must change (only then: each sysfs write costs), and which frame of the stream
/// the channels show. A new frame starts with each command for the first channel of the
/// sensor list after the first one: the master converts its channels in order once per
/// sample instant, so instant k sees frame k. The command ends on rising edge 5 and the
/// value is taken on falling edge 6, so a caller that sets the channels for frame()
/// after every poll serves the right frame.
class PolledAdc {
 public:
  PolledAdc(bool mcp3208, std::uint8_t first_channel) : model_(mcp3208), first_channel_(first_channel) {}

  /// Pin levels read now. Returns the MISO level to write, if it changed.
  std::optional<int> poll(bool cs, bool clk, bool mosi) {
    const std::uint64_t before = model_.commands();
    const int dout = model_.update(cs, clk, mosi);
    if (model_.commands() != before && model_.last_channel() == first_channel_) {
      if (seen_first_) ++frame_;
      seen_first_ = true;
    }
    if (dout == mcp3x08::Mcp3x08Model::kHighZ || dout == miso_) return std::nullopt;
    miso_ = dout;
    return dout;
  }
  /// Which frame the next conversion should show (call set_channel for it).
  [[nodiscard]] std::uint64_t frame() const { return frame_; }
  mcp3x08::Mcp3x08Model& model() { return model_; }

 private:
  mcp3x08::Mcp3x08Model model_;
  std::uint8_t first_channel_;
  bool seen_first_ = false;
  std::uint64_t frame_ = 0;
  int miso_ = -2;
};

}  // namespace bodyschema::hal::gpiod::sim
