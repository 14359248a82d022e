#include "hal/replay/csv_replay_source.hpp"

#include <charconv>
#include <cstring>

namespace bodyschema::hal {

namespace {

// Splits at commas; returns the number of fields (at most max_fields + 1, so callers
// can tell "too many").
std::size_t split(char* line, const char** begin, const char** end, std::size_t max_fields) {
  std::size_t count = 0;
  char* p = line;
  while (count <= max_fields) {
    char* comma = std::strchr(p, ',');
    begin[count] = p;
    end[count] = comma != nullptr ? comma : p + std::strlen(p);
    ++count;
    if (comma == nullptr) {
      break;
    }
    p = comma + 1;
  }
  return count;
}

template <typename T>
bool parse(const char* b, const char* e, T& value) {
  while (b < e && (*b == ' ' || *b == '\t')) ++b;
  while (e > b && (e[-1] == ' ' || e[-1] == '\t')) --e;
  if (b == e) return false;
  const auto [ptr, ec] = std::from_chars(b, e, value);
  return ec == std::errc{} && ptr == e;
}

}  // namespace

CsvReplaySource::~CsvReplaySource() {
  if (file_ != nullptr) {
    std::fclose(file_);
  }
}

void CsvReplaySource::warn(const std::string& message) {
  error_ = message;
  warnings_ += message;
  warnings_ += '\n';
}

std::string CsvReplaySource::take_warnings() {
  std::string w;
  w.swap(warnings_);
  return w;
}

bool CsvReplaySource::open(const std::string& path, std::uint32_t period_us, std::uint8_t adc_bits) {
  path_ = path;
  bits_ = adc_bits;
  file_ = std::fopen(path.c_str(), "r");
  if (file_ == nullptr) {
    error_ = path + ": cannot open (" + std::strerror(errno) + ")";
    return false;
  }
  if (std::fgets(line_buf_, sizeof line_buf_, file_) == nullptr) {
    error_ = path + ": empty file; expected the header t_us,s0,s1,...";
    return false;
  }
  ++line_;
  line_buf_[std::strcspn(line_buf_, "\r\n")] = '\0';
  const char* b[kMaxSensors + 2];
  const char* e[kMaxSensors + 2];
  const std::size_t fields = split(line_buf_, b, e, kMaxSensors + 1);
  if (fields < 3 || std::string(b[0], e[0]) != "t_us") {
    error_ = path + ":1: header must be t_us,s0,s1,... with at least two sensors";
    return false;
  }
  if (fields - 1 > kMaxSensors) {
    error_ = path + ":1: more than " + std::to_string(kMaxSensors) + " sensor columns";
    return false;
  }
  for (std::size_t k = 1; k < fields; ++k) {
    if (std::string(b[k], e[k]) != "s" + std::to_string(k - 1)) {
      error_ = path + ":1: column " + std::to_string(k + 1) + " is '" + std::string(b[k], e[k]) +
               "', expected 's" + std::to_string(k - 1) + "'";
      return false;
    }
  }
  sensors_ = static_cast<std::uint16_t>(fields - 1);

  if (period_us == 0) {
    // Infer from the first two good rows, then start over after the header.
    const long data_start = std::ftell(file_);
    const std::uint64_t header_lines = line_;
    std::uint64_t t0 = 0;
    std::uint64_t t1 = 0;
    SampleFrame scratch;
    int found = 0;
    while (found < 2) {
      std::uint64_t t = 0;
      const Row r = next_row(t, scratch);
      if (r == Row::end || r == Row::fatal) break;
      if (r == Row::ok) {
        (found == 0 ? t0 : t1) = t;
        ++found;
      }
    }
    if (found < 2 || t1 <= t0 || t1 - t0 > 0xFFFFFFFFULL) {
      error_ = path + ": cannot infer the sample period from the first two rows; give it explicitly";
      return false;
    }
    period_us = static_cast<std::uint32_t>(t1 - t0);
    std::fseek(file_, data_start, SEEK_SET);
    line_ = header_lines;
    stats_ = SourceStats{};
    warnings_.clear();
  }
  period_us_ = period_us;
  error_.clear();
  return true;
}

CsvReplaySource::Row CsvReplaySource::next_row(std::uint64_t& t_us, SampleFrame& frame) {
  if (std::fgets(line_buf_, sizeof line_buf_, file_) == nullptr) {
    return Row::end;
  }
  ++line_;
  const std::string where = path_ + ":" + std::to_string(line_) + ": ";
  if (std::strchr(line_buf_, '\n') == nullptr && !std::feof(file_)) {
    int c = 0;
    while ((c = std::fgetc(file_)) != EOF && c != '\n') {
    }
    ++stats_.malformed;
    warn(where + "line longer than " + std::to_string(kMaxLine) + " characters; skipped");
    return Row::skip;
  }
  line_buf_[std::strcspn(line_buf_, "\r\n")] = '\0';
  if (line_buf_[0] == '\0') {
    return Row::skip;  // blank line
  }
  const char* b[kMaxSensors + 2];
  const char* e[kMaxSensors + 2];
  const std::size_t fields = split(line_buf_, b, e, sensors_ + 1U);
  if (fields != sensors_ + 1U) {
    ++stats_.malformed;
    warn(where + "expected " + std::to_string(sensors_ + 1) + " fields (t_us and " +
         std::to_string(sensors_) + " codes), found " +
         (fields > sensors_ + 1U ? "more" : std::to_string(fields)) + "; skipped");
    return Row::skip;
  }
  if (!parse(b[0], e[0], t_us)) {
    ++stats_.malformed;
    warn(where + "t_us '" + std::string(b[0], e[0]) + "' is not a non-negative integer; skipped");
    return Row::skip;
  }
  const std::uint32_t full = (1U << bits_) - 1U;
  frame.missing = 0;
  for (std::size_t k = 0; k < sensors_; ++k) {
    std::uint32_t code = 0;
    if (b[k + 1] == e[k + 1]) {  // empty field: this sensor's sample is missing
      frame.missing |= std::uint64_t{1} << k;
      frame.codes[k] = 0;
      continue;
    }
    if (!parse(b[k + 1], e[k + 1], code) || code > full) {
      ++stats_.malformed;
      warn(where + "s" + std::to_string(k) + " '" + std::string(b[k + 1], e[k + 1]) +
           "' is not an ADC code in [0, " + std::to_string(full) + "]; skipped");
      return Row::skip;
    }
    frame.codes[k] = static_cast<std::uint16_t>(code);
  }
  frame.sensor_count = sensors_;
  frame.t_us = t_us;
  stats_.samples_missing += static_cast<std::uint64_t>(__builtin_popcountll(frame.missing));
  return Row::ok;
}

ReadStatus CsvReplaySource::read(SampleFrame& out) {
  if (file_ == nullptr) {
    return ReadStatus::error;
  }
  if (gap_left_ > 0) {
    out = SampleFrame{};
    out.sensor_count = sensors_;
    out.t_us = next_t_us_;
    out.missing = sensors_ >= 64 ? ~std::uint64_t{0} : ((std::uint64_t{1} << sensors_) - 1U);
    next_t_us_ += period_us_;
    --gap_left_;
    ++stats_.frames;
    stats_.samples_missing += sensors_;
    return ReadStatus::ok;
  }
  if (have_pending_) {
    have_pending_ = false;
    out = pending_;
    next_t_us_ = out.t_us + period_us_;
    ++stats_.frames;
    return ReadStatus::ok;
  }
  for (;;) {
    std::uint64_t t = 0;
    const Row r = next_row(t, pending_);
    if (r == Row::end) return ReadStatus::end_of_stream;
    if (r == Row::fatal) return ReadStatus::error;
    if (r == Row::skip) continue;
    if (!started_) {
      started_ = true;
      have_pending_ = true;
      return read(out);
    }
    const std::uint64_t half = period_us_ / 2;
    if (t + half < next_t_us_) {
      ++stats_.malformed;
      warn(path_ + ":" + std::to_string(line_) + ": t_us " + std::to_string(t) +
           " is not after the previous row; skipped");
      continue;
    }
    if (t > next_t_us_ + half) {
      const std::uint64_t missing = (t - next_t_us_ + half) / period_us_;
      if (missing > kMaxGapFrames) {
        error_ = path_ + ":" + std::to_string(line_) + ": t_us jumps by " +
                 std::to_string(t - next_t_us_) + " us, more than " +
                 std::to_string(kMaxGapFrames) + " sample periods; stopping";
        return ReadStatus::error;
      }
      ++stats_.gaps;
      warn(path_ + ":" + std::to_string(line_) + ": gap of " + std::to_string(missing) +
           " sample(s) before t_us " + std::to_string(t) + "; delivered as missing samples");
      gap_left_ = missing;
    }
    have_pending_ = true;
    return read(out);
  }
}

}  // namespace bodyschema::hal
