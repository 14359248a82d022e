// CandumpReplaySource and CandumpRecordingSource: recordings through the estimator's
// SampleSource interface, with their errors and gaps.
#include "hal/candump/candump_replay_source.hpp"

#include <gtest/gtest.h>

#include <fstream>
#include <string>
#include <unistd.h>

#include "hal/candump/candump_recording_source.hpp"
#include "hal/candump/candump_schema_sink.hpp"

namespace bodyschema::hal::candump {
namespace {

class TempFile {
 public:
  explicit TempFile(const std::string& text = "") {
    char name[] = "/tmp/bodyschema_candump_XXXXXX";
    const int fd = mkstemp(name);
    path_ = name;
    close(fd);
    std::ofstream(path_) << text;
  }
  ~TempFile() { std::remove(path_.c_str()); }
  const std::string& path() const { return path_; }

 private:
  std::string path_;
};

/// A finite synthetic source: instant i, sensor k has code (i * 13 + k * 7) % 4096.
class Ramp final : public SampleSource {
 public:
  Ramp(std::uint16_t n, std::uint64_t count, std::uint64_t missing_at = ~0ULL) : n_(n), count_(count), missing_at_(missing_at) {}
  std::uint16_t sensor_count() const override { return n_; }
  std::uint32_t sample_period_us() const override { return 16000; }
  std::uint8_t adc_bits() const override { return 12; }
  ReadStatus read(SampleFrame& f) override {
    if (i_ == count_) return ReadStatus::end_of_stream;
    f = SampleFrame{};
    f.sensor_count = n_;
    f.t_us = i_ * 16000;
    for (std::size_t k = 0; k < n_; ++k) f.codes[k] = static_cast<std::uint16_t>((i_ * 13 + k * 7) % 4096);
    if (i_ == missing_at_) f.missing = 1U << 5;
    ++i_;
    ++stats_.frames;
    return ReadStatus::ok;
  }
  const SourceStats& stats() const override { return stats_; }
  const char* last_error() const override { return ""; }

