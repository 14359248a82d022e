// Scenario: every parameter of one simulated experiment, as read from a TOML file in
// host_sim/scenarios/ (copy one and edit it). The paper's experiments:
//
//   ia_rotate.toml     I-a (a)  Khepera-like robot rotating in place, off-centre
//   ia_random.toml     I-a (b)  random wheel speeds inside the 1 m arena
//   ia_avoid.toml      I-a (c)  reflex obstacle avoidance among shadow-casting boxes
//   ib_walk.toml       I-b (d)  Aibo-like quadruped walking, sensors on its head
//   ii_two_robots.toml II       two robots on a virtual spring: joined, free, rejoined
//
// Each file also carries the method's parameters (w, T, lambda, K, epsilon, dims) so a
// program can configure the estimator from the same file. Units are in the key names;
// angles are degrees in the files and radians here.
//
// Loading throws ScenarioError naming the file, the line, the key and what is wrong;
// unknown keys are errors too (a misspelt key would otherwise be silently ignored).
// Construction of the struct in code is fine: every field has a default (the I-a
// rotation experiment), and validate() checks a hand-made one.
#pragma once

#include <cstdint>
#include <filesystem>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

#include "host_sim/geometry.hpp"

namespace bodyschema::host_sim {

/// Unit vectors of a named layout of symmetric points on a sphere, each with a vertex
/// on top and one straight down (under the jaw): "icosahedron" (12: rings of five at
/// +-26.57 deg), "cube" (8: a cube on a vertex, rings of three at +-19.47 deg) or
/// "octahedron" (6: a ring of four at 0 deg). Empty for an unknown name.
[[nodiscard]] std::vector<Vec3> sphere_layout(std::string_view name);

/// The paper's literal method, or ours: the time-smoothed similarity and confident
/// TDOAs (issue 7).
enum class MethodVariant : std::uint8_t { robust, paper };

/// [method] tdoa: the TDOA rule, when it is not the variant's own (issue 7 comparisons).
enum class TdoaVariant : std::uint8_t { by_variant, paper, confident };

/// The method's parameters (paper Tables 1 and 2), passed through to the estimator.
struct MethodParameters {
  MethodVariant variant = MethodVariant::robust;  ///< [method] variant = "robust" | "paper"
  TdoaVariant tdoa = TdoaVariant::by_variant;     ///< [method] tdoa = "paper" | "confident"
  double similarity_rate = 0.003;  ///< lambda_s of the smoothed curve (robust only)
  std::uint16_t window = 60;      ///< w, samples per correlation window (eq. 2)
  std::uint16_t max_lag = 90;     ///< T, lags searched in [-T, T] (eq. 3)
  std::uint16_t every = 10;       ///< K, samples between TDOA evaluations
  double learning_rate = 0.001;   ///< lambda (eqs. 7 and 9)
  double epsilon = 0.1;           ///< clustering threshold (eq. 10)
  std::uint8_t dims = 2;          ///< MDS output dimension, 2 or 3
  /// [method] stress_iterations: stress-majorization steps after each classical map;
  /// -1: the variant's own (robust dsp::kStressSteps, paper 0).
  int stress_iterations = -1;
  /// [method] similarity_distances: 1 blends F-hat with the correlation distance of the
  /// similarity before MDS (dsp/similarity_distance.hpp), 0 not; -1: the variant's own
  /// (robust 1, paper 0).
  int similarity_distances = -1;
  /// [method] two_link_merges: 1: clusters merge only when two links join them (a bridge
  /// is not enough; dsp/clustering.hpp), 0 not; -1: the variant's own (robust 1, paper 0).
  int two_link_merges = -1;
  /// [method] zero_lag_distances: 1 blends the distances with the zero-lag correlation
  /// distance where that makes them more like a map (dsp/zero_lag_distance.hpp; needs
  /// the robust similarity), 0 not; -1: the variant's own (robust 1, paper 0).
  int zero_lag_distances = -1;
  /// [method] split_margin: the clustering's split hysteresis in null standard
  /// deviations (dsp/clustering.hpp), in [0, 4]; negative: the variant's own (robust
  /// dsp::kSplitMargin, paper 0).
  double split_margin = -1.0;
  /// [method] similarity_lag_step: lags between the points of the smoothed correlation
  /// curves (dsp::EstimatorConfig::similarity_lag_step), in [1, max_lag]; 1 keeps every
  /// lag.
  std::uint16_t similarity_lag_step = 1;
};

struct LightParameters {
  Vec3 position_m{0.0, 0.0, 0.5};  ///< the point light
  double gain_codes = 3800.0;      ///< codes above ambient for an input of 1.0
  double ambient_codes = 100.0;    ///< dark level: what a shadowed sensor reads
  double noise_sigma_codes = 20.0; ///< Gaussian noise added to every sample
  double floor_reflectance = 0.0;  ///< glossy-floor reflection of the light; 0 = the paper's model
};

/// An upright box on the floor; it blocks robots and casts shadows.
struct BoxObstacle {
  Vec2 centre_m = Vec2::Zero();
  Vec2 size_m{0.1, 0.1};
  double height_m = 0.1;
  double yaw_rad = 0.0;
};

enum class RobotType : std::uint8_t {
  khepera,       ///< one round differential-drive robot (I-a)
  khepera_pair,  ///< robots K1 and K2 on a virtual spring (II)
  quadruped,     ///< an Aibo-like walker with sensors on its head (I-b)
};

/// A Khepera-like robot: a cylinder with light sensors evenly spaced on its rim.
struct KheperaParameters {
  double radius_m = 0.0275;         ///< 55 mm diameter
  double height_m = 0.03;           ///< body height (casts shadows on other bodies)
  double wheel_base_m = 0.053;      ///< distance between the wheels
  std::uint16_t sensor_count = 12;
  double sensor_height_m = 0.03;    ///< height of the sensor ring; = height_m: the top rim
  double sensor_tilt_rad = deg_to_rad(30.0);  ///< normals tilted up from horizontal
  double first_sensor_rad = 0.0;    ///< azimuth of sensor 0; the others follow CCW
};

/// An Aibo-like quadruped. Its torso is an upright box that shadows the head; the head
/// is a ball turning about a neck pivot; the sensors sit on the ball.
struct QuadrupedParameters {
  Vec3 torso_size_m{0.24, 0.14, 0.10};  ///< length (along heading), width, height
  double torso_centre_height_m = 0.17;
  Vec3 neck_pivot_m{0.11, 0.0, 0.05};   ///< in the torso frame (x forward, z up)
  Vec3 head_offset_m{0.06, 0.0, 0.0};   ///< head centre from the pivot, head level
  double head_radius_m = 0.05;
  std::string sensor_layout = "cube";
  std::vector<Vec3> sensor_directions = sphere_layout("cube");  ///< unit, head frame
};

enum class MotionMode : std::uint8_t { rotate, random, avoid, walk };

struct RotateMotion {
  double angular_speed_rad_s = 0.5;  ///< + is counter-clockwise seen from above
};

/// Wheel speeds drawn uniformly in [min, max] and held for a uniform [hold_min, hold_max].
struct RandomMotion {
  double wheel_speed_min_mps = -0.01;
  double wheel_speed_max_mps = 0.04;
  double hold_min_s = 1.0;
  double hold_max_s = 4.0;
};

/// Braitenberg-like reflexes on eight proximity rays, plus a slowly changing wander turn.
struct AvoidMotion {
  double cruise_speed_mps = 0.04;
  double proximity_range_m = 0.06;   ///< beyond the body surface
  double reflex_turn_rad_s = 2.0;    ///< turn rate at full proximity
  double wander_turn_rad_s = 0.4;    ///< bound of the random wander turn rate
  double hold_min_s = 1.0;           ///< wander turn held for [hold_min, hold_max]
  double hold_max_s = 4.0;
};

/// Quadruped walk: a heading that turns at random and away from walls, the head
/// looking around in side-to-side sweeps, plus gait-locked bobbing (src/quadruped.hpp).
struct WalkMotion {
  double walk_speed_mps = 0.10;
  double turn_rate_min_rad_s = 0.0;    ///< |turn rate| drawn in [min, max], either sign
  double turn_rate_max_rad_s = 0.45;
  double turn_hold_min_s = 2.0;
  double turn_hold_max_s = 8.0;
  double wall_margin_m = 0.30;         ///< turn away when the look-ahead point is this close
  double gait_hz = 1.5;                ///< stride frequency
  double bob_amplitude_m = 0.008;      ///< vertical, at twice the stride frequency
  double gait_yaw_amplitude_rad = deg_to_rad(2.0);    ///< at the stride frequency
  double gait_pitch_amplitude_rad = deg_to_rad(2.0);  ///< body pitch, at twice the stride frequency
  double gait_roll_amplitude_rad = 0.0;               ///< body roll, at the stride frequency
  double head_yaw_range_rad = deg_to_rad(80.0);       ///< targets in [-range, range]
  double head_pitch_min_rad = deg_to_rad(-30.0);      ///< + is nose down
  double head_pitch_max_rad = deg_to_rad(30.0);
  double head_slew_rad_s = 0.8;
  double head_hold_min_s = 2.0;
  double head_hold_max_s = 5.0;
};

struct MotionParameters {
  MotionMode mode = MotionMode::rotate;
  Vec2 start_m{0.2, 0.0};       ///< robot (or K1, or torso) centre at step 0
  double start_heading_rad = 0.0;
  RotateMotion rotate;
  RandomMotion random;
  AvoidMotion avoid;
  WalkMotion walk;
};

enum class Coupling : std::uint8_t {
  rigid,   ///< K2 held at a fixed offset behind K1: one body (allowed as the first phase only)
  free,    ///< spring released: K2 moves on its own, with its own controller
  spring,  ///< K2 pulled toward its rest point behind K1 by the virtual spring
};

struct CouplingPhase {
  std::uint64_t start_step = 0;
  Coupling coupling = Coupling::rigid;
};

/// Experiment II: K1 runs MotionParameters' controller; K2 is K1's copy (same sensor
/// layout), sensors 12..23 when each robot has 12.
struct PairParameters {
  double joint_distance_m = 0.055;  ///< centre-to-centre distance when rigid (touching)
  double spring_rest_m = 0.07;      ///< rest length of the spring, centre to centre
  double spring_gain_per_s = 1.0;   ///< K2's speed per metre of stretch
  double follower_max_speed_mps = 0.08;
  double follower_max_turn_rad_s = 2.0;
  std::vector<CouplingPhase> phases{{0, Coupling::rigid}};
};

/// Sensor faults to inject (beyond the paper; the robustness tests). [faults] table.
struct FaultParameters {
  std::vector<std::uint16_t> dead;    ///< read ambient_codes, no noise: a dead photodiode
  std::vector<std::uint16_t> stuck;   ///< read stuck_code whatever the light
  double stuck_code = 3000.0;
  std::vector<std::uint16_t> noisy;   ///< extra Gaussian noise of noisy_sigma_codes
  double noisy_sigma_codes = 800.0;
  double sample_loss = 0.0;           ///< probability that a sensor's sample is missing
  /// Timestamp jitter: each frame's t_us is off the step grid by a uniform draw in
  /// [-timestamp_jitter_us, +timestamp_jitter_us] (rounded to a microsecond, never below
  /// 0), from a random stream of its own: codes and missing samples are those of the
  /// scenario without it. Beyond half a step, a reader of the recording sees gaps and
  /// duplicates (hal/semihost/csv_stream_source.hpp).
  std::uint32_t timestamp_jitter_us = 0;
  [[nodiscard]] bool any() const {
    return !dead.empty() || !stuck.empty() || !noisy.empty() || sample_loss > 0.0;
  }
};

struct Scenario {
  std::string name = "custom";
  std::string description;
  std::string source = "<in code>";  ///< file it was loaded from, for messages

