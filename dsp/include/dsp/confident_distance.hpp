// ConfidentDistance: which correlation peaks are delays, and a distance matrix weighted
// by them (beyond the paper; issue 7; EstimatorConfig::tdoa = TdoaRule::confident).
//
// The paper's eq. 7 folds every argmax into F-hat with the same weight. Two things go
// wrong with that:
//   - Ambiguous curves. Under periodic motion with a period P under about 2T (I-a (a)
//     above ~0.55 rad/s at 64 ms steps and T = 90) the curve has two or more near-equal
//     peaks, d and d +- P, and the argmax picks the short or the long way round at
//     random: the map collapses. assess_peak() finds separated secondary peaks (an
//     interior local maximum with a dip of at least kAmbiguityDip between it and the
//     maximum); when one reaches kAmbiguityRatio of the maximum the delay is known only
//     modulo the period, and the peak nearest d = 0 is taken (the short way round, the
//     smallest delay the data allow), with its confidence times kAmbiguityWeight. Near-
//     equal peaks also occur without periodic motion (I-a (c): 5 % of evaluations at
//     kAmbiguityRatio 0.98, 26 % at 0.9); resolving those toward 0 shortens the pair, so
//     the ratio is set close to 1, where periodic motion puts it.
//   - Windows with no delay in them (nothing swept across the body): the argmax is
//     about uniform on [-T, T] and pulls every distance toward T / 2. Their curves are
//     flat: the peak hardly stands above the curve's own mean. The confidence of an
//     evaluation is that prominence, p = max(0, R(peak) - mean_d R(d)) (the mean is
//     eq. 8's, already computed), in units of what a correlation over w samples can
//     show: c = min(1, p / (2 / sqrt(w))). A peak standing two standard errors of a
//     correlation coefficient (1 / sqrt(w)) above the mean counts fully, a lower one in
//     proportion. (Until session 5, c = min(1, p), which let the most prominent peaks
//     outweigh merely significant ones several times over; with the stress refinement
//     the new rule is no worse on any scenario measured, docs/REPRODUCTION.md.)
// The peak's position is refined to a fraction of a lag by the parabola through it and
// its two neighbours (|offset| <= 0.5; none at d = +-T).
//
// ConfidentDistance keeps, per pair, the confidence-weighted mean of |TDOA| with the
// forgetting of eq. 7, and the same EMA of the weights:
//
//   F_ij <- F_ij + lambda c (|TDOA| - F_ij),   W_ij <- W_ij + lambda c (1 - W_ij)
//   D_ij  = F_ij / W_ij                       (F-hat as MDS reads it, in lag samples)
//
// With c = 1 always this is eq. 7 divided by 1 - (1 - lambda)^k, the same factor for
// every pair, and MDS ignores scale: the paper's map, in lag samples from the first
// evaluation. With varying c no pair is pulled toward F(0) = 0 for having fewer
// confident evaluations: each D_ij is its own weighted mean. Two differences from eq. 7
// follow: the forgetting rate is lambda c, not lambda (an evaluation of confidence 0.3
// moves the mean 0.3 as far), and EstimatorConfig::initial_distance is not used (a pair
// without evidence has no distance, not F(0)). Such a pair (W_ij = 0: never evaluated,
// or only with flat curves) gets, for MDS, the shortest path through the pairs that
// have one, among the sensors in the map (Floyd-Warshall, as MDS-MAP does); in
// practice that is the first map, made before every pair was evaluated once.
//
// Measured (docs/REPRODUCTION.md, 10 seeds): I-a (a) at 1.2 rad/s, where the paper's
// rule collapses (Procrustes 1.00), 0.0002; I-a (c) 0.099 at 8,000 steps against 0.120
// (with the stress refinement); I-b 0.500 at 10,000 against 0.536.
//
// Partial data (a body larger than T spans): the share of each pair's weight whose peak
// sat at d = +-T is kept too; once some pair has most of it there, the pairs with
// kPathShare or more are lower bounds and complete() raises them to the shortest path
// over the others (dsp/path_completion.hpp; docs/DESIGN.md, "partial data").
//
// Memory: 4 floats and 1 byte per pair and an n x n scratch (with the object: 1,984 B
// at I-a, 50,816 B at n = 64). Cost: O(2T + 1) per assessment, O(1) per update, O(n^2)
// per completion, plus O(n^3) when some pair has no distance or the body is larger
// than T. Not for an interrupt.
#pragma once

