// ConfidentDistance (dsp/confident_distance.hpp): ambiguous peaks, sub-sample position,
// confidence, the weighted distance, its censoring (a body larger than T) and its
// completion through the graph (MDS-MAP).
#include "dsp/confident_distance.hpp"
#include "../../dsp/src/peak_kernels.hpp"

#include <gtest/gtest.h>

#include <cstring>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <utility>
#include <vector>

#include "dsp/body_schema_estimator.hpp"
#include "dsp/incremental_map.hpp"
#include "support/signals.hpp"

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
  EXPECT_EQ(a.index, kT + 7);
  EXPECT_NEAR(a.offset_lags, 0.3f, 1e-3f);
}

TEST(AssessPeak, TwoNearEqualSeparatedPeaksAreAmbiguousAndTheOneNearestZeroIsChosen) {
  // Periodic motion: the delay is 12 or 12 - 60 = -48; the maximum is at -48.
  const auto r = bumps({{{-48.0, 0.80, 4.0}}, {{12.0, 0.79, 4.0}}});
  const std::size_t best = argmax(r);
  ASSERT_EQ(best, kT - 48);
  const PeakAssessment a = assess_peak(r, best, kAmbiguityDip, kAmbiguityRatio);
  EXPECT_TRUE(a.ambiguous);
  EXPECT_EQ(a.index, kT + 12);
  EXPECT_NEAR(a.value, 0.79f, 1e-3f);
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
  out.index = best;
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
    if (from_zero(m) < from_zero(out.index) ||
        (from_zero(m) == from_zero(out.index) && m < out.index)) {
      out.index = m;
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
  // T = 1, 2, 4, 8 (block edges), 50 and 200.
  for (const std::size_t lags : {3U, 5U, 9U, 17U, 101U, 401U}) {
    int ambiguous = 0;
    for (int trial = 0; trial < 1500; ++trial) {
      // Smoothed random walks mixed with periodic waves.
      std::vector<float> r(lags);
      double x = 0.0, v = 0.0;
      const double period = (3.0 + 0.7 * static_cast<double>(lags)) * (0.2 + uniform());
      const double mix = uniform();
      for (std::size_t l = 0; l < lags; ++l) {
        v = 0.8 * v + (uniform() - 0.5) * 0.2;
        x += v;
        const double wave = std::cos(6.283185307 * static_cast<double>(l) / period);
        r[l] = static_cast<float>(mix * wave + (1.0 - mix) * std::tanh(x));
      }
      const std::size_t best = argmax(r);
      for (const float ratio : {kAmbiguityRatio, 0.8f}) {
        const PeakAssessment a = assess_peak(r, best, kAmbiguityDip, ratio);
        const PeakAssessment b = reference_assess(r, best, kAmbiguityDip, ratio);
        ASSERT_EQ(a.ambiguous, b.ambiguous) << lags << " " << trial;
        ASSERT_EQ(a.index, b.index) << lags << " " << trial;
        ASSERT_EQ(a.value, b.value) << lags << " " << trial;
        ambiguous += a.ambiguous ? 1 : 0;
      }
    }
    if (lags >= 17) {  // both kinds were exercised
      EXPECT_GT(ambiguous, 100) << lags;
      EXPECT_LT(ambiguous, 2900) << lags;
    }
  }
}

// The AVX2 variant (x86-64) against the scalar definition, every field bit for bit, on
// smooth curves, quantised ones (plateaus and exact ties) and constant ones, at the lags
// of the scenarios and at the largest T.
TEST(AssessPeak, TheVectorVariantIsTheScalarOneBitForBit) {
  if (detail::detected_isa() < detail::Isa::avx2) {
    GTEST_SKIP() << "this processor has no AVX2: only the scalar assess_peak runs";
  }
  std::uint64_t state = 777;
  auto uniform = [&state] {
    state = state * 6364136223846793005ULL + 1442695040888963407ULL;
    return static_cast<double>(state >> 11) / 9007199254740992.0;
  };
  int ambiguous = 0, moved = 0;
  for (const std::size_t lags : {16U, 17U, 63U, 64U, 65U, 66U, 72U, 121U, 181U, 241U, 401U, 2049U}) {
    for (int trial = 0; trial < 600; ++trial) {
      std::vector<float> r(lags);
      double x = 0.0, v = 0.0;
      const double period = (3.0 + 0.3 * static_cast<double>(lags)) * (0.05 + uniform());
      const double mix = uniform();
      const int levels = trial % 3 == 0 ? 3 + trial % 7 : 0;  // quantised: plateaus, ties
      for (std::size_t l = 0; l < lags; ++l) {
        v = 0.8 * v + (uniform() - 0.5) * 0.2;
        x += v;
        const double wave = std::cos(6.283185307 * static_cast<double>(l) / period);
        double y = mix * wave + (1.0 - mix) * std::tanh(x);
        if (levels > 0) y = std::round(y * levels) / levels;
        r[l] = trial % 50 == 7 ? 0.25f : static_cast<float>(y);  // some constant curves
        if (trial % 5 == 1) r[l] -= 1.5f;                        // all below zero
        if (trial % 50 == 11) r[l] = l % 3 == 0 ? -0.0f : 0.0f;  // zeros of both signs
      }
      // The first maximum; the maximum nearest the centre (the estimator's tie rule); the
      // ends; and a lag that is not the maximum.
      std::size_t nearest = argmax(r);
      for (std::size_t l = 0; l < lags; ++l) {
        const auto dist = [&](std::size_t x) { return x > lags / 2 ? x - lags / 2 : lags / 2 - x; };
        if (r[l] == r[nearest] && dist(l) < dist(nearest)) nearest = l;
      }
      const std::size_t bests[] = {argmax(r), nearest, 0, lags - 1, (lags / 3 + trial) % lags};
      for (const std::size_t best : bests) {
        for (const float ratio : {kAmbiguityRatio, 0.8f, 0.5f}) {
          for (const float dip : {kAmbiguityDip, 0.0f, 0.3f}) {
            const PeakAssessment a = detail::assess_peak_avx2_for_test(r, best, dip, ratio);
            const PeakAssessment b = detail::assess_peak_scalar(r, best, dip, ratio);
            ASSERT_EQ(a.ambiguous, b.ambiguous) << lags << " " << trial << " " << best;
            ASSERT_EQ(a.index, b.index) << lags << " " << trial << " " << best;
            ASSERT_EQ(a.interior, b.interior) << lags << " " << trial << " " << best;
            ASSERT_EQ(std::memcmp(&a.value, &b.value, sizeof(float)), 0) << lags << " " << trial;
            ASSERT_EQ(std::memcmp(&a.offset_lags, &b.offset_lags, sizeof(float)), 0)
                << lags << " " << trial;
            ambiguous += a.ambiguous ? 1 : 0;
            moved += a.index != best ? 1 : 0;
          }
        }
      }
    }
  }
  // Both outcomes, and peaks other than the maximum chosen, were exercised.
  EXPECT_GT(ambiguous, 1000);
  EXPECT_GT(moved, 500);
}

TEST(AssessPeak, BadInputGivesNoEvidence) {
  const auto one = bumps({{{-9.0, 0.7, 3.0}}}, 0.1);
  // The argmax out of [-T, T], or a curve shorter than 2T + 1: confidence 0.
  EXPECT_EQ(confident_tdoa(one, kT, static_cast<std::int16_t>(kT + 1), 0.0f, 1.0f).confidence, 0.0f);
  EXPECT_EQ(confident_tdoa(one, kT, static_cast<std::int16_t>(-static_cast<int>(kT) - 1), 0.0f, 1.0f)
                .confidence,
            0.0f);
  EXPECT_EQ(confident_tdoa(std::span<const float>(one).first(kLags - 1), kT, 0, 0.0f, 1.0f).confidence,
            0.0f);
  // A longer buffer (the padded scratch) is read only up to 2T + 1.
  std::vector<float> padded = one;
  padded.resize(kLags + 7, 5.0f);
  EXPECT_EQ(confident_tdoa(padded, kT, -9, 0.1f, 1.0f).lag, -9);
  // One lag: its value, no neighbours.
  const std::vector<float> single{-0.4f};
  const PeakAssessment a = assess_peak(single, 0, kAmbiguityDip, kAmbiguityRatio);
  EXPECT_EQ(a.value, -0.4f);
  EXPECT_FALSE(a.interior);
}

TEST(AssessPeak, AMaximumOnTheEdgeIsNotInterior) {
  std::vector<float> r(kLags);
  for (std::size_t l = 0; l < kLags; ++l) r[l] = static_cast<float>(l) / static_cast<float>(kLags);
  const PeakAssessment a = assess_peak(r, kLags - 1, kAmbiguityDip, kAmbiguityRatio);
  EXPECT_FALSE(a.interior);
  EXPECT_EQ(a.offset_lags, 0.0f);
}

TEST(ConfidentTdoa, ConfidenceIsTheProminenceOverTheMeanAndAmbiguityCostsAFactor) {
  // full_prominence 1: the confidence is the prominence itself.
  const auto one = bumps({{{-9.0, 0.7, 3.0}}}, 0.1);
  float mean = 0.0f;
  for (const float v : one) mean += v;
  mean /= static_cast<float>(one.size());
  const ConfidentTdoa t = confident_tdoa(one, kT, static_cast<std::int16_t>(-9), mean, 1.0f);
  EXPECT_EQ(t.lag, -9);
  EXPECT_FALSE(t.ambiguous);
  EXPECT_NEAR(t.confidence, 0.8f - mean, 1e-3f);
  EXPECT_NEAR(t.magnitude_lags, 9.0f, 1e-3f);

  const auto two = bumps({{{-48.0, 0.80, 4.0}}, {{12.0, 0.79, 4.0}}});
  const ConfidentTdoa u = confident_tdoa(two, kT, static_cast<std::int16_t>(-48), 0.05f, 1.0f);
  EXPECT_TRUE(u.ambiguous);
  EXPECT_EQ(u.lag, 12);
  EXPECT_NEAR(u.confidence, kAmbiguityWeight * (0.79f - 0.05f), 1e-3f);

  // A flat curve (peak at its mean) carries no evidence.
  const std::vector<float> flat(kLags, 0.3f);
  EXPECT_EQ(confident_tdoa(flat, kT, 0, 0.3f, 1.0f).confidence, 0.0f);
}

TEST(ConfidentTdoa, ConfidenceSaturatesAtTwoStandardErrorsOfTheWindow) {
  // 2 / sqrt(w): 0.25 at w = 64, 0.2 at w = 100.
  EXPECT_FLOAT_EQ(full_confidence_prominence(64), 0.25f);
  EXPECT_FLOAT_EQ(full_confidence_prominence(100), 0.2f);
  const auto one = bumps({{{-9.0, 0.7, 3.0}}}, 0.1);  // peak 0.8
  // Prominence 0.1 of a full 0.2: half; 0.3 and more: 1; none: 0.
  EXPECT_NEAR(confident_tdoa(one, kT, -9, 0.7f, 0.2f).confidence, 0.5f, 1e-4f);
  EXPECT_EQ(confident_tdoa(one, kT, -9, 0.5f, 0.2f).confidence, 1.0f);
  EXPECT_EQ(confident_tdoa(one, kT, -9, 0.8f, 0.2f).confidence, 0.0f);
  // The edge weight (censoring evidence) keeps the prominence scale.
  EXPECT_NEAR(confident_tdoa(one, kT, -9, 0.7f, 0.2f).edge_weight, 0.1f, 1e-4f);
  EXPECT_NEAR(confident_tdoa(one, kT, -9, 0.5f, 0.2f).edge_weight, 0.3f, 1e-4f);
  // Ambiguity still costs its factor after the scaling.
  const auto two = bumps({{{-48.0, 0.80, 4.0}}, {{12.0, 0.79, 4.0}}});
  EXPECT_NEAR(confident_tdoa(two, kT, -48, 0.05f, 0.2f).confidence, kAmbiguityWeight, 1e-4f);
}

ConfidentTdoa at(float magnitude, float confidence) {
  ConfidentTdoa t;
  t.magnitude_lags = magnitude;
  t.confidence = confidence;
  t.edge_weight = confidence;
  return t;
}

// A reading of full confidence whose peak was (or was not) at d = +-T.
ConfidentTdoa edge(float magnitude, bool at_edge) {
  ConfidentTdoa t = at(magnitude, 1.0f);
  t.at_edge = at_edge;
  return t;
}

struct Distances {
  alignas(kArenaAlignment) std::array<std::byte, 4096> memory{};
  Arena arena{std::span<std::byte>(memory)};
  ConfidentDistance d;
  explicit Distances(std::size_t n, float rate) { EXPECT_TRUE(d.init(n, rate, arena)); }
};

// The n x n matrix of the pairs' D_ij, as the estimator hands it to complete().
std::vector<float> distance_matrix(const ConfidentDistance& d, std::size_t n) {
  std::vector<float> m(n * n, 0.0f);
  for (std::size_t i = 0; i < n; ++i)
    for (std::size_t j = 0; j < n; ++j) m[i * n + j] = i == j ? 0.0f : d.distance(i, j);
  return m;
}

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
    const float d = c.d.fold(0, 1, at(static_cast<float>(tdoa < 0 ? -tdoa : tdoa), 1.0f));
    scale *= 0.99;
    EXPECT_NEAR(d * (1.0 - scale), map.distance(0, 1), 1e-4 * (1.0 + d)) << k;
  }
}

