// sweep_consumer: the library as a user's own program meets it. Its own sample source
// (a shadow edge sweeping across six sensors on a plate, from a new direction every
// 400 samples), its own schema sink, the firmware main loop (firmware::Application) and
// a compile-time sized estimator; at the end the map is compared with the true layout.
// Exit status 0 when the Procrustes error is below 0.2, 1 otherwise, 2 on a setup error.
#include <array>
#include <cmath>
#include <cstdint>
#include <cstdio>

#include "app/application.hpp"
#include "dsp/body_schema_estimator.hpp"
#include "dsp/metrics.hpp"
#include "hal/sample_source.hpp"
#include "hal/schema_sink.hpp"

namespace {

using namespace bodyschema;

constexpr std::size_t kSensors = 6;
// Sensor positions in samples of edge travel (the map's unit is lag samples).
constexpr std::array<float, 2 * kSensors> kTruth = {0, 0, 12, 0, 24, 4, 6, 14, 20, 18, 30, 16};

// A smooth random level (light and shadow) travelling over the plate: sensor k reads it
// delayed by the projection of its position on the sweep direction.
class SweepSource final : public hal::SampleSource {
 public:
  std::uint16_t sensor_count() const override { return kSensors; }
  std::uint32_t sample_period_us() const override { return 16000; }
  std::uint8_t adc_bits() const override { return 12; }
  hal::ReadStatus read(hal::SampleFrame& out) override {
    if (t_ >= kSteps) return hal::ReadStatus::end_of_stream;
    if (t_ % 400 == 0) direction_ = 6.283185307179586 * uniform();
    level_[t_ % kHistory] = next_level();
    out.t_us = t_ * sample_period_us();
    out.missing = 0;
    out.sensor_count = kSensors;
    for (std::size_t k = 0; k < kSensors; ++k) {
      const double shift = 40.0 + kTruth[2 * k] * std::cos(direction_) + kTruth[2 * k + 1] * std::sin(direction_);
      const auto back = static_cast<std::uint64_t>(std::lround(shift));  // 6..74 samples
      const double v = t_ >= back ? level_[(t_ - back) % kHistory] : 0.0;
      const double code = 2048.0 + 900.0 * v + 8.0 * (uniform() - 0.5);
      out.codes[k] = static_cast<std::uint16_t>(code < 0.0 ? 0.0 : code > 4095.0 ? 4095.0 : code);
    }
    ++t_;
    ++stats_.frames;
    return hal::ReadStatus::ok;
  }
  const hal::SourceStats& stats() const override { return stats_; }
  const char* last_error() const override { return ""; }

  static constexpr std::uint64_t kSteps = 12000;

 private:
  static constexpr std::size_t kHistory = 128;
  double uniform() {  // xorshift64*, deterministic
    state_ ^= state_ >> 12U;
    state_ ^= state_ << 25U;
    state_ ^= state_ >> 27U;
    return static_cast<double>((state_ * 2685821657736338717ULL) >> 11U) * 0x1p-53;
  }
  double next_level() {  // band-limited noise: two one-pole low-pass stages
    smooth_[0] = 0.9 * smooth_[0] + 0.1 * (uniform() - 0.5);
    smooth_[1] = 0.9 * smooth_[1] + 0.1 * smooth_[0];
    return 12.0 * smooth_[1];
  }
  std::uint64_t t_ = 0;
  std::uint64_t state_ = 0x9E3779B97F4A7C15ULL;
  double direction_ = 0.0;
  double smooth_[2] = {0.0, 0.0};
  std::array<double, kHistory> level_{};
  hal::SourceStats stats_{};
};

// Keeps the last published positions.
class LastSchema final : public hal::SchemaSink {
 public:
  hal::PublishStatus publish(const hal::SchemaSnapshot& s) override {
    for (std::size_t i = 0; i < s.positions.size() && i < positions.size(); ++i) positions[i] = s.positions[i];
    ++publications;
    clusters = s.cluster_count;
    return hal::PublishStatus::ok;
  }
  const char* last_error() const override { return ""; }
  std::array<float, 2 * kSensors> positions{};
  unsigned publications = 0;
  unsigned clusters = 0;
};

constexpr dsp::EstimatorConfig kConfig = [] {
  dsp::EstimatorConfig c;
  dsp::apply_method(c, dsp::Method::paper);
  c.sensor_count = kSensors;
  c.window = 60;
  c.max_lag = 40;
  c.learning_rate = 0.002f;  // a long running mean over many sweep directions
  return c;
}();

dsp::StaticBodySchemaEstimator<kConfig> estimator;  // its memory, sized at compile time

}  // namespace

int main() {
  if (const dsp::Status s = estimator.init(); s != dsp::Status::ok) {
    std::fprintf(stderr, "sweep_consumer: %s\n", dsp::to_string(s));
    return 2;
  }
  SweepSource source;
  LastSchema sink;
  firmware::Application app(source, sink, estimator, firmware::AppConfig{1000, 0});
  const firmware::StopReason why = app.run();
  if (why != firmware::StopReason::end_of_stream) {
    std::fprintf(stderr, "sweep_consumer: stopped: %s\n", firmware::to_string(why));
    return 2;
  }
  const double error = dsp::metrics::procrustes_error(kTruth, sink.positions, kSensors, 2);
  std::printf("sweep_consumer: %u publications, %u cluster(s), Procrustes error %.3f (%zu B of estimator state)\n",
              sink.publications, sink.clusters, error, decltype(estimator)::kArenaBytes);
  return error < 0.2 ? 0 : 1;
}
