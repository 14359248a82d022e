// StressRefinement: stress majorization from a given map. It recovers exact layouts,
// never increases the stress, ignores excluded sensors entirely, keeps the start's
// orientation; and the estimator publishes it only when asked to.
#include "dsp/stress_refinement.hpp"

#include <Eigen/Dense>
#include <gtest/gtest.h>

#include <bit>
#include <cmath>
#include <random>
#include <vector>

#include "dsp/body_schema_estimator.hpp"
#include "support/arena.hpp"
#include "support/signals.hpp"

#include "support/layouts.hpp"

namespace bodyschema::dsp {
namespace {

using test::distances_of;
using test::procrustes;

struct OwnedRefinement {
  OwnedRefinement(std::size_t n, std::size_t dims)
      : storage(StressRefinement::required_bytes(n) + kArenaAlignment) {
    Arena arena(test::aligned_arena(storage, StressRefinement::required_bytes(n)));
    ok = refinement.init(n, dims, arena) && !arena.failed() &&
         arena.used() == StressRefinement::required_bytes(n);  // exact, for 2D and 3D
  }
  std::vector<std::byte> storage;
  StressRefinement refinement;
  bool ok = false;
};

std::vector<double> random_layout(std::size_t n, std::size_t dims, std::mt19937& rng) {
  std::uniform_real_distribution<double> u(-30.0, 30.0);
  std::vector<double> x(n * dims);
  for (double& v : x) v = u(rng);
  return x;
}



std::vector<float> perturbed(const std::vector<double>& x, double sd, std::mt19937& rng) {
  std::normal_distribution<double> g(0.0, sd);
  std::vector<float> out(x.size());
  for (std::size_t k = 0; k < x.size(); ++k) out[k] = static_cast<float>(x[k] + g(rng));
  return out;
}

TEST(StressRefinement, RecoversExactLayoutsFromAPerturbedStart) {
  std::mt19937 rng(7);
  for (const std::size_t dims : {2U, 3U}) {
    for (const std::size_t n : {5U, 12U, 24U, 64U}) {
      const auto truth = random_layout(n, dims, rng);
      const auto d = distances_of(truth, n, dims);
      const auto start = perturbed(truth, 3.0, rng);  // ~17 % of the radius
      OwnedRefinement o(n, dims);
      ASSERT_TRUE(o.ok);
      o.refinement.begin(d, ~std::uint64_t{0});
      o.refinement.refine(start, 300);
      EXPECT_GT(procrustes(truth, start, n, dims), 0.05) << "the start is not already the answer";
      EXPECT_LT(procrustes(truth, o.refinement.positions(), n, dims), 1e-4)
          << "n " << n << " dims " << dims;
      // In the distances' own units, not only the right shape.
      const std::vector<double> refined(o.refinement.positions().begin(), o.refinement.positions().end());
      const auto fitted = distances_of(refined, n, dims);
      double worst = 0.0;
      for (std::size_t k = 0; k < n * n; ++k) {
        if (d[k] > 0.0f) worst = std::max(worst, std::fabs(static_cast<double>(fitted[k] / d[k]) - 1.0));
      }
      EXPECT_LT(worst, 1e-3) << "n " << n << " dims " << dims;
    }
  }
}

TEST(StressRefinement, NeverIncreasesTheStress) {
  // Non-Euclidean distances (each true distance times a random factor) from a random
  // start: every step must give a stress no larger than the one before.
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> factor(0.6, 1.4);
  for (int trial = 0; trial < 40; ++trial) {
    const std::size_t n = 4 + static_cast<std::size_t>(trial) % 30;
    const std::size_t dims = trial % 2 == 0 ? 2 : 3;
    const auto truth = random_layout(n, dims, rng);
    auto d = distances_of(truth, n, dims);
    for (std::size_t i = 0; i < n; ++i) {
      for (std::size_t j = i + 1; j < n; ++j) {
        d[i * n + j] = static_cast<float>(d[i * n + j] * factor(rng));
        d[j * n + i] = d[i * n + j];
      }
    }
    const auto start = perturbed(std::vector<double>(n * dims, 0.0), 20.0, rng);
    OwnedRefinement o(n, dims);
    ASSERT_TRUE(o.ok);
    o.refinement.begin(d, ~std::uint64_t{0});
    std::vector<float> x = start;
    float before = StressRefinement::stress(d, x, n, dims, ~std::uint64_t{0});
    const float first = before;
    for (int step = 0; step < 30; ++step) {
      o.refinement.refine(x, 1);
      x.assign(o.refinement.positions().begin(), o.refinement.positions().end());
      const float after = StressRefinement::stress(d, x, n, dims, ~std::uint64_t{0});
      ASSERT_LE(after, before * (1.0f + 1e-5f)) << "trial " << trial << " step " << step;
      before = after;
    }
    EXPECT_LT(before, 0.5f * first) << "trial " << trial << ": the steps made progress";
  }
}

TEST(StressRefinement, ExcludedSensorsAreZeroAndChangeNothing) {
  // Sensors 3 and 7 left out, with garbage distances and start positions: the others'
  // result must be bit for bit that of the same problem without them.
  std::mt19937 rng(3);
  const std::size_t n = 10;
  const std::size_t dims = 2;
  const auto truth = random_layout(n, dims, rng);
  auto d = distances_of(truth, n, dims);
  auto start = perturbed(truth, 4.0, rng);
  for (const std::size_t bad : {3U, 7U}) {
    for (std::size_t j = 0; j < n; ++j) {
      if (j == bad) continue;
      d[bad * n + j] = 1e6f;
      d[j * n + bad] = 1e6f;
    }
    start[bad * dims] = 5e5f;
    start[bad * dims + 1] = -5e5f;
  }
  const std::uint64_t mask = ((std::uint64_t{1} << n) - 1U) & ~((std::uint64_t{1} << 3U) | (std::uint64_t{1} << 7U));
  OwnedRefinement all(n, dims);
  ASSERT_TRUE(all.ok);
  all.refinement.begin(d, mask);
  all.refinement.refine(start, 25);

  std::vector<std::size_t> kept;
  for (std::size_t i = 0; i < n; ++i) {
    if (i != 3 && i != 7) kept.push_back(i);
  }
  const std::size_t m = kept.size();
  std::vector<float> sub_d(m * m), sub_start(m * dims);
  for (std::size_t a = 0; a < m; ++a) {
    for (std::size_t b = 0; b < m; ++b) sub_d[a * m + b] = d[kept[a] * n + kept[b]];
    for (std::size_t k = 0; k < dims; ++k) sub_start[a * dims + k] = start[kept[a] * dims + k];
  }
  OwnedRefinement sub(m, dims);
  ASSERT_TRUE(sub.ok);
  sub.refinement.begin(sub_d, ~std::uint64_t{0});
  sub.refinement.refine(sub_start, 25);

  const auto x = all.refinement.positions();
  for (const std::size_t bad : {3U, 7U}) {
    EXPECT_EQ(x[bad * dims], 0.0f);
    EXPECT_EQ(x[bad * dims + 1], 0.0f);
  }
  for (std::size_t a = 0; a < m; ++a) {
    for (std::size_t k = 0; k < dims; ++k) {
      EXPECT_EQ(std::bit_cast<std::uint32_t>(x[kept[a] * dims + k]),
                std::bit_cast<std::uint32_t>(sub.refinement.positions()[a * dims + k]))
          << "sensor " << kept[a];
    }
  }
}

TEST(StressRefinement, StepsInPartsGiveTheSameBitsAndPublishOnlyAtTheEnd) {
  std::mt19937 rng(17);
  const std::size_t n = 11;
  const std::size_t dims = 3;
  const auto truth = random_layout(n, dims, rng);
  auto d = distances_of(truth, n, dims);
  for (float& v : d) v *= 1.0f + 0.1f * std::sin(v);  // not Euclidean
  const auto start = perturbed(truth, 5.0, rng);
  const std::uint64_t mask = ((std::uint64_t{1} << n) - 1U) & ~(std::uint64_t{1} << 4U);
  OwnedRefinement whole(n, dims), parts(n, dims);
  ASSERT_TRUE(whole.ok && parts.ok);
  whole.refinement.begin(d, mask);
  whole.refinement.refine(start, 10);
  parts.refinement.begin(d, mask);
  parts.refinement.refine(start, 0);  // publishes the start itself
  const std::vector<float> before(parts.refinement.positions().begin(), parts.refinement.positions().end());
  parts.refinement.start(start, 10);
  for (const std::size_t count : {3U, 3U, 2U}) {
    parts.refinement.step(count);
    ASSERT_GT(parts.refinement.remaining(), 0U);
    for (std::size_t k = 0; k < before.size(); ++k) {
      ASSERT_EQ(parts.refinement.positions()[k], before[k]) << "published before the last step";
    }
  }
  parts.refinement.step(5);  // more than the 2 left
  EXPECT_EQ(parts.refinement.remaining(), 0U);
  for (std::size_t k = 0; k < n * dims; ++k) {
    EXPECT_EQ(std::bit_cast<std::uint32_t>(parts.refinement.positions()[k]),
              std::bit_cast<std::uint32_t>(whole.refinement.positions()[k]));
  }
}

TEST(StressRefinement, ZeroStepsGiveTheStartAndTheOrientationIsKept) {
  std::mt19937 rng(5);
  const std::size_t n = 12;
  const std::size_t dims = 2;
  const auto truth = random_layout(n, dims, rng);
  const auto d = distances_of(truth, n, dims);
  std::vector<double> centred = truth;
  for (std::size_t k = 0; k < dims; ++k) {
    double mean = 0.0;
    for (std::size_t i = 0; i < n; ++i) mean += centred[i * dims + k];
    mean /= static_cast<double>(n);
    for (std::size_t i = 0; i < n; ++i) centred[i * dims + k] -= mean;
  }
  const auto start = perturbed(centred, 1.5, rng);
  OwnedRefinement o(n, dims);
  ASSERT_TRUE(o.ok);
  o.refinement.begin(d, ~std::uint64_t{0});
  o.refinement.refine(start, 0);
  for (std::size_t k = 0; k < start.size(); ++k) EXPECT_EQ(o.refinement.positions()[k], start[k]);
  // From a start near the truth the refined map stays near the truth itself, not a
  // rotated or mirrored copy of it: the output does not flip between updates.
  o.refinement.refine(start, 50);
  double worst = 0.0;
  for (std::size_t k = 0; k < start.size(); ++k) {
    worst = std::max(worst, std::fabs(static_cast<double>(o.refinement.positions()[k]) - centred[k]));
  }
  EXPECT_LT(worst, 1.0) << "within the start's perturbation of the truth, unrotated";
}

TEST(StressRefinement, TheEstimatorPublishesItOnlyWhenAsked) {
  // Same stream into two estimators, one with stress_iterations = 0: the other's
  // positions are its refinement of the same classical map, and it costs exactly the
  // module's bytes.
  EstimatorConfig plain;
  plain.sensor_count = 8;
  plain.window = 40;
  plain.max_lag = 20;
  EstimatorConfig refined = plain;
  refined.stress_iterations = kStressSteps;
  EXPECT_EQ(BodySchemaEstimator::required_bytes(refined) - BodySchemaEstimator::required_bytes(plain),
            arena_bytes<std::byte>(sizeof(StressRefinement)) + StressRefinement::required_bytes(8));
  std::vector<std::byte> mem_a = test::storage_for(BodySchemaEstimator::required_bytes(plain));
  std::vector<std::byte> mem_b = test::storage_for(BodySchemaEstimator::required_bytes(refined));
  BodySchemaEstimator a;
  BodySchemaEstimator b;
  ASSERT_EQ(a.init(plain, test::aligned_arena(mem_a, BodySchemaEstimator::required_bytes(plain))), Status::ok);
  ASSERT_EQ(b.init(refined, test::aligned_arena(mem_b, BodySchemaEstimator::required_bytes(refined))), Status::ok);
  const std::size_t n = plain.sensor_count;
  const auto noise = test::band_limited_noise(4000, 0.8, 9);
  std::vector<std::uint16_t> frame(n);
  for (std::size_t s = 0; s < 3000; ++s) {
    for (std::size_t k = 0; k < n; ++k) frame[k] = test::to_code(2048 + 600 * noise[s + 3 * k]);
    a.push(frame);
    b.push(frame);
  }
  ASSERT_GT(b.counters().mds_updates, 0U);
  bool classical_same = true;
  bool published_differs = false;
  for (std::size_t k = 0; k < n * 2; ++k) {
    classical_same = classical_same && std::bit_cast<std::uint32_t>(a.mds().positions()[k]) ==
                                           std::bit_cast<std::uint32_t>(b.mds().positions()[k]);
    EXPECT_EQ(std::bit_cast<std::uint32_t>(a.positions()[k]),
              std::bit_cast<std::uint32_t>(a.mds().positions()[k]));
    published_differs = published_differs || a.positions()[k] != b.positions()[k];
  }
  EXPECT_TRUE(classical_same) << "the refinement must not feed back into MDS";
  EXPECT_TRUE(published_differs);
  // b's published map is its classical map refined: at most the classical map's stress.
  const float s_classical = StressRefinement::stress(b.distances(), b.mds().positions(), n, 2, ~std::uint64_t{0});
  const float s_refined = StressRefinement::stress(b.distances(), b.positions(), n, 2, ~std::uint64_t{0});
  EXPECT_LE(s_refined, s_classical);
  // solve_positions (tools): the converged classical map, then the same refinement.
  b.solve_positions(2000, 1e-7f);
  OwnedRefinement r(n, 2);
  ASSERT_TRUE(r.ok);
  r.refinement.begin(b.distances(), b.mds().included_mask());
  r.refinement.refine(b.mds().positions(), kStressSteps);
  for (std::size_t k = 0; k < n * 2; ++k) {
    EXPECT_EQ(std::bit_cast<std::uint32_t>(b.positions()[k]),
              std::bit_cast<std::uint32_t>(r.refinement.positions()[k]));
  }
}

TEST(StressRefinement, TheEstimatorRefinesWithTheDistancesItsMapWasMadeFrom) {
  // MDS starts from F-hat at the round's last sample (phase K - 1) and publishes a few
  // samples later, while F-hat moves on; the refinement must use the matrix of phase
  // K - 1. Refining the published classical map here, once with that matrix and once
  // with the one at publication, must give the estimator's positions bit for bit with
  // the first and not (always) with the second.
  for (const int variant : {0, 1, 2}) {
    const std::uint8_t dims = variant == 1 ? 3 : 2;
    EstimatorConfig c;
    c.sensor_count = 9;
    c.window = 40;
    c.max_lag = 20;
    c.dims = dims;
    // K = 3 < dims + 2: MDS, the refinement and the clustering all at phase K - 1.
    const bool at_once = variant == 2;
    if (at_once) c.every = 3;
    c.learning_rate = 0.01f;  // F-hat moves visibly between phase K - 1 and publication
    c.stress_iterations = 4;
    std::vector<std::byte> mem = test::storage_for(BodySchemaEstimator::required_bytes(c));
    BodySchemaEstimator est;
    ASSERT_EQ(est.init(c, test::aligned_arena(mem, BodySchemaEstimator::required_bytes(c))), Status::ok);
    const std::size_t n = c.sensor_count;
    const std::uint64_t all = (std::uint64_t{1} << n) - 1U;
    const auto noise = test::band_limited_noise(4000, 0.8, 13);
    std::vector<std::uint16_t> frame(n);
    std::vector<float> at_begin;
    std::uint64_t mask = all;
    std::uint64_t updates = 0;
    std::size_t compared = 0, same_as_begin = 0, same_as_now = 0;
    for (std::size_t t = 0; t < 3500; ++t) {
      for (std::size_t k = 0; k < n; ++k) frame[k] = test::to_code(2048 + 600 * noise[t + 2 * k]);
      est.push(frame);
      if (est.counters().samples % c.every == 0) {  // phase K - 1: B was just built
        at_begin.assign(est.distances().begin(), est.distances().end());
        mask = est.mds().included_mask() & all;  // the mask of the update just begun
      }
      // The refinement of the round's map is spread over the phases after MDS publishes
      // and done by phase K - 2 (the sample before the next B).
      const std::uint64_t done_phase = at_once ? 0U : c.every - 1U;
      if (est.counters().samples % c.every != done_phase) continue;
      if (est.counters().mds_updates == updates) continue;
      updates = est.counters().mds_updates;
      if (at_begin.empty()) continue;
      const auto refine_with = [&](std::span<const float> d) {
        OwnedRefinement r(n, dims);
        EXPECT_TRUE(r.ok);
        r.refinement.begin(d, mask);
        r.refinement.refine(est.mds().positions(), c.stress_iterations);
        std::vector<float> out(r.refinement.positions().begin(), r.refinement.positions().end());
        return out;
      };
      const auto bits_equal = [&](const std::vector<float>& x) {
        for (std::size_t k = 0; k < x.size(); ++k) {
          if (std::bit_cast<std::uint32_t>(x[k]) != std::bit_cast<std::uint32_t>(est.positions()[k])) return false;
        }
        return true;
      };
      ++compared;
      same_as_begin += bits_equal(refine_with(at_begin)) ? 1U : 0U;
      same_as_now += bits_equal(refine_with(est.distances())) ? 1U : 0U;
    }
    ASSERT_GT(compared, 100U);
    EXPECT_EQ(same_as_begin, compared) << "variant " << variant;
    if (!at_once) {  // at once, the distances of the moment are the ones of phase K - 1
      EXPECT_LT(same_as_now, compared) << "variant " << variant << ": the test cannot tell them apart";
    }
  }
}

}  // namespace
}  // namespace bodyschema::dsp