TEST(ConfidentDistance, LowConfidenceReadingsCountLessAndNoPairIsPulledTowardZero) {
  Distances c(3, 0.001f);
  for (int k = 0; k < 50; ++k) {
    c.d.fold(0, 1, at(10.0f, 1.0f));   // confident: 10
    c.d.fold(0, 1, at(40.0f, 0.1f));   // hardly: 40
    c.d.fold(1, 2, at(30.0f, 0.05f));  // a pair seen only with low confidence
  }
  EXPECT_NEAR(c.d.distance(0, 1), (10.0f + 0.1f * 40.0f) / 1.1f, 0.05f);
  EXPECT_NEAR(c.d.distance(2, 1), 30.0f, 1e-3f);  // its own mean, not shrunk
  EXPECT_EQ(c.d.distance(0, 2), 0.0f);
  EXPECT_EQ(c.d.evidence(0, 2), 0.0f);
  EXPECT_GT(c.d.evidence(0, 1), c.d.evidence(1, 2));
  // c <= 0 changes nothing.
  const float before = c.d.distance(0, 1);
  EXPECT_EQ(c.d.fold(0, 1, at(90.0f, 0.0f)), before);
}

TEST(ConfidentDistance, PairsWithoutEvidenceAreCompletedByTheShortestPath) {
  // A chain 0 - 1 - 2 - 3 (4 apart each) plus 0 - 3 directly at 9; 0-2 and 1-3 unseen.
  Distances c(5, 0.5f);
  c.d.fold(0, 1, at(4.0f, 1.0f));
  c.d.fold(1, 2, at(4.0f, 1.0f));
  c.d.fold(2, 3, at(4.0f, 1.0f));
  c.d.fold(0, 3, at(9.0f, 1.0f));  // sensor 4 is linked to nobody
  const std::vector<float> m = distance_matrix(c.d, 5);
  const std::uint64_t all = 0x1F;
  const std::span<const float> done = c.d.complete(m, all);
  EXPECT_NE(done.data(), m.data());
  EXPECT_EQ(c.d.completed_count(), 10U - 4U);
  EXPECT_FLOAT_EQ(done[0 * 5 + 2], 8.0f);
  EXPECT_FLOAT_EQ(done[2 * 5 + 0], 8.0f);
  EXPECT_FLOAT_EQ(done[1 * 5 + 3], 8.0f);
  EXPECT_FLOAT_EQ(done[0 * 5 + 4], 9.0f);  // no path: the largest distance
  EXPECT_FLOAT_EQ(done[0 * 5 + 1], 4.0f);  // pairs with evidence keep theirs
  EXPECT_FLOAT_EQ(done[0 * 5 + 3], 9.0f);
  EXPECT_EQ(m[0 * 5 + 2], 0.0f);           // the input is not written

  // Sensor 4 left out of the map (dead): only 0-2 and 1-3 are missing, and sensor 4's
  // entries are passed through.
  const std::span<const float> without = c.d.complete(m, 0x0F);
  EXPECT_EQ(c.d.completed_count(), 6U + 2U);
  EXPECT_FLOAT_EQ(without[0 * 5 + 2], 8.0f);
  EXPECT_EQ(without[0 * 5 + 4], 0.0f);

  // Every pair in the map seen: the input itself, nothing counted.
  Distances full(3, 0.5f);
  full.d.fold(0, 1, at(1.0f, 1.0f));
  full.d.fold(0, 2, at(1.0f, 1.0f));
  full.d.fold(1, 2, at(1.0f, 1.0f));
  std::vector<float> n(9, 1.0f);
  EXPECT_EQ(full.d.complete(n, 0x7).data(), n.data());
  EXPECT_EQ(full.d.completed_count(), 0U);
  // Only sensors 0 and 1 in the map, and their pair seen: nothing to complete either.
  Distances part(3, 0.5f);
  part.d.fold(0, 1, at(1.0f, 1.0f));
  EXPECT_EQ(part.d.complete(n, 0x3).data(), n.data());
}