#include <cstddef>
#include <cstdint>
#include <span>

#include "dsp/arena.hpp"
#include "dsp/estimator_config.hpp"
#include "dsp/lag_covariance.hpp"
#include "dsp/path_completion.hpp"

namespace bodyschema::dsp {

inline constexpr float kAmbiguityRatio = 0.98f;   ///< a second peak this high: ambiguous
inline constexpr float kAmbiguityDip = 0.1f;      ///< R must dip this much between peaks
inline constexpr float kAmbiguityWeight = 0.25f;  ///< confidence factor of ambiguous ones
/// Confidence 1 from a prominence of this many standard errors (1 / sqrt(w)) of a
/// correlation over the window; in proportion below.
inline constexpr float kFullConfidenceErrors = 2.0f;
/// A pair whose confidence-weighted share of peaks at d = +-T reaches this is censored:
/// its delay is mostly beyond T (the body is larger than T spans), and complete() then
/// treats as lower bounds every pair with at least kPathShare of its weight at the edge.
inline constexpr float kCensoredShare = 0.5f;
inline constexpr float kPathShare = 0.1f;
/// ... counted only once the pair's weight W_ij reaches this many times lambda (the
/// weight of that many evaluations of confidence 1).
inline constexpr float kCensoredEvidence = 20.0f;
/// Once censored, the body counts as larger than T until no pair's share reaches this.
inline constexpr float kCensoredRelease = 0.4f;

struct PeakAssessment {
  std::size_t index = 0;    ///< index (d + T) of the chosen peak into R
  bool interior = false;    ///< the chosen peak is not at d = +-T
  bool ambiguous = false;   ///< another separated peak reaches `ratio` of the maximum
  float value = 0.0f;       ///< R at the chosen peak
  float offset_lags = 0.0f; ///< sub-sample position of the chosen peak, in [-0.5, 0.5]
};

/// Looks at R(d) (index d + T, 2T + 1 values) whose maximum is at index `best`.
/// A secondary peak is an interior local maximum m != best such that R dips by at least
/// `dip` below R(m) somewhere between `best` and m: a bump on the flank of the main
/// peak is not a second peak. When secondary peaks reach `ratio` R(best) (R(best) > 0)
/// the curve is ambiguous and the peak nearest d = 0 among them and the maximum is
/// chosen (ties: the negative d). `best` out of range: index `best`, value 0, nothing
/// else set.
PeakAssessment assess_peak(std::span<const float> r, std::size_t best, float dip, float ratio);

struct ConfidentTdoa {
  float magnitude_lags = 0.0f;  ///< |d + offset| of the chosen peak
  float confidence = 0.0f;      ///< c in [0, 1]; 0: no evidence (also for bad input)
  /// min(1, prominence) (times kAmbiguityWeight when ambiguous): the weight of this
  /// evaluation in the pair's edge share (censoring), which keeps the prominence scale.
  float edge_weight = 0.0f;
  std::int16_t lag = 0;         ///< d of the chosen peak (sign as eq. 3)
  bool ambiguous = false;
  bool at_edge = false;         ///< the chosen peak is at d = +-T: the delay may be longer
};

/// The rule above for one evaluation: `r` its curve R(d) at index d + T (at least
/// 2T + 1 values), `tdoa` its argmax (eq. 3) and `mean` its eq. 8 mean. The confidence
/// is the prominence over `full_prominence`, at most 1 (the estimator passes
/// full_confidence_prominence(w); 1: the prominence itself).
ConfidentTdoa confident_tdoa(std::span<const float> r, std::size_t max_lag, std::int16_t tdoa,
                             float mean, float full_prominence);

/// The prominence from which an evaluation counts fully: kFullConfidenceErrors standard
/// errors of a correlation coefficient over `window` samples, 2 / sqrt(w) (0.26 at
/// w = 60, 0.22 at w = 80).
[[nodiscard]] float full_confidence_prominence(std::size_t window);

class ConfidentDistance {
 public:
  [[nodiscard]] static constexpr std::size_t required_bytes(std::size_t sensors) {
    return 4 * arena_bytes<float>(pair_count(sensors)) +
           arena_bytes<PairEvidence>(pair_count(sensors)) + path_completion_bytes(sensors);
  }

