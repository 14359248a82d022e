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
// Memory: 9 n bytes. Cost: O(n^2) per update (O(n^3) worst case when labels collide).
#pragma once

#include <cstddef>
#include <cstdint>
#include <span>

#include "dsp/arena.hpp"

namespace bodyschema::dsp {

class Clustering {
 public:
  [[nodiscard]] static constexpr std::size_t required_bytes(std::size_t sensors) {
    return 5 * arena_bytes<std::uint8_t>(sensors) + 2 * arena_bytes<std::uint16_t>(sensors);
  }

  bool init(std::size_t sensors, Arena& arena);

  /// Recomputes the components of the graph R-hat > epsilon. `similarity` is n x n.
  /// Returns the number of clusters.
  std::size_t update(std::span<const float> similarity, float epsilon);

  [[nodiscard]] std::span<const std::uint8_t> labels() const { return labels_; }
  [[nodiscard]] std::size_t cluster_count() const { return count_; }

 private:
  std::uint8_t find(std::uint8_t x);
  std::uint8_t majority_label(std::uint8_t root, bool untaken_only, std::uint16_t& votes);

  std::span<std::uint8_t> parent_{};
  std::span<std::uint8_t> labels_{};
  std::span<std::uint8_t> root_label_{};
  std::span<std::uint8_t> label_taken_{};
  std::span<std::uint16_t> votes_{};
  std::span<std::uint8_t> majority_{};
  std::span<std::uint16_t> majority_votes_{};
  std::size_t n_ = 0;
  std::size_t count_ = 0;
};

}  // namespace bodyschema::dsp
