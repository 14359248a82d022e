// CandumpSchemaSink: the schema frames a firmware would publish on CAN
// (can_protocol/schema_codec.hpp), written to a `candump -l` log instead of a bus. The
// direct host run writes one; the run over CAN captures the bus with candump; the two
// are compared frame for frame (tests/can/vcan_suite.sh).
//
// Morphology events new since the previous publication are written with it, as on the
// bus (can::encode_publication). Timestamps are the snapshot's t_us + epoch_us.
// Memory: one publication of frames (publication_frame_capacity(64) x 72 bytes). No
// allocation per publish.
#pragma once

#include <array>
#include <cstdint>

#include "hal/can_protocol/can_map.hpp"
#include "hal/can_protocol/schema_codec.hpp"
#include "hal/candump/candump_log.hpp"
#include "hal/schema_sink.hpp"

namespace bodyschema::hal::candump {

class CandumpSchemaSink final : public SchemaSink {
 public:
  CandumpSchemaSink(CandumpWriter& out, std::uint32_t base_id = can::kDefaultSchemaBaseId,
                    bool extended = false, std::uint64_t epoch_us = 0)
      : out_(out), base_id_(base_id), extended_(extended), epoch_us_(epoch_us) {}

  /// Link counters to include (a CAN source); none: zeros.
  void attach(const can::LinkMonitor* link) { link_ = link; }

  PublishStatus publish(const SchemaSnapshot& snapshot) override;
  [[nodiscard]] const char* last_error() const override { return out_.error().c_str(); }
  [[nodiscard]] std::uint64_t publications() const { return publication_; }

 private:
  CandumpWriter& out_;
  std::uint32_t base_id_;
  bool extended_;
  std::uint64_t epoch_us_;
  const can::LinkMonitor* link_ = nullptr;
  std::uint64_t publication_ = 0;
  std::uint64_t events_sent_ = 0;
  std::array<can::CanFrame, can::publication_frame_capacity(can::kMaxMapSensors)> frames_{};
};

}  // namespace bodyschema::hal::candump
