// IncrementalMap: the smoothed relative-distance matrix F-hat (eq. 7) and the smoothed
// similarity matrix R-hat (eq. 9), updated pair by pair as pairs are evaluated.
//
//   F-hat_ij <- (1 - lambda) F-hat_ij + lambda |Delta T_ij|     (eq. 7, on magnitudes)
//   R-hat_ij <- (1 - lambda) R-hat_ij + lambda script-R_ij      (eq. 9)
//
// The magnitude is smoothed, not the signed TDOA: the sign flips whenever the motion
// reverses and a signed average would cancel to zero. F-hat(0) = 0 with a small lambda
// makes F-hat a scaled running mean of |Delta T| early on, and MDS ignores scale.
// Both matrices are kept full and symmetric (zero diagonal) so MDS reads them directly.
//
// Memory: 2 n^2 floats plus n^2 int16 (last raw TDOA). Cost: O(1) per update.
#pragma once

#include <cstddef>
#include <cstdint>
#include <span>

#include "dsp/arena.hpp"

namespace bodyschema::dsp {

class IncrementalMap {
 public:
  [[nodiscard]] static constexpr std::size_t required_bytes(std::size_t sensors) {
    return 2 * arena_bytes<float>(sensors * sensors) +
           arena_bytes<std::int16_t>(sensors * sensors);
  }

  bool init(std::size_t sensors, float learning_rate, float initial_distance,
            float initial_similarity, Arena& arena);

  /// Applies eqs. 7 and 9 to pair (i, j) with a fresh TDOA and similarity.
  void update(std::size_t i, std::size_t j, std::int16_t tdoa, float similarity) {
    update_replacing_similarity(i, j, tdoa, smoothed_similarity(i, j, similarity));
  }
  /// Eq. 7 for F-hat; R-hat_ij is set to `similarity`, already smoothed by the caller
  /// (Similarity::smoothed_curve).
  void update_replacing_similarity(std::size_t i, std::size_t j, std::int16_t tdoa,
                                   float similarity) {
    const float magnitude = static_cast<float>(tdoa < 0 ? -tdoa : tdoa);
    set(i, j, tdoa, keep_ * distance_[i * n_ + j] + rate_ * magnitude, similarity);
  }

  /// Eq. 9 for R-hat_ij with a fresh similarity, without writing it.
  [[nodiscard]] float smoothed_similarity(std::size_t i, std::size_t j, float similarity) const {
    return keep_ * similarity_[i * n_ + j] + rate_ * similarity;
  }
  /// Writes pair (i, j)'s entries as computed by the caller (ConfidentDistance's D_ij
  /// and a similarity already smoothed), and its latest raw TDOA (eq. 3's argmax).
  void set(std::size_t i, std::size_t j, std::int16_t tdoa, float distance, float similarity) {
    distance_[i * n_ + j] = distance;
    distance_[j * n_ + i] = distance;
    similarity_[i * n_ + j] = similarity;
    similarity_[j * n_ + i] = similarity;
    last_tdoa_[i * n_ + j] = tdoa;
    last_tdoa_[j * n_ + i] = static_cast<std::int16_t>(-tdoa);
  }

  [[nodiscard]] float distance(std::size_t i, std::size_t j) const { return distance_[i * n_ + j]; }
  [[nodiscard]] float similarity(std::size_t i, std::size_t j) const {
    return similarity_[i * n_ + j];
  }
  /// Latest raw signed TDOA of (i, j), as evaluated with i < j (tdoa(j, i) = -tdoa(i, j)).
  [[nodiscard]] std::int16_t last_tdoa(std::size_t i, std::size_t j) const {
    return last_tdoa_[i * n_ + j];
  }
  [[nodiscard]] std::span<const float> distances() const { return distance_; }
  [[nodiscard]] std::span<const float> similarities() const { return similarity_; }
  [[nodiscard]] std::size_t sensors() const { return n_; }

 private:
  std::span<float> distance_{};
  std::span<float> similarity_{};
  std::span<std::int16_t> last_tdoa_{};
  std::size_t n_ = 0;
  float rate_ = 0.0f;
  float keep_ = 1.0f;
};

}  // namespace bodyschema::dsp
