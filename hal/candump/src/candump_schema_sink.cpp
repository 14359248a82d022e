#include "hal/candump/candump_schema_sink.hpp"

namespace bodyschema::hal::candump {

PublishStatus CandumpSchemaSink::publish(const SchemaSnapshot& snapshot) {
  const can::LinkStatus link = link_ != nullptr ? link_->link_status() : can::LinkStatus{};
  const std::size_t n = can::encode_publication(snapshot, link, static_cast<std::uint8_t>(publication_ & 0xFFU),
                                                base_id_, extended_, events_sent_, frames_);
  if (n == 0) return PublishStatus::error;
  ++publication_;
  for (std::size_t k = 0; k < n; ++k) {
    if (!out_.write(frames_[k], snapshot.t_us + epoch_us_)) return PublishStatus::error;
  }
  return PublishStatus::ok;
}

}  // namespace bodyschema::hal::candump
