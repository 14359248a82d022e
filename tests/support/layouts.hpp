// Test support for the map tests: exact distance matrices of known layouts, and the
// Procrustes residual of an estimate against the truth (Eigen's SVD, so these tests
// do not depend on dsp/metrics, which they would then be testing with itself).
#pragma once

#include <Eigen/Dense>

#include <cmath>
#include <cstddef>
#include <span>
#include <vector>

namespace bodyschema::test {

/// n x n Euclidean distances of `xyz` (n points of `dims` coordinates, row-major).
inline std::vector<float> distances_of(const std::vector<double>& xyz, std::size_t n,
                                       std::size_t dims) {
  std::vector<float> d(n * n);
  for (std::size_t i = 0; i < n; ++i) {
    for (std::size_t j = 0; j < n; ++j) {
      double s = 0.0;
      for (std::size_t k = 0; k < dims; ++k) {
        const double e = xyz[i * dims + k] - xyz[j * dims + k];
        s += e * e;
      }
      d[i * n + j] = static_cast<float>(std::sqrt(s));
    }
  }
  return d;
}

/// Procrustes residual (rotation, reflection, scale), both sides centred, relative to
/// the RMS radius of the truth.
inline double procrustes(const std::vector<double>& truth, std::span<const float> est,
                         std::size_t n, std::size_t dims) {
  Eigen::MatrixXd a(n, dims), b(n, dims);
  for (std::size_t i = 0; i < n; ++i) {
    for (std::size_t k = 0; k < dims; ++k) {
      a(static_cast<Eigen::Index>(i), static_cast<Eigen::Index>(k)) = truth[i * dims + k];
      b(static_cast<Eigen::Index>(i), static_cast<Eigen::Index>(k)) = est[i * dims + k];
    }
  }
  a.rowwise() -= a.colwise().mean();
  b.rowwise() -= b.colwise().mean();
  Eigen::JacobiSVD<Eigen::MatrixXd> svd(b.transpose() * a, Eigen::ComputeFullU | Eigen::ComputeFullV);
  const Eigen::MatrixXd r = svd.matrixU() * svd.matrixV().transpose();
  const double scale = svd.singularValues().sum() / b.squaredNorm();
  const Eigen::MatrixXd fit = scale * b * r;
  return std::sqrt((fit - a).squaredNorm() / a.squaredNorm());
}

}  // namespace bodyschema::test