TEST(ConfidentDistance, ACensoredPairTurnsEdgeHeavyPairsIntoLowerBounds) {
  // A chain 0 - 1 - 2 - 3 seen inside [-T, T] at 5; 0-2 and 1-3 at 9 with 20 % of
  // their weight at the edge; 0-3 saturated at T = 10, 80 % at the edge.
  const float rate = 0.01f;
  Distances c(4, rate);
  for (int k = 0; k < 100; ++k) {
    c.d.fold(0, 1, edge(5.0f, false));
    c.d.fold(1, 2, edge(5.0f, false));
    c.d.fold(2, 3, edge(5.0f, false));
    c.d.fold(0, 2, edge(k % 5 == 0 ? 10.0f : 8.75f, k % 5 == 0));
    c.d.fold(1, 3, edge(k % 5 == 0 ? 10.0f : 8.75f, k % 5 == 0));
    c.d.fold(0, 3, edge(k % 5 == 0 ? 6.0f : 10.0f, k % 5 != 0));
  }
  EXPECT_NEAR(c.d.edge_share(0, 3), 0.8f, 0.02f);
  EXPECT_NEAR(c.d.edge_share(2, 0), 0.2f, 0.02f);
  EXPECT_EQ(c.d.edge_share(0, 1), 0.0f);
  const std::vector<float> m = distance_matrix(c.d, 4);
  const std::span<const float> done = c.d.complete(m, 0xF);
  ASSERT_NE(done.data(), m.data());
  EXPECT_NEAR(done[0 * 4 + 3], 15.0f, 1e-4f);  // its path, longer than its 9.2
  EXPECT_NEAR(done[0 * 4 + 2], 10.0f, 1e-4f);  // a lower bound too, now: 5 + 5
  EXPECT_NEAR(done[1 * 4 + 3], 10.0f, 1e-4f);
  EXPECT_NEAR(done[0 * 4 + 1], 5.0f, 1e-4f);
  EXPECT_EQ(c.d.raised_count(), 3U);
  EXPECT_EQ(c.d.completed_count(), 0U);
  EXPECT_TRUE(c.d.larger_than_lags());

  // Hysteresis: 0-3 falls to about 45 % at the edge (under kCensoredShare, over
  // kCensoredRelease): still a body larger than T; under 40 %: measured again.
  for (int k = 0; k < 90; ++k) c.d.fold(0, 3, edge(9.0f, k % 10 < 3));
  EXPECT_GT(c.d.edge_share(0, 3), kCensoredRelease);
  EXPECT_LT(c.d.edge_share(0, 3), kCensoredShare);
  EXPECT_NE(c.d.complete(m, 0xF).data(), m.data());
  EXPECT_TRUE(c.d.larger_than_lags());
  for (int k = 0; k < 200; ++k) c.d.fold(0, 3, edge(9.0f, k % 10 < 1));
  EXPECT_LT(c.d.edge_share(0, 3), kCensoredRelease);
  EXPECT_EQ(c.d.complete(m, 0xF).data(), m.data());
  EXPECT_FALSE(c.d.larger_than_lags());

  // Without the censored pair (0-3 mostly inside), edge-heavy pairs are measurements:
  // the input itself, as before this rule (I-a, a ring about the size of T).
  Distances ring(4, rate);
  for (int k = 0; k < 100; ++k) {
    ring.d.fold(0, 1, edge(5.0f, false));
    ring.d.fold(1, 2, edge(5.0f, false));
    ring.d.fold(2, 3, edge(5.0f, false));
    ring.d.fold(0, 2, edge(9.0f, k % 5 == 0));
    ring.d.fold(1, 3, edge(9.0f, k % 5 == 0));
    ring.d.fold(0, 3, edge(9.0f, k % 5 < 2));  // 40 %: under kCensoredShare
  }
  EXPECT_EQ(ring.d.complete(m, 0xF).data(), m.data());
  // Too little weight yet (a few evaluations are noise): not censored either.
  Distances early(4, rate);
  for (const auto& p : {std::pair{0, 1}, {1, 2}, {2, 3}, {0, 2}, {1, 3}}) {
    early.d.fold(static_cast<std::size_t>(p.first), static_cast<std::size_t>(p.second), edge(5.0f, false));
  }
  early.d.fold(0, 3, edge(10.0f, true));
  EXPECT_GT(early.d.edge_share(0, 3), 0.99f);
  EXPECT_EQ(early.d.complete(m, 0xF).data(), m.data());
  // A size complete() cannot mask is refused.
  Distances big(2, rate);
  EXPECT_FALSE(big.d.init(65, rate, big.arena));
}

