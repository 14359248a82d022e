// Confident TDOA (dsp/tdoa_confidence.hpp): ambiguous peaks, sub-sample position,
// confidence, the weighted distance and its completion through the graph (MDS-MAP).
#include "dsp/tdoa_confidence.hpp"

#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <cstddef>
#include <vector>

#include "dsp/incremental_map.hpp"

namespace bodyschema::dsp {
namespace {

constexpr std::size_t kT = 50;
constexpr std::size_t kLags = 2 * kT + 1;

// A curve of Gaussian bumps (centre d, height, width in lags) on a floor.
std::vector<float> bumps(std::initializer_list<std::array<double, 3>> peaks, double floor = 0.0) {
  std::vector<float> r(kLags);
  for (std::size_t l = 0; l < kLags; ++l) {
    const double d = static_cast<double>(l) - static_cast<double>(kT);
    double v = floor;
    for (const auto& p : peaks) v += p[1] * std::exp(-0.5 * (d - p[0]) * (d - p[0]) / (p[2] * p[2]));
    r[l] = static_cast<float>(v);
  }
  return r;
}

std::size_t argmax(const std::vector<float>& r) {
  std::size_t best = 0;
  for (std::size_t l = 1; l < r.size(); ++l) best = r[l] > r[best] ? l : best;
  return best;
}

TEST(AssessPeak, OnePeakIsNotAmbiguousAndItsSubSamplePositionIsFound) {
  // A parabola is fitted exactly: R(d) = 0.9 - (d - 7.3)^2 / 400 has its top at 7.3.
  std::vector<float> r(kLags);
  for (std::size_t l = 0; l < kLags; ++l) {
    const double d = static_cast<double>(l) - static_cast<double>(kT);
    r[l] = static_cast<float>(0.9 - (d - 7.3) * (d - 7.3) / 400.0);
  }
  const PeakAssessment a = assess_peak(r, argmax(r), kAmbiguityDip, kAmbiguityRatio);
  EXPECT_FALSE(a.ambiguous);
  EXPECT_TRUE(a.interior);
  EXPECT_EQ(a.lag, kT + 7);
  EXPECT_NEAR(a.offset, 0.3f, 1e-3f);
}

TEST(AssessPeak, TwoNearEqualSeparatedPeaksAreAmbiguousAndTheOneNearestZeroIsChosen) {
  // Periodic motion: the delay is 12 or 12 - 60 = -48; the maximum is at -48.
  const auto r = bumps({{{-48.0, 0.80, 4.0}}, {{12.0, 0.78, 4.0}}});
  const std::size_t best = argmax(r);
  ASSERT_EQ(best, kT - 48);
  const PeakAssessment a = assess_peak(r, best, kAmbiguityDip, kAmbiguityRatio);
  EXPECT_TRUE(a.ambiguous);
  EXPECT_EQ(a.lag, kT + 12);
  EXPECT_NEAR(a.value, 0.78f, 1e-3f);
}

TEST(AssessPeak, ALowerSecondPeakOrABumpOnTheFlankIsNotAmbiguous) {
  const auto lower = bumps({{{-20.0, 0.80, 4.0}}, {{25.0, 0.50, 4.0}}});
  EXPECT_FALSE(assess_peak(lower, argmax(lower), kAmbiguityDip, kAmbiguityRatio).ambiguous);
  // Two maxima 3 lags apart on one broad hump: R never dips by kAmbiguityDip between them.
  const auto flank = bumps({{{0.0, 0.60, 10.0}}, {{4.0, 0.2, 1.5}}});
  const PeakAssessment a = assess_peak(flank, argmax(flank), kAmbiguityDip, kAmbiguityRatio);
  EXPECT_FALSE(a.ambiguous);
}

// The definition, written directly (O(n^2)): for the fast scan to be checked against.
PeakAssessment reference_assess(const std::vector<float>& r, std::size_t best, float dip,
                                float ratio) {
  PeakAssessment out;
  const std::size_t n = r.size();
  const std::size_t centre = n / 2;
  out.lag = best;
  out.value = r[best];
  const float floor = r[best] > 0.0f ? ratio * r[best] : r[best];
  auto from_zero = [&](std::size_t l) { return l > centre ? l - centre : centre - l; };
  for (std::size_t m = 1; m + 1 < n; ++m) {
    if (m == best || r[m] < floor || !(r[m] >= r[m - 1] && r[m] > r[m + 1])) continue;
    float valley = r[m];
    for (std::size_t l = (m < best ? m : best + 1); l <= (m < best ? best - 1 : m); ++l)
      valley = r[l] < valley ? r[l] : valley;
    if (r[m] - valley < dip) continue;
    out.ambiguous = true;
    if (from_zero(m) < from_zero(out.lag) || (from_zero(m) == from_zero(out.lag) && m < out.lag)) {
      out.lag = m;
      out.value = r[m];
    }
  }
  return out;
}

TEST(AssessPeak, AgreesWithTheDefinitionOnRandomCurves) {
  std::uint64_t state = 12345;
  auto uniform = [&state] {
    state = state * 6364136223846793005ULL + 1442695040888963407ULL;
    return static_cast<double>(state >> 11) / 9007199254740992.0;
  };
  int ambiguous = 0;
  for (int trial = 0; trial < 3000; ++trial) {
    // Smoothed random walks and sums of periodic bumps, 2T + 1 = 101 lags.
    std::vector<float> r(kLags);
    double x = 0.0, v = 0.0;
    const double period = 15.0 + 60.0 * uniform();
    const double mix = uniform();
    for (std::size_t l = 0; l < kLags; ++l) {
      v = 0.8 * v + (uniform() - 0.5) * 0.2;
      x += v;
      const double wave = std::cos(6.283185307 * static_cast<double>(l) / period);
      r[l] = static_cast<float>(mix * wave + (1.0 - mix) * std::tanh(x));
    }
    const std::size_t best = argmax(r);
    const PeakAssessment a = assess_peak(r, best, kAmbiguityDip, kAmbiguityRatio);
    const PeakAssessment b = reference_assess(r, best, kAmbiguityDip, kAmbiguityRatio);
    ASSERT_EQ(a.ambiguous, b.ambiguous) << trial;
    ASSERT_EQ(a.lag, b.lag) << trial;
    ASSERT_EQ(a.value, b.value) << trial;
    ambiguous += a.ambiguous ? 1 : 0;
  }
  // Both kinds were exercised.
  EXPECT_GT(ambiguous, 300);
  EXPECT_LT(ambiguous, 2700);
}

TEST(AssessPeak, AMaximumOnTheEdgeIsNotInterior) {
  std::vector<float> r(kLags);
  for (std::size_t l = 0; l < kLags; ++l) r[l] = static_cast<float>(l) / static_cast<float>(kLags);
  const PeakAssessment a = assess_peak(r, kLags - 1, kAmbiguityDip, kAmbiguityRatio);
  EXPECT_FALSE(a.interior);
  EXPECT_EQ(a.offset, 0.0f);
}

TEST(ConfidentTdoa, ConfidenceIsTheProminenceOverTheMeanAndAmbiguityCostsAFactor) {
  const auto one = bumps({{{-9.0, 0.7, 3.0}}}, 0.1);
  float mean = 0.0f;
  for (const float v : one) mean += v;
  mean /= static_cast<float>(one.size());
  const ConfidentTdoa t = confident_tdoa(one, static_cast<std::int16_t>(-9), mean);
  EXPECT_EQ(t.lag, -9);
  EXPECT_FALSE(t.ambiguous);
  EXPECT_NEAR(t.confidence, 0.8f - mean, 1e-3f);
  EXPECT_NEAR(t.magnitude, 9.0f, 1e-3f);

  const auto two = bumps({{{-48.0, 0.80, 4.0}}, {{12.0, 0.78, 4.0}}});
  const ConfidentTdoa u = confident_tdoa(two, static_cast<std::int16_t>(-48), 0.05f);
  EXPECT_TRUE(u.ambiguous);
  EXPECT_EQ(u.lag, 12);
  EXPECT_NEAR(u.confidence, kAmbiguityWeight * (0.78f - 0.05f), 1e-3f);

  // A flat curve (peak at its mean) carries no evidence.
  const std::vector<float> flat(kLags, 0.3f);
  EXPECT_EQ(confident_tdoa(flat, 0, 0.3f).confidence, 0.0f);
}

struct Distances {
  alignas(kArenaAlignment) std::array<std::byte, 4096> memory{};
  Arena arena{std::span<std::byte>(memory)};
  ConfidentDistance d;
  explicit Distances(std::size_t n, float rate) { EXPECT_TRUE(d.init(n, rate, arena)); }
};

TEST(ConfidentDistance, WithFullConfidenceItIsEquationSevenRescaled) {
  // Eq. 7 from F(0) = 0 and the confident form differ by 1 - (1 - lambda)^k, the same
  // for every pair: MDS sees the same map.
  Distances c(3, 0.01f);
  IncrementalMap map;
  alignas(kArenaAlignment) std::array<std::byte, 1024> memory{};
  Arena arena{std::span<std::byte>(memory)};
  ASSERT_TRUE(map.init(3, 0.01f, 0.0f, 0.0f, arena));
  double scale = 1.0;
  for (int k = 1; k <= 300; ++k) {
    const auto tdoa = static_cast<std::int16_t>((k * 7) % 23 - 11);
    map.update(0, 1, tdoa, 0.0f);
    const float d = c.d.update(0, 1, static_cast<float>(tdoa < 0 ? -tdoa : tdoa), 1.0f);
    scale *= 0.99;
    EXPECT_NEAR(d * (1.0 - scale), map.distance(0, 1), 1e-4 * (1.0 + d)) << k;
  }
}

TEST(ConfidentDistance, LowConfidenceReadingsCountLessAndNoPairIsPulledTowardZero) {
  Distances c(3, 0.001f);
  for (int k = 0; k < 50; ++k) {
    c.d.update(0, 1, 10.0f, 1.0f);   // confident: 10
    c.d.update(0, 1, 40.0f, 0.1f);   // hardly: 40
    c.d.update(1, 2, 30.0f, 0.05f);  // a pair seen only with low confidence
  }
  EXPECT_NEAR(c.d.distance(0, 1), (10.0f + 0.1f * 40.0f) / 1.1f, 0.05f);
  EXPECT_NEAR(c.d.distance(2, 1), 30.0f, 1e-3f);  // its own mean, not shrunk
  EXPECT_EQ(c.d.distance(0, 2), 0.0f);
  EXPECT_EQ(c.d.evidence(0, 2), 0.0f);
  EXPECT_GT(c.d.evidence(0, 1), c.d.evidence(1, 2));
  // c <= 0 changes nothing.
  const float before = c.d.distance(0, 1);
  EXPECT_EQ(c.d.update(0, 1, 90.0f, 0.0f), before);
}

TEST(ConfidentDistance, PairsWithoutEvidenceAreCompletedByTheShortestPath) {
  // A chain 0 - 1 - 2 - 3 (4 apart each) plus 0 - 3 directly at 9; 0-2 and 1-3 unseen.
  Distances c(5, 0.5f);
  c.d.update(0, 1, 4.0f, 1.0f);
  c.d.update(1, 2, 4.0f, 1.0f);
  c.d.update(2, 3, 4.0f, 1.0f);
  c.d.update(0, 3, 9.0f, 1.0f);  // sensor 4 is linked to nobody
  std::vector<float> m(25, -1.0f);
  const std::size_t done = c.d.complete(m);
  EXPECT_EQ(done, 10U - 4U);
  EXPECT_FLOAT_EQ(m[0 * 5 + 2], 8.0f);
  EXPECT_FLOAT_EQ(m[2 * 5 + 0], 8.0f);
  EXPECT_FLOAT_EQ(m[1 * 5 + 3], 8.0f);
  EXPECT_FLOAT_EQ(m[0 * 5 + 4], 9.0f);  // no path: the largest distance
  EXPECT_EQ(m[0 * 5 + 1], -1.0f);       // pairs with evidence are not written
  EXPECT_EQ(m[0 * 5 + 3], -1.0f);

  // Every pair seen: nothing to do, nothing written.
  Distances full(3, 0.5f);
  full.d.update(0, 1, 1.0f, 1.0f);
  full.d.update(0, 2, 1.0f, 1.0f);
  full.d.update(1, 2, 1.0f, 1.0f);
  std::vector<float> n(9, -1.0f);
  EXPECT_EQ(full.d.complete(n), 0U);
  for (const float v : n) EXPECT_EQ(v, -1.0f);
}

}  // namespace
}  // namespace bodyschema::dsp
