// candump -l lines: every form can-utils writes, the errors, and round trips.
#include "hal/candump/candump_line.hpp"

#include <gtest/gtest.h>

#include <random>
#include <string>

namespace bodyschema::hal::candump {
namespace {

Record parse_ok(const std::string& line) {
  Record r;
  EXPECT_EQ(parse_line(line, r), LineStatus::ok) << line;
  return r;
}

std::string format(const Record& r) {
  char buf[kMaxFormattedLine + 1];
  const std::size_t n = format_line(r, buf, sizeof buf);
  return std::string(buf, n);
}

TEST(CandumpLine, ClassicStandardFrame) {
  const Record r = parse_ok("(1436509052.249713) vcan0 123#DEADBEEF\n");
  EXPECT_EQ(r.t_us, 1436509052249713ULL);
  EXPECT_STREQ(r.iface, "vcan0");
  EXPECT_EQ(r.frame.id, 0x123U);
  EXPECT_EQ(r.frame.flags, 0);
  EXPECT_EQ(r.frame.len, 4);
  EXPECT_EQ(r.frame.data[0], 0xDE);
  EXPECT_EQ(r.frame.data[3], 0xEF);
  EXPECT_EQ(format(r), "(1436509052.249713) vcan0 123#DEADBEEF\n");
}

TEST(CandumpLine, ExtendedRemoteErrorAndFdFrames) {
  Record r = parse_ok("(0000000001.000001) can1 1F334455#1122334455667788");
  EXPECT_TRUE(r.frame.extended());
  EXPECT_EQ(r.frame.id, 0x1F334455U);
  EXPECT_EQ(r.frame.len, 8);
  EXPECT_EQ(format(r), "(0000000001.000001) can1 1F334455#1122334455667788\n");

  r = parse_ok("(0000000001.000001) can0 123#R");
  EXPECT_TRUE(r.frame.remote());
  EXPECT_EQ(r.frame.len, 0);
  r = parse_ok("(0000000001.000001) can0 00000123#R3");
  EXPECT_TRUE(r.frame.remote() && r.frame.extended());
  EXPECT_EQ(r.frame.len, 3);
  EXPECT_EQ(format(r), "(0000000001.000001) can0 00000123#R3\n");

  r = parse_ok("(0000000001.000001) can0 20000080#0000000000000000");
  EXPECT_TRUE(r.frame.error());
  EXPECT_EQ(r.frame.id, 0x80U);
  EXPECT_EQ(format(r), "(0000000001.000001) can0 20000080#0000000000000000\n");

  r = parse_ok("(0000000001.000001) vcan0 213##311223344");
  EXPECT_TRUE(r.frame.fd());
  EXPECT_EQ(r.frame.flags & (can::kBrs | can::kEsi), can::kBrs | can::kEsi);
  EXPECT_EQ(r.frame.len, 4);
  EXPECT_EQ(format(r), "(0000000001.000001) vcan0 213##311223344\n");
  r = parse_ok("(0000000001.000001) vcan0 180##5" + std::string(2 * 20, 'A'));  // flags with FDF (newer kernels)
  EXPECT_EQ(r.frame.len, 20);
  r = parse_ok("(0000000001.000001) vcan0 5AA#");
  EXPECT_EQ(r.frame.len, 0);
  r = parse_ok("(0000000001.000001) vcan0 5A1#11.2233.44556677.88");
  EXPECT_EQ(r.frame.len, 8);
  EXPECT_EQ(r.frame.data[7], 0x88);
  r = parse_ok("(0000000001.000001) vcan0 123#1122334455667788_C");
  EXPECT_EQ(r.frame.len8_dlc, 12);
  EXPECT_EQ(format(r), "(0000000001.000001) vcan0 123#1122334455667788_C\n");
  r = parse_ok("(0000000001.000001) vcan0 123#11 R");  // candump -x direction
  EXPECT_EQ(r.frame.len, 1);
}

TEST(CandumpLine, Errors) {
  Record r;
  EXPECT_EQ(parse_line("", r), LineStatus::blank);
  EXPECT_EQ(parse_line("   \r\n", r), LineStatus::blank);
  EXPECT_EQ(parse_line("# a comment", r), LineStatus::blank);
  EXPECT_EQ(parse_line("1436509052.249713 vcan0 123#00", r), LineStatus::bad_timestamp);
  EXPECT_EQ(parse_line("(1436509052) vcan0 123#00", r), LineStatus::bad_timestamp);
  EXPECT_EQ(parse_line("(1.2)vcan0 123#00", r), LineStatus::bad_interface);
  EXPECT_EQ(parse_line("(1.2) averyveryverylongname 123#00", r), LineStatus::bad_interface);
  EXPECT_EQ(parse_line(std::string("(1.5) \0\0v 213##31778", 20), r), LineStatus::bad_interface);  // found by the fuzzer
  EXPECT_EQ(parse_line("(1.2) vcan0", r), LineStatus::bad_id);
  EXPECT_EQ(parse_line("(1.2) vcan0 12#00", r), LineStatus::bad_id);
  EXPECT_EQ(parse_line("(1.2) vcan0 800#00", r), LineStatus::bad_id);
  EXPECT_EQ(parse_line("(1.2) vcan0 123456789#00", r), LineStatus::bad_id);
  EXPECT_EQ(parse_line("(1.2) vcan0 40000000#00", r), LineStatus::bad_id);
  EXPECT_EQ(parse_line("(1.2) vcan0 123#0", r), LineStatus::bad_data);
  EXPECT_EQ(parse_line("(1.2) vcan0 123#0G", r), LineStatus::bad_data);
  EXPECT_EQ(parse_line("(1.2) vcan0 123#001122334455667788", r), LineStatus::bad_data);
  EXPECT_EQ(parse_line("(1.2) vcan0 123##1" + std::string(26, '0'), r), LineStatus::bad_data);  // 13 bytes
  EXPECT_EQ(parse_line("(1.2) vcan0 123#1122_C", r), LineStatus::bad_data);
  EXPECT_EQ(parse_line("(1.2) vcan0 123#00 extra", r), LineStatus::bad_trailer);
  EXPECT_EQ(parse_line("(1.2) vcan0 123###00", r), LineStatus::unsupported);
  EXPECT_STRNE(to_string(LineStatus::bad_data), "unknown");
}

TEST(CandumpLine, FractionsOfOtherLengthsAreMicroseconds) {
  EXPECT_EQ(parse_ok("(12.5) vcan0 123#").t_us, 12'500'000ULL);
  EXPECT_EQ(parse_ok("(12.123456789) vcan0 123#").t_us, 12'123'456ULL);
}

TEST(CandumpLine, FormatRefusesASmallBuffer) {
  Record r;
  char buf[16];
  EXPECT_EQ(format_line(r, buf, sizeof buf), 0U);
}

// Property: format then parse gives the record back, for random valid records.
TEST(CandumpLineProperty, FormatParseRoundTrip) {
  std::mt19937_64 rng(3);
  const std::size_t fd_lengths[] = {0, 1, 5, 8, 12, 16, 20, 24, 32, 48, 64};
  for (int i = 0; i < 20000; ++i) {
    Record r;
    r.t_us = rng() % 10'000'000'000'000'000ULL;
    const char* names[] = {"vcan0", "can1", "slcan0", "a234567890abcde"};
    std::snprintf(r.iface, sizeof r.iface, "%s", names[rng() % 4]);
    can::CanFrame& f = r.frame;
    switch (rng() % 5) {
      case 0: f.flags = 0; f.id = rng() % 0x800; f.len = static_cast<std::uint8_t>(rng() % 9); break;
      case 1: f.flags = can::kExtended; f.id = rng() % 0x20000000; f.len = static_cast<std::uint8_t>(rng() % 9); break;
      case 2: f.flags = static_cast<std::uint8_t>(can::kFd | (rng() % 2 ? can::kBrs : 0) | (rng() % 2 ? can::kEsi : 0));
              f.id = rng() % 0x800; f.len = static_cast<std::uint8_t>(fd_lengths[rng() % 11]); break;
      case 3: f.flags = can::kRemote; f.id = rng() % 0x800; f.len = static_cast<std::uint8_t>(rng() % 9); break;
      default: f.flags = can::kError; f.id = rng() % 0x20000000; f.len = 8; break;
    }
    if (!f.remote()) for (std::size_t b = 0; b < f.len; ++b) f.data[b] = static_cast<std::uint8_t>(rng());
    if (!f.fd() && !f.error() && f.len == 8 && rng() % 4 == 0) f.len8_dlc = static_cast<std::uint8_t>(9 + rng() % 7);
    const std::string line = format(r);
    Record back;
    ASSERT_EQ(parse_line(line, back), LineStatus::ok) << line;
    ASSERT_EQ(back.t_us, r.t_us) << line;
    ASSERT_STREQ(back.iface, r.iface);
    ASSERT_EQ(back.frame.id, f.id) << line;
    ASSERT_EQ(back.frame.flags, f.flags) << line;
    ASSERT_EQ(back.frame.len, f.len) << line;
    ASSERT_EQ(back.frame.len8_dlc, f.len8_dlc) << line;
    ASSERT_EQ(back.frame.data, f.data) << line;
  }
}

}  // namespace
}  // namespace bodyschema::hal::candump
