#include "host_sim/simulated_source.hpp"

#include <cmath>
#include <optional>
#include <ostream>
#include <string>

#include "host_sim/light_model.hpp"
#include "host_sim/random_stream.hpp"
#include "khepera_fleet.hpp"
#include "quadruped.hpp"
#include "world.hpp"

namespace bodyschema::host_sim {

namespace {

// Shadow rays start this far out along the sensor normal, so that the sensor's own
// mounting surface does not count as blocking it.
constexpr double kRayStartOffset_m = 1e-4;

// Random-stream ids under the seed (see derive_seed): 0 noise, 1 and 2 the Khepera
// controllers (in KheperaFleet), 3 the quadruped.
constexpr std::uint64_t kNoiseStream = 0;
constexpr std::uint64_t kQuadrupedStream = 3;
constexpr std::uint64_t kFaultStream = 4;  // its own, so a scenario without faults is unchanged
// Timestamp jitter: its own too, so the codes and missing samples of a scenario with
// jitter are those of the same scenario without it.
constexpr std::uint64_t kTimestampStream = 5;

}  // namespace

struct SimulatedSource::Impl {
  Impl(const Scenario& s, std::uint64_t seed_value)
      : scenario(s), seed(seed_value), world(World::from(s)), noise(derive_seed(seed_value, kNoiseStream)),
        faults(derive_seed(seed_value, kFaultStream)), timestamps(derive_seed(seed_value, kTimestampStream)) {}

  Scenario scenario;
  std::uint64_t seed;
  World world;
  RandomStream noise;
  RandomStream faults;
  RandomStream timestamps;
  std::optional<KheperaFleet> fleet;
  std::optional<Quadruped> walker;

  std::vector<SensorTruth> truth;            // n
  std::vector<Vec3> world_positions;         // n
  std::vector<Vec3> world_normals;           // n
  std::vector<double> inputs;                // n
  std::vector<UprightCylinder> cylinders;    // one per Khepera
  UprightBox torso;                          // the quadruped's, this step
  Ball head;
  std::vector<std::uint8_t> labels_joined;   // n, all 0
  std::vector<std::uint8_t> labels_split;    // n, the body index
  std::uint64_t shadowed = 0;
  std::array<Pose2, 2> frame_poses{};        // body poses of the last frame
  std::uint64_t step = 0;
  hal::SourceStats stats;

