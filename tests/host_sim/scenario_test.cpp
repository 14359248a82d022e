// Scenario files: the shipped ones load with the paper's parameters, and a malformed
// file gives an error naming the file, the line and the key.
#include "host_sim/method_config.hpp"
#include "host_sim/scenario.hpp"
#include "host_sim/simulated_source.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <fstream>
#include <sstream>
#include <string>

namespace bodyschema::host_sim {
namespace {

std::string read_text(const std::string& name) {
  std::ifstream in(std::string(HOST_SIM_SCENARIO_DIR) + "/" + name + ".toml");
  std::ostringstream text;
  text << in.rdbuf();
  return text.str();
}

// 1-based line of the first occurrence of `needle` in `text`.
std::uint32_t line_of(const std::string& text, const std::string& needle) {
  const std::size_t at = text.find(needle);
  return static_cast<std::uint32_t>(std::count(text.begin(), text.begin() + static_cast<long>(at), '\n') + 1);
}

std::string replaced(std::string text, const std::string& from, const std::string& to) {
  const std::size_t at = text.find(from);
  EXPECT_NE(at, std::string::npos) << from;
  if (at != std::string::npos) text.replace(at, from.size(), to);
  return text;
}

// Parses `text` and returns the error it must raise.
ScenarioError error_of(const std::string& text) {
  try {
    (void)parse_scenario(text, "edited.toml");
  } catch (const ScenarioError& e) {
    return e;
  }
  ADD_FAILURE() << "expected a ScenarioError";
  return ScenarioError("", 0, 0, "", "");
}

TEST(ScenarioFiles, AllFiveShipAndAreListed) {
  const std::vector<std::string> names = list_scenarios();
  for (const char* name : {"ia_rotate", "ia_random", "ia_avoid", "ib_walk", "ii_two_robots"}) {
    EXPECT_NE(std::find(names.begin(), names.end(), name), names.end()) << name;
    EXPECT_NO_THROW((void)load_scenario(name)) << name;
  }
}

// Partial data (issue 7): the rigid two-segment body with upward sensors, at a T that
// spans under half of it (the numbers its header explains).
TEST(ScenarioFiles, PartialPairIsARigidLongBodyBeyondItsLagRange) {
  const std::vector<std::string> names = list_scenarios();
  EXPECT_NE(std::find(names.begin(), names.end(), "partial_pair"), names.end());
  const Scenario s = load_scenario("partial_pair");
  EXPECT_EQ(s.robot, RobotType::khepera_pair);
  EXPECT_EQ(s.sensor_count(), 24);
  ASSERT_EQ(s.pair.phases.size(), 1U);
  EXPECT_EQ(s.pair.phases.front().coupling, Coupling::rigid);
  EXPECT_DOUBLE_EQ(s.khepera.sensor_tilt_rad, deg_to_rad(90.0));
  EXPECT_EQ(s.method.max_lag, 20);
  // Body length (two diameters) against what [-T, T] spans at the cruise speed.
  const double length_m = s.pair.joint_distance_m + 2.0 * s.khepera.radius_m;
  const double span_m = s.method.max_lag * s.motion.avoid.cruise_speed_mps * 1e-6 * s.step_us;
  EXPECT_GT(length_m, 2.0 * span_m);
  // One body: one cluster throughout.
  EXPECT_EQ(SimulatedSource(s, 1).partition_at(5000).cluster_count, 1U);
}

TEST(ScenarioFiles, ExperimentIaMatchesTable1) {
  for (const char* name : {"ia_rotate", "ia_random", "ia_avoid"}) {
    const Scenario s = load_scenario(name);
    EXPECT_EQ(s.name, name);
    EXPECT_EQ(s.step_us, 64000U);
    EXPECT_EQ(s.steps, 10000U);
    EXPECT_EQ(s.method.window, 60);
    EXPECT_EQ(s.method.max_lag, 90);
    EXPECT_EQ(s.method.every, 10);
    EXPECT_DOUBLE_EQ(s.method.learning_rate, 0.001);
    EXPECT_EQ(s.method.dims, 2);
    EXPECT_EQ(s.robot, RobotType::khepera);
    EXPECT_EQ(s.sensor_count(), 12);
    EXPECT_DOUBLE_EQ(s.khepera.radius_m, 0.0275);
    EXPECT_DOUBLE_EQ(s.arena_size_m, 1.0);
    EXPECT_DOUBLE_EQ(s.light.position_m.z(), 0.5);
  }
  EXPECT_EQ(load_scenario("ia_rotate").motion.mode, MotionMode::rotate);
  EXPECT_EQ(load_scenario("ia_random").motion.mode, MotionMode::random);
  const Scenario avoid = load_scenario("ia_avoid");
  EXPECT_EQ(avoid.motion.mode, MotionMode::avoid);
  EXPECT_GE(avoid.obstacles.size(), 3U);
}

TEST(ScenarioFiles, RotationIsOffCentreAndClearOfAliasing) {
  const Scenario s = load_scenario("ia_rotate");
  EXPECT_GT(s.motion.start_m.norm(), 0.05);
  const double omega = std::abs(s.motion.rotate.angular_speed_rad_s);
  const double period_samples = 2.0 * kPi / omega / (s.step_us * 1e-6);
  EXPECT_GT(period_samples, 2.0 * s.method.max_lag);  // one correlation peak in [-T, T]
}

TEST(ScenarioFiles, ExperimentIbMatchesTable1) {
  const Scenario s = load_scenario("ib_walk");
  EXPECT_EQ(s.step_us, 16000U);
  EXPECT_EQ(s.steps, 40000U);
  EXPECT_EQ(s.method.window, 80);
  EXPECT_EQ(s.method.max_lag, 200);
  EXPECT_EQ(s.method.dims, 3);
  EXPECT_EQ(s.robot, RobotType::quadruped);
  EXPECT_DOUBLE_EQ(s.arena_size_m, 2.0);
  EXPECT_DOUBLE_EQ(s.light.position_m.z(), 2.0);
  EXPECT_GE(s.sensor_count(), 8);
  EXPECT_LE(s.sensor_count(), 14);
  // One sensor straight down, under the jaw.
  const auto& d = s.quadruped.sensor_directions;
  EXPECT_EQ(std::count_if(d.begin(), d.end(), [](const Vec3& v) { return v.z() < -0.999; }), 1);
}

TEST(ScenarioFiles, ExperimentIiMatchesTable2) {
  const Scenario s = load_scenario("ii_two_robots");
  EXPECT_EQ(s.step_us, 64000U);
  EXPECT_EQ(s.steps, 150000U);
  EXPECT_EQ(s.method.window, 80);
  EXPECT_EQ(s.method.max_lag, 120);
  EXPECT_DOUBLE_EQ(s.method.learning_rate, 0.001);
  EXPECT_DOUBLE_EQ(s.method.epsilon, 0.1);
  EXPECT_EQ(s.robot, RobotType::khepera_pair);
  EXPECT_EQ(s.sensor_count(), 24);
  ASSERT_EQ(s.pair.phases.size(), 3U);
  EXPECT_EQ(s.pair.phases[0].coupling, Coupling::rigid);
  EXPECT_EQ(s.pair.phases[1].start_step, 50000U);
  EXPECT_EQ(s.pair.phases[1].coupling, Coupling::free);
  EXPECT_EQ(s.pair.phases[2].start_step, 100000U);
  EXPECT_EQ(s.pair.phases[2].coupling, Coupling::spring);
}

TEST(ScenarioFiles, LoadsByPathAsWellAsByName) {
  const Scenario by_path = load_scenario(std::string(HOST_SIM_SCENARIO_DIR) + "/ia_avoid.toml");
  EXPECT_EQ(by_path.name, "ia_avoid");
  EXPECT_NE(by_path.source.find("ia_avoid.toml"), std::string::npos);
}

TEST(ScenarioFiles, UnknownNameListsTheKnownOnes) {
  try {
    (void)load_scenario("ia_rotat");
    FAIL() << "expected a ScenarioError";
  } catch (const ScenarioError& e) {
    EXPECT_NE(std::string(e.what()).find("ia_rotat.toml"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("ia_rotate"), std::string::npos) << e.what();
  }
}

TEST(MalformedScenario, SyntaxErrorGivesFileAndLine) {
  const std::string text = replaced(read_text("ia_rotate"), "window = 60", "window = = 60");
  const ScenarioError e = error_of(text);
  EXPECT_EQ(e.file(), "edited.toml");
  EXPECT_EQ(e.line(), line_of(text, "window = = 60"));
  EXPECT_NE(std::string(e.what()).find("edited.toml:"), std::string::npos) << e.what();
}

TEST(MalformedScenario, WrongTypeNamesTheKeyAndLine) {
  const std::string text = replaced(read_text("ia_rotate"), "window = 60", "window = \"sixty\"");
  const ScenarioError e = error_of(text);
  EXPECT_EQ(e.key(), "method.window");
  EXPECT_EQ(e.line(), line_of(text, "window = \"sixty\""));
  EXPECT_NE(e.problem().find("integer"), std::string::npos) << e.what();
  EXPECT_NE(e.problem().find("sixty"), std::string::npos) << e.what();
}

TEST(MalformedScenario, OutOfRangeNamesTheKeyAndTheRange) {
  const ScenarioError e = error_of(replaced(read_text("ia_rotate"), "window = 60", "window = 1"));
  EXPECT_EQ(e.key(), "method.window");
  EXPECT_NE(e.problem().find("[2, 4096]"), std::string::npos) << e.what();

  const ScenarioError rate = error_of(
      replaced(read_text("ia_rotate"), "learning_rate = 0.001", "learning_rate = 1.5"));
  EXPECT_EQ(rate.key(), "method.learning_rate");
}

TEST(ScenarioFiles, FaultsAndMethodVariantAreRead) {
  const Scenario f = load_scenario("ia_faults");
  EXPECT_EQ(f.faults.dead, std::vector<std::uint16_t>{3});
  EXPECT_EQ(f.faults.stuck, std::vector<std::uint16_t>{7});
  EXPECT_EQ(f.faults.noisy, std::vector<std::uint16_t>{10});
  EXPECT_DOUBLE_EQ(f.faults.sample_loss, 0.05);
  EXPECT_FALSE(load_scenario("ia_avoid").faults.any());
  EXPECT_EQ(load_scenario("ia_avoid").method.variant, MethodVariant::robust);  // the default
  const Scenario paper =
      parse_scenario(replaced(read_text("ia_rotate"), "[method]", "[method]\nvariant = \"paper\""), "p.toml");
  EXPECT_EQ(paper.method.variant, MethodVariant::paper);
  EXPECT_EQ(paper.method.tdoa, TdoaVariant::by_variant);
  const Scenario tdoa =
      parse_scenario(replaced(read_text("ia_rotate"), "[method]", "[method]\ntdoa = \"paper\""), "t.toml");
  EXPECT_EQ(tdoa.method.variant, MethodVariant::robust);
  EXPECT_EQ(tdoa.method.tdoa, TdoaVariant::paper);
  EXPECT_EQ(tdoa.method.stress_iterations, -1);  // the variant's own
  const Scenario stress = parse_scenario(
      replaced(read_text("ia_rotate"), "[method]", "[method]\nstress_iterations = 3"), "s.toml");
  EXPECT_EQ(stress.method.stress_iterations, 3);
  EXPECT_EQ(estimator_config(stress.method, 12).stress_iterations, 3);
  EXPECT_EQ(estimator_config(tdoa.method, 12).stress_iterations, dsp::kStressSteps);
  EXPECT_EQ(estimator_config(paper.method, 12).stress_iterations, 0);
  EXPECT_TRUE(estimator_config(tdoa.method, 12).similarity_distances);
  EXPECT_FALSE(estimator_config(paper.method, 12).similarity_distances);
  const Scenario blend_off = parse_scenario(
      replaced(read_text("ia_rotate"), "[method]", "[method]\nsimilarity_distances = 0"), "s.toml");
  EXPECT_FALSE(estimator_config(blend_off.method, 12).similarity_distances);
  EXPECT_TRUE(estimator_config(tdoa.method, 12).two_link_merges);
  EXPECT_FALSE(estimator_config(paper.method, 12).two_link_merges);
  const Scenario single_link = parse_scenario(
      replaced(read_text("ia_rotate"), "[method]", "[method]\ntwo_link_merges = 0"), "s.toml");
  EXPECT_FALSE(estimator_config(single_link.method, 12).two_link_merges);
  EXPECT_TRUE(estimator_config(tdoa.method, 12).zero_lag_distances);
  EXPECT_FALSE(estimator_config(paper.method, 12).zero_lag_distances);
  const Scenario zero_lag_off = parse_scenario(
      replaced(read_text("ia_rotate"), "[method]", "[method]\nzero_lag_distances = 0"), "s.toml");
  EXPECT_FALSE(estimator_config(zero_lag_off.method, 12).zero_lag_distances);
  EXPECT_THROW(parse_scenario(replaced(read_text("ia_rotate"), "[method]", "[method]\nzero_lag_distances = 2"),
                              "s.toml"),
               ScenarioError);
  EXPECT_EQ(estimator_config(tdoa.method, 12).split_margin, dsp::kSplitMargin);
  EXPECT_EQ(estimator_config(paper.method, 12).split_margin, 0.0f);
  const Scenario margin = parse_scenario(
      replaced(read_text("ia_rotate"), "[method]", "[method]\nsplit_margin = 1.25"), "s.toml");
  EXPECT_EQ(estimator_config(margin.method, 12).split_margin, 1.25f);
  const Scenario margin_off = parse_scenario(
      replaced(read_text("ia_rotate"), "[method]", "[method]\nsplit_margin = 0"), "s.toml");
  EXPECT_EQ(estimator_config(margin_off.method, 12).split_margin, 0.0f);
  const ScenarioError e = error_of(replaced(read_text("ia_rotate"), "[method]", "[method]\nsplit_margin = 5"));
  EXPECT_EQ(e.key(), "method.split_margin") << e.what();
  EXPECT_EQ(estimator_config(paper.method, 12).similarity_lag_step, 1U);
  const Scenario coarse = parse_scenario(
      replaced(read_text("ia_rotate"), "[method]", "[method]\nsimilarity_lag_step = 4"), "s.toml");
  EXPECT_EQ(estimator_config(coarse.method, 12).similarity_lag_step, 4U);
  // Above T (ia_rotate's max_lag is 90): named, with its key.
  const ScenarioError step =
      error_of(replaced(read_text("ia_rotate"), "[method]", "[method]\nsimilarity_lag_step = 91"));
  EXPECT_EQ(step.key(), "method.similarity_lag_step") << step.what();
  const ScenarioError zero =
      error_of(replaced(read_text("ia_rotate"), "[method]", "[method]\nsimilarity_lag_step = 0"));
  EXPECT_EQ(zero.key(), "method.similarity_lag_step") << zero.what();
}

TEST(MalformedScenario, FaultOnASensorThatDoesNotExistIsNamed) {
  const ScenarioError e = error_of(replaced(read_text("ia_faults"), "dead = [3]", "dead = [12]"));
  EXPECT_EQ(e.key(), "faults");
  EXPECT_NE(e.problem().find("sensor 12 does not exist"), std::string::npos) << e.what();
  const ScenarioError loss = error_of(replaced(read_text("ia_faults"), "sample_loss = 0.05", "sample_loss = 1.5"));
  EXPECT_EQ(loss.key(), "faults.sample_loss");
  EXPECT_EQ(parse_scenario(replaced(read_text("ia_faults"), "sample_loss = 0.05", "timestamp_jitter_us = 5000"), "j.toml")
                .faults.timestamp_jitter_us,
            5000U);
  const ScenarioError jitter =
      error_of(replaced(read_text("ia_faults"), "sample_loss = 0.05", "timestamp_jitter_us = -1"));
  EXPECT_EQ(jitter.key(), "faults.timestamp_jitter_us");
  const ScenarioError variant =
      error_of(replaced(read_text("ia_rotate"), "[method]", "[method]\nvariant = \"fancy\""));
  EXPECT_EQ(variant.key(), "method.variant");
  EXPECT_NE(variant.problem().find("\"robust\", \"paper\""), std::string::npos) << variant.what();
  const ScenarioError tdoa =
      error_of(replaced(read_text("ia_rotate"), "[method]", "[method]\ntdoa = \"argmax\""));
  EXPECT_EQ(tdoa.key(), "method.tdoa");
  EXPECT_NE(tdoa.problem().find("\"paper\", \"confident\""), std::string::npos) << tdoa.what();
  const ScenarioError stress =
      error_of(replaced(read_text("ia_rotate"), "[method]", "[method]\nstress_iterations = 300"));
  EXPECT_EQ(stress.key(), "method.stress_iterations");
  const ScenarioError blend =
      error_of(replaced(read_text("ia_rotate"), "[method]", "[method]\nsimilarity_distances = 2"));
  EXPECT_EQ(blend.key(), "method.similarity_distances");
}

TEST(MalformedScenario, MissingKeyIsNamed) {
  const ScenarioError e = error_of(replaced(read_text("ia_rotate"), "max_lag = 90", ""));
  EXPECT_EQ(e.key(), "method.max_lag");
  EXPECT_NE(e.problem().find("missing"), std::string::npos) << e.what();
}

TEST(MalformedScenario, MisspeltKeyIsRejectedNotIgnored) {
  const std::string text = replaced(read_text("ia_rotate"), "every = 10", "evry = 10");
  const ScenarioError e = error_of(text);
  EXPECT_EQ(e.key(), "method.evry");
  EXPECT_EQ(e.line(), line_of(text, "evry = 10"));
  EXPECT_NE(e.problem().find("unknown key"), std::string::npos) << e.what();
  EXPECT_NE(e.problem().find("every"), std::string::npos) << e.what();
}

TEST(MalformedScenario, BadChoiceListsTheChoices) {
  const ScenarioError e = error_of(replaced(read_text("ia_rotate"), "mode = \"rotate\"", "mode = \"spin\""));
  EXPECT_EQ(e.key(), "motion.mode");
  EXPECT_NE(e.problem().find("\"avoid\""), std::string::npos) << e.what();
}

TEST(MalformedScenario, WrongArrayLengthIsNamed) {
  const ScenarioError e = error_of(
      replaced(read_text("ia_rotate"), "position_m = [0.0, 0.0, 0.5]", "position_m = [0.0, 0.5]"));
  EXPECT_EQ(e.key(), "light.position_m");
  EXPECT_NE(e.problem().find("3 numbers"), std::string::npos) << e.what();
}

TEST(MalformedScenario, CrossFieldRulesNameTheKey) {
  // A quadruped cannot "rotate".
  EXPECT_EQ(error_of(replaced(read_text("ib_walk"), "mode = \"walk\"", "mode = \"rotate\"\nangular_speed_rad_s = 0.5"))
                .key(),
            "motion.mode");
  // Phases out of order.
  EXPECT_EQ(error_of(replaced(read_text("ii_two_robots"), "start_step = 100000", "start_step = 40000")).key(),
            "pair.phases[2].start_step");
  // Rigid again after a release.
  EXPECT_EQ(error_of(replaced(read_text("ii_two_robots"), "start_step = 100000, coupling = \"spring\"",
                              "start_step = 100000, coupling = \"rigid\""))
                .key(),
            "pair.phases[2].coupling");
  // More sensors than a frame holds.
  EXPECT_EQ(error_of(replaced(read_text("ii_two_robots"), "sensor_count = 12", "sensor_count = 40")).key(),
            "robot.sensor_count");
  // Starting inside a box.
  EXPECT_EQ(error_of(replaced(read_text("ia_avoid"), "start_m = [0.0, -0.15]", "start_m = [0.25, 0.15]")).key(),
            "motion.start_m");
}

TEST(ScenarioInCode, DefaultsAreValidAndValidateCatchesNonsense) {
  Scenario s;
  EXPECT_NO_THROW(validate(s));
  EXPECT_EQ(s.sensor_count(), 12);
  s.method.dims = 4;
  EXPECT_THROW(validate(s), ScenarioError);
}

TEST(SphereLayout, NamedLayoutsAreUnitVectorsWithOneUnderTheJaw) {
  for (const char* name : {"icosahedron", "cube", "octahedron"}) {
    const std::vector<Vec3> d = sphere_layout(name);
    ASSERT_FALSE(d.empty()) << name;
    Vec3 sum = Vec3::Zero();
    for (const Vec3& v : d) {
      EXPECT_NEAR(v.norm(), 1.0, 1e-12) << name;
      sum += v;
    }
    EXPECT_NEAR(sum.norm(), 0.0, 1e-12) << name;  // symmetric: centred on the head
    EXPECT_NEAR(d.back().z(), -1.0, 1e-12) << name;
    EXPECT_NEAR(d.front().z(), 1.0, 1e-12) << name;
  }
  EXPECT_EQ(sphere_layout("icosahedron").size(), 12U);
  EXPECT_EQ(sphere_layout("cube").size(), 8U);
  EXPECT_EQ(sphere_layout("octahedron").size(), 6U);
  EXPECT_TRUE(sphere_layout("dodecahedron").empty());
}

}  // namespace
}  // namespace bodyschema::host_sim
