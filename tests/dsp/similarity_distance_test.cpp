// SimilarityDistance: the blend of F-hat with the correlation distance sqrt(1 - S),
// its scale, its agreement weight, and the cases it must leave alone.
#include "dsp/similarity_distance.hpp"

#include <gtest/gtest.h>

#include <bit>
#include <cmath>
#include <cstdint>
#include <random>
#include <vector>

#include "dsp/body_schema_estimator.hpp"
#include "support/arena.hpp"
#include "support/optional_module.hpp"
#include "support/signals.hpp"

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
  // Recompute r (centred), beta and the blend in double and compare.
  std::vector<double> fs;
  std::vector<double> gs;
  for (std::size_t i = 0; i < n; ++i) {
    for (std::size_t j = i + 1; j < n; ++j) {
      fs.push_back(line.f[i * n + j]);
      gs.push_back(std::sqrt(1.0 - static_cast<double>(line.s[i * n + j])));
    }
  }
  double mf = 0.0;
  double mg = 0.0;
  for (std::size_t k = 0; k < fs.size(); ++k) {
    mf += fs[k] / static_cast<double>(fs.size());
    mg += gs[k] / static_cast<double>(gs.size());
  }
  double sff = 0.0, sgg = 0.0, sfg = 0.0, fg = 0.0, gg = 0.0;
  for (std::size_t k = 0; k < fs.size(); ++k) {
    sff += (fs[k] - mf) * (fs[k] - mf);
    sgg += (gs[k] - mg) * (gs[k] - mg);
    sfg += (fs[k] - mf) * (gs[k] - mg);
    fg += fs[k] * gs[k];
    gg += gs[k] * gs[k];
  }
  const double r = sfg / std::sqrt(sff * sgg);
  ASSERT_GT(r, 0.5);
  ASSERT_LT(r, 0.999);
  EXPECT_NEAR(b.sd.agreement(), r, 1e-4);
  EXPECT_NEAR(b.sd.weight(), 0.5 * r * r, 1e-4);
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
  EXPECT_EQ(b.sd.agreement(), 0.0f);
  // Similarity growing with distance: r < 0, the cue contradicts F-hat; r is reported.
  std::vector<float> inverted(line.s.size());
  for (std::size_t k = 0; k < inverted.size(); ++k) inverted[k] = -line.s[k];
  EXPECT_EQ(b.sd.blend(line.f, inverted, kAll).data(), line.f.data());
  EXPECT_EQ(b.sd.weight(), 0.0f);
  EXPECT_LT(b.sd.agreement(), -0.5f);
  // A NaN similarity, or a NaN distance: nothing is blended, nothing is NaN, and the
  // last blend's figures are reset.
  ASSERT_NE(b.sd.blend(line.f, line.s, kAll).data(), line.f.data());
  ASSERT_GT(b.sd.weight(), 0.0f);
  std::vector<float> bad = line.s;
  bad[1] = bad[8] = std::nanf("");
  EXPECT_EQ(b.sd.blend(line.f, bad, kAll).data(), line.f.data());
  EXPECT_EQ(b.sd.weight(), 0.0f);
  EXPECT_EQ(b.sd.agreement(), 0.0f);
  // A NaN distance is not counted (as a pair without one): it stays as it is, and the
  // others blend as if it were not there.
  std::vector<float> bad_f = line.f;
  bad_f[2] = bad_f[16] = std::nanf("");
  const std::span<const float> out = b.sd.blend(bad_f, line.s, kAll);
  EXPECT_NEAR(b.sd.weight(), 0.5f, 1e-5f);
  EXPECT_TRUE(std::isnan(out[2]) && std::isnan(out[16]));
  for (std::size_t k = 0; k < out.size(); ++k) {
    if (k != 2 && k != 16) {
      EXPECT_NEAR(out[k], line.f[k], 1e-3f) << k;
    }
  }
  // Spans shorter than n x n, and fewer than 3 pairs in the map (2 sensors: 1 pair).
  EXPECT_EQ(b.sd.blend(std::span<const float>(line.f).first(10), line.s, kAll).size(), 10U);
  EXPECT_EQ(b.sd.weight(), 0.0f);
  EXPECT_EQ(b.sd.blend(line.f, line.s, 0b11U).data(), line.f.data());
  // Exactly 3 pairs (3 sensors): enough.
  EXPECT_NE(b.sd.blend(line.f, line.s, 0b10101U).data(), line.f.data());
  EXPECT_GT(b.sd.weight(), 0.0f);
}

