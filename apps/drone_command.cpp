// forestpilot drone decode ardrone2-navdata|pave|tello-state|h264|mavlink FILE
//     [--format text|json] [--port N]
//
// Prints what a capture of a drone's traffic holds: each packet (navdata datagram, PaVE frame,
// Tello state string, MAVLink frame) with its fields, then a summary of packets ok and bad, with
// the reason of each bad one.
//
// FILE is either a classic pcap file (tcpdump -w, Wireshark "pcap"; Ethernet, Linux cooked or raw
// IP; IPv4) or a raw file:
//   ardrone2-navdata  pcap: the UDP datagrams FROM port 5554; raw: packets concatenated, split at
//                     each 0x55667788 header. Every option the SDK 2.0 documents (tags 0-27 and
//                     the checksum, ardrone2::navdata_layouts()) is printed field by field by its
//                     SDK name, and demo and time also in units; an option whose size is not its
//                     layout's (the fields that fit are decoded) and an unknown tag are warnings
//                     of the packet, not bad packets
//   pave              pcap: each TCP stream FROM port 5555, payloads in sequence order; raw: the
//                     bytes of one stream
//   tello-state       pcap: the UDP datagrams TO port 8890; raw: one state string per line
//   h264              pcap: the UDP datagrams TO port 11111 (the Tello's video); raw: an Annex-B
//                     stream; every frame decoded (libavcodec), the decoder's errors counted
//   mavlink           pcap: the UDP datagrams to or from port 14540, 14550 or 14580; a telemetry
//                     log (.tlog: records of a big-endian uint64 time in microseconds since 1970
//                     and one frame, found by its content or its name); raw: a stream (serial).
//                     Each frame: time, version, seq, sysid, compid, msgid, and every field of a
//                     message the codec knows (mavlink::definitions()) by its common.xml name; an
//                     unknown id or a signed frame is listed (its length), not bad; CRC errors,
//                     frames cut short, bytes that are no frame and tlog bytes that are no record
//                     are bad
// --port replaces the documented port(s). Exit status: 0 every packet decoded, 1 some were bad
// (they are listed), 2 the file is missing, is not a capture (a corrupt pcap) or holds nothing to
// decode.
//
// Each decoder is one function of the table in add_drone_command().
#include <bit>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <memory>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "apps/commands.hpp"
#include "forestpilot/core/error.hpp"
#include "forestpilot/drivers/ardrone2_protocol.hpp"
#include "forestpilot/drivers/capture.hpp"
#include "forestpilot/drivers/h264.hpp"
#include "forestpilot/drivers/mavlink_log.hpp"
#include "forestpilot/drivers/mavlink_protocol.hpp"
#include "forestpilot/drivers/tello_protocol.hpp"

namespace forestpilot::app {
namespace {

namespace ar = drivers::ardrone2;
namespace tl = drivers::tello;
namespace cap = drivers::capture;
namespace mav = drivers::mavlink;
using Bytes = std::vector<std::uint8_t>;
using nlohmann::json;

// Files larger than this are refused (a capture of a whole flight is a few hundred MB at most).
constexpr std::uintmax_t kMaxFileBytes = std::uintmax_t{2} << 30;

struct DecodeArgs {
  std::string file;
  std::string format = "text";
  int port = 0;  // 0: the decoder's documented port
};

// The file, read whole, and its packets when it is a pcap.
struct Input {
  std::string path;
  Bytes bytes;
  bool is_pcap = false;
  cap::Pcap pcap;
};

// What a decoder found: a text listing and the same as JSON, and the counts.
struct Report {
  std::ostringstream text;
  json packets = json::array();
  json bad = json::array();  // {"index", "reason"}
  int ok = 0;
  json summary = json::object();
  std::string capture;  // what the raw file was, when the decoder tells ("tlog"); else "raw"
  void add_bad(int index, const std::string& reason) {
    bad.push_back({{"index", index}, {"reason", reason}});
    text << "#" << index << " bad: " << reason << "\n";
  }
};

Input read_input(const std::string& path) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec))
    throw Error("FILE " + path + ": no such file; give a pcap capture or a raw capture file");
  const std::uintmax_t size = std::filesystem::file_size(path, ec);
  if (ec || size > kMaxFileBytes)
    throw Error("FILE " + path +
                ": larger than 2 GiB or of unknown size; cut the capture "
                "(editcap -c)");
  std::ifstream in(path, std::ios::binary);
  Input input;
  input.path = path;
  input.bytes.resize(static_cast<std::size_t>(size));
  if (!in ||
      !in.read(reinterpret_cast<char*>(input.bytes.data()), static_cast<std::streamsize>(size)))
    throw Error("FILE " + path + ": cannot be read; check its permissions");
  if (cap::is_pcap(input.bytes) || cap::is_pcapng(input.bytes)) {
    std::string why;
    if (!cap::parse_pcap(input.bytes, input.pcap, &why))
      throw Error("FILE " + path + ": " + why + "; re-capture or cut the damaged end (editcap)");
    input.is_pcap = true;
  }
  return input;
}

