// No heap after init: zero allocations across steady-state pushes, evaluations, MDS
// and clustering updates, for the paper's configurations and the largest body.
#include <gtest/gtest.h>

#include <memory>
#include <vector>

#include "dsp/body_schema_estimator.hpp"
#include "dsp/confident_distance.hpp"
#include "support/allocation_counter.hpp"
#include "support/signals.hpp"

namespace bodyschema::dsp {
namespace {

TEST(NoHeap, CounterSeesAllocations) {
  // The counter itself must work, or the zero below proves nothing.
  test::AllocationScope scope;
  auto p = std::make_unique<int>(3);
  void* q = std::malloc(16);
  std::free(q);
  EXPECT_GE(scope.allocations(), 2U);
}

// The partial-data completion (a body larger than T): folds, the switch and the paths.
TEST(NoHeap, CensoredPairsCompletedThroughPathsAllocateNothing) {
  constexpr std::size_t n = 24;
  std::vector<std::byte> mem(ConfidentDistance::required_bytes(n) + kArenaAlignment);
  void* p = mem.data();
  std::size_t space = mem.size();
  std::align(kArenaAlignment, ConfidentDistance::required_bytes(n), p, space);
  Arena arena({static_cast<std::byte*>(p), ConfidentDistance::required_bytes(n)});
  ConfidentDistance d;
  ASSERT_TRUE(d.init(n, 0.01f, arena));
  std::vector<float> m(n * n, 0.0f);
  test::AllocationScope scope;
  for (int k = 0; k < 200; ++k) {
    for (std::size_t j = 1; j < n; ++j) {
      for (std::size_t i = 0; i < j; ++i) {
        ConfidentTdoa t;
        t.confidence = 0.5f;
        t.edge_weight = 0.5f;
        t.at_edge = j - i > 3 && k % 4 != 0;  // far pairs mostly at the edge
        t.magnitude_lags = t.at_edge ? 20.0f : 5.0f * static_cast<float>(j - i);
        m[i * n + j] = m[j * n + i] = d.fold(i, j, t);
      }
    }
  }
  const std::span<const float> done = d.complete(m, (std::uint64_t{1} << n) - 1U);
  EXPECT_EQ(scope.allocations(), 0U);
  EXPECT_TRUE(d.larger_than_lags());
  EXPECT_NE(done.data(), m.data());
  EXPECT_GT(d.raised_count(), 0U);
}

class NoHeapSteadyState : public ::testing::TestWithParam<EstimatorConfig> {};

TEST_P(NoHeapSteadyState, PushesAndUpdatesAllocateNothing) {
  const EstimatorConfig c = GetParam();
  const std::size_t bytes = BodySchemaEstimator::required_bytes(c);
  std::vector<std::byte> mem(bytes + kArenaAlignment);
  void* p = mem.data();
  std::size_t space = mem.size();
  std::align(kArenaAlignment, bytes, p, space);
  BodySchemaEstimator est;
  ASSERT_EQ(est.init(c, {static_cast<std::byte*>(p), bytes}), Status::ok);

  const std::size_t steps = c.window + 2U * c.max_lag + 5U * c.every + 40U;
  const auto base = test::band_limited_noise(steps + 64, 0.9, 3);
  // Frames prepared up front: the loop below must only exercise the estimator.
  std::vector<std::vector<std::uint16_t>> frames(steps, std::vector<std::uint16_t>(c.sensor_count));
  for (std::size_t s = 0; s < steps; ++s)
    for (std::size_t k = 0; k < c.sensor_count; ++k)
      frames[s][k] = test::to_code(2048.0 + 700.0 * base[(s + 5 * k) % steps]);
  std::vector<float> r(lag_stride(c.max_lag));

  test::AllocationScope scope;
  for (const auto& f : frames) est.push(f);
  est.sync_all();
  (void)est.evaluate_now(0, 1, r);
  (void)est.solve_positions(50, 1e-6f);
  const std::size_t allocations = scope.allocations();

  EXPECT_EQ(allocations, 0U);
  EXPECT_GT(est.counters().evaluations, 0U);
  EXPECT_GT(est.counters().mds_updates, 0U);
}

EstimatorConfig make(std::uint16_t n, std::uint16_t w, std::uint16_t t, std::uint8_t dims) {
  EstimatorConfig c;
  c.sensor_count = n;
  c.window = w;
  c.max_lag = t;
  c.dims = dims;
  return c;
}

EstimatorConfig robust(EstimatorConfig c) {
  c.similarity = Similarity::smoothed_curve;
  c.tdoa = TdoaRule::confident;
  c.stress_iterations = kStressSteps;
  c.exclude_noisy = true;
  c.similarity_distances = true;
  c.two_link_merges = true;
  c.zero_lag_distances = true;
  c.null_shift = 10;  // the null pairs are evaluated within the test's short stream
  return c;
}

INSTANTIATE_TEST_SUITE_P(Configurations, NoHeapSteadyState,
                         ::testing::Values(make(12, 60, 90, 2), make(12, 80, 200, 3),
                                           make(20, 80, 120, 2), make(64, 60, 90, 3),
                                           robust(make(12, 60, 90, 2)), robust(make(24, 80, 120, 2))));

}  // namespace
}  // namespace bodyschema::dsp
