// NoiseMonitor: which sensors are far noisier than the others (beyond the paper;
// issue 7, sensor faults; EstimatorConfig::exclude_noisy).
//
// A very noisy sensor is not flat, and with a smoothed similarity it can still link to
// its neighbours, so neither of the estimator's other fault rules leaves it out; its
// TDOAs are noise all the same. Light signals are smooth, so a sensor's step-to-step
// change |x(t) - x(t-1)| is mostly its noise; shadow edges are large but rare. The
// monitor keeps, per sensor, a running *median* of that change (a multiplicative
// tracker, q <- q (1 + 1/128) when the change is above q, q / (1 + 1/128) when below,
// which settles on the median and is not moved by rare edges), and a sensor is noisy
// when its q exceeds kNoisyRatio times the median q over the sensors judged (the
// non-flat ones), and at least kNoisyRatio codes.
//
// Measured on recordings of every scenario (docs/REPRODUCTION.md, "sensor faults"): a
// sound sensor's q stays within 0.4-2.1 times the median sensor's (20,000 steps, from
// step 3,000; the simulated light noise is 20 codes); ia_faults' sensor 10, with 800
// codes of extra noise, is at 12.8-51 times. kNoisyRatio = 4 sits between, a factor of
// about two from each: noise four times the typical sensor's whole step-to-step change.
//
// Memory: n floats and n codes. Cost: O(n) per sample (a compare and a multiply per
// sensor), O(n) for a judgement (a selection over at most 64 values on the stack).
#pragma once

#include <cstddef>
#include <cstdint>
#include <span>

#include "dsp/arena.hpp"

namespace bodyschema::dsp {

class NoiseMonitor {
 public:
  static constexpr float kStep = 1.0f + 1.0f / 128.0f;  ///< the tracker's factor per sample
  static constexpr float kInverseStep = 1.0f / kStep;
  static constexpr float kNoisyRatio = 4.0f;
  static constexpr float kFloor = 0.5f;  ///< q never falls below this (codes)
  /// Samples before any sensor is judged: the tracker climbs from 1 code to about 760
  /// (sensor 10 of ia_faults) in 850 samples.
  static constexpr std::uint32_t kWarmup = 1024;

  [[nodiscard]] static constexpr std::size_t required_bytes(std::size_t sensors) {
    return arena_bytes<float>(sensors) + arena_bytes<std::uint16_t>(sensors);
  }

  /// full_scale: the largest code; larger ones count as it (as the estimator clamps them).
  bool init(std::size_t sensors, std::uint16_t full_scale, Arena& arena);

  /// One frame of codes (as many as sensors; anything else is ignored).
  void push(std::span<const std::uint16_t> codes);

  /// Bit k set: sensor k, one of `candidates` (bit mask), is noisy by the rule above.
  /// 0 before kWarmup samples or with fewer than 3 candidates.
  [[nodiscard]] std::uint64_t noisy(std::uint64_t candidates) const;

  /// Sensor k's running median step-to-step change, in codes.
  [[nodiscard]] float level(std::size_t k) const { return level_[k]; }

 private:
  std::span<float> level_{};
  std::span<std::uint16_t> previous_{};
  std::uint32_t samples_ = 0;
  std::uint16_t full_scale_ = 0xFFFF;
};

}  // namespace bodyschema::dsp