std::string fmt(double v, int decimals) {
  char buf[64];
  std::snprintf(buf, sizeof(buf), "%.*f", decimals, v);
  return buf;
}

std::string hex32(std::uint32_t v, int digits = 8) {
  char buf[16];
  std::snprintf(buf, sizeof(buf), "0x%0*x", digits, v);
  return buf;
}

// the UDP payloads of a pcap from (by_source) or to `port`
std::vector<std::pair<double, Bytes>> udp_datagrams(const Input& in, int port, bool by_source,
                                                    const std::string& what) {
  std::vector<std::pair<double, Bytes>> out;
  for (const cap::Packet& p : in.pcap.packets) {
    if (p.transport != cap::Transport::udp) continue;
    if ((by_source ? p.src_port : p.dst_port) != port) continue;
    out.emplace_back(p.time_s, p.payload);
  }
  if (out.empty())
    throw Error("FILE " + in.path + ": none of its " + std::to_string(in.pcap.packets.size()) +
                " IPv4 packets is a UDP datagram " + (by_source ? "from" : "to") + " port " +
                std::to_string(port) + " (" + what + "); pass --port if the drone used another");
  return out;
}

// ---------------------------------------------------------------------------------------------
// ardrone2-navdata

std::vector<std::pair<double, Bytes>> navdata_packets(const Input& in, int port, Report& r) {
  if (in.is_pcap) return udp_datagrams(in, port, true, "navdata");
  // raw: split at each header magic (0x55667788, little endian)
  const Bytes magic = {0x88, 0x77, 0x66, 0x55};
  std::vector<std::size_t> starts;
  for (auto it = in.bytes.begin();
       (it = std::search(it, in.bytes.end(), magic.begin(), magic.end())) != in.bytes.end(); ++it)
    starts.push_back(static_cast<std::size_t>(it - in.bytes.begin()));
  if (starts.empty())
    throw Error("FILE " + in.path + ": neither a pcap nor raw navdata (no 0x55667788 header in " +
                std::to_string(in.bytes.size()) + " bytes)");
  if (starts.front() > 0) r.summary["bytes_before_first_header"] = starts.front();
  std::vector<std::pair<double, Bytes>> out;
  for (std::size_t k = 0; k < starts.size(); ++k) {
    const std::size_t end = k + 1 < starts.size() ? starts[k + 1] : in.bytes.size();
    out.emplace_back(std::nan(""), Bytes(in.bytes.begin() + static_cast<std::ptrdiff_t>(starts[k]),
                                         in.bytes.begin() + static_cast<std::ptrdiff_t>(end)));
  }
  return out;
}

// A float as the shortest text that reads back to it ("0.1", "1500", "-2.5e-07").
template <class F>
std::string shortest(F v) {
  char buf[64];
  const auto res = std::to_chars(buf, buf + sizeof(buf), v);
  return std::string(buf, res.ptr);
}

// `word` after `s`, a space between them.
void append_word(std::string& s, const std::string& word) {
  if (!s.empty()) s += ' ';
  s += word;
}

// One element of a navdata field, as JSON and as text.
json navdata_element_json(ar::NavdataType t, std::uint32_t bits) {
  if (t == ar::NavdataType::float32) return std::bit_cast<float>(bits);
  return static_cast<std::int64_t>(ar::navdata_value(t, bits));
}
std::string navdata_element_text(ar::NavdataType t, std::uint32_t bits) {
  if (t == ar::NavdataType::float32) return shortest(std::bit_cast<float>(bits));
  return std::to_string(static_cast<std::int64_t>(ar::navdata_value(t, bits)));
}

// An option's decoded fields by their SDK names: {"name": value or [values]} and "name=v" text.
json navdata_fields(const ar::NavdataOption& o, std::string& text) {
  json fields = json::object();
  for (std::size_t k = 0; k < o.fields; ++k) {
    const ar::NavdataField& f = o.layout->fields[k];
    const auto elements = o.field(k);
    std::string t;
    json v = json::array();
    for (const std::uint32_t bits : elements) {
      v.push_back(navdata_element_json(f.type, bits));
      append_word(t, navdata_element_text(f.type, bits));
    }
    fields[std::string(f.name)] = f.count == 1 ? v[0] : v;
    text += " " + std::string(f.name) + "=" + (f.count == 1 ? t : "[" + t + "]");
  }
  return fields;
}

