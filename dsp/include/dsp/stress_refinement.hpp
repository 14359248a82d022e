// StressRefinement: the classical-MDS map refined toward the distances themselves
// (beyond the paper; issue 7; EstimatorConfig::stress_iterations).
//
// Classical MDS (PowerIterationMds) fits the double-centred squared distances: it is
// exact for Euclidean distances, but F-hat is not Euclidean (every |TDOA| is noisy, and
// the far pairs of a body about T across saturate), and the squares give the longest,
// least reliable pairs the most say. The usual remedy (Borg and Groenen, "Modern
// Multidimensional Scaling", ch. 8 and 12) takes the classical solution as the start of
// a few steps of stress majorization (SMACOF), which fits the distances, not their
// squares, to least squares:
//
//   stress(X) = sum_{i<j} (D_ij - |x_i - x_j|)^2          over the sensors in the map
//   X <- (1/m) B(X) X,  i.e.  x_i <- (1/m) sum_{j != i} (D_ij / |x_i - x_j|) (x_i - x_j)
//
// (the Guttman transform, m = sensors in the map; a pair at distance 0 contributes
// nothing). Each step never increases the stress (de Leeuw's majorization argument), so
// a fixed number of steps from the classical map is deterministic and safe; the result
// stays centred and keeps the classical map's orientation and units (lag samples).
// Measured (docs/REPRODUCTION.md, 10 seeds): I-a (c) Procrustes 0.161 -> 0.143 at 2,000
// steps and 0.116 -> 0.106 at 8,000; I-a (b) 0.083 -> 0.073 at 8,000.
//
// The steps can be run a few at a time (start(), step()): the estimator spreads them over
// the samples between MDS publishing a map and the round's end, so that no sample pays
// for all of them; positions() changes only when the last step is done.
//
// Memory: n^2 + 3 n kMaxDims floats (the distances of the update, the iterate, the next
// step, the published map). Cost: O(n^2 dims) per step, one square root and one division
// per pair. Not for an interrupt.
#pragma once

#include <cstddef>
#include <cstdint>
#include <span>

#include "dsp/arena.hpp"
#include "dsp/estimator_config.hpp"

namespace bodyschema::dsp {

class StressRefinement {
 public:
  [[nodiscard]] static constexpr std::size_t required_bytes(std::size_t sensors) {
    return arena_bytes<float>(sensors * sensors) + 3 * arena_bytes<float>(sensors * kMaxDims);
  }

  bool init(std::size_t sensors, std::size_t dims, Arena& arena);

  /// Keeps `distances` (n x n, symmetric) and the sensors in the map (bit k: sensor k)
  /// for the next refine(): the matrix the classical map of this update was made from.
  void begin(std::span<const float> distances, std::uint64_t included);

  /// `steps` Guttman transforms from `start` (n x dims, row-major: the classical map);
  /// the result is positions(). Excluded sensors get position 0. With steps = 0, or
  /// fewer than two sensors in the map, the result is `start` (excluded ones zeroed).
  /// The same as start(start, steps) and then step(steps).
  void refine(std::span<const float> start, std::size_t steps);

  /// refine() in parts: start() takes the start and the number of steps, each step()
  /// runs up to `count` of those left; the last one publishes positions(), bit for bit
  /// what refine() gives. positions() keep the previous result until then.
  void start(std::span<const float> start, std::size_t steps);
  void step(std::size_t count);
  /// Steps started and not yet run.
  [[nodiscard]] std::size_t remaining() const { return remaining_; }
  /// The sensors in the map positions() holds (begin()'s mask at its publication).
  [[nodiscard]] std::uint64_t published_mask() const { return published_included_; }

  /// n x dims, row-major, in the units of the distances: the last finished refinement.
  [[nodiscard]] std::span<const float> positions() const { return published_; }

  /// sum_{i<j} (D_ij - |x_i - x_j|)^2 over the sensors in `included` (tests, tools).
  [[nodiscard]] static float stress(std::span<const float> distances,
                                    std::span<const float> positions, std::size_t sensors,
                                    std::size_t dims, std::uint64_t included);

 private:
  [[nodiscard]] bool in_map(std::size_t k) const { return ((included_ >> k) & 1U) != 0U; }

  std::span<float> distances_{};
  std::span<float> positions_{};
  std::span<float> next_{};
  std::span<float> published_{};
  std::size_t remaining_ = 0;
  std::size_t sensors_in_map_ = 0;
  std::uint64_t included_ = ~std::uint64_t{0};
  std::uint64_t published_included_ = ~std::uint64_t{0};
  std::size_t n_ = 0;
  std::size_t dims_ = 0;
};

}  // namespace bodyschema::dsp
