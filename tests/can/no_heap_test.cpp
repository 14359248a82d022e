// The protocol's per-frame paths allocate nothing: decoding (assembler), encoding
// (sample and schema frames) and candump line parsing and formatting.
#include <gtest/gtest.h>

#include <string>

#include "hal/can_protocol/sample_assembler.hpp"
#include "hal/can_protocol/sample_codec.hpp"
#include "hal/can_protocol/schema_codec.hpp"
#include "hal/candump/candump_line.hpp"
#include "support/allocation_counter.hpp"

namespace bodyschema::hal {
namespace {

TEST(CanNoHeap, EncodeDecodeParseFormat) {
  const can::CanMap map = can::default_map(24, false);
  can::SampleAssembler a;
  a.reset(map);
  std::uint16_t codes[24] = {};
  float pos[48] = {};
  std::uint8_t labels[24] = {};
  SchemaSnapshot snap;
  snap.sensor_count = 24;
  snap.dims = 2;
  snap.positions = pos;
  snap.labels = labels;
  std::array<dsp::MorphologyEvent, 4> ring{};
  snap.morphology_events = ring;
  std::array<can::CanFrame, can::publication_frame_capacity(24)> out{};
  std::uint64_t events_sent = 0;
  can::EventReceiver events(24);
  std::size_t events_received = 0;
  const std::string line = "(1700000000.000100) vcan0 100#0112345678AB00\n";
  char buf[candump::kMaxFormattedLine + 1];
  test::AllocationScope scope;
  SampleFrame f;
  std::size_t delivered = 0;
  for (std::uint64_t i = 0; i < 2000; ++i) {
    for (std::size_t k = 0; k < map.frame_count; ++k) {
      if ((i + k) % 13 == 0) continue;
      can::CanFrame cf;
      can::encode_sample_frame(map.frames[k], static_cast<std::uint8_t>(i), codes, cf);
      a.push(cf, i * 1000);
      while (a.pop(f)) ++delivered;
    }
    if (i % 100 == 0) {
      ring[(i / 100) % ring.size()].sequence = i / 100 + 1;  // one new event per publication
      snap.morphology_event_count = i / 100 + 1;
      const std::size_t n = can::encode_publication(snap, {}, 0, 0x500, false, events_sent, out);
      for (std::size_t k = 0; k < n; ++k) events_received += events.push(out[k]) ? 1U : 0U;
    }
    candump::Record r;
    (void)candump::parse_line(line, r);
    (void)candump::format_line(r, buf, sizeof buf);
  }
  EXPECT_EQ(scope.allocations(), 0U);
  EXPECT_GT(delivered, 1990U);
  EXPECT_EQ(events_received, 20U);
}

}  // namespace
}  // namespace bodyschema::hal
