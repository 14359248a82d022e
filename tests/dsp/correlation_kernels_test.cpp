// Every correlation-kernel variant this machine runs must give the portable scalar
// kernel's curve, peak lag and eq. 8 mean bit for bit, and the peak lag must follow the
// documented rule (the maximum nearest the centre, the lower lag on a tie) — including
// curves with many equal values, where the rule is what decides.
#include "../../dsp/src/correlation_kernels.hpp"

#include <gtest/gtest.h>

#include <bit>
#include <cstdio>
#include <random>
#include <vector>

namespace bodyschema::dsp::detail {
namespace {

struct Curve {
  std::vector<std::int32_t> sums;
  std::vector<std::int32_t> partner_sums;
  std::vector<double> partner_exact;
  std::vector<float> partner_inv;
  CurveInput in;
};

// `levels` > 0 draws the pair sums from that many values and holds the partner's window
// statistics constant, so the curve repeats values and the tie rule decides the lag.
Curve make_curve(std::mt19937& rng, std::size_t lags, int levels, bool exact) {
  Curve c;
  const std::size_t padded = lag_stride((lags - 1) / 2) + 16;
  c.sums.assign(padded, 0);
  c.partner_sums.assign(padded, 0);
  c.partner_exact.assign(padded, 0.0);
  c.partner_inv.assign(padded, 0.0f);
  std::uniform_int_distribution<std::int32_t> sum(-2'000'000'000, 2'000'000'000);
  std::uniform_int_distribution<std::int32_t> window_sum(-122'880, 122'880);
  // |w P - S_i S_j| < 1.4e11, so inverses below 2.7e-6 keep |R| < 1, as real curves are
  // (the kernels start their maxima at -2).
  std::uniform_real_distribution<float> inv(1e-7f, 2.7e-6f);
  const std::int32_t s = window_sum(rng);
  const float v = inv(rng);
  for (std::size_t l = 0; l < lags; ++l) {
    c.sums[l] = levels > 0 ? static_cast<std::int32_t>(rng() % static_cast<unsigned>(levels)) * 1000
                           : sum(rng);
    c.partner_sums[l] = levels > 0 ? s : window_sum(rng);
    c.partner_exact[l] = static_cast<double>(c.partner_sums[l]);
    c.partner_inv[l] = levels > 0 ? v : inv(rng);
  }
  c.in.sums = c.sums.data();
  c.in.partner_sums = c.partner_sums.data();
  c.in.partner_exact_sums = exact ? c.partner_exact.data() : nullptr;
  c.in.partner_inv = c.partner_inv.data();
  c.in.lags = lags;
  c.in.window = 60;
  c.in.reference_sum = window_sum(rng);
  c.in.reference_inv = inv(rng);
  return c;
}

// The documented rule, written out: the largest R, nearest the centre, lower on a tie.
std::size_t expected_lag(const std::vector<float>& r, std::size_t lags) {
  float best = r[0];
  for (std::size_t l = 1; l < lags; ++l) best = r[l] > best ? r[l] : best;
  const std::size_t centre = (lags - 1) / 2;
  for (std::size_t d = 0; d <= centre; ++d) {
    if (r[centre - d] == best) return centre - d;
    if (centre + d < lags && r[centre + d] == best) return centre + d;
  }
  return lags;  // not reached
}

TEST(CorrelationKernels, EveryVariantThisMachineRunsMatchesScalarAndTheTieRule) {
  std::mt19937 rng(11);
  std::size_t variants = 0;
  for (Isa isa : {Isa::sse2, Isa::avx2, Isa::avx512, Isa::armv7em}) {
    const CurveKernel kernel = curve_kernel_for(isa);
    if (kernel == nullptr) {
      std::printf("curve kernel %s: not available on this build/processor\n", isa_name(isa));
      continue;
    }
    ++variants;
    std::size_t ties = 0;
    for (std::size_t t = 0; t <= 200; ++t) {
      const std::size_t lags = 2 * t + 1;
      for (int levels : {0, 2, 3, 1}) {
        for (bool exact : {true, false}) {
          const Curve c = make_curve(rng, lags, levels, exact);
          std::vector<float> want(c.sums.size(), 0.0f);
          std::vector<float> got(c.sums.size(), 0.0f);
          const CurvePeak w = curve_scalar(c.in, want.data());
          const CurvePeak g = kernel(c.in, got.data());
          for (std::size_t l = 0; l < lags; ++l) {
            ASSERT_EQ(std::bit_cast<std::uint32_t>(want[l]), std::bit_cast<std::uint32_t>(got[l]))
                << isa_name(isa) << " lags=" << lags << " l=" << l;
          }
          ASSERT_EQ(w.lag, g.lag) << isa_name(isa) << " lags=" << lags << " levels=" << levels;
          ASSERT_EQ(std::bit_cast<std::uint32_t>(w.mean), std::bit_cast<std::uint32_t>(g.mean))
              << isa_name(isa) << " lags=" << lags;
          ASSERT_EQ(w.peak, g.peak) << isa_name(isa) << " lags=" << lags;
          ASSERT_EQ(g.lag, expected_lag(got, lags)) << isa_name(isa) << " lags=" << lags;
          std::size_t at_peak = 0;
          for (std::size_t l = 0; l < lags; ++l) at_peak += got[l] == g.peak ? 1U : 0U;
          ties += at_peak > 1 ? 1U : 0U;
        }
      }
    }
    EXPECT_GT(ties, 500U) << "the inputs must exercise the tie rule";
  }
#if defined(__x86_64__)
  EXPECT_GE(variants, 1U);
#endif
}

TEST(CorrelationKernels, EqualPeaksAtEveryDistanceFromTheCentreTakeTheNearestLowerOne) {
  // Two equal maxima at every pair of distances (d below, d or d + 1 above the centre),
  // on curves of positive and of negative values: every ring of the outward scan, ties
  // across a ring's edge and the shortened rings at the ends are exercised.
  std::size_t cases = 0;
  for (Isa isa : {Isa::sse2, Isa::avx2, Isa::avx512, Isa::armv7em}) {
    const CurveKernel kernel = curve_kernel_for(isa);
    if (kernel == nullptr) continue;
    for (std::size_t t : {1U, 7U, 8U, 9U, 15U, 16U, 17U, 90U, 200U}) {
      const std::size_t lags = 2 * t + 1;
      for (std::int32_t base : {-900, 100}) {  // every R negative, or positive
        for (std::size_t below = 0; below <= t; ++below) {
          for (std::size_t extra : {0U, 1U}) {
            const std::size_t above = below + extra;
            if (above > t) continue;
            std::mt19937 rng(static_cast<unsigned>(t * 1000 + below));
            Curve c = make_curve(rng, lags, 1, true);  // constant partner statistics
            for (std::size_t l = 0; l < lags; ++l) c.sums[l] = base;
            c.sums[t - below] = c.sums[t + above] = base + 500;  // the two maxima
            c.in.reference_sum = 0;                             // R follows P
            std::vector<float> r(c.sums.size(), 0.0f);
            std::vector<float> want(c.sums.size(), 0.0f);
            const CurvePeak g = kernel(c.in, r.data());
            const CurvePeak w = curve_scalar(c.in, want.data());
            ASSERT_EQ(g.lag, t - below) << isa_name(isa) << " T=" << t << " below=" << below
                                        << " above=" << above << " base=" << base;
            ASSERT_EQ(w.lag, g.lag);
            ++cases;
          }
        }
      }
    }
  }
  EXPECT_GT(cases, 1000U);
}

}  // namespace
}  // namespace bodyschema::dsp::detail
