// Tests apps/drone_command.cpp: `forestpilot drone decode` on raw and pcap captures it writes
// (little and big endian, Ethernet and Linux cooked) and on MAVLink telemetry logs, and its errors.
#include <gtest/gtest.h>
#include <unistd.h>

#include <array>
#include <bit>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <opencv2/imgproc.hpp>
#include <string>
#include <vector>

#include "command_runner.hpp"
#include "forestpilot/drivers/ardrone2_protocol.hpp"
#include "forestpilot/drivers/h264.hpp"
#include "forestpilot/drivers/mavlink_log.hpp"
#include "forestpilot/drivers/mavlink_protocol.hpp"
#include "forestpilot/drivers/tello_protocol.hpp"

namespace forestpilot {
namespace {

using testing::run_forestpilot;
using Bytes = std::vector<std::uint8_t>;
namespace ar = drivers::ardrone2;

// ---- a small pcap writer, from the libpcap file format
void put(Bytes& b, std::uint64_t v, int n, bool big) {
  for (int i = 0; i < n; ++i) {
    const int shift = big ? 8 * (n - 1 - i) : 8 * i;
    b.push_back(static_cast<std::uint8_t>((v >> shift) & 0xFF));
  }
}

struct PcapWriter {
  bool big = false;
  std::uint32_t link = 1;  // 1 Ethernet, 113 Linux cooked
  Bytes file;
  PcapWriter(bool big_endian, std::uint32_t link_type) : big(big_endian), link(link_type) {
    put(file, 0xA1B2C3D4, 4, big);
    put(file, 2, 2, big);
    put(file, 4, 2, big);
    put(file, 0, 4, big);
    put(file, 0, 4, big);
    put(file, 65535, 4, big);
    put(file, link, 4, big);
  }
  // one IPv4 packet, UDP (proto 17) or TCP (proto 6), from 192.168.1.1:sport to .2:dport
  void add(int proto, std::uint16_t sport, std::uint16_t dport, const Bytes& payload,
           std::uint32_t tcp_seq = 0) {
    Bytes l4;
    put(l4, sport, 2, true);
    put(l4, dport, 2, true);
    if (proto == 17) {
      put(l4, 8 + payload.size(), 2, true);
      put(l4, 0, 2, true);
    } else {
      put(l4, tcp_seq, 4, true);
      put(l4, 0, 4, true);      // ack
      l4.push_back(5 << 4);     // data offset 5 words
      l4.push_back(0x18);       // PSH ACK
      put(l4, 65535, 2, true);  // window
      put(l4, 0, 4, true);      // checksum, urgent
    }
    l4.insert(l4.end(), payload.begin(), payload.end());
    Bytes ip = {0x45, 0x00};
    put(ip, 20 + l4.size(), 2, true);
    put(ip, 0, 2, true);       // id
    put(ip, 0x4000, 2, true);  // don't fragment
    ip.push_back(64);          // ttl
    ip.push_back(static_cast<std::uint8_t>(proto));
    put(ip, 0, 2, true);  // header checksum (not checked)
    put(ip, 0xC0A80101, 4, true);
    put(ip, 0xC0A80102, 4, true);
    ip.insert(ip.end(), l4.begin(), l4.end());
    Bytes frame;
    if (link == 1) {
      for (int i = 0; i < 12; ++i) frame.push_back(static_cast<std::uint8_t>(i));  // MACs
      put(frame, 0x0800, 2, true);
    } else {
      put(frame, 0, 2, true);  // packet type: to us
      put(frame, 1, 2, true);  // ARPHRD_ETHER
      put(frame, 6, 2, true);
      for (int i = 0; i < 8; ++i) frame.push_back(static_cast<std::uint8_t>(i));
      put(frame, 0x0800, 2, true);
    }
    frame.insert(frame.end(), ip.begin(), ip.end());
    put(file, 1700000000, 4, big);
    put(file, 250000, 4, big);
    put(file, frame.size(), 4, big);
    put(file, frame.size(), 4, big);
    file.insert(file.end(), frame.begin(), frame.end());
  }
};

Bytes navdata(std::uint32_t seq, bool flying) {
  ar::Navdata nd;
  nd.sequence = seq;
  nd.drone_state = (flying ? ar::state_bit::flying : 0) | ar::state_bit::battery_low;
  ar::NavdataDemo d;
  d.ctrl_state = (flying ? ar::kCtrlHovering : ar::kCtrlLanded) << 16;
  d.battery_percent = 42;
  d.altitude_mm = 1500;
  nd.demo = d;
  nd.time_raw = (3u << 21) | 500000u;
  return ar::encode_navdata(nd);
}

Bytes text_bytes(const std::string& s) {
  return Bytes(s.begin(), s.end());
}

const std::string kState =
    "mid:-2;x:-200;y:-200;z:-200;mpry:0,0,0;pitch:1;roll:-2;yaw:-45;vgx:5;vgy:-3;vgz:0;templ:62;"
    "temph:64;tof:10;h:0;bat:87;baro:186.71;time:0;agx:-15.00;agy:8.00;agz:-998.00;\r\n";

class DroneCommand : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = std::filesystem::temp_directory_path() /
           ("forestpilot_drone_" + std::to_string(::getpid()));
    std::filesystem::create_directories(dir_);
  }
  void TearDown() override { std::filesystem::remove_all(dir_); }
  std::string write(const std::string& name, const Bytes& b) {
    const auto p = (dir_ / name).string();
    std::ofstream(p, std::ios::binary)
        .write(reinterpret_cast<const char*>(b.data()), static_cast<std::streamsize>(b.size()));
    return p;
  }
  std::filesystem::path dir_;
};

