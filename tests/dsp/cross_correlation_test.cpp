// TDOA: delayed copies of a band-limited signal give the exact lag for every pair,
// with the documented sign (tdoa_ij = delay_i - delay_j: positive when j saw it first).
#include "dsp/cross_correlation.hpp"

#include <gtest/gtest.h>

#include <memory>
#include <vector>

#include "dsp/body_schema_estimator.hpp"
#include "support/signals.hpp"

namespace bodyschema::dsp {
namespace {

struct OwnedEstimator {
  explicit OwnedEstimator(const EstimatorConfig& c)
      : storage(std::make_unique<std::byte[]>(BodySchemaEstimator::required_bytes(c) + 64)) {
    auto* p = storage.get();
    auto offset = (kArenaAlignment - reinterpret_cast<std::uintptr_t>(p) % kArenaAlignment) %
                  kArenaAlignment;
    status = est.init(c, {p + offset, BodySchemaEstimator::required_bytes(c)});
  }
  std::unique_ptr<std::byte[]> storage;
  BodySchemaEstimator est;
  Status status;
};

TEST(CrossCorrelation, DelayedBandLimitedSignalsGiveExactTdoaWithDocumentedSign) {
  const std::vector<int> delay = {0, 3, 7, 12, 18, 5, 25, 1};
  EstimatorConfig c;
  c.sensor_count = static_cast<std::uint16_t>(delay.size());
  c.window = 60;
  c.max_lag = 30;
  c.every = 10;
  OwnedEstimator o(c);
  ASSERT_EQ(o.status, Status::ok);

  const std::size_t steps = 4000;
  const auto base = test::band_limited_noise(steps + 64, 0.85, 11);
  std::mt19937_64 rng(12);
  std::vector<std::uint16_t> frame(delay.size());
  std::vector<float> r(lag_stride(c.max_lag));
  std::size_t checked = 0;
  for (std::size_t s = 0; s < steps; ++s) {
    for (std::size_t k = 0; k < delay.size(); ++k) {
      const double noise = static_cast<double>(static_cast<int>(rng() % 21) - 10);  // +-10 codes
      frame[k] = test::to_code(2048.0 + 600.0 * base[s + 40 - static_cast<std::size_t>(delay[k])] + noise);
    }
    o.est.push(frame);
    if (o.est.ready() && s % 250 == 0) {
      o.est.sync_all();
      for (std::size_t j = 1; j < delay.size(); ++j) {
        for (std::size_t i = 0; i < j; ++i) {
          const PairEstimate e = o.est.evaluate_now(i, j, r);
          ASSERT_TRUE(e.valid);
          EXPECT_EQ(e.tdoa, delay[i] - delay[j]) << "pair " << i << "," << j << " at " << s;
          EXPECT_GT(e.peak, 0.9f);
          ++checked;
        }
      }
    }
  }
  EXPECT_GT(checked, 300U);
  // The schedule's own evaluations agree: F-hat holds |delay_i - delay_j| times the
  // running-mean factor, which differs between pairs only by the one evaluation a
  // pair may be ahead in the current round (well under 1 %).
  const float scale = o.est.distance(0, 2) / 7.0f;
  for (std::size_t j = 1; j < delay.size(); ++j) {
    for (std::size_t i = 0; i < j; ++i) {
      EXPECT_NEAR(o.est.distance(i, j) / static_cast<float>(std::abs(delay[i] - delay[j])), scale,
                  0.01f * scale);
      EXPECT_EQ(o.est.last_tdoa(i, j), delay[i] - delay[j]);
      EXPECT_EQ(o.est.last_tdoa(j, i), delay[j] - delay[i]);
    }
  }
}

TEST(CrossCorrelation, TiesGoToTheSmallestLagThenTheNegativeOne) {
  // Hand-built sums with a flat correlation: every lag ties, so the lag is 0; remove the
  // centre and the tie is between -1 and +1, which resolves to -1.
  const std::size_t T = 3, w = 4;
  std::vector<std::int32_t> sums(2 * T + 1, 8);
  WindowStats ref{0, 0, 64, inverse_spread(64)};
  std::vector<std::int32_t> sj(2 * T + 1, 0);
  std::vector<float> inv(2 * T + 1, inverse_spread(64));
  PartnerWindow partner;
  partner.has_statistics = true;
  partner.sums = sj;
  partner.inv_sd = inv;
  std::vector<float> r(lag_stride(T));
  EXPECT_EQ(correlate(sums, ref, partner, w, T, r).tdoa, 0);
  sums[T] = 0;
  EXPECT_EQ(correlate(sums, ref, partner, w, T, r).tdoa, -1);
  sums[T - 1] = 0;
  EXPECT_EQ(correlate(sums, ref, partner, w, T, r).tdoa, 1);
  sums[T + 1] = 0;
  sums[T + 3] = 9;
  const PairEstimate e = correlate(sums, ref, partner, w, T, r);
  EXPECT_EQ(e.tdoa, 3);
  EXPECT_FLOAT_EQ(e.peak, 9.0f * 4.0f / 64.0f);
}

TEST(CrossCorrelation, LagMeanIsTheEquationEightMean) {
  std::vector<float> r(181);
  double exact = 0.0;
  for (std::size_t l = 0; l < r.size(); ++l) {
    r[l] = static_cast<float>(l % 13) / 13.0f - 0.4f;
    exact += r[l];
  }
  EXPECT_NEAR(lag_mean(r), exact / 181.0, 1e-6);
}

}  // namespace
}  // namespace bodyschema::dsp
