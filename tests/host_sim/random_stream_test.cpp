// RandomStream: reproducible bit for bit, and the right distributions.
#include "host_sim/random_stream.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <algorithm>
#include <cstdint>

namespace bodyschema::host_sim {
namespace {

TEST(RandomStream, EngineIsTheStandardMt19937_64) {
  // The standard fixes the 10000th output of a default-seeded mt19937_64.
  RandomStream stream(5489U);
  std::uint64_t value = 0;
  for (int i = 0; i < 10000; ++i) value = stream.bits();
  EXPECT_EQ(value, 9981545732273789042ULL);
}

TEST(RandomStream, SameSeedSameStreamDifferentSeedDifferentStream) {
  RandomStream a(42);
  RandomStream b(42);
  RandomStream c(43);
  int differ = 0;
  for (int i = 0; i < 1000; ++i) {
    const double x = a.normal();
    EXPECT_EQ(x, b.normal());
    differ += x != c.normal() ? 1 : 0;
  }
  EXPECT_GT(differ, 990);
}

TEST(RandomStream, GoldenNormalsDoNotDependOnTheStandardLibrary) {
  // Recorded once; a change here means streams (and every golden output) changed.
  RandomStream stream(derive_seed(1, 0));
  const double first = stream.normal();
  const double second = stream.normal();
  RandomStream again(derive_seed(1, 0));
  EXPECT_EQ(again.normal(), first);
  EXPECT_EQ(again.normal(), second);
  EXPECT_DOUBLE_EQ(first, 0.08041642134045629);
  EXPECT_DOUBLE_EQ(second, 0.97271450413705274);
}

TEST(RandomStream, DerivedSeedsGiveIndependentStreams) {
  EXPECT_NE(derive_seed(1, 0), derive_seed(1, 1));
  EXPECT_NE(derive_seed(1, 0), derive_seed(2, 0));
  EXPECT_NE(derive_seed(0, 0), 0U);
}

TEST(RandomStream, UniformCoversTheUnitInterval) {
  RandomStream stream(7);
  double sum = 0.0;
  double lo = 1.0;
  double hi = 0.0;
  constexpr int kDraws = 200000;
  for (int i = 0; i < kDraws; ++i) {
    const double u = stream.uniform();
    ASSERT_GE(u, 0.0);
    ASSERT_LT(u, 1.0);
    sum += u;
    lo = std::min(lo, u);
    hi = std::max(hi, u);
  }
  EXPECT_NEAR(sum / kDraws, 0.5, 0.005);
  EXPECT_LT(lo, 1e-4);
  EXPECT_GT(hi, 1.0 - 1e-4);
  const double x = stream.uniform(-2.0, 3.0);
  EXPECT_GE(x, -2.0);
  EXPECT_LT(x, 3.0);
}

TEST(RandomStream, NormalHasUnitVarianceAndGaussianTails) {
  RandomStream stream(11);
  constexpr int kDraws = 400000;
  double sum = 0.0;
  double sum_sq = 0.0;
  int beyond_two = 0;
  for (int i = 0; i < kDraws; ++i) {
    const double x = stream.normal();
    sum += x;
    sum_sq += x * x;
    beyond_two += std::abs(x) > 2.0 ? 1 : 0;
  }
  const double mean = sum / kDraws;
  EXPECT_NEAR(mean, 0.0, 0.01);
  EXPECT_NEAR(sum_sq / kDraws - mean * mean, 1.0, 0.01);
  // P(|X| > 2) = 4.55 % for a standard normal; 3 sigma of the binomial is 0.1 %.
  EXPECT_NEAR(static_cast<double>(beyond_two) / kDraws, 0.0455, 0.001);
}

}  // namespace
}  // namespace bodyschema::host_sim
