// ZeroLagDistance: a third distance cue, the signals' long-run correlation at zero lag,
// taken only where it makes the distances more like a map (beyond the paper; issue 7,
// fast start; EstimatorConfig::zero_lag_distances).
//
// Sensors close together on a body face almost the same way and sit almost in the same
// light and shadow, so over time their signals rise and fall together; far apart, they
// do not. The smoothed curves (SmoothedCorrelation) already hold that statistic for
// every pair: S0_ij = A_ij(0) / B_ij(0), the time-smoothed correlation at d = 0. Its
// correlation distance g_ij = sqrt(1 - S0_ij) is a distance between the standardised
// signals, the cue of sensor-map learning (Pierce and Kuipers 1997; the "sensoritopic
// maps" of Olsson, Nehaniv and Polani 2006). It needs no delay to be found in a window,
// so it is sharp long before the mean TDOA is: on I-a's ring its map alone is twice as
// good as F-hat's at 2,000 steps. It is not always a distance, though: where what a
// sensor sees depends on where it faces more than on where it sits, or a shadow covers
// a whole segment at once (upward-facing sensors on a long body, a head whose sensors
// all move with the gait), its map is wrong in ways no weight can fix. So it enters
// only when the data say it helps, by the model MDS itself assumes: distances of points
// in k = dims dimensions. Each MDS round:
//
//   1. Calibrate: G_ij = max(0, alpha + beta g_ij), the least-squares fit of the round's
//      distances f (F-hat after SimilarityDistance's blend) on g over the pairs of
//      sensors in the map.
//   2. For w = 0, 1/4, 1/2, 3/4, 1: D(w) = (1 - w) f + w G, its double-centred matrix
//      B(w) = -1/2 J D(w)^2 J, and rho(w) = 1 - sum_{top k} lambda^2 / ||B(w)||_F^2, the
//      share of B's energy no k-dimensional map can hold (classical MDS's strain). The
//      w with the least rho is chosen (the smaller on a tie).
//   3. Consistency: the two cues must describe the same body. The classical maps of f
//      and of G (w = 0 and w = 1) may differ by their noise, not more: the Procrustes
//      error between them (rotation, reflection and scale; relative to the r.m.s.
//      radius of f's map) must not exceed sqrt(rho(0) + rho(1)), the relative size of
//      what neither map holds, and that must be below 1 (otherwise any map would pass).
//      A heuristic bound: sqrt(rho) is relative to B, which is quadratic in the
//      coordinates. Otherwise w = 0.
//   4. Not while f may hold lower bounds: the estimator passes `bounds_possible` while
//      ConfidentDistance finds the body larger than T spans or cannot tell yet (some
//      pair without kCensoredEvidence of evidence; ConfidentDistance::assess_censoring(),
//      this round's). A censored f's strain measures the censoring, not the noise.
//
// The k largest eigenvalues come from subspace iteration on dims + kGuardColumns
// columns (the guards leave room for negative eigenvalues of larger magnitude than the
// k-th positive one: B of noisy distances is indefinite), Gram-Schmidt and Rayleigh-Ritz
// through a Jacobi solve of the small matrix, warm-started for each w from the previous
// round (kColdIterations the first time and whenever the sensors in the map change,
// kWarmIterations after). With w = 0 the input passes through untouched. Step 4 needs
// the confident TDOAs (TdoaRule::confident): with the paper's rule there is no
// censoring to consult, and the cue may engage on a body larger than T.
// Measured (docs/REPRODUCTION.md, 10 seeds): see there.
//
// Memory: required_bytes(): 3 n^2 floats (the cue, B, the output), (kWeightSteps + 2)
// n kBasisColumns floats (the warm bases, a product), 2 n kMaxDims (the two maps), n
// floats (row means) and n bytes (the sensors in the map): 3,840 B at n = 12 with the
// object, 58,912 B at n = 64. Cost per MDS round: (kWeightSteps + 1) x (one B,
// kWarmIterations + 1 products of B with n x (dims + kGuardColumns)); see
// BM_ZeroLagSelect (docs/BENCHMARKS.md). Not for an interrupt.
#pragma once

#include <cstddef>
#include <cstdint>
#include <span>

#include "dsp/arena.hpp"
#include "dsp/estimator_config.hpp"
#include "dsp/smoothed_correlation.hpp"

namespace bodyschema::dsp {

class ZeroLagDistance {
 public:
  /// Candidate weights w = s / kWeightSteps, s = 0 .. kWeightSteps.
  static constexpr std::size_t kWeightSteps = 4;
  /// Subspace iterations from the fixed start vectors, and from the last round's basis.
  static constexpr std::size_t kColdIterations = 30;
  static constexpr std::size_t kWarmIterations = 3;
  /// Columns iterated beyond dims (room for negative eigenvalues of larger magnitude).
  static constexpr std::size_t kGuardColumns = 2;
  static constexpr std::size_t kBasisColumns = kMaxDims + kGuardColumns;

