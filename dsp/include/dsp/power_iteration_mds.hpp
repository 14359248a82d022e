// PowerIterationMds: classical multidimensional scaling (section 2.3, ref. [5]) of the
// smoothed distance matrix F-hat into 2 or 3 dimensions.
//
//   B = -1/2 J (D o D) J,   J = I - 11^T / n           (double centring)
//   X = [v_1 sqrt(l_1), ..., v_k sqrt(l_k)]           (top-k eigenpairs of B)
//
// Eigenpairs by power iteration with deflation: vector k iterates y = B v, has the
// already-found vectors projected out, and is normalised. Each update is warm-started
// from the previous solution, so a few iterations per update track a slowly changing
// F-hat, and the output keeps its orientation from one update to the next (each vector
// is kept on the side of its predecessor: the map does not flip). If an iteration
// settles on a negative eigenvalue (B of a non-Euclidean F-hat is indefinite), it is
// repeated on B + sigma I with sigma = -lambda, which ranks eigenvalues algebraically.
// A dimension whose eigenvalue is not positive gets coordinate 0.
//
// Plain loops in a fixed order, not Eigen: the host and the Cortex-M4 must produce the
// same floats, and a vectorised library product would sum in a different order.
//
// Memory: (n^2 + 2 n kMaxDims + 2 n) floats, and on x86-64 hosts, from 16 sensors on, a
// copy of B by columns (n columns of column_stride(n) floats: kColumnCopy), which lets
// the product B v run 8 rows at a time with each row's sum still taken in increasing j
// (the same floats; used where the processor has AVX2). Cost: O(n^2) for B plus
// O(n^2 k iterations) per update. Not interrupt-safe.
#pragma once

#include <cstddef>
#include <cstdint>
#include <span>

#include "dsp/arena.hpp"
#include "dsp/estimator_config.hpp"

namespace bodyschema::dsp {

#if defined(__x86_64__)
inline constexpr bool kColumnCopy = true;
#else
inline constexpr bool kColumnCopy = false;
#endif

class PowerIterationMds {
 public:
  static constexpr std::size_t kColumnCopyFrom = 16;
  /// Floats per column of the column copy (n rounded up to 8; 0 without the copy).
  /// (Below kColumnCopyFrom sensors the row-wise product is as fast: no copy.)
  [[nodiscard]] static constexpr std::size_t column_stride(std::size_t sensors) {
    return kColumnCopy && sensors >= kColumnCopyFrom ? (sensors + 7) / 8 * 8 : 0;
  }

  [[nodiscard]] static constexpr std::size_t required_bytes(std::size_t sensors) {
    return arena_bytes<float>(sensors * sensors) + 2 * arena_bytes<float>(sensors * kMaxDims) +
           2 * arena_bytes<float>(sensors) +
           arena_bytes<float>(sensors * column_stride(sensors));
  }

  bool init(std::size_t sensors, std::size_t dims, Arena& arena);

  /// Rebuilds B from `distances` (n x n, row-major, symmetric) and runs `iterations`
  /// power iterations per eigenvector, warm-started. Bounded cost: use per update.
  void update(std::span<const float> distances, std::size_t iterations);

  /// update() in steps, so a caller can spread it over samples: begin_update() rebuilds
  /// B from `distances`, update_vector(k) iterates vector k (k = 0 .. dims - 1, in that
  /// order: deflation uses the vectors before k), finish_update() publishes the new
  /// positions. The result is identical to update(); positions() keep the previous
  /// solution until finish_update().
  void begin_update(std::span<const float> distances) {
    double_centre(distances);
    copy_columns();
  }

  /// Sensors to map: bit i set = sensor i is included (default all). Excluded sensors
  /// (faulty ones) get position 0 and do not affect the others: B is double-centred over
  /// the included ones only. Takes effect at the next (begin_)update or solve.
  void set_included(std::uint64_t mask) { included_ = mask; }
  /// Tests: off takes the row-wise product B v even where the column copy exists (the
  /// results are the same floats either way). Takes effect at the next (begin_)update.
  void set_column_product(bool on) { use_columns_ = on && !columns_.empty(); }
  [[nodiscard]] std::uint64_t included_mask() const { return included_; }
  /// The mask of the solution positions() hold (included_mask() of the last finish).
  [[nodiscard]] std::uint64_t published_mask() const { return published_included_; }
  void update_vector(std::size_t k, std::size_t iterations) { iterate(k, iterations, 0.0f); }
  void finish_update() { finish(); }

  /// Rebuilds B and iterates each vector until no component moves more than
  /// `tolerance` (or `max_iterations`). Returns the most iterations any vector used.
  std::size_t solve(std::span<const float> distances, std::size_t max_iterations,
                    float tolerance);

  /// The same iteration on a given symmetric n x n matrix instead of a double-centred
  /// one (tests compare it with a dense eigensolver). Returns iterations as solve().
  std::size_t solve_symmetric(std::span<const float> matrix, std::size_t max_iterations,
                              float tolerance);

  /// n x dims, row-major, in the units of the distances (lag samples).
  [[nodiscard]] std::span<const float> positions() const { return positions_.first(n_ * dims_); }
  /// Eigenvalue of B per output dimension.
  [[nodiscard]] std::span<const float> eigenvalues() const {
    return {eigenvalues_, dims_};
  }
  /// Unit eigenvector k (length n).
  [[nodiscard]] std::span<const float> eigenvector(std::size_t k) const {
    return vectors_.subspan(k * n_, n_);
  }
  [[nodiscard]] std::size_t dims() const { return dims_; }
  [[nodiscard]] bool has_solution() const { return has_solution_; }

  /// Double-centred B of the last update (n x n), for tests.
  [[nodiscard]] std::span<const float> centred() const { return b_; }

 private:
  void double_centre(std::span<const float> distances);
  [[nodiscard]] bool included(std::size_t i) const { return ((included_ >> i) & 1U) != 0U; }
  std::size_t iterate(std::size_t k, std::size_t max_iterations, float tolerance);
  std::size_t iterate_all(std::size_t max_iterations, float tolerance);
  void finish();
  /// y = B v, each y[i] summed from +0 in increasing j.
  void product(const float* v, float* y) const;
  /// Fills columns_ from b_ (after every change of B).
  void copy_columns();

  std::span<float> b_{};
  std::span<float> columns_{};    // kColumnCopy: column j of B at [j stride, j stride + n)
  std::span<float> vectors_{};    // dims x n, vector k at [k n, (k+1) n)
  std::span<float> positions_{};  // n x dims
  std::span<float> work_{};       // n
  std::uint64_t included_ = ~std::uint64_t{0};
  std::uint64_t published_included_ = ~std::uint64_t{0};
  std::span<float> previous_{};   // n
  float eigenvalues_[kMaxDims] = {0.f, 0.f, 0.f};
  std::size_t n_ = 0;
  std::size_t dims_ = 0;
  bool has_solution_ = false;
  bool use_columns_ = false;  // the column copy exists and this processor runs its product
};

}  // namespace bodyschema::dsp