TEST_F(DroneCommand, RawNavdataListsPacketsStateBitsAndTheBadOne) {
  Bytes raw = navdata(1, false);
  Bytes second = navdata(2, true);
  raw.insert(raw.end(), second.begin(), second.end());
  Bytes broken = navdata(3, true);
  broken[30] ^= 0xFF;  // inside the demo option: the checksum no longer matches
  raw.insert(raw.end(), broken.begin(), broken.end());
  const auto r = run_forestpilot("drone decode ardrone2-navdata " + write("nav.raw", raw));
  EXPECT_EQ(r.exit_code, 1) << r.output;  // a bad packet
  EXPECT_NE(r.output.find("#1 seq 1 state 0x00008000: battery_low"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("#2 seq 2 state 0x00008001: flying battery_low"), std::string::npos);
  EXPECT_NE(r.output.find("hovering, battery 42 %"), std::string::npos);
  EXPECT_NE(r.output.find("altitude 1.500 m"), std::string::npos);
  EXPECT_NE(r.output.find("time: 3.500000 s"), std::string::npos);
  EXPECT_NE(r.output.find("2 ok, 1 bad"), std::string::npos);
  EXPECT_NE(r.output.find("bad #3: navdata option at byte"), std::string::npos);
  EXPECT_NE(r.output.find("checksum"), std::string::npos);
}

TEST_F(DroneCommand, PcapNavdataIsReadFromEthernetAndJsonHasTheFields) {
  for (const bool big : {false, true}) {
    PcapWriter w(big, 1);
    w.add(17, 5554, 40000, navdata(7, true));
    w.add(17, 40000, 5554, {1, 0, 0, 0});  // the client's wake-up datagram: not from 5554
    w.add(6, 5555, 40001, {1, 2, 3});      // video, not navdata
    w.add(17, 5554, 40000, navdata(8, true));
    const auto r = run_forestpilot("drone decode ardrone2-navdata --format json " +
                                   write(big ? "be.pcap" : "le.pcap", w.file));
    ASSERT_EQ(r.exit_code, 0) << r.output;
    const auto doc = nlohmann::json::parse(r.output);
    EXPECT_EQ(doc["capture"], "pcap");
    EXPECT_EQ(doc["ok"], 2);
    EXPECT_EQ(doc["bad"], 0);
    EXPECT_EQ(doc["pcap"]["records"], 4);
    EXPECT_EQ(doc["packets"][0]["sequence"], 7);
    EXPECT_EQ(doc["packets"][1]["state_bits"][0], "flying");
    EXPECT_EQ(doc["packets"][0]["demo"]["ctrl_state_name"], "hovering");
    EXPECT_EQ(doc["packets"][0]["demo"]["altitude_mm"], 1500);
    EXPECT_DOUBLE_EQ(doc["packets"][0]["capture_time_s"].get<double>(), 1700000000.25);
  }
}

TEST_F(DroneCommand, PaveFromATcpStreamSplitRetransmittedAndWithGarbage) {
  ar::PaveHeader h;
  h.encoded_stream_width = 640;
  h.encoded_stream_height = 368;
  h.display_width = 640;
  h.display_height = 360;
  Bytes stream;
  for (std::uint32_t k = 0; k < 3; ++k) {
    h.frame_number = k;
    h.frame_type = k == 0 ? ar::kFrameTypeIdr : ar::kFrameTypeP;
    const Bytes f = ar::encode_pave(h, Bytes(100 + k, 0x42));
    stream.insert(stream.end(), f.begin(), f.end());
    if (k == 1) stream.insert(stream.end(), {'j', 'u', 'n', 'k'});
  }
  // in segments of 50 bytes, one of them sent twice
  PcapWriter w(false, 113);
  for (std::size_t at = 0; at < stream.size(); at += 50) {
    const Bytes seg(stream.begin() + static_cast<std::ptrdiff_t>(at),
                    stream.begin() + static_cast<std::ptrdiff_t>(std::min(at + 50, stream.size())));
    w.add(6, 5555, 40001, seg, 1000 + static_cast<std::uint32_t>(at));
    if (at == 100) w.add(6, 5555, 40001, seg, 1000 + static_cast<std::uint32_t>(at));
  }
  const auto r = run_forestpilot("drone decode pave " + write("video.pcap", w.file));
  EXPECT_EQ(r.exit_code, 1) << r.output;  // the junk is a bad packet
  EXPECT_NE(r.output.find("50 retransmitted bytes dropped"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("frame 0 IDR h264 640x368 (display 640x360), 100 bytes"),
            std::string::npos)
      << r.output;
  EXPECT_NE(r.output.find("frame 2 P h264"), std::string::npos);
  EXPECT_NE(r.output.find("3 ok, 1 bad"), std::string::npos);
  EXPECT_NE(r.output.find("4 bytes of TCP 192.168.1.1:5555 -> 192.168.1.2:40001 are not PaVE"),
            std::string::npos);
  // the same stream as a raw file, cut inside the last frame
  stream.resize(stream.size() - 10);
  const auto raw = run_forestpilot("drone decode pave --format json " + write("video.raw", stream));
  EXPECT_EQ(raw.exit_code, 1) << raw.output;
  const auto doc = nlohmann::json::parse(raw.output);
  EXPECT_EQ(doc["ok"], 2);
  EXPECT_EQ(doc["summary"]["garbage_bytes"], 4);
  EXPECT_NE(doc["bad_packets"][1]["reason"].get<std::string>().find("ends inside a frame"),
            std::string::npos);
}

TEST_F(DroneCommand, TelloStateFromLinesAndFromABigEndianCookedPcap) {
  const std::string bad = "mid:-1;bat:101;\r\n";
  const auto r = run_forestpilot("drone decode tello-state " +
                                 write("state.txt", text_bytes(kState + "\r\n" + bad + kState)));
  EXPECT_EQ(r.exit_code, 1) << r.output;
  EXPECT_NE(r.output.find("#1 battery 87 %, height 0 cm, tof 10 cm, pitch 1 roll -2 yaw -45 deg, "
                          "speed 5 -3 0 (0.5 -0.3 0.0 m/s)"),
            std::string::npos)
      << r.output;
  EXPECT_NE(r.output.find("2 ok, 1 bad"), std::string::npos);
  EXPECT_NE(r.output.find("bad #2: Tello state field 'bat'"), std::string::npos);

  PcapWriter w(true, 113);
  w.add(17, 8889, 8890, text_bytes(kState));
  w.add(17, 8889, 8890, text_bytes(kState));
  w.add(17, 40000, 8889, text_bytes("command"));  // a command, not state
  const auto p =
      run_forestpilot("drone decode tello-state --format json " + write("tello.pcap", w.file));
  ASSERT_EQ(p.exit_code, 0) << p.output;
  const auto doc = nlohmann::json::parse(p.output);
  EXPECT_EQ(doc["ok"], 2);
  EXPECT_EQ(doc["packets"][0]["bat_percent"], 87);
  EXPECT_DOUBLE_EQ(doc["packets"][0]["lateral_velocity_left_mps"].get<double>(), 0.3);
}

TEST_F(DroneCommand, MissingCorruptOrEmptyFilesAreErrorsWithExitTwo) {
  auto r = run_forestpilot("drone decode ardrone2-navdata " + (dir_ / "none.pcap").string());
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.output.find("no such file"), std::string::npos) << r.output;

  PcapWriter w(false, 1);
  w.add(17, 5554, 40000, navdata(1, false));
  Bytes cut = w.file;
  cut.resize(cut.size() - 5);
  r = run_forestpilot("drone decode ardrone2-navdata " + write("cut.pcap", cut));
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.output.find("truncated file"), std::string::npos) << r.output;

  r = run_forestpilot("drone decode tello-state " + write("nav_as_tello.pcap", w.file));
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.output.find("to port 8890"), std::string::npos) << r.output;

  r = run_forestpilot("drone decode ardrone2-navdata " + write("text.raw", text_bytes("hello")));
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.output.find("no 0x55667788 header"), std::string::npos) << r.output;

  r = run_forestpilot("drone decode pave " + write("empty.raw", {}));
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.output.find("empty"), std::string::npos) << r.output;

  Bytes ng = {0x0A, 0x0D, 0x0D, 0x0A, 0, 0, 0, 0};
  r = run_forestpilot("drone decode pave " + write("x.pcapng", ng));
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.output.find("editcap"), std::string::npos) << r.output;

  r = run_forestpilot("drone decode pave --format xml " + write("v.raw", {1}));
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.output.find("text or json"), std::string::npos) << r.output;
}

