// Integration: the host-simulated firmware recovers the paper's sensor layouts.
//
// Each test runs the firmware Application (the same main loop as every target) on a
// host_sim scenario and checks the Procrustes error of the published map against the
// true layout. Thresholds are the acceptance bars, set against the paper's own
// results (Fig. 6: about 0.1 at 8,000 steps for I-a (c); Fig. 7: 0.2 for I-b at 10,000).
#include <gtest/gtest.h>

#include <memory>
#include <vector>

#include "app/application.hpp"
#include "dsp/body_schema_estimator.hpp"
#include "host_sim/scenario.hpp"
#include "host_sim/simulated_source.hpp"
#include "report_sink.hpp"

namespace bodyschema {
namespace {

struct Outcome {
  std::vector<firmware::ErrorRow> rows;
  dsp::EstimatorCounters counters;
};

Outcome run(const std::string& name, std::uint64_t steps, std::uint64_t seed) {
  host_sim::Scenario scenario = host_sim::load_scenario(name);
  scenario.steps = steps;
  host_sim::SimulatedSource sim(scenario, seed);
  dsp::EstimatorConfig c;
  c.sensor_count = sim.sensor_count();
  c.window = scenario.method.window;
  c.max_lag = scenario.method.max_lag;
  c.every = scenario.method.every;
  c.learning_rate = static_cast<float>(scenario.method.learning_rate);
  c.epsilon = static_cast<float>(scenario.method.epsilon);
  c.dims = scenario.method.dims;
  std::vector<float> truth(static_cast<std::size_t>(c.sensor_count) * c.dims);
  const auto t = sim.truth_positions();
  for (std::size_t i = 0; i < t.size(); ++i)
    for (std::size_t d = 0; d < c.dims; ++d)
      truth[i * c.dims + d] = static_cast<float>(t[i].position_m[static_cast<Eigen::Index>(d)]);

  const std::size_t bytes = dsp::BodySchemaEstimator::required_bytes(c);
  std::vector<std::byte> mem(bytes + dsp::kArenaAlignment);
  void* p = mem.data();
  std::size_t space = mem.size();
  std::align(dsp::kArenaAlignment, bytes, p, space);
  dsp::BodySchemaEstimator est;
  EXPECT_EQ(est.init(c, {static_cast<std::byte*>(p), bytes}), dsp::Status::ok);
  firmware::ReportSink sink(truth, c.dims, {});
  firmware::Application app(sim, sink, est, {.publish_every = 100, .max_samples = 0});
  EXPECT_EQ(app.run(), firmware::StopReason::end_of_stream);
  return {sink.rows(), est.counters()};
}

double procrustes_at(const Outcome& o, std::uint64_t step) {
  for (const auto& r : o.rows)
    if (r.step >= step && r.procrustes) return *r.procrustes;
  ADD_FAILURE() << "no error row at step " << step;
  return 1e9;
}

TEST(PaperScenarios, IaObstacleAvoidanceThreeSeedsWithinPointFifteenBy8000Steps) {
  double sum = 0.0;
  for (std::uint64_t seed : {1, 2, 3}) {
    const Outcome o = run("ia_avoid", 8000, seed);
    const double e = procrustes_at(o, 8000);
    std::printf("ia_avoid seed %llu: procrustes %.4f at 8000 steps\n",
                static_cast<unsigned long long>(seed), e);
    sum += e;
    EXPECT_EQ(o.counters.skipped_flat, 0U);
  }
  EXPECT_LE(sum / 3.0, 0.15);
}

TEST(PaperScenarios, IaRotationClearOfAliasingWithinPointZeroFive) {
  const Outcome o = run("ia_rotate", 10000, 1);
  const double e = procrustes_at(o, 10000);
  std::printf("ia_rotate: procrustes %.4f at 10000 steps\n", e);
  EXPECT_LE(e, 0.05);
}

TEST(PaperScenarios, IbQuadrupedHeadIn3dWithinPointTwentyFiveBy10000Steps) {
  const Outcome o = run("ib_walk", 10000, 1);
  const double e = procrustes_at(o, 10000);
  std::printf("ib_walk: procrustes %.4f at 10000 steps\n", e);
  EXPECT_LE(e, 0.25);
}

}  // namespace
}  // namespace bodyschema
