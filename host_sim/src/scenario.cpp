#include "host_sim/scenario.hpp"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <limits>
#include <optional>
#include <sstream>
#include <toml++/toml.h>
#include <utility>

#ifndef BODYSCHEMA_INSTALLED_SCENARIOS
#define BODYSCHEMA_INSTALLED_SCENARIOS "../share/bodyschema/scenarios"
#endif
#ifndef BODYSCHEMA_SCENARIO_DIR
#define BODYSCHEMA_SCENARIO_DIR "scenarios"
#endif

namespace bodyschema::host_sim {

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

// An allowed interval for a number, with the wording used in messages.
struct Range {
  double lo = -kInf;
  double hi = kInf;
  bool lo_open = false;
  bool hi_open = false;

  [[nodiscard]] bool contains(double v) const {
    if (!std::isfinite(v)) return false;
    const bool above = lo_open ? v > lo : v >= lo;
    const bool below = hi_open ? v < hi : v <= hi;
    return above && below;
  }
  [[nodiscard]] std::string text() const {
    std::ostringstream out;
    out.precision(10);
    if (lo == -kInf && hi == kInf) return "a finite number";
    if (hi == kInf) {
      out << (lo_open ? "> " : ">= ") << lo;
    } else if (lo == -kInf) {
      out << (hi_open ? "< " : "<= ") << hi;
    } else {
      out << "in " << (lo_open ? "(" : "[") << lo << ", " << hi << (hi_open ? ")" : "]");
    }
    return out.str();
  }
};

constexpr Range kAnyNumber{};
constexpr Range kPositive{0.0, kInf, true, false};
constexpr Range kNonNegative{0.0, kInf, false, false};
constexpr Range kUnit{0.0, 1.0, false, false};
constexpr Range kTilt{-90.0, 90.0, false, false};

std::string describe(const toml::node& node) {
  switch (node.type()) {
    case toml::node_type::string: return "the string \"" + std::string(*node.value<std::string_view>()) + "\"";
    case toml::node_type::integer: return "the integer " + std::to_string(*node.value<std::int64_t>());
    case toml::node_type::floating_point: {
      std::ostringstream out;
      out << "the number " << *node.value<double>();
      return out.str();
    }
    case toml::node_type::boolean: return *node.value<bool>() ? "true" : "false";
    case toml::node_type::table: return "a table";
    case toml::node_type::array: return "an array";
    default: return "a date/time";
  }
}

const toml::table& empty_table() {
  static const toml::table table;
  return table;
}

// Reads one TOML table, remembering which keys were used, so that finish() can reject
// the rest. Every failure names the file, the line, the full key and the expectation.
class TableReader {
 public:
  TableReader(const toml::table& table, std::string prefix, std::string file)
      : table_(&table), prefix_(std::move(prefix)), file_(std::move(file)) {}

  [[nodiscard]] bool has(std::string_view key) const { return table_->contains(key); }
  [[nodiscard]] std::string full_key(std::string_view key) const {
    return prefix_.empty() ? std::string(key) : prefix_ + "." + std::string(key);
  }

  [[noreturn]] void fail(std::string_view key, const std::string& problem,
                         const toml::node* at = nullptr) const {
    const toml::source_region& where = at != nullptr ? at->source() : table_->source();
    throw ScenarioError(file_, where.begin.line, where.begin.column,
                        key.empty() ? prefix_ : full_key(key), problem);
  }

  double number(std::string_view key, Range range, std::optional<double> fallback = {}) {
    const toml::node* node = take(key);
    if (node == nullptr) {
      if (fallback) return *fallback;
      fail(key, "missing; expected a number " + range.text());
    }
    return checked_number(*node, key, range);
  }

  std::int64_t integer(std::string_view key, std::int64_t lo, std::int64_t hi,
                       std::optional<std::int64_t> fallback = {}) {
    const std::string expectation =
        "an integer in [" + std::to_string(lo) + ", " + std::to_string(hi) + "]";
    const toml::node* node = take(key);
    if (node == nullptr) {
      if (fallback) return *fallback;
      fail(key, "missing; expected " + expectation);
    }
    if (!node->is_integer()) fail(key, "expected " + expectation + ", got " + describe(*node), node);
    const std::int64_t v = *node->value<std::int64_t>();
    if (v < lo || v > hi) fail(key, "expected " + expectation + ", got " + std::to_string(v), node);
    return v;
  }

  /// An array of sensor indices (integers in [0, 63]); empty when absent.
  std::vector<std::uint16_t> sensor_list(std::string_view key) {
    const toml::node* node = take(key);
    std::vector<std::uint16_t> out;
    if (node == nullptr) return out;
    const toml::array* a = node->as_array();
    if (a == nullptr) fail(key, "expected an array of sensor indices, got " + describe(*node), node);
    for (const toml::node& e : *a) {
      if (!e.is_integer() || *e.value<std::int64_t>() < 0 || *e.value<std::int64_t>() > 63) {
        fail(key, "expected sensor indices in [0, 63], got " + describe(e), &e);
      }
      out.push_back(static_cast<std::uint16_t>(*e.value<std::int64_t>()));
    }
    return out;
  }