TEST_F(DroneCommand, H264FramesOfARawStreamAndOfTelloDatagramsAreCounted) {
  // six frames of a moving square, the Tello's stream
  drivers::H264Encoder encoder({.width = 320, .height = 240, .rate_hz = 30, .gop = 3, .crf = 23});
  Bytes stream;
  PcapWriter w(false, 1);
  for (int i = 0; i < 6; ++i) {
    cv::Mat frame(240, 320, CV_8UC3, cv::Scalar(40, 90, 30));
    cv::rectangle(frame, cv::Rect(20 + 10 * i, 60, 50, 50), cv::Scalar(200, 220, 240), -1);
    const auto au = encoder.encode(frame);
    stream.insert(stream.end(), au.begin(), au.end());
    for (std::size_t k = 0; k < au.size(); k += 1460)
      w.add(17, 40000, 11111,
            Bytes(au.begin() + static_cast<std::ptrdiff_t>(k),
                  au.begin() + static_cast<std::ptrdiff_t>(std::min(au.size(), k + 1460))));
  }
  auto r = run_forestpilot("drone decode h264 " + write("video.h264", stream));
  EXPECT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("#6 frame 320x240"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("6 ok, 0 bad"), std::string::npos) << r.output;

  r = run_forestpilot("drone decode h264 --format json " + write("video.pcap", w.file));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const auto doc = nlohmann::json::parse(r.output);
  EXPECT_EQ(doc["summary"]["frames"], 6);
  EXPECT_EQ(doc["summary"]["decoder_errors"], 0);

  r = run_forestpilot("drone decode h264 " + write("noise.h264", text_bytes("not a video")));
  EXPECT_EQ(r.exit_code, 1) << r.output;
  EXPECT_NE(r.output.find("no frame decoded"), std::string::npos) << r.output;
}