  void place_sensors();
  /// Is the segment blocked by an obstacle or a body?
  [[nodiscard]] bool blocked(const Vec3& from_m, const Vec3& to_m) const;
};

void SimulatedSource::Impl::place_sensors() {
  if (walker) {
    walker->sensors(world_positions, world_normals);
    torso = walker->torso();
    head = walker->head();
    return;
  }
  const std::size_t per_robot = scenario.khepera.sensor_count;
  for (std::size_t robot = 0; robot < fleet->robot_count(); ++robot) {
    const Pose2& pose = fleet->robot_pose(robot);
    const double c = std::cos(pose.heading_rad);
    const double s = std::sin(pose.heading_rad);
    cylinders[robot].centre_m = pose.position();
    for (std::size_t i = 0; i < per_robot; ++i) {
      // Truth is in the robot's own frame (for K2: minus its joint offset).
      const std::size_t k = robot * per_robot + i;
      const Vec3 local = truth[k].position_m - (robot == 1 ? Vec3{-scenario.pair.joint_distance_m, 0.0, 0.0}
                                                            : Vec3::Zero());
      const Vec3& n = truth[k].normal;
      world_positions[k] = {pose.x_m + c * local.x() - s * local.y(),
                            pose.y_m + s * local.x() + c * local.y(), local.z()};
      world_normals[k] = {c * n.x() - s * n.y(), s * n.x() + c * n.y(), n.z()};
    }
  }
}

bool SimulatedSource::Impl::blocked(const Vec3& from_m, const Vec3& to_m) const {
  for (const UprightBox& box : world.boxes) {
    if (segment_hits(box, from_m, to_m)) return true;
  }
  for (const UprightCylinder& cylinder : cylinders) {
    if (segment_hits(cylinder, from_m, to_m)) return true;
  }
  if (walker) {
    if (segment_hits(torso, from_m, to_m)) return true;
    if (segment_hits(head, from_m, to_m)) return true;
  }
  return false;
}

SimulatedSource::SimulatedSource(const Scenario& scenario, std::uint64_t seed)
    : impl_(std::make_unique<Impl>(scenario, seed)) {
  validate(scenario);
  Impl& m = *impl_;
  const std::size_t n = scenario.sensor_count();
  m.truth.resize(n);
  m.world_positions.assign(n, Vec3::Zero());
  m.world_normals.assign(n, Vec3::Zero());
  m.inputs.assign(n, 0.0);
  m.labels_joined.assign(n, 0);
  m.labels_split.assign(n, 0);

  if (scenario.robot == RobotType::quadruped) {
    m.walker.emplace(scenario, m.world, derive_seed(seed, kQuadrupedStream));
    const QuadrupedParameters& q = scenario.quadruped;
    for (std::size_t k = 0; k < n; ++k) {
      m.truth[k] = {static_cast<std::uint16_t>(k), 0, q.head_radius_m * q.sensor_directions[k],
                    q.sensor_directions[k]};
    }
  } else {
    m.fleet.emplace(scenario, m.world, seed);
    const KheperaParameters& kp = scenario.khepera;
    const double tilt_c = std::cos(kp.sensor_tilt_rad);
    const double tilt_s = std::sin(kp.sensor_tilt_rad);
    for (std::size_t robot = 0; robot < m.fleet->robot_count(); ++robot) {
      m.cylinders.push_back({Vec2::Zero(), kp.radius_m, 0.0, kp.height_m});
      const double x_offset = robot == 1 ? -scenario.pair.joint_distance_m : 0.0;
      for (std::size_t i = 0; i < kp.sensor_count; ++i) {
        const std::size_t k = robot * kp.sensor_count + i;
        const double a = kp.first_sensor_rad + 2.0 * kPi * static_cast<double>(i) /
                                                   static_cast<double>(kp.sensor_count);
        m.truth[k].sensor = static_cast<std::uint16_t>(k);
        m.truth[k].body = static_cast<std::uint8_t>(robot);
        m.truth[k].position_m = {x_offset + kp.radius_m * std::cos(a), kp.radius_m * std::sin(a),
                                 kp.sensor_height_m};
        m.truth[k].normal = {tilt_c * std::cos(a), tilt_c * std::sin(a), tilt_s};
        m.labels_split[k] = static_cast<std::uint8_t>(robot);
      }
    }
  }
  m.place_sensors();
}

SimulatedSource::~SimulatedSource() = default;

std::uint16_t SimulatedSource::sensor_count() const { return impl_->scenario.sensor_count(); }
std::uint32_t SimulatedSource::sample_period_us() const { return impl_->scenario.step_us; }
std::uint8_t SimulatedSource::adc_bits() const { return kAdcBits; }
const hal::SourceStats& SimulatedSource::stats() const { return impl_->stats; }
const char* SimulatedSource::last_error() const { return ""; }
const Scenario& SimulatedSource::scenario() const { return impl_->scenario; }
std::uint64_t SimulatedSource::seed() const { return impl_->seed; }
std::uint64_t SimulatedSource::next_step() const { return impl_->step; }
std::span<const SensorTruth> SimulatedSource::truth_positions() const { return impl_->truth; }
std::uint8_t SimulatedSource::dims() const {
  return impl_->scenario.robot == RobotType::quadruped ? 3 : 2;
}
std::span<const double> SimulatedSource::last_inputs() const { return impl_->inputs; }
std::uint64_t SimulatedSource::last_shadowed() const { return impl_->shadowed; }
std::span<const Vec3> SimulatedSource::last_world_positions() const { return impl_->world_positions; }
std::span<const Vec3> SimulatedSource::last_world_normals() const { return impl_->world_normals; }

Pose2 SimulatedSource::last_body_pose(std::size_t body) const {
  return impl_->frame_poses[body < impl_->frame_poses.size() ? body : 0];
}

Partition SimulatedSource::partition_at(std::uint64_t step) const {
  const Scenario& s = impl_->scenario;
  if (s.robot == RobotType::khepera_pair) {
    Coupling coupling = s.pair.phases.front().coupling;
    for (const CouplingPhase& phase : s.pair.phases) {
      if (phase.start_step <= step) coupling = phase.coupling;
    }
    if (coupling == Coupling::free) return {impl_->labels_split, 2};
  }
  return {impl_->labels_joined, 1};
}

hal::ReadStatus SimulatedSource::read(hal::SampleFrame& out) {
  Impl& m = *impl_;
  if (m.step >= m.scenario.steps) return hal::ReadStatus::end_of_stream;

  // The bodies are where the last advance left them (step 0: the start pose).
  m.place_sensors();
  const LightParameters& light = m.scenario.light;
  const std::size_t n = m.truth.size();
  m.shadowed = 0;
  for (std::size_t k = 0; k < n; ++k) {
    const Vec3& p = m.world_positions[k];
    const Vec3& normal = m.world_normals[k];
    const Vec3 ray_start = p + kRayStartOffset_m * normal;
    double direct = direct_input(p, normal, light.position_m);
    if (direct > 0.0 && m.blocked(ray_start, light.position_m)) {
      direct = 0.0;
      m.shadowed |= std::uint64_t{1} << k;
    }
    double reflected = reflected_input(p, normal, light.position_m, light.floor_reflectance);
    if (reflected > 0.0) {
      const Vec3 bounce = floor_reflection_point(ray_start, light.position_m);
      if (m.blocked(ray_start, bounce) || m.blocked(bounce, light.position_m)) {
        reflected = 0.0;
        m.shadowed |= std::uint64_t{1} << k;
      }
    }
    m.inputs[k] = direct + reflected;
    // One draw per sensor per step whatever sigma is, so the stream stays aligned.
    const double noise = light.noise_sigma_codes * m.noise.normal();
    out.codes[k] = to_code(light.ambient_codes + light.gain_codes * m.inputs[k] + noise);
  }
  for (std::size_t b = 0; b < m.frame_poses.size(); ++b) {
    m.frame_poses[b] = m.walker ? m.walker->pose() : m.fleet->robot_pose(b < m.fleet->robot_count() ? b : 0);
  }
  out.t_us = m.step * m.scenario.step_us;
  out.missing = 0;
  const FaultParameters& f = m.scenario.faults;
  if (f.timestamp_jitter_us > 0) {
    const double jitter = static_cast<double>(f.timestamp_jitter_us);
    const auto off = static_cast<std::int64_t>(std::llround(m.timestamps.uniform(-jitter, jitter)));
    const auto t = static_cast<std::int64_t>(out.t_us) + off;
    out.t_us = t > 0 ? static_cast<std::uint64_t>(t) : 0U;
  }
  if (f.any()) {
    for (std::uint16_t k : f.noisy) {
      out.codes[k] = to_code(static_cast<double>(out.codes[k]) + f.noisy_sigma_codes * m.faults.normal());
    }
    for (std::uint16_t k : f.dead) out.codes[k] = to_code(light.ambient_codes);
    for (std::uint16_t k : f.stuck) out.codes[k] = to_code(f.stuck_code);
    if (f.sample_loss > 0.0) {
      for (std::size_t k = 0; k < n; ++k) {
        if (m.faults.uniform() < f.sample_loss) {
          out.missing |= std::uint64_t{1} << k;
          ++m.stats.samples_missing;
        }
      }
    }
  }
  out.sensor_count = static_cast<std::uint16_t>(n);

  if (m.walker) {
    m.walker->advance();
  } else {
    m.fleet->advance(m.step);
  }
  ++m.step;
  ++m.stats.frames;
  return hal::ReadStatus::ok;
}

void write_truth_csv(std::ostream& out, std::span<const SensorTruth> truth, std::uint8_t dims) {
  out << (dims == 3 ? "sensor,body,x_m,y_m,z_m\n" : "sensor,body,x_m,y_m\n");
  const auto old_precision = out.precision(9);
  for (const SensorTruth& t : truth) {
    out << t.sensor << ',' << static_cast<unsigned>(t.body) << ',' << t.position_m.x() << ','
        << t.position_m.y();
    if (dims == 3) out << ',' << t.position_m.z();
    out << '\n';
  }
  out.precision(old_precision);
}

void write_partition_csv(std::ostream& out, const SimulatedSource& source) {
  out << "start_step,sensor,label\n";
  const Scenario& s = source.scenario();
  std::vector<std::uint64_t> starts{0};
  if (s.robot == RobotType::khepera_pair) {
    starts.clear();
    for (const CouplingPhase& phase : s.pair.phases) starts.push_back(phase.start_step);
  }
  for (std::uint64_t start : starts) {
    const Partition partition = source.partition_at(start);
    for (std::size_t k = 0; k < partition.labels.size(); ++k) {
      out << start << ',' << k << ',' << static_cast<unsigned>(partition.labels[k]) << '\n';
    }
  }
}

}  // namespace bodyschema::host_sim