  bool init(std::size_t sensors, float learning_rate, Arena& arena);

  /// The prominence at which an evaluation counts fully (the estimator sets
  /// full_confidence_prominence(w) once at init; 1 until then).
  void set_full_prominence(float p) { full_prominence_ = p; }
  [[nodiscard]] float full_prominence() const { return full_prominence_; }

  /// Folds one evaluation of pair (i, j), i != j, into its weighted mean and returns the
  /// pair's D_ij (unchanged when t.confidence <= 0; 0 while the pair has no evidence).
  float fold(std::size_t i, std::size_t j, const ConfidentTdoa& t);

  /// D_ij (0 while the pair has no evidence).
  [[nodiscard]] float distance(std::size_t i, std::size_t j) const;
  /// W_ij: the EMA of the confidences, 0 .. 1 (0: never evaluated with confidence).
  [[nodiscard]] float evidence(std::size_t i, std::size_t j) const {
    return weight_[index(i, j)];
  }

  /// The confidence-weighted share of the pair's evaluations whose peak was at d = +-T
  /// (0 without evidence).
  [[nodiscard]] float edge_share(std::size_t i, std::size_t j) const;

  /// The matrix MDS should read. `distances` itself (n x n, symmetric) when, among the
  /// sensors in `included` (bit k: sensor k is in the map), every pair has evidence and
  /// none is censored (edge_share >= kCensoredShare), or no pair has evidence. Otherwise
  /// a copy in the scratch completed by complete_through_paths()
  /// (dsp/path_completion.hpp): a pair without evidence takes the shortest path through
  /// the measured pairs (the largest distance when none exists); once some pair is
  /// censored, every pair with edge_share >= kPathShare is a lower bound (the larger of
  /// its path and its own value) and only the others are steps of paths. `distances` is
  /// never written.
  std::span<const float> complete(std::span<const float> distances, std::uint64_t included);

  /// complete()'s first pass alone: whether the body is larger than T spans, over the
  /// sensors in `included` (it updates larger_than_lags() as complete() would, and
  /// doing it again with the same state changes nothing), and whether that is decided:
  /// every pair of them has the evidence of kCensoredEvidence full-confidence
  /// evaluations (before that a pair may still turn out censored). For a stage that
  /// runs before complete() in the same round (ZeroLagDistance).
  struct Censoring {
    bool larger_than_lags = false;
    bool decided = false;
  };
  Censoring assess_censoring(std::uint64_t included);

  /// Evaluations whose curve was ambiguous, and pair distances completed, so far.
  [[nodiscard]] std::uint64_t ambiguous_count() const { return ambiguous_; }
  [[nodiscard]] std::uint64_t completed_count() const { return completed_; }
  /// Censored pair distances raised to their path, summed over MDS updates.
  [[nodiscard]] std::uint64_t raised_count() const { return raised_; }
  /// The last complete() found the body larger than T spans (some pair censored).
  [[nodiscard]] bool larger_than_lags() const { return larger_than_lags_; }

 private:
  Censoring scan_censoring(std::uint64_t included, std::size_t& pairs, std::size_t& missing);
  [[nodiscard]] static std::size_t index(std::size_t i, std::size_t j) {
    return i < j ? pair_index(i, j) : pair_index(j, i);
  }

  std::span<float> sum_{};
  std::span<float> weight_{};
  std::span<float> edge_{};
  std::span<float> edge_weight_{};  // the EMA of the edge weights (edge share = edge / it)
  std::span<PairEvidence> evidence_{};
  std::span<float> path_{};
  std::uint64_t ambiguous_ = 0;
  std::uint64_t completed_ = 0;
  std::uint64_t raised_ = 0;
  std::size_t n_ = 0;
  bool larger_than_lags_ = false;
  float rate_ = 0.0f;
  float full_prominence_ = 1.0f;
};

}  // namespace bodyschema::dsp
