// The MCP3x08 model on its own, driven pin by pin as the datasheet draws it: null bit,
// MSB-first data, the LSB-first repeat, leading zeros before the start bit, differential
// pairs, and CS ending a conversion early.
#include "hal/gpiod/mcp3x08.hpp"

#include <gtest/gtest.h>

#include <vector>

namespace bodyschema::hal::gpiod::mcp3x08 {
namespace {

/// Clocks `din` bits into the model (mode 0) and returns DOUT read before each rising edge.
std::vector<int> transfer(Mcp3x08Model& m, const std::vector<int>& din) {
  std::vector<int> out;
  m.update(true, false, false);
  m.update(false, false, false);  // CS falls
  for (int d : din) {
    m.update(false, false, d != 0);
    out.push_back(m.dout());
    m.update(false, true, d != 0);   // rising: the device reads DIN
    m.update(false, false, d != 0);  // falling: the device drives DOUT
  }
  m.update(true, false, false);
  return out;
}

std::vector<int> command(int channel, bool single_ended, int total_clocks, int leading_zeros = 0) {
  std::vector<int> bits(static_cast<std::size_t>(leading_zeros), 0);
  for (int c = 1; c <= total_clocks; ++c) bits.push_back(command_bit(channel, single_ended, c));
  return bits;
}

TEST(Mcp3x08Model, NullBitThenMsbFirstThenLsbFirst) {
  Mcp3x08Model m(false);
  m.set_channel(5, 0x2C5);  // 10 1100 0101
  const std::vector<int> out = transfer(m, command(5, true, 17 + 9));
  for (int c = 1; c < kNullClock; ++c) EXPECT_EQ(out[static_cast<std::size_t>(c - 1)], Mcp3x08Model::kHighZ) << c;
  EXPECT_EQ(out[kNullClock - 1], 0);
  const std::vector<int> msb(out.begin() + kNullClock, out.begin() + kNullClock + 10);
  EXPECT_EQ(msb, (std::vector<int>{1, 0, 1, 1, 0, 0, 0, 1, 0, 1}));
  const std::vector<int> lsb(out.begin() + kNullClock + 10, out.end());
  EXPECT_EQ(lsb, (std::vector<int>{0, 1, 0, 0, 0, 1, 1, 0, 1}));  // B1 .. B9
  EXPECT_EQ(m.last_channel(), 5);
  EXPECT_EQ(m.conversions(), 1U);
}

TEST(Mcp3x08Model, LeadingZerosBeforeTheStartBitAreIgnored) {
  Mcp3x08Model m(true);
  m.set_channel(2, 0xABC);
  // The classic three-byte transfer: 0x06 | ch>>2, ch<<6, 0x00 = 5 zeros, start, SGL, D2 | D1, D0, ...
  const std::vector<int> out = transfer(m, command(2, true, 19, 5));
  int code = 0;
  for (std::size_t i = 5 + kNullClock; i < 5 + 19; ++i) code = (code << 1) | out[i];
  EXPECT_EQ(out[5 + kNullClock - 1], 0);
  EXPECT_EQ(code, 0xABC);
}

TEST(Mcp3x08Model, DifferentialPairsAndClamping) {
  Mcp3x08Model m(false);
  m.set_channel(2, 700);
  m.set_channel(3, 200);
  m.set_channel(0, 5000);  // above full scale: clamped to 1023
  auto read = [&](int channel, bool se) {
    const std::vector<int> out = transfer(m, command(channel, se, 17));
    int code = 0;
    for (std::size_t i = kNullClock; i < 17; ++i) code = (code << 1) | out[i];
    return code;
  };
  EXPECT_EQ(read(2, false), 500);  // CH2 = IN+, CH3 = IN-
  EXPECT_EQ(read(3, false), 0);    // CH3 = IN+, CH2 = IN-: negative reads 0
  EXPECT_FALSE(m.last_single_ended());
  EXPECT_EQ(read(0, true), 1023);
}

TEST(Mcp3x08Model, CsHighAbortsAndTheNextConversionStartsClean) {
  Mcp3x08Model m(false);
  m.set_channel(1, 0x155);
  std::vector<int> partial = command(6, true, 9);  // stopped mid-data
  (void)transfer(m, partial);
  const std::vector<int> out = transfer(m, command(1, true, 17));
  int code = 0;
  for (std::size_t i = kNullClock; i < 17; ++i) code = (code << 1) | out[i];
  EXPECT_EQ(code, 0x155);
  EXPECT_EQ(m.conversions(), 2U);
}

}  // namespace
}  // namespace bodyschema::hal::gpiod::mcp3x08
