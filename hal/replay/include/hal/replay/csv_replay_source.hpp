// CsvReplaySource: a recorded stream of ADC codes as a SampleSource (host only).
//
// Format (one header line, then one row per sample instant, integers only):
//
//   t_us,s0,s1,...,s{n-1}
//   0,2048,1999,...
//   64000,2051,2003,...
//
// t_us is the sample instant in microseconds and must increase. An empty code field is a
// missing sample (its bit is set in SampleFrame::missing), as `bodyschema --record`
// writes one. The sample period is
// given by the caller or taken from the first two rows. A row whose t_us jumps by more
// than 1.5 periods is a gap: the missing instants are delivered as frames with every
// sensor marked missing (SampleFrame::missing), counted in stats().gaps, and described
// in last_error() — never silently joined. A malformed row (wrong field count, not an
// integer, code above full scale, time going backwards) is skipped and counted in
// stats().malformed; last_error() names the file, the line number and what is wrong.
//
// Memory: one line buffer (kMaxLine bytes) and the open file. Allocates only in open().
#pragma once

#include <cstdint>
#include <cstdio>
#include <string>

#include "hal/sample_source.hpp"

namespace bodyschema::hal {

class CsvReplaySource final : public SampleSource {
 public:
  static constexpr std::size_t kMaxLine = 2048;
  /// Longest gap filled with missing frames; a longer one ends the stream with an error.
  static constexpr std::uint64_t kMaxGapFrames = 1'000'000;

  CsvReplaySource() = default;
  ~CsvReplaySource();

  /// Opens `path` and reads its header. period_us = 0: infer from the first two rows.
  /// Returns false with last_error() set when the file cannot be used at all.
  bool open(const std::string& path, std::uint32_t period_us = 0, std::uint8_t adc_bits = 12);

  [[nodiscard]] std::uint16_t sensor_count() const override { return sensors_; }
  [[nodiscard]] std::uint32_t sample_period_us() const override { return period_us_; }
  [[nodiscard]] std::uint8_t adc_bits() const override { return bits_; }
  ReadStatus read(SampleFrame& out) override;
  [[nodiscard]] const SourceStats& stats() const override { return stats_; }
  [[nodiscard]] const char* last_error() const override { return error_.c_str(); }

  /// Messages about rows skipped and gaps filled since the last call (one per line).
  /// The caller prints them; the source keeps going.
  std::string take_warnings();
  [[nodiscard]] std::uint64_t line_number() const { return line_; }

 private:
  enum class Row : std::uint8_t { ok, skip, end, fatal };
  Row next_row(std::uint64_t& t_us, SampleFrame& frame);
  void warn(const std::string& message);

  std::FILE* file_ = nullptr;
  std::string path_;
  std::string error_;
  std::string warnings_;
  char line_buf_[kMaxLine + 2] = {};
  std::uint64_t line_ = 0;
  std::uint16_t sensors_ = 0;
  std::uint8_t bits_ = 12;
  std::uint32_t period_us_ = 0;
  SourceStats stats_{};
  // Lookahead: a parsed row waiting behind gap frames, or the first two rows while the
  // period is being inferred.
  bool have_pending_ = false;
  SampleFrame pending_{};
  std::uint64_t next_t_us_ = 0;   // expected time of the next frame
  bool started_ = false;
  std::uint64_t gap_left_ = 0;    // missing frames still to deliver before pending_
};

}  // namespace bodyschema::hal