  std::string text(std::string_view key, std::optional<std::string> fallback = {}) {
    const toml::node* node = take(key);
    if (node == nullptr) {
      if (fallback) return *fallback;
      fail(key, "missing; expected a string");
    }
    if (!node->is_string()) fail(key, "expected a string, got " + describe(*node), node);
    return std::string(*node->value<std::string_view>());
  }

  template <typename Enum>
  Enum choice(std::string_view key, std::initializer_list<std::pair<std::string_view, Enum>> options,
              std::optional<Enum> fallback = {}) {
    std::string names;
    for (const auto& option : options) {
      names += names.empty() ? "" : ", ";
      names += "\"" + std::string(option.first) + "\"";
    }
    const toml::node* node = take(key);
    if (node == nullptr) {
      if (fallback) return *fallback;
      fail(key, "missing; expected one of " + names);
    }
    if (node->is_string()) {
      const std::string_view value = *node->value<std::string_view>();
      for (const auto& option : options) {
        if (option.first == value) return option.second;
      }
    }
    fail(key, "expected one of " + names + ", got " + describe(*node), node);
  }

  template <int N>
  Eigen::Matrix<double, N, 1> vector(std::string_view key, Range range,
                                     std::optional<Eigen::Matrix<double, N, 1>> fallback = {}) {
    const std::string expectation = "an array of " + std::to_string(N) + " numbers";
    const toml::node* node = take(key);
    if (node == nullptr) {
      if (fallback) return *fallback;
      fail(key, "missing; expected " + expectation);
    }
    return checked_vector<N>(*node, key, range);
  }

  template <int N>
  Eigen::Matrix<double, N, 1> checked_vector(const toml::node& node, std::string_view key,
                                             Range range) const {
    const std::string expectation = "an array of " + std::to_string(N) + " numbers";
    const toml::array* array = node.as_array();
    if (array == nullptr || array->size() != static_cast<std::size_t>(N)) {
      fail(key, "expected " + expectation + ", got " +
                    (array != nullptr ? "an array of " + std::to_string(array->size()) + " elements"
                                      : describe(node)),
           &node);
    }
    Eigen::Matrix<double, N, 1> out;
    for (int i = 0; i < N; ++i) {
      out[i] = checked_number((*array)[static_cast<std::size_t>(i)],
                              std::string(key) + "[" + std::to_string(i) + "]", range);
    }
    return out;
  }

  /// A sub-table; an absent optional one reads as empty (every key takes its default).
  TableReader table(std::string_view key, bool required) {
    const toml::node* node = take(key);
    if (node == nullptr) {
      if (required) fail(key, "missing table [" + full_key(key) + "]");
      return TableReader(empty_table(), full_key(key), file_);
    }
    if (!node->is_table()) fail(key, "expected a table, got " + describe(*node), node);
    return TableReader(*node->as_table(), full_key(key), file_);
  }

  /// An array of tables ([[key]] or key = [{...}, ...]); null when absent.
  const toml::array* table_array(std::string_view key) {
    const toml::node* node = take(key);
    if (node == nullptr) return nullptr;
    const toml::array* array = node->as_array();
    if (array == nullptr || !array->is_array_of_tables()) {
      fail(key, "expected an array of tables ([[" + full_key(key) + "]]), got " + describe(*node),
           node);
    }
    return array;
  }

  const toml::node* take(std::string_view key) {
    const toml::node* node = table_->get(key);
    if (node != nullptr) used_.emplace_back(key);
    return node;
  }

  /// Rejects every key nobody asked for, naming the ones that are expected here.
  void finish(std::string_view known_keys) const {
    for (const auto& [key, node] : *table_) {
      if (std::find(used_.begin(), used_.end(), key.str()) == used_.end()) {
        fail(key.str(), "unknown key (expected here: " + std::string(known_keys) + ")", &node);
      }
    }
  }

  [[nodiscard]] const std::string& file() const { return file_; }

 private:
  double checked_number(const toml::node& node, std::string_view key, Range range) const {
    if (!node.is_number()) fail(key, "expected a number " + range.text() + ", got " + describe(node), &node);
    const double v = *node.value<double>();
    if (!range.contains(v)) {
      fail(key, "expected a number " + range.text() + ", got " + describe(node), &node);
    }
    return v;
  }