// Every option of a packet, by its layout; a size that is not the layout's, or an unknown tag, is
// a warning of the packet (the fields that fit are decoded), not a bad packet.
void navdata_options(const ar::Navdata& nd, json& p, Report& r) {
  json options = json::array();
  json warnings = json::array();
  for (const ar::NavdataOption& o : nd.options) {
    const std::string name = o.layout ? std::string(o.layout->name) : "unknown";
    json j = {{"tag", o.tag}, {"name", name}, {"size", o.size}};
    const std::string warning = ar::navdata_option_warning(o);
    if (!o.layout) {
      j["data_bytes"] = o.data_bytes();
    } else {
      std::string text;
      j["layout_size"] = o.layout->size();
      j["fields"] = navdata_fields(o, text);
      if (o.tag != ar::kTagChecksum)
        r.text << "   " << name << " (tag " << o.tag << ", " << o.size << " bytes):" << text
               << "\n";
    }
    if (!warning.empty()) {
      j["warning"] = warning;
      warnings.push_back(warning);
      r.text << "   warning: " << warning << "\n";
    }
    options.push_back(std::move(j));
  }
  p["options"] = std::move(options);
  p["warnings"] = warnings;
  r.summary["warnings"] = r.summary.value("warnings", std::size_t{0}) + warnings.size();
}

// The demo and time options as the driver reads them (units, the control state by name).
void navdata_demo_and_time(const ar::Navdata& nd, json& p, Report& r) {
  if (nd.demo) {
    const ar::NavdataDemo& d = *nd.demo;
    const auto major = d.ctrl_state >> 16;
    p["demo"] = {{"ctrl_state", d.ctrl_state},
                 {"ctrl_state_name", ar::ctrl_state_name(major)},
                 {"battery_percent", d.battery_percent},
                 {"pitch_mdeg", d.pitch_mdeg},
                 {"roll_mdeg", d.roll_mdeg},
                 {"yaw_mdeg", d.yaw_mdeg},
                 {"altitude_mm", d.altitude_mm},
                 {"vx_mmps", d.vx_mmps},
                 {"vy_mmps", d.vy_mmps},
                 {"vz_mmps", d.vz_mmps},
                 {"frame_index", d.frame_index}};
    r.text << "   demo: " << ar::ctrl_state_name(major) << ", battery " << d.battery_percent
           << " %, pitch " << fmt(d.pitch_mdeg / 1000.0, 3) << " roll "
           << fmt(d.roll_mdeg / 1000.0, 3) << " yaw " << fmt(d.yaw_mdeg / 1000.0, 3)
           << " deg, altitude " << fmt(d.altitude_mm / 1000.0, 3) << " m, velocity "
           << fmt(d.vx_mmps / 1000.0, 3) << " " << fmt(d.vy_mmps / 1000.0, 3) << " "
           << fmt(d.vz_mmps / 1000.0, 3) << " m/s, frame " << d.frame_index << "\n";
  }
  if (nd.time_raw) {
    p["drone_time_s"] = nd.time_s();
    r.text << "   time: " << fmt(nd.time_s(), 6) << " s since boot\n";
  }
}

void decode_navdata(const Input& in, const DecodeArgs& args, Report& r) {
  const auto packets = navdata_packets(in, args.port ? args.port : 5554, r);
  int index = 0;
  for (const auto& [time, bytes] : packets) {
    ++index;
    ar::Navdata nd;
    std::string why;
    if (!ar::parse_navdata(bytes, nd, &why)) {
      r.add_bad(index, why);
      continue;
    }
    ++r.ok;
    json bits = json::array();
    std::string bit_text;
    for (int b = 0; b < 32; ++b)
      if (nd.drone_state & (1u << b)) {
        bits.push_back(ar::state_bit_name(b));
        bit_text += ' ';
        bit_text += ar::state_bit_name(b);
      }
    json p = {{"index", index},
              {"bytes", bytes.size()},
              {"sequence", nd.sequence},
              {"drone_state", nd.drone_state},
              {"state_bits", bits},
              {"vision_defined", nd.vision_defined},
              {"skipped_tags", nd.skipped_tags}};
    if (!std::isnan(time)) p["capture_time_s"] = time;
    r.text << "#" << index << " seq " << nd.sequence << " state " << hex32(nd.drone_state) << ":"
           << (bit_text.empty() ? " (none)" : bit_text) << "\n";
    navdata_demo_and_time(nd, p, r);
    navdata_options(nd, p, r);
    r.packets.push_back(std::move(p));
  }
  r.summary["packets"] = index;
}

// ---------------------------------------------------------------------------------------------
// pave

std::string frame_type_name(std::uint8_t t) {
  switch (t) {
    case ar::kFrameTypeIdr:
      return "IDR";
    case ar::kFrameTypeI:
      return "I";
    case ar::kFrameTypeP:
      return "P";
    case ar::kFrameTypeHeaders:
      return "headers";
    default:
      return "unknown(" + std::to_string(t) + ")";
  }
}

std::string codec_name(std::uint8_t c) {
  switch (c) {
    case ar::kCodecVlib:
      return "vlib";
    case ar::kCodecP264:
      return "p264";
    case ar::kCodecMpeg4Visual:
      return "mpeg4";
    case ar::kCodecMpeg4Avc:
      return "h264";
    default:
      return "unknown(" + std::to_string(c) + ")";
  }
}

