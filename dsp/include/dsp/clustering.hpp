// Clustering: sensors on the same body part (section 2.4, eq. 10).
//
//   A_ij = 1 if R-hat_ij > epsilon, else 0;   clusters = connected components of A.
//
// Components are found with a union-find over the n(n-1)/2 pairs. Labels are stable
// over time: components claim the label most of their members had before, the
// component with the most such votes first (each label used once); a component whose
// old labels are all taken gets the smallest unused one. A split therefore keeps the
// old label on the larger part, and a merge keeps the label of the majority.
//
// Two-link merges (beyond the paper; issue 7, EstimatorConfig::two_link_merges): single
// linkage merges two clusters on one pair crossing epsilon, and one pair of independent
// bodies whose smoothed similarity flickers over the threshold for a few evaluations
// joins them for that long. With two-link merges, an edge of the graph R-hat > epsilon
// is not counted while it is a bridge (its removal disconnects its component, Tarjan's
// test in one iterative depth-first pass) whose two sides
//   - share no label of the previous partition (it is all that joins sensors that were
//     apart: a chain inside one old cluster is kept),
//   - hold at least kMinBridgeSide sensors each (a lone sensor joins by one link), and
//   - has lasted fewer than `bridge_persistence` updates in a row (the estimator: one
//     smoothing horizon of the similarity, 1/lambda_s evaluations; so pieces joined
//     only by a chain, a limb with sensors in a line, do join in the end).
// The first update, which replaces "no evidence yet", drops nothing. Two parts that were
// apart merge at once when two links join them. A sensor linked by one link to each of
// two old clusters is held apart from both. Measured on Experiment II
// (docs/REPRODUCTION.md).
//
// Split hysteresis (beyond the paper; issue 7, EstimatorConfig::split_margin): a link
// that has lasted `bridge_persistence` updates in a row (the estimator: one smoothing horizon
// of the similarity, as for a lasting bridge) counts while R-hat exceeds a lower `keep`
// threshold; a newer link needs epsilon. A body then splits only when its links fall
// clearly below the threshold, not when the threshold (which the estimator derives
// from null pairs, and which wanders with them) rises a little past a body's weakest
// link; a fresh false merge is undone as soon as its links drop below epsilon, as
// before. Merges need epsilon. With keep = epsilon it is the plain rule.
//
// Memory: 9 n bytes, plus 32 bytes per kept morphology event; with two-link merges also
// 16 n + 7 n bytes of scratch and 2 bytes per pair of link ages; with split hysteresis
// alone the link ages. Cost: O(n^2) per update (O(n^3) worst case when labels
// collide).
#pragma once

#include <cstddef>
#include <cstdint>
#include <span>

#include "dsp/arena.hpp"

namespace bodyschema::dsp {

/// A change of the body's structure seen by the clustering (beyond the paper): one
/// cluster splitting into parts, or clusters merging into one.
struct MorphologyEvent {
  enum class Kind : std::uint8_t { split, merge };
  std::uint64_t sequence = 0;  ///< 1, 2, ... over the estimator's life
  std::uint64_t sample = 0;    ///< samples pushed when it was detected (set by the caller)
  std::uint64_t members = 0;   ///< bit k: sensor k; split: the cluster before; merge: after
  std::uint8_t label = 0;      ///< split: the label the largest part kept; merge: the merged cluster's label
  std::uint8_t parts = 0;      ///< split: parts it fell into; merge: clusters that joined
  Kind kind = Kind::split;
};

class Clustering {
 public:
  /// A bridge with fewer sensors than this on one side (a sensor hanging by one link)
  /// still merges.
  static constexpr std::size_t kMinBridgeSide = 2;

  [[nodiscard]] static constexpr std::size_t required_bytes(std::size_t sensors,
                                                            std::size_t event_capacity = 0,
                                                            bool two_link_merges = false,
                                                            bool split_hysteresis = false) {
    return 5 * arena_bytes<std::uint8_t>(sensors) + 2 * arena_bytes<std::uint16_t>(sensors) +
           (event_capacity != 0 ? arena_bytes<MorphologyEvent>(event_capacity) : 0) +
           (two_link_merges ? arena_bytes<std::uint64_t>(2 * sensors) + arena_bytes<std::uint8_t>(7 * sensors)
                            : 0) +
           (two_link_merges || split_hysteresis
                ? arena_bytes<std::uint16_t>(sensors * (sensors - 1) / 2)
                : 0);
  }