  const toml::table* table_;
  std::string prefix_;
  std::string file_;
  std::vector<std::string> used_;
};

std::string join_keys(std::initializer_list<std::string_view> keys) {
  std::string out;
  for (std::string_view key : keys) {
    out += out.empty() ? "" : ", ";
    out += key;
  }
  return out;
}

void read_run(TableReader run, Scenario& s) {
  s.name = run.text("name", s.name);
  s.description = run.text("description", std::string{});
  s.seed = static_cast<std::uint64_t>(
      run.integer("seed", 0, std::numeric_limits<std::int64_t>::max()));
  s.steps = static_cast<std::uint64_t>(
      run.integer("steps", 1, std::numeric_limits<std::int64_t>::max()));
  const double step_ms = run.number("step_ms", Range{0.0, 4.0e6, true, false});
  const double step_us = std::round(step_ms * 1000.0);
  if (std::abs(step_us - step_ms * 1000.0) > 1e-6 || step_us < 1.0) {
    run.fail("step_ms", "must be a whole number of microseconds (>= 0.001 ms)", run.take("step_ms"));
  }
  s.step_us = static_cast<std::uint32_t>(step_us);
  run.finish(join_keys({"name", "description", "seed", "steps", "step_ms"}));
}

void read_method(TableReader method, MethodParameters& m) {
  m.window = static_cast<std::uint16_t>(method.integer("window", 2, 4096));
  m.max_lag = static_cast<std::uint16_t>(method.integer("max_lag", 1, 1024));
  m.every = static_cast<std::uint16_t>(method.integer("every", 1, 65535, m.every));
  m.learning_rate = method.number("learning_rate", Range{0.0, 1.0, true, false});
  m.epsilon = method.number("epsilon", Range{-1.0, 1.0}, m.epsilon);
  m.dims = static_cast<std::uint8_t>(method.integer("dims", 2, 3));
  m.variant = method.choice<MethodVariant>(
      "variant", {{"robust", MethodVariant::robust}, {"paper", MethodVariant::paper}}, m.variant);
  m.similarity_rate =
      method.number("similarity_rate", Range{0.0, 1.0, true, false}, m.similarity_rate);
  m.tdoa = method.choice<TdoaVariant>(
      "tdoa", {{"paper", TdoaVariant::paper}, {"confident", TdoaVariant::confident}}, m.tdoa);
  m.stress_iterations = static_cast<int>(
      method.integer("stress_iterations", 0, 255, m.stress_iterations));
  m.similarity_distances = static_cast<int>(
      method.integer("similarity_distances", 0, 1, m.similarity_distances));
  m.two_link_merges = static_cast<int>(method.integer("two_link_merges", 0, 1, m.two_link_merges));
  m.zero_lag_distances =
      static_cast<int>(method.integer("zero_lag_distances", 0, 1, m.zero_lag_distances));
  m.split_margin = method.number("split_margin", Range{0.0, 4.0}, m.split_margin);
  m.similarity_lag_step = static_cast<std::uint16_t>(
      method.integer("similarity_lag_step", 1, m.max_lag, m.similarity_lag_step));
  method.finish(join_keys({"window", "max_lag", "every", "learning_rate", "epsilon", "dims",
                           "variant", "similarity_rate", "tdoa", "stress_iterations",
                           "similarity_distances", "two_link_merges", "zero_lag_distances",
                           "split_margin", "similarity_lag_step"}));
}

void read_light(TableReader light, LightParameters& l) {
  l.position_m = light.vector<3>("position_m", kAnyNumber);
  if (!(l.position_m.z() > 0.0)) {
    light.fail("position_m", "the light must be above the floor (z > 0)", light.take("position_m"));
  }
  l.gain_codes = light.number("gain_codes", kPositive, l.gain_codes);
  l.ambient_codes = light.number("ambient_codes", Range{0.0, 4095.0}, l.ambient_codes);
  l.noise_sigma_codes = light.number("noise_sigma_codes", kNonNegative, l.noise_sigma_codes);
  l.floor_reflectance = light.number("floor_reflectance", kUnit, l.floor_reflectance);
  light.finish(join_keys({"position_m", "gain_codes", "ambient_codes", "noise_sigma_codes",
                          "floor_reflectance"}));
}

void read_khepera(TableReader& robot, KheperaParameters& k) {
  k.radius_m = robot.number("radius_m", kPositive, k.radius_m);
  k.height_m = robot.number("height_m", kPositive, k.height_m);
  k.wheel_base_m = robot.number("wheel_base_m", kPositive, k.wheel_base_m);
  k.sensor_count = static_cast<std::uint16_t>(robot.integer("sensor_count", 1, 64, k.sensor_count));
  k.sensor_height_m = robot.number("sensor_height_m", Range{0.0, k.height_m}, k.height_m);
  k.sensor_tilt_rad = deg_to_rad(robot.number("sensor_tilt_deg", kTilt, rad_to_deg(k.sensor_tilt_rad)));
  k.first_sensor_rad = deg_to_rad(robot.number("first_sensor_deg", kAnyNumber, 0.0));
  robot.finish(join_keys({"type", "radius_m", "height_m", "wheel_base_m", "sensor_count",
                          "sensor_height_m", "sensor_tilt_deg", "first_sensor_deg"}));
}

void read_quadruped(TableReader& robot, QuadrupedParameters& q) {
  q.torso_size_m = robot.vector<3>("torso_size_m", kPositive, q.torso_size_m);
  q.torso_centre_height_m = robot.number("torso_centre_height_m", kPositive, q.torso_centre_height_m);
  q.neck_pivot_m = robot.vector<3>("neck_pivot_m", kAnyNumber, q.neck_pivot_m);
  q.head_offset_m = robot.vector<3>("head_offset_m", kAnyNumber, q.head_offset_m);
  q.head_radius_m = robot.number("head_radius_m", kPositive, q.head_radius_m);
  q.sensor_layout = robot.text("sensor_layout", q.sensor_layout);
  if (q.sensor_layout == "custom") {
    const toml::node* node = robot.take("sensor_directions");
    const toml::array* array = node != nullptr ? node->as_array() : nullptr;
    if (array == nullptr || array->empty()) {
      robot.fail("sensor_directions",
                 "sensor_layout = \"custom\" needs sensor_directions = [[x, y, z], ...]", node);
    }
    q.sensor_directions.clear();
    for (std::size_t i = 0; i < array->size(); ++i) {
      const std::string key = "sensor_directions[" + std::to_string(i) + "]";
      const Vec3 d = robot.checked_vector<3>((*array)[i], key, kAnyNumber);
      if (d.norm() < 1e-9) robot.fail(key, "a direction must not be the zero vector", &(*array)[i]);
      q.sensor_directions.push_back(d.normalized());
    }
  } else {
    q.sensor_directions = sphere_layout(q.sensor_layout);
    if (q.sensor_directions.empty()) {
      robot.fail("sensor_layout",
                 "expected \"icosahedron\", \"octahedron\", \"cube\" or \"custom\", got \"" +
                     q.sensor_layout + "\"",
                 robot.take("sensor_layout"));
    }
  }
  robot.finish(join_keys({"type", "torso_size_m", "torso_centre_height_m", "neck_pivot_m",
                          "head_offset_m", "head_radius_m", "sensor_layout", "sensor_directions"}));
}

void read_pair(TableReader pair, PairParameters& p) {
  p.joint_distance_m = pair.number("joint_distance_m", kPositive, p.joint_distance_m);
  p.spring_rest_m = pair.number("spring_rest_m", kPositive, p.spring_rest_m);
  p.spring_gain_per_s = pair.number("spring_gain_per_s", kPositive, p.spring_gain_per_s);
  p.follower_max_speed_mps = pair.number("follower_max_speed_mps", kPositive, p.follower_max_speed_mps);
  p.follower_max_turn_rad_s = pair.number("follower_max_turn_rad_s", kPositive, p.follower_max_turn_rad_s);
  if (const toml::array* phases = pair.table_array("phases")) {
    p.phases.clear();
    for (std::size_t i = 0; i < phases->size(); ++i) {
      TableReader phase(*(*phases)[i].as_table(), pair.full_key("phases[" + std::to_string(i) + "]"),
                        pair.file());
      CouplingPhase out;
      out.start_step = static_cast<std::uint64_t>(
          phase.integer("start_step", 0, std::numeric_limits<std::int64_t>::max()));
      out.coupling = phase.choice<Coupling>(
          "coupling", {{"rigid", Coupling::rigid}, {"free", Coupling::free}, {"spring", Coupling::spring}});
      phase.finish("start_step, coupling");
      p.phases.push_back(out);
    }
  }
  pair.finish(join_keys({"joint_distance_m", "spring_rest_m", "spring_gain_per_s",
                         "follower_max_speed_mps", "follower_max_turn_rad_s", "phases"}));
}

constexpr const char* kModeMismatch[2] = {
    "a quadruped only walks: use mode = \"walk\"",
    "mode \"walk\" is for robot.type = \"quadruped\"; a Khepera takes \"rotate\", \"random\" or "
    "\"avoid\""};

void read_motion(TableReader motion, MotionParameters& m, RobotType robot) {
  m.mode = motion.choice<MotionMode>("mode", {{"rotate", MotionMode::rotate},
                                              {"random", MotionMode::random},
                                              {"avoid", MotionMode::avoid},
                                              {"walk", MotionMode::walk}});
  if ((robot == RobotType::quadruped) != (m.mode == MotionMode::walk)) {
    motion.fail("mode", kModeMismatch[robot == RobotType::quadruped ? 0 : 1], motion.take("mode"));
  }
  m.start_m = motion.vector<2>("start_m", kAnyNumber, m.start_m);
  m.start_heading_rad = deg_to_rad(motion.number("start_heading_deg", kAnyNumber, 0.0));
  const char* common = "mode, start_m, start_heading_deg, ";
  switch (m.mode) {
    case MotionMode::rotate:
      m.rotate.angular_speed_rad_s = motion.number("angular_speed_rad_s", kAnyNumber);
      motion.finish(std::string(common) + "angular_speed_rad_s");
      break;
    case MotionMode::random: {
      RandomMotion& r = m.random;
      r.wheel_speed_min_mps = motion.number("wheel_speed_min_mps", kAnyNumber, r.wheel_speed_min_mps);
      r.wheel_speed_max_mps = motion.number("wheel_speed_max_mps", kAnyNumber, r.wheel_speed_max_mps);
      r.hold_min_s = motion.number("hold_min_s", kPositive, r.hold_min_s);
      r.hold_max_s = motion.number("hold_max_s", kPositive, r.hold_max_s);
      motion.finish(std::string(common) +
                    "wheel_speed_min_mps, wheel_speed_max_mps, hold_min_s, hold_max_s");
      break;
    }
    case MotionMode::avoid: {
      AvoidMotion& a = m.avoid;
      a.cruise_speed_mps = motion.number("cruise_speed_mps", kPositive, a.cruise_speed_mps);
      a.proximity_range_m = motion.number("proximity_range_m", kPositive, a.proximity_range_m);
      a.reflex_turn_rad_s = motion.number("reflex_turn_rad_s", kPositive, a.reflex_turn_rad_s);
      a.wander_turn_rad_s = motion.number("wander_turn_rad_s", kNonNegative, a.wander_turn_rad_s);
      a.hold_min_s = motion.number("hold_min_s", kPositive, a.hold_min_s);
      a.hold_max_s = motion.number("hold_max_s", kPositive, a.hold_max_s);
      motion.finish(std::string(common) +
                    "cruise_speed_mps, proximity_range_m, reflex_turn_rad_s, wander_turn_rad_s, "
                    "hold_min_s, hold_max_s");
      break;
    }
    case MotionMode::walk: {
      WalkMotion& w = m.walk;
      w.walk_speed_mps = motion.number("walk_speed_mps", kNonNegative, w.walk_speed_mps);
      w.turn_rate_min_rad_s = motion.number("turn_rate_min_rad_s", kNonNegative, w.turn_rate_min_rad_s);
      w.turn_rate_max_rad_s = motion.number("turn_rate_max_rad_s", kNonNegative, w.turn_rate_max_rad_s);
      w.turn_hold_min_s = motion.number("turn_hold_min_s", kPositive, w.turn_hold_min_s);
      w.turn_hold_max_s = motion.number("turn_hold_max_s", kPositive, w.turn_hold_max_s);
      w.wall_margin_m = motion.number("wall_margin_m", kNonNegative, w.wall_margin_m);
      w.gait_hz = motion.number("gait_hz", kNonNegative, w.gait_hz);
      w.bob_amplitude_m = motion.number("bob_amplitude_m", kNonNegative, w.bob_amplitude_m);
      w.gait_yaw_amplitude_rad = deg_to_rad(motion.number(
          "gait_yaw_amplitude_deg", Range{0.0, 90.0}, rad_to_deg(w.gait_yaw_amplitude_rad)));
      w.gait_pitch_amplitude_rad = deg_to_rad(motion.number(
          "gait_pitch_amplitude_deg", Range{0.0, 90.0}, rad_to_deg(w.gait_pitch_amplitude_rad)));
      w.gait_roll_amplitude_rad = deg_to_rad(motion.number(
          "gait_roll_amplitude_deg", Range{0.0, 90.0}, rad_to_deg(w.gait_roll_amplitude_rad)));
      w.head_yaw_range_rad = deg_to_rad(
          motion.number("head_yaw_range_deg", Range{0.0, 180.0}, rad_to_deg(w.head_yaw_range_rad)));
      w.head_pitch_min_rad = deg_to_rad(
          motion.number("head_pitch_min_deg", kTilt, rad_to_deg(w.head_pitch_min_rad)));
      w.head_pitch_max_rad = deg_to_rad(
          motion.number("head_pitch_max_deg", kTilt, rad_to_deg(w.head_pitch_max_rad)));
      w.head_slew_rad_s = motion.number("head_slew_rad_s", kNonNegative, w.head_slew_rad_s);
      w.head_hold_min_s = motion.number("head_hold_min_s", kPositive, w.head_hold_min_s);
      w.head_hold_max_s = motion.number("head_hold_max_s", kPositive, w.head_hold_max_s);
      motion.finish(std::string(common) +
                    "walk_speed_mps, turn_rate_min_rad_s, turn_rate_max_rad_s, turn_hold_min_s, turn_hold_max_s, "
                    "wall_margin_m, gait_hz, bob_amplitude_m, gait_yaw_amplitude_deg, "
                    "gait_pitch_amplitude_deg, gait_roll_amplitude_deg, head_yaw_range_deg, head_pitch_min_deg, "
                    "head_pitch_max_deg, head_slew_rad_s, head_hold_min_s, head_hold_max_s");
      break;
    }
  }
}

void read_obstacles(TableReader& root, std::vector<BoxObstacle>& obstacles) {
  obstacles.clear();
  const toml::array* array = root.table_array("obstacles");
  if (array == nullptr) return;
  for (std::size_t i = 0; i < array->size(); ++i) {
    TableReader box(*(*array)[i].as_table(), "obstacles[" + std::to_string(i) + "]", root.file());
    BoxObstacle out;
    out.centre_m = box.vector<2>("centre_m", kAnyNumber);
    out.size_m = box.vector<2>("size_m", kPositive);
    out.height_m = box.number("height_m", kPositive);
    out.yaw_rad = deg_to_rad(box.number("yaw_deg", kAnyNumber, 0.0));
    box.finish("centre_m, size_m, height_m, yaw_deg");
    obstacles.push_back(out);
  }
}

[[noreturn]] void invalid(const Scenario& s, const std::string& key, const std::string& problem) {
  throw ScenarioError(s.source, 0, 0, key, problem);
}

// The discs a Khepera-family scenario occupies at step 0.
void check_start_clear(const Scenario& s, const Vec2& centre, const std::string& what) {
  const double r = s.khepera.radius_m;
  if (!disc_inside_arena(0.5 * s.arena_size_m, centre, r)) {
    invalid(s, "motion.start_m", what + " at (" + std::to_string(centre.x()) + ", " +
                                     std::to_string(centre.y()) + ") does not fit inside the arena");
  }
  for (std::size_t i = 0; i < s.obstacles.size(); ++i) {
    const BoxObstacle& o = s.obstacles[i];
    const UprightBox box = UprightBox::make(o.centre_m, o.size_m, o.yaw_rad, 0.0, o.height_m);
    if (disc_overlaps(box, centre, r)) {
      invalid(s, "motion.start_m", what + " starts inside obstacles[" + std::to_string(i) + "]");
    }
  }
}

}  // namespace