void decode_pave_stream(const Bytes& stream, const std::string& name, Report& r, int& index) {
  ar::PaveStream s;
  s.feed(stream);
  ar::PaveFrame f;
  std::uint64_t garbage = 0;
  while (s.next(f)) {
    ++index;
    if (s.garbage_bytes() > garbage) {
      r.add_bad(index, std::to_string(s.garbage_bytes() - garbage) + " bytes of " + name +
                           " are not PaVE (skipped to the next \"PaVE\" signature)");
      garbage = s.garbage_bytes();
      ++index;
    }
    ++r.ok;
    const ar::PaveHeader& h = f.header;
    r.packets.push_back({{"index", index},
                         {"stream", name},
                         {"frame_number", h.frame_number},
                         {"frame_type", frame_type_name(h.frame_type)},
                         {"video_codec", codec_name(h.video_codec)},
                         {"version", h.version},
                         {"header_size", h.header_size},
                         {"payload_size", h.payload_size},
                         {"encoded_width", h.encoded_stream_width},
                         {"encoded_height", h.encoded_stream_height},
                         {"display_width", h.display_width},
                         {"display_height", h.display_height},
                         {"timestamp_ms", h.timestamp_ms},
                         {"slice", h.slice_index},
                         {"total_slices", h.total_slices},
                         {"control", h.control},
                         {"stream_id", h.stream_id}});
    r.text << "#" << index << " frame " << h.frame_number << " " << frame_type_name(h.frame_type)
           << " " << codec_name(h.video_codec) << " " << h.encoded_stream_width << "x"
           << h.encoded_stream_height << " (display " << h.display_width << "x" << h.display_height
           << "), " << h.payload_size << " bytes, t " << fmt(h.timestamp_ms / 1000.0, 3)
           << " s, slice " << int{h.slice_index} + 1 << "/" << int{h.total_slices} << "\n";
  }
  if (s.garbage_bytes() > garbage)
    r.add_bad(++index, std::to_string(s.garbage_bytes() - garbage) + " bytes of " + name +
                           " at its end are not PaVE");
  if (s.buffered() > 0)
    r.add_bad(++index, name + " ends inside a frame (" + std::to_string(s.buffered()) +
                           " bytes of an incomplete header or payload)");
  r.summary["garbage_bytes"] =
      r.summary.value("garbage_bytes", std::uint64_t{0}) + s.garbage_bytes();
  r.summary["resyncs"] = r.summary.value("resyncs", std::uint64_t{0}) + s.resyncs();
}

void decode_pave(const Input& in, const DecodeArgs& args, Report& r) {
  int index = 0;
  if (!in.is_pcap) {
    if (in.bytes.empty()) throw Error("FILE " + in.path + ": empty; nothing to decode");
    decode_pave_stream(in.bytes, "the stream", r, index);
  } else {
    const int port = args.port ? args.port : 5555;
    const auto streams = cap::tcp_streams(in.pcap, static_cast<std::uint16_t>(port));
    if (streams.empty())
      throw Error("FILE " + in.path + ": none of its " + std::to_string(in.pcap.packets.size()) +
                  " IPv4 packets is a TCP segment with data from port " + std::to_string(port) +
                  " (PaVE video); pass --port if the drone used another");
    json flows = json::array();
    for (const cap::TcpStream& s : streams) {
      const std::string name = "TCP " + cap::ip_text(s.src_ip) + ":" + std::to_string(s.src_port) +
                               " -> " + cap::ip_text(s.dst_ip) + ":" + std::to_string(s.dst_port);
      r.text << name << ": " << s.bytes.size() << " bytes, " << s.retransmitted
             << " retransmitted bytes dropped, " << s.gaps << " gaps\n";
      flows.push_back({{"name", name},
                       {"bytes", s.bytes.size()},
                       {"retransmitted", s.retransmitted},
                       {"gaps", s.gaps}});
      decode_pave_stream(s.bytes, name, r, index);
    }
    r.summary["tcp_streams"] = flows;
  }
  r.summary["frames"] = r.ok;
}

// ---------------------------------------------------------------------------------------------
// tello-state

