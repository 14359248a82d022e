// Property tests: the incremental lag sums and R equal a batch recomputation exactly,
// at every step, on random streams that hit the extreme codes.
#include "dsp/lag_covariance.hpp"

#include <gtest/gtest.h>

#include <vector>

#include "reference/batch_reference.hpp"
#include "support/signals.hpp"
#include "dsp/body_schema_estimator.hpp"

namespace bodyschema::dsp {
namespace {

struct Case {
  std::uint16_t sensors;
  std::uint16_t window;
  std::uint16_t max_lag;
  std::uint16_t every;
  std::uint8_t bits;
  std::size_t samples;
  std::size_t check_every;  // compare every this many steps (1 = every step)
  bool window_cache = false;  // EstimatorConfig::window_cache (must not change a bit)
};

class Harness {
 public:
  explicit Harness(const Case& c)
      : ref_(c.sensors, c.window, c.max_lag, c.bits),
        arena_(BodySchemaEstimator::required_bytes(config(c)) + kArenaAlignment) {
    void* p = arena_.data();
    std::size_t space = arena_.size();
    std::align(kArenaAlignment, BodySchemaEstimator::required_bytes(config(c)), p, space);
    EXPECT_EQ(est_.init(config(c), {static_cast<std::byte*>(p), space}), Status::ok);
    r_.resize(lag_stride(c.max_lag));
  }

  static EstimatorConfig config(const Case& c) {
    EstimatorConfig cfg;
    cfg.sensor_count = c.sensors;
    cfg.window = c.window;
    cfg.max_lag = c.max_lag;
    cfg.every = c.every;
    cfg.adc_bits = c.bits;
    cfg.window_cache = c.window_cache;
    return cfg;
  }

  void push(const std::vector<std::uint16_t>& frame) {
    ref_.push(frame);
    est_.push(frame);
  }

  // All sums of all pairs, bitwise; returns the number of mismatches (0 expected).
  std::size_t compare_sums() {
    est_.sync_all();
    const auto& cov = est_.covariance();
    std::size_t bad = 0;
    const int T = static_cast<int>(ref_.max_lag());
    for (std::size_t j = 1; j < ref_.sensors(); ++j) {
      for (std::size_t i = 0; i < j; ++i) {
        const auto sums = cov.pair_sums(i, j);
        for (int d = -T; d <= T; ++d) {
          if (sums[static_cast<std::size_t>(d + T)] != ref_.cross_sum_truncated(i, j, d)) {
            ++bad;
          }
        }
      }
    }
    for (std::size_t k = 0; k < ref_.sensors(); ++k) {
      const WindowStats s = cov.reference_window(k);
      bad += s.sum != ref_.window_sum(k, ref_.instant());
      bad += s.spread != ref_.variance_numerator(k, ref_.instant());
    }
    return bad;
  }

  // R(d), peak, TDOA and similarity of every pair, bitwise.
  std::size_t compare_correlations() {
    std::size_t bad = 0;
    for (std::size_t j = 1; j < ref_.sensors(); ++j) {
      for (std::size_t i = 0; i < j; ++i) {
        const PairEstimate e = est_.evaluate_now(i, j, r_);
        const auto want = ref_.evaluate(i, j);
        if (e.valid != want.valid) {
          ++bad;
          continue;
        }
        if (!e.valid) continue;
        bad += e.peak != want.peak;
        bad += e.tdoa != want.tdoa;
        bad += e.similarity != want.similarity;
        for (std::size_t l = 0; l < want.r.size(); ++l) {
          bad += r_[l] != want.r[l];
        }
      }
    }
    return bad;
  }

