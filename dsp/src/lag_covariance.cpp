#include "dsp/lag_covariance.hpp"

#include <cmath>

#include "exact_float.hpp"
#include "lag_kernels.hpp"
#include "window_kernels.hpp"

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
#if defined(__x86_64__) || defined(__aarch64__)
  const float f = static_cast<float>(spread);
#else
  const float f = detail::exact_float(spread);  // no library call on a single-precision FPU
#endif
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
  const std::size_t depth = history_length(config.window, config.max_lag, config.every);

  if (!history_.init(config.sensors, depth, config.adc_bits, arena)) {
    return false;
  }
  sums_ = arena.take<std::int32_t>(pairs * stride_);
  synced_ = arena.take<std::int64_t>(pairs);
  reference_sum_ = arena.take<std::int32_t>(config.sensors);
  reference_sq_sum_ = arena.take<std::int32_t>(config.sensors);
  partner_raw_ = arena.take<std::int16_t>(kPartnerRaw ? depth : 0);
  // 64-byte aligned (the arena gives 32): the AVX-512 kernel loads whole cache lines.
  const std::span<std::uint32_t> packed =
      arena.take<std::uint32_t>(packed_words(config) + 8 + packed_slack_words());
  packed_length_ = packed_length(config);
  if (!packed.empty()) {
    const std::size_t skip = reinterpret_cast<std::uintptr_t>(packed.data()) % 64 == 0 ? 0 : 8;
    partner_packed_ = packed.subspan(skip, packed_length_ + packed_slack_words());
  }
  partner_sums_ = arena.take<std::int32_t>(stride_ + kPartnerSlack);
  partner_exact_sums_ = arena.take<ExactSum>(kExactSums ? stride_ + kPartnerSlack : 0);
  partner_inv_sd_ = arena.take<float>(stride_ + kPartnerSlack);
  partner_offset_ = kPartnerSlack;
  partner_flat_ = 0;
  partner_sq_sum0_ = 0;
  partner_ready_ = false;
  reference_packed_ = arena.take<std::uint32_t>(kCatchUpGroup * config.every);
  ring_sums_ = {};
  ring_exact_ = {};
  ring_inv_sd_ = {};
  newest_inv_ = {};
  newest_sum_ = {};
  newest_sq_sum_ = {};
  shifted_ = {};
  ring_flat_ = {};
  reference_ring_ = {};
  reference_head_ = 0;
  ring_head_ = 0;
  shifted_ready_ = false;
  reference_inv_ = {};
  if (kReferenceRing || config.window_cache) {
    reference_ring_ = arena.take<std::uint32_t>(2 * config.every * config.sensors);
  }
  if (kReferenceRing && !config.window_cache) {
    // (With the cache, reference_inv_sd() reads the ring's slot for t = u - T instead.)
    reference_inv_ = arena.take<float>(config.sensors);
  }
  if (config.window_cache) {
    const std::size_t ends = lag_count(config.max_lag);
    ring_sums_ = arena.take<std::int32_t>(2 * config.sensors * ends);
    ring_exact_ = arena.take<ExactSum>(kExactSums ? 2 * config.sensors * ends : 0);
    ring_inv_sd_ = arena.take<float>(2 * config.sensors * ends);
    newest_inv_ = arena.take<float>(config.sensors);
    newest_sum_ = arena.take<std::int32_t>(config.sensors);
    newest_sq_sum_ = arena.take<std::int32_t>(config.sensors);
    ring_flat_ = arena.take<std::uint32_t>(config.sensors);
    const std::size_t rows = config.every * shifted_stride(config.max_lag);
    const std::span<std::uint32_t> shifted = arena.take<std::uint32_t>(rows + 16);
    if (!shifted.empty()) {
      const std::size_t misaligned = reinterpret_cast<std::uintptr_t>(shifted.data()) % 64;
      shifted_ = shifted.subspan(misaligned == 0 ? 0 : (64 - misaligned) / 4, rows);
    }
  }
  if (arena.failed()) {
    return false;
  }
  // Before the first sample every window holds virtual zeros: every sum is 0 and every
  // cached window is flat.
  for (auto& f : ring_flat_) {
    f = static_cast<std::uint32_t>(lag_count(max_lag_));
  }
  for (auto& t : synced_) {
    t = reference_time();
  }
  static_assert(kCatchUpGroup <= detail::kMaxGroup);
  kernel_ = detail::lag_group_kernel_for(detail::detected_isa());
  pair_kernel_ = detail::lag_kernel_for(detail::detected_isa());
  const detail::ShiftedKernels shifted_kernels =
      detail::shifted_kernels_for(detail::detected_isa());
  shifted_kernel_ = config.window_cache ? shifted_kernels.kernel : nullptr;
  shift_builder_ = config.window_cache ? shifted_kernels.build : nullptr;
  const detail::WindowKernels window_kernels = detail::window_kernels_for(detail::detected_isa());
  pack_ = window_kernels.pack;
  pack_reference_ = window_kernels.pack_reference;
  stats_ = window_kernels.stats;
  if (!kPartnerRaw && !window_kernels.stats_from_packed) {
    return false;  // no raw copy to read (cannot happen: kPartnerRaw follows the kernels)
  }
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
  if (kReferenceRing && !reference_inv_.empty()) {
    // Every sensor's 1 / sqrt(w sum x^2 - (sum x)^2) at once (the same float as
    // inverse_spread: the spread is exact in double), instead of once per pair.
    const auto wd = static_cast<Exact>(window_);
    for (std::size_t k = 0; k < history_.sensors(); ++k) {
      const auto sum = static_cast<Exact>(reference_sum_[k]);
      reference_inv_[k] =
          inverse_spread_of(wd * static_cast<Exact>(reference_sq_sum_[k]) - sum * sum);
    }
  }
  if (!ring_sums_.empty()) {
    // The window ending at the newest sample enters the ring: one square root per
    // sensor and sample, instead of 2T + 1 per partner and evaluation. Each slot is
    // written twice (s and s + 2T + 1), so the 2T + 1 windows from the head on are one
    // contiguous run that prepare_partner() hands out without copying.
    const std::size_t ends = lag_count(max_lag_);
    ring_head_ = (ring_head_ == 0 ? ends : ring_head_) - 1;
    const std::int64_t u = history_.newest();
    const std::size_t n = history_.sensors();
    for (std::size_t k = 0; k < n; ++k) {
      const std::int32_t in = history_.at(k, u);
      const std::int32_t out = history_.at(k, u - w);
      newest_sum_[k] += in - out;
      newest_sq_sum_[k] += in * in - out * out;
    }
    // The inverse spreads in a loop of their own, which vectorises (as the reference's).
    // (The spread is exact in Exact, so this is inverse_spread's float.)
    const auto wd = static_cast<Exact>(window_);
    for (std::size_t k = 0; k < n; ++k) {
      const auto sum = static_cast<Exact>(newest_sum_[k]);
      newest_inv_[k] =
          inverse_spread_of(wd * static_cast<Exact>(newest_sq_sum_[k]) - sum * sum);
    }
    for (std::size_t k = 0; k < n; ++k) {
      const std::size_t slot = 2 * ends * k + ring_head_;
      const float inv = newest_inv_[k];
      // The slot holds the window leaving the range.
      ring_flat_[k] += (inv == 0.0f ? 1U : 0U) - (ring_inv_sd_[slot] == 0.0f ? 1U : 0U);
      ring_inv_sd_[slot] = ring_inv_sd_[slot + ends] = inv;
      ring_sums_[slot] = ring_sums_[slot + ends] = newest_sum_[k];
      if (!ring_exact_.empty()) {
        ring_exact_[slot] = ring_exact_[slot + ends] = static_cast<ExactSum>(newest_sum_[k]);
      }
    }
  }
  if ((kReferenceRing || !ring_sums_.empty()) && !reference_ring_.empty()) {
    // Each sensor's catch-up word for the new reference instant, once per sample.
    reference_head_ = (reference_head_ == 0 ? every_ : reference_head_) - 1;
    for (std::size_t k = 0; k < history_.sensors(); ++k) {
      const std::uint32_t word = detail::pack16(history_.at(k, t), -history_.at(k, t - w));
      reference_ring_[2 * every_ * k + reference_head_] = word;
      reference_ring_[2 * every_ * k + reference_head_ + every_] = word;
    }
  }
  return clamped;
}

