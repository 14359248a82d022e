#include "batch_reference.hpp"

#include <cmath>
#include <cstdlib>
#include <stdexcept>
#include <string>

namespace bodyschema::reference {

namespace {

std::int64_t as_signed(std::size_t v) { return static_cast<std::int64_t>(v); }

float inverse_sqrt(std::int64_t v) { return 1.0f / std::sqrt(static_cast<float>(v)); }

}  // namespace

BatchReference::BatchReference(std::size_t sensors, std::size_t window, std::size_t max_lag,
                               unsigned adc_bits)
    : sensors_(sensors),
      window_(window),
      max_lag_(max_lag),
      adc_bits_(adc_bits),
      pad_(window + 2 * max_lag),
      samples_(sensors, std::vector<std::int32_t>(pad_, 0)) {
  if (sensors < 1) throw std::invalid_argument("BatchReference: sensors must be >= 1");
  if (window < 1) throw std::invalid_argument("BatchReference: window (w) must be >= 1");
  if (adc_bits < 1 || adc_bits > 16) {
    throw std::invalid_argument("BatchReference: adc_bits must be in [1, 16]");
  }
}

void BatchReference::push(std::span<const std::uint16_t> codes) {
  if (codes.size() != sensors_) {
    throw std::invalid_argument("BatchReference::push: frame has " +
                                std::to_string(codes.size()) + " codes, expected " +
                                std::to_string(sensors_));
  }
  const std::uint32_t full_scale = 1u << adc_bits_;
  const std::int32_t mid = static_cast<std::int32_t>(full_scale / 2);
  for (std::size_t k = 0; k < sensors_; ++k) {
    if (codes[k] >= full_scale) {
      throw std::invalid_argument("BatchReference::push: code " + std::to_string(codes[k]) +
                                  " of sensor " + std::to_string(k) + " is not below 2^" +
                                  std::to_string(adc_bits_));
    }
  }
  for (std::size_t k = 0; k < sensors_; ++k) {
    samples_[k].push_back(static_cast<std::int32_t>(codes[k]) - mid);
  }
  ++pushed_;
}

bool BatchReference::ready() const {
  return newest() >= as_signed(window_ + 2 * max_lag_) - 1;
}

const std::int32_t* BatchReference::at(std::size_t k, std::int64_t s) const {
  const std::int64_t index = s + as_signed(pad_);
  if (k >= sensors_ || index < 0 || s > newest()) {
    throw std::out_of_range("BatchReference: sample " + std::to_string(s) + " of sensor " +
                            std::to_string(k) + " is outside the stored stream");
  }
  return samples_[k].data() + index;
}

std::int64_t BatchReference::sample(std::size_t k, std::int64_t s) const {
  if (s < 0) {
    if (k >= sensors_) throw std::out_of_range("BatchReference: sensor index out of range");
    return 0;
  }
  return *at(k, s);
}

std::int64_t BatchReference::window_sum(std::size_t k, std::int64_t e) const {
  std::int64_t sum = 0;
  for (std::size_t m = 0; m < window_; ++m) sum += sample(k, e - as_signed(m));
  return sum;
}

std::int64_t BatchReference::window_sq_sum(std::size_t k, std::int64_t e) const {
  std::int64_t sum = 0;
  for (std::size_t m = 0; m < window_; ++m) {
    const std::int64_t x = sample(k, e - as_signed(m));
    sum += x * x;
  }
  return sum;
}

void BatchReference::check_pair(std::size_t i, std::size_t j) const {
  if (!(i < j && j < sensors_)) {
    throw std::out_of_range("BatchReference: pair (" + std::to_string(i) + ", " +
                            std::to_string(j) + ") needs i < j < n");
  }
}

std::int64_t BatchReference::cross_sum(std::size_t i, std::size_t j, int d) const {
  check_pair(i, j);
  if (std::abs(static_cast<std::int64_t>(d)) > as_signed(max_lag_)) {
    throw std::out_of_range("BatchReference: lag " + std::to_string(d) + " outside [-T, T]");
  }
  const std::int64_t t = instant();
  std::int64_t sum = 0;
  for (std::size_t m = 0; m < window_; ++m) {
    const std::int64_t s = t - as_signed(m);
    sum += sample(i, s) * sample(j, s - d);
  }
  return sum;
}

std::int32_t BatchReference::cross_sum_truncated(std::size_t i, std::size_t j, int d) const {
  return static_cast<std::int32_t>(static_cast<std::uint32_t>(cross_sum(i, j, d)));
}

std::int64_t BatchReference::covariance_numerator(std::size_t i, std::size_t j, int d) const {
  const std::int64_t t = instant();
  return as_signed(window_) * cross_sum(i, j, d) - window_sum(i, t) * window_sum(j, t - d);
}

std::int64_t BatchReference::variance_numerator(std::size_t k, std::int64_t e) const {
  const std::int64_t s = window_sum(k, e);
  return as_signed(window_) * window_sq_sum(k, e) - s * s;
}

void BatchReference::evaluate_into(std::size_t i, std::size_t j, PairResult& out) const {
  out.valid = false;
  out.peak = 0.0f;
  out.tdoa = 0;
  out.similarity = 0.0f;
  out.r.clear();

  const std::int64_t w = as_signed(window_);
  const int max_lag = static_cast<int>(max_lag_);
  const std::int64_t t = instant();

  // Window of i ending at t: xi[0..w-1] = x_i(t-w+1 .. t), oldest first.
  const std::int32_t* xi = at(i, t - w + 1);
  std::int64_t sum_i = 0;
  std::int64_t sq_i = 0;
  for (std::int64_t m = 0; m < w; ++m) {
    sum_i += xi[m];
    sq_i += static_cast<std::int64_t>(xi[m]) * xi[m];
  }
  const std::int64_t var_i = w * sq_i - sum_i * sum_i;
  if (var_i <= 0) return;
  const float inv_i = inverse_sqrt(var_i);

  out.r.resize(lag_count());
  for (int d = -max_lag; d <= max_lag; ++d) {
    // Window of j ending at t - d, aligned sample for sample with xi.
    const std::int32_t* xj = at(j, t - d - w + 1);
    std::int64_t sum_j = 0;
    std::int64_t sq_j = 0;
    std::int64_t cross = 0;
    for (std::int64_t m = 0; m < w; ++m) {
      sum_j += xj[m];
      sq_j += static_cast<std::int64_t>(xj[m]) * xj[m];
      cross += static_cast<std::int64_t>(xi[m]) * xj[m];
    }
    const std::int64_t var_j = w * sq_j - sum_j * sum_j;
    if (var_j <= 0) {
      out.r.clear();
      return;
    }
    const std::int64_t numerator = w * cross - sum_i * sum_j;
    out.r[static_cast<std::size_t>(d + max_lag)] =
        static_cast<float>(numerator) * inv_i * inverse_sqrt(var_j);
  }
  out.valid = true;

  // Candidates in tie-break order 0, -1, +1, -2, +2, ...; only a strictly larger R wins.
  auto r_at = [&](int d) { return out.r[static_cast<std::size_t>(d + max_lag)]; };
  out.peak = r_at(0);
  out.tdoa = 0;
  for (int a = 1; a <= max_lag; ++a) {
    for (int d : {-a, a}) {
      if (r_at(d) > out.peak) {
        out.peak = r_at(d);
        out.tdoa = d;
      }
    }
  }

  float acc[8] = {0.0f, 0.0f, 0.0f, 0.0f, 0.0f, 0.0f, 0.0f, 0.0f};
  for (std::size_t l = 0; l < out.r.size(); ++l) acc[l % 8] += out.r[l];
  const float total = ((acc[0] + acc[1]) + (acc[2] + acc[3])) +
                      ((acc[4] + acc[5]) + (acc[6] + acc[7]));
  out.similarity = total / static_cast<float>(out.r.size());
}

BatchReference::PairResult BatchReference::evaluate(std::size_t i, std::size_t j) const {
  check_pair(i, j);
  PairResult result;
  evaluate_into(i, j, result);
  return result;
}

void BatchReference::evaluate_all(std::span<PairResult> out) const {
  if (out.size() != pair_count()) {
    throw std::invalid_argument("BatchReference::evaluate_all: out has " +
                                std::to_string(out.size()) + " entries, expected " +
                                std::to_string(pair_count()));
  }
  std::size_t p = 0;
  for (std::size_t i = 0; i < sensors_; ++i) {
    for (std::size_t j = i + 1; j < sensors_; ++j) evaluate_into(i, j, out[p++]);
  }
}

std::size_t pair_index(std::size_t sensors, std::size_t i, std::size_t j) {
  if (!(i < j && j < sensors)) throw std::out_of_range("pair_index: needs i < j < n");
  // Pairs before row i: (n-1) + (n-2) + ... + (n-i) = i*n - i*(i+1)/2.
  return i * sensors - i * (i + 1) / 2 + (j - i - 1);
}

}  // namespace bodyschema::reference