void decode_tello_state(const Input& in, const DecodeArgs& args, Report& r) {
  std::vector<std::pair<double, Bytes>> lines;
  if (in.is_pcap) {
    lines = udp_datagrams(in, args.port ? args.port : 8890, false, "Tello state");
  } else {
    std::size_t at = 0;
    while (at < in.bytes.size()) {
      auto nl = std::find(in.bytes.begin() + static_cast<std::ptrdiff_t>(at), in.bytes.end(),
                          std::uint8_t{'\n'});
      const std::size_t end = nl == in.bytes.end()
                                  ? in.bytes.size()
                                  : static_cast<std::size_t>(nl - in.bytes.begin()) + 1;
      Bytes line(in.bytes.begin() + static_cast<std::ptrdiff_t>(at),
                 in.bytes.begin() + static_cast<std::ptrdiff_t>(end));
      at = end;
      const bool blank = line == Bytes{'\n'} || line == Bytes{'\r', '\n'};
      if (!blank) lines.emplace_back(std::nan(""), std::move(line));
    }
    if (lines.empty()) throw Error("FILE " + in.path + ": empty; nothing to decode");
  }
  int index = 0;
  for (const auto& [time, bytes] : lines) {
    ++index;
    tl::State s;
    std::string why;
    if (!tl::parse_state(bytes, s, &why)) {
      r.add_bad(index, why);
      continue;
    }
    ++r.ok;
    json p = {{"index", index},
              {"mid", s.mid},
              {"x_cm", s.x},
              {"y_cm", s.y},
              {"z_cm", s.z},
              {"mpry_deg", s.mpry},
              {"pitch_deg", s.pitch},
              {"roll_deg", s.roll},
              {"yaw_deg", s.yaw},
              {"vgx", s.vgx},
              {"vgy", s.vgy},
              {"vgz", s.vgz},
              {"templ_c", s.templ},
              {"temph_c", s.temph},
              {"tof_cm", s.tof},
              {"h_cm", s.h},
              {"bat_percent", s.bat},
              {"baro", s.baro},
              {"time_s", s.time},
              {"agx_mg", s.agx},
              {"agy_mg", s.agy},
              {"agz_mg", s.agz},
              {"lateral_velocity_left_mps", tl::lateral_velocity_left_mps(s)},
              {"yaw_left_rad", tl::yaw_left_rad(s)}};
    if (!std::isnan(time)) p["capture_time_s"] = time;
    r.packets.push_back(std::move(p));
    r.text << "#" << index << " battery " << s.bat << " %, height " << s.h << " cm, tof " << s.tof
           << " cm, pitch " << s.pitch << " roll " << s.roll << " yaw " << s.yaw << " deg, speed "
           << s.vgx << " " << s.vgy << " " << s.vgz << " (" << fmt(s.vgx * tl::kVelocityUnit_mps, 1)
           << " " << fmt(s.vgy * tl::kVelocityUnit_mps, 1) << " "
           << fmt(s.vgz * tl::kVelocityUnit_mps, 1) << " m/s), temperature " << s.templ << "-"
           << s.temph << " C, baro " << fmt(s.baro, 2) << ", motors " << s.time
           << " s, acceleration " << fmt(s.agx, 2) << " " << fmt(s.agy, 2) << " " << fmt(s.agz, 2)
           << " mg, mission pad " << s.mid << "\n";
  }
  r.summary["states"] = index;
}

// ---------------------------------------------------------------------------------------------
// h264: the Tello's video (UDP to port 11111) or a raw Annex-B stream

void decode_h264(const Input& in, const DecodeArgs& args, Report& r) {
  drivers::H264Decoder decoder;
  std::int64_t bytes = 0, chunks = 0;
  auto report_frames = [&](std::int64_t before, double time_s) {
    for (std::int64_t f = before; f < decoder.frames(); ++f) {
      ++r.ok;
      r.packets.push_back({{"index", f + 1},
                           {"width", decoder.stream_width()},
                           {"height", decoder.stream_height()},
                           {"time_s", time_s}});
      r.text << "#" << f + 1 << " frame " << decoder.stream_width() << "x"
             << decoder.stream_height();
      if (time_s >= 0) r.text << " at " << fmt(time_s, 3) << " s";
      r.text << "\n";
    }
  };
  if (!in.is_pcap) {
    if (in.bytes.empty()) throw Error("FILE " + in.path + ": empty; nothing to decode");
    // in slices of the Tello's datagram size, as the link would deliver it
    for (std::size_t i = 0; i < in.bytes.size(); i += 1460) {
      const std::int64_t before = decoder.frames();
      decoder.feed(std::span<const std::uint8_t>(in.bytes).subspan(
          i, std::min<std::size_t>(1460, in.bytes.size() - i)));
      report_frames(before, -1);
      ++chunks;
    }
    bytes = static_cast<std::int64_t>(in.bytes.size());
  } else {
    const int port = args.port ? args.port : 11111;
    const auto datagrams = udp_datagrams(in, port, false, "Tello video");
    for (const auto& [t, d] : datagrams) {
      const std::int64_t before = decoder.frames();
      decoder.feed(d);
      if (d.size() < 1460) decoder.flush();  // a short datagram ends a frame
      report_frames(before, t);
      bytes += static_cast<std::int64_t>(d.size());
      ++chunks;
    }
  }
  const std::int64_t before = decoder.frames();
  decoder.flush();
  report_frames(before, -1);
  if (decoder.errors() > 0)
    r.add_bad(static_cast<int>(decoder.frames()) + 1,
              std::to_string(decoder.errors()) +
                  " packets rejected or frames concealed by the decoder (lost or corrupt data)");
  if (decoder.frames() == 0)
    r.add_bad(1, "no frame decoded from " + std::to_string(bytes) +
                     " bytes: not an H.264 Annex-B stream, or no keyframe in it");
  r.summary["frames"] = decoder.frames();
  r.summary["bytes"] = bytes;
  r.summary["chunks"] = chunks;
  r.summary["decoder_errors"] = decoder.errors();
}

