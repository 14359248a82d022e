// SchemaText: the estimated body schema as plain text, exact to the bit, so that two
// builds (the host and the Cortex-M4 under QEMU) can be compared with `diff`.
//
// Freestanding: writes into the caller's char buffer, one line at a time; no heap, no
// printf, no floating-point arithmetic (floats are printed from their bit patterns with
// integer arithmetic, so the text itself cannot differ between targets). Used by the
// host's `bodyschema replay --dump FILE` and by SchemaTextSink on the MCU.
//
// Format, one record per line, fields separated by single spaces:
//
//   bodyschema-schema 1
//   config sensors 12 window 60 max_lag 90 every 10 adc_bits 12 dims 2 mds_iterations 4
//   config learning_rate 0x3a83126f 0.001000 epsilon 0x3dcccccd 0.100000 initial_distance ...
//   at sample_index 2999 t_us 191936000
//   counters samples 3000 evaluations 18223 skipped_flat 0 mds_updates 277 frames_missing 0 malformed 0
//   clusters 12
//   pair 0 1 F 0x40a1c6a8 5.055499 R 0x3e8d1e4b 0.275620 tdoa -4      (every i < j)
//   ...
//   sensor 0 label 3 x 0xc0f9d0b6 -7.806728 y 0x3f8f5c29 1.120000      (every sensor)
//   ...
//   end
//
// A float is written as its IEEE-754 bit pattern ("0x%08x", the exact value) followed
// by its value rounded half-up to 6 decimals, computed exactly from the bits (values of
// 2^43 and more are written m*2^e, exactly). F is F-hat (eq. 7) and R is R-hat (eq. 9),
// both symmetric with a fixed diagonal (0 and 1), so the pairs i < j are the whole
// matrices; tdoa is BodySchemaEstimator::last_tdoa(i, j), the last raw TDOA (eq. 3).
//
// Memory: the caller's line buffer (kLineChars). Cost: O(1) per line; line_count() =
// 7 + n(n-1)/2 + n. Not interrupt-safe (reads the estimator).
#pragma once

#include <array>
#include <bit>
#include <cstddef>
#include <cstdint>
#include <span>
#include <string_view>

#include "app/application.hpp"
#include "dsp/body_schema_estimator.hpp"
#include "hal/sample_source.hpp"
#include "hal/schema_sink.hpp"

namespace bodyschema::firmware {

/// Appends text to a fixed char buffer; remembers if anything did not fit.
class TextBuffer {
 public:
  explicit TextBuffer(std::span<char> out) : out_(out) {}

  TextBuffer& text(std::string_view s) {
    for (const char c : s) put(c);
    return *this;
  }
  TextBuffer& unsigned_decimal(std::uint64_t value) {
    std::array<char, 20> digits{};  // 2^64 - 1 has 20 digits
    std::size_t n = 0;
    do {
      digits[n++] = static_cast<char>('0' + value % 10U);
      value /= 10U;
    } while (value != 0U);
    while (n > 0) put(digits[--n]);
    return *this;
  }
  TextBuffer& signed_decimal(std::int64_t value) {
    if (value < 0) {
      put('-');
      return unsigned_decimal(0U - static_cast<std::uint64_t>(value));
    }
    return unsigned_decimal(static_cast<std::uint64_t>(value));
  }
  TextBuffer& hex32(std::uint32_t value) {
    text("0x");
    for (int shift = 28; shift >= 0; shift -= 4) put("0123456789abcdef"[(value >> shift) & 0xFU]);
    return *this;
  }
  /// Bit pattern, a space, then the value to 6 decimals (see the file comment).
  TextBuffer& exact_float(float value) {
    const auto bits = std::bit_cast<std::uint32_t>(value);
    hex32(bits);
    put(' ');
    return decimal_float(bits);
  }

  [[nodiscard]] std::size_t size() const { return size_; }
  [[nodiscard]] bool overflowed() const { return overflowed_; }

 private:
  void put(char c) {
    if (size_ < out_.size()) {
      out_[size_++] = c;
    } else {
      overflowed_ = true;
    }
  }

  // value = m 2^e exactly; print round_half_up(value 10^6) with the point 6 digits in.
  TextBuffer& decimal_float(std::uint32_t bits) {
    const std::uint32_t biased = (bits >> 23) & 0xFFU;
    const std::uint32_t fraction = bits & 0x7F'FFFFU;
    const bool negative = (bits >> 31) != 0U;
    if (biased == 0xFFU) {
      if (fraction != 0U) return text("nan");
      return text(negative ? "-inf" : "inf");
    }
    if (negative) put('-');
    const std::uint64_t m = biased == 0U ? fraction : (fraction | 0x80'0000U);
    const int e = (biased == 0U ? 1 : static_cast<int>(biased)) - 127 - 23;
    constexpr std::uint64_t kScale = 1'000'000;
    std::uint64_t scaled = 0;  // value 10^6, rounded half up
    if (e >= 0) {
      if (e > 19) {  // m 2^e 10^6 would not fit 64 bits: exact but not decimal
        unsigned_decimal(m);
        text("*2^");
        return unsigned_decimal(static_cast<std::uint64_t>(e));
      }
      scaled = (m << e) * kScale;  // < 2^24 2^19 2^20 = 2^63
    } else {
      const int shift = -e;  // m 10^6 < 2^44: anything shifted by 45 or more rounds to 0
      if (shift < 45) {
        scaled = (m * kScale + (std::uint64_t{1} << (shift - 1))) >> shift;
      }
    }
    unsigned_decimal(scaled / kScale);
    put('.');
    const std::uint64_t decimals = scaled % kScale;
    for (std::uint64_t unit = kScale / 10; unit > 0; unit /= 10) {
      put(static_cast<char>('0' + (decimals / unit) % 10U));
    }
    return *this;
  }

  std::span<char> out_;
  std::size_t size_ = 0;
  bool overflowed_ = false;
};

class SchemaText {
 public:
  /// Longest line, newline included: the float config line can reach 197 characters
  /// (four floats of up to 32 characters each); a 3-D sensor line 124.
  static constexpr std::size_t kLineChars = 224;
  static constexpr std::size_t kHeaderLines = 6;