ScenarioError::ScenarioError(std::string file, std::uint32_t line, std::uint32_t column,
                             std::string key, std::string problem)
    : std::runtime_error(file + (line > 0 ? ":" + std::to_string(line) + ":" + std::to_string(column) : "") +
                         ": " + (key.empty() ? "" : key + ": ") + problem),
      file_(std::move(file)),
      line_(line),
      key_(std::move(key)),
      problem_(std::move(problem)) {}

std::uint16_t Scenario::sensor_count() const {
  switch (robot) {
    case RobotType::khepera: return khepera.sensor_count;
    case RobotType::khepera_pair: return static_cast<std::uint16_t>(2U * khepera.sensor_count);
    case RobotType::quadruped: return static_cast<std::uint16_t>(quadruped.sensor_directions.size());
  }
  return 0;
}

std::vector<Vec3> sphere_layout(std::string_view name) {
  std::vector<Vec3> out;
  if (name == "icosahedron") {
    // A vertex on top, two rings of five at z = +-1/sqrt(5) (the lower ring turned by
    // 36 degrees), and one straight down: the sensor under the jaw.
    const double z = 1.0 / std::sqrt(5.0);
    const double rho = 2.0 / std::sqrt(5.0);
    out.emplace_back(0.0, 0.0, 1.0);
    for (int k = 0; k < 5; ++k) {
      const double a = deg_to_rad(72.0 * k);
      out.emplace_back(rho * std::cos(a), rho * std::sin(a), z);
    }
    for (int k = 0; k < 5; ++k) {
      const double a = deg_to_rad(36.0 + 72.0 * k);
      out.emplace_back(rho * std::cos(a), rho * std::sin(a), -z);
    }
    out.emplace_back(0.0, 0.0, -1.0);
  } else if (name == "octahedron") {
    out = {{0, 0, 1}, {1, 0, 0}, {0, 1, 0}, {-1, 0, 0}, {0, -1, 0}, {0, 0, -1}};
  } else if (name == "cube") {
    // A cube standing on a vertex (a body diagonal vertical): one sensor on top, rings
    // of three at +-19.47 degrees (the lower ring turned by 60), one straight down.
    const double z = 1.0 / 3.0;
    const double rho = std::sqrt(8.0) / 3.0;
    out.emplace_back(0.0, 0.0, 1.0);
    for (int k = 0; k < 3; ++k) {
      const double a = deg_to_rad(120.0 * k);
      out.emplace_back(rho * std::cos(a), rho * std::sin(a), z);
    }
    for (int k = 0; k < 3; ++k) {
      const double a = deg_to_rad(60.0 + 120.0 * k);
      out.emplace_back(rho * std::cos(a), rho * std::sin(a), -z);
    }
    out.emplace_back(0.0, 0.0, -1.0);
  }
  return out;
}

