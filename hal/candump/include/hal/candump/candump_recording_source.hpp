// CandumpRecordingSource: passes frames through from another SampleSource and writes
// each sample instant as the sensor frames a node would send (`candump -l` format), so
// a simulated run can be replayed with canplayer onto a bus, opened in the CAN tools, or
// replayed with `bodyschema replay`. A frame whose samples are not all present is not
// written, as it would not be on a bus; the replay marks its samples missing.
//
// Timestamps: t_us of the instant + `epoch_us` (default 0). Host tool code; allocates
// nothing per frame.
#pragma once

#include <cstdint>

#include "hal/can_protocol/can_map.hpp"
#include "hal/candump/candump_log.hpp"
#include "hal/sample_source.hpp"

namespace bodyschema::hal::candump {

class CandumpRecordingSource final : public SampleSource {
 public:
  /// `map` must describe inner's sensors (see ok()) and outlive this object.
  CandumpRecordingSource(SampleSource& inner, const can::CanMap& map, CandumpWriter& out,
                         std::uint64_t epoch_us = 0);

  /// False when the map does not fit the inner source (sensor count differs).
  [[nodiscard]] bool ok() const { return ok_; }

  [[nodiscard]] std::uint16_t sensor_count() const override { return inner_.sensor_count(); }
  [[nodiscard]] std::uint32_t sample_period_us() const override { return inner_.sample_period_us(); }
  [[nodiscard]] std::uint8_t adc_bits() const override { return inner_.adc_bits(); }
  ReadStatus read(SampleFrame& frame) override;
  [[nodiscard]] const SourceStats& stats() const override { return inner_.stats(); }
  [[nodiscard]] const char* last_error() const override { return inner_.last_error(); }

 private:
  SampleSource& inner_;
  const can::CanMap& map_;
  CandumpWriter& out_;
  std::uint64_t epoch_us_;
  std::uint64_t instant_ = 0;
  bool ok_;
};

/// Writes every sample frame of one instant (counter = instant mod 256) to `out`;
/// frames with a missing sample are left out. Returns the number written.
std::size_t write_instant(const can::CanMap& map, const SampleFrame& frame, std::uint8_t counter,
                          std::uint64_t t_us, CandumpWriter& out);

}  // namespace bodyschema::hal::candump