 private:
  std::uint16_t n_;
  std::uint64_t count_, missing_at_, i_ = 0;
  SourceStats stats_{};
};

TEST(CandumpReplaySource, ARecordingReplaysToTheSameFramesWithCountAndPeriodInferred) {
  TempFile log;
  {
    const can::CanMap map = can::default_map(10, false);
    CandumpWriter w;
    ASSERT_TRUE(w.open(log.path(), "can0"));
    Ramp ramp(10, 500, 77);
    CandumpRecordingSource rec(ramp, map, w, 1'700'000'000'000'000ULL);
    ASSERT_TRUE(rec.ok());
    SampleFrame f;
    while (rec.read(f) == ReadStatus::ok) {
    }
  }
  ASSERT_TRUE(looks_like_candump(log.path()));
  CandumpReplaySource src;
  ASSERT_TRUE(src.open(log.path())) << src.last_error();
  EXPECT_EQ(src.sensor_count(), 10);
  EXPECT_EQ(src.sample_period_us(), 16000U);
  Ramp ref(10, 500);
  SampleFrame got, want;
  std::uint64_t n = 0;
  while (src.read(got) == ReadStatus::ok) {
    ASSERT_EQ(ref.read(want), ReadStatus::ok);
    if (n == 77) {
      EXPECT_EQ(got.missing, 0xF0U) << "the frame holding the missing sensor 5 was not written";
    } else {
      EXPECT_EQ(got.missing, 0U) << n;
    }
    for (std::size_t k = 0; k < 10; ++k) {
      if (!got.is_missing(k)) {
        ASSERT_EQ(got.codes[k], want.codes[k]);
      }
    }
    EXPECT_EQ(got.t_us, 1'700'000'000'000'000ULL + n * 16000);
    ++n;
  }
  EXPECT_EQ(n, 500U);
  EXPECT_EQ(src.stats().frames, 500U);
  EXPECT_EQ(src.stats().gaps, 1U);
  EXPECT_EQ(src.can_stats().frames_lost, 1U);
}

TEST(CandumpReplaySource, BadLinesAndFramesAreSkippedWithTheirLineNumbers) {
  TempFile log(
      "(1.000000) vcan0 100#00010020030040\n"
      "(1.000100) vcan0 101#000500600700\n"     // 2: 3 channels, sensors 4-6
      "garbage\n"                              // 3
      "(1.016000) vcan0 100#01010020030040\n"
      "(1.016100) vcan0 101#0105006007\n"       // 5: one byte short
      "(1.016200) vcan0 300#0102\n"             // 6: another id: counted, not malformed
      "(1.016300) vcan0 20000040#0000000000000000\n"  // 7: error frame
      "(1.032000) vcan0 100#02010020030040\n"
      "(1.032000) vcan0 101#020500600700\n"
      "(1.080000) vcan0 100#05010020030040\n"   // 10: instants 3 and 4 lost
      "(1.080000) vcan0 101#050500600700\n");
  CandumpReplaySource src;
  ASSERT_TRUE(src.open(log.path())) << src.last_error();
  EXPECT_EQ(src.sensor_count(), 7);
  SampleFrame f;
  std::vector<std::uint64_t> missing;
  while (src.read(f) == ReadStatus::ok) missing.push_back(f.missing);
  ASSERT_EQ(missing.size(), 6U);
  EXPECT_EQ(missing[0], 0U);
  EXPECT_EQ(missing[1], 0x70U);
  EXPECT_EQ(missing[2], 0U);
  EXPECT_EQ(missing[3], 0x7FU);
  EXPECT_EQ(missing[4], 0x7FU);
  EXPECT_EQ(missing[5], 0U);
  const std::string w = src.take_warnings();
  EXPECT_NE(w.find(":3: timestamp is not"), std::string::npos) << w;
  EXPECT_NE(w.find(":5: sample frame 101 has 5 bytes, expected 6"), std::string::npos) << w;
  EXPECT_NE(w.find(":10: before counter 5: 4 sample frame(s) lost (2 whole instant(s))"), std::string::npos) << w;
  EXPECT_EQ(src.stats().malformed, 2U);
  EXPECT_EQ(src.can_stats().unknown_id, 1U);
  EXPECT_EQ(src.replay_stats().error_frames, 1U);
}

TEST(CandumpReplaySource, ClearErrors) {
  CandumpReplaySource a;
  EXPECT_FALSE(a.open("/nonexistent/x.log"));
  EXPECT_NE(std::string(a.last_error()).find("cannot open"), std::string::npos);
  TempFile fd("(1.0) vcan0 180##1" + std::string(40, '0') + "\n");
  CandumpReplaySource b;
  EXPECT_FALSE(b.open(fd.path()));
  EXPECT_NE(std::string(b.last_error()).find("--sensors N"), std::string::npos) << b.last_error();
  CandumpReplaySource c;
  ReplayOptions o;
  o.sensors = 12;
  o.fd = true;
  EXPECT_TRUE(c.open(fd.path(), o)) << c.last_error();
  TempFile none("(1.0) vcan0 300#00\n");
  CandumpReplaySource d;
  EXPECT_FALSE(d.open(none.path()));
  EXPECT_NE(std::string(d.last_error()).find("--can-map"), std::string::npos);
}

TEST(CandumpSchemaSink, WritesOnePublicationOfFrames) {
  TempFile log;
  {
    CandumpWriter w;
    ASSERT_TRUE(w.open(log.path(), "vcan0"));
    CandumpSchemaSink sink(w);
    std::vector<float> pos(8, 1.0F);
    std::vector<std::uint8_t> labels(4, 0);
    SchemaSnapshot s;
    s.sensor_count = 4;
    s.dims = 2;
    s.positions = pos;
    s.labels = labels;
    s.counters.mds_updates = 1;
    ASSERT_EQ(sink.publish(s), PublishStatus::ok);
  }
  CandumpReader r;
  ASSERT_TRUE(r.open(log.path()));
  Record rec;
  int n = 0;
  while (r.next(rec) == CandumpReader::Next::record) ++n;
  EXPECT_EQ(n, static_cast<int>(can::schema_frame_count(4)));
}

}  // namespace
}  // namespace bodyschema::hal::candump