// ---- navdata options, written by hand from navdata_common.h
void le(Bytes& b, std::uint32_t v, int n) {
  put(b, v, n, false);
}
void lef(Bytes& b, float v) {
  put(b, std::bit_cast<std::uint32_t>(v), 4, false);
}

// a full-navdata packet: raw_measures, pwm cut to 60 bytes (its layout: 76), wifi, tag 40
Bytes full_navdata() {
  Bytes b;
  for (const std::uint32_t v : {0x55667788u, 1u, 9u, 0u}) le(b, v, 4);  // header: flying, seq 9
  le(b, 2, 2);
  le(b, 52, 2);  // raw_measures
  for (const int v : {2040, 2050, 2510, -12, 34, -56, 7, -8})
    le(b, static_cast<std::uint32_t>(v), 2);
  le(b, 12150, 4);  // vbat_raw
  for (const int v : {100, 200, 300, 400, 500, 600, 700, 1, 2})
    le(b, static_cast<std::uint32_t>(v), 2);
  le(b, 123456, 4);                            // sum_echo
  le(b, static_cast<std::uint32_t>(-789), 4);  // alt_temp_raw
  le(b, static_cast<std::uint32_t>(-41), 2);   // gradient
  le(b, 9, 2);
  le(b, 60, 2);                                               // pwm, 16 bytes short
  for (std::uint8_t m = 1; m <= 8; ++m) b.push_back(m * 10);  // motor1-4, sat_motor1-4
  for (const float v : {1.25f, -0.5f, 2.0f, -3.0f}) lef(b, v);
  for (const int v : {-100, 200, -300}) le(b, static_cast<std::uint32_t>(v), 4);
  lef(b, 0.125f);
  for (const int v : {1, -2, 3}) le(b, static_cast<std::uint32_t>(v), 4);
  lef(b, 4.5f);
  for (const std::uint32_t v : {26u, 8u}) le(b, v, 2);  // wifi
  le(b, 3, 4);
  for (const std::uint32_t v : {40u, 6u}) le(b, v, 2);  // not in the SDK
  b.insert(b.end(), {0xAB, 0xCD});
  std::uint32_t sum = 0;
  for (const std::uint8_t x : b) sum += x;
  for (const std::uint32_t v : {0xFFFFu, 8u}) le(b, v, 2);
  le(b, sum, 4);
  return b;
}

