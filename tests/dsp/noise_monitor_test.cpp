// NoiseMonitor: the running median of each sensor's step-to-step change, and the rule
// that calls a sensor noisy against the others.
#include "dsp/noise_monitor.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <vector>

#include "dsp/body_schema_estimator.hpp"
#include "support/arena.hpp"
#include "support/signals.hpp"

namespace bodyschema::dsp {
namespace {

struct OwnedMonitor {
  explicit OwnedMonitor(std::size_t n) : storage(NoiseMonitor::required_bytes(n) + kArenaAlignment) {
    Arena arena(test::aligned_arena(storage, NoiseMonitor::required_bytes(n)));
    ok = monitor.init(n, 4095, arena) && !arena.failed() && arena.used() == NoiseMonitor::required_bytes(n);
  }
  std::vector<std::byte> storage;
  NoiseMonitor monitor;
  bool ok = false;
};

// n light-like signals: a slow common wave, each sensor's own phase, noise of sd 20
// codes, and a shadow edge (a 1,500-code step down and back) every 300 samples;
// sensor `loud` (if any) gets `loud_sd` codes of noise instead.
std::vector<std::vector<std::uint16_t>> frames(std::size_t n, std::size_t samples, int loud,
                                               double loud_sd, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> g(0.0, 1.0);
  std::vector<std::vector<std::uint16_t>> out(samples, std::vector<std::uint16_t>(n));
  for (std::size_t t = 0; t < samples; ++t) {
    for (std::size_t k = 0; k < n; ++k) {
      double v = 2000.0 + 1200.0 * std::sin(0.01 * static_cast<double>(t) + 0.5 * static_cast<double>(k));
      if ((t + 37 * k) % 300 < 40) v -= 1500.0;
      const double sd = static_cast<int>(k) == loud ? loud_sd : 20.0;
      out[t][k] = test::to_code(v + sd * g(rng));
    }
  }
  return out;
}

TEST(NoiseMonitor, TracksTheMedianStepOfWhiteNoise) {
  // White noise of sd s: the step x(t) - x(t-1) has sd s sqrt(2), its median magnitude
  // is 0.6745 s sqrt(2).
  OwnedMonitor o(3);
  ASSERT_TRUE(o.ok);
  std::mt19937_64 rng(1);
  std::normal_distribution<double> g(0.0, 1.0);
  const double sd[3] = {10.0, 100.0, 300.0};
  for (int t = 0; t < 20000; ++t) {
    std::uint16_t f[3];
    for (int k = 0; k < 3; ++k) f[k] = test::to_code(2048.0 + sd[k] * g(rng));
    o.monitor.push(f);
  }
  for (int k = 0; k < 3; ++k) {
    const double want = 0.6745 * sd[k] * std::sqrt(2.0);
    EXPECT_NEAR(o.monitor.level(static_cast<std::size_t>(k)), want, 0.1 * want) << "sd " << sd[k];
  }
}

TEST(NoiseMonitor, FlagsTheLoudSensorAndNotTheEdges) {
  const std::size_t n = 10;
  const auto quiet = frames(n, 6000, -1, 0.0, 3);
  const auto loud = frames(n, 6000, 6, 400.0, 3);
  OwnedMonitor a(n), b(n);
  ASSERT_TRUE(a.ok && b.ok);
  const std::uint64_t all = (std::uint64_t{1} << n) - 1U;
  for (std::size_t t = 0; t < quiet.size(); ++t) {
    a.monitor.push(quiet[t]);
    b.monitor.push(loud[t]);
    if (t + 1 < NoiseMonitor::kWarmup) {
      ASSERT_EQ(b.monitor.noisy(all), 0U) << "nothing is judged before the warm-up";
    }
    if (t >= 2000) {
      ASSERT_EQ(a.monitor.noisy(all), 0U) << "shadow edges are not noise (t " << t << ")";
      ASSERT_EQ(b.monitor.noisy(all), std::uint64_t{1} << 6U) << "t " << t;
    }
  }
  // Only candidates are judged and counted in the median; fewer than three: nobody.
  EXPECT_EQ(b.monitor.noisy(all & ~(std::uint64_t{1} << 6U)), 0U);
  EXPECT_EQ(b.monitor.noisy((std::uint64_t{1} << 6U) | 1U), 0U);
  EXPECT_EQ(b.monitor.noisy((std::uint64_t{1} << 6U) | 3U), std::uint64_t{1} << 6U);
}

TEST(NoiseMonitor, DeadSensorsDoNotDragTheMedianDown) {
  // Half the sensors flat (dead): judged over the live ones only, nothing is noisy;
  // judged over all, the median would be the dead ones' floor and everyone noisy.
  const std::size_t n = 8;
  auto f = frames(n, 4000, -1, 0.0, 5);
  for (auto& row : f)
    for (std::size_t k = 0; k < 4; ++k) row[k] = 100;
  OwnedMonitor o(n);
  ASSERT_TRUE(o.ok);
  for (const auto& row : f) o.monitor.push(row);
  const std::uint64_t live = 0xF0;
  EXPECT_EQ(o.monitor.noisy(live), 0U);
  EXPECT_EQ(o.monitor.level(0), NoiseMonitor::kFloor);
  // Codes above full scale count as full scale, as the estimator clamps them: a glitch
  // to 65535 moves the tracker like a step to 4095.
  OwnedMonitor g(2), h(2);
  ASSERT_TRUE(g.ok && h.ok);
  for (int t = 0; t < 50; ++t) {
    const std::uint16_t glitch[2] = {t % 2 == 0 ? std::uint16_t{100} : std::uint16_t{65535}, 100};
    const std::uint16_t clamped[2] = {t % 2 == 0 ? std::uint16_t{100} : std::uint16_t{4095}, 100};
    g.monitor.push(glitch);
    h.monitor.push(clamped);
  }
  EXPECT_EQ(g.monitor.level(0), h.monitor.level(0));
  // A wrong-sized frame is ignored.
  const float before = o.monitor.level(5);
  const std::vector<std::uint16_t> short_frame(3, 4000);
  o.monitor.push(short_frame);
  EXPECT_EQ(o.monitor.level(5), before);
}

TEST(NoiseMonitor, TheRobustEstimatorLeavesANoisySensorOutAndThePaperDoesNot) {
  const std::size_t n = 8;
  const auto f = frames(n, 5000, 2, 500.0, 7);
  for (const bool robust : {false, true}) {
    EstimatorConfig c;
    c.sensor_count = n;
    c.window = 40;
    c.max_lag = 30;
    apply_method(c, robust ? Method::robust : Method::paper);
    c.null_shift = 10;
    std::vector<std::byte> mem = test::storage_for(BodySchemaEstimator::required_bytes(c));
    BodySchemaEstimator est;
    ASSERT_EQ(est.init(c, test::aligned_arena(mem, BodySchemaEstimator::required_bytes(c))), Status::ok);
    for (const auto& row : f) est.push(row);
    ASSERT_GT(est.counters().mds_updates, 0U);
    if (robust) {
      EXPECT_EQ(est.noisy_sensors(), std::uint64_t{1} << 2U);
      EXPECT_NE(est.excluded_sensors() & (std::uint64_t{1} << 2U), 0U);
      EXPECT_EQ(est.positions()[2 * 2], 0.0f);
      EXPECT_EQ(est.positions()[2 * 2 + 1], 0.0f);
    } else {
      EXPECT_EQ(est.noisy_sensors(), 0U);
      EXPECT_EQ(est.excluded_sensors(), 0U);
    }
  }
}

}  // namespace
}  // namespace bodyschema::dsp
