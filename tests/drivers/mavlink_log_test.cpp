// Tests src/forestpilot/drivers/mavlink_log.cpp: telemetry logs (.tlog) written by hand and with
// the codec's encoders, split into their records; every truncation and every flipped byte of a
// small log; a frame's fields read by the message definitions.
#include "forestpilot/drivers/mavlink_log.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <stdexcept>
#include <string>
#include <vector>

namespace forestpilot::drivers::mavlink {
namespace {

using Bytes = std::vector<std::uint8_t>;

// HEARTBEAT of a PX4 quadrotor in position control, written from the MAVLink 2 serialization
// (little endian, fields sorted by size) and its checksum computed by hand with CRC_EXTRA 50.
const Bytes kHeartbeat = {
    0xFD,                    // STX, MAVLink 2
    0x09,                    // len
    0x00, 0x00,              // incompat_flags, compat_flags
    0x05,                    // seq
    0x01, 0x01,              // sysid, compid
    0x00, 0x00, 0x00,        // msgid 0 (HEARTBEAT)
    0x00, 0x00, 0x03, 0x00,  // custom_mode 0x00030000: PX4 main mode 3 (POSCTL)
    0x02,                    // type: quadrotor
    0x0C,                    // autopilot: PX4
    0x51,                    // base_mode: custom mode, stabilize, manual input
    0x04,                    // system_status: active
    0x03,                    // mavlink_version
    0xB9, 0x58,              // checksum 0x58B9
};
// The same in MAVLink 1: STX 0xFE, len, seq 6, sysid, compid, msgid, payload, checksum 0x333C.
const Bytes kHeartbeatV1 = {0xFE, 0x09, 0x06, 0x01, 0x01, 0x00, 0x00, 0x00, 0x03,
                            0x00, 0x02, 0x0C, 0x51, 0x04, 0x03, 0x3C, 0x33};
// 1700000000.123456 s since 1970 in microseconds, big endian
const Bytes kTime = {0x00, 0x06, 0x0A, 0x24, 0x18, 0x20, 0x22, 0x40};
constexpr std::uint64_t kTime_us = 1700000000123456ull;

Bytes cat(std::initializer_list<Bytes> parts) {
  Bytes out;
  for (const Bytes& p : parts) out.insert(out.end(), p.begin(), p.end());
  return out;
}

// A log of four records: the hand-written HEARTBEAT, ATTITUDE and STATUSTEXT from the encoders,
// the MAVLink 1 HEARTBEAT; 20 ms apart.
Bytes small_log() {
  Attitude a;
  a.time_boot_ms = 4321;
  a.roll = 0.1f;
  a.pitch = -0.25f;
  a.yaw = 3.0f;
  a.yawspeed = -0.5f;
  const Bytes attitude = encode_frame({.seq = 6, .sysid = 1, .compid = 1}, a);
  const Bytes text = encode_frame({.seq = 7, .sysid = 1, .compid = 1},
                                  Statustext::with_text(mav_severity::warning, "Low battery"));
  return cat({kTime, kHeartbeat, tlog_record(kTime_us + 20000, attitude),
              tlog_record(kTime_us + 40000, text), tlog_record(kTime_us + 60000, kHeartbeatV1)});
}

std::vector<TlogItem> items(std::span<const std::uint8_t> log) {
  std::vector<TlogItem> out;
  TlogItem item;
  std::size_t at = 0;
  while (next_tlog_item(log, at, item)) {
    // contiguous, never empty, never outside the log
    EXPECT_EQ(item.offset, at);
    EXPECT_GT(item.size, 0u);
    EXPECT_LE(item.size, log.size() - at);
    if (item.kind != TlogItemKind::garbage) {
      EXPECT_EQ(item.frame.data(), log.data() + at + kTlogTimeSize);
      EXPECT_EQ(item.frame.size(), item.size - kTlogTimeSize);
    }
    at += item.size;
    out.push_back(item);
  }
  EXPECT_EQ(at, log.size());
  return out;
}

// The frames of a record through the codec's parser, as a datagram.
std::vector<ParseResult> parse(std::span<const std::uint8_t> frame) {
  Parser p;
  std::vector<ParseResult> out;
  ParseResult r;
  while (p.next(frame, r) || p.flush(r)) out.push_back(r);
  return out;
}

const FieldValue& field(const std::vector<FieldValue>& fields, std::string_view name) {
  for (const FieldValue& v : fields)
    if (v.def.name == name) return v;
  throw std::runtime_error("no field " + std::string(name));
}

TEST(MavlinkLog, FrameSizesAreTheHeadersDeclared) {
  EXPECT_EQ(declared_frame_size(kHeartbeat), kHeartbeat.size());
  EXPECT_EQ(declared_frame_size(kHeartbeatV1), kHeartbeatV1.size());
  EXPECT_EQ(declared_frame_size(std::span(kHeartbeat).first(3)), kHeartbeat.size());
  EXPECT_EQ(declared_frame_size(Bytes{0xFD, 0x09, 0x01}), 21u + 13u);  // signed
  EXPECT_EQ(declared_frame_size(Bytes{0xFD, 0x09}), 0u);  // the incompat flags are missing
  EXPECT_EQ(declared_frame_size(Bytes{0xFE}), 0u);
  EXPECT_EQ(declared_frame_size(Bytes{0x55, 0x09, 0x00}), 0u);
  EXPECT_EQ(declared_frame_size({}), 0u);
}

TEST(MavlinkLog, HandWrittenAndEncodedRecordsDecodeToTheirValues) {
  const Bytes log = small_log();
  EXPECT_TRUE(looks_like_tlog(log));
  const auto got = items(log);
  ASSERT_EQ(got.size(), 4u);
  for (std::size_t k = 0; k < got.size(); ++k) {
    EXPECT_EQ(got[k].kind, TlogItemKind::record) << k;
    EXPECT_EQ(got[k].time_us, kTime_us + 20000 * k);
  }
  EXPECT_TRUE(
      std::equal(got[0].frame.begin(), got[0].frame.end(), kHeartbeat.begin(), kHeartbeat.end()));
  // the hand-written HEARTBEAT, by the codec's decoder and by the generic field reader
  auto events = parse(got[0].frame);
  ASSERT_EQ(events.size(), 1u);
  ASSERT_EQ(events[0].event, Event::frame);
  Heartbeat hb;
  ASSERT_TRUE(decode(events[0].frame, hb));
  EXPECT_EQ(hb.custom_mode, px4_custom_mode(px4_main_mode::posctl));
  EXPECT_EQ(hb.autopilot, mav_autopilot::px4);
  const auto fields = field_values(events[0].frame);
  ASSERT_EQ(fields.size(), 6u);
  EXPECT_EQ(fields[0].def.name, "type");  // common.xml's order, not the wire's
  EXPECT_EQ(field(fields, "type").numbers[0].u, mav_type::quadrotor);
  EXPECT_EQ(field(fields, "custom_mode").numbers[0].u, 0x30000u);
  EXPECT_EQ(field(fields, "base_mode").numbers[0].u, 0x51u);
  EXPECT_EQ(field(fields, "system_status").numbers[0].u, mav_state::active);
  EXPECT_EQ(field(fields, "mavlink_version").numbers[0].u, 3u);
  // ATTITUDE: floats exactly as sent
  events = parse(got[1].frame);
  ASSERT_EQ(events.size(), 1u);
  const auto att = field_values(events[0].frame);
  EXPECT_EQ(field(att, "time_boot_ms").numbers[0].u, 4321u);
  EXPECT_EQ(field(att, "roll").numbers[0].kind, FieldNumber::Kind::float32);
  EXPECT_EQ(field(att, "roll").numbers[0].f32, 0.1f);
  EXPECT_EQ(field(att, "pitch").numbers[0].f32, -0.25f);
  EXPECT_EQ(field(att, "yawspeed").numbers[0].f32, -0.5f);
  // STATUSTEXT: the text up to its NUL, the extensions zero-extended
  events = parse(got[2].frame);
  ASSERT_EQ(events.size(), 1u);
  const auto st = field_values(events[0].frame);
  EXPECT_EQ(field(st, "text").text, "Low battery");
  EXPECT_TRUE(field(st, "text").numbers.empty());
  EXPECT_EQ(field(st, "severity").numbers[0].u, mav_severity::warning);
  EXPECT_EQ(field(st, "chunk_seq").numbers[0].u, 0u);
  // the MAVLink 1 HEARTBEAT
  events = parse(got[3].frame);
  ASSERT_EQ(events.size(), 1u);
  EXPECT_EQ(events[0].event, Event::frame);
  EXPECT_EQ(events[0].frame.version, 1);
  EXPECT_EQ(events[0].frame.seq, 6);
}

TEST(MavlinkLog, SignedIntegersAreSignExtended) {
  SysStatus s;
  s.current_battery = -1;
  s.battery_remaining = -1;
  s.voltage_battery = 15800;
  const Bytes frame = encode_frame({}, s);
  const auto events = parse(frame);
  ASSERT_EQ(events.size(), 1u);
  const auto fields = field_values(events[0].frame);
  EXPECT_EQ(field(fields, "current_battery").numbers[0].kind, FieldNumber::Kind::signed_int);
  EXPECT_EQ(field(fields, "current_battery").numbers[0].i, -1);
  EXPECT_EQ(field(fields, "battery_remaining").numbers[0].i, -1);
  EXPECT_EQ(field(fields, "voltage_battery").numbers[0].u, 15800u);
  Frame unknown;
  unknown.msgid = 147;
  EXPECT_TRUE(field_values(unknown).empty());
  EXPECT_EQ(find_definition(147), nullptr);
  EXPECT_EQ(find_definition(0)->name, "HEARTBEAT");
}

TEST(MavlinkLog, ContentTellsATlogFromOtherFiles) {
  EXPECT_FALSE(looks_like_tlog({}));
  EXPECT_FALSE(looks_like_tlog(kHeartbeat));  // a raw stream: no timestamp
  const Bytes pcap = {0xD4, 0xC3, 0xB2, 0xA1, 2, 0, 4, 0, 0, 0, 0, 0, 0, 0, 0, 0};
  EXPECT_FALSE(looks_like_tlog(pcap));
  Bytes zero_time = cat({Bytes(8, 0), kHeartbeat});  // 1970: not plausible
  EXPECT_FALSE(looks_like_tlog(zero_time));
  EXPECT_TRUE(looks_like_tlog(cat({kTime, kHeartbeat})));
  // a record followed by garbage is not enough
  EXPECT_FALSE(looks_like_tlog(cat({kTime, kHeartbeat, Bytes{1, 2, 3}})));
  EXPECT_EQ(tlog_record(kTime_us, kHeartbeat), cat({kTime, kHeartbeat}));
}

TEST(MavlinkLog, GarbageBetweenRecordsIsSkippedToTheNextRecord) {
  const Bytes log = small_log();
  const Bytes junk = {0xFD, 0x00, 0x06, 0x0A, 0x55, 0xFE, 0x01};
  Bytes damaged = cat({junk, log});
  damaged.insert(damaged.begin() + static_cast<std::ptrdiff_t>(junk.size() + 8 + 21), junk.begin(),
                 junk.end());
  const auto got = items(damaged);
  ASSERT_EQ(got.size(), 6u);
  EXPECT_EQ(got[0].kind, TlogItemKind::garbage);
  EXPECT_EQ(got[0].size, junk.size());
  EXPECT_EQ(got[1].kind, TlogItemKind::record);
  EXPECT_EQ(got[1].time_us, kTime_us);
  EXPECT_EQ(got[2].kind, TlogItemKind::garbage);
  EXPECT_EQ(got[2].size, junk.size());
  for (std::size_t k = 3; k < 6; ++k) EXPECT_EQ(got[k].kind, TlogItemKind::record);
}

TEST(MavlinkLog, EveryTruncationKeepsTheWholeRecordsAndCutsTheLast) {
  const Bytes log = small_log();
  const auto whole = items(log);
  for (std::size_t n = 0; n <= log.size(); ++n) {
    SCOPED_TRACE(n);
    const auto got = items(std::span(log).first(n));
    std::size_t records = 0;
    for (const TlogItem& w : whole) records += w.offset + w.size <= n ? 1 : 0;
    ASSERT_GE(got.size(), records);
    for (std::size_t k = 0; k < records; ++k) {
      EXPECT_EQ(got[k].kind, TlogItemKind::record);
      EXPECT_EQ(got[k].size, whole[k].size);
    }
    ASSERT_LE(got.size(), records + 1);
    if (got.size() == records + 1) {
      // the cut record: its frame, given to the parser, is truncated; a tail of a timestamp is
      // garbage
      const TlogItem& last = got.back();
      EXPECT_NE(last.kind, TlogItemKind::record);
      if (last.kind == TlogItemKind::cut_record) {
        for (const ParseResult& r : parse(last.frame)) {
          EXPECT_NE(r.event, Event::frame);
        }
      }
    }
  }
}

TEST(MavlinkLog, AFlippedByteLosesOnlyItsOwnRecord) {
  const Bytes log = small_log();
  const auto whole = items(log);
  for (std::size_t i = 0; i < log.size(); ++i) {
    SCOPED_TRACE(i);
    Bytes bad = log;
    bad[i] ^= 0x01;
    const auto got = items(bad);
    // every other record is found where it was, whole
    for (const TlogItem& w : whole) {
      if (i >= w.offset && i < w.offset + w.size) continue;
      const bool found = std::any_of(got.begin(), got.end(), [&](const TlogItem& g) {
        return g.kind == TlogItemKind::record && g.offset == w.offset && g.size == w.size;
      });
      EXPECT_TRUE(found) << "record at " << w.offset;
    }
    // and the damaged one yields no good frame, or the same frame (a flip in its timestamp)
    std::size_t frames = 0;
    for (const TlogItem& g : got)
      if (g.kind != TlogItemKind::garbage)
        for (const ParseResult& r : parse(g.frame)) frames += r.event == Event::frame ? 1 : 0;
    EXPECT_GE(frames, whole.size() - 1);
    EXPECT_LE(frames, whole.size());
  }
}

}  // namespace
}  // namespace forestpilot::drivers::mavlink
