// The bxCAN driver's register-free half: frames to and from the mailbox layout, the bit
// timing, and the interrupt-to-main-loop queue.
#include "hal/stm32f4/bxcan_codec.hpp"

#include <gtest/gtest.h>

#include <random>

namespace bodyschema::hal::stm32f4 {
namespace {

can::CanFrame frame(std::uint32_t id, std::uint8_t len, bool extended = false) {
  can::CanFrame f;
  f.id = id;
  f.len = len;
  if (extended) f.flags |= can::kExtended;
  for (std::uint8_t k = 0; k < len; ++k) f.data[k] = static_cast<std::uint8_t>(0x11 * (k + 1));
  return f;
}

TEST(BxcanCodec, StandardFrameLayout) {
  BxcanMailbox box;
  ASSERT_TRUE(to_tx_mailbox(frame(0x123, 6), box));
  EXPECT_EQ(box.ir, 0x123U << 21);        // STID [31:21], IDE = RTR = TXRQ = 0
  EXPECT_EQ(box.dtr, 6U);
  EXPECT_EQ(box.dlr, 0x44332211U);        // byte 0 in bits [7:0]
  EXPECT_EQ(box.dhr, 0x00006655U);
}

TEST(BxcanCodec, ExtendedAndRemoteFrameLayout) {
  BxcanMailbox box;
  ASSERT_TRUE(to_tx_mailbox(frame(0x1ABCDEF0, 8, true), box));
  EXPECT_EQ(box.ir, (0x1ABCDEF0U << 3) | bxcan_bits::kExtended);
  can::CanFrame rtr = frame(0x7FF, 0);
  rtr.flags |= can::kRemote;
  rtr.len = 4;
  ASSERT_TRUE(to_tx_mailbox(rtr, box));
  EXPECT_EQ(box.ir, (0x7FFU << 21) | bxcan_bits::kRemote);
  EXPECT_EQ(box.dtr, 4U);
  EXPECT_EQ(box.dlr, 0U);
}

TEST(BxcanCodec, RefusesWhatBxcanCannotSend) {
  BxcanMailbox box;
  EXPECT_FALSE(to_tx_mailbox(frame(0x800, 1), box));            // 12-bit standard id
  EXPECT_FALSE(to_tx_mailbox(frame(0x20000000, 1, true), box)); // 30-bit extended id
  can::CanFrame fd = frame(1, 8);
  fd.flags |= can::kFd;
  EXPECT_FALSE(to_tx_mailbox(fd, box));
  can::CanFrame err = frame(1, 8);
  err.flags |= can::kError;
  EXPECT_FALSE(to_tx_mailbox(err, box));
  can::CanFrame long_frame = frame(1, 8);
  long_frame.len = 12;
  EXPECT_FALSE(to_tx_mailbox(long_frame, box));
}

TEST(BxcanCodec, EveryClassicFrameRoundTrips) {
  std::mt19937 rng(2);
  for (int k = 0; k < 20000; ++k) {
    const bool extended = rng() % 2 == 0;
    can::CanFrame f = frame(extended ? rng() & can::kExtendedIdMask : rng() & can::kStandardIdMask,
                            static_cast<std::uint8_t>(rng() % 9), extended);
    for (std::size_t b = 0; b < f.len; ++b) f.data[b] = static_cast<std::uint8_t>(rng());
    if (rng() % 10 == 0) {
      f.flags |= can::kRemote;
      f.data = {};
    }
    if (f.len == 8 && rng() % 5 == 0) f.len8_dlc = static_cast<std::uint8_t>(9 + rng() % 7);
    BxcanMailbox box;
    ASSERT_TRUE(to_tx_mailbox(f, box));
    box.dtr |= (rng() & 0xFFFFU) << 16 | (rng() % 14) << 8;  // the receiver adds TIME and FMI
    const can::CanFrame back = from_rx_mailbox(box);
    ASSERT_EQ(back.id, f.id);
    ASSERT_EQ(back.flags, f.flags);
    ASSERT_EQ(back.len, f.len);
    ASSERT_EQ(back.len8_dlc, f.len8_dlc);
    ASSERT_EQ(back.data, f.data);
  }
}

TEST(BxcanCodec, BitTimingForTheNucleoClocks) {
  BitTiming t;
  ASSERT_TRUE(bit_timing_for(45'000'000, 500'000, 875, t));  // PCLK1 at 180 MHz
  EXPECT_EQ(45'000'000U / (t.prescaler * t.quanta()), 500'000U);
  EXPECT_EQ(45'000'000U % (t.prescaler * t.quanta()), 0U);
  EXPECT_NEAR(static_cast<double>(t.sample_point_permille), 875.0, 15.0);
  EXPECT_EQ(t.btr() & 0x3FFU, t.prescaler - 1);
  EXPECT_EQ((t.btr() >> 16) & 0xFU, t.seg1 - 1);
  EXPECT_EQ((t.btr() >> 20) & 0x7U, t.seg2 - 1);
  EXPECT_LE(t.sjw, 4U);
  for (const std::uint32_t rate : {1'000'000U, 250'000U, 125'000U, 100'000U, 50'000U, 20'000U, 10'000U}) {
    ASSERT_TRUE(bit_timing_for(45'000'000, rate, 875, t)) << rate;
    EXPECT_EQ(45'000'000ULL, std::uint64_t{rate} * t.prescaler * t.quanta()) << rate;
    EXPECT_GE(t.seg1, 1U);
    EXPECT_LE(t.seg1, 16U);
    EXPECT_GE(t.seg2, 1U);
    EXPECT_LE(t.seg2, 8U);
    EXPECT_GE(t.sample_point_permille, 750U) << rate;
  }
  ASSERT_TRUE(bit_timing_for(16'000'000, 500'000, 875, t));  // the HSI fallback
  EXPECT_EQ(t.prescaler * t.quanta(), 32U);
  EXPECT_FALSE(bit_timing_for(45'000'000, 0, 875, t));
  EXPECT_FALSE(bit_timing_for(45'000'000, 700'001, 875, t));  // no exact divider
}

TEST(FrameQueue, IsFirstInFirstOutAndCountsDrops) {
  FrameQueue<4> q;
  can::CanFrame out;
  EXPECT_FALSE(q.pop(out));
  for (std::uint32_t k = 0; k < 6; ++k) EXPECT_EQ(q.push(frame(k, 1)), k < 4);
  EXPECT_EQ(q.size(), 4U);
  EXPECT_EQ(q.dropped(), 2U);
  for (std::uint32_t k = 0; k < 4; ++k) {
    ASSERT_TRUE(q.pop(out));
    EXPECT_EQ(out.id, k);
  }
  EXPECT_FALSE(q.pop(out));
  // Indices keep running past the capacity (and would past 2^32).
  for (std::uint32_t k = 0; k < 1000; ++k) {
    ASSERT_TRUE(q.push(frame(k & 0x7FF, 0)));
    ASSERT_TRUE(q.pop(out));
    ASSERT_EQ(out.id, k & 0x7FF);
  }
}

}  // namespace
}  // namespace bodyschema::hal::stm32f4
