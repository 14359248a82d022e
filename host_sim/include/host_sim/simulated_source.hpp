// SimulatedSource: the paper's experiments (sections 3.1 and 4.1) as a SampleSource.
//
// Each read() advances the world by one simulation step and returns what the robot's
// light sensors would: one frame of 12-bit ADC codes, t_us = step * step_us. After
// scenario.steps frames it returns end_of_stream, forever.
//
// Per step, for every sensor k (light model in light_model.hpp):
//   input_k = [segment sensor -> light clear] * max(0, n_k . l_k) + floor reflection
//   code_k  = clamp(round(ambient + gain * input_k + sigma * N(0, 1)), 0, 4095)
// The segment is tested against the obstacles and against every body, the sensor's own
// included (paper Fig. 2). Then the bodies move by one step (motion models in
// src/khepera_fleet.hpp and src/quadruped.hpp).
//
// Determinism: the same Scenario and seed give the same stream on every platform. The
// motion of each robot and the sensor noise draw from separate streams derived from the
// seed (random_stream.hpp), so changing the noise level does not change the path.
//
// Ground truth: truth_positions() are the sensors' positions in the body frame, in
// metres - what the estimator recovers up to rotation, reflection and scale. For the
// pair (II) they are in K1's frame with K2 at the rigid joint; partition_at() gives the
// true clusters over time.
//
// Cost per read(): O(sensors x (obstacles + bodies)) segment tests; about 1.5 us for
// II's 24 sensors at -O2 (150,000 steps in 0.22 s). Memory: everything is allocated
// by the constructor (about 1 KiB plus the Scenario); read() never allocates, never
// throws, and is not interrupt-safe (host only).
#pragma once

#include <array>
#include <cstdint>
#include <iosfwd>
#include <memory>
#include <span>
#include <vector>

#include "hal/sample_source.hpp"
#include "host_sim/geometry.hpp"
#include "host_sim/scenario.hpp"

namespace bodyschema::host_sim {

/// One sensor's true position in its body frame.
struct SensorTruth {
  std::uint16_t sensor = 0;
  std::uint8_t body = 0;  ///< 0, or 1 for K2 in experiment II
  Vec3 position_m = Vec3::Zero();
  Vec3 normal = Vec3::Zero();  ///< unit, body frame
};

/// Which sensors are on the same body at a step: labels[k] in [0, cluster_count).
struct Partition {
  std::span<const std::uint8_t> labels;
  std::uint16_t cluster_count = 1;
};

class SimulatedSource final : public hal::SampleSource {
 public:
  /// Builds the world at step 0. `seed` replaces scenario.seed (pass scenario.seed to
  /// keep it). Throws ScenarioError when validate(scenario) fails.
  SimulatedSource(const Scenario& scenario, std::uint64_t seed);
  ~SimulatedSource();
  SimulatedSource(SimulatedSource&&) = delete;
  SimulatedSource& operator=(SimulatedSource&&) = delete;

  // hal::SampleSource
  [[nodiscard]] std::uint16_t sensor_count() const override;
  [[nodiscard]] std::uint32_t sample_period_us() const override;
  [[nodiscard]] std::uint8_t adc_bits() const override;
  hal::ReadStatus read(hal::SampleFrame& out) override;
  [[nodiscard]] const hal::SourceStats& stats() const override;
  [[nodiscard]] const char* last_error() const override;

  [[nodiscard]] const Scenario& scenario() const;
  [[nodiscard]] std::uint64_t seed() const;
  /// Index of the next frame read() will produce (= frames produced so far).
  [[nodiscard]] std::uint64_t next_step() const;

  /// Sensor positions in the body frame; dims() tells whether z is meaningful.
  [[nodiscard]] std::span<const SensorTruth> truth_positions() const;
  /// 2 for the planar robots (z is the sensor ring height), 3 for the quadruped's head.
  [[nodiscard]] std::uint8_t dims() const;
  /// The true clusters at `step`: one cluster unless the pair is uncoupled (free).
  [[nodiscard]] Partition partition_at(std::uint64_t step) const;

  // What the last frame was made from (valid after the first read(); diagnostics/tests).
  /// Light input before gain and noise, per sensor (dimensionless, >= 0).
  [[nodiscard]] std::span<const double> last_inputs() const;
  /// Bit k set: in the last frame sensor k faced the light (or its floor reflection)
  /// but an obstacle or a body blocked the path.
  [[nodiscard]] std::uint64_t last_shadowed() const;
  /// Sensor positions and unit normals in the world, as used for the last frame.
  [[nodiscard]] std::span<const Vec3> last_world_positions() const;
  [[nodiscard]] std::span<const Vec3> last_world_normals() const;
  /// Pose of body b (0, or 1 for K2) as used for the last frame; the torso for the
  /// quadruped.
  [[nodiscard]] Pose2 last_body_pose(std::size_t body) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// Writes "sensor,body,x_m,y_m[,z_m]" with one row per sensor (z_m when dims == 3).
void write_truth_csv(std::ostream& out, std::span<const SensorTruth> truth, std::uint8_t dims);

/// Writes "start_step,sensor,label" rows: the true partition from each phase start on.
void write_partition_csv(std::ostream& out, const SimulatedSource& source);

}  // namespace bodyschema::host_sim