const char* to_string(RobotType type) {
  switch (type) {
    case RobotType::khepera: return "khepera";
    case RobotType::khepera_pair: return "khepera_pair";
    case RobotType::quadruped: return "quadruped";
  }
  return "?";
}

const char* to_string(MotionMode mode) {
  switch (mode) {
    case MotionMode::rotate: return "rotate";
    case MotionMode::random: return "random";
    case MotionMode::avoid: return "avoid";
    case MotionMode::walk: return "walk";
  }
  return "?";
}

const char* to_string(Coupling coupling) {
  switch (coupling) {
    case Coupling::rigid: return "rigid";
    case Coupling::free: return "free";
    case Coupling::spring: return "spring";
  }
  return "?";
}

std::filesystem::path scenario_dir() {
  if (const char* env = std::getenv("BODYSCHEMA_SCENARIO_DIR"); env != nullptr && *env != '\0') {
    return env;
  }
  // An installed program's own copy first: <prefix>/bin/bodyschema reads
  // <prefix>/share/bodyschema/scenarios (the install's BINDIR to DATADIR, compiled in).
  // A program in the build tree has none there and reads the source tree's, as
  // configured. (/proc/self/exe: Linux; elsewhere the configured directory.)
  std::error_code ec;
  const std::filesystem::path exe = std::filesystem::read_symlink("/proc/self/exe", ec);
  if (!ec) {
    const std::filesystem::path installed =
        (exe.parent_path() / BODYSCHEMA_INSTALLED_SCENARIOS).lexically_normal();
    if (std::filesystem::is_directory(installed, ec)) return installed;
  }
  return BODYSCHEMA_SCENARIO_DIR;
}

