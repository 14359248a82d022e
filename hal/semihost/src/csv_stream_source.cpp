#include "hal/semihost/csv_stream_source.hpp"

#include <charconv>
#include <string_view>

#include "hal/semihost/text_line.hpp"

namespace bodyschema::hal::semihost {

namespace {

std::string_view trim(std::string_view field) {
  while (!field.empty() && (field.front() == ' ' || field.front() == '\t')) field.remove_prefix(1);
  while (!field.empty() && (field.back() == ' ' || field.back() == '\t')) field.remove_suffix(1);
  return field;
}

// The whole (trimmed) field must be a non-negative decimal integer, as in hal/replay.
template <typename T>
bool parse(std::string_view field, T& value) {
  field = trim(field);
  if (field.empty()) return false;
  const char* end = field.data() + field.size();
  const auto [ptr, ec] = std::from_chars(field.data(), end, value);
  return ec == std::errc{} && ptr == end;
}

std::size_t field_count(std::string_view line) {
  std::size_t fields = 1;
  for (const char c : line) fields += c == ',' ? 1U : 0U;
  return fields;
}

// Splits off the field before the next comma (or the rest of the line).
std::string_view next_field(std::string_view& rest) {
  const std::size_t comma = rest.find(',');
  const std::string_view field = rest.substr(0, comma);
  rest.remove_prefix(comma == std::string_view::npos ? rest.size() : comma + 1);
  return field;
}

// hal/replay ends a line at the first CR or LF (strcspn), and fgets/strchr at a NUL.
std::string_view logical_line(std::span<const char> buffer, std::size_t length) {
  std::size_t n = 0;
  while (n < length && buffer[n] != '\r' && buffer[n] != '\0') ++n;
  return {buffer.data(), n};
}

}  // namespace

CsvStreamSource::CsvStreamSource(std::span<char> line_buffer, std::span<std::byte> read_buffer)
    : line_buf_(line_buffer), read_buf_(read_buffer) {}

template <typename... Parts>
void CsvStreamSource::message(const Parts&... parts) {
  TextWriter text(error_);
  if (name_ != nullptr) text << name_ << ':';
  text << line_ << ": ";
  (text << ... << parts);
  ++messages_;
  if (hook_ != nullptr) hook_(error_.data(), hook_context_);
}

CsvStreamSource::Line CsvStreamSource::next_line() {
  line_length_ = 0;
  bool too_long = false;
  bool any = false;
  for (;;) {
    if (read_pos_ == read_end_) {
      const std::int32_t n = reader_->read(read_buf_);
      if (n < 0) return Line::error;
      if (n == 0) {
        if (!any) return Line::end;
        break;  // a last line without a newline still counts
      }
      read_pos_ = 0;
      read_end_ = static_cast<std::size_t>(n);
    }
    const auto c = static_cast<char>(read_buf_[read_pos_++]);
    ++offset_;
    any = true;
    if (c == '\n') break;
    if (line_length_ < line_buf_.size()) {
      line_buf_[line_length_++] = c;
    } else {
      too_long = true;  // keep consuming up to the newline
    }
  }
  return too_long ? Line::too_long : Line::ok;
}

bool CsvStreamSource::rewind_to(std::uint32_t offset) {
  read_pos_ = 0;
  read_end_ = 0;
  offset_ = offset;
  return reader_->seek(offset);
}

bool CsvStreamSource::open(ByteReader& reader, const char* name, std::uint32_t period_us,
                           std::uint8_t adc_bits) {
  reader_ = &reader;
  name_ = name;
  bits_ = adc_bits;
  read_pos_ = read_end_ = 0;
  offset_ = 0;
  line_ = 0;
  messages_ = 0;
  sensors_ = 0;
  stats_ = SourceStats{};
  have_pending_ = started_ = false;
  grid_t_us_ = gap_left_ = last_t_us_ = last_line_ = 0;
  error_[0] = '\0';

  const Line header = next_line();
  line_ = 1;
  if (header == Line::end) {
    message("empty stream; expected the header t_us,s0,s1,...");
    return false;
  }
  if (header == Line::error) {
    message("read error in the header");
    return false;
  }
  if (header == Line::too_long) {
    message("header longer than ", line_buf_.size(), " characters");
    return false;
  }
  const std::string_view line = logical_line(line_buf_, line_length_);
  const std::size_t fields = field_count(line);
  std::string_view rest = line;
  if (fields < 3 || next_field(rest) != "t_us") {
    message("header must be t_us,s0,s1,... with at least two sensors");
    return false;
  }
  if (fields - 1 > kMaxSensors) {
    message("more than ", kMaxSensors, " sensor columns");
    return false;
  }
  for (std::size_t k = 0; k + 1 < fields; ++k) {
    const std::string_view column = next_field(rest);
    TextLine<8> expected;  // "s63"
    expected << 's' << k;
    if (column != expected.view()) {
      message("column ", k + 2, " is '", column, "', expected '", expected.view(), "'");
      return false;
    }
  }
  sensors_ = static_cast<std::uint16_t>(fields - 1);

  if (period_us == 0 && !infer_period(period_us)) return false;
  period_us_ = period_us;
  error_[0] = '\0';
  return true;
}

bool CsvStreamSource::infer_period(std::uint32_t& period_us) {
  // Reads every row's time, then goes back to the first row. Their messages are not
  // kept: the rows are read again, and reported then.
  const std::uint32_t data_start = offset_;
  const MessageHook hook = hook_;
  hook_ = nullptr;
  // First the median of the positive spacings of the first rows (robust to a gap or a
  // repeated row among them)...
  // (Two passes, no array of times: the stack is what the I-a image is short of.)
  std::array<std::uint64_t, kPeriodRows> spacing{};
  std::size_t found = 0;
  std::size_t n = 0;
  std::uint64_t first = 0;
  std::uint64_t previous = 0;
  Row r = Row::ok;
  while (found < kPeriodRows) {
    std::uint64_t time = 0;
    r = next_row(time, pending_);
    if (r == Row::end || r == Row::fatal) break;
    if (r != Row::ok) continue;
    if (found == 0) {
      first = time;
    } else if (time > previous) {
      const std::uint64_t d = time - previous;
      std::size_t at = n++;
      for (; at > 0 && spacing[at - 1] > d; --at) spacing[at] = spacing[at - 1];
      spacing[at] = d;
    }
    previous = time;
    ++found;
  }
  std::uint64_t period = n > 0 ? spacing[(n - 1) / 2] : 0;
  // ...then every row refines it: a row whose distance from the last row taken is
  // within a quarter period of a whole number of periods is taken, its slot counted
  // on from that row's, and the period becomes its time since the first row over its
  // slot. A row further off (much jitter on either row, or a row out of place) is
  // passed over and misleads nothing. The span's jitter is
  // divided by the slots, so the nominal grid of a jittered recording stays on the
  // rows to the end; an exactly periodic recording keeps its period exactly.
  // (Until the span holds 16 periods the median is the better estimate, and it is the
  // one used.)
  const std::uint64_t median = period;
  std::uint64_t slots = 0;
  std::uint64_t taken = first;
  const auto take = [&](std::uint64_t time) {
    if (period == 0 || time <= taken) return;
    const std::uint64_t d = time - taken;
    const std::uint64_t step = (d + period / 2) / period;
    const std::uint64_t nominal = step * period;
    const std::uint64_t off = d > nominal ? d - nominal : nominal - d;
    // (While the median is used every later row is taken: row to row, a whole number
    // of periods is unambiguous for jitter under a quarter period.)
    if (step == 0 || (slots >= kPeriodRows && off >= period / 4)) return;
    slots += step;
    taken = time;
    period = slots >= kPeriodRows ? (time - first + slots / 2) / slots : median;
  };
  // The second pass: every row from the first one on (the first is `first` itself).
  if (found >= 2 && period != 0 && rewind_to(data_start)) {
    bool at_first = true;
    for (;;) {
      std::uint64_t time = 0;
      r = next_row(time, pending_);
      if (r == Row::end || r == Row::fatal) break;
      if (r != Row::ok) continue;
      if (!at_first) take(time);
      at_first = false;
    }
  }
  hook_ = hook;
  if (found < 2 || period == 0 || period > 0xFFFF'FFFFULL) {
    message("cannot infer the sample period from the first rows; give it explicitly");
    return false;
  }
  period_us = static_cast<std::uint32_t>(period);
  if (!rewind_to(data_start)) {
    message("cannot seek back to the first row");
    return false;
  }
  line_ = 1;
  stats_ = SourceStats{};
  messages_ = 0;
  pending_ = SampleFrame{};
  return true;
}

CsvStreamSource::Row CsvStreamSource::next_row(std::uint64_t& t_us, SampleFrame& frame) {
  const Line status = next_line();
  if (status == Line::end) return Row::end;
  ++line_;
  if (status == Line::error) {
    message("read error; stopping");
    return Row::fatal;
  }
  if (status == Line::too_long) {
    ++stats_.malformed;
    message("line longer than ", line_buf_.size(), " characters; skipped");
    return Row::skip;
  }
  const std::string_view line = logical_line(line_buf_, line_length_);
  if (line.empty()) return Row::skip;  // blank line
  const std::size_t fields = field_count(line);
  if (fields != sensors_ + 1U) {
    ++stats_.malformed;
    if (fields > sensors_ + 1U) {
      message("expected ", sensors_ + 1, " fields (t_us and ", sensors_,
              " codes), found more; skipped");
    } else {
      message("expected ", sensors_ + 1, " fields (t_us and ", sensors_, " codes), found ",
              fields, "; skipped");
    }
    return Row::skip;
  }
  std::string_view rest = line;
  const std::string_view time = next_field(rest);
  if (!parse(time, t_us)) {
    ++stats_.malformed;
    message("t_us '", time, "' is not a non-negative integer; skipped");
    return Row::skip;
  }
  const std::uint32_t full = (1U << bits_) - 1U;
  frame.missing = 0;
  for (std::size_t k = 0; k < sensors_; ++k) {
    const std::string_view field = next_field(rest);
    if (field.empty()) {  // empty field: this sensor's sample is missing
      frame.missing |= std::uint64_t{1} << k;
      frame.codes[k] = 0;
      continue;
    }
    std::uint32_t code = 0;
    if (!parse(field, code) || code > full) {
      ++stats_.malformed;
      message("s", k, " '", field, "' is not an ADC code in [0, ", full, "]; skipped");
      return Row::skip;
    }
    frame.codes[k] = static_cast<std::uint16_t>(code);
  }
  frame.sensor_count = sensors_;
  frame.t_us = t_us;
  stats_.samples_missing += static_cast<std::uint64_t>(__builtin_popcountll(frame.missing));
  return Row::ok;
}

ReadStatus CsvStreamSource::deliver_pending(SampleFrame& out) {
  have_pending_ = false;
  out = pending_;
  // The row is this slot's sample whatever its jitter (less than half a period); the
  // frame carries the slot's time on the nominal grid.
  const std::uint64_t row_t = pending_.t_us;
  const bool late = row_t >= grid_t_us_;
  const std::uint64_t deviation = late ? row_t - grid_t_us_ : grid_t_us_ - row_t;
  if (deviation != 0) {
    ++stats_.off_grid;
    if (deviation > stats_.max_jitter_us) stats_.max_jitter_us = deviation;
  }
  out.t_us = grid_t_us_;
  grid_t_us_ += period_us_;
  last_t_us_ = row_t;
  last_line_ = line_;
  ++stats_.frames;
  return ReadStatus::ok;
}

ReadStatus CsvStreamSource::read(SampleFrame& out) {
  if (reader_ == nullptr || sensors_ == 0) return ReadStatus::error;
  if (gap_left_ > 0) {
    out = SampleFrame{};
    out.sensor_count = sensors_;
    out.t_us = grid_t_us_;
    out.missing = sensors_ >= 64 ? ~std::uint64_t{0} : ((std::uint64_t{1} << sensors_) - 1U);
    grid_t_us_ += period_us_;
    --gap_left_;
    ++stats_.frames;
    stats_.samples_missing += sensors_;
    return ReadStatus::ok;
  }
  if (have_pending_) return deliver_pending(out);
  for (;;) {
    std::uint64_t t = 0;
    const Row r = next_row(t, pending_);
    if (r == Row::end) return ReadStatus::end_of_stream;
    if (r == Row::fatal) return ReadStatus::error;
    if (r == Row::skip) continue;
    if (!started_) {
      started_ = true;
      grid_t_us_ = t;  // slot 0
      return deliver_pending(out);
    }
    const std::uint64_t half = period_us_ / 2;
    if (t + half <= grid_t_us_) {
      // Half a period or more before the next slot: a slot already delivered. Skipped;
      // nothing delivered is taken back.
      ++stats_.malformed;
      if (t + half + period_us_ > grid_t_us_) {
        message("t_us ", t, " falls in the slot of line ", last_line_, " (t_us ", last_t_us_,
                "): a duplicate; skipped");
      } else {
        message("t_us ", t, " is out of order: before the slot of line ", last_line_, " (t_us ",
                last_t_us_, "); skipped");
      }
      continue;
    }
    if (t >= grid_t_us_ + half) {
      // Half a period or more after the next slot: the slots before the row's own (the
      // nearest one) are missing.
      const std::uint64_t missing = (t - grid_t_us_ + period_us_ - half) / period_us_;
      if (missing > kMaxGapFrames) {
        message("t_us jumps by ", t - grid_t_us_, " us, more than ", kMaxGapFrames,
                " sample periods; stopping");
        return ReadStatus::error;
      }
      ++stats_.gaps;
      message("gap of ", missing, " sample(s) before t_us ", t, "; delivered as missing samples");
      gap_left_ = missing;
      have_pending_ = true;
      return read(out);
    }
    return deliver_pending(out);
  }
}

}  // namespace bodyschema::hal::semihost