TEST(SimilarityDistance, AConstantSimilarityIsNoVariationWhateverTheRounding) {
  // Every g the same: its mean can be an ulp off, and the centred moments rounding
  // noise of either sign. That must read as no variation, never as a share.
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<float> u(1.0f, 90.0f);
  for (const std::size_t n : {4, 7, 12, 24, 64}) {
    OwnedBlend b(n);
    ASSERT_TRUE(b.ok);
    for (const float level : {0.9f, 0.37f, 0.999f, -0.2f}) {
      std::vector<float> f(n * n, 0.0f);
      const std::vector<float> s(n * n, level);
      for (std::size_t i = 0; i < n; ++i)
        for (std::size_t j = i + 1; j < n; ++j) f[i * n + j] = f[j * n + i] = u(rng);
      EXPECT_EQ(b.sd.blend(f, s, kAll).data(), f.data()) << "n " << n << " level " << level;
      EXPECT_EQ(b.sd.weight(), 0.0f);
      EXPECT_EQ(b.sd.agreement(), 0.0f);
    }
  }
}

TEST(SimilarityDistance, PairsWithoutADistanceAreLeftOutOfTheFitAndTheBlend) {
  // Pairs with F-hat = 0 (no evidence yet; path completion fills them later) would pull
  // r and beta: left out, the exactly proportional cues still weigh half and the blend
  // is F-hat again, and those pairs stay 0.
  OwnedBlend b(12);
  ASSERT_TRUE(b.ok);
  Line line(12, 10.0f, 0.0f, 5);
  std::vector<float> f = line.f;
  std::vector<float> s = line.s;
  for (const auto& [i, j] : {std::pair{0, 5}, {1, 9}, {2, 3}, {4, 11}, {7, 8}}) {
    f[static_cast<std::size_t>(i * 12 + j)] = f[static_cast<std::size_t>(j * 12 + i)] = 0.0f;
    s[static_cast<std::size_t>(i * 12 + j)] = s[static_cast<std::size_t>(j * 12 + i)] = 0.0f;  // never evaluated
  }
  const std::span<const float> out = b.sd.blend(f, s, kAll);
  EXPECT_NEAR(b.sd.weight(), 0.5f, 1e-5f);
  for (std::size_t k = 0; k < f.size(); ++k) EXPECT_NEAR(out[k], f[k], 1e-3f) << k;
  EXPECT_EQ(out[0 * 12 + 5], 0.0f);
  EXPECT_EQ(out[11 * 12 + 4], 0.0f);
}

