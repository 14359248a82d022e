// Path completion: distances for the pairs that have no usable measurement, through the
// graph of the pairs that have one (beyond the paper; issue 7, "partial data").
//
// Paper section 2.4: with a fixed window w and lag range T, a pair further apart than
// the motion carries in T samples has no TDOA in [-T, T]; eq. 3's argmax then sits at
// the edge and eq. 7 averages min(delay, T): the distance saturates and MDS folds a
// long body onto itself. Such a pair's value is a lower bound, not a measurement. As in
// MDS-MAP (Shang et al. 2003), the distance of a pair that is not measured is the
// shortest path through the measured ones (Floyd-Warshall over the sensors in the map):
//
//   measured     D'_ij = D_ij
//   lower_bound  D'_ij = max(D_ij, P_ij)     P_ij: shortest path over measured pairs
//                        (D_ij when no path joins them)
//   none         D'_ij = P_ij               (the largest measured distance, no path)
//
// A path over pairs along the body overestimates a chord of a curved body (a ring), so
// only pairs whose own value is not a measurement take it. Pairs with a sensor outside
// `included` (a sensor left out of the map) are copied, and paths never pass through
// such a sensor.
//
// Memory: the caller's n x n output (path_completion_bytes). Cost: O(n^2) to classify,
// O(n^3) for the paths, only when some pair in the map is not measured (n = 24: 13,824
// relaxations; n = 64: 262,144). Not for an interrupt.
#pragma once

#include <cstddef>
#include <cstdint>
#include <span>

#include "dsp/arena.hpp"
#include "dsp/estimator_config.hpp"
#include "dsp/lag_covariance.hpp"
#include "dsp/status.hpp"

namespace bodyschema::dsp {

/// What a pair's distance is worth.
enum class PairEvidence : std::uint8_t {
  measured,     ///< a delay seen inside [-T, T]: take it as it is
  lower_bound,  ///< the delay is mostly beyond T: the value is at most the distance
  none,         ///< nothing seen yet
};

struct PathCompletionCounts {
  std::uint32_t filled = 0;  ///< `none` pairs in the map given a path (or the largest)
  std::uint32_t raised = 0;  ///< `lower_bound` pairs in the map whose path exceeded D_ij
};

/// Bytes of the n x n output (floats, row-major, symmetric).
[[nodiscard]] constexpr std::size_t path_completion_bytes(std::size_t sensors) {
  return arena_bytes<float>(sensors * sensors);
}

/// Writes D' (above) into `out` (n x n), from `distances` (n x n, symmetric; only the
/// upper triangle is read) and `evidence` (one per pair, at pair_index(i, j), i < j).
/// Bad input writes nothing: too_few_sensors (n < 2), too_many_sensors (n > 64, the
/// width of `included`), arena_too_small (a span shorter than n x n or pair_count(n)).
/// `out` must not overlap `distances`.
Status complete_through_paths(std::span<const float> distances,
                              std::span<const PairEvidence> evidence, std::size_t sensors,
                              std::uint64_t included, std::span<float> out,
                              PathCompletionCounts& counts);

}  // namespace bodyschema::dsp
