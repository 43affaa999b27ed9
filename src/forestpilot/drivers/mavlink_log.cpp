#include "forestpilot/drivers/mavlink_log.hpp"

#include <algorithm>
#include <bit>

namespace forestpilot::drivers::mavlink {

// ---------------------------------------------------------------------------------------------
// Telemetry logs

std::size_t declared_frame_size(std::span<const std::uint8_t> bytes) {
  if (bytes.size() < 2) return 0;
  if (bytes[0] == kStxV1) return kHeaderSizeV1 + bytes[1] + kChecksumSize;
  if (bytes[0] != kStx || bytes.size() < 3) return 0;
  const bool is_signed = (bytes[2] & kIncompatSigned) != 0;
  return kHeaderSize + bytes[1] + kChecksumSize + (is_signed ? kSignatureSize : std::size_t{0});
}

namespace {

std::uint64_t big_endian64(std::span<const std::uint8_t> b, std::size_t at) {
  std::uint64_t v = 0;
  for (std::size_t k = 0; k < kTlogTimeSize; ++k) v = (v << 8) | b[at + k];
  return v;
}

// the item from `at` to `end`, with the timestamp and frame of a record
TlogItem record_item(std::span<const std::uint8_t> log, std::size_t at, std::size_t end,
                     TlogItemKind kind) {
  TlogItem item;
  item.kind = kind;
  item.offset = at;
  item.size = end - at;
  item.time_us = big_endian64(log, at);
  item.frame = log.subspan(at + kTlogTimeSize, end - at - kTlogTimeSize);
  return item;
}

// the first record start in [from, to), or `to`
std::size_t next_record_start(std::span<const std::uint8_t> log, std::size_t from, std::size_t to) {
  while (from < to && !tlog_record_at(log, from)) ++from;
  return from;
}

}  // namespace

bool tlog_record_at(std::span<const std::uint8_t> log, std::size_t at) {
  if (at >= log.size() || log.size() - at <= kTlogTimeSize) return false;
  const std::uint8_t stx = log[at + kTlogTimeSize];
  if (stx != kStx && stx != kStxV1) return false;
  const std::uint64_t t = big_endian64(log, at);
  return t >= kTlogEarliest_us && t < kTlogLatest_us;
}

std::string_view tlog_item_kind_name(TlogItemKind k) {
  switch (k) {
    case TlogItemKind::record:
      return "record";
    case TlogItemKind::cut_record:
      return "cut_record";
    case TlogItemKind::garbage:
      return "garbage";
  }
  return "garbage";
}

bool next_tlog_item(std::span<const std::uint8_t> log, std::size_t at, TlogItem& out) {
  const std::size_t n = log.size();
  if (at >= n) return false;
  if (!tlog_record_at(log, at)) {
    out = TlogItem{};
    out.offset = at;
    out.size = next_record_start(log, at + 1, n) - at;
    return true;
  }
  const std::size_t first = at + kTlogTimeSize;  // the frame's STX
  const std::size_t declared = declared_frame_size(log.subspan(first));
  const bool fits = declared > 0 && declared <= n - first;
  const std::size_t end = fits ? first + declared : n;
  if (fits && (end == n || tlog_record_at(log, end))) {
    out = record_item(log, at, end, TlogItemKind::record);
    return true;
  }
  // What follows is no record, or the log ends inside the frame: a record starting inside the
  // frame (after its STX) cuts it there.
  const std::size_t cut = next_record_start(log, first + 1, end);
  if (cut < end || !fits) {
    out = record_item(log, at, cut, TlogItemKind::cut_record);
    return true;
  }
  out = record_item(log, at, end, TlogItemKind::record);  // then garbage
  return true;
}

bool looks_like_tlog(std::span<const std::uint8_t> log) {
  TlogItem item;
  if (!next_tlog_item(log, 0, item) || item.kind != TlogItemKind::record) return false;
  const std::size_t end = item.offset + item.size;
  return end == log.size() || tlog_record_at(log, end);
}

std::vector<std::uint8_t> tlog_record(std::uint64_t time_us, std::span<const std::uint8_t> frame) {
  std::vector<std::uint8_t> out;
  out.reserve(kTlogTimeSize + frame.size());
  for (int k = 7; k >= 0; --k) out.push_back(static_cast<std::uint8_t>(time_us >> (8 * k)));
  out.insert(out.end(), frame.begin(), frame.end());
  return out;
}

// ---------------------------------------------------------------------------------------------
// Fields

const MessageDef* find_definition(std::uint32_t id) {
  const auto defs = definitions();
  const auto it =
      std::find_if(defs.begin(), defs.end(), [id](const MessageDef& m) { return m.id == id; });
  return it == defs.end() ? nullptr : &*it;
}

namespace {

std::uint64_t little_endian(std::span<const std::uint8_t> b, std::size_t at, std::size_t n) {
  std::uint64_t v = 0;
  for (std::size_t k = n; k-- > 0;) v = (v << 8) | b[at + k];
  return v;
}

std::size_t field_bytes(const FieldDef& fd) {
  return type_size(fd.type) * (fd.array_length == 0 ? 1 : fd.array_length);
}

FieldNumber number_of(std::string_view type, std::uint64_t bits, std::size_t width) {
  FieldNumber x;
  if (type == "float") {
    x.kind = FieldNumber::Kind::float32;
    x.f32 = std::bit_cast<float>(static_cast<std::uint32_t>(bits));
  } else if (type == "double") {
    x.kind = FieldNumber::Kind::float64;
    x.f64 = std::bit_cast<double>(bits);
  } else if (type.starts_with("int")) {
    x.kind = FieldNumber::Kind::signed_int;
    const unsigned shift = 64u - 8u * static_cast<unsigned>(width);
    x.i = static_cast<std::int64_t>(bits << shift) >> shift;  // sign-extended
  } else {
    x.u = bits;
  }
  return x;
}

}  // namespace

std::vector<FieldValue> field_values(const Frame& f) {
  const MessageDef* m = find_definition(f.msgid);
  if (!m) return {};
  const std::span<const std::uint8_t> payload(f.payload);
  const std::vector<FieldDef> wire = wire_order(*m);
  std::vector<FieldValue> out;
  out.reserve(wire.size());
  for (const FieldDef& fd : m->fields) {
    // its offset: the fields before it in wire order
    std::size_t at = 0;
    for (std::size_t k = 0; wire[k].name != fd.name; ++k) at += field_bytes(wire[k]);
    FieldValue v;
    v.def = fd;
    const std::size_t width = type_size(fd.type);
    const auto bytes = payload.subspan(at, field_bytes(fd));
    if (fd.type == "char") {
      v.text.assign(bytes.begin(), std::find(bytes.begin(), bytes.end(), std::uint8_t{0}));
    } else {
      for (std::size_t e = 0; e < bytes.size(); e += width)
        v.numbers.push_back(number_of(fd.type, little_endian(bytes, e, width), width));
    }
    out.push_back(std::move(v));
  }
  return out;
}

}  // namespace forestpilot::drivers::mavlink
