// RecordingSource: passes frames through from another SampleSource and writes each
// one as a row of the recorded-stream CSV (t_us,s0,...; see hal/replay), so a run can
// be replayed later with `bodyschema replay`. Missing samples are written as empty
// fields. Host tool code.
#pragma once

#include <cstdio>
#include <string>

#include "hal/sample_source.hpp"

namespace bodyschema::firmware {

class RecordingSource final : public hal::SampleSource {
 public:
  RecordingSource(hal::SampleSource& inner, std::FILE* out) : inner_(inner), out_(out) {
    std::fputs("t_us", out_);
    for (unsigned k = 0; k < inner_.sensor_count(); ++k) std::fprintf(out_, ",s%u", k);
    std::fputc('\n', out_);
  }
  [[nodiscard]] std::uint16_t sensor_count() const override { return inner_.sensor_count(); }
  [[nodiscard]] std::uint32_t sample_period_us() const override { return inner_.sample_period_us(); }
  [[nodiscard]] std::uint8_t adc_bits() const override { return inner_.adc_bits(); }
  hal::ReadStatus read(hal::SampleFrame& frame) override {
    const hal::ReadStatus s = inner_.read(frame);
    if (s == hal::ReadStatus::ok) {
      std::fprintf(out_, "%llu", static_cast<unsigned long long>(frame.t_us));
      for (unsigned k = 0; k < frame.sensor_count; ++k) {
        if (frame.is_missing(k)) {
          std::fputc(',', out_);
        } else {
          std::fprintf(out_, ",%u", static_cast<unsigned>(frame.codes[k]));
        }
      }
      std::fputc('\n', out_);
    }
    return s;
  }
  [[nodiscard]] const hal::SourceStats& stats() const override { return inner_.stats(); }
  [[nodiscard]] const char* last_error() const override { return inner_.last_error(); }

 private:
  hal::SampleSource& inner_;
  std::FILE* out_;
};

}  // namespace bodyschema::firmware
