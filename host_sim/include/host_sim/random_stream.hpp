// RandomStream: the simulator's only source of randomness, reproducible everywhere.
//
// std::mt19937_64 is specified bit for bit by the standard, but the distributions
// (std::uniform_real_distribution, std::normal_distribution, ...) are not: libstdc++,
// libc++ and MSVC turn the same engine output into different numbers. So the engine is
// used raw and the two distributions the simulator needs are written out here:
//   uniform():  the top 53 bits of one engine output, times 2^-53, in [0, 1).
//   normal():   Marsaglia's polar method (two uniforms in the unit disc, one log and one
//               sqrt), which yields two independent N(0, 1) values per accepted pair.
// Only IEEE-exact operations plus std::log are involved, so streams agree across
// standard libraries (std::log is correctly rounded in practice on glibc, musl and MSVC).
//
// Cost: uniform() one engine call; normal() on average 1.27 engine calls and one log.
// Memory: 2.5 KiB (the engine state). Not interrupt-safe (host only anyway).
#pragma once

#include <cstdint>
#include <random>

namespace bodyschema::host_sim {

/// SplitMix64 finaliser: maps (seed, stream id) to a well-mixed engine seed, so
/// independent streams (motion, noise, each robot) never share a sequence.
[[nodiscard]] constexpr std::uint64_t derive_seed(std::uint64_t seed, std::uint64_t stream) {
  std::uint64_t z = seed + 0x9E3779B97F4A7C15ULL * (stream + 1U);
  z = (z ^ (z >> 30U)) * 0xBF58476D1CE4E5B9ULL;
  z = (z ^ (z >> 27U)) * 0x94D049BB133111EBULL;
  return z ^ (z >> 31U);
}

class RandomStream {
 public:
  explicit RandomStream(std::uint64_t seed) : engine_(seed) {}

  /// Raw 64 engine bits.
  std::uint64_t bits() { return engine_(); }

  /// Uniform in [0, 1), 53 bits of resolution.
  double uniform() { return static_cast<double>(engine_() >> 11U) * 0x1.0p-53; }

  /// Uniform in [lo, hi).
  double uniform(double lo, double hi) { return lo + (hi - lo) * uniform(); }

  /// Standard normal N(0, 1) (Marsaglia polar method).
  double normal();

  /// +1.0 or -1.0 with equal probability.
  double sign() { return (engine_() >> 63U) != 0U ? 1.0 : -1.0; }

 private:
  std::mt19937_64 engine_;
  double spare_ = 0.0;
  bool has_spare_ = false;
};

}  // namespace bodyschema::host_sim