  /// Both are borrowed and must outlive the SchemaText (the snapshot's spans point into
  /// the estimator, which also supplies the configuration and the last raw TDOA).
  SchemaText(const hal::SchemaSnapshot& snapshot, const dsp::BodySchemaEstimator& estimator)
      : snapshot_(snapshot), estimator_(estimator) {}

  [[nodiscard]] std::size_t line_count() const {
    return kHeaderLines + pairs() + snapshot_.sensor_count + 1;
  }

  /// Writes line `index` (< line_count(), ending in '\n') into `out`. Returns its length,
  /// or 0 if `index` is out of range or `out` is too small (kLineChars always suffices).
  std::size_t line(std::size_t index, std::span<char> out) const {
    TextBuffer b(out);
    const std::size_t n = snapshot_.sensor_count;
    if (index < kHeaderLines) {
      header(index, b);
    } else if (index < kHeaderLines + pairs()) {
      pair(index - kHeaderLines, b);
    } else if (index < kHeaderLines + pairs() + n) {
      sensor(index - kHeaderLines - pairs(), b);
    } else if (index == line_count() - 1) {
      b.text("end");
    } else {
      return 0;
    }
    b.text("\n");
    return b.overflowed() ? 0 : b.size();
  }

 private:
  [[nodiscard]] std::size_t pairs() const {
    const std::size_t n = snapshot_.sensor_count;
    return n < 2 ? 0 : n * (n - 1) / 2;
  }

  void header(std::size_t index, TextBuffer& b) const {
    const dsp::EstimatorConfig& c = estimator_.config();
    const hal::SchemaCounters& k = snapshot_.counters;
    switch (index) {
      case 0:
        b.text("bodyschema-schema 1");
        break;
      case 1:
        b.text("config sensors ").unsigned_decimal(c.sensor_count);
        b.text(" window ").unsigned_decimal(c.window);
        b.text(" max_lag ").unsigned_decimal(c.max_lag);
        b.text(" every ").unsigned_decimal(c.every);
        b.text(" adc_bits ").unsigned_decimal(c.adc_bits);
        b.text(" dims ").unsigned_decimal(c.dims);
        b.text(" mds_iterations ").unsigned_decimal(c.mds_iterations);
        break;
      case 2:
        b.text("config learning_rate ").exact_float(c.learning_rate);
        b.text(" epsilon ").exact_float(c.epsilon);
        b.text(" initial_distance ").exact_float(c.initial_distance);
        b.text(" initial_similarity ").exact_float(c.initial_similarity);
        break;
      case 3:
        b.text("at sample_index ").unsigned_decimal(snapshot_.sample_index);
        b.text(" t_us ").unsigned_decimal(snapshot_.t_us);
        break;
      case 4:
        b.text("counters samples ").unsigned_decimal(k.samples);
        b.text(" evaluations ").unsigned_decimal(k.evaluations);
        b.text(" skipped_flat ").unsigned_decimal(k.skipped_flat);
        b.text(" mds_updates ").unsigned_decimal(k.mds_updates);
        b.text(" frames_missing ").unsigned_decimal(k.frames_missing);
        b.text(" malformed ").unsigned_decimal(k.malformed);
        break;
      default:
        b.text("clusters ").unsigned_decimal(snapshot_.cluster_count);
        break;
    }
  }

  // Pair p in row order: (0,1), (0,2), ..., (0,n-1), (1,2), ...
  void pair(std::size_t p, TextBuffer& b) const {
    const std::size_t n = snapshot_.sensor_count;
    std::size_t i = 0;
    while (p >= n - 1 - i) {
      p -= n - 1 - i;
      ++i;
    }
    const std::size_t j = i + 1 + p;
    b.text("pair ").unsigned_decimal(i).text(" ").unsigned_decimal(j);
    b.text(" F ").exact_float(at(snapshot_.distance, i * n + j));
    b.text(" R ").exact_float(at(snapshot_.similarity, i * n + j));
    b.text(" tdoa ").signed_decimal(estimator_.last_tdoa(i, j));
  }

  void sensor(std::size_t i, TextBuffer& b) const {
    static constexpr std::array<std::string_view, 3> kAxis = {" x ", " y ", " z "};
    const std::size_t dims = snapshot_.dims;
    b.text("sensor ").unsigned_decimal(i);
    b.text(" label ");
    if (i < snapshot_.labels.size()) {
      b.unsigned_decimal(snapshot_.labels[i]);
    } else {
      b.text("-");
    }
    for (std::size_t d = 0; d < dims && d < kAxis.size(); ++d) {
      b.text(kAxis[d]).exact_float(at(snapshot_.positions, i * dims + d));
    }
  }

  // A span shorter than promised reads as 0 rather than out of bounds.
  [[nodiscard]] static float at(std::span<const float> values, std::size_t k) {
    return k < values.size() ? values[k] : 0.0f;
  }

  const hal::SchemaSnapshot& snapshot_;
  const dsp::BodySchemaEstimator& estimator_;
};

}  // namespace bodyschema::firmware
