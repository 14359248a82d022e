// BatchReference: the slow, obviously-correct recomputation of the Similarity Extraction
// Module (paper section 2.2, eqs. 1-3 and 8) that the incremental core is compared to,
// bit for bit. Test and benchmark code only: it allocates, throws on misuse and keeps the
// whole stream.
//
// Definitions (all integer quantities exact in int64):
//   x_k(s)  = code_k(s) - 2^(B-1) for s >= 0, and 0 for s < 0 (virtual zeros before the
//             stream starts).
//   u       = index of the newest sample (0-based); the reference instant is t = u - T.
//   S_k(e)  = sum_{m=0}^{w-1} x_k(e-m),  Q_k(e) = sum_{m=0}^{w-1} x_k(e-m)^2.
//   P_ij(d) = sum_{m=0}^{w-1} x_i(t-m) * x_j(t-m-d),  d in [-T, T], i < j.
//   N(d)    = w*P(d) - S_i(t)*S_j(t-d)                    (w^2 times C_ij of eq. 2)
//   V_i     = w*Q_i(t) - S_i(t)^2,  V_j(d) = w*Q_j(t-d) - S_j(t-d)^2
//   R(d)    = (float(N(d)) * inv_i) * inv_j(d),  inv = 1.0f / std::sqrt(float(V))   (eq. 1)
// A pair is valid iff V_i > 0 and V_j(d) > 0 for every d; otherwise it has no values.
// Peak = max_d R(d) and tdoa = its lag (eq. 3), ties broken toward the smallest |d|, then
// the negative d. tdoa > 0 means X_i(t) best matches X_j(t - tdoa): sensor j saw the change
// tdoa samples before sensor i.
// Similarity (eq. 8) = mean of R over the 2T+1 lags, summed in a fixed order: with
// l = d + T, acc[l % 8] += R(d) for increasing l, then
// ((acc0+acc1)+(acc2+acc3)) + ((acc4+acc5)+(acc6+acc7)), divided by float(2T+1).
//
// Cost: evaluate() and evaluate_all() recompute every window: O(lags x w) per pair,
// O(pairs x lags x w) for all pairs. Memory: 4 bytes x n x (w + 2T + samples pushed).
#pragma once

#include <cstddef>
#include <cstdint>
#include <span>
#include <vector>

namespace bodyschema::reference {

class BatchReference {
 public:
  struct PairResult {
    bool valid = false;
    float peak = 0.0f;        ///< max_d R(d); 0 when invalid
    int tdoa = 0;             ///< argmax lag, samples; 0 when invalid
    float similarity = 0.0f;  ///< eq. 8; 0 when invalid
    std::vector<float> r;     ///< R(d) at index d + T; empty when invalid
  };

  /// Throws std::invalid_argument unless sensors >= 1, window >= 1 and 1 <= adc_bits <= 16.
  BatchReference(std::size_t sensors, std::size_t window, std::size_t max_lag,
                 unsigned adc_bits);

  /// Appends one frame; codes.size() must be n and every code < 2^B (else throws).
  void push(std::span<const std::uint16_t> codes);

  std::size_t sensors() const { return sensors_; }
  std::size_t window() const { return window_; }
  std::size_t max_lag() const { return max_lag_; }
  std::size_t pair_count() const { return sensors_ * (sensors_ - 1) / 2; }
  std::size_t lag_count() const { return 2 * max_lag_ + 1; }

  /// u: index of the newest sample, -1 before the first push.
  std::int64_t newest() const { return static_cast<std::int64_t>(pushed_) - 1; }
  /// t = u - T, the instant at which pairs are evaluated.
  std::int64_t instant() const { return newest() - static_cast<std::int64_t>(max_lag_); }
  /// True iff u >= w + 2T - 1: every window of an evaluation holds only real samples.
  bool ready() const;

  /// x_k(s), with the virtual zeros for s < 0. Requires s <= u.
  std::int64_t sample(std::size_t k, std::int64_t s) const;
  /// S_k(e) and Q_k(e). Require e <= u.
  std::int64_t window_sum(std::size_t k, std::int64_t e) const;
  std::int64_t window_sq_sum(std::size_t k, std::int64_t e) const;
  /// P_ij(d) at the current instant t; i < j, |d| <= T.
  std::int64_t cross_sum(std::size_t i, std::size_t j, int d) const;
  /// P_ij(d) modulo 2^32, as the core keeps it.
  std::int32_t cross_sum_truncated(std::size_t i, std::size_t j, int d) const;
  /// N(d) at the current instant.
  std::int64_t covariance_numerator(std::size_t i, std::size_t j, int d) const;
  /// w*Q_k(e) - S_k(e)^2: V_i = variance_numerator(i, t), V_j(d) = variance_numerator(j, t-d).
  std::int64_t variance_numerator(std::size_t k, std::int64_t e) const;

  /// Evaluates pair (i, j), i < j, at the current instant by the direct formulas.
  PairResult evaluate(std::size_t i, std::size_t j) const;

  /// The paper's way: every pair at the current instant, every window recomputed.
  /// out.size() must be pair_count(); pairs in order (0,1), (0,2), ..., (0,n-1), (1,2), ...
  /// After the first call with the same `out`, nothing allocates (r keeps its capacity).
  void evaluate_all(std::span<PairResult> out) const;

 private:
  // Pointer to x_k(s) in storage; valid for -(w + 2T) <= s <= u.
  const std::int32_t* at(std::size_t k, std::int64_t s) const;
  void evaluate_into(std::size_t i, std::size_t j, PairResult& out) const;
  void check_pair(std::size_t i, std::size_t j) const;

  std::size_t sensors_;
  std::size_t window_;
  std::size_t max_lag_;
  unsigned adc_bits_;
  std::size_t pushed_ = 0;
  std::size_t pad_;  // leading zeros per sensor: w + 2T covers the oldest window at u = -1
  std::vector<std::vector<std::int32_t>> samples_;  // per sensor: pad_ zeros, then x_k(0..u)
};

/// Index of pair (i, j), i < j, in evaluate_all's order.
std::size_t pair_index(std::size_t sensors, std::size_t i, std::size_t j);

}  // namespace bodyschema::reference
