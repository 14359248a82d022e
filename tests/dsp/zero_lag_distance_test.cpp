// ZeroLagDistance: the zero-lag correlation distance, blended in at the weight of least
// strain when its map agrees with the distances' own; the cases it must leave alone,
// its Procrustes residual, and its place in the estimator.
#include "dsp/zero_lag_distance.hpp"

#include <gtest/gtest.h>

#include <Eigen/Dense>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <random>
#include <string>
#include <vector>

#include "dsp/body_schema_estimator.hpp"
#include "support/arena.hpp"
#include "support/layouts.hpp"
#include "support/optional_module.hpp"
#include "support/signals.hpp"

namespace bodyschema::dsp {
namespace {

constexpr std::uint64_t kAll = ~std::uint64_t{0};

struct Owned {
  Owned(std::size_t n, std::size_t dims)
      : storage(test::storage_for(ZeroLagDistance::required_bytes(n))) {
    Arena arena(test::aligned_arena(storage, ZeroLagDistance::required_bytes(n)));
    ok = z.init(n, dims, arena) && !arena.failed() &&
         arena.used() == ZeroLagDistance::required_bytes(n);
  }
  std::vector<std::byte> storage;
  ZeroLagDistance z;
  bool ok = false;
};

// n sensors evenly on a unit circle (I-a's ring), 2D.
std::vector<double> ring(std::size_t n) {
  std::vector<double> xy(2 * n);
  for (std::size_t i = 0; i < n; ++i) {
    const double a = 2.0 * 3.14159265358979 * static_cast<double>(i) / static_cast<double>(n);
    xy[2 * i] = std::cos(a);
    xy[2 * i + 1] = std::sin(a);
  }
  return xy;
}

// n points uniform in [-1, 1]^dims.
std::vector<double> random_layout(std::size_t n, std::size_t dims, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  std::vector<double> xyz(dims * n);
  for (double& v : xyz) v = u(rng);
  return xyz;
}

// Distances in F-hat's units (scale 30, offset 5) with multiplicative noise.
std::vector<float> noisy(const std::vector<float>& d, std::size_t n, double noise, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> g(0.0, 1.0);
  std::vector<float> f(n * n, 0.0f);
  for (std::size_t i = 0; i < n; ++i) {
    for (std::size_t j = i + 1; j < n; ++j) {
      const double v = (5.0 + 30.0 * d[i * n + j]) * (1.0 + noise * g(rng));
      f[i * n + j] = f[j * n + i] = static_cast<float>(std::max(v, 0.5));
    }
  }
  return f;
}

// A zero-lag similarity whose correlation distance is exactly proportional to d:
// S0 = 1 - (d / span)^2 / 2.
std::vector<float> exact_cue(const std::vector<float>& d, std::size_t n) {
  const float span = *std::max_element(d.begin(), d.end());
  std::vector<float> s(n * n, 1.0f);
  for (std::size_t k = 0; k < n * n; ++k) {
    const float u = d[k] / span;
    s[k] = 1.0f - 0.5f * u * u;
  }
  return s;
}

// The eigenvalues (ascending) of B = -1/2 J d^2 J, from a dense eigensolver.
Eigen::VectorXd dense_spectrum(const std::vector<float>& d, std::size_t n) {
  const auto ni = static_cast<Eigen::Index>(n);
  Eigen::MatrixXd sq(ni, ni);
  for (std::size_t i = 0; i < n; ++i) {
    for (std::size_t j = 0; j < n; ++j) {
      sq(static_cast<Eigen::Index>(i), static_cast<Eigen::Index>(j)) =
          static_cast<double>(d[i * n + j]) * d[i * n + j];
    }
  }
  const Eigen::MatrixXd j =
      Eigen::MatrixXd::Identity(ni, ni) - Eigen::MatrixXd::Constant(ni, ni, 1.0 / static_cast<double>(n));
  return Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd>(-0.5 * j * sq * j).eigenvalues();
}

// The strain share rho of `d` in k dimensions, from a dense eigensolver.
double dense_strain(const std::vector<float>& d, std::size_t n, std::size_t k) {
  const Eigen::VectorXd ev = dense_spectrum(d, n);
  double top = 0.0;
  for (std::size_t r = 0; r < k; ++r) {
    const double l = std::max(0.0, ev(static_cast<Eigen::Index>(n - 1 - r)));
    top += l * l;
  }
  return 1.0 - top / ev.squaredNorm();
}

// Mean relative deviation of a matrix from the best affine image of the truth.
double affine_error(std::span<const float> est, const std::vector<float>& truth, std::size_t n) {
  double sx = 0, sy = 0, sxx = 0, sxy = 0, m = 0;
  for (std::size_t i = 0; i < n; ++i) {
    for (std::size_t j = i + 1; j < n; ++j) {
      const double x = truth[i * n + j], y = est[i * n + j];
      sx += x; sy += y; sxx += x * x; sxy += x * y; m += 1;
    }
  }
  const double b = (sxy - sx * sy / m) / (sxx - sx * sx / m);
  const double a = (sy - b * sx) / m;
  double e = 0;
  for (std::size_t i = 0; i < n; ++i) {
    for (std::size_t j = i + 1; j < n; ++j) e += std::fabs(est[i * n + j] - (a + b * truth[i * n + j])) / (a + b * truth[i * n + j]);
  }
  return e / m;
}

TEST(ZeroLagDistance, ProcrustesIsZeroForARotatedReflectedScaledCopyAndMatchesTheDefinition) {
  std::mt19937_64 rng(5);
  std::normal_distribution<float> g(0.0f, 1.0f);
  for (const std::size_t k : {std::size_t{1}, std::size_t{2}, std::size_t{3}}) {
    for (int trial = 0; trial < 20; ++trial) {
      const std::size_t m = 4 + static_cast<std::size_t>(trial);
      std::vector<float> a(m * kMaxDims, 0.0f), b(m * kMaxDims, 0.0f), c(m * kMaxDims, 0.0f);
      for (std::size_t r = 0; r < m; ++r) {
        for (std::size_t q = 0; q < k; ++q) {
          a[r * kMaxDims + q] = g(rng);
          c[r * kMaxDims + q] = g(rng);
        }
      }
      // b = 2.5 a Q + shift, Q orthogonal with a reflection.
      Eigen::MatrixXd rand = Eigen::MatrixXd::Random(static_cast<Eigen::Index>(k), static_cast<Eigen::Index>(k));
      Eigen::HouseholderQR<Eigen::MatrixXd> qr(rand);
      Eigen::MatrixXd q = qr.householderQ();
      q.col(0) *= -1.0;
      for (std::size_t r = 0; r < m; ++r) {
        for (std::size_t p = 0; p < k; ++p) {
          double v = 0.7;
          for (std::size_t s = 0; s < k; ++s) {
            v += 2.5 * a[r * kMaxDims + s] * q(static_cast<Eigen::Index>(s), static_cast<Eigen::Index>(p));
          }
          b[r * kMaxDims + p] = static_cast<float>(v);
        }
      }
      EXPECT_NEAR(ZeroLagDistance::procrustes(a.data(), b.data(), m, k), 0.0, 2e-3) << k << " " << m;
      // Against the definition (Eigen's SVD) on an unrelated map.
      std::vector<double> truth(m * k);
      std::vector<float> est(m * k);
      for (std::size_t r = 0; r < m; ++r) {
        for (std::size_t p = 0; p < k; ++p) {
          truth[r * k + p] = a[r * kMaxDims + p];
          est[r * k + p] = c[r * kMaxDims + p];
        }
      }
      EXPECT_NEAR(ZeroLagDistance::procrustes(a.data(), c.data(), m, k), test::procrustes(truth, est, m, k), 1e-4)
          << k << " " << m;
    }
  }
  std::vector<float> point(4 * kMaxDims, 1.0f);
  std::vector<float> other(4 * kMaxDims, 0.0f);
  other[0] = 1.0f;
  EXPECT_EQ(ZeroLagDistance::procrustes(point.data(), other.data(), 4, 2), 1.0f);  // collapsed
  EXPECT_EQ(ZeroLagDistance::procrustes(other.data(), point.data(), 4, 2), 1.0f);
}

TEST(ZeroLagDistance, NoisyDistancesWithAFaithfulCueTakeItAndComeCloserToTheLayout) {
  const std::size_t n = 12;
  const std::vector<float> d = test::distances_of(ring(n), n, 2);
  const std::vector<float> s0 = exact_cue(d, n);
  for (std::uint64_t seed = 1; seed <= 5; ++seed) {
    const std::vector<float> f = noisy(d, n, 0.15, seed);
    Owned o(n, 2);
    ASSERT_TRUE(o.ok);
    const std::span<const float> out = o.z.select(f, s0, kAll, false);
    EXPECT_GE(o.z.weight(), 0.75f) << seed;
    EXPECT_NE(out.data(), f.data());
    EXPECT_LT(o.z.strain_chosen(), o.z.strain_distances());
    EXPECT_LE(o.z.consistency(), 1.0f);
    EXPECT_LT(affine_error(out, d, n), 0.5 * affine_error(f, d, n)) << seed;
    for (std::size_t i = 0; i < n; ++i) {
      EXPECT_EQ(out[i * n + i], 0.0f);
      for (std::size_t j = i + 1; j < n; ++j) {
        EXPECT_EQ(out[i * n + j], out[j * n + i]);
        EXPECT_GT(out[i * n + j], 0.0f);
      }
    }
  }
}

TEST(ZeroLagDistance, TheChosenWeightHasTheLeastStrainOfTheCandidates) {
  // The strain of every candidate blend by a dense eigensolver: the chosen one is the
  // least (within the float rounding of subspace iteration), and the strains reported
  // for w = 0 and w = 1 are those of the input and of the calibrated cue.
  const std::size_t n = 10;
  std::mt19937_64 rng(9);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  int blended = 0;
  for (int trial = 0; trial < 6; ++trial) {
    std::vector<double> xy(2 * n);
    for (double& v : xy) v = u(rng);
    const std::vector<float> d = test::distances_of(xy, n, 2);
    const std::vector<float> f = noisy(d, n, 0.2, 100 + static_cast<std::uint64_t>(trial));
    const std::vector<float> s0 = exact_cue(noisy(d, n, 0.05, 200 + static_cast<std::uint64_t>(trial)), n);
    Owned o(n, 2);
    ASSERT_TRUE(o.ok);
    const std::span<const float> out = o.z.select(f, s0, kAll, false);
    EXPECT_NEAR(o.z.strain_distances(), dense_strain(f, n, 2), 2e-3);
    std::vector<float> chosen(out.begin(), out.end());
    EXPECT_NEAR(o.z.strain_chosen(), dense_strain(chosen, n, 2), 2e-3);
    // No candidate is clearly better than the chosen one. The candidates are the
    // weighted means of f and the chosen blend's calibrated cue, recovered from two
    // points of the line through f and out (when w > 0).
    const float w = o.z.weight();
    blended += w > 0.0f ? 1 : 0;
    if (w > 0.0f) {
      std::vector<float> cue(n * n, 0.0f);
      for (std::size_t k = 0; k < n * n; ++k) cue[k] = (out[k] - (1.0f - w) * f[k]) / w;
      for (std::size_t s = 0; s <= ZeroLagDistance::kWeightSteps; ++s) {
        const float v = static_cast<float>(s) / ZeroLagDistance::kWeightSteps;
        std::vector<float> cand(n * n);
        for (std::size_t k = 0; k < n * n; ++k) cand[k] = (1.0f - v) * f[k] + v * cue[k];
        EXPECT_GE(dense_strain(cand, n, 2), o.z.strain_chosen() - 2e-3) << trial << " w " << v;
      }
      EXPECT_NEAR(o.z.strain_cue(), dense_strain(cue, n, 2), 2e-3);
    }
  }
  EXPECT_GE(blended, 3);  // the checks above ran
}

TEST(ZeroLagDistance, StrainsMatchADenseSolverInTwoAndThreeDimensionsWhenBIsIndefinite) {
  // Noisy distances make B indefinite, often with a negative eigenvalue larger in
  // magnitude than the k-th positive one; the guard columns must still find the k
  // largest. A cold start and then warm rounds on matrices that drift, as the
  // estimator's do. Exact at 5 % noise (a strain share of 0.02, the scenarios' maps run
  // at 0.01-0.3), close at 15 %, and an overestimate at 30 % (shares of 0.3-0.4), where
  // a few iterations from the last round do not converge.
  std::mt19937_64 rng(17);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  int indefinite = 0;
  int close_at_15 = 0, cases_at_15 = 0;
  for (const std::size_t dims : {std::size_t{2}, std::size_t{3}}) {
    for (const double noise : {0.05, 0.15, 0.3}) {
      for (int trial = 0; trial < 20; ++trial) {
        const std::size_t n = 8 + static_cast<std::size_t>(trial % 5) * 6;
        std::vector<double> xyz(dims * n);
        for (double& v : xyz) v = u(rng);
        const std::vector<float> d = test::distances_of(xyz, n, dims);
        Owned o(n, dims);
        ASSERT_TRUE(o.ok);
        for (int round = 0; round < 4; ++round) {
          const std::vector<float> f =
              noisy(d, n, noise, 1000 * static_cast<std::uint64_t>(trial) + static_cast<std::uint64_t>(round));
          (void)o.z.select(f, exact_cue(d, n), kAll, false);
          // Ritz values never exceed the eigenvalues they estimate (interlacing), so the
          // strain is never below the dense one; how far above depends on the spectrum.
          const double error = o.z.strain_distances() - dense_strain(f, n, dims);
          EXPECT_GE(error, -1e-4) << "dims " << dims << " noise " << noise << " trial " << trial;
          if (noise < 0.1) {
            EXPECT_LE(error, 2e-3) << "dims " << dims << " trial " << trial << " round " << round;
          } else if (noise < 0.2) {
            EXPECT_LE(error, 2e-2) << "dims " << dims << " trial " << trial << " round " << round;
            close_at_15 += error <= 2e-3 ? 1 : 0;
            cases_at_15 += 1;
          } else {
            EXPECT_LE(error, 0.1) << "dims " << dims << " trial " << trial << " round " << round;
          }
          // Count the cases the unshifted iteration got wrong (a negative eigenvalue
          // larger in magnitude than the k-th positive), to show they occur here.
          const Eigen::VectorXd ev = dense_spectrum(f, n);
          indefinite += -ev(0) > ev(static_cast<Eigen::Index>(n - dims)) ? 1 : 0;
        }
      }
    }
  }
  EXPECT_GT(indefinite, 20);
  EXPECT_GE(close_at_15, cases_at_15 * 9 / 10);  // 156 of 160 when written
}

TEST(ZeroLagDistance, ADifferentSetOfSensorsInTheMapStartsCold) {
  // Excluding sensor 0 and then sensor 11 keeps m = 11 but changes which sensor each
  // basis row belongs to: the strains must stay those of a dense solver.
  const std::size_t n = 12;
  const std::vector<float> d = test::distances_of(random_layout(n, 2, 23), n, 2);
  const std::vector<float> f = noisy(d, n, 0.1, 5);
  Owned o(n, 2);
  ASSERT_TRUE(o.ok);
  for (int round = 0; round < 6; ++round) {
    const std::size_t out = round % 2 == 0 ? 0 : 11;
    const std::uint64_t mask = ((std::uint64_t{1} << n) - 1U) & ~(std::uint64_t{1} << out);
    (void)o.z.select(f, exact_cue(d, n), mask, false);
    // A cold start is deterministic: the object must report exactly what a new one does.
    Owned fresh(n, 2);
    ASSERT_TRUE(fresh.ok);
    (void)fresh.z.select(f, exact_cue(d, n), mask, false);
    EXPECT_EQ(o.z.strain_distances(), fresh.z.strain_distances()) << round;
    EXPECT_EQ(o.z.strain_cue(), fresh.z.strain_cue()) << round;
    std::vector<float> kept;
    for (std::size_t i = 0; i < n; ++i) {
      if (i == out) continue;
      for (std::size_t j = 0; j < n; ++j) {
        if (j != out) kept.push_back(f[i * n + j]);
      }
    }
    EXPECT_NEAR(o.z.strain_distances(), dense_strain(kept, n - 1, 2), 2e-3) << round;
  }
}

TEST(ZeroLagDistance, ACueOfAnotherBodyIsRefusedByTheConsistencyTest) {
  // The cue describes a line while the distances describe a ring: a line's strain is
  // lower, but its map is not the ring's, so the weight stays 0.
  const std::size_t n = 12;
  const std::vector<float> d = test::distances_of(ring(n), n, 2);
  std::vector<double> line(2 * n, 0.0);
  for (std::size_t i = 0; i < n; ++i) line[2 * i] = static_cast<double>(i);
  const std::vector<float> s0 = exact_cue(test::distances_of(line, n, 2), n);
  int refused = 0;
  for (std::uint64_t seed = 1; seed <= 5; ++seed) {
    const std::vector<float> f = noisy(d, n, 0.1, seed);
    Owned o(n, 2);
    ASSERT_TRUE(o.ok);
    const std::span<const float> out = o.z.select(f, s0, kAll, false);
    EXPECT_EQ(out.data(), f.data()) << seed;
    EXPECT_EQ(o.z.weight(), 0.0f);
    refused += o.z.consistency() > 1.0f ? 1 : 0;  // a blend had less strain, and was refused
  }
  EXPECT_GE(refused, 3);  // the others: no blend had less strain (w = 0 before step 3)
}

TEST(ZeroLagDistance, ExactDistancesAndTheCasesWithoutEvidencePassThroughUntouched) {
  const std::size_t n = 8;
  const std::vector<float> d = test::distances_of(ring(n), n, 2);
  const std::vector<float> s0 = exact_cue(d, n);
  const std::vector<float> f = noisy(d, n, 0.15, 3);
  const auto passes = [&](std::span<const float> dist, std::span<const float> cue, std::uint64_t mask,
                          bool larger) {
    Owned o(n, 2);
    EXPECT_TRUE(o.ok);
    const std::span<const float> out = o.z.select(dist, cue, mask, larger);
    return out.data() == dist.data() && o.z.weight() == 0.0f;
  };
  std::vector<float> exact(n * n);
  for (std::size_t k = 0; k < n * n; ++k) exact[k] = 5.0f * d[k];
  EXPECT_TRUE(passes(exact, s0, kAll, false));   // strain 0 already: nothing to gain
  EXPECT_FALSE(passes(f, s0, kAll, false));      // (the control: this one blends)
  EXPECT_TRUE(passes(f, s0, kAll, true));        // the body is larger than T spans
  std::vector<float> missing = f;
  missing[1 * n + 2] = missing[2 * n + 1] = 0.0f;  // a pair without evidence yet
  EXPECT_TRUE(passes(missing, s0, kAll, false));
  std::vector<float> nan_cue = s0;
  nan_cue[0 * n + 3] = std::numeric_limits<float>::quiet_NaN();
  EXPECT_TRUE(passes(f, nan_cue, kAll, false));
  std::vector<float> backwards(n * n);  // more alike when farther apart: beta < 0
  for (std::size_t k = 0; k < n * n; ++k) backwards[k] = 1.0f - s0[k];
  EXPECT_TRUE(passes(f, backwards, kAll, false));
  std::vector<float> flat(n * n, 0.5f);  // no variation
  EXPECT_TRUE(passes(f, flat, kAll, false));
  EXPECT_TRUE(passes(std::span<const float>(f.data(), n * n - 1), s0, kAll, false));  // short
  EXPECT_TRUE(passes(f, std::span<const float>(s0.data(), n * n - 1), kAll, false));
}

TEST(ZeroLagDistance, TooFewSensorsInTheMapPassThrough) {
  const std::size_t n = 8;
  const std::vector<float> d = test::distances_of(ring(n), n, 2);
  const std::vector<float> f = noisy(d, n, 0.15, 3);
  Owned o(n, 3);
  ASSERT_TRUE(o.ok);
  // dims 3 needs 5 sensors: 4 pass through.
  EXPECT_EQ(o.z.select(f, exact_cue(d, n), 0b1111, false).data(), f.data());
}

TEST(ZeroLagDistance, SensorsOutsideTheMapKeepTheirDistances) {
  const std::size_t n = 12;
  const std::vector<float> d = test::distances_of(ring(n), n, 2);
  std::vector<float> s0 = exact_cue(d, n);
  const std::vector<float> f = noisy(d, n, 0.15, 4);
  const std::uint64_t mask = kAll & ~(std::uint64_t{1} << 5);
  for (std::size_t j = 0; j < n; ++j) s0[5 * n + j] = s0[j * n + 5] = -1.0f;  // ignored
  Owned o(n, 2);
  ASSERT_TRUE(o.ok);
  const std::span<const float> out = o.z.select(f, s0, mask, false);
  ASSERT_GT(o.z.weight(), 0.0f);
  for (std::size_t j = 0; j < n; ++j) {
    EXPECT_EQ(out[5 * n + j], f[5 * n + j]);
    EXPECT_EQ(out[j * n + 5], f[j * n + 5]);
  }
  std::size_t changed = 0;
  for (std::size_t k = 0; k < n * n; ++k) changed += out[k] != f[k] ? 1U : 0U;
  EXPECT_EQ(changed, (n - 1) * (n - 2));  // every pair of the other 11
}

TEST(ZeroLagDistance, WarmRoundsTrackDriftingDistancesAsColdOnesDo) {
  // A random layout (distinct eigenvalues) whose noisy distances change every round: a
  // warm object (3 iterations a round) reports the strains a cold one (30) does.
  const std::size_t n = 16;
  const std::vector<float> d = test::distances_of(random_layout(n, 2, 29), n, 2);
  Owned warm(n, 2);
  ASSERT_TRUE(warm.ok);
  for (std::uint64_t round = 0; round < 20; ++round) {
    const std::vector<float> f = noisy(d, n, 0.1, 300 + round);
    const std::vector<float> s0 = exact_cue(noisy(d, n, 0.03, 400 + round), n);
    Owned cold(n, 2);
    ASSERT_TRUE(cold.ok);
    (void)cold.z.select(f, s0, kAll, false);
    (void)warm.z.select(f, s0, kAll, false);
    EXPECT_NEAR(warm.z.strain_distances(), cold.z.strain_distances(), 2e-3) << round;
    EXPECT_NEAR(warm.z.strain_cue(), cold.z.strain_cue(), 2e-3) << round;
  }
}

TEST(ZeroLagDistance, WarmRoundsAgreeWithTheColdOneAndSixtyFourSensorsWork) {
  for (const std::size_t n : {std::size_t{12}, std::size_t{64}}) {
    const std::vector<float> d = test::distances_of(ring(n), n, 2);
    const std::vector<float> s0 = exact_cue(d, n);
    const std::vector<float> f = noisy(d, n, 0.15, 6);
    Owned cold(n, 2);
    Owned warm(n, 2);
    ASSERT_TRUE(cold.ok && warm.ok);
    (void)cold.z.select(f, s0, kAll, false);
    (void)warm.z.select(f, s0, kAll, false);
    const std::span<const float> again = warm.z.select(f, s0, kAll, false);  // warm start
    EXPECT_EQ(warm.z.weight(), cold.z.weight()) << n;
    EXPECT_NEAR(warm.z.strain_chosen(), cold.z.strain_chosen(), 1e-4) << n;
    EXPECT_GT(warm.z.weight(), 0.5f) << n;
    EXPECT_EQ(again.size(), n * n);
  }
}

TEST(ZeroLagDistance, InitRejectsBadSizesAndTakesExactlyItsBytes) {
  for (const std::size_t n : {std::size_t{2}, std::size_t{12}, std::size_t{64}}) {
    for (const std::size_t dims : {std::size_t{2}, std::size_t{3}}) {
      Owned o(n, dims);
      EXPECT_TRUE(o.ok) << n << " " << dims;
    }
  }
  std::vector<std::byte> mem = test::storage_for(ZeroLagDistance::required_bytes(64) + 64);
  Arena arena(test::aligned_arena(mem, ZeroLagDistance::required_bytes(64)));
  ZeroLagDistance z;
  EXPECT_FALSE(z.init(1, 2, arena));
  EXPECT_FALSE(z.init(kMaxSensors + 1, 2, arena));
  EXPECT_FALSE(z.init(12, 0, arena));
  EXPECT_FALSE(z.init(12, kMaxDims + 1, arena));
  std::vector<std::byte> small = test::storage_for(ZeroLagDistance::required_bytes(12));
  Arena tight(test::aligned_arena(small, ZeroLagDistance::required_bytes(12) - 4));
  EXPECT_FALSE(z.init(12, 2, tight));
}

TEST(ZeroLagDistance, TheEstimatorNeedsTheSmoothedCurvesHoldsItOnlyWhenAskedAndPaysExactlyItsBytes) {
  test::expect_optional_module(
      &EstimatorConfig::zero_lag_distances,
      [](std::size_t n) {
        return arena_bytes<std::byte>(sizeof(ZeroLagDistance)) + ZeroLagDistance::required_bytes(n);
      },
      [](const BodySchemaEstimator& est) { return est.zero_lag_distance() != nullptr; });
  EstimatorConfig paper;
  apply_method(paper, Method::paper);
  EXPECT_FALSE(paper.zero_lag_distances);
  paper.zero_lag_distances = true;
  EXPECT_EQ(validate(paper), Status::zero_lag_needs_smoothed_curve);
  std::vector<std::byte> mem = test::storage_for(BodySchemaEstimator::required_bytes(paper));
  BodySchemaEstimator est;
  EXPECT_EQ(est.init(paper, test::aligned_arena(mem, BodySchemaEstimator::required_bytes(paper))),
            Status::zero_lag_needs_smoothed_curve);
  EXPECT_NE(std::string(to_string(Status::zero_lag_needs_smoothed_curve)).find("smoothed_curve"),
            std::string::npos);
}

TEST(ZeroLagDistance, TheEstimatorChoosesAsAnOwnedOneFedTheRoundsMatrices) {
  // Outward-facing sensors on a ring under a light whose bearing wanders (below). The
  // estimator's own ZeroLagDistance must choose, every round, exactly what an owned one
  // fed the same matrices (the blended F-hat of the round's phase K - 1 and the curves'
  // zero-lag values) chooses; and the blend must engage on some rounds.
  EstimatorConfig c = test::small_blend_config();
  c.zero_lag_distances = true;
  const std::size_t n = c.sensor_count;
  std::vector<std::byte> mem = test::storage_for(BodySchemaEstimator::required_bytes(c));
  BodySchemaEstimator est;
  ASSERT_EQ(est.init(c, test::aligned_arena(mem, BodySchemaEstimator::required_bytes(c))), Status::ok);
  std::vector<std::byte> blend_mem = test::storage_for(SimilarityDistance::required_bytes(n));
  Arena blend_arena(test::aligned_arena(blend_mem, SimilarityDistance::required_bytes(n)));
  SimilarityDistance blend;
  ASSERT_TRUE(blend.init(n, blend_arena));
  Owned mine(n, c.dims);
  ASSERT_TRUE(mine.ok);
  std::vector<std::uint16_t> frame(n);
  std::vector<float> zero_lag(n * n, 1.0f);
  std::size_t rounds = 0, engaged = 0;
  std::mt19937_64 rng(31);
  std::normal_distribution<double> g(0.0, 1.0);
  double phi = 0.0, omega = 0.05;
  for (std::size_t t = 0; t < 5000; ++t) {
    // Outward-facing sensors on a ring under a light whose bearing wanders (I-a's
    // turning robot): each reads max(0, cos(bearing - facing)), plus noise.
    omega += 0.02 * (0.05 - omega) + 0.01 * g(rng);
    phi += omega;
    for (std::size_t k = 0; k < n; ++k) {
      const double facing = 2.0 * 3.14159265358979 * static_cast<double>(k) / static_cast<double>(n);
      frame[k] = test::to_code(300 + 3000 * std::max(0.0, std::cos(phi - facing)) + 20 * g(rng));
    }
    est.push(frame);
    if (est.counters().samples % c.every != 0 || !est.ready()) continue;  // phase K - 1
    for (std::size_t i = 0; i < n; ++i) {
      for (std::size_t j = i + 1; j < n; ++j) zero_lag[i * n + j] = est.smoothed()->zero_lag(i, j);
    }
    const std::span<const float> d = blend.blend(est.distances(), est.similarities(), est.mds().included_mask());
    (void)mine.z.select(d, zero_lag, est.mds().included_mask(), false);
    ++rounds;
    EXPECT_EQ(mine.z.weight(), est.zero_lag_distance()->weight()) << t;
    EXPECT_EQ(mine.z.strain_chosen(), est.zero_lag_distance()->strain_chosen()) << t;
    engaged += est.zero_lag_distance()->weight() > 0.0f ? 1U : 0U;
  }
  EXPECT_GT(rounds, 400U);
  EXPECT_GT(engaged, 20U) << engaged << " of " << rounds;  // 57 of 493 when written
}

}  // namespace
}  // namespace bodyschema::dsp
