// Every lag-kernel variant must give the portable scalar kernel's sums bit for bit.
#include "../../dsp/src/lag_kernels.hpp"

#include <gtest/gtest.h>

#include <cstdio>
#include <random>
#include <vector>

namespace bodyschema::dsp::detail {
namespace {

TEST(LagKernels, SelectedVariantMatchesScalarOnExtremeValues) {
  std::mt19937 rng(3);
  std::uniform_int_distribution<int> sample(-2048, 2047);
  for (std::size_t lags : {1U, 3U, 7U, 8U, 15U, 16U, 17U, 181U, 401U}) {
    for (std::size_t count : {1U, 2U, 10U, 16U}) {
      std::vector<std::uint32_t> a(count);
      std::vector<std::uint32_t> b(lags + count);
      for (auto& v : a) {
        const int x = (rng() % 4 == 0) ? -2048 : sample(rng);
        v = pack16(x, -((rng() % 4 == 0) ? 2048 : sample(rng)));
      }
      for (auto& v : b) {
        v = pack16((rng() % 4 == 0) ? -2048 : sample(rng), sample(rng));
      }
      std::vector<std::int32_t> want(lags), got(lags);
      for (std::size_t l = 0; l < lags; ++l) {
        want[l] = got[l] = static_cast<std::int32_t>(rng() % 1000000) - 500000;
      }
      lag_kernel_scalar(want.data(), lags, a.data(), count, b.data());
      select_lag_kernel()(got.data(), lags, a.data(), count, b.data());
      ASSERT_EQ(want, got) << lag_kernel_name() << " lags=" << lags << " count=" << count;
    }
  }
}

TEST(LagKernels, EveryVariantThisMachineRunsMatchesScalar) {
  // Not only the one select_lag_kernel() picks: each ISA level the build and the
  // processor support (SSE2, AVX2, AVX-512 here), on lag counts around every vector width.
  std::mt19937 rng(7);
  std::uniform_int_distribution<int> sample(-2048, 2047);
  std::size_t variants = 0;
  for (Isa isa : {Isa::sse2, Isa::avx2, Isa::avx512, Isa::armv7em}) {
    const LagKernel kernel = lag_kernel_for(isa);
    if (kernel == nullptr) {
      std::printf("lag kernel %s: not available on this build/processor\n", isa_name(isa));
      continue;
    }
    ++variants;
    for (std::size_t lags = 1; lags <= 70; ++lags) {
      for (std::size_t count : {1U, 3U, 10U, 17U}) {
        std::vector<std::uint32_t> a(count);
        std::vector<std::uint32_t> b(lags + count);
        for (auto& v : a) v = pack16((rng() % 3 == 0) ? -2048 : sample(rng), -sample(rng));
        for (auto& v : b) v = pack16(sample(rng), (rng() % 3 == 0) ? -2048 : sample(rng));
        std::vector<std::int32_t> want(lags), got(lags);
        for (std::size_t l = 0; l < lags; ++l) {
          want[l] = got[l] = static_cast<std::int32_t>(rng() % 1000000) - 500000;
        }
        lag_kernel_scalar(want.data(), lags, a.data(), count, b.data());
        kernel(got.data(), lags, a.data(), count, b.data());
        ASSERT_EQ(want, got) << isa_name(isa) << " lags=" << lags << " count=" << count;
      }
    }
  }
#if defined(__x86_64__)
  EXPECT_GE(variants, 1U) << "SSE2 is part of x86-64: at least it must be testable";
#endif
}

TEST(LagKernels, Dot2AddsEnteringAndRemovesLeavingProduct) {
  // (x_i(t), -x_i(t-w)) . (x_j(s), x_j(s-w)) = x_i(t) x_j(s) - x_i(t-w) x_j(s-w)
  EXPECT_EQ(dot2(pack16(7, -3), pack16(-5, 11)), 7 * -5 + -3 * 11);
  EXPECT_EQ(dot2(pack16(-2048, 2048), pack16(-2048, -2048)), 2048 * 2048 - 2048 * 2048);
}

}  // namespace
}  // namespace bodyschema::dsp::detail