std::vector<std::string> list_scenarios() {
  std::vector<std::string> names;
  std::error_code ec;
  for (const auto& entry : std::filesystem::directory_iterator(scenario_dir(), ec)) {
    if (entry.path().extension() == ".toml") names.push_back(entry.path().stem().string());
  }
  std::sort(names.begin(), names.end());
  return names;
}

Scenario parse_scenario(std::string_view toml_text, std::string_view source) {
  const std::string file(source);
  toml::table root;
  try {
    root = toml::parse(toml_text, source);
  } catch (const toml::parse_error& e) {
    throw ScenarioError(file, e.source().begin.line, e.source().begin.column, "",
                        "TOML syntax: " + std::string(e.description()));
  }

  Scenario s;
  s.source = file;
  TableReader reader(root, "", file);
  read_run(reader.table("run", true), s);
  read_method(reader.table("method", true), s.method);
  {
    TableReader arena = reader.table("arena", false);
    s.arena_size_m = arena.number("size_m", kPositive, s.arena_size_m);
    arena.finish("size_m");
  }
  read_light(reader.table("light", true), s.light);

  TableReader robot = reader.table("robot", true);
  s.robot = robot.choice<RobotType>("type", {{"khepera", RobotType::khepera},
                                             {"khepera_pair", RobotType::khepera_pair},
                                             {"quadruped", RobotType::quadruped}});
  if (s.robot == RobotType::quadruped) {
    read_quadruped(robot, s.quadruped);
  } else {
    read_khepera(robot, s.khepera);
  }
  if (s.robot == RobotType::khepera_pair) {
    read_pair(reader.table("pair", true), s.pair);
  } else if (reader.has("pair")) {
    reader.fail("pair", "only robot.type = \"khepera_pair\" takes a [pair] table", reader.take("pair"));
  }
  read_motion(reader.table("motion", true), s.motion, s.robot);
  read_obstacles(reader, s.obstacles);
  {
    TableReader faults = reader.table("faults", false);
    FaultParameters& f = s.faults;
    f.dead = faults.sensor_list("dead");
    f.stuck = faults.sensor_list("stuck");
    f.stuck_code = faults.number("stuck_code", Range{0.0, 65535.0}, f.stuck_code);
    f.noisy = faults.sensor_list("noisy");
    f.noisy_sigma_codes = faults.number("noisy_sigma_codes", Range{0.0, 1e5}, f.noisy_sigma_codes);
    f.sample_loss = faults.number("sample_loss", Range{0.0, 1.0, false, true}, f.sample_loss);
    f.timestamp_jitter_us = static_cast<std::uint32_t>(
        faults.integer("timestamp_jitter_us", 0, 100'000'000, f.timestamp_jitter_us));
    faults.finish("dead, stuck, stuck_code, noisy, noisy_sigma_codes, sample_loss, timestamp_jitter_us");
  }
  reader.finish("run, method, arena, light, robot, pair, motion, obstacles, faults");

  validate(s);
  return s;
}