TEST_F(DroneCommand, NavdataOptionsAreListedByTheirSdkNamesWithSizeWarnings) {
  const std::string file = write("full.raw", full_navdata());
  auto r = run_forestpilot("drone decode ardrone2-navdata " + file);
  EXPECT_EQ(r.exit_code, 0) << r.output;  // warnings, not bad packets
  EXPECT_NE(
      r.output.find("raw_measures (tag 2, 52 bytes): raw_accs=[2040 2050 2510] raw_gyros=[-12 "
                    "34 -56] raw_gyros_110=[7 -8] vbat_raw=12150"),
      std::string::npos)
      << r.output;
  EXPECT_NE(r.output.find("alt_temp_raw=-789 gradient=-41\n"), std::string::npos);
  EXPECT_NE(r.output.find("pwm (tag 9, 60 bytes): motor1=10"), std::string::npos);
  EXPECT_NE(r.output.find("yaw_u_I=0.125"), std::string::npos);
  EXPECT_NE(r.output.find("u_gaz_planif=4.5\n"), std::string::npos);  // the last field that fits
  EXPECT_NE(r.output.find("warning: option pwm (tag 9) is 60 bytes, its layout 76: 20 of 26"),
            std::string::npos);
  EXPECT_NE(r.output.find("wifi (tag 26, 8 bytes): link_quality=3"), std::string::npos);
  EXPECT_NE(r.output.find("warning: option tag 40 is not documented (SDK 2.0): size 6, 2 data"),
            std::string::npos);
  EXPECT_NE(r.output.find("1 ok, 0 bad"), std::string::npos);
  r = run_forestpilot("drone decode ardrone2-navdata --format json " + file);
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const auto doc = nlohmann::json::parse(r.output);
  const auto& options = doc["packets"][0]["options"];
  ASSERT_EQ(options.size(), 5u);
  EXPECT_EQ(options[0]["name"], "raw_measures");
  EXPECT_EQ(options[0]["fields"]["vbat_raw"], 12150);
  EXPECT_EQ(options[0]["fields"]["raw_gyros"][2], -56);
  EXPECT_EQ(options[1]["size"], 60);
  EXPECT_EQ(options[1]["layout_size"], 76);
  EXPECT_EQ(options[1]["fields"]["vz_ref"], -3.0);
  EXPECT_FALSE(options[1]["fields"].contains("current_motor1"));
  EXPECT_NE(options[1]["warning"].get<std::string>().find("20 of 26 fields"), std::string::npos);
  EXPECT_EQ(options[3]["name"], "unknown");
  EXPECT_EQ(options[3]["data_bytes"], 2);
  EXPECT_EQ(options[4]["name"], "cks");
  EXPECT_EQ(doc["packets"][0]["warnings"].size(), 2u);
  EXPECT_EQ(doc["summary"]["warnings"], 2);
}

// ---- MAVLink
namespace mav = drivers::mavlink;

// HEARTBEAT of a PX4 quadrotor, written from the MAVLink 2 serialization, checksum by hand
const Bytes kHeartbeat = {0xFD, 0x09, 0x00, 0x00, 0x05, 0x01, 0x01, 0x00, 0x00, 0x00, 0x00,
                          0x00, 0x03, 0x00, 0x02, 0x0C, 0x51, 0x04, 0x03, 0xB9, 0x58};