// assess_censoring(): complete()'s first pass alone, which the zero-lag stage consults
// before complete() runs in the same round.

// Bit i * 8 + j: the pair i < j of sensors below 8.
constexpr std::uint64_t pair_bit(std::size_t i, std::size_t j) {
  return std::uint64_t{1} << (i * 8 + j);
}
constexpr std::uint64_t pairs_among(std::size_t sensors) {
  std::uint64_t bits = 0;
  for (std::size_t j = 1; j < sensors; ++j)
    for (std::size_t i = 0; i < j; ++i) bits |= pair_bit(i, j);
  return bits;
}

// Folds `rounds` full-confidence readings inside the lags (at 5) of every pair in `pairs`.
void fold_inside(ConfidentDistance& d, std::size_t n, std::uint64_t pairs, int rounds) {
  for (int k = 0; k < rounds; ++k)
    for (std::size_t j = 1; j < n; ++j)
      for (std::size_t i = 0; i < j; ++i)
        if ((pairs & pair_bit(i, j)) != 0) d.fold(i, j, edge(5.0f, false));
}

TEST(ConfidentDistanceCensoring, APairWhosePeaksSitAtTheLagBoundMakesTheBodyLargerThanT) {
  // Curves whose maximum is at d = +T or d = -T (the delay is beyond T), as
  // confident_tdoa() reads them, against one with its peak inside.
  std::vector<float> rising(kLags);
  for (std::size_t l = 0; l < kLags; ++l)
    rising[l] = 0.9f * static_cast<float>(l) / static_cast<float>(kLags - 1);
  const std::vector<float> falling(rising.rbegin(), rising.rend());
  const float full = full_confidence_prominence(60);
  const ConfidentTdoa plus = confident_tdoa(rising, kT, static_cast<std::int16_t>(kT), 0.45f, full);
  const ConfidentTdoa minus =
      confident_tdoa(falling, kT, static_cast<std::int16_t>(-static_cast<int>(kT)), 0.45f, full);
  const auto one = bumps({{{-9.0, 0.7, 3.0}}}, 0.1);
  const ConfidentTdoa inside = confident_tdoa(one, kT, -9, 0.15f, full);
  ASSERT_TRUE(plus.at_edge && minus.at_edge);
  ASSERT_FALSE(inside.at_edge);
  ASSERT_GT(plus.edge_weight, 0.0f);
  ASSERT_GT(inside.edge_weight, 0.0f);

  const float rate = 0.01f;
  Distances c(4, rate);     // 0-3 at the bound on 4 evaluations of 5
  Distances ring(4, rate);  // 0-3 at the bound on 1 of 5: under kCensoredShare
  for (int k = 0; k < 300; ++k) {
    for (const auto& [i, j] : {std::pair{0U, 1U}, {1U, 2U}, {2U, 3U}, {0U, 2U}, {1U, 3U}}) {
      c.d.fold(i, j, inside);
      ring.d.fold(i, j, inside);
    }
    c.d.fold(0, 3, k % 5 == 0 ? inside : (k % 2 == 0 ? plus : minus));
    ring.d.fold(0, 3, k % 5 == 0 ? plus : inside);
  }
  ASSERT_GT(c.d.edge_share(0, 3), kCensoredShare);
  ASSERT_LT(ring.d.edge_share(0, 3), kCensoredRelease);

  EXPECT_FALSE(c.d.larger_than_lags());  // nothing assessed yet
  const ConfidentDistance::Censoring s = c.d.assess_censoring(0xF);
  EXPECT_TRUE(s.larger_than_lags);
  EXPECT_TRUE(s.decided);
  EXPECT_TRUE(c.d.larger_than_lags());  // set by the assessment, without complete()

  const ConfidentDistance::Censoring r = ring.d.assess_censoring(0xF);
  EXPECT_FALSE(r.larger_than_lags);
  EXPECT_TRUE(r.decided);
  EXPECT_FALSE(ring.d.larger_than_lags());

  // The same censored pair with too little evidence yet: not censored, and undecided.
  Distances early(4, rate);
  fold_inside(early.d, 4, pairs_among(4) & ~pair_bit(0, 3), 100);
  for (int k = 0; k < 3; ++k) early.d.fold(0, 3, plus);
  ASSERT_GT(early.d.edge_share(0, 3), 0.99f);
  const ConfidentDistance::Censoring e = early.d.assess_censoring(0xF);
  EXPECT_FALSE(e.larger_than_lags);
  EXPECT_FALSE(e.decided);
}

