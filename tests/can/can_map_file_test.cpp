// CAN maps from TOML, and the DBC file: the committed one is what the code generates.
#include "hal/can_protocol/can_map_file.hpp"

#include <gtest/gtest.h>

#include <fstream>
#include <sstream>

namespace bodyschema::hal::can {
namespace {

TEST(CanMapFile, ExplicitFrames) {
  CanMap m;
  std::string err;
  ASSERT_TRUE(parse_can_map(R"(
sensors = 6
sample_period_us = 64000
schema_base_id = 0x600
[[frame]]
id = 0x120
sensors = [5, 4, 3, 2]
[[frame]]
id = 0x18FF0001
extended = true
sensors = [1, 0]
)", "robot.toml", m, err)) << err;
  EXPECT_EQ(m.sensor_count, 6);
  EXPECT_EQ(m.sample_period_us, 64000U);
  EXPECT_EQ(m.schema_base_id, 0x600U);
  ASSERT_EQ(m.frame_count, 2);
  EXPECT_EQ(m.frames[0].sensor[0], 5);
  EXPECT_EQ(m.frames[1].id, 0x18FF0001U);
  EXPECT_EQ(m.frames[1].flags, kExtended);
  EXPECT_EQ(m.frames[1].payload_len(), 4);
}

TEST(CanMapFile, Layouts) {
  CanMap m;
  std::string err;
  ASSERT_TRUE(parse_can_map("sensors = 24\nlayout = \"fd\"\n", "x", m, err)) << err;
  EXPECT_EQ(m.frame_count, 1);
  EXPECT_EQ(m.frames[0].id, kDefaultFdBaseId);
  ASSERT_TRUE(parse_can_map("sensors = 9\nbase_id = 0x200\n", "x", m, err)) << err;
  EXPECT_EQ(m.frame_count, 3);
  EXPECT_EQ(m.frames[2].id, 0x202U);
}

TEST(CanMapFile, ErrorsNameTheFileTheLineAndTheProblem) {
  CanMap m;
  std::string err;
  EXPECT_FALSE(parse_can_map("sensors = 4\nsensor_count = 3\n", "r.toml", m, err));
  EXPECT_EQ(err, "r.toml:2: unknown key 'sensor_count'");
  EXPECT_FALSE(parse_can_map("layout = \"fd\"\n", "r.toml", m, err));
  EXPECT_NE(err.find("'sensors'"), std::string::npos);
  EXPECT_FALSE(parse_can_map("sensors = 4\n[[frame]]\nid = 0x100\nsensors = [0, 1, 2, 9]\n", "r.toml", m, err));
  EXPECT_NE(err.find("r.toml:4: sensor index"), std::string::npos) << err;
  EXPECT_FALSE(parse_can_map("sensors = 4\n[[frame]]\nid = 0x100\nsensors = [0, 1]\n", "r.toml", m, err));
  EXPECT_NE(err.find("carried by no frame"), std::string::npos) << err;
  EXPECT_FALSE(parse_can_map("sensors = 4\n[[frame]]\nid = 0x100\nsensors = [0, 1, 2, 3, 0]\n", "r.toml", m, err));
  EXPECT_NE(err.find("1-4 sensor"), std::string::npos) << err;
  EXPECT_FALSE(parse_can_map("sensors = [", "r.toml", m, err));
  EXPECT_NE(err.find("r.toml:1"), std::string::npos) << err;
  EXPECT_FALSE(load_can_map("/nonexistent.toml", m, err));
  EXPECT_NE(err.find("cannot open"), std::string::npos);
}

TEST(Dbc, TheCommittedFileIsTheGeneratedOne) {
  const std::string generated = default_dbc_text();
  if (std::getenv("CAN_UPDATE_DBC") != nullptr) {
    std::ofstream(BODYSCHEMA_DBC_FILE) << generated;
    GTEST_SKIP() << "rewrote " << BODYSCHEMA_DBC_FILE;
  }
  std::ifstream in(BODYSCHEMA_DBC_FILE);
  ASSERT_TRUE(in) << BODYSCHEMA_DBC_FILE;
  std::stringstream ss;
  ss << in.rdbuf();
  EXPECT_EQ(ss.str(), generated) << "regenerate with CAN_UPDATE_DBC=1 after an intended protocol change";
}

TEST(Dbc, DescribesEveryFrameOfAMap) {
  const CanMap m = default_map(12, false);
  const std::string d = dbc_text(m);
  EXPECT_NE(d.find("BO_ 256 Samples_100: 7 SensorNode"), std::string::npos);
  EXPECT_NE(d.find("BO_ 258 Samples_102: 7 SensorNode"), std::string::npos);
  EXPECT_EQ(d.find("BO_ 259 "), std::string::npos);
  EXPECT_NE(d.find(" SG_ Sensor11 : 44|12@1+"), std::string::npos);
  EXPECT_NE(d.find("BO_ 1296 BS_Position: 8 BodySchema"), std::string::npos);
  const std::string fd = dbc_text(default_map(12, true));
  EXPECT_NE(fd.find("BO_ 384 Samples_180: 20 SensorNode"), std::string::npos);
  EXPECT_NE(fd.find("BA_ \"VFrameFormat\" BO_ 384 14;"), std::string::npos);
}

}  // namespace
}  // namespace bodyschema::hal::can
