#include "hal/can_protocol/sample_assembler.hpp"

#include "hal/can_protocol/sample_codec.hpp"

namespace bodyschema::hal::can {

namespace {

std::uint64_t all_sensors(std::uint16_t n) {
  return n >= 64 ? ~std::uint64_t{0} : (std::uint64_t{1} << n) - 1U;
}

unsigned popcount(std::uint64_t v) { return static_cast<unsigned>(__builtin_popcountll(v)); }

}  // namespace

void SampleAssembler::reset(const CanMap& map) {
  *this = SampleAssembler{};
  map_ = &map;
  period_us_ = map.sample_period_us;
  measure_period_ = period_us_ == 0;
}

void SampleAssembler::observe(std::uint64_t index, std::uint64_t t_us) {
  // The long-run mean spacing of instants, (t - t0) / index: robust to a sender whose
  // frames come in bursts (jitter averages out), unlike the spacing of two instants.
  if (t_us == kNoTime || !started_ || t_us <= t0_us_ || index < kMinInstantsForPeriod) return;
  measured_period_us_ = static_cast<double>(t_us - t0_us_) / static_cast<double>(index);
}

std::uint64_t SampleAssembler::time_of(std::uint64_t index, std::uint64_t first_frame_t_us) const {
  if (!measure_period_ && started_) return t0_us_ + index * period_us_;
  // Measured period: an instant carries its first frame's time, a lost one the time
  // one period after the previous; never earlier than the previous.
  std::uint64_t t = first_frame_t_us != kNoTime ? first_frame_t_us : last_out_t_us_ + period_us_;
  if (index == 0 && first_frame_t_us == kNoTime) t = last_out_t_us_;
  return t < last_out_t_us_ ? last_out_t_us_ : t;
}

double SampleAssembler::period_for_time() const {
  if (measured_period_us_ > 0.0) return measured_period_us_;
  return static_cast<double>(map_->sample_period_us);
}

std::int64_t SampleAssembler::resolve(unsigned d, std::uint64_t ref_t_us, std::uint64_t t_us) const {
  // A frame a few instants behind is late (CAN reorders little: a node's queue, a
  // second node); anything else is ahead by d, plus whole turns of the counter when the
  // receive times say so.
  const bool may_be_late = d > 256U - kLateWindow;
  const double period = period_for_time();
  if (period <= 0.0 || ref_t_us == kNoTime || t_us == kNoTime) {
    return may_be_late ? static_cast<std::int64_t>(d) - 256 : static_cast<std::int64_t>(d);
  }
  double est = (static_cast<double>(t_us) - static_cast<double>(ref_t_us)) / period;
  // Beyond any real gap; keeps the conversions below in range for absurd timestamps.
  if (est > 1e15) est = 1e15;
  if (est < -1e15) est = -1e15;
  double m = (est - static_cast<double>(d)) / 256.0;
  m = m < 0.0 ? 0.0 : static_cast<double>(static_cast<std::int64_t>(m + 0.5));
  const double ahead = static_cast<double>(d) + 256.0 * m;
  if (may_be_late) {
    const double behind = static_cast<double>(d) - 256.0;
    const double ea = ahead > est ? ahead - est : est - ahead;
    const double eb = behind > est ? behind - est : est - behind;
    if (eb < ea) return static_cast<std::int64_t>(d) - 256;
  }
  return static_cast<std::int64_t>(ahead);
}

void SampleAssembler::start(std::uint64_t index, std::uint8_t counter, std::uint64_t t_us) {
  if (!started_) {
    started_ = true;
    t0_us_ = t_us != kNoTime ? t_us : 0;
  }
  open_ = true;
  cur_index_ = index;
  cur_counter_ = counter;
  cur_t_us_ = t_us;
  cur_mask_ = 0;
  cur_ = SampleFrame{};
  cur_.sensor_count = map_->sensor_count;
}

void SampleAssembler::close_open(SampleFrame& out) {
  std::uint64_t missing = all_sensors(map_->sensor_count);
  for (std::size_t f = 0; f < map_->frame_count; ++f) {
    if ((cur_mask_ >> f) & 1U) {
      const SampleFrameSpec& s = map_->frames[f];
      for (std::size_t c = 0; c < s.channels; ++c) missing &= ~(std::uint64_t{1} << s.sensor[c]);
    }
  }
  const std::uint64_t lost = map_->all_frames_mask() & ~cur_mask_;
  stats_.frames_lost += popcount(lost);
  stats_.samples_missing += popcount(missing);
  ++stats_.instants;
  if (missing != 0) ++stats_.instants_partial;
  cur_.missing = missing;
  cur_.t_us = time_of(cur_index_, cur_t_us_);
  last_out_t_us_ = cur_.t_us;
  out = cur_;
  have_last_ = true;
  last_counter_ = cur_counter_;
  last_index_ = cur_index_;
  last_t_us_ = cur_t_us_;
  open_ = false;
}

Verdict SampleAssembler::push(const CanFrame& frame, std::uint64_t t_us) {
  if (ready()) return Verdict::busy;
  if (frame.error()) return Verdict::not_data;
  const int f = map_ != nullptr ? map_->find(frame.id, frame.extended()) : -1;
  if (f < 0) {
    ++stats_.unknown_id;
    return Verdict::unknown_id;
  }
  const SampleFrameSpec& spec = map_->frames[static_cast<std::size_t>(f)];
  if (check_sample_frame(spec, frame) != SampleFrameCheck::ok) {
    ++stats_.malformed;
    return Verdict::malformed;
  }
  const std::uint8_t counter = frame.data[0];

  // Where does this frame's instant lie relative to what we have?
  std::uint64_t index = 0;
  bool same = false;
  if (open_) {
    const std::int64_t k = resolve(static_cast<std::uint8_t>(counter - cur_counter_), cur_t_us_, t_us);
    if (k < 0) {
      ++stats_.late;
      return Verdict::late;
    }
    same = k == 0;
    index = cur_index_ + static_cast<std::uint64_t>(k);
  } else if (have_last_) {
    const std::int64_t k = resolve(static_cast<std::uint8_t>(counter - last_counter_), last_t_us_, t_us);
    if (k <= 0) {
      ++stats_.late;
      return Verdict::late;
    }
    index = last_index_ + static_cast<std::uint64_t>(k);
  }

  if (same) {
    const std::uint64_t bit = std::uint64_t{1} << static_cast<unsigned>(f);
    if ((cur_mask_ & bit) != 0) {
      ++stats_.duplicates;
      return Verdict::duplicate;
    }
  } else {
    // A new instant begins: decide the open one, then the lost instants in between.
    std::uint64_t prev = 0;
    bool have_prev = false;
    bool loss = false;
    if (open_) {
      const std::uint64_t before = stats_.instants_partial;
      close_open(a_);
      have_a_ = true;
      loss = stats_.instants_partial != before;
      prev = cur_index_;
      have_prev = true;
    } else if (have_last_) {
      prev = last_index_;
      have_prev = true;
    }
    if (have_prev && index > prev + 1) {
      std::uint64_t fill = index - prev - 1;
      if (fill > kMaxFill) {
        ++stats_.fill_capped;
        fill = kMaxFill;
      }
      fill_left_ = fill;
      fill_index_ = prev + 1;
      stats_.instants += fill;
      stats_.instants_lost += fill;
      stats_.frames_lost += fill * map_->frame_count;
      stats_.samples_missing += fill * map_->sensor_count;
      loss = true;
    }
    if (loss) ++stats_.gaps;
    start(index, counter, t_us);
    observe(index, t_us);
    if (measure_period_ && measured_period_us_ > 0.0) {
      period_us_ = static_cast<std::uint32_t>(measured_period_us_ + 0.5);
    }
  }

  const std::uint64_t bit = std::uint64_t{1} << static_cast<unsigned>(f);
  cur_mask_ |= bit;
  const std::uint8_t* samples = frame.data.data() + 1;
  for (std::size_t c = 0; c < spec.channels; ++c) {
    cur_.codes[spec.sensor[c]] = unpack12(samples, c);
  }
  ++stats_.frames_received;
  if (cur_mask_ == map_->all_frames_mask()) {
    close_open(b_);
    have_b_ = true;
  }
  return Verdict::accepted;
}

bool SampleAssembler::pop(SampleFrame& out) {
  if (have_a_) {
    have_a_ = false;
    out = a_;
    return true;
  }
  if (fill_left_ > 0) {
    out = SampleFrame{};
    out.sensor_count = map_->sensor_count;
    out.missing = all_sensors(map_->sensor_count);
    out.t_us = time_of(fill_index_, kNoTime);
    last_out_t_us_ = out.t_us;
    ++fill_index_;
    --fill_left_;
    return true;
  }
  if (have_b_) {
    have_b_ = false;
    out = b_;
    return true;
  }
  return false;
}

void SampleAssembler::flush() {
  if (!open_ || have_b_) return;
  const std::uint64_t before = stats_.instants_partial;
  if (!have_a_ && fill_left_ == 0) {
    close_open(a_);
    have_a_ = true;
  } else {
    close_open(b_);
    have_b_ = true;
  }
  if (stats_.instants_partial != before) ++stats_.gaps;
}

}  // namespace bodyschema::hal::can
