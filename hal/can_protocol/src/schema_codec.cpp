#include "hal/can_protocol/schema_codec.hpp"

namespace bodyschema::hal::can {

namespace {

void put16(std::uint8_t* p, std::uint16_t v) {
  p[0] = static_cast<std::uint8_t>(v & 0xFFU);
  p[1] = static_cast<std::uint8_t>(v >> 8);
}

void put32(std::uint8_t* p, std::uint32_t v) {
  put16(p, static_cast<std::uint16_t>(v & 0xFFFFU));
  put16(p + 2, static_cast<std::uint16_t>(v >> 16));
}

CanFrame frame_at(std::uint32_t base_id, std::uint32_t offset, bool extended) {
  CanFrame f;
  f.id = base_id + offset;
  f.flags = extended ? static_cast<std::uint8_t>(kExtended) : std::uint8_t{0};
  f.len = 8;
  return f;
}

void status_frames(const SchemaSnapshot& s, const LinkStatus& link, std::uint8_t publication,
                   std::uint32_t base_id, bool extended, CanFrame* out) {
  CanFrame& est = out[0];
  est = frame_at(base_id, kEstimatorCounters, extended);
  put32(est.data.data(), static_cast<std::uint32_t>(s.counters.evaluations));
  put16(est.data.data() + 4, static_cast<std::uint16_t>(s.counters.mds_updates));
  put16(est.data.data() + 6, static_cast<std::uint16_t>(s.counters.frames_missing));

  CanFrame& lk = out[1];
  lk = frame_at(base_id, kLinkCounters, extended);
  put32(lk.data.data(), static_cast<std::uint32_t>(link.frames_received));
  put16(lk.data.data() + 4, static_cast<std::uint16_t>(link.frames_lost));
  put16(lk.data.data() + 6, static_cast<std::uint16_t>(link.malformed));

  CanFrame& hb = out[2];
  hb = frame_at(base_id, kHeartbeat, extended);
  std::uint8_t bits = link.status_bits & static_cast<std::uint8_t>(kInputDegraded | kOutputDelayed | kLinkDown);
  if (s.counters.mds_updates > 0) bits |= kEstimateReady;
  if (s.dims == 3) bits |= kThreeDims;
  hb.data[0] = publication;
  hb.data[1] = bits;
  hb.data[2] = static_cast<std::uint8_t>(s.sensor_count);
  hb.data[3] = static_cast<std::uint8_t>(s.cluster_count > 255 ? 255 : s.cluster_count);
  put32(hb.data.data() + 4, static_cast<std::uint32_t>(s.counters.samples));
}

std::uint32_t get32(const std::uint8_t* p) {
  return static_cast<std::uint32_t>(p[0]) | (static_cast<std::uint32_t>(p[1]) << 8) |
         (static_cast<std::uint32_t>(p[2]) << 16) | (static_cast<std::uint32_t>(p[3]) << 24);
}

std::uint8_t required_pages(std::size_t sensors) {
  return sensors > kEventMembersPerPage ? std::uint8_t{0x7} : std::uint8_t{0x3};
}

}  // namespace

std::size_t encode_event(const dsp::MorphologyEvent& e, std::size_t sensors, std::uint32_t base_id,
                         bool extended, std::span<CanFrame> out) {
  const std::size_t frames = event_frame_count(sensors);
  if (out.size() < frames) return 0;
  const auto sequence = static_cast<std::uint8_t>(e.sequence & 0xFFU);
  for (std::size_t page = 0; page < frames; ++page) {
    CanFrame& f = out[page];
    f = frame_at(base_id, kMorphologyEvent, extended);
    f.data[0] = static_cast<std::uint8_t>(page);
    f.data[1] = sequence;
  }
  CanFrame& head = out[0];
  head.data[2] = static_cast<std::uint8_t>((e.parts & kEventPartsMask) |
                                           (e.kind == dsp::MorphologyEvent::Kind::merge ? kEventKindMerge : 0U));
  head.data[3] = e.label;
  put32(head.data.data() + 4, static_cast<std::uint32_t>(e.sample));
  for (std::size_t b = 0; b < 6; ++b) {
    out[1].data[2 + b] = static_cast<std::uint8_t>((e.members >> (8 * b)) & 0xFFU);
  }
  if (frames == 3) {
    out[2].data[2] = static_cast<std::uint8_t>((e.members >> 48) & 0xFFU);
    out[2].data[3] = static_cast<std::uint8_t>((e.members >> 56) & 0xFFU);
  }
  return frames;
}

std::size_t encode_publication(const SchemaSnapshot& s, const LinkStatus& link, std::uint8_t publication,
                               std::uint32_t base_id, bool extended, std::uint64_t& events_sent,
                               std::span<CanFrame> out) {
  const std::size_t n = s.sensor_count;
  if (out.size() < publication_frame_capacity(n)) return 0;
  const std::size_t per_event = event_frame_count(n);
  std::size_t k = 0;
  std::uint64_t sent = events_sent;
  // The ring is in ring order, not sequence order: take the smallest unsent one each time.
  for (std::size_t count = 0; count < kMaxEventsPerPublication; ++count) {
    const dsp::MorphologyEvent* next = nullptr;
    for (const dsp::MorphologyEvent& e : s.morphology_events) {
      if (e.sequence > sent && (next == nullptr || e.sequence < next->sequence)) next = &e;
    }
    if (next == nullptr) break;
    k += encode_event(*next, n, base_id, extended, out.subspan(k, per_event));
    sent = next->sequence;
  }
  // Events that left the ring before they could be sent: skip them, the gap says so.
  if (k == 0 && s.morphology_event_count > sent) sent = s.morphology_event_count;
  k += encode_schema(s, link, publication, base_id, extended, out.subspan(k));
  events_sent = sent;
  return k;
}

DecodeStatus decode_event_frame(const CanFrame& f, std::uint32_t base_id, bool extended, EventFrame& out) {
  if (f.id != base_id + kMorphologyEvent || f.extended() != extended || f.error() || f.fd() || f.remote()) {
    return DecodeStatus::other_id;
  }
  if (f.len != 8 || f.data[0] > static_cast<std::uint8_t>(EventPage::members_high)) return DecodeStatus::malformed;
  out = EventFrame{};
  out.page = static_cast<EventPage>(f.data[0]);
  out.sequence = f.data[1];
  switch (out.page) {
    case EventPage::header:
      out.parts = static_cast<std::uint8_t>(f.data[2] & kEventPartsMask);
      out.kind = (f.data[2] & kEventKindMerge) != 0 ? dsp::MorphologyEvent::Kind::merge
                                                     : dsp::MorphologyEvent::Kind::split;
      out.label = f.data[3];
      out.sample = get32(f.data.data() + 4);
      break;
    case EventPage::members_low:
      for (std::size_t b = 0; b < 6; ++b) out.members |= std::uint64_t{f.data[2 + b]} << (8 * b);
      break;
    case EventPage::members_high:
      out.members = (std::uint64_t{f.data[2]} << 48) | (std::uint64_t{f.data[3]} << 56);
      break;
  }
  return DecodeStatus::ok;
}

bool EventReceiver::push(const CanFrame& frame) {
  EventFrame page;
  const DecodeStatus st = decode_event_frame(frame, base_id_, extended_, page);
  if (st == DecodeStatus::other_id) return false;
  if (st == DecodeStatus::malformed) {
    ++malformed_;
    return false;
  }
  // Sequence numbers start at 1; the first one heard may be any (a late listener).
  unsigned ahead = static_cast<std::uint8_t>(page.sequence - static_cast<std::uint8_t>(current_ & 0xFFU));
  if (!heard_ && ahead == 0) ahead = 256;
  heard_ = true;
  if (ahead != 0) {
    // A new event: the one being joined, if incomplete, is lost, and so is every
    // sequence number skipped.
    if (!done_) ++lost_;
    lost_ += ahead - 1U;
    current_ += ahead;
    pending_ = dsp::MorphologyEvent{};
    pending_.sequence = current_;
    pages_ = 0;
    done_ = false;
  } else if (done_) {
    return false;  // a repeat of a page of an event already completed
  }
  const auto bit = static_cast<std::uint8_t>(1U << static_cast<unsigned>(page.page));
  if (page.page == EventPage::header) {
    pending_.kind = page.kind;
    pending_.parts = page.parts;
    pending_.label = page.label;
    pending_.sample = page.sample;
  } else {
    pending_.members |= page.members;
  }
  pages_ = static_cast<std::uint8_t>(pages_ | bit);
  if ((pages_ & required_pages(sensors_)) != required_pages(sensors_)) return false;
  done_ = true;
  event_ = pending_;
  ++received_;
  return true;
}

std::size_t encode_schema(const SchemaSnapshot& s, const LinkStatus& link, std::uint8_t publication,
                          std::uint32_t base_id, bool extended, std::span<CanFrame> out) {
  const std::size_t n = s.sensor_count;
  if (out.size() < schema_frame_count(n)) return 0;
  std::size_t k = 0;
  const std::size_t dims = s.dims;
  const bool have_positions = s.positions.size() >= n * dims && dims >= 2;
  for (std::size_t i = 0; i < n; ++i) {
    CanFrame& f = out[k++];
    f = frame_at(base_id, kPosition, extended);
    f.data[0] = publication;
    f.data[1] = static_cast<std::uint8_t>(i);
    for (std::size_t d = 0; d < 3; ++d) {
      std::int16_t v = 0;
      if (!have_positions || s.counters.mds_updates == 0) {
        v = kPositionNone;
      } else if (d < dims) {
        v = position_to_fixed(s.positions[i * dims + d]);
      }
      put16(f.data.data() + 2 + 2 * d, static_cast<std::uint16_t>(v));
    }
  }
  for (std::size_t first = 0; first < n; first += kLabelsPerFrame) {
    CanFrame& f = out[k++];
    f = frame_at(base_id, kLabels, extended);
    f.data[0] = publication;
    f.data[1] = static_cast<std::uint8_t>(first);
    for (std::size_t j = 0; j < kLabelsPerFrame; ++j) {
      const std::size_t i = first + j;
      f.data[2 + j] = i < n && i < s.labels.size() ? s.labels[i] : kNoLabel;
    }
  }
  status_frames(s, link, publication, base_id, extended, &out[k]);
  return k + 3;
}

std::size_t encode_status(const SchemaSnapshot& s, const LinkStatus& link, std::uint8_t publication,
                          std::uint32_t base_id, bool extended, std::span<CanFrame> out) {
  if (out.size() < 3) return 0;
  status_frames(s, link, publication, base_id, extended, out.data());
  return 3;
}

}  // namespace bodyschema::hal::can
