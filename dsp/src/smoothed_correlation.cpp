#include "dsp/smoothed_correlation.hpp"

#include "smoothed_kernels.hpp"

namespace bodyschema::dsp {

bool SmoothedCorrelation::init(std::size_t sensors, std::size_t max_lag, std::size_t lag_step,
                               float rate, Arena& arena) {
  if (lag_step < 1 || lag_step > max_lag) {
    return false;
  }
  const std::size_t half = half_points(max_lag, lag_step);
  const std::size_t stride = lag_stride(half);
  numerator_ = arena.take<float>(pair_count(sensors) * stride);
  denominator_ = arena.take<float>(pair_count(sensors) * stride);
  partner_sd_ = arena.take<float>(stride);
  gathered_ = lag_step > 1 ? arena.take<float>(stride) : std::span<float>{};
  similarity_ = arena.take<float>(pair_count(sensors));
  peak_lag_ = arena.take<std::int16_t>(pair_count(sensors));
  if (arena.failed()) {
    return false;
  }
  lags_ = lag_count(half);
  stride_ = stride;
  half_ = half;
  max_lag_ = max_lag;
  lag_step_ = lag_step;
  first_ = max_lag - half * lag_step;
  rate_ = rate;
  partner_reference_ = -1;
  return true;
}

void SmoothedCorrelation::prepare_partner(const PartnerWindow& partner) {
  if (partner.sensor == partner_sensor_ && partner.reference == partner_reference_) {
    return;
  }
  for (std::size_t l = 0; l < lags_; ++l) {
    const float inv = partner.inv_sd[first_ + l * lag_step_];
    partner_sd_[l] = inv > 0.0f ? 1.0f / inv : 0.0f;
  }
  partner_sensor_ = partner.sensor;
  partner_reference_ = partner.reference;
}

float SmoothedCorrelation::update(std::size_t i, std::size_t j, std::span<const float> r,
                                  float reference_inv, const PartnerWindow& partner) {
  prepare_partner(partner);
  const std::size_t p = pair_index(i, j);
  float* a = numerator_.data() + p * stride_;
  float* b = denominator_.data() + p * stride_;
  const float sd_i = 1.0f / reference_inv;
  const float* points = r.data();
  if (lag_step_ > 1) {
    for (std::size_t l = 0; l < lags_; ++l) gathered_[l] = r[first_ + l * lag_step_];
    points = gathered_.data();
  }
  // A, B and the peak of A / B: detail::smoothed_scalar is the definition (the highest
  // interior local maximum, scanned outward from d = 0); the kernel is its fastest
  // bit-identical variant.
#if defined(__x86_64__)
  const detail::SmoothedKernel kernel = detail::smoothed_kernel();
#else
  constexpr detail::SmoothedKernel kernel = detail::smoothed_scalar;  // a direct call
#endif
  const std::size_t best = kernel(a, b, points, partner_sd_.data(), sd_i, rate_, lags_, half_);
  if (best == lags_) {
    similarity_[p] = 0.0f;  // monotone over the whole range: no delay seen
    peak_lag_[p] = 0;
    return 0.0f;
  }
  const float best_a = a[best];
  const float best_b = b[best];
  const float s = best_b > 0.0f ? best_a / best_b : 0.0f;
  similarity_[p] = s;
  peak_lag_[p] = static_cast<std::int16_t>(
      (static_cast<std::int32_t>(best) - static_cast<std::int32_t>(half_)) *
      static_cast<std::int32_t>(lag_step_));
  return s;
}

float SmoothedCorrelation::zero_lag(std::size_t i, std::size_t j) const {
  const std::size_t p = (i < j ? pair_index(i, j) : pair_index(j, i)) * stride_ + half_;
  const float b = denominator_[p];
  return b > 0.0f ? numerator_[p] / b : 0.0f;
}

void SmoothedCorrelation::curve(std::size_t i, std::size_t j, std::span<float> out) const {
  const std::size_t p = pair_index(i, j);
  const float* a = numerator_.data() + p * stride_;
  const float* b = denominator_.data() + p * stride_;
  for (std::size_t l = 0; l < lags_ && l < out.size(); ++l) {
    out[l] = b[l] > 0.0f ? a[l] / b[l] : 0.0f;
  }
}

}  // namespace bodyschema::dsp
