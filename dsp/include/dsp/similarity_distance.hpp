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
// agreement the two cues count equally; where g says little about F-hat, w is small
// (a body turning in place sees pure time shifts, S near 1 for every pair: r 0.47,
// w 0.11 in I-a (a)), and where g does not grow with F-hat (r <= 0, or g constant) F-hat
// passes through unchanged. The rule has no constant tuned to a scene. Only pairs with
// both sensors in the map and a distance (F-hat > 0; a pair without evidence is 0 until
// path completion gives it one) take part in the fit and the blend. Measured
// (docs/REPRODUCTION.md, 10 seeds): I-a (c) Procrustes 0.136 -> 0.10 at 2,000 steps and
// 0.097 -> 0.06 at 10,000.
//
// Memory: n^2 floats (the blended matrix). Cost per MDS round: three passes over the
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
  /// r at or below this is no agreement (w = 0): rounding noise of an uncorrelated cue
  /// is not a share of it.
  static constexpr float kMinAgreement = 1e-3f;

  [[nodiscard]] static constexpr std::size_t required_bytes(std::size_t sensors) {
    return arena_bytes<float>(sensors * sensors);
  }

  bool init(std::size_t sensors, Arena& arena);

  /// The matrix MDS should read: `distances` blended with the correlation distance of
  /// `similarities` (both n x n and symmetric: the upper triangle is read; similarities
  /// in [-1, 1], larger = more alike) over the sensors in `included` (bit k: sensor k),
  /// as above. Pairs not counted keep their distance. Returns `distances` itself (its
  /// own size) when the weight is 0 (fewer than 3 counted pairs, a cue without
  /// variation, r <= kMinAgreement, a NaN, or spans shorter than n x n); otherwise the
  /// blended copy (n x n). Neither input is written.
  std::span<const float> blend(std::span<const float> distances,
                               std::span<const float> similarities, std::uint64_t included);

  /// The last blend's agreement r (0 when undefined: no variation, too few pairs) and
  /// similarity share w (0 unless r > kMinAgreement).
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