// ---------------------------------------------------------------------------------------------
// mavlink: the UDP datagrams of a pcap on the MAVLink ports, a .tlog, or a raw stream (serial)

// A field element as JSON and as text (floats as the shortest text that reads back to them).
json mavlink_number_json(const mav::FieldNumber& x) {
  switch (x.kind) {
    case mav::FieldNumber::Kind::signed_int:
      return x.i;
    case mav::FieldNumber::Kind::float32:
      return x.f32;
    case mav::FieldNumber::Kind::float64:
      return x.f64;
    default:
      return x.u;
  }
}
std::string mavlink_number_text(const mav::FieldNumber& x) {
  switch (x.kind) {
    case mav::FieldNumber::Kind::signed_int:
      return std::to_string(x.i);
    case mav::FieldNumber::Kind::float32:
      return shortest(x.f32);
    case mav::FieldNumber::Kind::float64:
      return shortest(x.f64);
    default:
      return std::to_string(x.u);
  }
}

// A char field's text as printable ASCII: any other byte, a backslash and a double quote as \xNN
// (JSON needs valid UTF-8; the text output quotes it).
std::string printable(const std::string& s) {
  std::string out;
  for (const char ch : s) {
    const auto c = static_cast<unsigned char>(ch);
    if (c >= 0x20 && c < 0x7F && c != '\\' && c != '"') {
      out += ch;
    } else {
      char buf[8];
      std::snprintf(buf, sizeof(buf), "\\x%02x", c);
      out += buf;
    }
  }
  return out;
}

// Every field of a known message by its common.xml name: {"name": value} and " name=value" text.
json mavlink_fields(const mav::Frame& f, std::string& text) {
  json fields = json::object();
  for (const mav::FieldValue& v : mav::field_values(f)) {
    const std::string name(v.def.name);
    if (v.def.type == "char") {
      const std::string t = printable(v.text);
      fields[name] = t;
      text += " " + name + "=\"" + t + "\"";
      continue;
    }
    json values = json::array();
    std::string t;
    for (const mav::FieldNumber& x : v.numbers) {
      values.push_back(mavlink_number_json(x));
      append_word(t, mavlink_number_text(x));
    }
    fields[name] = v.def.array_length == 0 ? values[0] : values;
    text += " " + name + "=" + (v.def.array_length == 0 ? t : "[" + t + "]");
  }
  return fields;
}

// The decoding of one input: one parser over every chunk, the chunks' times, the counts.
struct MavlinkRun {
  mav::Parser parser;
  Report& r;
  int index = 0;
  double time_s = std::nan("");
  std::string where;  // the chunk, for the bad ones: "UDP a:p -> b:q", "record at byte N"
  explicit MavlinkRun(Report& report) : r(report) {}
};

std::string mavlink_header_text(const mav::Frame& f) {
  return "v" + std::to_string(f.version) + " seq " + std::to_string(f.seq) + " sys " +
         std::to_string(f.sysid) + " comp " + std::to_string(f.compid) + " msg " +
         std::to_string(f.msgid);
}

json mavlink_header_json(const MavlinkRun& run, const mav::ParseResult& e) {
  const mav::Frame& f = e.frame;
  json p = {{"index", run.index},
            {"event", mav::event_name(e.event)},
            {"version", f.version},
            {"seq", f.seq},
            {"sysid", f.sysid},
            {"compid", f.compid},
            {"msgid", f.msgid},
            {"len", f.len},
            {"incompat_flags", f.incompat_flags},
            {"where", run.where}};
  if (!std::isnan(run.time_s)) p["time_s"] = run.time_s;
  return p;
}

void mavlink_bad(MavlinkRun& run, const mav::ParseResult& e) {
  const mav::Frame& f = e.frame;
  const mav::MessageInfo* info = mav::find_message(f.msgid);
  const std::string name = info ? " " + std::string(info->name) : "";
  std::string why;
  if (e.event == mav::Event::bad_crc)
    why = "CRC error: " + mavlink_header_text(f) + name + ", checksum " + hex32(f.checksum, 4) +
          " does not match its bytes (corrupt frame, dropped)";
  else if (e.event == mav::Event::unsupported_flags)
    why = mavlink_header_text(f) + name + ": incompat flags " + hex32(f.incompat_flags, 2) +
          " not understood (dropped)";
  else
    why = "a MAVLink " + std::to_string(f.version) + " frame cut short (truncated)";
  run.r.add_bad(run.index, why + " in " + run.where);
}