constexpr std::uint64_t kT0_us = 1700000000123456ull;

Bytes attitude_frame() {
  mav::Attitude a;
  a.time_boot_ms = 4321;
  a.roll = 0.1f;
  a.yaw = -3.0f;
  return mav::encode_frame({.seq = 6, .sysid = 1, .compid = 1}, a);
}

// HEARTBEAT signed: the incompat flag, its checksum again, 13 signature bytes
Bytes signed_heartbeat() {
  Bytes f = kHeartbeat;
  f[2] = mav::kIncompatSigned;
  const std::uint16_t crc = mav::crc_accumulate(mav::find_message(0)->crc_extra,
                                                mav::crc16(std::span(f).subspan(1, f.size() - 3)));
  f[f.size() - 2] = static_cast<std::uint8_t>(crc);
  f[f.size() - 1] = static_cast<std::uint8_t>(crc >> 8);
  f.insert(f.end(), 13, 0x5A);
  return f;
}

Bytes unknown_frame() {  // BATTERY_STATUS (147) is not in the codec
  std::array<std::uint8_t, mav::kMaxFrame> out{};
  const Bytes payload = {1, 2, 3, 4};
  const auto n = mav::write_frame({.seq = 9, .sysid = 1, .compid = 1}, 147, 154, payload, out);
  return Bytes(out.begin(), out.begin() + static_cast<std::ptrdiff_t>(n));
}

Bytes small_tlog() {
  const auto text =
      mav::encode_frame({.seq = 7, .sysid = 1, .compid = 1},
                        mav::Statustext::with_text(mav::mav_severity::info, "Armed \"\xB0\""));
  Bytes log;
  std::uint64_t t = kT0_us;
  for (const Bytes& f : {kHeartbeat, attitude_frame(), text, unknown_frame(), signed_heartbeat()}) {
    const Bytes r = mav::tlog_record(t, f);
    log.insert(log.end(), r.begin(), r.end());
    t += 250000;
  }
  return log;
}

TEST_F(DroneCommand, MavlinkTlogFramesAreListedFieldByField) {
  // a .bin: found to be a tlog by its content
  const std::string file = write("flight.bin", small_tlog());
  auto r = run_forestpilot("drone decode mavlink " + file);
  EXPECT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("#1 t 1700000000.123456 v2 seq 5 sys 1 comp 1 msg 0 HEARTBEAT: type=2 "
                          "autopilot=12 base_mode=81 custom_mode=196608 system_status=4 "
                          "mavlink_version=3\n"),
            std::string::npos)
      << r.output;
  EXPECT_NE(r.output.find("#2 t 1700000000.373456 v2 seq 6 sys 1 comp 1 msg 30 ATTITUDE: "
                          "time_boot_ms=4321 roll=0.1 pitch=0 yaw=-3"),
            std::string::npos);
  // bytes that are not printable ASCII, and quotes, escaped
  EXPECT_NE(r.output.find("STATUSTEXT: severity=6 text=\"Armed \\x22\\xb0\\x22\" id=0 chunk_seq=0"),
            std::string::npos);
  EXPECT_NE(r.output.find("msg 147 unknown id, 4 payload bytes"), std::string::npos);
  EXPECT_NE(r.output.find("msg 0 HEARTBEAT signed"), std::string::npos);
  EXPECT_NE(r.output.find("(tlog): 5 ok, 0 bad"), std::string::npos);
  r = run_forestpilot("drone decode mavlink --format json " + file);
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const auto doc = nlohmann::json::parse(r.output);
  EXPECT_EQ(doc["capture"], "tlog");
  EXPECT_EQ(doc["summary"]["records"], 5);
  EXPECT_EQ(doc["summary"]["frames"], 3);
  EXPECT_EQ(doc["summary"]["unknown_ids"], 1);
  EXPECT_EQ(doc["summary"]["signed_frames"], 1);
  EXPECT_EQ(doc["summary"]["bad_crc"], 0);
  const auto& hb = doc["packets"][0];
  EXPECT_EQ(hb["name"], "HEARTBEAT");
  EXPECT_EQ(hb["fields"]["custom_mode"], 196608);
  EXPECT_DOUBLE_EQ(hb["time_s"].get<double>(), 1700000000.123456);
  EXPECT_EQ(doc["packets"][1]["fields"]["roll"].get<float>(), 0.1f);
  EXPECT_EQ(doc["packets"][2]["fields"]["text"], "Armed \\x22\\xb0\\x22");
  EXPECT_EQ(doc["packets"][3]["event"], "unknown_message");
  EXPECT_EQ(doc["packets"][3]["msgid"], 147);
}

