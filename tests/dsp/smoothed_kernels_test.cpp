// Every smoothed-curve kernel variant this machine runs must give the portable scalar
// kernel's A, B and peak lag bit for bit — including curves with plateaus and exact
// ties of the cross-multiplied comparisons, where the scan order decides, and curves
// without an interior maximum.
#include "../../dsp/src/smoothed_kernels.hpp"

#include <gtest/gtest.h>

#include <cstdio>
#include <cstring>
#include <random>
#include <vector>

#include "dsp/estimator_config.hpp"

namespace bodyschema::dsp::detail {
namespace {

struct State {
  std::vector<float> a, b;
};

// One evaluation's inputs. `levels` > 0 draws R and the partner's spreads from that many
// values, so that A / B repeats values and the tie rule decides.
struct Input {
  std::vector<float> r, partner_sd;
  float sd_i = 1.0f;
};

// `flat_runs`: the partner's spread is 0 (a flat window: prepare_partner's sd 0) in runs
// around the bit-set word boundaries, so A = B = 0 there and every comparison ties; and
// some R are -0.
Input make_input(std::mt19937& rng, std::size_t lags, int levels, bool flat_runs = false) {
  Input in;
  in.r.resize(lags);
  in.partner_sd.resize(lags);
  std::uniform_real_distribution<float> unit(-1.0f, 1.0f);
  std::uniform_real_distribution<float> spread(50.0f, 5000.0f);
  std::uniform_int_distribution<int> level(0, levels > 0 ? levels - 1 : 0);
  for (std::size_t l = 0; l < lags; ++l) {
    in.r[l] = levels > 0 ? static_cast<float>(level(rng)) / static_cast<float>(levels) : unit(rng);
    in.partner_sd[l] = levels > 0 ? 1000.0f : spread(rng);
    if (flat_runs) {
      const std::size_t k = l % 64;
      if (k <= 2 || k >= 62 || l % 17 == 5) in.partner_sd[l] = 0.0f;
      if (l % 13 == 0) in.r[l] = -0.0f;
    }
  }
  in.sd_i = levels > 0 ? 2.0f : spread(rng);
  return in;
}

std::vector<Isa> variants() {
  std::vector<Isa> v;
  for (const Isa isa : {Isa::sse2, Isa::avx2, Isa::avx512}) {
    if (smoothed_kernel_for(isa) != nullptr && smoothed_kernel_for(isa) != smoothed_scalar) {
      v.push_back(isa);
    }
  }
  return v;
}

// Folds `folds` evaluations into a fresh state with the scalar kernel and with `isa`'s,
// and requires the same bits after every fold.
void expect_same(Isa isa, std::size_t max_lag, int levels, std::size_t folds,
                 std::uint32_t seed, const char* what, bool flat_runs = false) {
  const std::size_t lags = lag_count(max_lag);
  const SmoothedKernel kernel = smoothed_kernel_for(isa);
  ASSERT_NE(kernel, nullptr);
  std::mt19937 rng(seed);
  State s{std::vector<float>(lags, 0.0f), std::vector<float>(lags, 0.0f)};
  State v = s;
  const float rate = 0.003f;
  for (std::size_t f = 0; f < folds; ++f) {
    const Input in = make_input(rng, lags, levels, flat_runs);
    const std::size_t want = smoothed_scalar(s.a.data(), s.b.data(), in.r.data(),
                                             in.partner_sd.data(), in.sd_i, rate, lags, max_lag);
    const std::size_t got = kernel(v.a.data(), v.b.data(), in.r.data(), in.partner_sd.data(),
                                   in.sd_i, rate, lags, max_lag);
    ASSERT_EQ(got, want) << isa_name(isa) << " " << what << " T=" << max_lag << " fold " << f;
    ASSERT_EQ(std::memcmp(v.a.data(), s.a.data(), lags * sizeof(float)), 0)
        << isa_name(isa) << " " << what << " T=" << max_lag << " A differs at fold " << f;
    ASSERT_EQ(std::memcmp(v.b.data(), s.b.data(), lags * sizeof(float)), 0)
        << isa_name(isa) << " " << what << " T=" << max_lag << " B differs at fold " << f;
  }
}

TEST(SmoothedKernels, EveryVariantMatchesTheScalarOne) {
  const std::vector<Isa> vs = variants();
  if (vs.empty()) {
    GTEST_SKIP() << "this build or processor has no vector smoothed-curve kernel; only the "
                    "scalar one runs";
  }
  for (const Isa isa : vs) {
    std::printf("smoothed kernel variant %s against the scalar one\n", isa_name(isa));
    for (const std::size_t t : {1U, 2U, 3U, 4U, 7U, 8U, 9U, 31U, 32U, 33U, 63U, 64U, 90U, 120U,
                                200U, static_cast<unsigned>(kMaxLag)}) {
      expect_same(isa, t, 0, 40, 11U + static_cast<std::uint32_t>(t), "random");
      // Two and three levels: plateaus everywhere, exact ties of A(x) B(y) and A(y) B(x).
      expect_same(isa, t, 2, 40, 23U + static_cast<std::uint32_t>(t), "two levels");
      expect_same(isa, t, 3, 40, 37U + static_cast<std::uint32_t>(t), "three levels");
      // Flat partner windows in runs across the word boundaries (A = B = 0), and -0.
      expect_same(isa, t, 0, 40, 41U + static_cast<std::uint32_t>(t), "flat runs", true);
      expect_same(isa, t, 2, 40, 43U + static_cast<std::uint32_t>(t), "flat runs, levels", true);
    }
  }
}

TEST(SmoothedKernels, MonotoneAndFlatCurvesHaveNoPeakInEveryVariant) {
  std::vector<Isa> all = variants();
  all.insert(all.begin(), Isa::scalar);
  for (const Isa isa : all) {
    const SmoothedKernel kernel = smoothed_kernel_for(isa);
    ASSERT_NE(kernel, nullptr);
    for (const std::size_t t : {1U, 5U, 90U}) {
      const std::size_t lags = lag_count(t);
      std::vector<float> a(lags, 0.0f), b(lags, 0.0f), r(lags), sd(lags, 100.0f);
      // Rising over all lags: its maximum is at the end, which never counts.
      for (std::size_t l = 0; l < lags; ++l) r[l] = static_cast<float>(l) / static_cast<float>(lags);
      EXPECT_EQ(kernel(a.data(), b.data(), r.data(), sd.data(), 3.0f, 0.5f, lags, t), lags)
          << isa_name(isa) << " rising T=" << t;
      // Flat: every interior lag is a local maximum (no neighbour above it); the centre
      // comes first and nothing is above it.
      std::vector<float> a2(lags, 0.0f), b2(lags, 0.0f), flat(lags, 0.25f);
      EXPECT_EQ(kernel(a2.data(), b2.data(), flat.data(), sd.data(), 3.0f, 0.5f, lags, t), t)
          << isa_name(isa) << " flat T=" << t;
    }
  }
}

TEST(SmoothedKernels, ThePeakIsTheHighestInteriorMaximumNearestTheCentre) {
  // Two equal interior maxima at d = -4 and d = +4, a higher one at d = +9, and the
  // highest values at the ends (which never count): +9 wins; with +9 removed, -4 (the
  // negative lag at equal distance) does.
  std::vector<Isa> all = variants();
  all.insert(all.begin(), Isa::scalar);
  for (const Isa isa : all) {
    const SmoothedKernel kernel = smoothed_kernel_for(isa);
    const std::size_t t = 20, lags = lag_count(t);
    for (const bool with_high : {true, false}) {
      std::vector<float> a(lags, 0.0f), b(lags, 0.0f), r(lags, 0.1f), sd(lags, 1.0f);
      r[t - 4] = r[t + 4] = 0.5f;
      if (with_high) r[t + 9] = 0.7f;
      r[0] = r[lags - 1] = 0.9f;
      r[1] = r[lags - 2] = 0.8f;
      const std::size_t got = kernel(a.data(), b.data(), r.data(), sd.data(), 1.0f, 1.0f, lags, t);
      EXPECT_EQ(got, with_high ? t + 9 : t - 4) << isa_name(isa);
    }
  }
}

}  // namespace
}  // namespace bodyschema::dsp::detail
