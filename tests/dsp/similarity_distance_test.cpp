// SimilarityDistance: the blend of F-hat with the correlation distance sqrt(1 - S),
// its scale, its agreement weight, and the cases it must leave alone.
#include "dsp/similarity_distance.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <random>
#include <vector>

#include "support/arena.hpp"

namespace bodyschema::dsp {
namespace {

struct OwnedBlend {
  explicit OwnedBlend(std::size_t n) : storage(test::storage_for(SimilarityDistance::required_bytes(n))) {
    Arena arena(test::aligned_arena(storage, SimilarityDistance::required_bytes(n)));
    ok = sd.init(n, arena) && !arena.failed() && arena.used() == SimilarityDistance::required_bytes(n);
  }
  std::vector<std::byte> storage;
  SimilarityDistance sd;
  bool ok = false;
};

constexpr std::uint64_t kAll = ~std::uint64_t{0};

// n sensors on a line at 0, 1, 2, ...: F_ij = scale |i - j| (+ noise), and a similarity
// whose correlation distance is exactly proportional to it: S = 1 - (|i - j| / n)^2.
struct Line {
  Line(std::size_t n, float scale, float noise, std::uint64_t seed) : n(n), f(n * n), s(n * n, 1.0f) {
    std::mt19937_64 rng(seed);
    std::normal_distribution<float> g(0.0f, 1.0f);
    for (std::size_t i = 0; i < n; ++i) {
      for (std::size_t j = i + 1; j < n; ++j) {
        const float d = static_cast<float>(j - i);
        const float v = scale * d + noise * g(rng);
        f[i * n + j] = f[j * n + i] = v;
        const float u = d / static_cast<float>(n);
        s[i * n + j] = s[j * n + i] = 1.0f - u * u;
      }
    }
  }
  std::size_t n;
  std::vector<float> f;
  std::vector<float> s;
};

TEST(SimilarityDistance, CorrelationDistanceIsSqrtOfOneMinusSClamped) {
  EXPECT_FLOAT_EQ(SimilarityDistance::correlation_distance(1.0f), 0.0f);
  EXPECT_FLOAT_EQ(SimilarityDistance::correlation_distance(0.75f), 0.5f);
  EXPECT_FLOAT_EQ(SimilarityDistance::correlation_distance(-1.0f), std::sqrt(2.0f));
  EXPECT_FLOAT_EQ(SimilarityDistance::correlation_distance(1.5f), 0.0f);
  EXPECT_FLOAT_EQ(SimilarityDistance::correlation_distance(-3.0f), std::sqrt(2.0f));
}

TEST(SimilarityDistance, FullAgreementWeighsHalfAndKeepsConsistentDistances) {
  OwnedBlend b(8);
  ASSERT_TRUE(b.ok);
  const Line line(8, 10.0f, 0.0f, 1);
  const std::span<const float> out = b.sd.blend(line.f, line.s, kAll);
  EXPECT_NE(out.data(), line.f.data());  // the blended copy
  EXPECT_NEAR(b.sd.agreement(), 1.0f, 1e-5f);
  EXPECT_NEAR(b.sd.weight(), 0.5f, 1e-5f);
  // g is exactly proportional to F: scaled by beta it is F again, and so is the blend.
  for (std::size_t k = 0; k < line.f.size(); ++k) EXPECT_NEAR(out[k], line.f[k], 1e-3f) << k;
}

TEST(SimilarityDistance, BlendIsTheWeightedMeanInFhatUnits) {
  OwnedBlend b(10);
  ASSERT_TRUE(b.ok);
  const Line line(10, 7.0f, 3.0f, 2);
  const std::size_t n = line.n;
  const std::span<const float> out = b.sd.blend(line.f, line.s, kAll);
  const float r = b.sd.agreement();
  ASSERT_GT(r, 0.5f);
  ASSERT_LT(r, 1.0f);
  EXPECT_FLOAT_EQ(b.sd.weight(), 0.5f * r * r);
  // Recompute beta and the blend in double and compare.
  double fg = 0.0;
  double gg = 0.0;
  for (std::size_t i = 0; i < n; ++i) {
    for (std::size_t j = i + 1; j < n; ++j) {
      const double g = std::sqrt(1.0 - static_cast<double>(line.s[i * n + j]));
      fg += static_cast<double>(line.f[i * n + j]) * g;
      gg += g * g;
    }
  }
  const double beta = fg / gg;
  const double w = b.sd.weight();
  for (std::size_t i = 0; i < n; ++i) {
    for (std::size_t j = 0; j < n; ++j) {
      const double g = std::sqrt(1.0 - static_cast<double>(line.s[i * n + j]));
      const double expect = i == j ? 0.0 : (1.0 - w) * line.f[i * n + j] + w * beta * g;
      EXPECT_NEAR(out[i * n + j], expect, 1e-3) << i << "," << j;
      EXPECT_EQ(out[i * n + j], out[j * n + i]);
    }
  }
}

TEST(SimilarityDistance, NoAgreementPassesFhatThrough) {
  OwnedBlend b(8);
  ASSERT_TRUE(b.ok);
  Line line(8, 10.0f, 0.0f, 3);
  // Similarity the same for every pair (pure time shifts): no variation in g.
  std::vector<float> flat(line.s.size(), 0.9f);
  EXPECT_EQ(b.sd.blend(line.f, flat, kAll).data(), line.f.data());
  EXPECT_EQ(b.sd.weight(), 0.0f);
  // Similarity growing with distance: r < 0, the cue contradicts F-hat.
  std::vector<float> inverted(line.s.size());
  for (std::size_t k = 0; k < inverted.size(); ++k) inverted[k] = -line.s[k];
  EXPECT_EQ(b.sd.blend(line.f, inverted, kAll).data(), line.f.data());
  EXPECT_EQ(b.sd.weight(), 0.0f);
  EXPECT_EQ(b.sd.agreement(), 0.0f);
  // A NaN similarity: nothing is blended, nothing is NaN.
  std::vector<float> bad = line.s;
  bad[1] = bad[8] = std::nanf("");
  EXPECT_EQ(b.sd.blend(line.f, bad, kAll).data(), line.f.data());
  // Spans shorter than n x n, and fewer than 3 pairs in the map.
  EXPECT_EQ(b.sd.blend(std::span<const float>(line.f).first(10), line.s, kAll).size(), 10U);
  EXPECT_EQ(b.sd.blend(line.f, line.s, 0b11U).data(), line.f.data());
}

TEST(SimilarityDistance, SensorsOutsideTheMapAreNeitherCountedNorChanged) {
  OwnedBlend b(8);
  ASSERT_TRUE(b.ok);
  Line line(8, 10.0f, 0.0f, 4);
  // Sensor 5 is out of the map and its similarities are garbage: the blend of the
  // others is as if it were not there, and its row keeps F-hat.
  std::vector<float> s = line.s;
  for (std::size_t k = 0; k < 8; ++k) {
    if (k != 5) s[5 * 8 + k] = s[k * 8 + 5] = -0.7f;
  }
  const std::uint64_t included = kAll & ~(std::uint64_t{1} << 5);
  const std::span<const float> out = b.sd.blend(line.f, s, included);
  EXPECT_NEAR(b.sd.agreement(), 1.0f, 1e-5f);
  for (std::size_t k = 0; k < 8; ++k) {
    EXPECT_EQ(out[5 * 8 + k], line.f[5 * 8 + k]);
    EXPECT_EQ(out[k * 8 + 5], line.f[k * 8 + 5]);
  }
}

TEST(SimilarityDistance, InitRejectsBadSizesAndTakesExactlyItsBytes) {
  std::vector<std::byte> storage = test::storage_for(SimilarityDistance::required_bytes(4));
  Arena small(test::aligned_arena(storage, SimilarityDistance::required_bytes(4) - 4));
  SimilarityDistance b;
  EXPECT_FALSE(b.init(4, small));
  Arena arena(test::aligned_arena(storage, SimilarityDistance::required_bytes(4)));
  EXPECT_FALSE(b.init(1, arena));
  EXPECT_FALSE(b.init(kMaxSensors + 1, arena));
  EXPECT_EQ(SimilarityDistance::required_bytes(12), arena_bytes<float>(144));
}

}  // namespace
}  // namespace bodyschema::dsp