  std::uint64_t seed = 1;
  std::uint64_t steps = 10000;
  std::uint32_t step_us = 64000;

  MethodParameters method;
  double arena_size_m = 1.0;  ///< side of the square arena centred on the origin
  LightParameters light;
  RobotType robot = RobotType::khepera;
  KheperaParameters khepera;
  QuadrupedParameters quadruped;
  PairParameters pair;
  MotionParameters motion;
  std::vector<BoxObstacle> obstacles;
  FaultParameters faults;

  /// Sensors in a frame: Khepera sensors, twice that for a pair, or the head's.
  [[nodiscard]] std::uint16_t sensor_count() const;
  /// Bodies carrying sensors: 2 for a pair, else 1.
  [[nodiscard]] std::uint8_t body_count() const {
    return robot == RobotType::khepera_pair ? 2 : 1;
  }
};

/// A configuration error: where and what. what() is "file:line:column: key: problem".
class ScenarioError : public std::runtime_error {
 public:
  ScenarioError(std::string file, std::uint32_t line, std::uint32_t column, std::string key,
                std::string problem);
  [[nodiscard]] const std::string& file() const { return file_; }
  [[nodiscard]] std::uint32_t line() const { return line_; }  ///< 0 when unknown
  [[nodiscard]] const std::string& key() const { return key_; }
  [[nodiscard]] const std::string& problem() const { return problem_; }

