#include "hal/candump/candump_replay_source.hpp"

#include <cstdio>
#include <cstring>

#include "hal/can_protocol/can_map_file.hpp"
#include "hal/can_protocol/sample_codec.hpp"

namespace bodyschema::hal::candump {

namespace {

// Channels of a default classic sample frame from its length: 1 + ceil(1.5 k) bytes.
int channels_for_length(std::size_t len) {
  for (int k = 1; k <= static_cast<int>(can::kClassicChannels); ++k) {
    if (can::sample_payload_bytes(static_cast<std::size_t>(k)) == len) return k;
  }
  return 0;
}

std::string hex_id(const can::CanFrame& f) {
  char b[16];
  std::snprintf(b, sizeof b, f.extended() ? "%08X" : "%03X", f.id);
  return b;
}

}  // namespace

bool CandumpReplaySource::infer(const std::string& path, const ReplayOptions& options) {
  CandumpReader scan;
  if (!scan.open(path)) {
    error_ = scan.error();
    return false;
  }
  const bool need_sensors = options.map_file.empty() && options.sensors == 0;
  int channels[can::kMaxSampleFrames] = {};
  bool fd_seen = false;
  // Period: first-frame times of frame 0's counters.
  int first_counter = -1;
  std::uint64_t first_t = 0;
  std::uint32_t period = 0;
  Record r;
  for (std::size_t lines = 0; lines < kScanLines; ++lines) {
    const CandumpReader::Next n = scan.next(r);
    if (n == CandumpReader::Next::end) break;
    if (n != CandumpReader::Next::record) continue;
    if (!iface_.empty() && iface_ != r.iface) continue;
    const can::CanFrame& f = r.frame;
    if (f.error() || f.remote() || f.extended()) continue;
    if (need_sensors) {
      if (!f.fd() && f.id >= can::kDefaultClassicBaseId && f.id < can::kDefaultClassicBaseId + 16) {
        channels[f.id - can::kDefaultClassicBaseId] = channels_for_length(f.len);
      } else if (f.fd() && f.id >= can::kDefaultFdBaseId && f.id < can::kDefaultFdBaseId + 2) {
        fd_seen = true;
      }
    } else if (map_.frame_count > 0 && map_.find(f.id, false) == 0 && f.len > 0 && period == 0) {
      if (first_counter < 0) {
        first_counter = f.data[0];
        first_t = r.t_us;
      } else if (f.data[0] != first_counter && r.t_us > first_t) {
        const unsigned d = static_cast<std::uint8_t>(f.data[0] - first_counter);
        if (d < 128) period = static_cast<std::uint32_t>((r.t_us - first_t) / d);
      }
    }
  }
  if (need_sensors) {
    std::size_t n = 0;
    std::size_t f = 0;
    while (f < 16 && channels[f] != 0) {
      n += static_cast<std::size_t>(channels[f]);
      if (channels[f] != static_cast<int>(can::kClassicChannels)) {
        ++f;
        break;
      }
      ++f;
    }
    if (n == 0) {
      error_ = path + (fd_seen ? ": CAN FD sample frames do not tell the sensor count; give it (--sensors N) or a CAN map (--can-map FILE)"
                               : ": no sample frames of the default map (ids 0x100.., docs/CAN.md) in its first lines; give a CAN map (--can-map FILE)");
      return false;
    }
    map_ = can::default_map(static_cast<std::uint16_t>(n), false, 0, options.period_us);
    return infer(path, ReplayOptions{"-", map_.sensor_count, false, options.period_us, options.iface});
  }
  if (period_us_ == 0) period_us_ = period;
  return true;
}

bool CandumpReplaySource::open(const std::string& path, const ReplayOptions& options) {
  path_ = path;
  iface_ = options.iface;
  if (!options.map_file.empty()) {
    std::string err;
    if (!can::load_can_map(options.map_file, map_, err)) {
      error_ = err;
      return false;
    }
  } else if (options.sensors != 0) {
    map_ = can::default_map(options.sensors, options.fd, 0, options.period_us);
    if (const can::MapStatus st = can::validate(map_); st != can::MapStatus::ok) {
      error_ = std::string("default CAN map: ") + can::to_string(st);
      return false;
    }
  }
  period_us_ = options.period_us != 0 ? options.period_us : map_.sample_period_us;
  if (!infer(path, options)) return false;
  map_.sample_period_us = period_us_;
  if (!reader_.open(path)) {
    error_ = reader_.error();
    return false;
  }
  assembler_.reset(map_);
  error_.clear();
  return true;
}

void CandumpReplaySource::warn(const std::string& message) {
  error_ = message;
  if (warning_count_ < kMaxWarnings) {
    warnings_ += message;
    warnings_ += '\n';
  } else if (warning_count_ == kMaxWarnings) {
    warnings_ += path_ + ": more problems; not listed (see the counters)\n";
  }
  ++warning_count_;
}

std::string CandumpReplaySource::take_warnings() {
  std::string w;
  w.swap(warnings_);
  return w;
}

void CandumpReplaySource::sync_stats() {
  const can::AssemblerStats& a = assembler_.stats();
  stats_.samples_missing = a.samples_missing;
  stats_.gaps = a.gaps;
  stats_.malformed = a.malformed + a.late + a.duplicates + replay_.bad_lines;
}

can::LinkStatus CandumpReplaySource::link_status() const {
  const can::AssemblerStats& a = assembler_.stats();
  can::LinkStatus s;
  s.frames_received = a.frames_received;
  s.frames_lost = a.frames_lost;
  s.malformed = stats_.malformed;
  return s;
}

ReadStatus CandumpReplaySource::read(SampleFrame& out) {
  for (;;) {
    if (assembler_.pop(out)) {
      ++stats_.frames;
      sync_stats();
      return ReadStatus::ok;
    }
    if (ended_) return ReadStatus::end_of_stream;
    Record r;
    const CandumpReader::Next n = reader_.next(r);
    if (n == CandumpReader::Next::end) {
      ended_ = true;
      const std::uint64_t gaps = assembler_.stats().gaps;
      assembler_.flush();
      if (assembler_.stats().gaps != gaps) {
        warn(path_ + ": the last sample instant is incomplete; its missing frames are delivered as missing samples");
      }
      continue;
    }
    const std::string where = path_ + ":" + std::to_string(reader_.line_number()) + ": ";
    ++replay_.lines;
    if (n == CandumpReader::Next::bad_line) {
      ++replay_.bad_lines;
      sync_stats();
      warn(where + to_string(reader_.last_status()) + "; skipped");
      continue;
    }
    if (!iface_.empty() && iface_ != r.iface) {
      ++replay_.other_iface;
      continue;
    }
    if (r.frame.error()) {
      ++replay_.error_frames;
      continue;
    }
    const can::AssemblerStats before = assembler_.stats();
    const can::Verdict v = assembler_.push(r.frame, r.t_us);
    const can::AssemblerStats& after = assembler_.stats();
    switch (v) {
      case can::Verdict::malformed: {
        const int f = map_.find(r.frame.id, r.frame.extended());
        warn(where + "sample frame " + hex_id(r.frame) + " has " + std::to_string(r.frame.len) + " bytes" +
             (r.frame.fd() ? " (CAN FD)" : "") + ", expected " +
             std::to_string(map_.frames[static_cast<std::size_t>(f)].payload_len()) +
             ((map_.frames[static_cast<std::size_t>(f)].flags & can::kFd) != 0 ? " (CAN FD)" : "") + "; skipped");
        break;
      }
      case can::Verdict::late:
        warn(where + "sample frame " + hex_id(r.frame) + " with counter " + std::to_string(r.frame.data[0]) +
             " belongs to an instant already delivered; skipped");
        break;
      case can::Verdict::duplicate:
        warn(where + "sample frame " + hex_id(r.frame) + " repeats counter " + std::to_string(r.frame.data[0]) +
             "; skipped");
        break;
      default:
        break;
    }
    if (after.gaps != before.gaps) {
      warn(where + "before counter " + std::to_string(r.frame.data[0]) + ": " +
           std::to_string(after.frames_lost - before.frames_lost) + " sample frame(s) lost (" +
           std::to_string(after.instants_lost - before.instants_lost) +
           " whole instant(s)); delivered as missing samples");
    }
    sync_stats();
  }
}

}  // namespace bodyschema::hal::candump