  /// event_capacity: how many of the latest morphology events are kept (0: none).
  /// two_link_merges: see above; a lone link that has lasted `bridge_persistence`
  /// updates in a row merges all the same (a body whose graph is a chain is not kept
  /// apart for ever; the default: never). 0 is taken as 1.
  /// split_hysteresis: see above (the link ages it needs); a link is kept down to
  /// `keep` once it has lasted `bridge_persistence` updates.
  bool init(std::size_t sensors, Arena& arena, std::size_t event_capacity = 0,
            bool two_link_merges = false, std::uint16_t bridge_persistence = 0xFFFF,
            bool split_hysteresis = false);

  /// Recomputes the components of the graph R-hat > epsilon. `similarity` is n x n.
  /// Returns the number of clusters.
  /// `sample` stamps the morphology events this update finds.
  std::size_t update(std::span<const float> similarity, float epsilon, std::uint64_t sample = 0) {
    return update_with_hysteresis(similarity, epsilon, epsilon, sample);
  }
  /// The same with split hysteresis (init with split_hysteresis): a link that has lasted
  /// bridge_persistence updates counts while R-hat > keep (a keep above epsilon acts as
  /// epsilon).
  std::size_t update_with_hysteresis(std::span<const float> similarity, float epsilon, float keep,
                                     std::uint64_t sample);

  [[nodiscard]] std::span<const std::uint8_t> labels() const { return labels_; }
  [[nodiscard]] std::size_t cluster_count() const { return count_; }

  /// Splits and merges found by update() since init, the first update excepted (it
  /// only replaces "no evidence yet"). Every update that changes the partition adds one
  /// event per cluster that split and per cluster that formed by a merge; a sensor
  /// moving from one cluster to another is a split of the first and a merge into the
  /// second. update() stamps them with `sample`.
  [[nodiscard]] std::uint64_t event_count() const { return events_total_; }
  /// The kept events, in ring order (order them by sequence).
  [[nodiscard]] std::span<const MorphologyEvent> event_ring() const {
    return events_.first(events_total_ < events_.size() ? static_cast<std::size_t>(events_total_)
                                                        : events_.size());
  }
  /// The latest min(event_count(), capacity) events, oldest first, in `out`; returns how
  /// many were written.
  std::size_t latest_events(std::span<MorphologyEvent> out) const;


 private:
  std::uint8_t find(std::uint8_t x);
  std::uint8_t majority_label(std::uint8_t root, bool untaken_only, std::uint16_t& votes);
  void record_events(std::uint64_t sample);  // labels_ (old) against root_label_ (new)
  /// Two-link merges: the adjacency words = the graph similarity > epsilon without the
  /// bridges that would merge clusters of the previous partition.
  void build_links(std::span<const float> similarity, float epsilon, float keep);
  /// Whether pair i < j (similarity s) is a link of the graph now: above epsilon, or
  /// above keep once it has lasted bridge_persistence updates; ages its link (only
  /// called when the link ages exist: two-link merges or split hysteresis).
  bool link(float s, std::size_t i, std::size_t j, float epsilon, float keep);
  void push_event(MorphologyEvent::Kind kind, std::uint8_t label, std::uint8_t parts,
                  std::uint64_t members, std::uint64_t sample);

  std::span<std::uint8_t> parent_{};
  std::span<std::uint8_t> labels_{};
  std::span<std::uint8_t> root_label_{};
  std::span<std::uint8_t> label_taken_{};
  std::span<std::uint16_t> votes_{};
  std::span<std::uint8_t> majority_{};
  std::span<std::uint16_t> majority_votes_{};
  std::span<MorphologyEvent> events_{};  // ring: event s at (s - 1) % capacity
  // Two-link merges only (empty otherwise; two spans, not nine, for the images' .data):
  // words: the adjacency (bit j of word i: the link i-j), then the DFS's neighbours not
  // yet looked at; bytes: 7 arrays of n (see build_links).
  std::span<std::uint64_t> link_words_{};
  std::span<std::uint8_t> link_bytes_{};
  std::span<std::uint16_t> link_age_{};  // pair j(j-1)/2 + i: updates in a row with the link
  std::uint16_t bridge_persistence_ = 1;
  std::uint32_t events_total_ = 0;
  bool updated_ = false;  // the first update is not an event
  std::size_t n_ = 0;
  std::size_t count_ = 0;
};

}  // namespace bodyschema::dsp