TEST(SimilarityDistance, SixtyFourSensorsWithTheLastInAndOutOfTheMap) {
  OwnedBlend b(64);
  ASSERT_TRUE(b.ok);
  Line line(64, 3.0f, 1.0f, 6);
  std::vector<float> s = line.s;
  for (std::size_t k = 0; k < 63; ++k) s[63 * 64 + k] = s[k * 64 + 63] = -0.9f;  // garbage row
  const std::span<const float> with = b.sd.blend(line.f, s, kAll);
  const float r_with = b.sd.agreement();
  EXPECT_EQ(with[63 * 64 + 10], with[10 * 64 + 63]);
  const std::span<const float> without = b.sd.blend(line.f, s, kAll >> 1);  // sensor 63 out
  EXPECT_GT(b.sd.agreement(), r_with);
  for (std::size_t k = 0; k < 64; ++k) EXPECT_EQ(without[63 * 64 + k], line.f[63 * 64 + k]) << k;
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

TEST(SimilarityDistance, TheEstimatorHoldsItOnlyWhenAskedAndPaysExactlyItsBytes) {
  test::expect_optional_module(
      &EstimatorConfig::similarity_distances,
      [](std::size_t n) {
        return arena_bytes<std::byte>(sizeof(SimilarityDistance)) + SimilarityDistance::required_bytes(n);
      },
      [](const BodySchemaEstimator& est) { return est.similarity_distance() != nullptr; });
}

TEST(SimilarityDistance, TheEstimatorMapsTheBlendOfTheRoundsMatrices) {
  // A field whose signals decorrelate with distance along a line of sensors, as a
  // shadow of slowly changing shape sweeping it: sensor k sees two independent waves,
  // delayed by 2k samples and mixed in proportions that turn with k. F-hat and the
  // correlation distance then agree and the blend is on. With the paper's TDOA rule (no
  // path completion) and a stress refinement, the estimator's published map must be,
  // bit for bit, the refinement of its classical map with blend(F-hat, R-hat) of the
  // round's last sample (phase K - 1, where B is built), and not with F-hat alone.
  const EstimatorConfig c = test::small_blend_config();
  const std::size_t n = c.sensor_count;
  std::vector<std::byte> mem = test::storage_for(BodySchemaEstimator::required_bytes(c));
  BodySchemaEstimator est;
  ASSERT_EQ(est.init(c, test::aligned_arena(mem, BodySchemaEstimator::required_bytes(c))), Status::ok);
  const auto u = test::band_limited_noise(6000, 0.9, 21);
  const auto v = test::band_limited_noise(6000, 0.9, 22);
  std::vector<std::uint16_t> frame(n);
  std::vector<float> f_begin;
  std::vector<float> s_begin;
  std::uint64_t mask = 0;
  std::uint64_t updates = 0;
  std::size_t compared = 0, blended_rounds = 0, same_as_blend = 0, same_as_fhat = 0;
  for (std::size_t t = 0; t < 5000; ++t) {
    for (std::size_t k = 0; k < n; ++k) {
      const double a = 0.2 * static_cast<double>(k);
      const std::size_t at = t + 40 - 2 * k;
      frame[k] = test::to_code(2048 + 700 * (std::cos(a) * u[at] + std::sin(a) * v[at]));
    }
    est.push(frame);
    if (est.counters().samples % c.every == 0) {  // phase K - 1: B was just built
      f_begin.assign(est.distances().begin(), est.distances().end());
      s_begin.assign(est.similarities().begin(), est.similarities().end());
      mask = est.mds().included_mask();
    }
    if (est.counters().samples % c.every != c.every - 1U) continue;  // refinement done (K - 2)
    if (est.counters().mds_updates == updates || f_begin.empty()) continue;
    updates = est.counters().mds_updates;
    OwnedBlend b(n);
    ASSERT_TRUE(b.ok);
    const std::span<const float> blended = b.sd.blend(f_begin, s_begin, mask);
    blended_rounds += b.sd.weight() > 0.0f ? 1U : 0U;
    const auto refined_bits_equal = [&](std::span<const float> d) {
      std::vector<std::byte> rm = test::storage_for(StressRefinement::required_bytes(n));
      Arena arena(test::aligned_arena(rm, StressRefinement::required_bytes(n)));
      StressRefinement r;
      EXPECT_TRUE(r.init(n, c.dims, arena));
      r.begin(d, mask);
      r.refine(est.mds().positions(), c.stress_iterations);
      for (std::size_t k = 0; k < r.positions().size(); ++k) {
        if (std::bit_cast<std::uint32_t>(r.positions()[k]) != std::bit_cast<std::uint32_t>(est.positions()[k])) {
          return false;
        }
      }
      return true;
    };
    ++compared;
    same_as_blend += refined_bits_equal(blended) ? 1U : 0U;
    same_as_fhat += refined_bits_equal(f_begin) ? 1U : 0U;
  }
  ASSERT_GT(compared, 100U);
  EXPECT_GT(blended_rounds, compared / 2) << "the blend should be on for this field";
  EXPECT_EQ(same_as_blend, compared);
  EXPECT_LT(same_as_fhat, compared / 2);
  ASSERT_NE(est.similarity_distance(), nullptr);
  EXPECT_GT(est.similarity_distance()->agreement(), 0.5f);
}

}  // namespace
}  // namespace bodyschema::dsp
