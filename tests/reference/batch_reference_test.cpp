// Checks the batch reference itself: against eqs. 1-2 evaluated in double with explicit
// means, a case worked by hand, the tie-break and sign conventions, and invalid pairs.
#include "reference/batch_reference.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <random>
#include <stdexcept>
#include <vector>

namespace bodyschema::reference {
namespace {

using Codes = std::vector<std::vector<std::uint16_t>>;  // codes[k][s]

void push_all(BatchReference& ref, const Codes& codes, std::size_t from, std::size_t to) {
  std::vector<std::uint16_t> frame(codes.size());
  for (std::size_t s = from; s < to; ++s) {
    for (std::size_t k = 0; k < codes.size(); ++k) frame[k] = codes[k][s];
    ref.push(frame);
  }
}

// Eqs. 1-2 as written: C = (1/w) sum (X_i - mean_i)(X_j(. - d) - mean_j), on raw codes
// (the offset cancels), at instant t. Requires every index to be a real sample.
double paper_r(const Codes& codes, std::size_t i, std::size_t j, std::int64_t t, int d,
               std::size_t w) {
  std::vector<double> x(w);
  std::vector<double> y(w);
  for (std::size_t m = 0; m < w; ++m) {
    const std::int64_t s = t - static_cast<std::int64_t>(m);
    x[m] = codes[i].at(static_cast<std::size_t>(s));
    y[m] = codes[j].at(static_cast<std::size_t>(s - d));
  }
  double mean_x = 0.0;
  double mean_y = 0.0;
  for (std::size_t m = 0; m < w; ++m) {
    mean_x += x[m] / static_cast<double>(w);
    mean_y += y[m] / static_cast<double>(w);
  }
  double c_ij = 0.0;
  double c_ii = 0.0;
  double c_jj = 0.0;
  for (std::size_t m = 0; m < w; ++m) {
    c_ij += (x[m] - mean_x) * (y[m] - mean_y) / static_cast<double>(w);
    c_ii += (x[m] - mean_x) * (x[m] - mean_x) / static_cast<double>(w);
    c_jj += (y[m] - mean_y) * (y[m] - mean_y) / static_cast<double>(w);
  }
  return c_ij / std::sqrt(c_jj * c_ii);
}

float expected_r(std::int64_t n, std::int64_t v_i, std::int64_t v_j) {
  const float inv_i = 1.0f / std::sqrt(static_cast<float>(v_i));
  const float inv_j = 1.0f / std::sqrt(static_cast<float>(v_j));
  return static_cast<float>(n) * inv_i * inv_j;
}

// Smooth random signals (random walk, clamped) so R spans [-1, 1] rather than hugging 0.
Codes random_walks(std::size_t sensors, std::size_t length, unsigned bits, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_int_distribution<int> step(-40, 40);
  const int top = (1 << bits) - 1;
  Codes codes(sensors, std::vector<std::uint16_t>(length));
  for (std::size_t k = 0; k < sensors; ++k) {
    int v = top / 2;
    for (std::size_t s = 0; s < length; ++s) {
      v = std::clamp(v + step(rng), 0, top);
      codes[k][s] = static_cast<std::uint16_t>(v);
    }
  }
  return codes;
}

TEST(BatchReference, MatchesEquationsOneAndTwoInDouble) {
  constexpr std::size_t kSensors = 4;
  constexpr std::size_t kWindow = 16;
  constexpr std::size_t kMaxLag = 6;
  const Codes codes = random_walks(kSensors, 200, 12, 7);
  BatchReference ref(kSensors, kWindow, kMaxLag, 12);
  push_all(ref, codes, 0, kWindow + 2 * kMaxLag);
  ASSERT_TRUE(ref.ready());
  for (std::size_t s = kWindow + 2 * kMaxLag; s < 200; s += 13) {
    for (std::size_t i = 0; i < kSensors; ++i) {
      for (std::size_t j = i + 1; j < kSensors; ++j) {
        const auto result = ref.evaluate(i, j);
        ASSERT_TRUE(result.valid);
        ASSERT_EQ(result.r.size(), 2 * kMaxLag + 1);
        double mean = 0.0;
        for (int d = -static_cast<int>(kMaxLag); d <= static_cast<int>(kMaxLag); ++d) {
          const double want = paper_r(codes, i, j, ref.instant(), d, kWindow);
          EXPECT_NEAR(result.r[static_cast<std::size_t>(d) + kMaxLag], want, 1e-5)
              << "pair " << i << "," << j << " lag " << d << " t " << ref.instant();
          mean += want / static_cast<double>(2 * kMaxLag + 1);
        }
        EXPECT_NEAR(result.similarity, mean, 1e-5);
      }
    }
    push_all(ref, codes, s, s + 13 < 200 ? s + 13 : 200);
  }
}

TEST(BatchReference, HandComputedTinyCase) {
  // n = 2, w = 3, T = 1, B = 4 (offset 8). Five samples: u = 4 >= w + 2T - 1, t = 3.
  // x_0 = 0 1 2 4 0, x_1 = -1 0 1 -2 3.
  const Codes codes = {{8, 9, 10, 12, 8}, {7, 8, 9, 6, 11}};
  BatchReference ref(2, 3, 1, 4);
  push_all(ref, codes, 0, 4);
  EXPECT_FALSE(ref.ready());
  push_all(ref, codes, 4, 5);
  ASSERT_TRUE(ref.ready());
  ASSERT_EQ(ref.newest(), 4);
  ASSERT_EQ(ref.instant(), 3);

  // Window of sensor 0 at t = 3: 1 2 4.
  EXPECT_EQ(ref.window_sum(0, 3), 7);
  EXPECT_EQ(ref.window_sq_sum(0, 3), 21);
  EXPECT_EQ(ref.variance_numerator(0, 3), 3 * 21 - 49);  // V_i = 14
  // d = -1: x_1(2..4) = 1 -2 3; P = 4*3 + 2*(-2) + 1*1 = 9, S_j = 2, Q_j = 14.
  // d =  0: x_1(1..3) = 0 1 -2; P = 4*(-2) + 2*1 + 0 = -6, S_j = -1, Q_j = 5.
  // d = +1: x_1(0..2) = -1 0 1; P = 4*1 + 0 + 1*(-1) = 3, S_j = 0, Q_j = 2.
  EXPECT_EQ(ref.cross_sum(0, 1, -1), 9);
  EXPECT_EQ(ref.cross_sum(0, 1, 0), -6);
  EXPECT_EQ(ref.cross_sum(0, 1, 1), 3);
  EXPECT_EQ(ref.cross_sum_truncated(0, 1, 0), -6);
  EXPECT_EQ(ref.window_sum(1, 4), 2);
  EXPECT_EQ(ref.window_sum(1, 3), -1);
  EXPECT_EQ(ref.window_sum(1, 2), 0);
  EXPECT_EQ(ref.variance_numerator(1, 4), 38);
  EXPECT_EQ(ref.variance_numerator(1, 3), 14);
  EXPECT_EQ(ref.variance_numerator(1, 2), 6);
  EXPECT_EQ(ref.covariance_numerator(0, 1, -1), 3 * 9 - 7 * 2);   // 13
  EXPECT_EQ(ref.covariance_numerator(0, 1, 0), 3 * -6 - 7 * -1);  // -11
  EXPECT_EQ(ref.covariance_numerator(0, 1, 1), 3 * 3 - 7 * 0);    // 9

  const auto result = ref.evaluate(0, 1);
  ASSERT_TRUE(result.valid);
  ASSERT_EQ(result.r.size(), 3u);
  // Bit for bit against the spec's float expression ...
  EXPECT_EQ(result.r[0], expected_r(13, 14, 38));
  EXPECT_EQ(result.r[1], expected_r(-11, 14, 14));
  EXPECT_EQ(result.r[2], expected_r(9, 14, 6));
  // ... and against the hand values 13/sqrt(532), -11/14, 9/sqrt(84).
  EXPECT_NEAR(result.r[0], 0.5636214, 1e-6);
  EXPECT_NEAR(result.r[1], -0.7857143, 1e-6);
  EXPECT_NEAR(result.r[2], 0.9819805, 1e-6);
  EXPECT_EQ(result.tdoa, 1);  // X_0(t) matches X_1(t - 1): sensor 1 saw it first
  EXPECT_EQ(result.peak, result.r[2]);
  EXPECT_EQ(result.similarity, ((result.r[0] + result.r[1]) + result.r[2]) / 3.0f);
  EXPECT_NEAR(result.similarity, (0.5636214 - 0.7857143 + 0.9819805) / 3.0, 1e-6);
}

TEST(BatchReference, VirtualZerosBeforeTheStream) {
  BatchReference ref(2, 4, 2, 8);
  EXPECT_EQ(ref.newest(), -1);
  EXPECT_FALSE(ref.ready());
  const std::uint16_t frame[2] = {130, 120};  // x = 2, -8
  ref.push(frame);
  EXPECT_EQ(ref.sample(0, 0), 2);
  EXPECT_EQ(ref.sample(0, -1), 0);
  EXPECT_EQ(ref.window_sum(0, 0), 2);
  EXPECT_EQ(ref.window_sq_sum(1, 0), 64);
  EXPECT_EQ(ref.window_sum(1, -3), 0);
  // Only one real sample and the rest zeros: still computed, by the same formulas.
  EXPECT_EQ(ref.variance_numerator(1, 0), 4 * 64 - 64);
  for (int s = 1; s <= 4 + 2 * 2 - 1; ++s) {  // u goes 0 -> 7
    EXPECT_FALSE(ref.ready()) << s;
    ref.push(frame);
  }
  EXPECT_TRUE(ref.ready());  // u = w + 2T - 1 = 7
}

TEST(BatchReference, PeakTiesGoToSmallestLagThenNegative) {
  // Identical signals of period 3, T = 4: R(-3) = R(0) = R(3) exactly; 0 wins.
  {
    const std::uint16_t pattern[3] = {3, 9, 4};
    BatchReference ref(2, 6, 4, 4);
    for (std::size_t s = 0; s < 40; ++s) {
      const std::uint16_t frame[2] = {pattern[s % 3], pattern[s % 3]};
      ref.push(frame);
    }
    const auto result = ref.evaluate(0, 1);
    ASSERT_TRUE(result.valid);
    EXPECT_EQ(result.r[4 - 3], result.r[4]);
    EXPECT_EQ(result.r[4 + 3], result.r[4]);
    EXPECT_EQ(result.tdoa, 0);
  }
  // Period 4, sensor 1 half a period behind, T = 5: R(-2) = R(+2) exactly; -2 wins.
  {
    const std::uint16_t pattern[4] = {10, 15, 6, 1};
    BatchReference ref(2, 7, 5, 4);
    for (std::size_t s = 0; s < 40; ++s) {
      const std::uint16_t frame[2] = {pattern[s % 4], pattern[(s + 2) % 4]};
      ref.push(frame);
    }
    const auto result = ref.evaluate(0, 1);
    ASSERT_TRUE(result.valid);
    EXPECT_EQ(result.r[5 - 2], result.r[5 + 2]);
    EXPECT_EQ(result.peak, result.r[5 - 2]);
    EXPECT_EQ(result.tdoa, -2);
  }
}

TEST(BatchReference, PeakIsArgmaxWithTieRule) {
  const Codes codes = random_walks(3, 120, 6, 11);  // few bits: many equal R values
  BatchReference ref(3, 8, 5, 6);
  push_all(ref, codes, 0, 120);
  for (std::size_t i = 0; i < 3; ++i) {
    for (std::size_t j = i + 1; j < 3; ++j) {
      const auto result = ref.evaluate(i, j);
      ASSERT_TRUE(result.valid);
      int best = 0;
      for (int d = -5; d <= 5; ++d) {
        const float r = result.r[static_cast<std::size_t>(d + 5)];
        const float b = result.r[static_cast<std::size_t>(best + 5)];
        const bool closer = std::abs(d) < std::abs(best) ||
                            (std::abs(d) == std::abs(best) && d < best);
        if (r > b || (r == b && closer)) best = d;
      }
      EXPECT_EQ(result.tdoa, best);
      EXPECT_EQ(result.peak, result.r[static_cast<std::size_t>(best + 5)]);
    }
  }
}

TEST(BatchReference, FlatSensorIsInvalid) {
  const Codes varied = random_walks(1, 60, 10, 3);
  BatchReference ref(3, 8, 3, 10);
  for (std::size_t s = 0; s < 60; ++s) {
    const std::uint16_t frame[3] = {varied[0][s], 700, varied[0][(s * 7) % 60]};
    ref.push(frame);
  }
  const auto flat_j = ref.evaluate(0, 1);
  EXPECT_FALSE(flat_j.valid);
  EXPECT_TRUE(flat_j.r.empty());
  EXPECT_FALSE(ref.evaluate(1, 2).valid);  // flat i
  EXPECT_TRUE(ref.evaluate(0, 2).valid);
}

TEST(BatchReference, FlatAtOneLagOnlyIsInvalid) {
  // w = 4, T = 3: at u = 9 the window of j at d = T covers s = 0..3. Hold j flat there.
  BatchReference ref(2, 4, 3, 8);
  const std::uint16_t j_codes[11] = {50, 50, 50, 50, 90, 20, 70, 10, 60, 30, 80};
  for (std::size_t s = 0; s < 10; ++s) {
    const std::uint16_t frame[2] = {static_cast<std::uint16_t>((s * 37) % 200), j_codes[s]};
    ref.push(frame);
  }
  ASSERT_TRUE(ref.ready());
  EXPECT_EQ(ref.variance_numerator(1, ref.instant() - 3), 0);
  EXPECT_GT(ref.variance_numerator(1, ref.instant() - 2), 0);
  EXPECT_FALSE(ref.evaluate(0, 1).valid);
  const std::uint16_t frame[2] = {17, j_codes[10]};
  ref.push(frame);
  EXPECT_TRUE(ref.evaluate(0, 1).valid);
}

TEST(BatchReference, DelayedCopyGivesTheSignedLag) {
  constexpr int kDelay = 4;
  const Codes walk = random_walks(1, 150, 12, 5);
  // Sensor 1 sees what sensor 0 saw kDelay samples earlier (it sees the change later):
  // X_0(t) matches X_1(t + kDelay), so tdoa = -kDelay. Sensor 2 sees it kDelay earlier.
  BatchReference ref(3, 20, 9, 12);
  for (std::size_t s = kDelay; s + kDelay < 150; ++s) {
    const std::uint16_t frame[3] = {walk[0][s], walk[0][s - kDelay], walk[0][s + kDelay]};
    ref.push(frame);
  }
  const auto later = ref.evaluate(0, 1);
  ASSERT_TRUE(later.valid);
  EXPECT_EQ(later.tdoa, -kDelay);
  EXPECT_NEAR(later.peak, 1.0f, 1e-6f);
  const auto earlier = ref.evaluate(0, 2);
  ASSERT_TRUE(earlier.valid);
  EXPECT_EQ(earlier.tdoa, kDelay);
  EXPECT_NEAR(earlier.peak, 1.0f, 1e-6f);
  // Pair (1, 2): sensor 2 saw it 2*kDelay before sensor 1.
  EXPECT_EQ(ref.evaluate(1, 2).tdoa, 2 * kDelay);
}

TEST(BatchReference, EvaluateAllMatchesEvaluateAndReusesStorage) {
  constexpr std::size_t kSensors = 5;
  const Codes codes = random_walks(kSensors, 80, 12, 9);
  BatchReference ref(kSensors, 10, 7, 12);
  push_all(ref, codes, 0, 60);
  std::vector<BatchReference::PairResult> all(ref.pair_count());
  ref.evaluate_all(all);
  std::vector<const float*> storage;
  for (const auto& result : all) storage.push_back(result.r.data());
  push_all(ref, codes, 60, 80);
  ref.evaluate_all(all);
  for (std::size_t i = 0; i < kSensors; ++i) {
    for (std::size_t j = i + 1; j < kSensors; ++j) {
      const std::size_t p = pair_index(kSensors, i, j);
      const auto one = ref.evaluate(i, j);
      ASSERT_TRUE(one.valid);
      EXPECT_EQ(all[p].valid, one.valid);
      EXPECT_EQ(all[p].r, one.r);  // exact float equality, element by element
      EXPECT_EQ(all[p].peak, one.peak);
      EXPECT_EQ(all[p].tdoa, one.tdoa);
      EXPECT_EQ(all[p].similarity, one.similarity);
      EXPECT_EQ(all[p].r.data(), storage[p]);
    }
  }
}

TEST(BatchReference, CrossSumTruncatesModulo2To32) {
  // B = 16, every code 0: x = -32768, x^2 = 2^30, P = 4 * 2^30 = 2^32 -> 0 in int32.
  BatchReference ref(2, 4, 1, 16);
  for (int s = 0; s < 6; ++s) {
    const std::uint16_t frame[2] = {0, 0};
    ref.push(frame);
  }
  EXPECT_EQ(ref.cross_sum(0, 1, 0), std::int64_t{1} << 32);
  EXPECT_EQ(ref.cross_sum_truncated(0, 1, 0), 0);
}

TEST(BatchReference, RejectsMisuse) {
  EXPECT_THROW(BatchReference(0, 4, 1, 12), std::invalid_argument);
  EXPECT_THROW(BatchReference(2, 0, 1, 12), std::invalid_argument);
  EXPECT_THROW(BatchReference(2, 4, 1, 17), std::invalid_argument);
  BatchReference ref(2, 4, 1, 4);
  const std::uint16_t too_big[2] = {16, 0};
  EXPECT_THROW(ref.push(too_big), std::invalid_argument);
  const std::uint16_t short_frame[1] = {1};
  EXPECT_THROW(ref.push(short_frame), std::invalid_argument);
  EXPECT_THROW(ref.evaluate(1, 0), std::out_of_range);
  EXPECT_THROW(ref.cross_sum(0, 1, 2), std::out_of_range);
  std::vector<BatchReference::PairResult> wrong(2);
  EXPECT_THROW(ref.evaluate_all(wrong), std::invalid_argument);
  EXPECT_EQ(pair_index(4, 0, 1), 0u);
  EXPECT_EQ(pair_index(4, 0, 3), 2u);
  EXPECT_EQ(pair_index(4, 1, 2), 3u);
  EXPECT_EQ(pair_index(4, 2, 3), 5u);
}

}  // namespace
}  // namespace bodyschema::reference
