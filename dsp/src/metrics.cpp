#include "dsp/metrics.hpp"

#include <Eigen/Core>
#include <Eigen/SVD>
#include <cmath>

#include "dsp/estimator_config.hpp"

namespace bodyschema::dsp::metrics {

namespace {

constexpr int kMaxRows = static_cast<int>(kMaxSensors);

template <int D>
using Layout = Eigen::Matrix<double, Eigen::Dynamic, D, Eigen::ColMajor, kMaxRows, D>;
template <int D>
using Vec = Eigen::Matrix<double, D, 1>;
template <int D>
using Mat = Eigen::Matrix<double, D, D>;

// Sensor 0 closer to the centroid than this fraction of the RMS radius cannot be normalised.
constexpr double kReferenceTolerance = 1e-12;

bool shape_ok(std::span<const float> truth, std::span<const float> estimate, std::size_t n,
              std::size_t dims) {
  return n >= 2 && n <= kMaxSensors && (dims == 2 || dims == 3) &&
         truth.size() >= n * dims && estimate.size() >= n * dims;
}

// Reads n x D row-major floats into `out`, mirrored in the last axis if asked, about their
// centroid. False if any coordinate is not finite.
template <int D>
bool load_centred(std::span<const float> src, std::size_t n, bool mirror, Layout<D>& out) {
  const auto rows = static_cast<Eigen::Index>(n);
  out.resize(rows, D);
  Vec<D> centroid = Vec<D>::Zero();
  for (Eigen::Index r = 0; r < rows; ++r) {
    for (int c = 0; c < D; ++c) {
      const double v = static_cast<double>(
          src[static_cast<std::size_t>(r) * static_cast<std::size_t>(D) +
              static_cast<std::size_t>(c)]);
      if (!std::isfinite(v)) return false;
      out(r, c) = (mirror && c == D - 1) ? -v : v;
    }
    centroid += out.row(r).transpose();
  }
  centroid /= static_cast<double>(n);
  for (Eigen::Index r = 0; r < rows; ++r) out.row(r) -= centroid.transpose();
  return true;
}

// Rotation taking the unit vector u to +x. 2D: G(-arg u) of eq. 11.
Mat<2> rotation_to_x_axis(const Vec<2>& u) {
  Mat<2> g;
  g << u(0), u(1), -u(1), u(0);
  return g;
}

// 3D: the minimal rotation, about k = u x e_x = (0, u_z, -u_y) by the angle between u and
// e_x (Rodrigues): R = cI + [k]x + (1 - c) k^ k^T with c = u_x, |k| = sin. This form needs
// no 1 / (1 + c), so it stays accurate for u near -x. With u_z = 0 it reduces to the 2D G.
Mat<3> rotation_to_x_axis(const Vec<3>& u) {
  const double c = u(0);
  const Vec<3> k(0.0, u(2), -u(1));
  const double s = k.norm();
  if (s == 0.0) {
    // u is +x or -x; for -x turn by pi about z, as the 2D rotation does.
    return c > 0.0 ? Mat<3>::Identity() : Vec<3>(-1.0, -1.0, 1.0).asDiagonal().toDenseMatrix();
  }
  const Vec<3> axis = k / s;
  Mat<3> cross;
  cross << 0.0, -k(2), k(1), k(2), 0.0, -k(0), -k(1), k(0), 0.0;
  return c * Mat<3>::Identity() + cross + (1.0 - c) * (axis * axis.transpose());
}

// The eq. 11 normaliser G(-arg x_1) / ||x_1||, with x_1 = row 0 of a centred layout.
template <int D>
bool normaliser(const Layout<D>& layout, Mat<D>& out) {
  const Vec<D> x1 = layout.row(0).transpose();
  const double norm = x1.norm();
  const double rms = std::sqrt(layout.squaredNorm() / static_cast<double>(layout.rows()));
  if (!(norm > kReferenceTolerance * rms)) return false;
  out = rotation_to_x_axis(Vec<D>(x1 / norm)) / norm;
  return true;
}

template <int D>
double relative_error_fixed(std::span<const float> truth, std::span<const float> estimate,
                            std::size_t n, bool mirror) {
  Layout<D> a;
  Layout<D> b;
  if (!load_centred<D>(truth, n, false, a) || !load_centred<D>(estimate, n, mirror, b)) {
    return kInvalidLayout;
  }
  Mat<D> norm_a;
  Mat<D> norm_b;
  if (!normaliser<D>(a, norm_a) || !normaliser<D>(b, norm_b)) return kInvalidLayout;
  double sum = 0.0;
  for (Eigen::Index r = 0; r < a.rows(); ++r) {
    const Vec<D> pa = norm_a * a.row(r).transpose();
    const Vec<D> pb = norm_b * b.row(r).transpose();
    sum += (pa - pb).norm();
  }
  return sum / static_cast<double>(n);
}

// Best rotation/reflection Q and scale s mapping the centred estimate b onto the
// centred truth a. Returns false when the truth is degenerate; scale 0 for a collapsed
// estimate.
template <int D>
bool procrustes_fit(const Layout<D>& a, const Layout<D>& b, Mat<D>& q, double& scale) {
  if (!(a.squaredNorm() > 0.0)) return false;
  const double estimate_sq = b.squaredNorm();
  if (estimate_sq == 0.0) {
    q = Mat<D>::Identity();
    scale = 0.0;
    return true;
  }
  // Cross-covariance B^T A, summed row by row (fixed-size outer products: no GEMM path).
  Mat<D> cross = Mat<D>::Zero();
  for (Eigen::Index r = 0; r < a.rows(); ++r) {
    cross += b.row(r).transpose() * a.row(r);
  }
  const Eigen::JacobiSVD<Mat<D>> svd(cross, Eigen::ComputeFullU | Eigen::ComputeFullV);
  q = svd.matrixU() * svd.matrixV().transpose();  // rotation or reflection
  // trace(S) = trace(Q^T B^T A) since Q^T U S V^T = V S V^T. (Read through Q rather than
  // singularValues(): g++ 12 -O2 misreports the latter as maybe-uninitialized.)
  scale = (q.transpose() * cross).trace() / estimate_sq;
  return true;
}

template <int D>
double procrustes_fixed(std::span<const float> truth, std::span<const float> estimate,
                        std::size_t n) {
  Layout<D> a;
  Layout<D> b;
  if (!load_centred<D>(truth, n, false, a) || !load_centred<D>(estimate, n, false, b)) {
    return kInvalidLayout;
  }
  Mat<D> q;
  double scale = 0.0;
  if (!procrustes_fit<D>(a, b, q, scale)) return kInvalidLayout;
  if (scale == 0.0) return 1.0;  // best scale is 0: the residual is the whole truth
  double residual_sq = 0.0;
  for (Eigen::Index r = 0; r < a.rows(); ++r) {
    const Eigen::Matrix<double, 1, D> fitted = scale * (b.row(r) * q);
    residual_sq += (a.row(r) - fitted).squaredNorm();
  }
  return std::sqrt(residual_sq / a.squaredNorm());
}

template <int D>
bool procrustes_align_fixed(std::span<const float> truth, std::span<const float> estimate,
                            std::size_t n, std::span<float> aligned) {
  Layout<D> a;
  Layout<D> b;
  if (!load_centred<D>(truth, n, false, a) || !load_centred<D>(estimate, n, false, b)) {
    return false;
  }
  Mat<D> q;
  double scale = 0.0;
  if (!procrustes_fit<D>(a, b, q, scale)) return false;
  for (int k = 0; k < D; ++k) {
    double mean = 0.0;
    for (std::size_t i = 0; i < n; ++i) mean += static_cast<double>(truth[i * D + static_cast<std::size_t>(k)]);
    mean /= static_cast<double>(n);
    for (Eigen::Index r = 0; r < a.rows(); ++r) {
      const double v = scale * (b.row(r) * q.col(k))(0, 0) + mean;
      aligned[static_cast<std::size_t>(r) * D + static_cast<std::size_t>(k)] = static_cast<float>(v);
    }
  }
  return true;
}

}  // namespace

double relative_error(std::span<const float> truth, std::span<const float> estimate,
                      std::size_t n, std::size_t dims) {
  if (!shape_ok(truth, estimate, n, dims)) return kInvalidLayout;
  return dims == 2 ? relative_error_fixed<2>(truth, estimate, n, false)
                   : relative_error_fixed<3>(truth, estimate, n, false);
}

double relative_error_mirror(std::span<const float> truth, std::span<const float> estimate,
                             std::size_t n, std::size_t dims) {
  const double direct = relative_error(truth, estimate, n, dims);
  if (direct < 0.0) return kInvalidLayout;
  const double mirrored = dims == 2 ? relative_error_fixed<2>(truth, estimate, n, true)
                                    : relative_error_fixed<3>(truth, estimate, n, true);
  return mirrored < direct ? mirrored : direct;
}

double procrustes_error(std::span<const float> truth, std::span<const float> estimate,
                        std::size_t n, std::size_t dims) {
  if (!shape_ok(truth, estimate, n, dims)) return kInvalidLayout;
  return dims == 2 ? procrustes_fixed<2>(truth, estimate, n)
                   : procrustes_fixed<3>(truth, estimate, n);
}

bool procrustes_align(std::span<const float> truth, std::span<const float> estimate,
                      std::size_t n, std::size_t dims, std::span<float> aligned) {
  if (!shape_ok(truth, estimate, n, dims) || aligned.size() < n * dims) return false;
  return dims == 2 ? procrustes_align_fixed<2>(truth, estimate, n, aligned)
                   : procrustes_align_fixed<3>(truth, estimate, n, aligned);
}

}  // namespace bodyschema::dsp::metrics