// One event of the parser: a frame printed by its fields, an unknown id or a signed frame listed,
// anything else bad.
void mavlink_event(MavlinkRun& run, const mav::ParseResult& e) {
  ++run.index;
  if (e.event == mav::Event::bad_crc || e.event == mav::Event::unsupported_flags ||
      e.event == mav::Event::truncated)
    return mavlink_bad(run, e);
  const mav::Frame& f = e.frame;
  json p = mavlink_header_json(run, e);
  const mav::MessageInfo* info = mav::find_message(f.msgid);
  std::string text = "#" + std::to_string(run.index);
  if (!std::isnan(run.time_s)) text += " t " + fmt(run.time_s, 6);
  text += " " + mavlink_header_text(f);
  if (e.event == mav::Event::frame) {
    std::string fields;
    p["name"] = info->name;
    p["fields"] = mavlink_fields(f, fields);
    text += " " + std::string(info->name) + ":" + fields;
  } else if (e.event == mav::Event::signed_frame) {
    text += (info ? " " + std::string(info->name) : std::string()) + " signed, " +
            std::to_string(f.len) + " payload bytes (signing is not implemented: not decoded)";
  } else {
    text += " unknown id, " + std::to_string(f.len) + " payload bytes (not in the codec)";
  }
  ++run.r.ok;
  run.r.text << text << "\n";
  run.r.packets.push_back(std::move(p));
}

// Bytes that end with a whole frame (a datagram, a record's frame, a whole raw stream): a frame
// still incomplete at their end is cut short. The bytes skipped are one bad entry.
void mavlink_chunk(MavlinkRun& run, std::span<const std::uint8_t> bytes) {
  const std::uint64_t garbage = run.parser.stats().garbage_bytes;
  mav::ParseResult e;
  while (run.parser.next(bytes, e)) mavlink_event(run, e);
  while (run.parser.flush(e)) mavlink_event(run, e);
  const std::uint64_t skipped = run.parser.stats().garbage_bytes - garbage;
  if (skipped > 0)
    run.r.add_bad(++run.index, std::to_string(skipped) + " bytes of " + run.where +
                                   " are no MAVLink frame (skipped to the next STX)");
}

std::string udp_name(const cap::Packet& p) {
  return "UDP " + cap::ip_text(p.src_ip) + ":" + std::to_string(p.src_port) + " -> " +
         cap::ip_text(p.dst_ip) + ":" + std::to_string(p.dst_port);
}

void mavlink_pcap(const Input& in, const DecodeArgs& args, MavlinkRun& run) {
  const std::vector<int> ports =
      args.port ? std::vector<int>{args.port} : std::vector<int>{14540, 14550, 14580};
  auto on_port = [&](int port) {
    return std::find(ports.begin(), ports.end(), port) != ports.end();
  };
  std::size_t datagrams = 0;
  for (const cap::Packet& p : in.pcap.packets) {
    if (p.transport != cap::Transport::udp || !(on_port(p.src_port) || on_port(p.dst_port)))
      continue;
    ++datagrams;
    run.time_s = p.time_s;
    run.where = udp_name(p);
    mavlink_chunk(run, p.payload);
  }
  if (datagrams == 0)
    throw Error("FILE " + in.path + ": none of its " + std::to_string(in.pcap.packets.size()) +
                " IPv4 packets is a UDP datagram to or from port " +
                (args.port ? std::to_string(args.port) : std::string("14540, 14550 or 14580")) +
                " (MAVLink); pass --port if the vehicle used another");
  run.r.summary["datagrams"] = datagrams;
}

void mavlink_tlog(const Input& in, MavlinkRun& run) {
  std::size_t records = 0, cut = 0, garbage = 0;
  mav::TlogItem item;
  for (std::size_t at = 0; mav::next_tlog_item(in.bytes, at, item); at += item.size) {
    if (item.kind == mav::TlogItemKind::garbage) {
      garbage += item.size;
      run.r.add_bad(++run.index, std::to_string(item.size) + " bytes at byte " +
                                     std::to_string(item.offset) +
                                     " are no tlog record (skipped to the next timestamp and STX)");
      continue;
    }
    ++(item.kind == mav::TlogItemKind::record ? records : cut);
    run.time_s = static_cast<double>(item.time_us) * 1e-6;
    run.where = "the record at byte " + std::to_string(item.offset);
    mavlink_chunk(run, item.frame);
  }
  if (records + cut == 0)
    throw Error("FILE " + in.path +
                ": no tlog record (an 8-byte big-endian time in microseconds "
                "since 1970, then a MAVLink STX 0xFD or 0xFE) in its " +
                std::to_string(in.bytes.size()) +
                " bytes; give a .tlog of QGroundControl or "
                "MAVProxy, a pcap, or a raw MAVLink stream");
  run.r.summary["records"] = records;
  run.r.summary["cut_records"] = cut;
  run.r.summary["log_garbage_bytes"] = garbage;
}

bool is_tlog(const Input& in) {
  return mav::looks_like_tlog(in.bytes) || std::filesystem::path(in.path).extension() == ".tlog";
}

void mavlink_stream(const Input& in, MavlinkRun& run) {
  const bool any_stx = std::any_of(in.bytes.begin(), in.bytes.end(), [](std::uint8_t b) {
    return b == mav::kStx || b == mav::kStxV1;
  });
  if (!any_stx)
    throw Error("FILE " + in.path +
                ": neither a pcap, a tlog nor a MAVLink stream (no STX 0xFD "
                "or 0xFE in its " +
                std::to_string(in.bytes.size()) + " bytes); give a capture of the vehicle's link");
  run.where = "the stream";
  mavlink_chunk(run, in.bytes);
}

