// The Cortex-M4 kernels of dsp/ against the portable ones, on the target itself (QEMU
// mps2-an386): the lag-sum catch-up, the correlation curve (R bit for bit, TDOA, peak,
// eq. 8 mean) and the partner-window statistics, on random data with extreme codes,
// flat windows, all-negative curves and exact ties. The host tests cannot run these
// (SMLAD, fixed-point VCVT); the host/target schema comparison runs them only on
// recorded streams. Prints "dsp kernels: OK" and returns 0, or names the first mismatch
// and returns 1. No heap, fixed-size static buffers.
#include <array>
#include <bit>
#include <cstddef>
#include <cstdint>

#include "correlation_kernels.hpp"
#include "dsp/lag_covariance.hpp"
#include "hal/semihost/semihosting.hpp"
#include "hal/semihost/text_line.hpp"
#include "lag_kernels.hpp"
#include "window_kernels.hpp"

namespace {

namespace dsp = bodyschema::dsp;
namespace detail = bodyschema::dsp::detail;
namespace semihost = bodyschema::hal::semihost;

// xorshift32: deterministic, no library state.
std::uint32_t g_rng = 2463534242U;
std::uint32_t next() {
  g_rng ^= g_rng << 13U;
  g_rng ^= g_rng >> 17U;
  g_rng ^= g_rng << 5U;
  return g_rng;
}
std::int32_t sample(std::int32_t lo, std::int32_t hi) {
  return lo + static_cast<std::int32_t>(next() % static_cast<std::uint32_t>(hi - lo + 1));
}
std::int32_t code() {  // centred 12-bit code, extremes often
  const std::uint32_t k = next() % 8;
  return k == 0 ? -2048 : k == 1 ? 2047 : sample(-2048, 2047);
}

int fail(const char* what, std::size_t a, std::size_t b) {
  semihost::TextLine<160> line;
  line << "dsp kernels: FAIL " << what << " (" << a << ", " << b << ")";
  semihost::write_line(line.view());
  return 1;
}

constexpr std::size_t kLags = 2 * 200 + 1;
constexpr std::size_t kStride = (kLags + 7) / 8 * 8;
constexpr std::size_t kWindow = 80;
std::array<std::uint32_t, 16> g_a;
std::array<std::uint32_t, kLags + 16> g_b;
std::array<std::int32_t, kLags> g_want;
std::array<std::int32_t, kLags> g_got;

int check_lag_kernel() {
  const detail::LagKernel arm = detail::lag_kernel_for(detail::Isa::armv7em);
  if (arm == nullptr) return fail("no armv7em lag kernel", 0, 0);
  for (std::size_t lags : {1U, 3U, 4U, 5U, 8U, 17U, 181U, 401U}) {
    for (std::size_t count = 1; count <= 13; ++count) {
      for (std::size_t r = 0; r < count; ++r) g_a[r] = detail::pack16(code(), -code());
      for (std::size_t m = 0; m < lags + count; ++m) g_b[m] = detail::pack16(code(), code());
      for (std::size_t l = 0; l < lags; ++l) {
        g_want[l] = g_got[l] = static_cast<std::int32_t>(next());
      }
      detail::lag_kernel_scalar(g_want.data(), lags, g_a.data(), count, g_b.data());
      arm(g_got.data(), lags, g_a.data(), count, g_b.data());
      for (std::size_t l = 0; l < lags; ++l) {
        if (g_want[l] != g_got[l]) return fail("lag kernel: lags, count", lags, count);
      }
    }
  }
  return 0;
}

// The curve up to 2T + 1 = 521: past 512 lags (T > 255) a padded curve goes through the
// armv7em variant's chunked driver, up to 512 through its one-pass block loop.
constexpr std::size_t kCurveStride = 528;
std::array<std::int32_t, kCurveStride> g_p;
std::array<std::int32_t, kCurveStride> g_sj;
std::array<float, kCurveStride> g_inv;
std::array<float, kCurveStride> g_r_want;
std::array<float, kCurveStride> g_r_got;

int compare_curve(const detail::CurveInput& in, std::size_t trial) {
  const detail::CurvePeak want = detail::curve_scalar(in, g_r_want.data());
  const detail::CurvePeak got = detail::curve_kernel_for(detail::Isa::armv7em)(in, g_r_got.data());
  for (std::size_t l = 0; l < in.lags; ++l) {
    if (std::bit_cast<std::uint32_t>(g_r_want[l]) != std::bit_cast<std::uint32_t>(g_r_got[l])) {
      return fail("curve: R differs at trial, lag", trial, l);
    }
  }
  if (want.lag != got.lag) return fail("curve: TDOA lag differs at trial, lag", trial, got.lag);
  if (std::bit_cast<std::uint32_t>(want.mean) != std::bit_cast<std::uint32_t>(got.mean) ||
      !(want.peak == got.peak)) {
    return fail("curve: mean or peak differs at trial", trial, 0);
  }
  return 0;
}

int check_curve() {
  if (detail::curve_kernel_for(detail::Isa::armv7em) == nullptr) {
    return fail("no armv7em curve kernel", 0, 0);
  }
  std::size_t trial = 0;
  // 2T + 1 lags: always odd (the tie rule is about the centre lag).
  for (std::size_t lags : {1U, 3U, 7U, 9U, 15U, 17U, 181U, 257U, 259U, 401U, 511U, 513U, 521U}) {
    for (int kind = 0; kind < 8; ++kind, ++trial) {
      // Sums as a real window would give them: |S| <= w 2^11, |P| <= w 2^22.
      const std::int32_t w = static_cast<std::int32_t>(kWindow);
      detail::CurveInput in;
      in.lags = lags;
      in.window = w;
      in.reference_sum = sample(-w * 2048, w * 2047);
      in.reference_inv = 1.0f / static_cast<float>(sample(1, 1 << 20));
      for (std::size_t l = 0; l < lags; ++l) {
        g_p[l] = sample(-w * 4194304, w * 4194304);
        g_sj[l] = sample(-w * 2048, w * 2047);
        g_inv[l] = 1.0f / static_cast<float>(sample(1, 1 << 20));
        if (kind == 1) g_p[l] = -(g_p[l] < 0 ? -g_p[l] : g_p[l]) - 1;  // mostly negative R
        if (kind == 2) g_p[l] = static_cast<std::int32_t>(l % 5) * 1000;  // many equal R
        if (kind == 3) {  // every R negative: P, S_i, S_j chosen so N < 0
          g_p[l] = -sample(1, 1 << 20);
          g_sj[l] = 0;
        }
        if (kind == 4) {  // a smooth peak, equal values either side of it
          const auto d = static_cast<std::int32_t>(l) - static_cast<std::int32_t>(lags / 3);
          g_p[l] = 1 << 24;
          g_p[l] -= (d < 0 ? -d : d) * 4096;
          g_sj[l] = 0;
          g_inv[l] = 1.0f / 1024.0f;
        }
        if (kind == 5) g_p[l] = 0;  // N = -S_i S_j
        if (kind == 6 || kind == 7) {  // a plateau of 7 equal largest R (tie rule), > 0 or < 0
          const auto d = static_cast<std::int32_t>(l) - static_cast<std::int32_t>(lags / 3);
          const std::int32_t off = (d < 0 ? -d : d) > 3 ? (d < 0 ? -d : d) - 3 : 0;
          g_p[l] = kind == 6 ? (1 << 24) - off * 4096 : -(1 << 20) - off * 64;
          g_sj[l] = 0;
          g_inv[l] = 1.0f / 1024.0f;
        }
      }
      in.sums = g_p.data();
      in.partner_sums = g_sj.data();
      in.partner_exact_sums = nullptr;
      in.partner_inv = g_inv.data();
      if (const int e = compare_curve(in, trial); e != 0) return e;
      // Padded as LagCovariance pads its partner (kPaddedPartner): the last block whole.
      for (std::size_t l = lags; l % 8 != 0; ++l) {
        g_p[l] = 0;
        g_sj[l] = 0;
        g_inv[l] = -0.0f;
      }
      in.padded = true;
      if (const int e = compare_curve(in, trial); e != 0) return e;
    }
  }
  return 0;
}

constexpr std::size_t kSamples = kLags - 1 + kWindow;
std::array<std::int16_t, kStride + kWindow> g_x;  // packing word m reads x[m + w], m < kStride
std::array<std::uint32_t, kStride> g_packed;
std::array<std::int32_t, kStride> g_sums_want;
std::array<std::int32_t, kStride> g_sums_got;
std::array<float, kStride> g_inv_want;
std::array<float, kStride> g_inv_got;

int check_stats() {
  const detail::WindowKernels scalar = detail::window_kernels_for(detail::Isa::scalar);
  const detail::WindowKernels arm = detail::window_kernels_for(detail::Isa::armv7em);
  if (arm.stats == nullptr || arm.pack == nullptr) return fail("no armv7em window kernels", 0, 0);
  std::size_t trial = 0;
  for (std::size_t lags : {1U, 7U, 8U, 9U, 181U, 401U}) {
    for (std::size_t window : {1U, 2U, 60U, kWindow}) {
      for (int kind = 0; kind < 3; ++kind, ++trial) {
        const std::size_t n = lags - 1 + window;
        for (std::size_t m = 0; m < n; ++m) {
          // kind 1: a flat stretch (a stuck sensor) inside; kind 2: saturated throughout.
          g_x[m] = static_cast<std::int16_t>(
              kind == 2 ? 2047 : (kind == 1 && m > n / 3 && m < n / 3 + window + 20) ? -7 : code());
        }
        // lags words, and at least w (the first window's samples, which the armv7em
        // statistics read from the packed words).
        const std::size_t whole = (lags + 7) / 8 * 8;
        const std::size_t words = whole > window ? whole : window;
        for (std::size_t m = 0; m < words; ++m) {
          g_packed[m] = detail::pack16(g_x[m], g_x[m + window]);
        }
        std::array<std::uint32_t, kStride> packed_arm{};
        arm.pack(packed_arm.data(), g_x.data(), g_x.data() + window, words);
        for (std::size_t m = 0; m < words; ++m) {
          if (packed_arm[m] != g_packed[m]) return fail("pack: trial, word", trial, m);
        }
        std::int32_t q_want = 0;
        std::int32_t q_got = 0;
        const std::size_t flat_want = scalar.stats(g_sums_want.data(), nullptr, g_inv_want.data(),
                                                   &q_want, g_x.data(), g_packed.data(), lags,
                                                   window);
        const std::size_t flat_got = arm.stats(g_sums_got.data(), nullptr, g_inv_got.data(),
                                               &q_got, g_x.data(), g_packed.data(), lags, window);
        if (flat_want != flat_got || q_want != q_got) {
          return fail("stats: flat count, trial", flat_got, trial);
        }
        for (std::size_t l = 0; l < lags; ++l) {
          const auto want_bits = std::bit_cast<std::uint32_t>(g_inv_want[l]);
          const auto got_bits = std::bit_cast<std::uint32_t>(g_inv_got[l]);
          if (g_sums_want[l] != g_sums_got[l] || want_bits != got_bits) {
            return fail("stats: trial, lag", trial, l);
          }
        }
      }
    }
  }
  // The catch-up's reference words: (lo, -hi), extremes included.
  for (std::size_t count : {1U, 2U, 9U, 10U}) {
    std::array<std::int16_t, 16> lo{};
    std::array<std::int16_t, 16> hi{};
    for (std::size_t m = 0; m < count; ++m) {
      lo[m] = static_cast<std::int16_t>(code());
      hi[m] = static_cast<std::int16_t>(code());
    }
    std::array<std::uint32_t, 16> want{};
    std::array<std::uint32_t, 16> got{};
    scalar.pack_reference(want.data(), lo.data(), hi.data(), count);
    arm.pack_reference(got.data(), lo.data(), hi.data(), count);
    if (want != got) return fail("pack_reference: count", count, 0);
  }
  return 0;
}

}  // namespace

int main() {
  if (const int e = check_lag_kernel(); e != 0) return e;
  if (const int e = check_curve(); e != 0) return e;
  if (const int e = check_stats(); e != 0) return e;
  semihost::write_line("dsp kernels: OK");
  return 0;
}