TEST(ConfidentDistanceCensoring, UndecidedUntilEveryPairInTheMapHasTheEdgeEvidence) {
  // kCensoredEvidence evaluations' worth of weight is 20 lambda = 0.2 at lambda = 0.01;
  // the weight 1 - 0.99^k of k full-confidence evaluations reaches it at the 23rd
  // (1 - 0.99^22 = 0.198, 1 - 0.99^23 = 0.206).
  const float rate = 0.01f;
  Distances c(4, rate);
  EXPECT_FALSE(c.d.assess_censoring(0xF).decided);  // no evidence at all
  fold_inside(c.d, 4, pairs_among(4) & ~pair_bit(1, 3), 40);
  EXPECT_FALSE(c.d.assess_censoring(0xF).decided);  // 1-3 never evaluated
  // 1-3 read with confidence but no edge weight: a distance, not censoring evidence.
  ConfidentTdoa no_edge = at(7.0f, 1.0f);
  no_edge.edge_weight = 0.0f;
  for (int k = 0; k < 100; ++k) c.d.fold(1, 3, no_edge);
  ASSERT_GT(c.d.evidence(1, 3), 0.5f);
  EXPECT_FALSE(c.d.assess_censoring(0xF).decided);
  for (int k = 1; k <= 30; ++k) {
    c.d.fold(1, 3, edge(7.0f, false));
    const ConfidentDistance::Censoring s = c.d.assess_censoring(0xF);
    EXPECT_EQ(s.decided, k >= 23) << k;
    EXPECT_FALSE(s.larger_than_lags) << k;
  }

  // Above lambda = 0.025 the 20 evaluations' worth is capped at half the weight (else
  // never reached): at lambda = 0.05, 1 - 0.95^13 = 0.487, 1 - 0.95^14 = 0.512.
  Distances fast(2, 0.05f);
  for (int k = 1; k <= 40; ++k) {
    fast.d.fold(0, 1, edge(3.0f, false));
    EXPECT_EQ(fast.d.assess_censoring(0x3).decided, k >= 14) << k;
  }
}