  [[nodiscard]] static constexpr std::size_t required_bytes(std::size_t sensors) {
    return 3 * arena_bytes<float>(sensors * sensors) +                    // G, B, output
           arena_bytes<float>((kWeightSteps + 1) * sensors * kBasisColumns) +  // warm bases
           arena_bytes<float>(sensors * kBasisColumns) +                       // B Q
           2 * arena_bytes<float>(sensors * kMaxDims) +                        // two maps
           arena_bytes<float>(sensors) +                                  // row means
           arena_bytes<std::uint8_t>(sensors);                            // sensors in the map
  }

  bool init(std::size_t sensors, std::size_t dims, Arena& arena);

  /// The matrix MDS should read: `distances` (n x n, symmetric; the upper triangle is
  /// read) blended with the calibrated zero-lag correlation distance of `curves` over
  /// the sensors in `included` (bit k: sensor k), with the weight chosen as above.
  /// Returns `distances` itself when the weight is 0: `bounds_possible`; fewer than
  /// dims + 2 sensors in the map; a pair
  /// of them without a distance (F-hat = 0, before every pair has evidence) or with a
  /// NaN; a cue that does not grow with the distances (beta <= 0); no w below rho(0); or
  /// the two maps inconsistent. Otherwise its blended copy (pairs with a sensor out of
  /// the map keep their distance). Neither input is written.
  std::span<const float> select(std::span<const float> distances, const SmoothedCorrelation& curves,
                                std::uint64_t included, bool bounds_possible);
  /// The same with the zero-lag similarities given as a matrix (n x n, upper triangle
  /// read; tests and tools).
  std::span<const float> select(std::span<const float> distances, std::span<const float> zero_lag,
                                std::uint64_t included, bool bounds_possible);

  /// The last select()'s weight w (0: the input passed through), the strain share rho
  /// at w = 0, at w = 1 and of the matrix returned (0 when the round stopped before step 2),
  /// and the consistency ratio e / sqrt(rho(0) + rho(1)) (0 when not reached; above 1:
  /// the maps disagree and w was set to 0).
  [[nodiscard]] float weight() const { return weight_; }
  [[nodiscard]] float strain_distances() const { return strain_first_; }
  [[nodiscard]] float strain_cue() const { return strain_last_; }
  [[nodiscard]] float strain_chosen() const { return strain_chosen_; }
  [[nodiscard]] float consistency() const { return consistency_; }

  /// Procrustes error of map `b` against map `a` (m points of k <= kMaxDims
  /// coordinates, row-major with row stride kMaxDims): the r.m.s. residual of the best
  /// rotation, reflection and scale of b onto a, both about their centroids, over the
  /// r.m.s. radius of a; 1 when either map is a single point. Public for the tests.
  [[nodiscard]] static float procrustes(const float* a, const float* b, std::size_t m, std::size_t k);

 private:
  bool begin(std::span<const float> distances, std::uint64_t included, bool bounds_possible);
  template <typename Visit>
  void each_pair(const Visit& visit) const;  // (i, j), i < j, of the sensors in the map
  template <typename ZeroLag>
  void load_cue(const ZeroLag& zero_lag);  // S0 of each pair of sensors in the map, upper triangle
  std::span<const float> choose(std::span<const float> distances);
  float strain(std::size_t s, float w, bool keep_map);
  void build_b(float w);

  std::span<float> cue_{};      // G_ij for the sensors in the map, n x n
  std::span<float> b_{};        // B(w), m x m (compact: the sensors in the map)
  std::span<float> out_{};      // the blended matrix, n x n
  std::span<float> bases_{};    // per candidate: m x kMaxDims, row-major
  std::span<float> product_{};  // B Q
  std::span<float> map_first_{};  // classical map of w = 0 (m x kMaxDims)
  std::span<float> map_last_{};   // and of w = 1
  std::span<float> means_{};
  std::span<std::uint8_t> index_{};  // compact index -> sensor
  std::span<const float> distances_{};
  std::size_t n_ = 0;
  std::size_t dims_ = 0;
  std::size_t m_ = 0;            // sensors in the map this round
  std::uint64_t included_ = 0;   // the sensors the bases were built for
  bool bases_valid_ = false;     // false: the next round starts cold
  float weight_ = 0.0f;
  float strain_first_ = 0.0f;
  float strain_last_ = 0.0f;
  float strain_chosen_ = 0.0f;
  float consistency_ = 0.0f;
};

}  // namespace bodyschema::dsp