void decode_mavlink(const Input& in, const DecodeArgs& args, Report& r) {
  MavlinkRun run(r);
  if (in.is_pcap) {
    mavlink_pcap(in, args, run);
  } else if (in.bytes.empty()) {
    throw Error("FILE " + in.path + ": empty; nothing to decode");
  } else if (is_tlog(in)) {
    r.capture = "tlog";
    mavlink_tlog(in, run);
  } else {
    mavlink_stream(in, run);
  }
  const mav::ParseStats& s = run.parser.stats();
  r.summary["frames"] = s.frames;
  r.summary["frames_v1"] = s.frames_v1;
  r.summary["bad_crc"] = s.bad_crc;
  r.summary["signed_frames"] = s.signed_frame;
  r.summary["unknown_ids"] = s.unknown_message;
  r.summary["unsupported_flags"] = s.unsupported_flags;
  r.summary["truncated"] = s.truncated;
  r.summary["bytes_skipped"] = s.garbage_bytes;
}

// ---------------------------------------------------------------------------------------------

using Decoder = void (*)(const Input&, const DecodeArgs&, Report&);

void run_decode(const std::string& kind, Decoder decoder, const DecodeArgs& args) {
  if (args.format != "text" && args.format != "json")
    throw Error("--format '" + args.format + "': use text or json");
  if (args.port < 0 || args.port > 65535)
    throw Error("--port " + std::to_string(args.port) + ": not a port in 1-65535");
  const Input in = read_input(args.file);
  Report r;
  decoder(in, args, r);
  const auto bad = r.bad.size();
  const std::string capture = in.is_pcap ? "pcap" : r.capture.empty() ? "raw" : r.capture;
  if (args.format == "json") {
    json doc = {{"kind", kind},         {"file", args.file},   {"capture", capture},
                {"ok", r.ok},           {"bad", bad},          {"bad_packets", r.bad},
                {"packets", r.packets}, {"summary", r.summary}};
    if (in.is_pcap)
      doc["pcap"] = {{"link_type", in.pcap.link_type},
                     {"records", in.pcap.records},
                     {"skipped", in.pcap.skipped}};
    std::fputs((doc.dump(1) + "\n").c_str(), stdout);
  } else {
    std::ostringstream out;
    out << r.text.str();
    out << kind << " " << args.file << " (" << capture << "): " << r.ok << " ok, " << bad
        << " bad\n";
    for (const auto& b : r.bad)
      out << "  bad #" << b["index"].get<int>() << ": " << b["reason"].get<std::string>() << "\n";
    std::fputs(out.str().c_str(), stdout);
  }
  std::fflush(stdout);
  if (bad > 0) throw CommandExit{1};
}

struct DecoderEntry {
  const char* name;
  const char* help;
  Decoder decoder;
  const char* file_help = "Capture file: classic pcap or raw";
};

}  // namespace

void add_drone_command(CLI::App& app) {
  auto* drone = app.add_subcommand("drone", "Tools for the drone drivers' traffic");
  drone->require_subcommand(1);
  auto* decode = drone->add_subcommand(
      "decode",
      "Print what a capture (pcap, tlog or raw) of a drone's traffic holds, packet by packet");
  decode->require_subcommand(1);
  static constexpr DecoderEntry kDecoders[] = {
      {"ardrone2-navdata",
       "AR.Drone 2.0 navdata: pcap (UDP from port 5554) or raw packets concatenated",
       decode_navdata},
      {"pave", "AR.Drone 2.0 PaVE video framing: pcap (TCP from port 5555) or the raw stream",
       decode_pave},
      {"tello-state", "Tello state strings: pcap (UDP to port 8890) or one string per line",
       decode_tello_state},
      {"h264", "H.264 video (the Tello's): pcap (UDP to port 11111) or a raw Annex-B stream",
       decode_h264},
      {"mavlink",
       "MAVLink 1 and 2 frames (PX4, ArduPilot): pcap (UDP to or from port 14540, 14550 or "
       "14580), a telemetry log (.tlog of QGroundControl or MAVProxy, found by its content) or "
       "a raw stream; every field of the messages the codec knows, by name",
       decode_mavlink, "Capture file: classic pcap, .tlog or a raw MAVLink stream"},
  };
  for (const DecoderEntry& d : kDecoders) {
    auto args = std::make_shared<DecodeArgs>();
    auto* cmd = decode->add_subcommand(d.name, d.help);
    cmd->add_option("FILE", args->file, d.file_help)->required();
    cmd->add_option("--format", args->format, "text or json")->capture_default_str();
    cmd->add_option("--port", args->port, "The drone's port instead of the documented one");
    const std::string name = d.name;
    const Decoder decoder = d.decoder;
    cmd->callback([args, name, decoder] { run_decode(name, decoder, *args); });
  }
}

}  // namespace forestpilot::app
