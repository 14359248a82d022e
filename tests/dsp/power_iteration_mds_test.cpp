// MDS: exact distances of known layouts are recovered, and the power iteration agrees
// with a dense eigensolver.
#include "dsp/power_iteration_mds.hpp"

#include <Eigen/Dense>
#include <gtest/gtest.h>

#include <bit>

#include <cmath>
#include <random>
#include <vector>

#include "support/layouts.hpp"

namespace bodyschema::dsp {
namespace {

using test::distances_of;
using test::procrustes;

struct OwnedMds {
  OwnedMds(std::size_t n, std::size_t dims)
      : storage(PowerIterationMds::required_bytes(n) + kArenaAlignment) {
    auto* p = storage.data();
    const auto offset =
        (kArenaAlignment - reinterpret_cast<std::uintptr_t>(p) % kArenaAlignment) % kArenaAlignment;
    Arena arena({p + offset, PowerIterationMds::required_bytes(n)});
    ok = mds.init(n, dims, arena);
  }
  std::vector<std::byte> storage;
  PowerIterationMds mds;
  bool ok = false;
};



class MdsRecovery : public ::testing::TestWithParam<std::tuple<std::size_t, std::size_t>> {};

TEST_P(MdsRecovery, ExactDistancesOfRandomLayoutsAreRecovered) {
  const auto [n, dims] = GetParam();
  std::mt19937_64 rng(n * 10 + dims);
  std::uniform_real_distribution<double> u(-40.0, 40.0);
  for (int trial = 0; trial < 5; ++trial) {
    std::vector<double> xyz(n * dims);
    for (auto& v : xyz) v = u(rng);
    OwnedMds o(n, dims);
    ASSERT_TRUE(o.ok);
    o.mds.solve(distances_of(xyz, n, dims), 20000, 1e-7f);
    EXPECT_LT(procrustes(xyz, o.mds.positions(), n, dims), 1e-4) << "trial " << trial;
  }
}

INSTANTIATE_TEST_SUITE_P(Layouts, MdsRecovery,
                         ::testing::Values(std::tuple{12U, 2U}, std::tuple{12U, 3U},
                                           std::tuple{24U, 2U}, std::tuple{64U, 2U},
                                           std::tuple{64U, 3U}));

TEST(PowerIterationMds, RingOfTwelveSensorsIsRecovered) {
  // The Khepera layout has a doubly degenerate top eigenvalue: any basis will do.
  const std::size_t n = 12;
  std::vector<double> xy(2 * n);
  for (std::size_t i = 0; i < n; ++i) {
    xy[2 * i] = 27.5 * std::cos(2.0 * M_PI * static_cast<double>(i) / 12.0);
    xy[2 * i + 1] = 27.5 * std::sin(2.0 * M_PI * static_cast<double>(i) / 12.0);
  }
  OwnedMds o(n, 2);
  o.mds.solve(distances_of(xy, n, 2), 5000, 1e-7f);
  EXPECT_LT(procrustes(xy, o.mds.positions(), n, 2), 1e-4);
}

TEST(PowerIterationMds, AgreesWithDenseEigensolverOnRandomSymmetricMatrices) {
  std::mt19937_64 rng(99);
  std::normal_distribution<double> g(0.0, 1.0);
  for (std::size_t n : {5U, 12U, 30U}) {
    for (int trial = 0; trial < 10; ++trial) {
      // Random orthogonal basis; random spectrum with both signs, including negative
      // eigenvalues larger in magnitude than the top positive ones.
      Eigen::MatrixXd m(n, n);
      for (Eigen::Index i = 0; i < m.size(); ++i) m.data()[i] = g(rng);
      const Eigen::HouseholderQR<Eigen::MatrixXd> qr(m);
      const Eigen::MatrixXd q = qr.householderQ();
      Eigen::VectorXd lambda(n);
      for (std::size_t k = 0; k < n; ++k) {
        lambda(static_cast<Eigen::Index>(k)) = 10.0 * (static_cast<double>(n - k) / static_cast<double>(n)) - 5.0 + 0.01 * g(rng);
      }
      if (trial % 2 == 1) lambda(static_cast<Eigen::Index>(n - 1)) = -25.0;  // dominant negative
      const Eigen::MatrixXd a = q * lambda.asDiagonal() * q.transpose();
      std::vector<float> af(n * n);
      for (std::size_t i = 0; i < n; ++i)
        for (std::size_t j = 0; j < n; ++j)
          af[i * n + j] = static_cast<float>(a(static_cast<Eigen::Index>(i), static_cast<Eigen::Index>(j)));

      const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> dense(a);
      OwnedMds o(n, 3);
      o.mds.solve_symmetric(af, 50000, 1e-7f);
      for (std::size_t k = 0; k < 3; ++k) {
        const Eigen::Index col = static_cast<Eigen::Index>(n - 1 - k);  // ascending order
        EXPECT_NEAR(o.mds.eigenvalues()[k], dense.eigenvalues()(col), 1e-3)
            << "n=" << n << " trial=" << trial << " k=" << k;
        double c = 0.0;
        for (std::size_t i = 0; i < n; ++i) {
          c += o.mds.eigenvector(k)[i] * dense.eigenvectors()(static_cast<Eigen::Index>(i), col);
        }
        EXPECT_GT(std::fabs(c), 0.999) << "n=" << n << " trial=" << trial << " k=" << k;
      }
    }
  }
}

TEST(PowerIterationMds, WarmStartKeepsOrientationAcrossUpdates) {
  const std::size_t n = 12;
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> u(-30.0, 30.0);
  std::vector<double> xy(2 * n);
  for (auto& v : xy) v = u(rng);
  OwnedMds o(n, 2);
  o.mds.solve(distances_of(xy, n, 2), 5000, 1e-7f);
  std::vector<float> first(o.mds.positions().begin(), o.mds.positions().end());
  for (int step = 0; step < 50; ++step) {
    for (auto& v : xy) v += 0.01 * u(rng) / 30.0;  // slow drift of the layout
    o.mds.update(distances_of(xy, n, 2), 4);
  }
  double moved = 0.0;
  for (std::size_t k = 0; k < first.size(); ++k) {
    moved = std::max(moved, static_cast<double>(std::fabs(first[k] - o.mds.positions()[k])));
  }
  EXPECT_LT(moved, 2.0) << "the map flipped or rotated between updates";
}

TEST(PowerIterationMds, UpdateInStepsEqualsUpdateAtOnce) {
  // The estimator spreads an update over samples; the numbers must not change (n = 17
  // and 24 take the column product on x86-64 hosts).
  for (const std::size_t n : {12U, 17U, 24U}) {
  std::mt19937_64 rng(9);
  std::uniform_real_distribution<double> u(-30.0, 30.0);
  std::vector<double> xyz(3 * n);
  for (auto& v : xyz) v = u(rng);
  OwnedMds at_once(n, 3), in_steps(n, 3);
  for (int round = 0; round < 5; ++round) {
    for (auto& v : xyz) v += 0.05 * u(rng) / 30.0;
    const std::vector<float> d = distances_of(xyz, n, 3);
    at_once.mds.update(d, 4);
    in_steps.mds.begin_update(d);
    const std::vector<float> before(in_steps.mds.positions().begin(), in_steps.mds.positions().end());
    for (std::size_t k = 0; k < 3; ++k) in_steps.mds.update_vector(k, 4);
    for (std::size_t k = 0; k < before.size(); ++k) {
      ASSERT_EQ(in_steps.mds.positions()[k], before[k]) << "positions change only at finish";
    }
    in_steps.mds.finish_update();
    for (std::size_t k = 0; k < 3 * n; ++k) {
      ASSERT_EQ(std::bit_cast<std::uint32_t>(in_steps.mds.positions()[k]),
                std::bit_cast<std::uint32_t>(at_once.mds.positions()[k])) << "n " << n << " " << k;
    }
  }
  }
}

TEST(PowerIterationMds, ColumnProductGivesTheRowProductsFloats) {
  // Where B is also kept by columns (x86-64, 16 sensors or more) the product runs 8 rows
  // a vector; it must give the row-wise product's floats, so that the host's map stays
  // bit-identical to the Cortex-M4's. Several rounds, warm-started, some sensors excluded.
  for (const std::size_t n : {16U, 17U, 23U, 24U, 40U, 64U}) {
    std::mt19937_64 rng(n);
    std::uniform_real_distribution<double> u(-30.0, 30.0);
    std::vector<double> xyz(3 * n);
    for (auto& v : xyz) v = u(rng);
    OwnedMds columns(n, 3), rows(n, 3);
    rows.mds.set_column_product(false);
    for (int round = 0; round < 6; ++round) {
      for (auto& v : xyz) v += 0.1 * u(rng) / 30.0;
      std::vector<float> d = distances_of(xyz, n, 3);
      d[1] += 3.0f;  // not quite Euclidean
      d[n] += 3.0f;
      if (round >= 3) {
        const std::uint64_t mask = ~(std::uint64_t{1} << 5);
        columns.mds.set_included(mask);
        rows.mds.set_included(mask);
      }
      columns.mds.update(d, 4);
      rows.mds.update(d, 4);
      for (std::size_t k = 0; k < 3 * n; ++k) {
        ASSERT_EQ(std::bit_cast<std::uint32_t>(columns.mds.positions()[k]),
                  std::bit_cast<std::uint32_t>(rows.mds.positions()[k]))
            << "n " << n << " round " << round << " " << k;
      }
    }
  }
}

TEST(PowerIterationMds, ExcludedSensorsDoNotMoveTheOthers) {
  // 10 sensors of a known layout plus 2 with garbage distances (a dead and a noisy
  // sensor): excluding the two gives the 10 the map MDS gives them alone.
  for (const std::size_t n : {12U, 17U, 24U}) {
  const std::size_t good = n - 2;
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> u(-30.0, 30.0);
  std::vector<double> xy(2 * n);
  for (auto& v : xy) v = u(rng);
  std::vector<float> d = distances_of(xy, n, 2);
  for (std::size_t j = 0; j < n; ++j) {
    for (std::size_t bad : {std::size_t{3}, std::size_t{7}}) {
      if (j == bad) continue;
      d[bad * n + j] = d[j * n + bad] = bad == 3 ? 0.0f : static_cast<float>(90.0 + u(rng));
    }
  }
  OwnedMds o(n, 2);
  o.mds.set_included(~std::uint64_t{0} & ~(std::uint64_t{1} << 3) & ~(std::uint64_t{1} << 7));
  o.mds.solve(d, 5000, 1e-7f);
  std::vector<double> truth_kept;
  std::vector<float> kept;
  for (std::size_t i = 0; i < n; ++i) {
    if (i == 3 || i == 7) {
      EXPECT_EQ(o.mds.positions()[2 * i], 0.0f);
      EXPECT_EQ(o.mds.positions()[2 * i + 1], 0.0f);
      continue;
    }
    truth_kept.insert(truth_kept.end(), {xy[2 * i], xy[2 * i + 1]});
    kept.insert(kept.end(), {o.mds.positions()[2 * i], o.mds.positions()[2 * i + 1]});
  }
  EXPECT_LT(procrustes(truth_kept, kept, good, 2), 1e-4) << "n " << n;
  // Without the exclusion the same distances distort the good sensors' map.
  OwnedMds all(n, 2);
  all.mds.solve(d, 5000, 1e-7f);
  std::vector<float> all_kept;
  for (std::size_t i = 0; i < n; ++i)
    if (i != 3 && i != 7) all_kept.insert(all_kept.end(), {all.mds.positions()[2 * i], all.mds.positions()[2 * i + 1]});
  EXPECT_GT(procrustes(truth_kept, all_kept, good, 2), 0.05) << "n " << n;
  }
}

}  // namespace
}  // namespace bodyschema::dsp
