#include "dsp/smoothed_correlation.hpp"

namespace bodyschema::dsp {

bool SmoothedCorrelation::init(std::size_t sensors, std::size_t max_lag, float rate,
                               Arena& arena) {
  const std::size_t stride = lag_stride(max_lag);
  numerator_ = arena.take<float>(pair_count(sensors) * stride);
  denominator_ = arena.take<float>(pair_count(sensors) * stride);
  partner_sd_ = arena.take<float>(stride);
  similarity_ = arena.take<float>(pair_count(sensors));
  peak_lag_ = arena.take<std::int16_t>(pair_count(sensors));
  if (arena.failed()) {
    return false;
  }
  lags_ = lag_count(max_lag);
  stride_ = stride;
  max_lag_ = max_lag;
  rate_ = rate;
  partner_reference_ = -1;
  return true;
}

void SmoothedCorrelation::prepare_partner(const PartnerWindow& partner) {
  if (partner.sensor == partner_sensor_ && partner.reference == partner_reference_) {
    return;
  }
  for (std::size_t l = 0; l < lags_; ++l) {
    const float inv = partner.inv_sd[l];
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
  const float rate = rate_;
  for (std::size_t l = 0; l < lags_; ++l) {
    const float weight = sd_i * partner_sd_[l];
    a[l] += rate * (weight * r[l] - a[l]);
    b[l] += rate * (weight - b[l]);
  }
  // The highest interior local maximum of a / b (compared by cross-multiplication,
  // b > 0 once folded). A curve that keeps rising to d = +-T has its maximum outside
  // the lags searched: slowly varying independent signals do that, a delay does not,
  // so the ends never count. Ties keep the lag nearest to d = 0, then the negative one.
  const auto above = [&](std::size_t x, std::size_t y) { return a[x] * b[y] > a[y] * b[x]; };
  const auto is_peak = [&](std::size_t l) {
    return l > 0 && l + 1 < lags_ && !above(l - 1, l) && !above(l + 1, l);
  };
  std::size_t best = lags_;  // none yet
  for (std::size_t delta = 0; delta < max_lag_; ++delta) {
    for (const std::size_t l : {max_lag_ - delta, max_lag_ + delta}) {
      if (is_peak(l) && (best == lags_ || above(l, best))) {
        best = l;
      }
      if (delta == 0) break;
    }
  }
  if (best == lags_) {
    similarity_[p] = 0.0f;  // monotone over the whole range: no delay seen
    peak_lag_[p] = 0;
    return 0.0f;
  }
  const float best_a = a[best];
  const float best_b = b[best];
  const float s = best_b > 0.0f ? best_a / best_b : 0.0f;
  similarity_[p] = s;
  peak_lag_[p] = static_cast<std::int16_t>(static_cast<std::int32_t>(best) -
                                           static_cast<std::int32_t>(max_lag_));
  return s;
}

float SmoothedCorrelation::zero_lag(std::size_t i, std::size_t j) const {
  const std::size_t p = (i < j ? pair_index(i, j) : pair_index(j, i)) * stride_ + max_lag_;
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
