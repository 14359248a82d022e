// SimilarityDistance: F-hat blended with a second distance cue, the correlation
// distance of the sensors' signals (beyond the paper; issue 7, fast start;
// EstimatorConfig::similarity_distances).
//
// The TDOA is one cue to how far apart two sensors sit; the similarity the estimator
// keeps anyway is another. Sensors close together on a body see nearly the same light,
// so their best-aligned signals are nearly equal: with S_ij the peak of the smoothed
// normalised correlation (SmoothedCorrelation), g_ij = sqrt(1 - S_ij) is, up to the
// factor sqrt(2), the Euclidean distance between the two standardised signals: a
// metric that grows with separation (the "sensoritopic maps" of Olsson, Nehaniv and
// Polani, 2006, build a sensor layout from a distance of this kind alone). Its errors
// are not the TDOA's: F-hat's far pairs are compressed (their delays reach T, and
// windows without a travelling pattern pull every pair toward the middle of [0, T]),
// g's near pairs are. Each round the cue is brought to F-hat's units and weighted by how
// well the two agree:
//
//   beta = sum f g / sum g^2                    (least squares, g to F-hat's units)
//   r    = Pearson correlation of f and g       (over the pairs of sensors in the map)
//   w    = r^2 / 2 if r > 0, else 0             (share of the similarity cue)
//   D_ij = (1 - w) f_ij + w beta g_ij
//
// r^2 is the share of F-hat's variation across pairs that g explains; at full
// agreement the two cues count equally; where g says nothing about F-hat (a body turning
// in place sees pure time shifts, S near 1 for every pair; the paper's eq. 8 similarity
// is near 0 for every pair) w is near 0 and F-hat passes through unchanged. The rule has
// no constant tuned to a scene. Measured (docs/REPRODUCTION.md, 10 seeds): I-a (c)
// Procrustes 0.136 -> 0.10 at 2,000 steps and 0.097 -> 0.06 at 10,000.
//
// Memory: n^2 floats (the blended matrix). Cost per MDS round: two passes over the
// pairs, one square root per pair. Not for an interrupt.
#pragma once

#include <cstddef>
#include <cstdint>
#include <span>

#include "dsp/arena.hpp"
#include "dsp/estimator_config.hpp"

namespace bodyschema::dsp {

class SimilarityDistance {
 public:
  [[nodiscard]] static constexpr std::size_t required_bytes(std::size_t sensors) {
    return arena_bytes<float>(sensors * sensors);
  }

  bool init(std::size_t sensors, Arena& arena);

  /// The matrix MDS should read: `distances` blended with the correlation distance of
  /// `similarities` (both n x n, symmetric; similarities in [-1, 1], larger = more alike)
  /// over the sensors in `included` (bit k: sensor k), as above. Pairs outside the map
  /// keep their distance. Returns `distances` itself when the weight is 0 (fewer than 3
  /// sensors, no variation, r <= 0, or spans too short); otherwise the blended copy.
  /// Neither input is written.
  std::span<const float> blend(std::span<const float> distances,
                               std::span<const float> similarities, std::uint64_t included);

  /// The last blend's agreement r (0 when undefined) and similarity share w.
  [[nodiscard]] float agreement() const { return agreement_; }
  [[nodiscard]] float weight() const { return weight_; }

  /// g = sqrt(1 - s), s clamped to [-1, 1].
  [[nodiscard]] static float correlation_distance(float similarity);

 private:
  std::span<float> blended_{};
  std::size_t n_ = 0;
  float agreement_ = 0.0f;
  float weight_ = 0.0f;
};

}  // namespace bodyschema::dsp
