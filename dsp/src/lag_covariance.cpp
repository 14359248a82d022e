#include "dsp/lag_covariance.hpp"

#include <cmath>

#include "lag_kernels.hpp"

namespace bodyschema::dsp {

namespace {

// float of an exact integer below 2^53, rounded once. Where a hardware double unit
// exists the value is formed in double (exact), which vectorises; elsewhere in int64.
// Both give the correctly rounded float of the same integer.
#if defined(__x86_64__) || defined(__aarch64__)
using Exact = double;
#else
using Exact = std::int64_t;
#endif

// 1 / sqrt(spread), 0 for a flat window. Written with selects only (no branch, no
// division by zero) so the partner loop vectorises.
inline float inverse_spread_of(Exact spread) {
  const float f = static_cast<float>(spread);
  const bool positive = f > 0.0f;
  const float r = 1.0f / std::sqrt(positive ? f : 1.0f);
  return positive ? r : 0.0f;
}

}  // namespace

float inverse_spread(std::int64_t spread) { return inverse_spread_of(static_cast<Exact>(spread)); }

bool LagCovariance::init(const LagCovarianceConfig& config, Arena& arena) {
  window_ = config.window;
  max_lag_ = config.max_lag;
  every_ = config.every;
  stride_ = lag_stride(config.max_lag);
  const std::size_t pairs = pair_count(config.sensors);
  const std::size_t packed_len = 2 * config.max_lag + config.every;

  if (!history_.init(config.sensors, history_length(config.window, config.max_lag, config.every),
                     config.adc_bits, arena)) {
    return false;
  }
  sums_ = arena.take<std::int32_t>(pairs * stride_);
  synced_ = arena.take<std::int64_t>(pairs);
  reference_sum_ = arena.take<std::int32_t>(config.sensors);
  reference_sq_sum_ = arena.take<std::int32_t>(config.sensors);
  partner_raw_ = arena.take<std::int16_t>(packed_len + config.window);
  partner_packed_ = arena.take<std::uint32_t>(packed_len);
  prefix_ = arena.take<std::int32_t>(2 * config.max_lag + config.window + 1);
  prefix_sq_ = arena.take<std::int32_t>(2 * config.max_lag + config.window + 1);
  partner_sums_ = arena.take<std::int32_t>(stride_);
  partner_inv_sd_ = arena.take<float>(stride_);
  reference_packed_ = arena.take<std::uint32_t>(config.every);
  if (arena.failed()) {
    return false;
  }
  // Before the first sample every window holds virtual zeros and every sum is 0.
  for (auto& t : synced_) {
    t = reference_time();
  }
  kernel_ = detail::select_lag_kernel();
  partner_ = PartnerWindow{};
  return true;
}

std::size_t LagCovariance::push(std::span<const std::uint16_t> codes) {
  const std::size_t clamped = history_.push(codes);
  // Reference-window sums follow t = newest - T: x_i(t) enters, x_i(t - w) leaves.
  // Exact integers, so the running sums equal a recomputation at every step.
  const std::int64_t t = reference_time();
  const auto w = static_cast<std::int64_t>(window_);
  for (std::size_t k = 0; k < history_.sensors(); ++k) {
    const std::int32_t in = history_.at(k, t);
    const std::int32_t out = history_.at(k, t - w);
    reference_sum_[k] += in - out;
    reference_sq_sum_[k] += in * in - out * out;
  }
  return clamped;
}

const PartnerWindow& LagCovariance::prepare_partner(std::size_t j, bool with_statistics) {
  const std::size_t lags = lag_count(max_lag_);
  const std::size_t packed_len = 2 * max_lag_ + every_;  // words a catch-up can touch
  const std::span<std::int16_t> raw = partner_raw_.first(packed_len + window_);
  history_.copy_newest_first(j, raw);
  std::uint32_t* packed = partner_packed_.data();
  const std::int16_t* x = raw.data();
  for (std::size_t m = 0; m < packed_len; ++m) {
    packed[m] = detail::pack16(x[m], x[m + window_]);
  }

  std::size_t flat = 0;
  if (with_statistics) {
    // Window ending at u - l covers raw[l .. l + w - 1]: differences of prefix sums.
    std::int32_t* c1 = prefix_.data();
    std::int32_t* c2 = prefix_sq_.data();
    const std::size_t span_len = lags - 1 + window_;
    c1[0] = 0;
    c2[0] = 0;
    for (std::size_t m = 0; m < span_len; ++m) {
      c1[m + 1] = c1[m] + x[m];
      c2[m + 1] = c2[m] + x[m] * x[m];
    }
    std::int32_t* sums = partner_sums_.data();
    float* inv = partner_inv_sd_.data();
    const auto w = static_cast<Exact>(window_);
    for (std::size_t l = 0; l < lags; ++l) {
      const std::int32_t sum = c1[l + window_] - c1[l];
      const std::int32_t sq_sum = c2[l + window_] - c2[l];
      sums[l] = sum;
      inv[l] = inverse_spread_of(w * static_cast<Exact>(sq_sum) -
                                 static_cast<Exact>(sum) * static_cast<Exact>(sum));
    }
    for (std::size_t l = 0; l < lags; ++l) {
      flat += inv[l] == 0.0f ? 1U : 0U;
    }
  }

  partner_.sensor = j;
  partner_.reference = reference_time();
  partner_.has_statistics = with_statistics;
  partner_.flat = flat != 0;
  partner_.packed = partner_packed_.first(packed_len);
  partner_.sums = partner_sums_.first(lags);
  partner_.inv_sd = partner_inv_sd_.first(lags);
  return partner_;
}

void LagCovariance::catch_up(std::size_t i, std::size_t j) {
  const std::size_t p = pair_index(i, j);
  const std::int64_t t = reference_time();
  const std::int64_t first = synced_[p] + 1;
  if (first > t) {
    return;
  }
  // Invariant (the schedule's): at most K samples pending, and partner j is current.
  const auto pending = static_cast<std::size_t>(t - first + 1);
  const auto w = static_cast<std::int64_t>(window_);
  std::int16_t entering[kReferenceChunk];
  std::int16_t leaving[kReferenceChunk];
  for (std::size_t done = 0; done < pending;) {
    const std::size_t len = pending - done < kReferenceChunk ? pending - done : kReferenceChunk;
    const std::int64_t last = first + static_cast<std::int64_t>(done + len) - 1;
    history_.copy_back_from(i, last, {entering, len});
    history_.copy_back_from(i, last - w, {leaving, len});
    for (std::size_t r = 0; r < len; ++r) {
      // entering[r] is x_i(last - r): sample k = done + len - 1 - r of the catch-up.
      reference_packed_[done + len - 1 - r] = detail::pack16(entering[r], -leaving[r]);
    }
    done += len;
  }
  kernel_(sums_.data() + p * stride_, lag_count(max_lag_), reference_packed_.data(), pending,
          partner_packed_.data());
  synced_[p] = t;
}

void LagCovariance::sync_all() {
  for (std::size_t j = 1; j < sensors(); ++j) {
    prepare_partner(j, false);
    for (std::size_t i = 0; i < j; ++i) {
      catch_up(i, j);
    }
  }
}

WindowStats LagCovariance::reference_window(std::size_t i) const {
  WindowStats s;
  s.sum = reference_sum_[i];
  s.sq_sum = reference_sq_sum_[i];
  s.spread = static_cast<std::int64_t>(window_) * s.sq_sum - std::int64_t{s.sum} * s.sum;
  s.inv_sd = inverse_spread(s.spread);
  return s;
}

}  // namespace bodyschema::dsp