TEST(ConfidentDistanceCensoring, PairsOutsideTheMapAreIgnored) {
  // Sensors 0-3 measured inside the lags; sensor 4 (left out of the map, e.g. dead)
  // first never evaluated, then with its pairs at the bound.
  const float rate = 0.01f;
  Distances c(5, rate);
  fold_inside(c.d, 5, pairs_among(4), 100);
  ConfidentDistance::Censoring s = c.d.assess_censoring(0x0F);
  EXPECT_TRUE(s.decided);
  EXPECT_FALSE(s.larger_than_lags);
  EXPECT_FALSE(c.d.assess_censoring(0x1F).decided);  // in the map, 4's pairs have none
  // Bits past sensor n - 1 name no sensor.
  EXPECT_TRUE(c.d.assess_censoring(~std::uint64_t{0x10}).decided);

  for (int k = 0; k < 100; ++k)
    for (std::size_t i = 0; i < 4; ++i) c.d.fold(i, 4, edge(static_cast<float>(kT), true));
  s = c.d.assess_censoring(0x0F);
  EXPECT_TRUE(s.decided);
  EXPECT_FALSE(s.larger_than_lags);
  s = c.d.assess_censoring(0x1F);
  EXPECT_TRUE(s.decided);
  EXPECT_TRUE(s.larger_than_lags);
  // Sensor 4 out again: none of the map's pairs holds the censoring.
  EXPECT_FALSE(c.d.assess_censoring(0x0F).larger_than_lags);
  // Sensors 0 and 1 alone, their pair measured: decided, not larger than T.
  s = c.d.assess_censoring(0x03);
  EXPECT_TRUE(s.decided);
  EXPECT_FALSE(s.larger_than_lags);
}