const PartnerWindow& LagCovariance::prepare_partner(std::size_t j, bool with_statistics) {
  const std::size_t lags = lag_count(max_lag_);
  const std::size_t packed_len = packed_length_;
  const std::int64_t t = reference_time();
  if (partner_ready_ && partner_.sensor == j && partner_.reference == t &&
      (partner_.has_statistics || !with_statistics)) {
    return partner_;  // built already, and nothing it depends on has changed
  }
  // One sample on, window l + 1 is the old window l: move the start back by one slot and
  // add the newest window, while the slack lasts (the exact integers are the same as a
  // rebuild's, so nothing depends on which way they were made).
  const bool slide = partner_ready_ && ring_sums_.empty() && with_statistics &&
                     partner_.has_statistics && partner_.sensor == j &&
                     partner_.reference + 1 == t && partner_offset_ > 0;
  const std::size_t o = slide ? partner_offset_ - 1 : kPartnerSlack;
  std::uint32_t* packed = partner_packed_.data() + (kSlidePackedPartner ? o : 0);
  const std::int64_t u = history_.newest();
  const auto w = static_cast<std::int64_t>(window_);
  if (slide && kSlidePackedPartner) {
    // packed[m] = (x_j(u - m), x_j(u - m - w)): one new word in front.
    packed[0] = detail::pack16(history_.at(j, u), history_.at(j, u - w));
  } else if (kPartnerRaw && (ring_sums_.empty() || !with_statistics)) {
    // raw[m] = x_j(u - m) for the whole ring, m < w + 2T + K, for the window statistics.
    history_.copy_newest_first(j, partner_raw_);
    pack_(packed, partner_raw_.data(), partner_raw_.data() + window_, packed_len);
  } else {
    // The cache has the statistics, or they read the packed words (!kPartnerRaw): pack
    // straight from the ring's two newest-first runs, in pieces where both x(u - m) and
    // x(u - m - w) are contiguous.
    const std::span<const std::int16_t> run = history_.run_back_from(j, u);
    const std::int16_t* ring = run.data() + run.size() - history_.depth();  // slot 0
    const auto at = [&](std::size_t m) {
      return m < run.size() ? run.data() + m : ring + (m - run.size());
    };
    // Whole words for the catch-up's 2T + K (m + w stays inside the history) ...
    const std::size_t catch_up_len = 2 * max_lag_ + every_;
    const std::size_t whole = packed_len < catch_up_len ? packed_len : catch_up_len;
    const std::size_t cuts[4] = {0, run.size() > window_ ? run.size() - window_ : 0,
                                 run.size(), whole};
    for (std::size_t c = 0; c < 3; ++c) {
      const std::size_t begin = cuts[c] < whole ? cuts[c] : whole;
      const std::size_t end = cuts[c + 1] < whole ? cuts[c + 1] : whole;
      if (begin < end) {
        pack_(packed + begin, at(begin), at(begin + window_), end - begin);
      }
    }
    // ... and past them (w > 2T + K, no raw copy) the low halves the first window's
    // statistics read.
    for (std::size_t m = whole; m < packed_len; ++m) {
      packed[m] = detail::pack16(*at(m), 0);
    }
  }
  shifted_ready_ = false;
  std::size_t flat = 0;
  ExactSum* exact = kExactSums ? partner_exact_sums_.data() + o : nullptr;
  if (slide) {
    // The window ending at u enters (from the one ending at u - 1); the one ending at
    // u - 2T - 1 leaves.
    const std::int32_t in = history_.at(j, u);
    const std::int32_t out = history_.at(j, u - w);
    const std::int32_t s = partner_sums_[o + 1] + in - out;
    partner_sq_sum0_ += in * in - out * out;
    const float inv = inverse_spread(w * partner_sq_sum0_ - std::int64_t{s} * s);
    flat = partner_flat_ + (inv == 0.0f ? 1U : 0U) - (partner_inv_sd_[o + lags] == 0.0f ? 1U : 0U);
    partner_sums_[o] = s;
    partner_inv_sd_[o] = inv;
    if (exact != nullptr) {
      exact[0] = static_cast<ExactSum>(s);
    }
  } else if (with_statistics && !ring_sums_.empty()) {
    // Ring slots head + l, l in [0, 2T], hold the windows ending at u - l: the partner's
    // statistics are read there in place (see the end of this function).
    flat = ring_flat_[j];
  } else if (with_statistics) {
    // The window ending at u - l covers raw[l .. l + w - 1].
    flat = stats_(partner_sums_.data() + o, exact, partner_inv_sd_.data() + o,
                  &partner_sq_sum0_, partner_raw_.data(), packed, lags, window_);
  }

  partner_offset_ = o;
  partner_flat_ = flat;
  partner_ready_ = true;
  partner_.sensor = j;
  partner_.reference = t;
  partner_.has_statistics = with_statistics;
  partner_.flat = flat != 0;
  if constexpr (kPaddedPartner) {
    for (std::size_t l = lags; l < stride_; ++l) {
      partner_sums_[o + l] = 0;
      partner_inv_sd_[o + l] = -0.0f;
    }
    partner_.padded = with_statistics;
  }
  partner_.packed = {packed, packed_len};
  if (with_statistics && !ring_sums_.empty()) {
    const std::size_t first = 2 * lags * j + ring_head_;
    partner_.sums = ring_sums_.subspan(first, lags);
    partner_.exact_sums = ring_exact_.subspan(kExactSums ? first : 0, kExactSums ? lags : 0);
    partner_.inv_sd = ring_inv_sd_.subspan(first, lags);
    partner_.padded = false;  // nothing past 2T + 1 is neutral there
    return partner_;
  }
  partner_.sums = partner_sums_.subspan(o, lags);
  partner_.exact_sums = partner_exact_sums_.subspan(kExactSums ? o : 0, kExactSums ? lags : 0);
  partner_.inv_sd = partner_inv_sd_.subspan(o, lags);
  return partner_;
}

