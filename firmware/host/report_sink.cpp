#include "report_sink.hpp"

#include <algorithm>

#include "dsp/metrics.hpp"

namespace bodyschema::firmware {

namespace {
std::optional<double> valid(double v) {
  if (v < 0.0) return std::nullopt;  // metrics::kInvalidLayout
  return v;
}
}  // namespace

ReportSink::ReportSink(std::vector<float> truth, std::uint8_t dims,
                       std::set<std::uint64_t> snapshot_steps)
    : truth_(std::move(truth)), dims_(dims), pending_(std::move(snapshot_steps)) {}

hal::PublishStatus ReportSink::publish(const hal::SchemaSnapshot& s) {
  namespace m = dsp::metrics;
  const std::uint64_t step = s.counters.samples;
  ErrorRow row;
  row.step = step;
  row.clusters = s.cluster_count;
  Snapshot snap;
  snap.step = step;
  snap.positions.assign(s.positions.begin(), s.positions.end());
  snap.similarity.assign(s.similarity.begin(), s.similarity.end());
  snap.distance.assign(s.distance.begin(), s.distance.end());
  snap.labels.assign(s.labels.begin(), s.labels.end());
  excluded_ = s.excluded_sensors;
  if (!truth_.empty() && s.counters.mds_updates > 0) {
    // Errors over the sensors in the map: one left out as faulty has no position.
    std::vector<float> truth_in, est_in;
    std::size_t kept = 0;
    for (std::size_t i = 0; i < s.sensor_count; ++i) {
      if ((s.excluded_sensors >> i) & 1U) continue;
      ++kept;
      for (std::size_t d = 0; d < dims_; ++d) {
        truth_in.push_back(truth_[i * dims_ + d]);
        est_in.push_back(s.positions[i * dims_ + d]);
      }
    }
    row.relative = valid(m::relative_error(truth_in, est_in, kept, dims_));
    row.relative_mirror = valid(m::relative_error_mirror(truth_in, est_in, kept, dims_));
    row.procrustes = valid(m::procrustes_error(truth_in, est_in, kept, dims_));
    snap.aligned.resize(snap.positions.size());
    if (!m::procrustes_align(truth_, s.positions, s.sensor_count, dims_, snap.aligned)) {
      snap.aligned.clear();
    }
  }
  // Morphology events not seen before, in sequence order.
  std::vector<dsp::MorphologyEvent> fresh;
  for (const dsp::MorphologyEvent& e : s.morphology_events)
    if (e.sequence > events_seen_) fresh.push_back(e);
  std::sort(fresh.begin(), fresh.end(),
            [](const dsp::MorphologyEvent& a, const dsp::MorphologyEvent& b) { return a.sequence < b.sequence; });
  for (const dsp::MorphologyEvent& e : fresh) {
    events_missed_ += e.sequence - events_seen_ - 1;
    events_seen_ = e.sequence;
    events_.push_back(e);
  }
  if (s.morphology_event_count > events_seen_) {  // all of them left the ring unseen
    events_missed_ += s.morphology_event_count - events_seen_;
    events_seen_ = s.morphology_event_count;
  }
  // The final publication repeats the last periodic one when the run ends on a multiple.
  if (rows_.empty() || rows_.back().step != step) {
    rows_.push_back(row);
  }
  while (!pending_.empty() && *pending_.begin() <= step) {
    pending_.erase(pending_.begin());
    if (snapshots_.empty() || snapshots_.back().step != step) snapshots_.push_back(snap);
  }
  last_ = std::move(snap);
  return hal::PublishStatus::ok;
}

}  // namespace bodyschema::firmware
