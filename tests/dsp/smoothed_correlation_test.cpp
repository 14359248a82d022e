// The similarity beyond the paper: the time-smoothed correlation curve
// (SmoothedCorrelation), the threshold from time-shifted null pairs (NullSimilarity),
// and the estimator with Similarity::smoothed_curve.
#include "dsp/smoothed_correlation.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <bit>
#include <cmath>
#include <memory>
#include <vector>

#include "dsp/body_schema_estimator.hpp"
#include "dsp/cross_correlation.hpp"
#include "dsp/null_similarity.hpp"
#include "support/signals.hpp"

namespace bodyschema::dsp {
namespace {

std::span<std::byte> aligned(std::vector<std::byte>& v, std::size_t bytes) {
  void* p = v.data();
  std::size_t space = v.size();
  std::align(kArenaAlignment, bytes, p, space);
  return {static_cast<std::byte*>(p), bytes};
}

// Two sensors through LagCovariance + correlate(), folded into a SmoothedCorrelation.
struct TwoSensors {
  static constexpr std::size_t kWindow = 60, kMaxLag = 20, kEvery = 10;
  explicit TwoSensors(float rate, std::size_t lag_step = 1) {
    const LagCovarianceConfig lc{2, kWindow, kMaxLag, kEvery, 12, false};
    const std::size_t bytes = LagCovariance::required_bytes(lc) +
                              SmoothedCorrelation::required_bytes(2, kMaxLag, lag_step);
    mem.resize(bytes + 64);
    Arena arena(aligned(mem, bytes));
    ok = cov.init(lc, arena) && smooth.init(2, kMaxLag, lag_step, rate, arena) &&
         !arena.failed();
    r.resize(lag_stride(kMaxLag));
  }
  // Pushes one frame; every kEvery samples evaluates and folds. Returns true when folded.
  bool push(std::uint16_t a, std::uint16_t b) {
    const std::uint16_t f[2] = {a, b};
    cov.push(f);
    if (++count % kEvery != 0) return false;
    const bool ready = cov.ready();
    const PartnerWindow& partner = cov.prepare_partner(1, ready);
    cov.catch_up(0, 1);
    if (!ready) return false;
    const WindowStats ref = cov.reference_window(0);
    last = correlate(cov.pair_sums(0, 1), ref, partner, kWindow, kMaxLag, r);
    if (!last.valid) return false;
    s = smooth.update(0, 1, std::span<const float>(r.data(), lag_count(kMaxLag)), ref.inv_sd, partner);
    ++folds;
    return true;
  }
  std::vector<std::byte> mem;
  LagCovariance cov;
  SmoothedCorrelation smooth;
  std::vector<float> r;
  PairEstimate last;
  float s = 0.0f;
  std::size_t count = 0, folds = 0;
  bool ok = false;
};

TEST(SmoothedCorrelation, FirstEvaluationIsThatWindowsPeak) {
  // A ratio of two EMAs started at zero: after one fold S is the window's own peak R.
  TwoSensors t(0.003f);
  ASSERT_TRUE(t.ok);
  const auto a = test::band_limited_noise(4000, 0.95, 7);
  for (std::size_t s = 10; t.folds == 0; ++s) {
    t.push(test::to_code(2048 + 600 * a[s]), test::to_code(2048 + 600 * a[s - 3]));
  }
  EXPECT_NEAR(t.s, t.last.peak, 1e-5f);
  EXPECT_EQ(t.smooth.peak_lag(0, 1), t.last.tdoa);
}

TEST(SmoothedCorrelation, ConsistentDelayBuildsAPeakAtThatDelay) {
  TwoSensors t(0.01f);
  ASSERT_TRUE(t.ok);
  const auto a = test::band_limited_noise(20000, 0.95, 8);
  const auto noise = test::band_limited_noise(20000, 0.0, 9);
  for (std::size_t s = 10; s < 20000; ++s) {
    t.push(test::to_code(2048 + 600 * a[s] + 30 * noise[s]), test::to_code(2048 + 600 * a[s - 5]));
  }
  EXPECT_GT(t.s, 0.9f);
  // x_j(t) = x_i(t - 5): j sees every change 5 samples after i, so x_i(t) matches
  // x_j(t + 5): tdoa = -5 (dsp/cross_correlation.hpp).
  EXPECT_EQ(t.smooth.peak_lag(0, 1), -5);
  std::vector<float> curve(lag_count(TwoSensors::kMaxLag));
  t.smooth.curve(0, 1, curve);
  EXPECT_FLOAT_EQ(*std::max_element(curve.begin(), curve.end()), t.s);
}

TEST(SmoothedCorrelation, CoarserLagsKeepEveryPointBitForBit) {
  // The fold is lag by lag: with a lag step s each point d = (l - k) s holds exactly
  // the bits the full curve holds at d, after any number of folds; the peak is the
  // highest interior local maximum among the points, reported in samples.
  for (const std::size_t s : {2U, 3U, 5U, 7U, 20U}) {
    TwoSensors full(0.01f), coarse(0.01f, s);
    ASSERT_TRUE(full.ok && coarse.ok) << s;
    const std::size_t k = TwoSensors::kMaxLag / s;
    EXPECT_EQ(coarse.smooth.points(), 2 * k + 1);
    EXPECT_EQ(coarse.smooth.lag_step(), s);
    const auto a = test::band_limited_noise(12000, 0.95, 40 + s);
    const auto noise = test::band_limited_noise(12000, 0.0, 50 + s);
    std::vector<float> f(lag_count(TwoSensors::kMaxLag)), c(2 * k + 1);
    std::size_t checked = 0;
    for (std::size_t u = 10; u < 12000; ++u) {
      const auto x = test::to_code(2048 + 600 * a[u] + 40 * noise[u]);
      const auto y = test::to_code(2048 + 600 * a[u - 6]);
      ASSERT_EQ(full.push(x, y), coarse.push(x, y));
      if (u % 500 != 0 || full.folds == 0) continue;
      full.smooth.curve(0, 1, f);
      coarse.smooth.curve(0, 1, c);
      for (std::size_t l = 0; l <= 2 * k; ++l) {
        const std::size_t d = TwoSensors::kMaxLag - k * s + l * s;  // full index
        ASSERT_EQ(std::bit_cast<std::uint32_t>(c[l]), std::bit_cast<std::uint32_t>(f[d]))
            << "s " << s << " point " << l << " at sample " << u;
      }
      EXPECT_EQ(coarse.smooth.zero_lag(0, 1), full.smooth.zero_lag(0, 1));
      const std::int16_t lag = coarse.smooth.peak_lag(0, 1);
      EXPECT_EQ(lag % static_cast<std::int16_t>(s), 0) << s;
      if (coarse.s > 0.0f) {  // 0: no interior maximum among the points
        const std::size_t at = static_cast<std::size_t>(lag / static_cast<int>(s) + static_cast<int>(k));
        EXPECT_EQ(coarse.s, c[at]) << s;
        EXPECT_LE(coarse.s, full.s + 1e-6f) << s;  // a subset of the lags peaks no higher
      }
      ++checked;
    }
    EXPECT_GT(checked, 15U) << s;
  }
  // s outside [1, T] is refused.
  std::vector<std::byte> mem(SmoothedCorrelation::required_bytes(2, 20) + 64);
  Arena arena(aligned(mem, SmoothedCorrelation::required_bytes(2, 20)));
  SmoothedCorrelation sc;
  EXPECT_FALSE(sc.init(2, 20, 0, 0.01f, arena));
  EXPECT_FALSE(sc.init(2, 20, 21, 0.01f, arena));
  EXPECT_LT(SmoothedCorrelation::required_bytes(12, 90, 4), SmoothedCorrelation::required_bytes(12, 90) / 3);
  // init() takes exactly required_bytes() from the arena, for every s.
  for (const std::size_t n : {2U, 12U}) {
    for (std::size_t s = 1; s <= 90; ++s) {
      const std::size_t bytes = SmoothedCorrelation::required_bytes(n, 90, s);
      std::vector<std::byte> m(bytes + 64);
      Arena exact(aligned(m, bytes));
      SmoothedCorrelation c;
      ASSERT_TRUE(c.init(n, 90, s, 0.01f, exact)) << n << " " << s;
      EXPECT_EQ(exact.used(), bytes) << n << " " << s;
    }
  }
}

TEST(SmoothedCorrelation, IndependentSignalsFallWhileTheSmoothedPeakRStaysHigh) {
  // The reason for the method: every window of two independent smooth signals has a
  // high peak R somewhere in [-T, T], so smoothing the per-window peak (or any
  // per-window score) stays high; smoothing the curve first averages it out.
  TwoSensors t(0.01f);
  ASSERT_TRUE(t.ok);
  const auto a = test::band_limited_noise(60000, 0.97, 10);
  const auto b = test::band_limited_noise(60000, 0.97, 11);
  double peak_mean = 0.0;
  std::size_t peaks = 0;
  for (std::size_t s = 0; s < 60000; ++s) {
    if (t.push(test::to_code(2048 + 600 * a[s]), test::to_code(2048 + 600 * b[s])) && s > 30000) {
      peak_mean += t.last.peak;
      ++peaks;
    }
  }
  ASSERT_GT(peaks, 100U);
  peak_mean /= static_cast<double>(peaks);
  EXPECT_GT(peak_mean, 0.4);
  EXPECT_LT(t.s, 0.3f);
}

EstimatorConfig robust_config(std::uint16_t n) {
  EstimatorConfig c;
  c.sensor_count = n;
  c.window = 60;
  c.max_lag = 20;
  c.similarity = Similarity::smoothed_curve;
  c.similarity_rate = 0.01f;
  c.epsilon = 0.1f;  // used only until the null pairs are ready
  return c;
}

TEST(NullSimilarity, ReadyOnlyAfterTheDelayAndMinimumEvaluations) {
  const EstimatorConfig c = robust_config(4);
  std::vector<std::byte> mem(NullSimilarity::required_bytes(c) + 64);
  Arena arena(aligned(mem, NullSimilarity::required_bytes(c)));
  NullSimilarity null;
  ASSERT_TRUE(null.init(c, arena));
  EXPECT_EQ(null.delay(), 4U * (60U + 40U));
  EXPECT_EQ(NullSimilarity::max_delay(c), 4U * (60U + 40U) + 3U * (60U + 40U));
  const auto a = test::band_limited_noise(6000, 0.95, 12);
  std::vector<std::uint16_t> frame(4);
  // Needs D samples before any null pair has a partner, then w + 2T to fill its
  // windows, then one smoothing horizon of evaluations K samples apart.
  const std::size_t earliest =
      NullSimilarity::max_delay(c) + 60 + 40 + NullSimilarity::warmup_evaluations(c) * 10 - 20;
  for (std::uint64_t u = 0; u < 6000; ++u) {
    for (std::size_t k = 0; k < 4; ++k) frame[k] = test::to_code(2048 + 600 * a[u + 0 * k]);
    null.push(frame, u);
    if (u < earliest) {
      ASSERT_FALSE(null.ready()) << u;
    }
  }
  EXPECT_TRUE(null.ready());
  EXPECT_GT(null.threshold(), 0.0f);
  EXPECT_LE(null.threshold(), 1.0f);
}

TEST(BodySchemaEstimator, SmoothedSimilarityAndNullThresholdSeparateTwoIndependentGroups) {
  // At every lag, and with the curves at every 4th lag (similarity_lag_step).
  for (const int variant : {0, 1, 2, 3}) {
    const bool one_group = variant % 2 == 1;
    EstimatorConfig c = robust_config(8);
    c.similarity_lag_step = variant < 2 ? 1 : 4;
    SCOPED_TRACE(c.similarity_lag_step);
    std::vector<std::byte> mem(BodySchemaEstimator::required_bytes(c) + 64);
    BodySchemaEstimator est;
    ASSERT_EQ(est.init(c, aligned(mem, BodySchemaEstimator::required_bytes(c))), Status::ok);
    ASSERT_NE(est.smoothed(), nullptr);
    ASSERT_NE(est.null_similarity(), nullptr);
    const std::size_t steps = 12000;
    const auto a = test::band_limited_noise(steps + 64, 0.97, 31);
    const auto b = test::band_limited_noise(steps + 64, 0.97, 32);
    const auto noise = test::band_limited_noise(8 * (steps + 64), 0.0, 33);
    std::vector<std::uint16_t> frame(8);
    for (std::size_t s = 0; s < steps; ++s) {
      for (std::size_t k = 0; k < 8; ++k) {
        const auto& src = (k < 4 || one_group) ? a : b;
        frame[k] = test::to_code(2048.0 + 500.0 * src[s + 10 - (k % 4) * 2] + 20.0 * noise[8 * s + k]);
      }
      est.push(frame);
    }
    ASSERT_TRUE(est.null_similarity()->ready());
    // The threshold came from the null pairs, not the fixed fallback.
    EXPECT_NE(est.epsilon(), c.epsilon);
    EXPECT_GT(est.epsilon(), 0.0f);
    EXPECT_LT(est.epsilon(), 1.0f);
    EXPECT_EQ(est.cluster_count(), one_group ? 1U : 2U) << "epsilon " << est.epsilon();
    if (!one_group) {
      for (std::size_t k = 1; k < 4; ++k) EXPECT_EQ(est.labels()[k], est.labels()[0]);
      for (std::size_t k = 5; k < 8; ++k) EXPECT_EQ(est.labels()[k], est.labels()[4]);
      EXPECT_NE(est.labels()[0], est.labels()[4]);
      EXPECT_LT(est.similarity(0, 4), est.epsilon());
    }
    EXPECT_GT(est.similarity(0, 1), est.epsilon());
  }
}

TEST(BodySchemaEstimator, PaperMethodAllocatesNoSmoothingState) {
  EstimatorConfig paper = robust_config(12);
  paper.similarity = Similarity::paper_mean;
  EstimatorConfig robust = robust_config(12);
  EXPECT_EQ(BodySchemaEstimator::required_bytes(robust) - BodySchemaEstimator::required_bytes(paper),
            arena_bytes<std::byte>(sizeof(SmoothedCorrelation)) +
                SmoothedCorrelation::required_bytes(12, 20) +
                arena_bytes<std::byte>(sizeof(NullSimilarity)) + NullSimilarity::required_bytes(robust));
  std::vector<std::byte> mem(BodySchemaEstimator::required_bytes(paper) + 64);
  BodySchemaEstimator est;
  ASSERT_EQ(est.init(paper, aligned(mem, BodySchemaEstimator::required_bytes(paper))), Status::ok);
  EXPECT_EQ(est.smoothed(), nullptr);
  EXPECT_EQ(est.null_similarity(), nullptr);
  robust.auto_epsilon = false;
  std::vector<std::byte> mem2(BodySchemaEstimator::required_bytes(robust) + 64);
  ASSERT_EQ(est.init(robust, aligned(mem2, BodySchemaEstimator::required_bytes(robust))), Status::ok);
  EXPECT_NE(est.smoothed(), nullptr);
  EXPECT_EQ(est.null_similarity(), nullptr);
}

TEST(BodySchemaEstimator, AFlatSensorIsLeftOutOfTheMapAndTheOthersStay) {
  // Six sensors along a line see one travelling signal with delays 0, 3, 6, ...; sensor
  // 2 is dead (a constant code). It is excluded (position 0) and the other five keep
  // their order along the line.
  for (const Similarity method : {Similarity::paper_mean, Similarity::smoothed_curve}) {
    EstimatorConfig c = robust_config(6);
    c.similarity = method;
    std::vector<std::byte> mem(BodySchemaEstimator::required_bytes(c) + 64);
    BodySchemaEstimator est;
    ASSERT_EQ(est.init(c, aligned(mem, BodySchemaEstimator::required_bytes(c))), Status::ok);
    const auto a = test::band_limited_noise(6064, 0.95, 41);
    std::vector<std::uint16_t> frame(6);
    for (std::size_t s = 0; s < 6000; ++s) {
      for (std::size_t k = 0; k < 6; ++k) {
        frame[k] = k == 2 ? std::uint16_t{1000} : test::to_code(2048.0 + 600.0 * a[s + 40 - 3 * k]);
      }
      est.push(frame);
    }
    EXPECT_EQ(est.excluded_sensors(), std::uint64_t{1} << 2);
    EXPECT_GT(est.counters().skipped_flat, 0U);
    const auto x = est.positions();
    EXPECT_EQ(x[2 * 2], 0.0f);
    EXPECT_EQ(x[2 * 2 + 1], 0.0f);
    // The others in order along the first axis (either direction).
    const float sign = x[2 * 5] > x[0] ? 1.0f : -1.0f;
    float last = sign * x[0];
    for (std::size_t k : {std::size_t{1}, std::size_t{3}, std::size_t{4}, std::size_t{5}}) {
      EXPECT_GT(sign * x[2 * k], last) << "sensor " << k;
      last = sign * x[2 * k];
    }
  }
}

}  // namespace
}  // namespace bodyschema::dsp