void LagCovariance::pack_reference_words(std::uint32_t* a, std::size_t i,
                                         std::size_t pending) const {
  // a[r] = (x_i(t - r), -x_i(t - r - w)), newest first, as the kernel wants. In
  // contiguous pieces: where the ring wraps under either run, the next piece starts at
  // slot 0 (at most three pieces).
  const std::int64_t t = reference_time();
  const auto w = static_cast<std::int64_t>(window_);
  for (std::size_t r = 0; r < pending;) {
    const auto back = static_cast<std::int64_t>(r);
    const std::span<const std::int16_t> entering = history_.run_back_from(i, t - back);
    const std::span<const std::int16_t> leaving = history_.run_back_from(i, t - back - w);
    std::size_t piece = pending - r;
    piece = entering.size() < piece ? entering.size() : piece;
    piece = leaving.size() < piece ? leaving.size() : piece;
    pack_reference_(a + r, entering.data(), leaving.data(), piece);
    r += piece;
  }
}

#if defined(__ARM_FEATURE_DSP)
void LagCovariance::catch_up_each(std::size_t first, std::size_t last, std::size_t j) {
  // This build's lag kernel takes one pair at a time (its group kernel is a loop over
  // the pairs), so the pairs go one by one, with what they share found once: every
  // sensor's ring has the same write position, so x_i(t - r) and x_i(t - r - w) start
  // at the same slot of every ring, depth() samples apart from one sensor to the next,
  // and wrap at the same r. About 50 instructions a pair fewer than catch_up_run's
  // groups (no group bookkeeping, no slot arithmetic after each kernel call).
  const std::int64_t t = reference_time();
  const auto w = static_cast<std::int64_t>(window_);
  const std::size_t lags = lag_count(max_lag_);
  const std::span<const std::int16_t> entering = history_.run_back_from(first, t);
  const std::span<const std::int16_t> leaving = history_.run_back_from(first, t - w);
  const std::size_t whole = entering.size() < leaving.size() ? entering.size() : leaving.size();
  const std::size_t depth = history_.depth();
  const std::size_t stride = stride_;
  const std::int16_t* in = entering.data();
  const std::int16_t* out = leaving.data();
  const std::uint32_t* b = partner_.packed.data();
  std::uint32_t* a = reference_packed_.data();
  const std::size_t p0 = pair_index(first, j);
  std::int64_t* synced = synced_.data() + p0;
  std::int32_t* sums = sums_.data() + p0 * stride;
  const detail::PackKernel pack = pack_reference_;
  const detail::LagKernel kernel = pair_kernel_;
  for (std::size_t i = first; i < last; ++i, ++synced, sums += stride, in += depth, out += depth) {
    const std::int64_t since = *synced;
    if (since >= t) {
      continue;  // current already
    }
    // Invariant (the schedule's): at most K samples pending, and partner j is current.
    const auto pending = static_cast<std::size_t>(t - since);
    *synced = t;
    if (pending <= whole) {
      pack(a, in, out, pending);
    } else {
      pack_reference_words(a, i, pending);
    }
    kernel(sums, lags, a, pending, b);
  }
}
#endif