TEST(ConfidentDistanceCensoring, AssessingIsIdempotentAndLeavesCompleteUnchanged) {
  // Two objects fed the same readings through censoring (0-3 at the bound 80 % of the
  // time), the hysteresis band (45 %) and release (0 %): one assesses twice before
  // every complete(), the other only completes. Same answers, same matrices, counters.
  const float rate = 0.01f;
  Distances assessed(4, rate);
  Distances plain(4, rate);
  int seen_censored = 0;
  int seen_held = 0;
  int seen_released = 0;
  int evaluation = 0;
  for (int round = 0; round < 100; ++round) {
    const int percent = round < 30 ? 80 : (round < 70 ? 45 : 0);
    for (int k = 0; k < 10; ++k, ++evaluation) {
      const bool at_bound = evaluation % 20 < percent / 5;
      for (Distances* c : {&assessed, &plain}) {
        fold_inside(c->d, 4, pairs_among(4) & ~pair_bit(0, 3), 1);
        c->d.fold(0, 3, edge(at_bound ? 10.0f : 9.0f, at_bound));
      }
    }
    const std::vector<float> m = distance_matrix(plain.d, 4);
    ASSERT_EQ(distance_matrix(assessed.d, 4), m);
    const ConfidentDistance::Censoring first = assessed.d.assess_censoring(0xF);
    const ConfidentDistance::Censoring second = assessed.d.assess_censoring(0xF);
    EXPECT_EQ(first.larger_than_lags, second.larger_than_lags) << round;
    EXPECT_EQ(first.decided, second.decided) << round;
    const std::span<const float> a = assessed.d.complete(m, 0xF);
    const std::span<const float> b = plain.d.complete(m, 0xF);
    EXPECT_EQ(a.data() == m.data(), b.data() == m.data()) << round;
    EXPECT_TRUE(std::equal(a.begin(), a.end(), b.begin(), b.end())) << round;
    EXPECT_EQ(assessed.d.larger_than_lags(), plain.d.larger_than_lags()) << round;
    EXPECT_EQ(first.larger_than_lags, plain.d.larger_than_lags()) << round;  // foretold
    EXPECT_EQ(assessed.d.raised_count(), plain.d.raised_count()) << round;
    EXPECT_EQ(assessed.d.completed_count(), plain.d.completed_count()) << round;
    // complete() found what the assessment did: assessing after it changes nothing.
    EXPECT_EQ(assessed.d.assess_censoring(0xF).larger_than_lags, first.larger_than_lags) << round;
    const float share = plain.d.edge_share(0, 3);
    seen_censored += share >= kCensoredShare && first.larger_than_lags ? 1 : 0;
    seen_held += share < kCensoredShare && first.larger_than_lags ? 1 : 0;
    seen_released += round >= 70 && !first.larger_than_lags ? 1 : 0;
  }
  // Every state was passed through (else the comparison proves little).
  EXPECT_GT(seen_censored, 5);
  EXPECT_GT(seen_held, 5);
  EXPECT_GT(seen_released, 5);
  EXPECT_GT(plain.d.raised_count(), 0U);

  // A pair in the hysteresis band that was never censored, while another has no
  // evidence yet: however often assessed, not larger than T, and complete() agrees.
  Distances band(4, rate);
  fold_inside(band.d, 4, pairs_among(4) & ~(pair_bit(0, 3) | pair_bit(1, 3)), 100);
  for (int k = 0; k < 200; ++k) band.d.fold(0, 3, edge(9.0f, k % 20 < 9));
  ASSERT_GT(band.d.edge_share(0, 3), kCensoredRelease);
  ASSERT_LT(band.d.edge_share(0, 3), kCensoredShare);
  for (int k = 0; k < 3; ++k) {
    const ConfidentDistance::Censoring s = band.d.assess_censoring(0xF);
    EXPECT_FALSE(s.larger_than_lags) << k;
    EXPECT_FALSE(s.decided) << k;
  }
  const std::vector<float> m = distance_matrix(band.d, 4);
  EXPECT_NE(band.d.complete(m, 0xF).data(), m.data());  // 1-3 from its path
  EXPECT_FALSE(band.d.larger_than_lags());
  EXPECT_EQ(band.d.completed_count(), 1U);
  EXPECT_EQ(band.d.raised_count(), 0U);
}

