// Deterministic test signals: band-limited noise, delayed copies, extreme codes.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <random>
#include <vector>

namespace bodyschema::test {

/// Low-pass filtered Gaussian noise (two cascaded one-pole filters), unit-ish variance.
inline std::vector<double> band_limited_noise(std::size_t length, double pole, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::vector<double> out(length);
  double a = 0.0;
  double b = 0.0;
  // Box-Muller from the raw engine: reproducible across standard libraries.
  auto gauss = [&rng]() {
    const double u1 = (static_cast<double>(rng() >> 11) + 0.5) * 0x1.0p-53;
    const double u2 = (static_cast<double>(rng() >> 11) + 0.5) * 0x1.0p-53;
    return std::sqrt(-2.0 * std::log(u1)) * std::cos(6.283185307179586 * u2);
  };
  for (std::size_t k = 0; k < 200; ++k) {  // settle the filter
    a = pole * a + (1.0 - pole) * gauss();
    b = pole * b + (1.0 - pole) * a;
  }
  for (auto& v : out) {
    a = pole * a + (1.0 - pole) * gauss();
    b = pole * b + (1.0 - pole) * a;
    v = b;
  }
  double mean = 0.0;
  for (double v : out) mean += v;
  mean /= static_cast<double>(length);
  double var = 0.0;
  for (double v : out) var += (v - mean) * (v - mean);
  const double sd = std::sqrt(var / static_cast<double>(length));
  for (auto& v : out) v = (v - mean) / sd;
  return out;
}

inline std::uint16_t to_code(double v, std::uint8_t bits = 12) {
  const double full = static_cast<double>((1U << bits) - 1U);
  return static_cast<std::uint16_t>(std::clamp(std::lround(v), 0L, static_cast<long>(full)));
}

/// Random ADC stream that visits the extreme codes 0 and full scale often: a mix of
/// uniform codes, slow random walks, and runs of 0 / full scale.
class ExtremeStream {
 public:
  ExtremeStream(std::size_t sensors, std::uint8_t bits, std::uint64_t seed)
      : rng_(seed), level_(sensors, 0), bits_(bits) {}

  void next(std::vector<std::uint16_t>& frame) {
    const std::uint32_t full = (1U << bits_) - 1U;
    frame.resize(level_.size());
    for (std::size_t k = 0; k < level_.size(); ++k) {
      const std::uint64_t r = rng_();
      switch (r % 8) {
        case 0: level_[k] = 0; break;
        case 1: level_[k] = full; break;
        case 2: level_[k] = static_cast<std::uint32_t>((r >> 8) % (full + 1)); break;
        default: {
          const std::int64_t step = static_cast<std::int64_t>((r >> 8) % 257) - 128;
          const std::int64_t v = std::clamp<std::int64_t>(level_[k] + step, 0, full);
          level_[k] = static_cast<std::uint32_t>(v);
        }
      }
      frame[k] = static_cast<std::uint16_t>(level_[k]);
    }
  }

 private:
  std::mt19937_64 rng_;
  std::vector<std::uint32_t> level_;
  std::uint8_t bits_;
};

}  // namespace bodyschema::test
