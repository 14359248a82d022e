// ReportSink: the host build's SchemaSink. It keeps what the reports need from each
// published snapshot: the error metrics against a known layout (eq. 11, its mirror-free
// variant, Procrustes), the cluster count, and full snapshots at chosen steps.
//
// Host tool code: it allocates as it records (a row per publication), never in the
// estimator's path.
#pragma once

#include <cstdint>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include "hal/schema_sink.hpp"

namespace bodyschema::firmware {

struct ErrorRow {
  std::uint64_t step = 0;                 ///< samples pushed
  std::optional<double> relative;         ///< eq. 11 (none without a truth layout)
  std::optional<double> relative_mirror;  ///< eq. 11 allowing a reflection
  std::optional<double> procrustes;       ///< rotation, reflection, scale removed
  std::uint16_t clusters = 0;
};

struct Snapshot {
  std::uint64_t step = 0;
  std::vector<float> positions;   ///< n x dims as estimated (lag samples)
  std::vector<float> aligned;     ///< estimate mapped onto the truth (empty without one)
  std::vector<float> similarity;  ///< n x n
  std::vector<float> distance;    ///< n x n
  std::vector<std::uint8_t> labels;
};

class ReportSink final : public hal::SchemaSink {
 public:
  /// truth: n x dims, or empty. Snapshots are kept at the first publication at or
  /// after each of `snapshot_steps` (and always for the last publication).
  ReportSink(std::vector<float> truth, std::uint8_t dims, std::set<std::uint64_t> snapshot_steps);

  hal::PublishStatus publish(const hal::SchemaSnapshot& snapshot) override;
  [[nodiscard]] const char* last_error() const override { return ""; }

  [[nodiscard]] const std::vector<ErrorRow>& rows() const { return rows_; }
  [[nodiscard]] const std::vector<Snapshot>& snapshots() const { return snapshots_; }
  [[nodiscard]] const Snapshot& last() const { return last_; }
  [[nodiscard]] bool has_truth() const { return !truth_.empty(); }
  /// Every morphology event published, in order; events_missed() counts those that
  /// left the estimator's ring before a publication saw them.
  [[nodiscard]] const std::vector<dsp::MorphologyEvent>& events() const { return events_; }
  [[nodiscard]] std::uint64_t events_missed() const { return events_missed_; }
  /// Sensors left out of the last published map (bit k: sensor k); the error metrics
  /// are over the others.
  [[nodiscard]] std::uint64_t excluded() const { return excluded_; }

 private:
  std::vector<float> truth_;
  std::uint8_t dims_;
  std::set<std::uint64_t> pending_;
  std::vector<ErrorRow> rows_;
  std::vector<Snapshot> snapshots_;
  Snapshot last_;
  std::vector<dsp::MorphologyEvent> events_;
  std::uint64_t events_seen_ = 0;
  std::uint64_t events_missed_ = 0;
  std::uint64_t excluded_ = 0;
};

}  // namespace bodyschema::firmware
