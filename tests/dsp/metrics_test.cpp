// Layout metrics: invariances each metric promises, a hand-checked perturbation, the 3D
// roll limitation of the literal eq. 11, and the sentinel for degenerate input.
#include "dsp/metrics.hpp"

#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <limits>
#include <numbers>
#include <random>
#include <vector>

namespace bodyschema::dsp::metrics {
namespace {

using Layout = std::vector<float>;  // row-major n x dims

// Coordinates on a 1/256 grid, small enough that the quarter turns, power-of-two scales
// and dyadic shifts the tests apply are exact in float.
Layout on_grid(Layout layout) {
  for (auto& v : layout) v = std::round(v * 256.0f) / 256.0f;
  return layout;
}

// Twelve sensors on a ring, as in the paper's Experiment I-a (radius 27.5 mm), slightly
// irregular so no symmetry makes a wrong alignment look right.
Layout ring_2d() {
  Layout out;
  for (int i = 0; i < 12; ++i) {
    const double angle = 2.0 * std::numbers::pi * i / 12.0 + 0.05 * std::sin(3.0 * i);
    const double radius = 27.5 * (1.0 + 0.03 * std::cos(5.0 * i));
    out.push_back(static_cast<float>(radius * std::cos(angle) + 4.0));
    out.push_back(static_cast<float>(radius * std::sin(angle) - 2.0));
  }
  return on_grid(out);
}

Layout sphere_3d() {
  // Points on a sphere (the Aibo head of Experiment I-b), irregular, off-centre.
  Layout out;
  for (int i = 0; i < 10; ++i) {
    const double z = -0.9 + 1.8 * i / 9.0;
    const double rho = std::sqrt(1.0 - z * z);
    const double phi = 2.4 * i + 0.3;
    out.push_back(static_cast<float>(rho * std::cos(phi) + 0.5));
    out.push_back(static_cast<float>(rho * std::sin(phi) - 0.25));
    out.push_back(static_cast<float>(z + 1.0));
  }
  return on_grid(out);
}

std::size_t rows(const Layout& layout, std::size_t dims) { return layout.size() / dims; }

// p -> scale * M p + shift, in double, rounded to float once.
template <std::size_t D>
Layout transform(const Layout& layout, const std::array<std::array<double, D>, D>& m,
                 double scale, const std::array<double, D>& shift) {
  Layout out(layout.size());
  for (std::size_t r = 0; r < layout.size() / D; ++r) {
    for (std::size_t c = 0; c < D; ++c) {
      double v = shift[c];
      for (std::size_t k = 0; k < D; ++k) {
        v += scale * m[c][k] * static_cast<double>(layout[r * D + k]);
      }
      out[r * D + c] = static_cast<float>(v);
    }
  }
  return out;
}

std::array<std::array<double, 2>, 2> rotation_2d(double angle) {
  return {{{std::cos(angle), -std::sin(angle)}, {std::sin(angle), std::cos(angle)}}};
}

// Rotation by `angle` about the unit axis (x, y, z).
std::array<std::array<double, 3>, 3> rotation_3d(double x, double y, double z, double angle) {
  const double norm = std::sqrt(x * x + y * y + z * z);
  x /= norm;
  y /= norm;
  z /= norm;
  const double c = std::cos(angle);
  const double s = std::sin(angle);
  const double t = 1.0 - c;
  return {{{t * x * x + c, t * x * y - s * z, t * x * z + s * y},
           {t * x * y + s * z, t * y * y + c, t * y * z - s * x},
           {t * x * z - s * y, t * y * z + s * x, t * z * z + c}}};
}

Layout centred(const Layout& layout, std::size_t dims) {
  const std::size_t n = rows(layout, dims);
  std::vector<double> mean(dims, 0.0);
  for (std::size_t r = 0; r < n; ++r) {
    for (std::size_t c = 0; c < dims; ++c) mean[c] += layout[r * dims + c] / double(n);
  }
  Layout out(layout.size());
  for (std::size_t r = 0; r < n; ++r) {
    for (std::size_t c = 0; c < dims; ++c) {
      out[r * dims + c] = static_cast<float>(layout[r * dims + c] - mean[c]);
    }
  }
  return out;
}

TEST(Metrics, IdenticalLayoutsGiveZero) {
  const Layout a = ring_2d();
  EXPECT_EQ(relative_error(a, a, 12, 2), 0.0);
  EXPECT_EQ(relative_error_mirror(a, a, 12, 2), 0.0);
  EXPECT_NEAR(procrustes_error(a, a, 12, 2), 0.0, 1e-12);
  const Layout b = sphere_3d();
  EXPECT_EQ(relative_error(b, b, 10, 3), 0.0);
  EXPECT_EQ(relative_error_mirror(b, b, 10, 3), 0.0);
  EXPECT_NEAR(procrustes_error(b, b, 10, 3), 0.0, 1e-12);
}

TEST(Metrics, ExactSimilarityGivesZero2D) {
  // Quarter turn, x2 and a dyadic shift: exact in float, so the metrics see a true copy.
  const Layout a = ring_2d();
  const Layout b = transform<2>(a, {{{0.0, -1.0}, {1.0, 0.0}}}, 2.0, {8.0, -0.5});
  EXPECT_NEAR(procrustes_error(a, b, 12, 2), 0.0, 1e-9);
  EXPECT_NEAR(relative_error(a, b, 12, 2), 0.0, 1e-9);
  EXPECT_NEAR(relative_error_mirror(a, b, 12, 2), 0.0, 1e-9);
}

TEST(Metrics, AnySimilarityGivesZeroToFloatRounding2D) {
  const Layout a = ring_2d();
  const Layout b = transform<2>(a, rotation_2d(0.7), 1.7, {3.2, -1.1});
  EXPECT_NEAR(procrustes_error(a, b, 12, 2), 0.0, 1e-6);
  EXPECT_NEAR(relative_error(a, b, 12, 2), 0.0, 1e-6);
}

TEST(Metrics, MirrorIsRemovedOnlyByTheMirrorVariantAndProcrustes) {
  const Layout a = ring_2d();
  const Layout flipped = transform<2>(a, {{{1.0, 0.0}, {0.0, -1.0}}}, 1.0, {0.0, 0.0});
  const Layout b = transform<2>(flipped, {{{0.0, -1.0}, {1.0, 0.0}}}, 0.5, {1.0, 2.0});
  EXPECT_NEAR(relative_error_mirror(a, b, 12, 2), 0.0, 1e-9);
  EXPECT_NEAR(procrustes_error(a, b, 12, 2), 0.0, 1e-9);
  EXPECT_GT(relative_error(a, b, 12, 2), 0.1);
}

TEST(Metrics, HandCheckedPerturbation) {
  // Unit square's corners on the axes; sensors 1 and 3 pushed +h and -h along x. The
  // centroid stays at 0 and sensor 0 stays on +x with norm 1, so eq. 11 is a plain mean:
  // e_r = (0 + h + 0 + h) / 4 = h / 2.
  // Procrustes: B^T A = [[2, 2h], [0, 2]], trace(S) = sqrt(16 + 4h^2), ||B||^2 = 4 + 2h^2,
  // ||A||^2 = 4, residual^2 = 4 - (16 + 4h^2) / (4 + 2h^2), error = h / sqrt(4 + 2h^2).
  constexpr float h = 0.25f;
  const Layout a = {1, 0, 0, 1, -1, 0, 0, -1};
  const Layout b = {1, 0, h, 1, -1, 0, -h, -1};
  const double hd = h;
  EXPECT_NEAR(relative_error(a, b, 4, 2), hd / 2.0, 1e-12);
  EXPECT_NEAR(relative_error_mirror(a, b, 4, 2), hd / 2.0, 1e-12);
  EXPECT_NEAR(procrustes_error(a, b, 4, 2), hd / std::sqrt(4.0 + 2.0 * hd * hd), 1e-12);
  // Rotating, scaling and shifting the estimate changes neither (all exact in float).
  const Layout moved = transform<2>(b, {{{0.0, 1.0}, {-1.0, 0.0}}}, 3.0, {5.0, 7.0});
  EXPECT_NEAR(relative_error(a, moved, 4, 2), hd / 2.0, 1e-12);
  EXPECT_NEAR(procrustes_error(a, moved, 4, 2), hd / std::sqrt(4.0 + 2.0 * hd * hd), 1e-12);
}

TEST(Metrics, NormalisationUsesSensorZeroAboutTheCentroid) {
  // Same perturbation but with sensor 0 at (2, 0) from the centroid: every normalised
  // distance halves, so e_r = h / 4.
  constexpr float h = 0.5f;
  const Layout a = {2, 0, 0, 1, -2, 0, 0, -1};
  const Layout b = {2, 0, h, 1, -2, 0, -h, -1};
  EXPECT_NEAR(relative_error(a, b, 4, 2), 0.5 / 4.0, 1e-12);
}

TEST(Metrics, ThreeDimensionalSimilarities) {
  const Layout a = sphere_3d();
  // Rotation about the axis (x_1 - centroid) x e_x keeps the minimal normalising rotation
  // consistent, so even the literal eq. 11 sees no error.
  const Layout ca = centred(a, 3);
  const double uy = ca[1];
  const double uz = ca[2];
  const Layout in_plane =
      transform<3>(a, rotation_3d(0.0, uz, -uy, 0.8), 2.5, {1.0, -3.0, 0.5});
  EXPECT_NEAR(relative_error(a, in_plane, 10, 3), 0.0, 1e-6);
  EXPECT_NEAR(procrustes_error(a, in_plane, 10, 3), 0.0, 1e-6);

  // A general rotation: Procrustes sees none, eq. 11 (no roll fixed) does.
  const Layout general =
      transform<3>(a, rotation_3d(0.3, -0.5, 0.8, 1.1), 0.7, {0.0, 2.0, -1.0});
  EXPECT_NEAR(procrustes_error(a, general, 10, 3), 0.0, 1e-6);
  const Layout roll = transform<3>(a, rotation_3d(ca[0], ca[1], ca[2], 1.0), 1.0,
                                   {0.0, 0.0, 0.0});  // roll about sensor 0's direction
  EXPECT_NEAR(procrustes_error(a, roll, 10, 3), 0.0, 1e-6);
  EXPECT_GT(relative_error(a, roll, 10, 3), 0.05);

  // Mirror z -> -z with scale and shift (exact in float).
  const Layout mirrored = transform<3>(
      a, {{{1.0, 0.0, 0.0}, {0.0, 1.0, 0.0}, {0.0, 0.0, -1.0}}}, 2.0, {0.0, 0.0, 4.0});
  EXPECT_NEAR(procrustes_error(a, mirrored, 10, 3), 0.0, 1e-9);
  EXPECT_NEAR(relative_error_mirror(a, mirrored, 10, 3), 0.0, 1e-9);
  EXPECT_GT(relative_error(a, mirrored, 10, 3), 0.05);
  // Mirrored after an in-plane rotation: the mirror variant still undoes it.
  const Layout mirrored_turned = transform<3>(
      in_plane, {{{1.0, 0.0, 0.0}, {0.0, 1.0, 0.0}, {0.0, 0.0, -1.0}}}, 1.0, {0.0, 0.0, 0.0});
  EXPECT_NEAR(relative_error_mirror(a, mirrored_turned, 10, 3), 0.0, 1e-6);
  EXPECT_NEAR(procrustes_error(a, mirrored_turned, 10, 3), 0.0, 1e-6);
}

TEST(Metrics, PlanarThreeDimensionalMatchesTwoDimensional) {
  const Layout a2 = ring_2d();
  const Layout b2 = transform<2>(a2, rotation_2d(2.0), 1.3, {0.1, 0.2});
  Layout b2_noisy = b2;
  for (std::size_t k = 0; k < b2_noisy.size(); ++k) {
    b2_noisy[k] += 0.7f * static_cast<float>(std::sin(1.7 * static_cast<double>(k)));
  }
  Layout a3;
  Layout b3;
  for (std::size_t r = 0; r < 12; ++r) {
    a3.insert(a3.end(), {a2[2 * r], a2[2 * r + 1], 0.0f});
    b3.insert(b3.end(), {b2_noisy[2 * r], b2_noisy[2 * r + 1], 0.0f});
  }
  const double e2 = relative_error(a2, b2_noisy, 12, 2);
  EXPECT_GT(e2, 0.01);
  EXPECT_NEAR(relative_error(a3, b3, 12, 3), e2, 1e-14);
  EXPECT_NEAR(procrustes_error(a3, b3, 12, 3), procrustes_error(a2, b2_noisy, 12, 2), 1e-12);
}

TEST(Metrics, SensorZeroOnNegativeXAxis) {
  // Centred sensor 0 exactly on -x: the 3D normaliser turns by pi about z. The estimate is
  // the truth turned by pi about z (exact), which puts its sensor 0 on +x.
  const Layout a = {-2, 0, 0, 1, 1, 0.5f, 1, -1, -0.5f};  // centroid 0
  const Layout b = {2, 0, 0, -1, -1, 0.5f, -1, 1, -0.5f};
  EXPECT_NEAR(relative_error(a, b, 3, 3), 0.0, 1e-15);
  // Nearly antiparallel: still accurate.
  const Layout c = {-2, 1e-6f, 0, 1, 1, 0.5f, 1, -1 - 1e-6f, -0.5f};
  const Layout d = {2, -1e-6f, 0, -1, -1, 0.5f, -1, 1 + 1e-6f, -0.5f};
  EXPECT_NEAR(relative_error(c, d, 3, 3), 0.0, 1e-12);
}

TEST(Metrics, RandomLayoutsGiveFiniteNonNegativeErrors) {
  std::mt19937 rng(3);
  std::normal_distribution<float> normal(0.0f, 1.0f);
  for (std::size_t dims = 2; dims <= 3; ++dims) {
    for (int trial = 0; trial < 50; ++trial) {
      const std::size_t n = 2 + static_cast<std::size_t>(trial) % 63;
      Layout a(n * dims);
      Layout b(n * dims);
      for (auto& v : a) v = normal(rng);
      for (auto& v : b) v = normal(rng);
      const double e = relative_error(a, b, n, dims);
      const double m = relative_error_mirror(a, b, n, dims);
      const double p = procrustes_error(a, b, n, dims);
      EXPECT_TRUE(std::isfinite(e) && e >= 0.0);
      EXPECT_TRUE(std::isfinite(m) && m >= 0.0 && m <= e);
      EXPECT_TRUE(std::isfinite(p) && p >= 0.0 && p <= 1.0 + 1e-12);  // s = 0 gives 1
    }
  }
}

TEST(Metrics, AlignMapsTheEstimateOntoTheTruth) {
  for (std::size_t dims : {2U, 3U}) {
    const Layout a = dims == 2 ? ring_2d() : sphere_3d();
    const std::size_t n = rows(a, dims);
    Layout b = dims == 2 ? transform<2>(a, rotation_2d(0.7), 1.7, {3.2, -1.1})
                         : transform<3>(a, rotation_3d(1, 2, 3, 0.9), 0.6, {1.0, 2.0, -3.0});
    for (std::size_t r = 0; r < n; ++r) b[r * dims] = -b[r * dims];  // and a mirror
    Layout aligned(a.size(), 99.0f);
    ASSERT_TRUE(procrustes_align(a, b, n, dims, aligned));
    for (std::size_t k = 0; k < a.size(); ++k) EXPECT_NEAR(aligned[k], a[k], 1e-5) << dims << " " << k;
  }
  Layout small(3);
  EXPECT_FALSE(procrustes_align(ring_2d(), ring_2d(), 12, 2, small));
}

TEST(Metrics, DegenerateInputGivesTheSentinel) {
  const Layout a = ring_2d();
  const Layout one = {1.0f, 2.0f};
  EXPECT_EQ(relative_error(one, one, 1, 2), kInvalidLayout);
  EXPECT_EQ(procrustes_error(one, one, 1, 2), kInvalidLayout);
  EXPECT_EQ(relative_error(a, a, 0, 2), kInvalidLayout);
  EXPECT_EQ(relative_error(a, a, 12, 1), kInvalidLayout);
  EXPECT_EQ(relative_error(a, a, 6, 4), kInvalidLayout);
  EXPECT_EQ(procrustes_error(a, a, 13, 2), kInvalidLayout);  // span too short
  const Layout many(65 * 2, 1.0f);
  EXPECT_EQ(procrustes_error(many, many, 65, 2), kInvalidLayout);

  const Layout point(12 * 2, 3.0f);  // every sensor at one point
  EXPECT_EQ(relative_error(point, a, 12, 2), kInvalidLayout);
  EXPECT_EQ(relative_error(a, point, 12, 2), kInvalidLayout);
  EXPECT_EQ(relative_error_mirror(a, point, 12, 2), kInvalidLayout);
  EXPECT_EQ(procrustes_error(point, a, 12, 2), kInvalidLayout);
  EXPECT_EQ(procrustes_error(a, point, 12, 2), 1.0);  // documented: collapsed estimate

  // Sensor 0 at the centroid cannot normalise eq. 11; Procrustes does not need it.
  const Layout centre_first = {0, 0, 1, 0, -1, 0, 0, 1, 0, -1};
  EXPECT_EQ(relative_error(centre_first, centre_first, 5, 2), kInvalidLayout);
  EXPECT_NEAR(procrustes_error(centre_first, centre_first, 5, 2), 0.0, 1e-12);

  Layout bad = a;
  bad[5] = std::numeric_limits<float>::quiet_NaN();
  EXPECT_EQ(relative_error(a, bad, 12, 2), kInvalidLayout);
  EXPECT_EQ(procrustes_error(bad, a, 12, 2), kInvalidLayout);
  bad[5] = std::numeric_limits<float>::infinity();
  EXPECT_EQ(relative_error_mirror(bad, a, 12, 2), kInvalidLayout);
}

}  // namespace
}  // namespace bodyschema::dsp::metrics