TEST_F(DroneCommand, MavlinkDamagedTlogListsTheBadFramesAndRecords) {
  Bytes log = small_tlog();
  log[8 + 12] ^= 0x01;  // inside the first HEARTBEAT's payload: its checksum fails
  log.insert(log.begin() + 29, {'j', 'u', 'n', 'k'});  // between the first two records
  log.resize(log.size() - 20);                         // the signed HEARTBEAT cut short
  const auto r = run_forestpilot("drone decode mavlink " + write("flight.tlog", log));
  EXPECT_EQ(r.exit_code, 1) << r.output;
  EXPECT_NE(r.output.find("CRC error: v2 seq 5 sys 1 comp 1 msg 0 HEARTBEAT"), std::string::npos)
      << r.output;
  EXPECT_NE(r.output.find("4 bytes at byte 29 are no tlog record"), std::string::npos);
  EXPECT_NE(r.output.find("cut short (truncated) in the record at byte"), std::string::npos);
  EXPECT_NE(r.output.find("msg 30 ATTITUDE"), std::string::npos);  // the others still decoded
  EXPECT_NE(r.output.find("3 ok,"), std::string::npos);
}

TEST_F(DroneCommand, MavlinkDatagramsOfAPcapOnTheDocumentedPortsOrOnePassed) {
  PcapWriter w(false, 1);
  Bytes two = kHeartbeat;
  const Bytes att = attitude_frame();
  two.insert(two.end(), att.begin(), att.end());
  w.add(17, 14580, 14540, two);         // PX4 to the offboard port: two frames
  w.add(17, 40000, 14550, kHeartbeat);  // a ground station's
  w.add(17, 40000, 5000, kHeartbeat);   // not a MAVLink port
  const std::string file = write("px4.pcap", w.file);
  auto r = run_forestpilot("drone decode mavlink --format json " + file);
  ASSERT_EQ(r.exit_code, 0) << r.output;
  auto doc = nlohmann::json::parse(r.output);
  EXPECT_EQ(doc["summary"]["datagrams"], 2);
  EXPECT_EQ(doc["summary"]["frames"], 3);
  EXPECT_EQ(doc["packets"][1]["name"], "ATTITUDE");
  EXPECT_EQ(doc["packets"][1]["where"], "UDP 192.168.1.1:14580 -> 192.168.1.2:14540");
  EXPECT_DOUBLE_EQ(doc["packets"][2]["time_s"].get<double>(), 1700000000.25);
  r = run_forestpilot("drone decode mavlink --port 5000 " + file);
  EXPECT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("(pcap): 1 ok, 0 bad"), std::string::npos) << r.output;
  r = run_forestpilot("drone decode mavlink --port 6000 " + file);
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_NE(r.output.find("to or from port 6000"), std::string::npos) << r.output;
}

TEST_F(DroneCommand, MavlinkMissingEmptyOrForeignFilesExitTwo) {
  auto r = run_forestpilot("drone decode mavlink " + (dir_ / "none.tlog").string());
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.output.find("none.tlog: no such file"), std::string::npos) << r.output;
  r = run_forestpilot("drone decode mavlink " + write("empty.tlog", {}));
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.output.find("empty; nothing to decode"), std::string::npos) << r.output;
  r = run_forestpilot("drone decode mavlink " + write("text.log", text_bytes("hello")));
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.output.find("neither a pcap, a tlog nor a MAVLink stream"), std::string::npos)
      << r.output;
  r = run_forestpilot("drone decode mavlink " + write("junk.tlog", text_bytes("\xFD junk")));
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.output.find("junk.tlog: no tlog record"), std::string::npos) << r.output;
  // a raw stream (a serial capture): the frames back to back
  r = run_forestpilot("drone decode mavlink " + write("serial.raw", kHeartbeat));
  EXPECT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("(raw): 1 ok, 0 bad"), std::string::npos) << r.output;
}

}  // namespace
}  // namespace forestpilot