void LagCovariance::catch_up_run(std::size_t first, std::size_t last, std::size_t j) {
#if defined(__ARM_FEATURE_DSP)
  if (reference_ring_.empty()) {
    catch_up_each(first, last, j);
    return;
  }
#endif
  const std::int64_t t = reference_time();
  std::int32_t* sums[kCatchUpGroup];
  const std::uint32_t* packed[kCatchUpGroup];
  std::size_t i = first;
  while (i < last) {
    // Groups of up to four; two middling groups beat a full one and a lone pair.
    const std::size_t left = last - i;
    const std::size_t want = left <= kCatchUpGroup        ? left
                             : left <= 2 * kCatchUpGroup ? (left + 1) / 2
                                                         : kCatchUpGroup;
    // Invariant (the schedule's): at most K samples pending, and partner j is current.
    // Pairs of one slice have the same pending count; a group stops where it changes.
    const std::int64_t since = synced_[pair_index(i, j)];
    std::size_t group = 0;
    while (group < want && synced_[pair_index(i + group, j)] == since) {
      ++group;
    }
    if (since < t) {
      const auto pending = static_cast<std::size_t>(t - since);
      for (std::size_t g = 0; g < group; ++g) {
        const std::size_t p = pair_index(i + g, j);
        sums[g] = sums_.data() + p * stride_;
        synced_[p] = t;
        if (!reference_ring_.empty()) {
          packed[g] = reference_ring_.data() + 2 * every_ * (i + g) + reference_head_;
          continue;
        }
        std::uint32_t* a = reference_packed_.data() + g * every_;
        pack_reference_words(a, i + g, pending);
        packed[g] = a;
      }
      // Aligned shifted rows pay on long runs only (kShiftedRun).
      if (shifted_kernel_ != nullptr && !shifted_ready_ && last - first >= kShiftedRun) {
        shift_builder_(shifted_.data(), every_, shifted_stride(max_lag_),
                       partner_.packed.data());
        shifted_ready_ = true;
      }
      if (shifted_ready_) {
        shifted_kernel_(sums, packed, group, lag_count(max_lag_), pending, shifted_.data(),
                        shifted_stride(max_lag_));
      } else {
        kernel_(sums, packed, group, lag_count(max_lag_), pending, partner_.packed.data());
      }
    }
    i += group;
  }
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
  s.inv_sd = reference_inv_sd(i, s.spread);
  return s;
}


}  // namespace bodyschema::dsp
