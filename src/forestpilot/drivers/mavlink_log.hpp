// MAVLink telemetry logs as pure functions on bytes: the .tlog that QGroundControl and MAVProxy
// write, split into its records, and a frame's fields read generically by the codec's message
// definitions (mavlink_protocol.hpp), so that `forestpilot drone decode mavlink` can print any
// message it knows without a printer per message.
//
// A .tlog is records back to back, nothing before the first: each is the time the ground station
// received the frame, a big-endian uint64 of microseconds since the Unix epoch, then the frame as
// it arrived (MAVLink 1, STX 0xFE, or MAVLink 2, STX 0xFD, signed or not). There is no length
// field and no checksum of the record: a record's end is its frame's end as the frame's header
// declares it (header, `len` payload bytes, checksum, and 13 signature bytes when the signed flag
// is set).
//
// Like the protocol parsers, nothing here throws on untrusted bytes or reads outside them, and
// reading a log allocates nothing (tlog_record and field_values return vectors): a damaged log
// is items of garbage
// between records, each found again at the next plausible record (a timestamp between 2000 and
// 2100, then an STX). The frames' checksums are not checked here: give each record's frame to a
// mavlink::Parser (then flush it, as for a datagram).
//
// Example:
//
//     TlogItem item;
//     for (std::size_t at = 0; next_tlog_item(log, at, item); at += item.size)
//       if (item.kind != TlogItemKind::garbage) feed(item.time_us, item.frame);
//       else report(item.offset, item.size);
#pragma once

#include <cstddef>
#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "forestpilot/drivers/mavlink_protocol.hpp"

namespace forestpilot::drivers::mavlink {

// ---------------------------------------------------------------------------------------------
// Telemetry logs (.tlog)

inline constexpr std::size_t kTlogTimeSize = 8;
// The timestamps a record may hold: from 2000-01-01 up to, not including, 2100-01-01 (UTC).
inline constexpr std::uint64_t kTlogEarliest_us = 946684800000000ull;
inline constexpr std::uint64_t kTlogLatest_us = 4102444800000000ull;

// The size the frame at the start of `bytes` declares in its header (header, payload, checksum,
// signature when flagged), whether or not `bytes` holds all of it; 0 when `bytes` does not start
// with an STX or ends before the header's length byte (and, MAVLink 2, its incompat flags).
std::size_t declared_frame_size(std::span<const std::uint8_t> bytes);

// True when a record may start at log[at]: 8 bytes of a timestamp in [kTlogEarliest_us,
// kTlogLatest_us), then an STX.
bool tlog_record_at(std::span<const std::uint8_t> log, std::size_t at);

enum class TlogItemKind : std::uint8_t {
  record,      // a timestamp and a whole frame (by its declared size)
  cut_record,  // a timestamp and the start of a frame that the end of the log, or the next
               // record, cuts before its declared size
  garbage,     // bytes that start no record, up to the next one or the end
};
std::string_view tlog_item_kind_name(TlogItemKind k);  // "record", "cut_record", "garbage"

struct TlogItem {
  TlogItemKind kind = TlogItemKind::garbage;
  std::size_t offset = 0;               // of its first byte in the log
  std::size_t size = 0;                 // bytes it spans (> 0): the next item starts after them
  std::uint64_t time_us = 0;            // record, cut_record: the timestamp
  std::span<const std::uint8_t> frame;  // record, cut_record: the frame's bytes in the log
};

// The item that starts at log[at]; false when at >= log.size(). A record is whole when its frame's
// declared size fits; if the bytes after it start no record, a record starting inside its frame
// cuts it there (a corrupt length must not hide the next record). Costs O(item size) (plus the
// frame's 280 bytes at most for a record followed by garbage).
bool next_tlog_item(std::span<const std::uint8_t> log, std::size_t at, TlogItem& out);

// True when `log` starts with a whole record followed by the end of the log or another record: a
// .tlog by its content, whatever its name. Costs O(1).
bool looks_like_tlog(std::span<const std::uint8_t> log);

// A record: `time_us` big endian, then `frame`.
std::vector<std::uint8_t> tlog_record(std::uint64_t time_us, std::span<const std::uint8_t> frame);

// ---------------------------------------------------------------------------------------------
// A frame's fields, by its message's definition

// nullptr when the codec does not know message `id`.
const MessageDef* find_definition(std::uint32_t id);

// One element of a numeric field, exactly as sent.
struct FieldNumber {
  enum class Kind : std::uint8_t { unsigned_int, signed_int, float32, float64 };
  Kind kind = Kind::unsigned_int;
  std::uint64_t u = 0;  // unsigned_int
  std::int64_t i = 0;   // signed_int
  float f32 = 0;        // float32
  double f64 = 0;       // float64
};

struct FieldValue {
  FieldDef def;                      // name, type, array length (0: a scalar), extension
  std::vector<FieldNumber> numbers;  // every element of a numeric field; empty for char
  std::string text;                  // a char field: its bytes up to the first NUL
};

// Every field of `f` in its definition's (common.xml's) order, each read at its wire offset from
// the zero-extended payload (a field past the bytes received reads as zeros, as MAVLink 2's
// truncation asks; so do a MAVLink 1 frame's extensions); empty when the codec does not know
// f.msgid.
std::vector<FieldValue> field_values(const Frame& f);

}  // namespace forestpilot::drivers::mavlink