 private:
  std::string file_;
  std::uint32_t line_;
  std::string key_;
  std::string problem_;
};

/// Where scenarios are looked up by name: $BODYSCHEMA_SCENARIO_DIR when set; else, for an
/// installed program on Linux, the scenarios installed with it (<prefix>/share/
/// bodyschema/scenarios, found from /proc/self/exe); else the directory compiled in (the
/// BODYSCHEMA_SCENARIO_DIR CMake cache variable, the source tree's).
[[nodiscard]] std::filesystem::path scenario_dir();

/// Names of the scenario files in scenario_dir(), sorted.
[[nodiscard]] std::vector<std::string> list_scenarios();

/// Loads a scenario from a file path, or by name ("ia_rotate" finds
/// scenario_dir()/ia_rotate.toml). Throws ScenarioError.
[[nodiscard]] Scenario load_scenario(std::string_view path_or_name);

/// Parses TOML text; `source` names it in messages. Throws ScenarioError.
[[nodiscard]] Scenario parse_scenario(std::string_view toml_text, std::string_view source);

/// Checks the cross-field rules (ranges, sensor count <= 64, phases in order, start
/// pose clear of walls and obstacles). Throws ScenarioError with key and reason.
void validate(const Scenario& scenario);


[[nodiscard]] const char* to_string(RobotType type);
[[nodiscard]] const char* to_string(MotionMode mode);
[[nodiscard]] const char* to_string(Coupling coupling);

}  // namespace bodyschema::host_sim
