// SimulatedSource: the HAL contract, determinism, the light and shadow model seen
// through whole frames, the rotation scenario's timing, ground truth, the motion
// models' invariants, and no allocation per read().
#include "host_sim/simulated_source.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <string>
#include <numeric>
#include <sstream>
#include <vector>

#include "host_sim/light_model.hpp"
#include "support/allocation_counter.hpp"

namespace bodyschema::host_sim {
namespace {

using Series = std::vector<std::vector<double>>;  // [sensor][step]

Series record(SimulatedSource& source, std::size_t steps) {
  Series series(source.sensor_count(), std::vector<double>(steps));
  hal::SampleFrame frame;
  for (std::size_t t = 0; t < steps; ++t) {
    EXPECT_EQ(source.read(frame), hal::ReadStatus::ok);
    for (std::size_t k = 0; k < series.size(); ++k) series[k][t] = frame.codes[k];
  }
  return series;
}

// Pearson correlation of x(t) with y(t - lag) over t in [begin, end).
double correlation(const std::vector<double>& x, const std::vector<double>& y, int lag,
                   std::size_t begin, std::size_t end) {
  const long first = static_cast<long>(begin) - lag;
  const long last = static_cast<long>(end) - 1 - lag;
  if (first < 0 || last >= static_cast<long>(y.size()) || end > x.size()) {
    ADD_FAILURE() << "lag " << lag << " reaches outside the recorded series";
    return 0.0;
  }
  double sx = 0, sy = 0, sxx = 0, syy = 0, sxy = 0;
  double n = 0;
  for (std::size_t t = begin; t < end; ++t) {
    const double a = x[t];
    const double b = y[static_cast<std::size_t>(static_cast<long>(t) - lag)];
    sx += a;
    sy += b;
    sxx += a * a;
    syy += b * b;
    sxy += a * b;
    n += 1;
  }
  const double cov = sxy / n - (sx / n) * (sy / n);
  return cov / std::sqrt((sxx / n - (sx / n) * (sx / n)) * (syy / n - (sy / n) * (sy / n)));
}

// argmax over lag in [lo, hi] of correlation(x, y, lag) (the paper's eq. 3 convention:
// a positive lag means y changed first).
int best_lag(const std::vector<double>& x, const std::vector<double>& y, int lo, int hi,
             std::size_t begin, std::size_t end) {
  int best = lo;
  double best_r = -2.0;
  for (int lag = lo; lag <= hi; ++lag) {
    const double r = correlation(x, y, lag, begin, end);
    if (r > best_r) {
      best_r = r;
      best = lag;
    }
  }
  return best;
}

// A Khepera standing still at (x, 0), heading +x: sensor 0 faces away from the light
// at the centre, sensor 6 faces it. No noise, horizontal sensors.
Scenario still_robot(double x_m) {
  Scenario s;
  s.steps = 5;
  s.motion.mode = MotionMode::rotate;
  s.motion.rotate.angular_speed_rad_s = 0.0;
  s.motion.start_m = {x_m, 0.0};
  s.motion.start_heading_rad = 0.0;
  s.khepera.sensor_tilt_rad = 0.0;
  s.light.noise_sigma_codes = 0.0;
  return s;
}

double expected_code(const Scenario& s, double input) {
  return std::floor(s.light.ambient_codes + s.light.gain_codes * input + 0.5);
}

TEST(SimulatedSource, ImplementsTheSampleSourceContract) {
  Scenario s = load_scenario("ia_rotate");
  s.steps = 300;
  SimulatedSource source(s, s.seed);
  EXPECT_EQ(source.sensor_count(), 12);
  EXPECT_EQ(source.sample_period_us(), 64000U);
  EXPECT_EQ(source.adc_bits(), 12);
  EXPECT_STREQ(source.last_error(), "");
  hal::SampleFrame frame;
  for (std::uint64_t t = 0; t < s.steps; ++t) {
    ASSERT_EQ(source.read(frame), hal::ReadStatus::ok);
    EXPECT_EQ(frame.t_us, t * 64000U);
    EXPECT_EQ(frame.sensor_count, 12);
    EXPECT_EQ(frame.missing, 0U);
  }
  EXPECT_EQ(source.read(frame), hal::ReadStatus::end_of_stream);
  EXPECT_EQ(source.read(frame), hal::ReadStatus::end_of_stream);
  EXPECT_EQ(source.stats().frames, 300U);
  EXPECT_EQ(source.next_step(), 300U);
}

TEST(SimulatedSource, CodesStayInTheTwelveBitRange) {
  for (const char* name : {"ia_rotate", "ia_random", "ia_avoid", "ib_walk", "ii_two_robots"}) {
    Scenario s = load_scenario(name);
    s.steps = 2000;
    s.light.noise_sigma_codes = 400.0;  // drive the quantiser into both rails
    SimulatedSource source(s, 3);
    hal::SampleFrame frame;
    std::uint16_t lo = 4095;
    std::uint16_t hi = 0;
    while (source.read(frame) == hal::ReadStatus::ok) {
      for (std::size_t k = 0; k < frame.sensor_count; ++k) {
        ASSERT_LE(frame.codes[k], kAdcMaxCode) << name;
        lo = std::min(lo, frame.codes[k]);
        hi = std::max(hi, frame.codes[k]);
      }
    }
    EXPECT_EQ(lo, 0) << name;
    EXPECT_GT(hi, 3000) << name;
  }
}

TEST(SimulatedSource, SameSeedSameStreamDifferentSeedDifferentStream) {
  for (const char* name : {"ia_avoid", "ib_walk", "ii_two_robots"}) {
    Scenario s = load_scenario(name);
    s.steps = 3000;
    SimulatedSource a(s, 7);
    SimulatedSource b(s, 7);
    SimulatedSource c(s, 8);
    hal::SampleFrame fa, fb, fc;
    std::size_t differ = 0;
    std::size_t total = 0;
    while (a.read(fa) == hal::ReadStatus::ok) {
      ASSERT_EQ(b.read(fb), hal::ReadStatus::ok);
      ASSERT_EQ(c.read(fc), hal::ReadStatus::ok);
      for (std::size_t k = 0; k < fa.sensor_count; ++k) {
        ASSERT_EQ(fa.codes[k], fb.codes[k]) << name << " step " << fa.t_us;
        differ += fa.codes[k] != fc.codes[k] ? 1 : 0;
        ++total;
      }
    }
    EXPECT_GT(differ, total / 2) << name;
  }
}

TEST(SimulatedSource, NoiseDoesNotChangeThePath) {
  Scenario quiet = load_scenario("ii_two_robots");
  quiet.steps = 9000;  // through all three couplings, sooner than in the file
  quiet.pair.phases = {{0, Coupling::rigid}, {3000, Coupling::free}, {6000, Coupling::spring}};
  quiet.light.noise_sigma_codes = 0.0;
  Scenario noisy = quiet;
  noisy.light.noise_sigma_codes = 80.0;
  SimulatedSource a(quiet, 5);
  SimulatedSource b(noisy, 5);
  hal::SampleFrame frame;
  while (a.read(frame) == hal::ReadStatus::ok) {
    ASSERT_EQ(b.read(frame), hal::ReadStatus::ok);
    for (std::size_t body = 0; body < 2; ++body) {
      ASSERT_EQ(a.last_body_pose(body).x_m, b.last_body_pose(body).x_m);
      ASSERT_EQ(a.last_body_pose(body).heading_rad, b.last_body_pose(body).heading_rad);
    }
  }
}

TEST(LightModel, SensorFacingTheLightReadsHighFacingAwayReadsAmbient) {
  const Scenario s = still_robot(0.2);
  SimulatedSource source(s, 1);
  hal::SampleFrame frame;
  ASSERT_EQ(source.read(frame), hal::ReadStatus::ok);
  // Sensor 6 faces -x, toward the light; its input is the cosine of the light's elevation.
  const Vec3 p6{0.2 - s.khepera.radius_m, 0.0, s.khepera.sensor_height_m};
  const double input6 = direct_input(p6, {-1.0, 0.0, 0.0}, s.light.position_m);
  EXPECT_GT(input6, 0.3);
  EXPECT_EQ(frame.codes[6], expected_code(s, input6));
  EXPECT_GT(frame.codes[6], 1000);
  // Sensors facing away or sideways read the dark level exactly (no noise here).
  for (std::size_t k : {0U, 1U, 2U, 3U, 9U, 10U, 11U}) EXPECT_EQ(frame.codes[k], 100) << k;
  // Readings fall off symmetrically on both sides of sensor 6.
  EXPECT_EQ(frame.codes[5], frame.codes[7]);
  EXPECT_LT(frame.codes[5], frame.codes[6]);
  EXPECT_EQ(source.last_shadowed(), 0U);
}

TEST(LightModel, SensorBehindAnObstacleReadsAmbient) {
  Scenario s = still_robot(0.3);
  SimulatedSource open_field(s, 1);
  BoxObstacle wall;
  wall.centre_m = {0.2, 0.0};  // between sensor 6 and the light
  wall.size_m = {0.05, 0.3};
  wall.height_m = 0.3;
  s.obstacles.push_back(wall);
  SimulatedSource behind_wall(s, 1);
  hal::SampleFrame lit, dark;
  ASSERT_EQ(open_field.read(lit), hal::ReadStatus::ok);
  ASSERT_EQ(behind_wall.read(dark), hal::ReadStatus::ok);
  EXPECT_GT(lit.codes[6], 1000);
  EXPECT_EQ(dark.codes[6], 100);
  EXPECT_NE(behind_wall.last_shadowed() & (1U << 6U), 0U);
  EXPECT_EQ(open_field.last_shadowed(), 0U);
}

TEST(LightModel, AnotherBodyCastsAShadowToo) {
  // Paper Fig. 2: parts of a body shadow other parts. K1 faces a low light; K2 sits
  // behind it, so K2's forward sensor (index 12) looks at the light across K1.
  Scenario s = still_robot(0.1);
  s.robot = RobotType::khepera_pair;
  s.motion.start_heading_rad = kPi;  // facing -x
  s.light.position_m = {-1.0, 0.0, 0.1};
  s.khepera.sensor_height_m = 0.015;  // side-mounted, below K1's top
  SimulatedSource source(s, 1);
  hal::SampleFrame frame;
  ASSERT_EQ(source.read(frame), hal::ReadStatus::ok);
  EXPECT_GT(frame.codes[0], 3000);   // K1's forward sensor: lit
  EXPECT_EQ(frame.codes[12], 100);   // K2's forward sensor: in K1's shadow
  EXPECT_NE(source.last_shadowed() & (std::uint64_t{1} << 12U), 0U);
}

TEST(RotationScenario, SignalsRepeatWithTheRotationPeriod) {
  const Scenario s = load_scenario("ia_rotate");
  SimulatedSource source(s, s.seed);
  const Series x = record(source, 4000);
  const double period = 2.0 * kPi / s.motion.rotate.angular_speed_rad_s / (s.step_us * 1e-6);
  ASSERT_NEAR(period, 196.35, 0.01);
  for (std::size_t k : {0U, 5U, 11U}) {
    const int lag = best_lag(x[k], x[k], 150, 250, 300, 4000);
    EXPECT_NEAR(lag, period, 1.0) << "sensor " << k;
    EXPECT_GT(correlation(x[k], x[k], lag, 300, 4000), 0.99);
  }
}

TEST(RotationScenario, NeighboursSeeTimeShiftedCopies) {
  // Rotating counter-clockwise, the direction sensors are numbered in, sensor k+1
  // faces the light (pi/6) / omega seconds before sensor k: X_k(t) = X_{k+1}(t - lag).
  for (const double omega : {0.5, -0.5, 0.25}) {
    Scenario s = load_scenario("ia_rotate");
    s.motion.rotate.angular_speed_rad_s = omega;
    SimulatedSource source(s, s.seed);
    const Series x = record(source, 3000);
    const double expected = (kPi / 6.0) / omega / (s.step_us * 1e-6);  // 16.4, -16.4, 32.7
    for (std::size_t k : {0U, 4U, 11U}) {
      const std::size_t next = (k + 1) % 12;
      const int lag = best_lag(x[k], x[next], -s.method.max_lag, s.method.max_lag, 200, 2900);
      EXPECT_NEAR(lag, expected, 1.5) << "omega " << omega << " sensor " << k;  // whole samples
      EXPECT_GT(correlation(x[k], x[next], lag, 200, 2900), 0.98);
    }
    // Two steps apart: twice the shift.
    EXPECT_NEAR(best_lag(x[0], x[2], -s.method.max_lag, s.method.max_lag, 200, 2900), 2.0 * expected, 1.5);
  }
}

TEST(GroundTruth, KheperaSensorsEvenlyOnTheRim) {
  const Scenario s = load_scenario("ia_avoid");
  SimulatedSource source(s, 1);
  EXPECT_EQ(source.dims(), 2);
  const auto truth = source.truth_positions();
  ASSERT_EQ(truth.size(), 12U);
  for (std::size_t k = 0; k < 12; ++k) {
    const double a = 2.0 * kPi * static_cast<double>(k) / 12.0;
    EXPECT_EQ(truth[k].sensor, k);
    EXPECT_EQ(truth[k].body, 0);
    EXPECT_NEAR(truth[k].position_m.x(), 0.0275 * std::cos(a), 1e-12);
    EXPECT_NEAR(truth[k].position_m.y(), 0.0275 * std::sin(a), 1e-12);
    EXPECT_NEAR(truth[k].normal.norm(), 1.0, 1e-12);
  }
  std::ostringstream csv;
  write_truth_csv(csv, truth, source.dims());
  const std::string text = csv.str();
  EXPECT_EQ(text.substr(0, text.find('\n')), "sensor,body,x_m,y_m");
  EXPECT_EQ(std::count(text.begin(), text.end(), '\n'), 13);
}

TEST(GroundTruth, HeadSensorsOnASphereInThreeDimensions) {
  const Scenario s = load_scenario("ib_walk");
  SimulatedSource source(s, 1);
  EXPECT_EQ(source.dims(), 3);
  const auto truth = source.truth_positions();
  ASSERT_EQ(truth.size(), s.sensor_count());
  for (const SensorTruth& t : truth) EXPECT_NEAR(t.position_m.norm(), s.quadruped.head_radius_m, 1e-12);
  EXPECT_NEAR(truth.back().position_m.z(), -s.quadruped.head_radius_m, 1e-12);  // under the jaw
}

TEST(GroundTruth, PairPartitionFollowsTheSpringPhases) {
  const Scenario s = load_scenario("ii_two_robots");
  SimulatedSource source(s, 1);
  const auto truth = source.truth_positions();
  ASSERT_EQ(truth.size(), 24U);
  EXPECT_EQ(truth[12].body, 1);
  EXPECT_NEAR(truth[12].position_m.x(), -0.055 + 0.0275, 1e-12);  // K2 behind K1
  for (std::uint64_t step : {0ULL, 49999ULL, 100000ULL, 149999ULL}) {
    const Partition p = source.partition_at(step);
    EXPECT_EQ(p.cluster_count, 1) << step;
    EXPECT_TRUE(std::all_of(p.labels.begin(), p.labels.end(), [](std::uint8_t l) { return l == 0; }));
  }
  for (std::uint64_t step : {50000ULL, 99999ULL}) {
    const Partition p = source.partition_at(step);
    EXPECT_EQ(p.cluster_count, 2) << step;
    ASSERT_EQ(p.labels.size(), 24U);
    for (std::size_t k = 0; k < 24; ++k) EXPECT_EQ(p.labels[k], k < 12 ? 0 : 1);
  }
  std::ostringstream csv;
  write_partition_csv(csv, source);
  const std::string text = csv.str();
  EXPECT_EQ(std::count(text.begin(), text.end(), '\n'), 1 + 3 * 24);
  EXPECT_NE(text.find("50000,12,1\n"), std::string::npos);
}

TEST(PairMotion, RigidThenFreeThenSpring) {
  const Scenario s = load_scenario("ii_two_robots");
  SimulatedSource source(s, s.seed);
  hal::SampleFrame frame;
  const double diameter = 2.0 * s.khepera.radius_m;
  double rigid_error = 0.0;
  double free_max = 0.0;
  double spring_sum = 0.0;
  std::size_t spring_n = 0;
  for (std::uint64_t t = 0; source.read(frame) == hal::ReadStatus::ok; ++t) {
    const Pose2 k1 = source.last_body_pose(0);
    const Pose2 k2 = source.last_body_pose(1);
    const double separation = (k1.position() - k2.position()).norm();
    ASSERT_GE(separation, diameter - 1e-9) << "robots overlap at step " << t;
    for (const Pose2& p : {k1, k2}) {
      ASSERT_TRUE(disc_inside_arena(0.5 * s.arena_size_m, p.position(), s.khepera.radius_m - 1e-9)) << t;
    }
    if (t <= 50000) {
      rigid_error = std::max(rigid_error, std::abs(separation - s.pair.joint_distance_m));
    } else if (t < 100000) {
      free_max = std::max(free_max, separation);
    } else if (t > 110000) {
      spring_sum += separation;
      ++spring_n;
    }
  }
  EXPECT_LT(rigid_error, 1e-9);       // one body
  EXPECT_GT(free_max, 0.3);           // K2 wandered off on its own
  EXPECT_LT(spring_sum / spring_n, 0.15);  // and was pulled back to trail K1
}

TEST(AvoidMotion, NeverEntersAnObstacleAndKeepsMoving) {
  const Scenario s = load_scenario("ia_avoid");
  SimulatedSource source(s, s.seed);
  std::vector<UprightBox> boxes;
  for (const BoxObstacle& o : s.obstacles) {
    boxes.push_back(UprightBox::make(o.centre_m, o.size_m, o.yaw_rad, 0.0, o.height_m));
  }
  hal::SampleFrame frame;
  double path_m = 0.0;
  Vec2 last = s.motion.start_m;
  std::uint64_t shadowed_frames = 0;
  while (source.read(frame) == hal::ReadStatus::ok) {
    const Vec2 p = source.last_body_pose(0).position();
    for (const UprightBox& box : boxes) ASSERT_FALSE(disc_overlaps(box, p, s.khepera.radius_m));
    ASSERT_TRUE(disc_inside_arena(0.5 * s.arena_size_m, p, s.khepera.radius_m - 1e-9));
    path_m += (p - last).norm();
    last = p;
    shadowed_frames += source.last_shadowed() != 0 ? 1 : 0;
  }
  EXPECT_GT(path_m, 5.0);                        // it explores, not stuck in a corner
  EXPECT_GT(shadowed_frames, s.steps / 50);      // and drives through shadows
}

TEST(QuadrupedMotion, HeadIsRigidAndTheTorsoShadowsIt) {
  const Scenario s = load_scenario("ib_walk");
  SimulatedSource source(s, s.seed);
  const auto truth = source.truth_positions();
  const std::size_t n = truth.size();
  const std::size_t jaw = n - 1;
  hal::SampleFrame frame;
  std::uint64_t shadowed_frames = 0;
  double jaw_max_input = 0.0;
  for (std::uint64_t t = 0; source.read(frame) == hal::ReadStatus::ok; ++t) {
    shadowed_frames += source.last_shadowed() != 0 ? 1 : 0;  // no obstacles: the torso
    jaw_max_input = std::max(jaw_max_input, source.last_inputs()[jaw]);
    if (t % 997 != 0) continue;
    const auto world = source.last_world_positions();
    for (std::size_t i = 0; i < n; ++i) {
      for (std::size_t j = i + 1; j < n; ++j) {
        ASSERT_NEAR((world[i] - world[j]).norm(), (truth[i].position_m - truth[j].position_m).norm(), 1e-9);
      }
      ASSERT_GT(world[i].z(), 0.0);
    }
  }
  EXPECT_GT(shadowed_frames, s.steps / 100);
  // The sensor under the jaw never sees the lamp itself, only its floor reflection.
  EXPECT_GT(jaw_max_input, 0.0);
  EXPECT_LE(jaw_max_input, s.light.floor_reflectance + 1e-12);
}

TEST(QuadrupedMotion, TrotRollsTheHeadOncePerStride) {
  // Head still, no turning: the head's attitude changes only with the gait, and its
  // roll (the lateral tilt of the top sensor's normal) follows the stride.
  Scenario s = load_scenario("ib_walk");
  s.steps = 2000;
  WalkMotion& w = s.motion.walk;
  w.turn_rate_min_rad_s = w.turn_rate_max_rad_s = 0.0;
  w.head_yaw_range_rad = 0.0;
  w.head_pitch_min_rad = w.head_pitch_max_rad = 0.0;
  w.gait_yaw_amplitude_rad = w.gait_pitch_amplitude_rad = 0.0;
  SimulatedSource source(s, s.seed);
  hal::SampleFrame frame;
  double roll_max = -1.0;
  double roll_min = 1.0;
  std::vector<double> roll;
  while (source.read(frame) == hal::ReadStatus::ok) {
    const Vec3 top = source.last_world_normals()[0];  // sensor 0 on top of the head
    const Vec2 f = source.last_body_pose(0).forward();
    const double lateral = -f.y() * top.x() + f.x() * top.y();  // toward the robot's left
    roll.push_back(std::asin(std::clamp(lateral, -1.0, 1.0)));
    roll_max = std::max(roll_max, roll.back());
    roll_min = std::min(roll_min, roll.back());
  }
  EXPECT_NEAR(roll_max, w.gait_roll_amplitude_rad, 1e-3);
  EXPECT_NEAR(roll_min, -w.gait_roll_amplitude_rad, 1e-3);
  const double period_samples = 1.0 / (w.gait_hz * s.step_us * 1e-6);
  const auto lag = static_cast<std::size_t>(std::lround(period_samples));
  double err = 0.0;
  for (std::size_t t = lag; t < roll.size(); ++t) err = std::max(err, std::abs(roll[t] - roll[t - lag]));
  EXPECT_LT(err, 0.1 * w.gait_roll_amplitude_rad);  // periodic with the stride
}

TEST(QuadrupedMotion, WalksAroundBoxesWithoutEnteringThem) {
  Scenario s = load_scenario("ib_walk");
  s.steps = 20000;
  s.obstacles = {{Vec2{0.45, 0.25}, Vec2{0.20, 0.20}, 0.8, 0.0},
                 {Vec2{-0.40, 0.45}, Vec2{0.30, 0.12}, 0.6, deg_to_rad(30.0)},
                 {Vec2{-0.35, -0.45}, Vec2{0.15, 0.25}, 1.0, 0.0}};
  s.motion.start_m = {0.0, 0.0};
  std::vector<UprightBox> boxes;
  for (const BoxObstacle& o : s.obstacles) {
    boxes.push_back(UprightBox::make(o.centre_m, o.size_m, o.yaw_rad, 0.0, o.height_m));
  }
  SimulatedSource source(s, s.seed);
  hal::SampleFrame frame;
  double path_m = 0.0;
  Vec2 last = s.motion.start_m;
  std::uint64_t shadowed_frames = 0;
  const double half_length = 0.5 * s.quadruped.torso_size_m.x();
  while (source.read(frame) == hal::ReadStatus::ok) {
    const Vec2 p = source.last_body_pose(0).position();
    for (const UprightBox& box : boxes) ASSERT_FALSE(disc_overlaps(box, p, half_length));
    ASSERT_TRUE(disc_inside_arena(0.5 * s.arena_size_m, p, half_length - 1e-9));
    path_m += (p - last).norm();
    last = p;
    shadowed_frames += source.last_shadowed() != 0 ? 1 : 0;
  }
  // 320 s at 0.1 m/s is 32 m: it must not get trapped against a box for long.
  EXPECT_GT(path_m, 0.8 * s.motion.walk.walk_speed_mps * s.steps * s.step_us * 1e-6);
  EXPECT_GT(shadowed_frames, s.steps / 50);
}

// Golden outputs: every tenth frame of the first part of three scenarios, committed as
// CSV, so that any change to the streams shows up in review as a diff. After an
// intended change, regenerate with HOST_SIM_UPDATE_GOLDEN=1 and commit the new files.
std::string golden_frames(const char* name, std::uint64_t steps, std::uint64_t every) {
  Scenario s = load_scenario(name);
  s.steps = steps;
  SimulatedSource source(s, s.seed);
  std::ostringstream out;
  out << "step";
  for (std::size_t k = 0; k < source.sensor_count(); ++k) out << ",s" << k;
  out << '\n';
  hal::SampleFrame frame;
  for (std::uint64_t t = 0; source.read(frame) == hal::ReadStatus::ok; ++t) {
    if (t % every != 0) continue;
    out << t;
    for (std::size_t k = 0; k < frame.sensor_count; ++k) out << ',' << frame.codes[k];
    out << '\n';
  }
  return out.str();
}

TEST(SimulatedSource, MatchesTheCommittedGoldenOutputs) {
  struct Case {
    const char* name;
    std::uint64_t steps;
    std::uint64_t every;
  };
  for (const Case& c : {Case{"ia_avoid", 2000, 10}, Case{"ib_walk", 2000, 10}, Case{"ii_two_robots", 2000, 10}}) {
    const std::string actual = golden_frames(c.name, c.steps, c.every);
    const std::string path = std::string(HOST_SIM_GOLDEN_DIR) + "/" + c.name + ".csv";
    if (std::getenv("HOST_SIM_UPDATE_GOLDEN") != nullptr) {
      std::ofstream(path, std::ios::binary) << actual;
      continue;
    }
    std::ifstream in(path, std::ios::binary);
    ASSERT_TRUE(in.good()) << path << " is missing; run with HOST_SIM_UPDATE_GOLDEN=1 to create it";
    std::ostringstream expected;
    expected << in.rdbuf();
    EXPECT_TRUE(expected.str() == actual)
        << c.name << " differs from " << path
        << "; if the change is intended, rerun with HOST_SIM_UPDATE_GOLDEN=1 and commit the diff";
  }
}

TEST(SimulatedSource, ReadDoesNotAllocate) {
  for (const char* name : {"ia_avoid", "ib_walk", "ii_two_robots"}) {
    Scenario s = load_scenario(name);
    s.steps = 3000;
    const test::AllocationScope construction;
    SimulatedSource source(s, 1);
    EXPECT_GT(construction.allocations(), 0U);  // the counter is live: construction allocates
    hal::SampleFrame frame;
    const test::AllocationScope scope;
    while (source.read(frame) == hal::ReadStatus::ok) {
    }
    EXPECT_EQ(scope.allocations(), 0U) << name;
  }
}

TEST(SimulatedSource, FaultsAreInjectedAsConfigured) {
  Scenario sc = load_scenario("ia_faults");
  sc.steps = 4000;
  SimulatedSource sim(sc, 1);
  Scenario clean_sc = load_scenario("ia_avoid");
  clean_sc.steps = 4000;
  SimulatedSource clean(clean_sc, 1);
  hal::SampleFrame f, g;
  std::uint64_t missing = 0, differs = 0;
  for (int s = 0; s < 4000; ++s) {
    ASSERT_EQ(sim.read(f), hal::ReadStatus::ok);
    ASSERT_EQ(clean.read(g), hal::ReadStatus::ok);
    EXPECT_EQ(f.codes[3], static_cast<std::uint16_t>(std::lround(sc.light.ambient_codes)));
    EXPECT_EQ(f.codes[7], 3000);
    differs += f.codes[10] != g.codes[10] ? 1U : 0U;
    // Faults draw from their own stream: a healthy sensor reads what it reads without them.
    EXPECT_EQ(f.codes[0], g.codes[0]);
    missing += static_cast<std::uint64_t>(__builtin_popcountll(f.missing));
  }
  EXPECT_GT(differs, 3500U);  // 800 codes of noise on sensor 10
  const double rate = static_cast<double>(missing) / (4000.0 * 12.0);
  EXPECT_NEAR(rate, 0.05, 0.005);
  EXPECT_EQ(sim.stats().samples_missing, missing);
}

TEST(SimulatedSource, TimestampJitterMovesOnlyTheTimes) {
  Scenario sc = load_scenario("ia_faults");
  sc.steps = 4000;
  Scenario jittered_sc = sc;
  jittered_sc.faults.timestamp_jitter_us = 10000;
  SimulatedSource clean(sc, 2);
  SimulatedSource jittered(jittered_sc, 2);
  hal::SampleFrame f, g;
  std::int64_t lo = 0, hi = 0;
  std::uint64_t off = 0;
  for (std::uint64_t s = 0; s < 4000; ++s) {
    ASSERT_EQ(clean.read(f), hal::ReadStatus::ok);
    ASSERT_EQ(jittered.read(g), hal::ReadStatus::ok);
    ASSERT_EQ(f.t_us, s * 64000U);
    // Its own random stream: the codes and the lost samples are those without it.
    ASSERT_EQ(f.missing, g.missing) << s;
    for (std::size_t k = 0; k < 12; ++k) ASSERT_EQ(f.codes[k], g.codes[k]) << s;
    const std::int64_t d = static_cast<std::int64_t>(g.t_us) - static_cast<std::int64_t>(f.t_us);
    ASSERT_LE(d, 10000) << s;
    ASSERT_GE(d, s == 0 ? 0 : -10000) << s;  // never before 0
    lo = std::min(lo, d);
    hi = std::max(hi, d);
    off += d != 0 ? 1U : 0U;
  }
  EXPECT_LT(lo, -9900);  // uniform over the whole range
  EXPECT_GT(hi, 9900);
  EXPECT_GT(off, 3990U);
  SimulatedSource again(jittered_sc, 2);  // deterministic
  ASSERT_EQ(again.read(f), hal::ReadStatus::ok);
  ASSERT_EQ(again.read(f), hal::ReadStatus::ok);
  SimulatedSource first(jittered_sc, 2);
  ASSERT_EQ(first.read(g), hal::ReadStatus::ok);
  ASSERT_EQ(first.read(g), hal::ReadStatus::ok);
  EXPECT_EQ(f.t_us, g.t_us);
}

}  // namespace
}  // namespace bodyschema::host_sim
