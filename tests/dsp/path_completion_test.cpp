// complete_through_paths (dsp/path_completion.hpp): against a plain reference (shortest
// paths by repeated relaxation over the measured pairs, Bellman-Ford style, then the
// rule per pair), on random graphs with sensors left out; and its bad input.
#include "dsp/path_completion.hpp"

#include <gtest/gtest.h>

#include <cstdint>
#include <random>
#include <vector>

namespace bodyschema::dsp {
namespace {

struct Case {
  std::size_t n = 0;
  std::vector<float> d;               // n x n, symmetric
  std::vector<PairEvidence> evidence; // pair_count(n)
  std::uint64_t included = 0;
};

Case random_case(std::size_t n, std::uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> value(0.5f, 30.0f);
  std::uniform_int_distribution<int> kind(0, 9);
  Case c;
  c.n = n;
  c.d.assign(n * n, 0.0f);
  c.evidence.assign(pair_count(n), PairEvidence::measured);
  for (std::size_t j = 1; j < n; ++j) {
    for (std::size_t i = 0; i < j; ++i) {
      const float v = value(rng);
      c.d[i * n + j] = v;
      c.d[j * n + i] = v;
      const int k = kind(rng);  // 50 % measured, 30 % lower bounds, 20 % none
      c.evidence[pair_index(i, j)] =
          k < 5 ? PairEvidence::measured : (k < 8 ? PairEvidence::lower_bound : PairEvidence::none);
    }
  }
  c.included = n >= 64 ? ~std::uint64_t{0} : (std::uint64_t{1} << n) - 1U;
  c.included &= ~(std::uint64_t{1} << (seed % n));  // one sensor left out of the map
  return c;
}

// The rule of the header, written the obvious way.
std::vector<float> reference(const Case& c, std::uint32_t& filled, std::uint32_t& raised) {
  const std::size_t n = c.n;
  const auto in = [&](std::size_t k) { return ((c.included >> k) & 1U) != 0; };
  const auto measured = [&](std::size_t i, std::size_t j) {
    return c.evidence[i < j ? pair_index(i, j) : pair_index(j, i)] == PairEvidence::measured;
  };
  constexpr double kInf = 1e300;
  std::vector<double> dist(n * n, kInf);
  double largest = 0.0;
  for (std::size_t i = 0; i < n; ++i) {
    dist[i * n + i] = 0.0;
    for (std::size_t j = 0; j < n; ++j) {
      if (i != j && in(i) && in(j) && measured(i, j)) {
        dist[i * n + j] = c.d[i * n + j];
        largest = std::max(largest, double{c.d[i * n + j]});
      }
    }
  }
  for (bool changed = true; changed;) {
    changed = false;
    for (std::size_t i = 0; i < n; ++i)
      for (std::size_t k = 0; k < n; ++k)
        for (std::size_t j = 0; j < n; ++j)
          if (dist[i * n + k] + dist[k * n + j] < dist[i * n + j]) {
            dist[i * n + j] = dist[i * n + k] + dist[k * n + j];
            changed = true;
          }
  }
  std::vector<float> out(n * n, 0.0f);
  filled = raised = 0;
  for (std::size_t i = 0; i < n; ++i) {
    for (std::size_t j = 0; j < n; ++j) {
      if (i == j) continue;
      float v = c.d[i * n + j];
      if (in(i) && in(j)) {
        const PairEvidence e = c.evidence[i < j ? pair_index(i, j) : pair_index(j, i)];
        const double p = dist[i * n + j];
        if (e == PairEvidence::none) {
          v = p < kInf ? static_cast<float>(p) : static_cast<float>(largest);
          filled += i < j ? 1U : 0U;
        } else if (e == PairEvidence::lower_bound && p < kInf && p > v) {
          v = static_cast<float>(p);
          raised += i < j ? 1U : 0U;
        }
      }
      out[i * n + j] = v;
    }
  }
  return out;
}

TEST(PathCompletion, MatchesAPlainReferenceOnRandomGraphs) {
  for (const std::size_t n : {2U, 3U, 5U, 12U, 24U, 64U}) {
    for (std::uint32_t seed = 1; seed <= 20; ++seed) {
      const Case c = random_case(n, seed * 7919U + static_cast<std::uint32_t>(n));
      std::vector<float> out(n * n, -1.0f);
      PathCompletionCounts counts;
      ASSERT_EQ(complete_through_paths(c.d, c.evidence, n, c.included, out, counts), Status::ok);
      std::uint32_t filled = 0;
      std::uint32_t raised = 0;
      const std::vector<float> want = reference(c, filled, raised);
      for (std::size_t k = 0; k < n * n; ++k) {
        // Sums of up to n floats in another order: a few ulps.
        ASSERT_NEAR(out[k], want[k], 1e-5f * (1.0f + want[k])) << "n " << n << " seed " << seed << " at " << k;
      }
      EXPECT_EQ(counts.filled, filled);
      EXPECT_EQ(counts.raised, raised);
    }
  }
}

TEST(PathCompletion, LowerBoundsTakeTheLongerOfPathAndValueAndSymmetryHolds) {
  // A chain 0 - 1 - 2 - 3, 5 apart; 0-3 saturated at 8 (a lower bound), 0-2 at 12 (its
  // path, 10, is shorter: it keeps 12); 1-3 has no evidence.
  const std::size_t n = 4;
  std::vector<float> d(16, 0.0f);
  const auto set = [&](std::size_t i, std::size_t j, float v) { d[i * n + j] = d[j * n + i] = v; };
  set(0, 1, 5.0f);
  set(1, 2, 5.0f);
  set(2, 3, 5.0f);
  set(0, 3, 8.0f);
  set(0, 2, 12.0f);
  std::vector<PairEvidence> e(pair_count(n), PairEvidence::measured);
  e[pair_index(0, 3)] = PairEvidence::lower_bound;
  e[pair_index(0, 2)] = PairEvidence::lower_bound;
  e[pair_index(1, 3)] = PairEvidence::none;
  std::vector<float> out(16, -1.0f);
  PathCompletionCounts counts;
  ASSERT_EQ(complete_through_paths(d, e, n, 0xF, out, counts), Status::ok);
  EXPECT_FLOAT_EQ(out[0 * n + 3], 15.0f);
  EXPECT_FLOAT_EQ(out[3 * n + 0], 15.0f);
  EXPECT_FLOAT_EQ(out[0 * n + 2], 12.0f);
  EXPECT_FLOAT_EQ(out[1 * n + 3], 10.0f);
  EXPECT_FLOAT_EQ(out[0 * n + 1], 5.0f);
  EXPECT_EQ(out[2 * n + 2], 0.0f);
  EXPECT_EQ(counts.raised, 1U);
  EXPECT_EQ(counts.filled, 1U);
  // Sensor 1 left out: no path joins 0 to 2 or 3 through measured pairs; 0-3 keeps its
  // bound and nothing passes through sensor 1.
  counts = {};
  ASSERT_EQ(complete_through_paths(d, e, n, 0xD, out, counts), Status::ok);
  EXPECT_FLOAT_EQ(out[0 * n + 3], 8.0f);
  EXPECT_FLOAT_EQ(out[1 * n + 3], 0.0f);  // copied: sensor 1 is not in the map
  EXPECT_EQ(counts.raised, 0U);
}

TEST(PathCompletion, BadInputIsRefusedAndWritesNothing) {
  std::vector<float> d(16, 1.0f);
  std::vector<PairEvidence> e(6, PairEvidence::measured);
  std::vector<float> out(16, -1.0f);
  PathCompletionCounts counts;
  EXPECT_EQ(complete_through_paths(d, e, 1, 0x1, out, counts), Status::too_few_sensors);
  EXPECT_EQ(complete_through_paths(d, e, 65, ~std::uint64_t{0}, out, counts), Status::too_many_sensors);
  EXPECT_EQ(complete_through_paths(std::span<const float>(d).first(15), e, 4, 0xF, out, counts),
            Status::arena_too_small);
  EXPECT_EQ(complete_through_paths(d, std::span<const PairEvidence>(e).first(5), 4, 0xF, out, counts),
            Status::arena_too_small);
  EXPECT_EQ(complete_through_paths(d, e, 4, 0xF, std::span<float>(out).first(15), counts),
            Status::arena_too_small);
  for (const float v : out) EXPECT_EQ(v, -1.0f);
  EXPECT_EQ(counts.filled, 0U);
  EXPECT_EQ(counts.raised, 0U);
  static_assert(path_completion_bytes(24) == 24 * 24 * sizeof(float));
}

}  // namespace
}  // namespace bodyschema::dsp
