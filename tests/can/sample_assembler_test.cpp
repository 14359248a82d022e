// SampleAssembler: instants from sample frames, with loss, wrap, reordering and junk.
#include "hal/can_protocol/sample_assembler.hpp"

#include <gtest/gtest.h>

#include <random>
#include <vector>

#include "hal/can_protocol/sample_codec.hpp"

namespace bodyschema::hal::can {
namespace {

std::uint16_t code_of(std::uint64_t instant, std::size_t sensor) {
  return static_cast<std::uint16_t>((instant * 37 + sensor * 101) % 4096);
}

CanFrame frame_of(const CanMap& m, std::size_t f, std::uint64_t instant) {
  std::uint16_t codes[kMaxMapSensors];
  for (std::size_t k = 0; k < m.sensor_count; ++k) codes[k] = code_of(instant, k);
  CanFrame out;
  encode_sample_frame(m.frames[f], static_cast<std::uint8_t>(instant & 0xFF), codes, out);
  return out;
}

struct Harness {
  CanMap map;
  SampleAssembler a;
  std::vector<SampleFrame> out;
  explicit Harness(const CanMap& m) : map(m) { a.reset(map); }
  Verdict push(const CanFrame& f, std::uint64_t t = kNoTime) {
    const Verdict v = a.push(f, t);
    SampleFrame s;
    while (a.pop(s)) out.push_back(s);
    return v;
  }
  void send(std::uint64_t instant, std::uint64_t t = kNoTime, std::uint64_t skip_mask = 0) {
    for (std::size_t f = 0; f < map.frame_count; ++f) {
      if (((skip_mask >> f) & 1U) == 0) push(frame_of(map, f, instant), t);
    }
  }
  void flush() {
    a.flush();
    SampleFrame s;
    while (a.pop(s)) out.push_back(s);
  }
};

TEST(SampleAssembler, CompleteInstantsComeOutAsTheirLastFrameArrives) {
  Harness h(default_map(12, false, 0, 1000));
  h.send(0, 5000);
  ASSERT_EQ(h.out.size(), 1U);
  h.send(1, 6000);
  h.send(2, 7000);
  ASSERT_EQ(h.out.size(), 3U);
  for (std::size_t i = 0; i < 3; ++i) {
    EXPECT_EQ(h.out[i].missing, 0U);
    EXPECT_EQ(h.out[i].sensor_count, 12);
    EXPECT_EQ(h.out[i].t_us, 5000 + 1000 * i);
    for (std::size_t k = 0; k < 12; ++k) EXPECT_EQ(h.out[i].codes[k], code_of(i, k));
  }
  EXPECT_EQ(h.a.stats().frames_received, 9U);
  EXPECT_EQ(h.a.stats().frames_lost, 0U);
  EXPECT_EQ(h.a.stats().gaps, 0U);
}

TEST(SampleAssembler, ALostFrameMarksItsSensorsMissingWhenTheNextInstantBegins) {
  Harness h(default_map(12, false));
  h.send(0);
  h.send(1, kNoTime, 0b010);  // frame 1 (sensors 4-7) lost
  EXPECT_EQ(h.out.size(), 1U);
  h.send(2);
  ASSERT_EQ(h.out.size(), 3U);
  EXPECT_EQ(h.out[1].missing, 0xF0U);
  EXPECT_EQ(h.out[1].codes[8], code_of(1, 8));
  EXPECT_EQ(h.out[2].missing, 0U);
  EXPECT_EQ(h.a.stats().frames_lost, 1U);
  EXPECT_EQ(h.a.stats().instants_partial, 1U);
  EXPECT_EQ(h.a.stats().samples_missing, 4U);
  EXPECT_EQ(h.a.stats().gaps, 1U);
}

TEST(SampleAssembler, LostInstantsAreDeliveredNotJoined) {
  Harness h(default_map(8, false, 0, 1000));
  h.send(0, 0);
  h.send(6, 6000);
  ASSERT_EQ(h.out.size(), 7U);
  for (std::size_t i = 1; i < 6; ++i) {
    EXPECT_EQ(h.out[i].missing, 0xFFU);
    EXPECT_EQ(h.out[i].t_us, 1000 * i);
  }
  EXPECT_EQ(h.out[6].missing, 0U);
  EXPECT_EQ(h.out[6].t_us, 6000U);
  EXPECT_EQ(h.a.stats().instants_lost, 5U);
  EXPECT_EQ(h.a.stats().frames_lost, 10U);
  EXPECT_EQ(h.a.stats().gaps, 1U);
}

TEST(SampleAssembler, TheCounterWrapsAt256) {
  Harness h(default_map(4, false));
  for (std::uint64_t i = 0; i < 600; ++i) h.send(i);
  EXPECT_EQ(h.out.size(), 600U);
  EXPECT_EQ(h.a.stats().frames_lost, 0U);
  EXPECT_EQ(h.out[599].codes[3], code_of(599, 3));
}

TEST(SampleAssembler, ReceiveTimesTellAnOutageLongerThanTheCounter) {
  // 300 instants lost: the counter alone says 44; the times say 300.
  Harness h(default_map(4, false, 0, 0));
  std::uint64_t t = 1'000'000;
  for (std::uint64_t i = 0; i < 50; ++i) h.send(i, t + i * 2000 + (i % 3) * 150);  // jittered, period measured
  h.send(350, t + 350 * 2000);
  EXPECT_EQ(h.out.size(), 351U);
  EXPECT_EQ(h.a.stats().instants_lost, 300U);
  EXPECT_EQ(h.out.back().codes[0], code_of(350, 0));
  EXPECT_NEAR(static_cast<double>(h.a.period_us()), 2000.0, 20.0);

  Harness no_time(default_map(4, false));
  for (std::uint64_t i = 0; i < 50; ++i) no_time.send(i);
  no_time.send(350);
  EXPECT_EQ(no_time.a.stats().instants_lost, 44U);  // all a counter can say
}

TEST(SampleAssembler, ABurstAfterASenderStallIsNotTakenForAnOutage) {
  // The sender stalls for 100 periods, then sends what it had: times are compressed.
  Harness h(default_map(4, false, 0, 0));
  for (std::uint64_t i = 0; i < 100; ++i) h.send(i, i * 1000);
  h.send(100, 200'000);
  h.send(101, 200'100);
  EXPECT_EQ(h.out.size(), 102U);
  EXPECT_EQ(h.a.stats().instants_lost, 0U);
}

TEST(SampleAssembler, LateAndDuplicateFramesAreRejected) {
  Harness h(default_map(8, false));
  h.send(10);
  h.push(frame_of(h.map, 0, 11));
  EXPECT_EQ(h.push(frame_of(h.map, 0, 11)), Verdict::duplicate);
  EXPECT_EQ(h.push(frame_of(h.map, 1, 10)), Verdict::late);  // instant 10 is out already
  EXPECT_EQ(h.push(frame_of(h.map, 1, 5)), Verdict::late);
  h.push(frame_of(h.map, 1, 11));
  EXPECT_EQ(h.out.size(), 2U);
  EXPECT_EQ(h.out[1].missing, 0U);
  EXPECT_EQ(h.a.stats().late, 2U);
  EXPECT_EQ(h.a.stats().duplicates, 1U);
}

TEST(SampleAssembler, MalformedAndUnknownFramesChangeNothing) {
  Harness h(default_map(8, false));
  h.send(0);
  CanFrame bad = frame_of(h.map, 0, 1);
  bad.len = 6;
  EXPECT_EQ(h.push(bad), Verdict::malformed);
  CanFrame fd = frame_of(h.map, 0, 1);
  fd.flags = kFd;
  EXPECT_EQ(h.push(fd), Verdict::malformed);
  CanFrame other = frame_of(h.map, 0, 1);
  other.id = 0x300;
  EXPECT_EQ(h.push(other), Verdict::unknown_id);
  CanFrame ext = frame_of(h.map, 0, 1);
  ext.flags = kExtended;
  EXPECT_EQ(h.push(ext), Verdict::unknown_id);
  CanFrame err;
  err.flags = kError;
  EXPECT_EQ(h.push(err), Verdict::not_data);
  h.send(1);
  EXPECT_EQ(h.out.size(), 2U);
  EXPECT_EQ(h.out[1].missing, 0U);
  EXPECT_EQ(h.a.stats().malformed, 2U);
  EXPECT_EQ(h.a.stats().unknown_id, 2U);
}

TEST(SampleAssembler, FlushDecidesTheOpenInstant) {
  Harness h(default_map(8, false));
  h.send(0);
  h.push(frame_of(h.map, 1, 1));
  EXPECT_TRUE(h.a.assembling());
  h.flush();
  ASSERT_EQ(h.out.size(), 2U);
  EXPECT_EQ(h.out[1].missing, 0x0FU);
  h.flush();
  EXPECT_EQ(h.out.size(), 2U);
}

TEST(SampleAssembler, CanFdFramesCarryManySensors) {
  Harness h(default_map(64, true));
  ASSERT_EQ(h.map.frame_count, 2);
  h.send(0);
  h.send(1, kNoTime, 0b10);
  h.send(2);
  ASSERT_EQ(h.out.size(), 3U);
  EXPECT_EQ(h.out[0].codes[63], code_of(0, 63));
  EXPECT_EQ(h.out[1].missing, ~std::uint64_t{0} << 42);
}

TEST(SampleAssembler, PushWhileAnInstantWaitsIsRefused) {
  CanMap m = default_map(4, false);
  SampleAssembler a;
  a.reset(m);
  EXPECT_EQ(a.push(frame_of(m, 0, 0), kNoTime), Verdict::accepted);
  EXPECT_TRUE(a.ready());
  EXPECT_EQ(a.push(frame_of(m, 0, 1), kNoTime), Verdict::busy);
}

// Property: against the obvious reference (what was sent, minus what was lost), over
// random loss with and without receive times.
TEST(SampleAssemblerProperty, RandomLossMatchesTheReference) {
  std::mt19937_64 rng(7);
  for (int trial = 0; trial < 40; ++trial) {
    const bool timed = trial % 2 == 0;
    const auto n = static_cast<std::uint16_t>(1 + rng() % 30);
    Harness h(default_map(n, trial % 4 == 1, 0, 0));
    const std::size_t frames = h.map.frame_count;
    const std::uint64_t instants = 2000;
    std::vector<std::uint64_t> lost(instants, 0);
    // Bursts of whole instants (up to 600 with times, up to 200 without) and single frames.
    std::uint64_t i = 0;
    while (i < instants) {
      if (i > 20 && i + 1 < instants && rng() % 200 == 0) {
        const std::uint64_t len = 1 + rng() % (timed ? 600 : 200);
        for (std::uint64_t k = i; k < std::min(instants - 1, i + len); ++k) lost[k] = ~std::uint64_t{0};
        i += len;
        continue;
      }
      for (std::size_t f = 0; f < frames; ++f)
        if (rng() % 25 == 0) lost[i] |= std::uint64_t{1} << f;
      ++i;
    }
    lost[0] = 0;
    lost[instants - 1] = 0;
    for (std::uint64_t k = 0; k < instants; ++k) {
      const std::uint64_t t = timed ? 10'000 + k * 1000 + rng() % 300 : kNoTime;
      h.send(k, t, lost[k]);
    }
    h.flush();
    ASSERT_EQ(h.out.size(), instants) << "trial " << trial;
    std::uint64_t frames_lost = 0;
    for (std::uint64_t k = 0; k < instants; ++k) {
      std::uint64_t missing = 0;
      for (std::size_t f = 0; f < frames; ++f) {
        if ((lost[k] >> f) & 1U) {
          ++frames_lost;
          for (std::size_t c = 0; c < h.map.frames[f].channels; ++c) missing |= std::uint64_t{1} << h.map.frames[f].sensor[c];
        }
      }
      ASSERT_EQ(h.out[k].missing, missing) << "trial " << trial << " instant " << k;
      for (std::size_t s = 0; s < n; ++s) {
        if (((missing >> s) & 1U) == 0) {
          ASSERT_EQ(h.out[k].codes[s], code_of(k, s));
        }
      }
    }
    EXPECT_EQ(h.a.stats().frames_lost, frames_lost);
  }
}

}  // namespace
}  // namespace bodyschema::hal::can
