#include "dsp/cross_correlation.hpp"

namespace bodyschema::dsp {

namespace {

// Exact numerator w P - S_i S_j rounded once to float. On targets with a hardware
// double unit the products are exact in double (|w P| < 2^43, |S_i S_j| < 2^46), which
// vectorises; elsewhere int64. Both give the correctly rounded float of the same integer.
inline float numerator(std::int32_t w, std::int32_t p, std::int32_t si, std::int32_t sj) {
#if defined(__x86_64__) || defined(__aarch64__)
  return static_cast<float>(static_cast<double>(w) * static_cast<double>(p) -
                            static_cast<double>(si) * static_cast<double>(sj));
#else
  return static_cast<float>(std::int64_t{w} * p - std::int64_t{si} * sj);
#endif
}

// The hot loop: elementwise, so it vectorises without changing a single rounding.
#if defined(__x86_64__) && defined(__linux__)
__attribute__((target_clones("avx2", "default")))
#endif
void correlation_curve(float* rr, std::size_t lags, std::int32_t w, const std::int32_t* p,
                       std::int32_t si, const std::int32_t* sj, float inv_i, const float* inv_j) {
  for (std::size_t l = 0; l < lags; ++l) {
    rr[l] = (numerator(w, p[l], si, sj[l]) * inv_i) * inv_j[l];
  }
}

}  // namespace

float lag_mean(std::span<const float> r) {
  float acc[8] = {0.f, 0.f, 0.f, 0.f, 0.f, 0.f, 0.f, 0.f};
  std::size_t l = 0;
  for (; l + 8 <= r.size(); l += 8) {
    for (std::size_t lane = 0; lane < 8; ++lane) {
      acc[lane] += r[l + lane];
    }
  }
  for (std::size_t lane = 0; l < r.size(); ++l, ++lane) {
    acc[lane] += r[l];
  }
  const float total = ((acc[0] + acc[1]) + (acc[2] + acc[3])) + ((acc[4] + acc[5]) + (acc[6] + acc[7]));
  return total / static_cast<float>(r.size());
}

PairEstimate correlate(std::span<const std::int32_t> sums, const WindowStats& reference,
                       const PartnerWindow& partner, std::size_t window, std::size_t max_lag,
                       std::span<float> r) {
  PairEstimate out;
  if (reference.spread <= 0 || partner.flat || !partner.has_statistics) {
    return out;
  }
  const std::size_t lags = 2 * max_lag + 1;
  const auto w = static_cast<std::int32_t>(window);
  const std::int32_t si = reference.sum;
  const float inv_i = reference.inv_sd;
  const std::int32_t* p = sums.data();
  const std::int32_t* sj = partner.sums.data();
  const float* inv_j = partner.inv_sd.data();
  float* rr = r.data();

  correlation_curve(rr, lags, w, p, si, sj, inv_i, inv_j);

  float lane_max[8] = {-2.f, -2.f, -2.f, -2.f, -2.f, -2.f, -2.f, -2.f};
  std::size_t l = 0;
  for (; l + 8 <= lags; l += 8) {
    for (std::size_t lane = 0; lane < 8; ++lane) {
      lane_max[lane] = rr[l + lane] > lane_max[lane] ? rr[l + lane] : lane_max[lane];
    }
  }
  float best = -2.f;
  for (; l < lags; ++l) {
    best = rr[l] > best ? rr[l] : best;
  }
  for (float m : lane_max) {
    best = m > best ? m : best;
  }

  // Nearest lag to zero attaining the maximum; negative lag first on a tie.
  std::size_t best_l = max_lag;
  for (std::size_t delta = 0; delta <= max_lag; ++delta) {
    if (rr[max_lag - delta] == best) {
      best_l = max_lag - delta;
      break;
    }
    if (rr[max_lag + delta] == best) {
      best_l = max_lag + delta;
      break;
    }
  }

  out.valid = true;
  out.tdoa = static_cast<std::int16_t>(static_cast<std::int32_t>(best_l) -
                                       static_cast<std::int32_t>(max_lag));
  out.peak = best;
  out.similarity = lag_mean(std::span<const float>(rr, lags));
  return out;
}

}  // namespace bodyschema::dsp
