// SampleHistory: the last `depth` samples of every sensor, as centred int16.
//
// One ring per sensor, all sharing one write position (a frame arrives for every
// sensor at once). Codes are stored centred, x = code - 2^(bits-1), so that products
// of two samples fit 2^(2 bits - 2) and the lag sums of eq. 2 fit exact int32 sums for
// longer windows. Samples before the first push read as 0 ("virtual zeros"), which lets
// the incremental sums start from an all-zero state without a batch initialisation.
//
// Layout: each ring is written downwards, so reading newest first walks memory upwards
// in at most two contiguous runs (what the lag kernels and memcpy want).
//
// Memory: sensors x depth x 2 bytes (depth = w + 2T + K, see history_length()).
// Cost: push O(n); copy_back_from O(len). Not interrupt-safe.
#pragma once

#include <cstddef>
#include <cstdint>
#include <span>

#include "dsp/arena.hpp"

namespace bodyschema::dsp {

class SampleHistory {
 public:
  [[nodiscard]] static constexpr std::size_t required_bytes(std::size_t sensors,
                                                            std::size_t depth) {
    return arena_bytes<std::int16_t>(sensors * depth);
  }

  /// Takes its storage from `arena`; returns false when the arena is exhausted.
  bool init(std::size_t sensors, std::size_t depth, std::uint8_t adc_bits, Arena& arena);

  /// Appends one frame (codes.size() == sensors()). Codes above full scale are
  /// clamped; the number clamped is returned so the caller can count bad input.
  std::size_t push(std::span<const std::uint16_t> codes);

  /// Centred sample of `sensor` at absolute index `s` (0 = first push). Valid for
  /// newest() - depth < s <= newest(); indices before the first push read 0.
  [[nodiscard]] std::int16_t at(std::size_t sensor, std::int64_t s) const {
    return samples_[sensor * depth_ + slot(s)];
  }

  /// The contiguous newest-first run starting at absolute index `end`: run[m] is
  /// x(end - m) for m < run.size() (the run stops where the ring wraps). Same range
  /// of `end` as at(). The rings share one write position and lie one after another:
  /// run_back_from(sensor + 1, end) is the same run of the next sensor, depth() samples on.
  [[nodiscard]] std::span<const std::int16_t> run_back_from(std::size_t sensor,
                                                            std::int64_t end) const {
    const std::size_t pos = slot(end);
    return {samples_.data() + sensor * depth_ + pos, depth_ - pos};
  }

  /// Writes x(newest - m) for m in [0, out.size()) into out[m] (newest first).
  void copy_newest_first(std::size_t sensor, std::span<std::int16_t> out) const;
  /// Writes x(end - m) for m in [0, out.size()) into out[m]; end <= newest() and
  /// out.size() <= depth.
  void copy_back_from(std::size_t sensor, std::int64_t end, std::span<std::int16_t> out) const;

  /// Index of the newest sample; -1 before the first push.
  [[nodiscard]] std::int64_t newest() const { return newest_; }
  [[nodiscard]] std::size_t sensors() const { return sensors_; }
  [[nodiscard]] std::size_t depth() const { return depth_; }
  [[nodiscard]] std::int32_t offset() const { return offset_; }

 private:
  // Slot of absolute index s, for newest() - depth < s <= newest(): relative to the
  // write position, so no division on the per-sample path.
  [[nodiscard]] std::size_t slot(std::int64_t s) const {
    const std::size_t pos = head_ + static_cast<std::size_t>(newest_ - s);
    return pos < depth_ ? pos : pos - depth_;
  }

  std::span<std::int16_t> samples_{};  // sensor-major: [sensor][slot]
  std::size_t sensors_ = 0;
  std::size_t depth_ = 0;
  std::size_t head_ = 0;               // slot of the newest sample
  std::int64_t newest_ = -1;
  std::int32_t offset_ = 0;            // 2^(bits-1)
  std::uint16_t max_code_ = 0;
};

}  // namespace bodyschema::dsp
