#include "dsp/cross_correlation.hpp"

#include "correlation_kernels.hpp"

namespace bodyschema::dsp {

float lag_mean(std::span<const float> r) {
  float acc[8] = {0.f, 0.f, 0.f, 0.f, 0.f, 0.f, 0.f, 0.f};
  for (std::size_t l = 0; l < r.size(); ++l) {
    acc[l % 8] += r[l];
  }
  const float total =
      ((acc[0] + acc[1]) + (acc[2] + acc[3])) + ((acc[4] + acc[5]) + (acc[6] + acc[7]));
  return total / static_cast<float>(r.size());
}

PairEstimate correlate(std::span<const std::int32_t> sums, const WindowStats& reference,
                       const PartnerWindow& partner, std::size_t window, std::size_t max_lag,
                       std::span<float> r) {
  PairEstimate out;
  if (reference.spread <= 0 || partner.flat || !partner.has_statistics) {
    return out;
  }
  detail::CurveInput in;
  in.sums = sums.data();
  in.partner_sums = partner.sums.data();
  in.partner_exact_sums = partner.exact_sums.empty() ? nullptr : partner.exact_sums.data();
  in.partner_inv = partner.inv_sd.data();
  in.lags = lag_count(max_lag);
  in.window = static_cast<std::int32_t>(window);
  in.reference_sum = reference.sum;
  in.reference_inv = reference.inv_sd;
  in.padded = partner.padded;  // r holds lag_stride(max_lag) floats
  const detail::CurvePeak peak = detail::curve_kernel()(in, r.data());
  out.valid = true;
  out.tdoa = static_cast<std::int16_t>(static_cast<std::int32_t>(peak.lag) -
                                       static_cast<std::int32_t>(max_lag));
  out.peak = peak.peak;
  out.similarity = peak.mean;
  return out;
}

}  // namespace bodyschema::dsp