Scenario load_scenario(std::string_view path_or_name) {
  std::filesystem::path path(path_or_name);
  const bool looks_like_path = path.has_parent_path() || path.extension() == ".toml";
  if (!looks_like_path && !std::filesystem::exists(path)) {
    path = scenario_dir() / (std::string(path_or_name) + ".toml");
  }
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    std::string known;
    for (const std::string& name : list_scenarios()) known += (known.empty() ? "" : ", ") + name;
    throw ScenarioError(path.string(), 0, 0, "",
                        "cannot open the file; give a path to a .toml file or one of the names in " +
                            scenario_dir().string() + " (" + (known.empty() ? "none found" : known) +
                            ")");
  }
  std::ostringstream text;
  text << in.rdbuf();
  return parse_scenario(text.str(), path.string());
}

void validate(const Scenario& s) {
  if (s.steps < 1) invalid(s, "run.steps", "must be >= 1");
  if (s.step_us < 1) invalid(s, "run.step_ms", "must be > 0");
  const MethodParameters& m = s.method;
  if (m.window < 2) invalid(s, "method.window", "w must be >= 2");
  if (m.max_lag < 1) invalid(s, "method.max_lag", "T must be >= 1");
  if (m.every < 1) invalid(s, "method.every", "K must be >= 1");
  if (!(m.learning_rate > 0.0 && m.learning_rate <= 1.0)) {
    invalid(s, "method.learning_rate", "lambda must be in (0, 1]");
  }
  if (m.dims != 2 && m.dims != 3) invalid(s, "method.dims", "must be 2 or 3");
  for (const auto* list : {&s.faults.dead, &s.faults.stuck, &s.faults.noisy}) {
    for (std::uint16_t k : *list) {
      if (k >= s.sensor_count()) {
        invalid(s, "faults", "sensor " + std::to_string(k) + " does not exist (the robot has " +
                                 std::to_string(s.sensor_count()) + ")");
      }
    }
  }
  if (!(s.arena_size_m > 0.0)) invalid(s, "arena.size_m", "must be > 0");
  if (!(s.light.position_m.z() > 0.0)) invalid(s, "light.position_m", "the light must be above the floor");
  if (!(s.light.gain_codes > 0.0)) invalid(s, "light.gain_codes", "must be > 0");
  if (!(s.light.noise_sigma_codes >= 0.0)) invalid(s, "light.noise_sigma_codes", "must be >= 0");
  for (std::size_t i = 0; i < s.obstacles.size(); ++i) {
    const BoxObstacle& o = s.obstacles[i];
    if (!(o.size_m.minCoeff() > 0.0) || !(o.height_m > 0.0)) {
      invalid(s, "obstacles[" + std::to_string(i) + "]", "sizes and height must be > 0");
    }
  }

  const std::uint32_t sensors = s.sensor_count();
  if (sensors < 1 || sensors > 64) {
    invalid(s, s.robot == RobotType::quadruped ? "robot.sensor_layout" : "robot.sensor_count",
            "the frame would hold " + std::to_string(sensors) +
                " sensors; the stack supports 1 to 64 (hal::kMaxSensors)");
  }

  const bool walker = s.robot == RobotType::quadruped;
  if (walker != (s.motion.mode == MotionMode::walk)) {
    invalid(s, "motion.mode", kModeMismatch[walker ? 0 : 1]);
  }
  if (walker) {
    const QuadrupedParameters& q = s.quadruped;
    if (!(q.head_radius_m > 0.0)) invalid(s, "robot.head_radius_m", "must be > 0");
    for (const Vec3& d : q.sensor_directions) {
      if (std::abs(d.norm() - 1.0) > 1e-6) invalid(s, "robot.sensor_directions", "must be unit vectors");
    }
    const WalkMotion& w = s.motion.walk;
    if (w.turn_rate_max_rad_s < w.turn_rate_min_rad_s) {
      invalid(s, "motion.turn_rate_max_rad_s", "must be >= turn_rate_min_rad_s");
    }
    if (w.turn_hold_max_s < w.turn_hold_min_s) invalid(s, "motion.turn_hold_max_s", "must be >= turn_hold_min_s");
    if (w.head_hold_max_s < w.head_hold_min_s) invalid(s, "motion.head_hold_max_s", "must be >= head_hold_min_s");
    if (w.head_pitch_max_rad < w.head_pitch_min_rad) {
      invalid(s, "motion.head_pitch_max_deg", "must be >= head_pitch_min_deg");
    }
    const double half = 0.5 * s.arena_size_m;
    if (std::abs(s.motion.start_m.x()) >= half || std::abs(s.motion.start_m.y()) >= half) {
      invalid(s, "motion.start_m", "the quadruped must start inside the arena");
    }
    return;
  }

  const KheperaParameters& k = s.khepera;
  if (!(k.radius_m > 0.0) || !(k.height_m > 0.0) || !(k.wheel_base_m > 0.0)) {
    invalid(s, "robot", "radius_m, height_m and wheel_base_m must be > 0");
  }
  if (k.sensor_height_m < 0.0 || k.sensor_height_m > k.height_m) {
    invalid(s, "robot.sensor_height_m", "must be in [0, height_m]");
  }
  if (s.motion.mode == MotionMode::random) {
    const RandomMotion& r = s.motion.random;
    if (r.wheel_speed_max_mps < r.wheel_speed_min_mps) {
      invalid(s, "motion.wheel_speed_max_mps", "must be >= wheel_speed_min_mps");
    }
    if (r.hold_max_s < r.hold_min_s) invalid(s, "motion.hold_max_s", "must be >= hold_min_s");
  }
  if (s.motion.mode == MotionMode::avoid && s.motion.avoid.hold_max_s < s.motion.avoid.hold_min_s) {
    invalid(s, "motion.hold_max_s", "must be >= hold_min_s");
  }

  const Pose2 start{s.motion.start_m.x(), s.motion.start_m.y(), s.motion.start_heading_rad};
  if (s.robot == RobotType::khepera) {
    check_start_clear(s, start.position(), "the robot");
    return;
  }

  const PairParameters& p = s.pair;
  if (p.phases.empty() || p.phases.front().start_step != 0) {
    invalid(s, "pair.phases", "the first phase must start at step 0");
  }
  for (std::size_t i = 1; i < p.phases.size(); ++i) {
    if (p.phases[i].start_step <= p.phases[i - 1].start_step) {
      invalid(s, "pair.phases[" + std::to_string(i) + "].start_step",
              "phases must start at strictly increasing steps");
    }
    if (p.phases[i].coupling == Coupling::rigid) {
      invalid(s, "pair.phases[" + std::to_string(i) + "].coupling",
              "\"rigid\" is allowed for the first phase only (K2 would have to jump into place); "
              "use \"spring\" to rejoin");
    }
  }
  if (p.joint_distance_m < 2.0 * k.radius_m) {
    invalid(s, "pair.joint_distance_m", "must be >= the robot diameter (2 * robot.radius_m)");
  }
  if (p.spring_rest_m < 2.0 * k.radius_m) {
    invalid(s, "pair.spring_rest_m", "must be >= the robot diameter (2 * robot.radius_m)");
  }
  // Both robots start where the first phase puts them: K2 behind K1 at the joint distance.
  check_start_clear(s, start.position(), "K1");
  check_start_clear(s, start.to_world({-p.joint_distance_m, 0.0}), "K2 (behind K1)");
}

}  // namespace bodyschema::host_sim
