// ii_similarities: Experiment II's clustering inputs over time, for measuring merge rules
// offline (tools/ii_merge_levels.py reads its output; the numbers are in
// docs/REPRODUCTION.md, "Experiment II", "Session 10: m links at the m-th extreme level").
//
//   ii_similarities SEED [--from SAMPLE] [--every SAMPLES] [--lags 1] [--lag-step S]
//
// From sample SAMPLE (default 40,000) on, every SAMPLES (default 50) samples, prints one
// line: `sample epsilon spread quantile distance shadowed labels s_0_1 s_0_2 ... s_22_23`,
// i.e. the clustering threshold, the null pool's sd and q (epsilon = mean + q sd, see
// dsp/null_similarity.hpp), the distance between the two robots' centres in metres and
// the number of sensors in a shadow in the last frame (SimulatedSource), the estimator's
// cluster label of each sensor as one letter ('A' + label), and the similarity R-hat of
// every pair i < j in row order; with --lags 1, then the signed lag d at the peak of each
// pair's smoothed curve (SmoothedCorrelation::peak_lag), in the same order. --lag-step S
// sets EstimatorConfig::similarity_lag_step (default: the scenario's). A measuring
// program, not a test.
#include <bit>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <span>
#include <vector>

#include "support/arena.hpp"
#include "dsp/body_schema_estimator.hpp"
#include "host_sim/method_config.hpp"
#include "host_sim/scenario.hpp"
#include "host_sim/simulated_source.hpp"

using namespace bodyschema;

int main(int argc, char** argv) {
  unsigned long long from = 40000;
  unsigned long long every = 50;
  bool lags = false;
  unsigned long long lag_step = 0;  // 0: the scenario's
  bool usage_ok = argc >= 2 && argc % 2 == 0;
  for (int a = 2; usage_ok && a + 1 < argc; a += 2) {
    char* end = nullptr;
    const unsigned long long v = std::strtoull(argv[a + 1], &end, 10);
    usage_ok = end != argv[a + 1] && *end == '\0';
    if (std::strcmp(argv[a], "--from") == 0) {
      from = v;
    } else if (std::strcmp(argv[a], "--every") == 0) {
      usage_ok = usage_ok && v > 0;
      every = v;
    } else if (std::strcmp(argv[a], "--lags") == 0) {
      usage_ok = usage_ok && v <= 1;
      lags = v == 1;
    } else if (std::strcmp(argv[a], "--lag-step") == 0) {
      usage_ok = usage_ok && v >= 1 && v <= 1024;
      lag_step = v;
    } else {
      usage_ok = false;
    }
  }
  if (!usage_ok) {
    std::fprintf(stderr, "usage: ii_similarities SEED [--from SAMPLE] [--every SAMPLES (> 0)] [--lags 0|1] [--lag-step S (1-1024)]\n");
    return 2;
  }
  const std::uint64_t seed = std::strtoull(argv[1], nullptr, 10);

  host_sim::Scenario scenario = host_sim::load_scenario("ii_two_robots");
  if (lag_step != 0) scenario.method.similarity_lag_step = static_cast<std::uint16_t>(lag_step);
  host_sim::SimulatedSource sim(scenario, seed);
  const dsp::EstimatorConfig c = host_sim::estimator_config(scenario.method, sim.sensor_count());
  const std::size_t bytes = dsp::BodySchemaEstimator::required_bytes(c);
  std::vector<std::byte> mem = test::storage_for(bytes);
  dsp::BodySchemaEstimator est;
  if (est.init(c, test::aligned_arena(mem, bytes)) != dsp::Status::ok) return 1;
  const dsp::NullSimilarity* null = est.null_similarity();
  if (null == nullptr) {
    std::fprintf(stderr, "ii_similarities: the scenario's method derives no null threshold\n");
    return 1;
  }

  const std::size_t n = sim.sensor_count();
  hal::SampleFrame frame;
  while (sim.read(frame) == hal::ReadStatus::ok) {
    est.push(std::span<const std::uint16_t>(frame.codes.data(), n));
    const std::uint64_t sample = est.counters().samples;
    if (sample < from || sample % every != 0) continue;
    const host_sim::Pose2 k1 = sim.last_body_pose(0);
    const host_sim::Pose2 k2 = sim.last_body_pose(1);
    std::printf("%llu %.5f %.5f %.5f %.4f %d ", static_cast<unsigned long long>(sample),
                static_cast<double>(est.epsilon()), static_cast<double>(null->spread()),
                static_cast<double>(null->quantile()), std::hypot(k1.x_m - k2.x_m, k1.y_m - k2.y_m),
                std::popcount(sim.last_shadowed()));
    for (const std::uint8_t label : est.labels()) std::putchar('A' + label);
    const std::span<const float> r = est.similarities();
    for (std::size_t i = 0; i < n; ++i) {
      for (std::size_t j = i + 1; j < n; ++j) std::printf(" %.4f", static_cast<double>(r[i * n + j]));
    }
    if (lags && est.smoothed() != nullptr) {
      for (std::size_t i = 0; i < n; ++i) {
        for (std::size_t j = i + 1; j < n; ++j) std::printf(" %d", est.smoothed()->peak_lag(i, j));
      }
    }
    std::putchar('\n');
  }
  return 0;
}
