// SchemaSink: where the estimated body schema goes (stdout/CSV on the host, CAN
// frames, semihosting on QEMU).
//
// A snapshot borrows the estimator's arrays for the duration of publish(); a sink
// that queues must copy what it keeps. Sinks never allocate per call.
#pragma once

#include <cstdint>
#include <span>

#include "dsp/clustering.hpp"

namespace bodyschema::hal {

struct SchemaCounters {
  std::uint64_t samples = 0;         ///< frames pushed into the estimator
  std::uint64_t evaluations = 0;     ///< pair evaluations done (eqs. 1-3, 8)
  std::uint64_t skipped_flat = 0;    ///< pair evaluations skipped: a flat window
  std::uint64_t mds_updates = 0;     ///< MDS solutions computed
  std::uint64_t frames_missing = 0;  ///< source samples marked missing
  std::uint64_t malformed = 0;       ///< source inputs rejected
};

struct SchemaSnapshot {
  std::uint64_t sample_index = 0;       ///< newest sample pushed
  std::uint64_t t_us = 0;               ///< its time
  std::uint16_t sensor_count = 0;
  std::uint8_t dims = 0;                ///< 2 or 3
  std::span<const float> positions;     ///< sensor_count x dims, row-major, in lag samples
  std::span<const std::uint8_t> labels; ///< cluster label per sensor
  std::uint16_t cluster_count = 0;
  std::span<const float> distance;      ///< F-hat, sensor_count x sensor_count (eq. 7)
  std::span<const float> similarity;    ///< R-hat (eq. 9), sensor_count x sensor_count
  /// Cluster splits and merges (beyond the paper): how many so far, and the latest few
  /// in ring order (sort by sequence; a sink emits those with a sequence it has not seen).
  std::uint64_t morphology_event_count = 0;
  std::span<const dsp::MorphologyEvent> morphology_events;
  float epsilon = 0.0f;                 ///< the clustering threshold of the last update
  std::uint64_t excluded_sensors = 0;   ///< bit k: sensor k left out of the map (a fault)
  SchemaCounters counters;
};

enum class PublishStatus : std::uint8_t {
  ok,
  busy,   ///< the transport is full; the sink keeps the snapshot and retries later
  error,  ///< the transport failed; see last_error()
};

class SchemaSink {
 public:
  SchemaSink(const SchemaSink&) = delete;
  SchemaSink& operator=(const SchemaSink&) = delete;

  virtual PublishStatus publish(const SchemaSnapshot& snapshot) = 0;
  [[nodiscard]] virtual const char* last_error() const = 0;

 protected:
  SchemaSink() = default;
  ~SchemaSink() = default;
};

}  // namespace bodyschema::hal