// The estimator with TdoaRule::confident: known delays give D_ij = |delay_i - delay_j|
// in lag samples (no start-up scale), the raw TDOA keeps eq. 3's sign, and a dead sensor
// stays out of the map without its pairs being given distances in F-hat.
TEST(ConfidentEstimator, RecoversKnownDelaysAndLeavesADeadSensorAlone) {
  EstimatorConfig c;
  c.sensor_count = 5;
  c.window = 60;
  c.max_lag = 20;
  c.tdoa = TdoaRule::confident;
  c.similarity = Similarity::paper_mean;
  c.learning_rate = 0.01f;
  std::vector<std::byte> mem(BodySchemaEstimator::required_bytes(c) + kArenaAlignment);
  void* p = mem.data();
  std::size_t space = mem.size();
  std::align(kArenaAlignment, BodySchemaEstimator::required_bytes(c), p, space);
  BodySchemaEstimator est;
  ASSERT_EQ(est.init(c, {static_cast<std::byte*>(p), BodySchemaEstimator::required_bytes(c)}),
            Status::ok);
  ASSERT_NE(est.confident(), nullptr);
  const int delay[5] = {0, 3, 7, 12, 0};  // sensor 4 is dead
  const auto base = test::band_limited_noise(6000, 0.9, 3);
  for (std::size_t s = 20; s < 5000; ++s) {
    std::array<std::uint16_t, 5> f{};
    for (std::size_t k = 0; k < 4; ++k)
      f[k] = test::to_code(2048.0 + 700.0 * base[s - static_cast<std::size_t>(delay[k])]);
    f[4] = 100;
    est.push(f);
  }
  for (std::size_t i = 0; i < 4; ++i) {
    for (std::size_t j = i + 1; j < 4; ++j) {
      EXPECT_NEAR(est.distance(i, j), static_cast<float>(std::abs(delay[i] - delay[j])), 0.3f)
          << i << "-" << j;
      // Sensor j lags i by delay[j] - delay[i]: x_i(t) matches x_j(t + ...), so eq. 3's
      // tdoa(i, j) = delay[i] - delay[j] (negative: j saw it later).
      EXPECT_EQ(est.last_tdoa(i, j), delay[i] - delay[j]) << i << "-" << j;
    }
    EXPECT_EQ(est.distance(i, 4), 0.0f);  // no evidence, and F-hat is not made up
  }
  EXPECT_EQ(est.excluded_sensors(), std::uint64_t{1} << 4);
  EXPECT_EQ(est.confident()->completed_count(), 0U);  // nothing missing among 0-3
}

}  // namespace
}  // namespace bodyschema::dsp