  reference::BatchReference ref_;
  std::vector<std::byte> arena_;
  BodySchemaEstimator est_;
  std::vector<float> r_;
};

class LagCovarianceProperty : public ::testing::TestWithParam<Case> {};

TEST_P(LagCovarianceProperty, SumsAndCorrelationsEqualBatchRecomputation) {
  const Case c = GetParam();
  Harness h(c);
  test::ExtremeStream stream(c.sensors, c.bits, 0xB0D1 + c.window);
  std::vector<std::uint16_t> frame;
  std::size_t sum_mismatches = 0;
  std::size_t r_mismatches = 0;
  std::size_t checks = 0;
  for (std::size_t s = 0; s < c.samples; ++s) {
    stream.next(frame);
    h.push(frame);
    if (s % c.check_every == 0) {
      sum_mismatches += h.compare_sums();
      if (h.ref_.ready()) {
        r_mismatches += h.compare_correlations();
        ++checks;
      }
    }
    ASSERT_EQ(sum_mismatches, 0U) << "sums diverge at sample " << s;
    ASSERT_EQ(r_mismatches, 0U) << "R diverges at sample " << s;
  }
  EXPECT_GT(checks, 0U);
}

INSTANTIATE_TEST_SUITE_P(
    Configurations, LagCovarianceProperty,
    ::testing::Values(
        // 10^6 samples checked at every step on a small body.
        Case{3, 8, 4, 3, 12, 1'000'000, 1},
        // Longest window 12-bit codes allow: sums at the edge of int32.
        Case{2, 511, 5, 10, 12, 100'000, 1},
        // 10-bit codes, K larger than the number of pairs.
        Case{4, 30, 10, 16, 10, 50'000, 1},
        // The paper's configurations (Tables 1 and 2).
        Case{12, 60, 90, 10, 12, 4'000, 3},
        Case{12, 80, 200, 10, 12, 3'000, 37},
        Case{20, 80, 120, 10, 12, 2'000, 97},
        // The window cache (partner statistics read from per-sensor rings). At n = 20 a
        // slice's runs of pairs sharing a partner reach kShiftedRun, so the AVX-512
        // shifted rows are built too; at n <= 12 they never are.
        Case{3, 8, 4, 3, 12, 200'000, 1, true},
        Case{5, 30, 10, 16, 10, 50'000, 1, true},
        Case{12, 60, 90, 10, 12, 4'000, 3, true},
        Case{20, 80, 120, 10, 12, 2'000, 23, true}),
    [](const ::testing::TestParamInfo<Case>& info) {
      const Case& c = info.param;
      return "n" + std::to_string(c.sensors) + "_w" + std::to_string(c.window) + "_T" +
             std::to_string(c.max_lag) + "_K" + std::to_string(c.every) + "_b" +
             std::to_string(c.bits) + (c.window_cache ? "_cache" : "");
    });

TEST(LagCovariance, LazyScheduleMatchesEveryStepSync) {
  // The estimator's own schedule (each pair caught up once per K samples) must reach
  // the same sums as syncing every pair at every step.
  const Case c{6, 20, 15, 7, 12, 3'000, 1};
  Harness lazy(c);
  Harness eager(c);
  test::ExtremeStream stream(c.sensors, c.bits, 77);
  std::vector<std::uint16_t> frame;
  for (std::size_t s = 0; s < c.samples; ++s) {
    stream.next(frame);
    lazy.est_.push(frame);
    eager.est_.push(frame);
    eager.est_.sync_all();
  }
  lazy.est_.sync_all();
  for (std::size_t j = 1; j < c.sensors; ++j) {
    for (std::size_t i = 0; i < j; ++i) {
      const auto a = lazy.est_.covariance().pair_sums(i, j);
      const auto b = eager.est_.covariance().pair_sums(i, j);
      ASSERT_TRUE(std::equal(a.begin(), a.end(), b.begin())) << i << "," << j;
    }
  }
}

TEST(LagCovariance, FlatSensorGivesNoEstimateAndNoNaN) {
  const Case c{3, 16, 6, 2, 12, 0, 1};
  Harness h(c);
  std::vector<std::uint16_t> frame(3);
  const auto noise = test::band_limited_noise(400, 0.8, 5);
  for (std::size_t s = 0; s < noise.size(); ++s) {
    frame[0] = test::to_code(2000 + 300 * noise[s]);
    frame[1] = 1234;  // dead sensor: constant code
    frame[2] = test::to_code(2000 - 300 * noise[s]);
    h.push(frame);
  }
  std::vector<float> r(lag_stride(c.max_lag));
  EXPECT_FALSE(h.est_.evaluate_now(0, 1, r).valid);
  EXPECT_FALSE(h.est_.evaluate_now(1, 2, r).valid);
  const PairEstimate ok = h.est_.evaluate_now(0, 2, r);
  ASSERT_TRUE(ok.valid);
  EXPECT_LT(ok.peak, 1.0001f);
  EXPECT_GT(h.est_.counters().skipped_flat, 0U);
  for (std::size_t i = 0; i < 3; ++i) {
    for (std::size_t j = 0; j < 3; ++j) {
      EXPECT_EQ(h.est_.distance(i, j), h.est_.distance(i, j)) << "NaN in F-hat";
      if (i != j && (i == 1 || j == 1)) {
        EXPECT_EQ(h.est_.distance(i, j), 0.0f) << "a dead sensor's pairs must not update";
      }
    }
  }
}

}  // namespace
}  // namespace bodyschema::dsp
