// Integration: the host-simulated firmware recovers the paper's sensor layouts.
//
// Each test runs the firmware Application (the same main loop as every target) on a
// host_sim scenario and checks the Procrustes error of the published map against the
// true layout. Thresholds are the acceptance bars, set against the paper's own
// results (Fig. 6: about 0.1 at 8,000 steps for I-a (c); Fig. 7: 0.2 for I-b at 10,000).
#include <gtest/gtest.h>

#include <cstdio>
#include <memory>
#include <span>
#include <unistd.h>
#include <vector>

#include "support/arena.hpp"
#include "app/application.hpp"
#include "dsp/body_schema_estimator.hpp"
#include "hal/replay/csv_replay_source.hpp"
#include "host_sim/method_config.hpp"
#include "host_sim/scenario.hpp"
#include "host_sim/simulated_source.hpp"
#include "recording_source.hpp"
#include "report_sink.hpp"

namespace bodyschema {
namespace {

struct Outcome {
  std::vector<firmware::ErrorRow> rows;
  dsp::EstimatorCounters counters;
  std::uint64_t excluded = 0;
};

// The firmware on `source`, with the method and truth of `scenario`.
Outcome run_on(hal::SampleSource& source, const host_sim::Scenario& scenario, std::uint64_t seed) {
  const host_sim::SimulatedSource sim(scenario, seed);  // for the truth only
  const dsp::EstimatorConfig c = host_sim::estimator_config(scenario.method, sim.sensor_count());
  std::vector<float> truth(static_cast<std::size_t>(c.sensor_count) * c.dims);
  const auto t = sim.truth_positions();
  for (std::size_t i = 0; i < t.size(); ++i)
    for (std::size_t d = 0; d < c.dims; ++d)
      truth[i * c.dims + d] = static_cast<float>(t[i].position_m[static_cast<Eigen::Index>(d)]);

  const std::size_t bytes = dsp::BodySchemaEstimator::required_bytes(c);
  std::vector<std::byte> mem = test::storage_for(bytes);
  dsp::BodySchemaEstimator est;
  EXPECT_EQ(est.init(c, test::aligned_arena(mem, bytes)), dsp::Status::ok);
  firmware::ReportSink sink(truth, c.dims, {});
  firmware::Application app(source, sink, est, {.publish_every = 100, .max_samples = 0});
  EXPECT_EQ(app.run(), firmware::StopReason::end_of_stream);
  return {sink.rows(), est.counters(), est.excluded_sensors()};
}

Outcome run(const host_sim::Scenario& scenario, std::uint64_t seed) {
  host_sim::SimulatedSource sim(scenario, seed);
  return run_on(sim, scenario, seed);
}

Outcome run(const std::string& name, std::uint64_t steps, std::uint64_t seed) {
  host_sim::Scenario scenario = host_sim::load_scenario(name);
  scenario.steps = steps;
  return run(scenario, seed);
}

double procrustes_at(const Outcome& o, std::uint64_t step) {
  for (const auto& r : o.rows)
    if (r.step >= step && r.procrustes) return *r.procrustes;
  ADD_FAILURE() << "no error row at step " << step;
  return 1e9;
}

// e_r (eq. 11) with the mirror image allowed: the measure the paper's numbers compare with.
double mirror_at(const Outcome& o, std::uint64_t step) {
  for (const auto& r : o.rows)
    if (r.step >= step && r.relative_mirror) return *r.relative_mirror;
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

// Fast start (beyond the paper; issue 7): by 2,000 steps I-a (c) reaches the accuracy
// the paper reports at 8,000 (Fig. 6: e_r 0.1), on 10 seeds, with the zero-lag
// correlation distance (ZeroLagDistance) and without it far from it on the same streams
// (10 seeds when written: e_r mirror 0.074 against 0.131, Procrustes 0.063 against 0.104).
TEST(PaperScenarios, IaFastStartReachesThePapersEightThousandStepAccuracyBy2000Steps) {
  double mirror = 0.0, procrustes = 0.0, mirror_off = 0.0;
  for (std::uint64_t seed = 1; seed <= 10; ++seed) {
    host_sim::Scenario s = host_sim::load_scenario("ia_avoid");
    s.steps = 2000;
    const Outcome on = run(s, seed);
    s.method.zero_lag_distances = 0;
    const Outcome off = run(s, seed);
    std::printf("ia_avoid seed %llu, 2000 steps: e_r mirror %.4f (procrustes %.4f); without the "
                "zero-lag cue %.4f (%.4f)\n",
                static_cast<unsigned long long>(seed), mirror_at(on, 2000), procrustes_at(on, 2000),
                mirror_at(off, 2000), procrustes_at(off, 2000));
    mirror += mirror_at(on, 2000) / 10.0;
    procrustes += procrustes_at(on, 2000) / 10.0;
    mirror_off += mirror_at(off, 2000) / 10.0;
  }
  EXPECT_LE(mirror, 0.10);
  EXPECT_LE(procrustes, 0.10);
  EXPECT_LT(mirror, mirror_off - 0.02);
}

// F-hat blended with the correlation distance of the similarity (SimilarityDistance,
// without the zero-lag cue) maps I-a (c) better at 2,000 steps than F-hat alone, on
// the same streams (seeds 1-3: 0.086 against 0.101; 10 seeds 0.104 against 0.136).
TEST(PaperScenarios, IaFastStartSimilarityDistancesBeatFhatAloneAt2000Steps) {
  double blended = 0.0;
  double alone = 0.0;
  for (std::uint64_t seed : {1, 2, 3}) {
    host_sim::Scenario s = host_sim::load_scenario("ia_avoid");
    s.steps = 2000;
    s.method.zero_lag_distances = 0;
    const double b = procrustes_at(run(s, seed), 2000);
    s.method.similarity_distances = 0;
    const double a = procrustes_at(run(s, seed), 2000);
    std::printf("ia_avoid seed %llu, 2000 steps: procrustes blended %.4f, F-hat alone %.4f\n",
                static_cast<unsigned long long>(seed), b, a);
    blended += b / 3.0;
    alone += a / 3.0;
  }
  EXPECT_LT(blended, alone - 0.005);
  EXPECT_LE(blended, 0.11);
}

// Beyond the paper: I-a (c) with sensor 3 dead, 7 stuck, 10 very noisy and 5 % of all
// samples lost (host_sim/scenarios/ia_faults.toml). The dead and stuck sensors (flat)
// and the noisy one (NoiseMonitor) are left out of the map, and the map of the others
// keeps the bar of the fault-free run.
TEST(PaperScenarios, IaWithSensorFaultsExcludesThemAndKeepsTheOthersWithinPointFifteen) {
  double sum = 0.0;
  for (std::uint64_t seed : {1, 2, 3}) {
    const Outcome o = run("ia_faults", 8000, seed);
    const double e = procrustes_at(o, 8000);
    std::printf("ia_faults seed %llu: procrustes %.4f at 8000 steps over the sensors in the map\n",
                static_cast<unsigned long long>(seed), e);
    sum += e;
    EXPECT_EQ(o.excluded, (std::uint64_t{1} << 3) | (std::uint64_t{1} << 7) | (std::uint64_t{1} << 10))
        << "seed " << seed;
    EXPECT_GT(o.counters.skipped_flat, 0U);
  }
  EXPECT_LE(sum / 3.0, 0.15);
}

// Timestamp jitter (beyond the paper): ia_faults recorded with every t_us up to 10 ms
// (a sixth of the 64 ms step) off the grid, replayed from the file with the period
// inferred: every row is taken into its slot, so the map is the one of the run without
// jitter, to the bit, at every step.
TEST(PaperScenarios, IaWithTimestampJitterReplaysToTheSameMap) {
  for (std::uint64_t seed : {1, 2, 3}) {
    host_sim::Scenario scenario = host_sim::load_scenario("ia_faults");
    scenario.steps = 8000;
    const Outcome clean = run("ia_faults", 8000, seed);
    scenario.faults.timestamp_jitter_us = 10000;
    char path[] = "/tmp/bodyschema_jitter_XXXXXX";
    const int fd = mkstemp(path);
    ASSERT_GE(fd, 0);
    close(fd);
    {
      std::FILE* f = std::fopen(path, "w");
      ASSERT_NE(f, nullptr);
      host_sim::SimulatedSource sim(scenario, seed);
      firmware::RecordingSource recording(sim, f);
      hal::SampleFrame frame;
      while (recording.read(frame) == hal::ReadStatus::ok) {
      }
      std::fclose(f);
    }
    hal::CsvReplaySource replay;
    ASSERT_TRUE(replay.open(path)) << replay.last_error();
    EXPECT_NEAR(replay.sample_period_us(), 64000.0, 2.0);  // inferred from jittered rows
    const Outcome jittered = run_on(replay, scenario, seed);
    std::remove(path);
    EXPECT_GT(replay.stats().off_grid, 7900U) << "seed " << seed;
    EXPECT_LT(replay.stats().max_jitter_us, 32000U) << "seed " << seed;
    EXPECT_EQ(replay.stats().gaps + replay.stats().malformed, 0U) << replay.take_warnings();
    ASSERT_EQ(jittered.rows.size(), clean.rows.size());
    for (std::size_t k = 0; k < clean.rows.size(); ++k) {
      ASSERT_EQ(jittered.rows[k].procrustes, clean.rows[k].procrustes) << "seed " << seed << ", row " << k;
    }
    EXPECT_EQ(jittered.excluded, clean.excluded);
    std::printf("ia_faults with 10 ms of timestamp jitter, seed %llu: procrustes %.4f at 8000 steps, as without; "
                "%llu samples off the grid, at most %llu us\n",
                static_cast<unsigned long long>(seed), procrustes_at(jittered, 8000),
                static_cast<unsigned long long>(replay.stats().off_grid),
                static_cast<unsigned long long>(replay.stats().max_jitter_us));
  }
}

TEST(PaperScenarios, IaRotationClearOfAliasingWithinPointZeroFive) {
  const Outcome o = run("ia_rotate", 10000, 1);
  const double e = procrustes_at(o, 10000);
  std::printf("ia_rotate: procrustes %.4f at 10000 steps\n", e);
  EXPECT_LE(e, 0.05);
}

TEST(PaperScenarios, IaFastRotationAmbiguousPeaksPaperCollapsesRobustMaps) {
  // 1.2 rad/s: the signals repeat every 82 samples, under 2T = 180, so every pair's
  // curve has two equal peaks (issue 7). The paper's argmax takes either and the map
  // collapses; the confident rule takes the short way round.
  auto run_at = [](host_sim::MethodVariant variant) {
    host_sim::Scenario s = host_sim::load_scenario("ia_rotate");
    s.steps = 4000;
    s.motion.rotate.angular_speed_rad_s = 1.2;
    s.method.variant = variant;
    return run(s, 1);
  };
  const double paper = procrustes_at(run_at(host_sim::MethodVariant::paper), 4000);
  const double robust = procrustes_at(run_at(host_sim::MethodVariant::robust), 4000);
  std::printf("ia_rotate at 1.2 rad/s, 4000 steps: procrustes paper %.4f robust %.4f\n", paper,
              robust);
  EXPECT_GT(paper, 0.5);
  EXPECT_LE(robust, 0.01);
}

// Partial data (issue 7): a rigid two-segment body 11 cm long whose far pairs are
// beyond the T = 20 lags (about 5 cm at 4 cm/s; host_sim/scenarios/partial_pair.toml).
// Eq. 7 saturates them at T and the paper's map folds the body (about 0.7); ours takes
// the pairs mostly at the lag edge as lower bounds and completes them through the
// graph of the measured ones (dsp/path_completion.hpp).
TEST(PaperScenarios, PartialDataLongBodyPaperSaturatesRobustCompletes) {
  double paper = 0.0;
  double robust = 0.0;
  for (std::uint64_t seed : {1, 2, 3}) {
    host_sim::Scenario s = host_sim::load_scenario("partial_pair");
    s.steps = 8000;
    s.method.variant = host_sim::MethodVariant::paper;
    const double p = procrustes_at(run(s, seed), 8000);
    s.method.variant = host_sim::MethodVariant::robust;
    const double r = procrustes_at(run(s, seed), 8000);
    std::printf("partial_pair seed %llu, 8000 steps: procrustes paper %.4f robust %.4f\n",
                static_cast<unsigned long long>(seed), p, r);
    paper += p / 3.0;
    robust += r / 3.0;
  }
  EXPECT_GT(paper, 0.5);
  EXPECT_LE(robust, 0.35);  // it gives 0.262 (seeds 1-3); the paper 0.709
}

// The zero-lag cue stays out of a body larger than T (ConfidentDistance's censoring,
// and before it can tell): on the T = 20 two-segment body the robust map is the same
// with the cue and without it, at every 100-step row, on every seed (seeds 1-3).
TEST(PaperScenarios, PartialDataZeroLagCueStaysOutOfABodyLargerThanT) {
  for (std::uint64_t seed : {1, 2, 3}) {
    host_sim::Scenario s = host_sim::load_scenario("partial_pair");
    s.steps = 8000;
    const Outcome on = run(s, seed);
    s.method.zero_lag_distances = 0;
    const Outcome off = run(s, seed);
    ASSERT_EQ(on.rows.size(), off.rows.size());
    std::size_t compared = 0;
    for (std::size_t r = 0; r < on.rows.size(); ++r) {
      if (!on.rows[r].procrustes || !off.rows[r].procrustes) continue;
      EXPECT_EQ(*on.rows[r].procrustes, *off.rows[r].procrustes) << "seed " << seed << " step " << on.rows[r].step;
      ++compared;
    }
    EXPECT_GT(compared, 70U);
  }
}

TEST(PaperScenarios, IbQuadrupedHeadIn3dWithinPointTwentyFiveBy10000Steps) {
  const Outcome o = run("ib_walk", 10000, 1);
  const double e = procrustes_at(o, 10000);
  std::printf("ib_walk: procrustes %.4f at 10000 steps\n", e);
  EXPECT_LE(e, 0.25);
}

// Experiment II: whether the clustering is the true partition (K1 and K2 joined, then
// apart from 50,000 to 100,000 steps, then joined again), every 100 steps.
struct PartitionTrack {
  std::uint64_t release_found = 0;    ///< steps after 50,000 until right and kept right
  std::uint64_t reconnect_found = 0;  ///< steps after 100,000 until right and kept right
  double right_free = 0.0;            ///< share of the free phase with the right partition
  double right_rejoined = 0.0;
};

bool same_partition(std::span<const std::uint8_t> a, std::span<const std::uint8_t> b) {
  for (std::size_t i = 0; i < a.size(); ++i)
    for (std::size_t j = i + 1; j < a.size(); ++j)
      if ((a[i] == a[j]) != (b[i] == b[j])) return false;
  return true;
}

// steps: 100,000 is enough to judge the release. split_margin: negative, the method's.
PartitionTrack track_ii(std::uint64_t seed, host_sim::MethodVariant variant,
                        std::uint64_t steps = 150000, double split_margin = -1.0) {
  host_sim::Scenario scenario = host_sim::load_scenario("ii_two_robots");
  scenario.method.variant = variant;
  scenario.method.split_margin = split_margin;
  scenario.steps = steps;
  host_sim::SimulatedSource sim(scenario, seed);
  const dsp::EstimatorConfig c = host_sim::estimator_config(scenario.method, sim.sensor_count());
  const std::size_t bytes = dsp::BodySchemaEstimator::required_bytes(c);
  std::vector<std::byte> mem = test::storage_for(bytes);
  dsp::BodySchemaEstimator est;
  EXPECT_EQ(est.init(c, test::aligned_arena(mem, bytes)), dsp::Status::ok);
  firmware::ReportSink sink({}, c.dims, {});
  firmware::Application app(sim, sink, est, {.publish_every = 1000, .max_samples = 0});
  // Judged at every sample, as `bodyschema run` judges it (a wrong span of 20-60
  // samples falls between rows 100 samples apart). Sample s (1-based) is step s - 1.
  std::uint64_t last_wrong_free = 50000, last_wrong_rejoined = 100000;
  std::size_t free_rows = 0, free_right = 0, re_rows = 0, re_right = 0;
  while (app.step()) {
    const std::uint64_t step = est.counters().samples;
    const bool right = est.counters().mds_updates > 0 &&
                       same_partition(est.labels(), sim.partition_at(step - 1).labels);
    if (step > 50000 && step <= 100000) {
      ++free_rows;
      if (right) ++free_right; else last_wrong_free = step;
    } else if (step > 100000) {
      ++re_rows;
      if (right) ++re_right; else last_wrong_rejoined = step;
    }
  }
  EXPECT_EQ(est.counters().samples, steps);
  // Samples after the change until the first one from which it stays right.
  return {last_wrong_free - 50000, last_wrong_rejoined - 100000,
          free_rows != 0 ? static_cast<double>(free_right) / static_cast<double>(free_rows) : 0.0,
          re_rows != 0 ? static_cast<double>(re_right) / static_cast<double>(re_rows) : 0.0};
}

// What the robust similarity (SmoothedCorrelation + NullSimilarity threshold) achieves
// on Experiment II, against the literal eq. 8 method on the same seed. Measured over
// 10 seeds (docs/REPRODUCTION.md): right 83-98 % of the free phase, rejoined within
// 1,055-2,115 samples; the literal method is right under 15 % of the free phase.
TEST(PaperScenarios, IiRobustSimilarityTellsTheTwoRobotsApart) {
  const PartitionTrack robust = track_ii(1, host_sim::MethodVariant::robust);
  const PartitionTrack paper = track_ii(1, host_sim::MethodVariant::paper);
  std::printf("ii seed 1 robust: right %.0f %% of the free phase (kept from +%llu), rejoined "
              "from +%llu (right %.0f %% after); paper: right %.0f %% of the free phase\n",
              100 * robust.right_free, static_cast<unsigned long long>(robust.release_found),
              static_cast<unsigned long long>(robust.reconnect_found), 100 * robust.right_rejoined,
              100 * paper.right_free);
  EXPECT_GE(robust.right_free, 0.8);
  EXPECT_LE(robust.reconnect_found, 3000U);
  EXPECT_GE(robust.right_rejoined, 0.9);
  EXPECT_LT(paper.right_free, 0.3);
}

// The release half of the bar, met on every seed since the split margin
// (docs/REPRODUCTION.md, Experiment II, session 8): the right partition within 8,000
// steps of the release, kept to the reconnection. Without the margin seed 2 misses it
// (K2 splits while the null threshold climbs past its weakest link).
TEST(PaperScenarios, IiReleaseFoundWithin8000StepsOnSeedsOneToTen) {
  for (std::uint64_t seed = 1; seed <= 10; ++seed) {
    const PartitionTrack t = track_ii(seed, host_sim::MethodVariant::robust, 100000);
    std::printf("ii seed %llu: release kept right from +%llu (right %.0f %% of the free phase)\n",
                static_cast<unsigned long long>(seed),
                static_cast<unsigned long long>(t.release_found), 100 * t.right_free);
    EXPECT_LE(t.release_found, 8000U) << "seed " << seed;
  }
  const PartitionTrack no_margin = track_ii(2, host_sim::MethodVariant::robust, 100000, 0.0);
  std::printf("ii seed 2 without the split margin: release kept right from +%llu\n",
              static_cast<unsigned long long>(no_margin.release_found));
  EXPECT_GT(no_margin.release_found, 8000U) << "the margin is what keeps seed 2's K2 together";
}

// The bar, not met yet on every seed (known_gap): the right partition within
// 8,000 steps of the release and within 2,000 of the reconnection, and kept.
TEST(PaperScenarios, IiPartitionWithin8000AfterReleaseAnd2000AfterReconnectionEveryRun) {
  for (std::uint64_t seed : {1, 2, 3}) {
    const PartitionTrack t = track_ii(seed, host_sim::MethodVariant::robust);
    std::printf("ii seed %llu: release +%llu, reconnection +%llu\n",
                static_cast<unsigned long long>(seed),
                static_cast<unsigned long long>(t.release_found),
                static_cast<unsigned long long>(t.reconnect_found));
    EXPECT_LE(t.release_found, 8000U) << "seed " << seed;
    EXPECT_LE(t.reconnect_found, 2000U) << "seed " << seed;
  }
}

}  // namespace
}  // namespace bodyschema
