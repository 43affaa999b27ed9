// Tests src/forestpilot/drivers/ardrone2_protocol.cpp: AT commands, navdata and PaVE on packets
// written byte by byte from the SDK 2.0 developer guide, round trips, and broken input.
#include "forestpilot/drivers/ardrone2_protocol.hpp"

#include <gtest/gtest.h>

#include <bit>
#include <cmath>
#include <cstring>

#include "forestpilot/core/error.hpp"

namespace forestpilot::drivers::ardrone2 {
namespace {

using Bytes = std::vector<std::uint8_t>;

Bytes bytes_of(std::string_view s) {
  return Bytes(s.begin(), s.end());
}

// ---------------------------------------------------------------------------------------------
// AT commands

TEST(ArDrone2At, FloatsTravelAsTheirBitsReadAsSignedIntegers) {
  EXPECT_EQ(float_bits(-0.8f), -1085485875);  // the guide's example
  EXPECT_EQ(float_bits(0.0f), 0);
  EXPECT_EQ(float_bits(1.0f), 1065353216);
  EXPECT_EQ(bits_float(-1085485875), -0.8f);
}

TEST(ArDrone2At, CommandsAreTheDocumentedStrings) {
  EXPECT_EQ(at_ref(1, Ref::takeoff), "AT*REF=1,290718208\r");
  EXPECT_EQ(at_ref(2, Ref::land), "AT*REF=2,290717696\r");
  EXPECT_EQ(at_ref(3, Ref::emergency), "AT*REF=3,290717952\r");
  EXPECT_EQ(at_pcmd(4, true, -0.8f, 0.0f, 0.0f, 0.0f), "AT*PCMD=4,1,-1085485875,0,0,0\r");
  EXPECT_EQ(at_pcmd(5, false, 0.0f, 0.0f, 0.0f, 0.0f), "AT*PCMD=5,0,0,0,0,0\r");
  // clamped to [-1, 1]; NaN sends 0
  EXPECT_EQ(at_pcmd(6, true, 3.0f, -2.0f, NAN, 1.0f),
            "AT*PCMD=6,1,1065353216,-1082130432,0,1065353216\r");
  EXPECT_EQ(at_ftrim(7), "AT*FTRIM=7\r");
  EXPECT_EQ(at_comwdg(8), "AT*COMWDG=8\r");
  EXPECT_EQ(at_config(9, "general:navdata_demo", "TRUE"),
            "AT*CONFIG=9,\"general:navdata_demo\",\"TRUE\"\r");
  EXPECT_EQ(at_config_ids(10, "d2e081a3", "be27e2e4", "d87f7e0c"),
            "AT*CONFIG_IDS=10,\"d2e081a3\",\"be27e2e4\",\"d87f7e0c\"\r");
  EXPECT_EQ(at_ctrl(11, kCtrlAckControlMode, 0), "AT*CTRL=11,5,0\r");
  EXPECT_EQ(at_ref(4294967295u, Ref::land), "AT*REF=4294967295,290717696\r");
}

TEST(ArDrone2At, ConfigRefusesWhatTheProtocolCannotCarry) {
  EXPECT_THROW(at_config(1, "video:\"x", "1"), Error);
  EXPECT_THROW(at_config(1, "general:ardrone_name", "a\rb"), Error);
  EXPECT_THROW(at_config_ids(1, "s", "u\n", "a"), Error);
  try {
    at_config(1, "k", "v\"");
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("value"), std::string::npos) << e.what();
  }
}

TEST(ArDrone2At, PacketOfSeveralCommandsParses) {
  const std::string text =
      "AT*REF=101,290718208\rAT*PCMD=102,1,-1085485875,0,1056964608,0\r"
      "AT*CONFIG=103,\"control:altitude_max\",\"3000\"\rAT*COMWDG=104\r";
  std::vector<AtCommand> cmds;
  std::string why;
  ASSERT_TRUE(parse_at_packet(bytes_of(text), cmds, &why)) << why;
  ASSERT_EQ(cmds.size(), 4u);
  EXPECT_EQ(cmds[0].name, "REF");
  EXPECT_EQ(cmds[0].seq, 101u);
  std::int64_t ref = 0;
  ASSERT_TRUE(arg_int(cmds[0], 0, ref));
  EXPECT_EQ(ref, 290718208);
  EXPECT_EQ(cmds[1].name, "PCMD");
  ASSERT_EQ(cmds[1].args.size(), 5u);
  float roll = 0, gaz = 0;
  ASSERT_TRUE(arg_float(cmds[1], 1, roll));
  ASSERT_TRUE(arg_float(cmds[1], 3, gaz));
  EXPECT_EQ(roll, -0.8f);
  EXPECT_EQ(gaz, 0.5f);
  EXPECT_FALSE(arg_float(cmds[1], 5, roll));  // no sixth argument
  EXPECT_EQ(cmds[2].name, "CONFIG");
  EXPECT_EQ(cmds[2].args, (std::vector<std::string>{"control:altitude_max", "3000"}));
  EXPECT_EQ(cmds[2].quoted, (std::vector<bool>{true, true}));
  std::int64_t v = 0;
  EXPECT_FALSE(arg_int(cmds[2], 1, v));  // a quoted string is not an integer argument
  EXPECT_EQ(cmds[3].name, "COMWDG");
  EXPECT_TRUE(cmds[3].args.empty());
  std::string back;
  for (const AtCommand& c : cmds) back += format_at_command(c);
  EXPECT_EQ(back, text);
}

TEST(ArDrone2At, EncodersAndParserRoundTrip) {
  const std::string text = at_config_ids(1, "s", "u", "a") + at_ctrl(2, 5, 0) +
                           at_pcmd(3, true, 0.25f, -0.5f, 0.125f, -1.0f) + at_ftrim(4);
  std::vector<AtCommand> cmds;
  ASSERT_TRUE(parse_at_packet(bytes_of(text), cmds, nullptr));
  ASSERT_EQ(cmds.size(), 4u);
  float f[4];
  for (int i = 0; i < 4; ++i)
    ASSERT_TRUE(arg_float(cmds[2], static_cast<std::size_t>(i + 1), f[i]));
  EXPECT_EQ(f[0], 0.25f);
  EXPECT_EQ(f[1], -0.5f);
  EXPECT_EQ(f[2], 0.125f);
  EXPECT_EQ(f[3], -1.0f);
  EXPECT_EQ(cmds[3].seq, 4u);
}

TEST(ArDrone2At, MalformedPacketsAreRefusedWithTheReason) {
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"", "empty"},
      {"AT*REF=1,290718208", "no final"},
      {"AT*REF=1,290718208\n", "unexpected byte"},
      {"XT*REF=1\r", "AT*"},
      {"AT*=1\r", "no command name"},
      {"AT*REF1\r", "'='"},
      {"AT*REF=\r", "sequence"},
      {"AT*REF=99999999999\r", "sequence"},
      {"AT*REF=007,1\r", "leading zeros"},
      {"AT*REF=1,\r", "argument 1"},
      {"AT*REF=1,-\r", "argument 1"},
      {"AT*REF=1,12a\r", "unexpected byte"},
      {"AT*CONFIG=1,\"key\r", "non-printable"},
      {"AT*CONFIG=1,\"key", "closing quote"},
      {"AT*REF=1,1\rgarbage", "AT command 2"},
      {"AT*REF=1,1,1,1,1,1,1,1,1,1,1,1,1,1,1,1,1,1\r", "more than 16"},
  };
  for (const auto& [text, reason] : cases) {
    std::vector<AtCommand> cmds;
    std::string why;
    EXPECT_FALSE(parse_at_packet(bytes_of(text), cmds, &why)) << text;
    EXPECT_NE(why.find(reason), std::string::npos) << text << " -> " << why;
  }
  std::string big;
  while (big.size() <= kMaxAtPacket) big += at_comwdg(1);
  std::vector<AtCommand> cmds;
  std::string why;
  EXPECT_FALSE(parse_at_packet(bytes_of(big), cmds, &why));
  EXPECT_NE(why.find("maximum"), std::string::npos) << why;
}

// ---------------------------------------------------------------------------------------------
// navdata

// A navdata packet written field by field from the guide: header, a demo option with known
// values, a time option, an option the parser does not know (tag 16, vision detection, cut
// short here to 8 bytes), then the checksum (appended by checksummed(), an independent sum).
const Bytes kNavdataBody = {
    0x88,
    0x77,
    0x66,
    0x55,  // header 0x55667788
    0x03,
    0x00,
    0x00,
    0x40,  // drone_state: flying | video | com_watchdog
    0x2C,
    0x01,
    0x00,
    0x00,  // sequence 300
    0x01,
    0x00,
    0x00,
    0x00,  // vision_defined 1
    // demo option
    0x00,
    0x00,
    0x94,
    0x00,  // tag 0, size 148
    0x00,
    0x00,
    0x02,
    0x00,  // ctrl_state: landed (2) << 16
    0x57,
    0x00,
    0x00,
    0x00,  // battery 87 %
    0x00,
    0x80,
    0xBB,
    0x44,  // theta 1500.0f mdeg
    0x00,
    0x00,
    0x7A,
    0xC3,  // phi -250.0f mdeg
    0x00,
    0xC8,
    0xAF,
    0x47,  // psi 90000.0f mdeg
    0xD2,
    0x04,
    0x00,
    0x00,  // altitude 1234
    0x00,
    0x00,
    0xC8,
    0x42,  // vx 100.0f
    0x00,
    0x00,
    0x48,
    0xC2,  // vy -50.0f
    0x00,
    0x00,
    0x00,
    0x00,  // vz 0
    0x07,
    0x00,
    0x00,
    0x00,  // num_frames 7
    0x00,
    0x00,
    0x80,
    0x3F,
    0x00,
    0x00,
    0x00,
    0x00,
    0x00,
    0x00,
    0x00,
    0x00,  // detection rot
    0x00,
    0x00,
    0x00,
    0x00,
    0x00,
    0x00,
    0x80,
    0x3F,
    0x00,
    0x00,
    0x00,
    0x00,  //   (identity)
    0x00,
    0x00,
    0x00,
    0x00,
    0x00,
    0x00,
    0x00,
    0x00,
    0x00,
    0x00,
    0x80,
    0x3F,  //
    0x00,
    0x00,
    0x00,
    0x00,
    0x00,
    0x00,
    0x00,
    0x00,
    0x00,
    0x00,
    0x00,
    0x00,  // detection trans
    0x00,
    0x00,
    0x00,
    0x00,  // tag index 0
    0x03,
    0x00,
    0x00,
    0x00,  // camera type 3
    0x00,
    0x00,
    0x80,
    0x3F,
    0x00,
    0x00,
    0x00,
    0x00,
    0x00,
    0x00,
    0x00,
    0x00,  // drone rot
    0x00,
    0x00,
    0x00,
    0x00,
    0x00,
    0x00,
    0x80,
    0x3F,
    0x00,
    0x00,
    0x00,
    0x00,  //   (identity)
    0x00,
    0x00,
    0x00,
    0x00,
    0x00,
    0x00,
    0x00,
    0x00,
    0x00,
    0x00,
    0x80,
    0x3F,  //
    0x00,
    0x00,
    0x00,
    0x00,
    0x00,
    0x00,
    0x00,
    0x00,
    0x00,
    0x00,
    0x00,
    0x40,  // drone trans z 2
    // time option: 5 s and 250000 us = 5 << 21 | 250000 = 0x00A3D090
    0x01,
    0x00,
    0x08,
    0x00,
    0x90,
    0xD0,
    0xA3,
    0x00,
    // an option the parser skips
    0x10,
    0x00,
    0x08,
    0x00,
    0xAA,
    0xBB,
    0xCC,
    0xDD,
};

Bytes checksummed(Bytes body) {
  std::uint32_t sum = 0;
  for (std::size_t i = 0; i < body.size(); ++i) sum = sum + body[i];
  const Bytes cks = {0xFF,
                     0xFF,
                     0x08,
                     0x00,
                     static_cast<std::uint8_t>(sum),
                     static_cast<std::uint8_t>(sum >> 8),
                     static_cast<std::uint8_t>(sum >> 16),
                     static_cast<std::uint8_t>(sum >> 24)};
  body.insert(body.end(), cks.begin(), cks.end());
  return body;
}

TEST(ArDrone2Navdata, HandWrittenPacketDecodesFieldByField) {
  ASSERT_EQ(kNavdataBody.size(), 16u + 148 + 8 + 8);
  const Bytes packet = checksummed(kNavdataBody);
  Navdata nd;
  std::string why;
  ASSERT_TRUE(parse_navdata(packet, nd, &why)) << why;
  EXPECT_EQ(nd.drone_state, state_bit::flying | state_bit::video | state_bit::com_watchdog);
  EXPECT_EQ(nd.sequence, 300u);
  EXPECT_EQ(nd.vision_defined, 1u);
  ASSERT_TRUE(nd.demo);
  const NavdataDemo& d = *nd.demo;
  EXPECT_EQ(d.ctrl_state >> 16, kCtrlLanded);
  EXPECT_EQ(ctrl_state_name(d.ctrl_state >> 16), "landed");
  EXPECT_EQ(d.battery_percent, 87u);
  EXPECT_EQ(d.pitch_mdeg, 1500.0f);
  EXPECT_EQ(d.roll_mdeg, -250.0f);
  EXPECT_EQ(d.yaw_mdeg, 90000.0f);
  EXPECT_EQ(d.altitude_mm, 1234);
  EXPECT_EQ(d.vx_mmps, 100.0f);
  EXPECT_EQ(d.vy_mmps, -50.0f);
  EXPECT_EQ(d.vz_mmps, 0.0f);
  EXPECT_EQ(d.frame_index, 7u);
  EXPECT_EQ(d.detection_camera_rot[0], 1.0f);
  EXPECT_EQ(d.detection_camera_rot[4], 1.0f);
  EXPECT_EQ(d.detection_camera_rot[8], 1.0f);
  EXPECT_EQ(d.detection_camera_rot[1], 0.0f);
  EXPECT_EQ(d.detection_camera_type, 3u);
  EXPECT_EQ(d.drone_camera_rot[8], 1.0f);
  EXPECT_EQ(d.drone_camera_trans[2], 2.0f);
  ASSERT_TRUE(nd.time_raw);
  EXPECT_EQ(*nd.time_raw, 0x00A3D090u);
  EXPECT_DOUBLE_EQ(nd.time_s(), 5.25);
  EXPECT_EQ(nd.skipped_tags, (std::vector<std::uint16_t>{16}));
  EXPECT_TRUE(nd.has_checksum);
}

TEST(ArDrone2Navdata, StateBitsHaveTheDocumentedPositionsAndNames) {
  EXPECT_EQ(state_bit::command_ack, 0x40u);
  EXPECT_EQ(state_bit::navdata_bootstrap, 0x800u);
  EXPECT_EQ(state_bit::battery_low, 0x8000u);
  EXPECT_EQ(state_bit::com_watchdog, 0x40000000u);
  EXPECT_EQ(state_bit::emergency, 0x80000000u);
  EXPECT_EQ(state_bit_name(0), "flying");
  EXPECT_EQ(state_bit_name(15), "battery_low");
  EXPECT_EQ(state_bit_name(31), "emergency");
  EXPECT_EQ(state_bit_name(32), "");
}

TEST(ArDrone2Navdata, EncoderWritesWhatTheParserReads) {
  Navdata nd;
  ASSERT_TRUE(parse_navdata(checksummed(kNavdataBody), nd, nullptr));
  const Bytes again = encode_navdata(nd);
  // the encoder leaves out the skipped option; everything else is the same bytes
  Bytes expected(kNavdataBody.begin(), kNavdataBody.end() - 8);
  EXPECT_EQ(again, checksummed(expected));
  Navdata back;
  ASSERT_TRUE(parse_navdata(again, back, nullptr));
  EXPECT_EQ(back.sequence, nd.sequence);
  EXPECT_EQ(back.demo->altitude_mm, 1234);
  EXPECT_TRUE(back.skipped_tags.empty());
  // a bootstrap packet: header and checksum only
  Navdata boot;
  boot.drone_state = state_bit::navdata_bootstrap;
  const Bytes b = encode_navdata(boot);
  EXPECT_EQ(b.size(), 24u);
  ASSERT_TRUE(parse_navdata(b, back, nullptr));
  EXPECT_FALSE(back.demo);
  EXPECT_FALSE(back.time_raw);
  EXPECT_TRUE(std::isnan(back.time_s()));
}

TEST(ArDrone2Navdata, EveryTruncationIsRefusedWithAReason) {
  const Bytes packet = checksummed(kNavdataBody);
  for (std::size_t n = 0; n < packet.size(); ++n) {
    Navdata nd;
    std::string why;
    const std::span<const std::uint8_t> cut(packet.data(), n);
    const bool ok = parse_navdata(cut, nd, &why);
    EXPECT_FALSE(ok) << n;  // even cut between options: the checksum is missing
    EXPECT_FALSE(why.empty());
  }
}

TEST(ArDrone2Navdata, EveryFlippedByteIsCaught) {
  const Bytes packet = checksummed(kNavdataBody);
  for (std::size_t i = 0; i < packet.size(); ++i) {
    Bytes bad = packet;
    bad[i] ^= 0x01;
    Navdata nd;
    std::string why;
    EXPECT_FALSE(parse_navdata(bad, nd, &why)) << "byte " << i;
    EXPECT_FALSE(why.empty());
  }
}

TEST(ArDrone2Navdata, BrokenPacketsNameTheFault) {
  auto reason = [](const Bytes& b) {
    Navdata nd;
    std::string why;
    EXPECT_FALSE(parse_navdata(b, nd, &why));
    return why;
  };
  Bytes wrong_sum = checksummed(kNavdataBody);
  wrong_sum.back() ^= 0x80;
  EXPECT_NE(reason(wrong_sum).find("checksum"), std::string::npos);
  Bytes magic = checksummed(kNavdataBody);
  magic[0] = 0x89;
  EXPECT_NE(reason(magic).find("0x55667788"), std::string::npos);
  Bytes after = checksummed(kNavdataBody);
  after.insert(after.end(), {0x01, 0x00, 0x08, 0x00, 0, 0, 0, 0});
  EXPECT_NE(reason(after).find("last option"), std::string::npos);
  const Bytes no_checksum(kNavdataBody.begin(), kNavdataBody.begin() + 16);
  EXPECT_NE(reason(no_checksum).find("no checksum"), std::string::npos);
  Bytes small(kNavdataBody.begin(), kNavdataBody.begin() + 16);
  small.insert(small.end(), {0x10, 0x00, 0x02, 0x00});
  EXPECT_NE(reason(small).find("below the 4 bytes"), std::string::npos);
  Bytes demo_size(kNavdataBody.begin(), kNavdataBody.begin() + 16);
  demo_size.insert(demo_size.end(), {0x00, 0x00, 0x08, 0x00, 0, 0, 0, 0});
  EXPECT_NE(reason(demo_size).find("148"), std::string::npos);
  Bytes two_times(kNavdataBody.begin(), kNavdataBody.begin() + 16);
  for (int k = 0; k < 2; ++k)
    two_times.insert(two_times.end(), {0x01, 0x00, 0x08, 0x00, 0, 0, 0, 0});
  EXPECT_NE(reason(two_times).find("second time"), std::string::npos);
  Bytes huge = encode_navdata(Navdata{});
  huge.resize(kMaxNavdataPacket + 1);
  EXPECT_NE(reason(huge).find("maximum"), std::string::npos);
}

// ---------------------------------------------------------------------------------------------
// Navdata options by their layouts (navdata_common.h)

// little-endian writers for the options below, each value written as the SDK's type
void le16(Bytes& b, std::uint16_t v) {
  b.push_back(static_cast<std::uint8_t>(v));
  b.push_back(static_cast<std::uint8_t>(v >> 8));
}
void le32(Bytes& b, std::uint32_t v) {
  for (int i = 0; i < 4; ++i) b.push_back(static_cast<std::uint8_t>(v >> (8 * i)));
}
void lei16(Bytes& b, std::int16_t v) {
  le16(b, static_cast<std::uint16_t>(v));
}
void lei32(Bytes& b, std::int32_t v) {
  le32(b, static_cast<std::uint32_t>(v));
}
void lef(Bytes& b, float v) {
  le32(b, std::bit_cast<std::uint32_t>(v));
}
void option_head(Bytes& b, std::uint16_t tag, std::uint16_t size) {
  le16(b, tag);
  le16(b, size);
}

// A full-navdata packet: time, raw_measures, phys_measures, pwm cut to 60 bytes (its layout is
// 76), magneto, wifi grown to 12 bytes (its layout is 8), an undocumented tag 40, the checksum.
Bytes full_navdata_packet() {
  Bytes b;
  le32(b, kNavdataHeader);
  le32(b, state_bit::flying);
  le32(b, 77);  // sequence
  le32(b, 0);   // vision_defined
  option_head(b, 1, 8);
  le32(b, (7u << 21) | 125000u);                                // time: 7.125 s
  option_head(b, 2, 52);                                        // raw_measures
  for (const std::uint16_t v : {2040, 2050, 2510}) le16(b, v);  // raw_accs
  for (const std::int16_t v : {-12, 34, -56}) lei16(b, v);      // raw_gyros
  for (const std::int16_t v : {7, -8}) lei16(b, v);             // raw_gyros_110
  le32(b, 12150);                                               // vbat_raw
  // us_debut_echo, us_fin_echo, us_association_echo, us_distance_echo, us_courbe_temps,
  // us_courbe_valeur, us_courbe_ref, flag_echo_ini, nb_echo
  for (const std::uint16_t v : {100, 200, 300, 400, 500, 600, 700, 1, 2}) le16(b, v);
  le32(b, 123456);        // sum_echo
  lei32(b, -789);         // alt_temp_raw
  lei16(b, -41);          // gradient
  option_head(b, 3, 46);  // phys_measures
  lef(b, 41.5f);          // accs_temp
  le16(b, 333);           // gyro_temp: the floats after it are not 4-byte aligned
  for (const float v : {0.5f, -0.25f, -1000.0f}) lef(b, v);  // phys_accs
  for (const float v : {1.0f, 2.0f, 3.0f}) lef(b, v);        // phys_gyros
  for (const std::uint32_t v : {1u, 2u, 3u}) le32(b, v);     // alim3V3, vrefEpson, vrefIDG
  option_head(b, 9, 60);  // pwm, 16 bytes short: up to u_gaz_planif
  for (const std::uint8_t v : {10, 20, 30, 40, 50, 60, 70, 80}) b.push_back(v);  // motor, sat_motor
  for (const float v : {1.25f, -0.5f, 2.0f, -3.0f}) lef(b, v);  // gaz_feed_forward .. vz_ref
  for (const std::int32_t v : {-100, 200, -300}) lei32(b, v);   // u_pitch, u_roll, u_yaw
  lef(b, 0.125f);                                               // yaw_u_I
  for (const std::int32_t v : {1, -2, 3}) lei32(b, v);          // u_*_planif
  lef(b, 4.5f);                                                 // u_gaz_planif
  option_head(b, 22, 75);                                       // magneto
  for (const std::int16_t v : {-100, 200, -300}) lei16(b, v);   // mx, my, mz
  for (const float v : {1.5f, -2.5f, 3.0f, 4.0f, 5.0f, 6.0f, -7.0f, -8.0f, -9.0f})
    lef(b, v);  // magneto_raw, magneto_rectified, magneto_offset
  for (const float v : {90.5f, 91.5f, 92.5f}) lef(b, v);   // heading_*_unwrapped
  b.push_back(1);                                          // magneto_calibration_ok (char)
  le32(b, 2);                                              // magneto_state
  for (const float v : {300.25f, 0.5f, 0.75f}) lef(b, v);  // magneto_radius, error_mean, _var
  option_head(b, 26, 12);                                  // wifi, 4 bytes more than documented
  le32(b, 3);                                              // link_quality
  le32(b, 0xDEADBEEF);
  option_head(b, 40, 10);  // not in the SDK
  for (std::uint8_t v = 1; v <= 6; ++v) b.push_back(v);
  return checksummed(b);
}

// Element e of the field called `name` of option o, as a number.
double value(const NavdataOption& o, std::string_view name, std::size_t e = 0) {
  for (std::size_t k = 0; k < o.fields; ++k)
    if (o.layout->fields[k].name == name) {
      const auto elements = o.field(k);
      EXPECT_LT(e, elements.size()) << name;
      return e < elements.size() ? navdata_value(o.layout->fields[k].type, elements[e]) : NAN;
    }
  ADD_FAILURE() << "no decoded field " << name << " in option " << o.tag;
  return NAN;
}

TEST(ArDrone2NavdataOptions, EveryDocumentedOptionHasItsStructsSize) {
  // sizeof each navdata_*_t of navdata_common.h (packed), counted field by field
  const std::vector<std::pair<std::string_view, std::size_t>> expected = {{"demo", 148},
                                                                          {"time", 8},
                                                                          {"raw_measures", 52},
                                                                          {"phys_measures", 46},
                                                                          {"gyros_offsets", 16},
                                                                          {"euler_angles", 12},
                                                                          {"references", 88},
                                                                          {"trims", 16},
                                                                          {"rc_references", 24},
                                                                          {"pwm", 76},
                                                                          {"altitude", 56},
                                                                          {"vision_raw", 16},
                                                                          {"vision_of", 44},
                                                                          {"vision", 92},
                                                                          {"vision_perf", 108},
                                                                          {"trackers_send", 364},
                                                                          {"vision_detect", 328},
                                                                          {"watchdog", 8},
                                                                          {"adc_data_frame", 40},
                                                                          {"video_stream", 65},
                                                                          {"games", 12},
                                                                          {"pressure_raw", 18},
                                                                          {"magneto", 75},
                                                                          {"wind_speed", 56},
                                                                          {"kalman_pressure", 72},
                                                                          {"hdvideo_stream", 32},
                                                                          {"wifi", 8},
                                                                          {"zimmu_3000", 12}};
  const auto layouts = navdata_layouts();
  ASSERT_EQ(layouts.size(), expected.size() + 1);
  for (std::size_t tag = 0; tag < expected.size(); ++tag) {
    const NavdataOptionLayout* l = find_navdata_layout(static_cast<std::uint16_t>(tag));
    ASSERT_NE(l, nullptr) << tag;
    EXPECT_EQ(l->name, expected[tag].first) << tag;
    EXPECT_EQ(l->size(), expected[tag].second) << l->name;
  }
  ASSERT_NE(find_navdata_layout(kTagChecksum), nullptr);
  EXPECT_EQ(find_navdata_layout(kTagChecksum)->name, "cks");
  EXPECT_EQ(find_navdata_layout(kTagChecksum)->size(), kChecksumOptionSize);
  EXPECT_EQ(find_navdata_layout(28), nullptr);
  EXPECT_EQ(find_navdata_layout(kTagDemo)->size(), kDemoOptionSize);
  EXPECT_EQ(navdata_type_name(NavdataType::bool32), "bool_t");
  EXPECT_EQ(navdata_type_size(NavdataType::bool32), 4u);
}

TEST(ArDrone2NavdataOptions, HandWrittenFullPacketDecodesFieldByField) {
  const Bytes packet = full_navdata_packet();
  Navdata nd;
  std::string why;
  ASSERT_TRUE(parse_navdata(packet, nd, &why)) << why;
  EXPECT_EQ(nd.sequence, 77u);
  EXPECT_DOUBLE_EQ(nd.time_s(), 7.125);
  EXPECT_EQ(nd.skipped_tags, (std::vector<std::uint16_t>{2, 3, 9, 22, 26, 40}));
  ASSERT_EQ(nd.options.size(), 8u);
  const NavdataOption &raw = nd.options[1], &phys = nd.options[2], &pwm = nd.options[3],
                      &mag = nd.options[4], &wifi = nd.options[5], &unknown = nd.options[6];
  EXPECT_TRUE(raw.size_matches());
  EXPECT_EQ(raw.fields, raw.layout->fields.size());
  EXPECT_EQ(value(raw, "raw_accs", 2), 2510);
  EXPECT_EQ(value(raw, "raw_gyros", 0), -12);
  EXPECT_EQ(value(raw, "raw_gyros_110", 1), -8);
  EXPECT_EQ(value(raw, "vbat_raw"), 12150);
  EXPECT_EQ(value(raw, "us_courbe_ref"), 700);
  EXPECT_EQ(value(raw, "nb_echo"), 2);
  EXPECT_EQ(value(raw, "sum_echo"), 123456);
  EXPECT_EQ(value(raw, "alt_temp_raw"), -789);
  EXPECT_EQ(value(raw, "gradient"), -41);
  EXPECT_EQ(navdata_option_warning(raw), "");
  EXPECT_EQ(value(phys, "accs_temp"), 41.5);
  EXPECT_EQ(value(phys, "gyro_temp"), 333);
  EXPECT_EQ(value(phys, "phys_accs", 2), -1000.0);
  EXPECT_EQ(value(phys, "phys_gyros", 1), 2.0);
  EXPECT_EQ(value(phys, "vrefIDG"), 3);
  EXPECT_EQ(value(mag, "mz"), -300);
  EXPECT_EQ(value(mag, "magneto_raw", 1), -2.5);
  EXPECT_EQ(value(mag, "magneto_offset", 2), -9.0);
  EXPECT_EQ(value(mag, "heading_fusion_unwrapped"), 92.5);
  EXPECT_EQ(value(mag, "magneto_calibration_ok"), 1);
  EXPECT_EQ(value(mag, "magneto_state"), 2);
  EXPECT_EQ(value(mag, "error_var"), 0.75);
  // pwm: 16 bytes short, the fields that fit are decoded, the mismatch said
  EXPECT_FALSE(pwm.size_matches());
  EXPECT_EQ(pwm.fields, 20u);
  EXPECT_EQ(value(pwm, "motor4"), 40);
  EXPECT_EQ(value(pwm, "sat_motor1"), 50);
  EXPECT_EQ(value(pwm, "vz_ref"), -3.0);
  EXPECT_EQ(value(pwm, "u_yaw"), -300);
  EXPECT_EQ(value(pwm, "u_gaz_planif"), 4.5);
  EXPECT_TRUE(pwm.field(20).empty());  // current_motor1 does not fit
  EXPECT_EQ(navdata_option_warning(pwm),
            "option pwm (tag 9) is 60 bytes, its layout 76: 20 of 26 fields decoded");
  // wifi: larger than documented, every field decoded, the extra bytes not read
  EXPECT_EQ(value(wifi, "link_quality"), 3);
  EXPECT_EQ(wifi.bits.size(), 1u);
  EXPECT_EQ(navdata_option_warning(wifi),
            "option wifi (tag 26) is 12 bytes, its layout 8: 1 of 1 fields decoded");
  EXPECT_EQ(unknown.layout, nullptr);
  EXPECT_EQ(unknown.data_bytes(), 6u);
  EXPECT_EQ(navdata_option_warning(unknown),
            "option tag 40 is not documented (SDK 2.0): size 10, 6 data bytes");
  EXPECT_EQ(nd.options.back().layout->name, "cks");
}

TEST(ArDrone2NavdataOptions, OptionsCutOrBrokenNeverReadOutside) {
  NavdataOption o;
  EXPECT_FALSE(decode_navdata_option(Bytes{15, 0, 8}, o));           // no whole tag and size
  EXPECT_FALSE(decode_navdata_option(Bytes{15, 0, 3, 0}, o));        // size below 4
  EXPECT_FALSE(decode_navdata_option(Bytes{15, 0, 9, 0, 1, 2}, o));  // size past the bytes
  // trackers_send cut inside its first array: no field decoded
  Bytes cut;
  option_head(cut, 15, 104);
  cut.resize(104, 0x11);
  ASSERT_TRUE(decode_navdata_option(cut, o));
  EXPECT_EQ(o.layout->name, "trackers_send");
  EXPECT_EQ(o.fields, 0u);
  EXPECT_TRUE(o.bits.empty());
  EXPECT_TRUE(o.field(0).empty());
  // every truncation of the full packet is refused with a reason (its checksum is gone)
  const Bytes packet = full_navdata_packet();
  for (std::size_t n = 0; n < packet.size(); ++n) {
    Navdata nd;
    std::string why;
    EXPECT_FALSE(parse_navdata(std::span(packet).first(n), nd, &why)) << n;
    EXPECT_FALSE(why.empty());
  }
}

// ---------------------------------------------------------------------------------------------
// PaVE

// A PaVE header written field by field from parrot_video_encapsulation_t, then a 5-byte payload.
const Bytes kPaveFrame = {
    0x50, 0x61, 0x56, 0x45,  // signature "PaVE"
    0x03,                    // version
    0x04,                    // video_codec: MPEG4-AVC (H.264)
    0x40, 0x00,              // header_size 64
    0x05, 0x00, 0x00, 0x00,  // payload_size 5
    0x80, 0x02, 0x70, 0x01,  // encoded stream 640 x 368
    0x80, 0x02, 0x68, 0x01,  // display 640 x 360
    0x2A, 0x00, 0x00, 0x00,  // frame_number 42
    0x40, 0xE2, 0x01, 0x00,  // timestamp 123456 ms
    0x01, 0x00,              // total_chunks 1, chunk_index 0
    0x01,                    // frame_type IDR
    0x00,                    // control: frame data
    0x00, 0x10, 0x00, 0x00,  // stream_byte_position_lw 4096
    0x00, 0x00, 0x00, 0x00,  // stream_byte_position_uw 0
    0x01, 0x00,              // stream_id 1
    0x01, 0x00,              // total_slices 1, slice_index 0
    0x0B, 0x04,              // header1_size 11 (SPS), header2_size 4 (PPS)
    0x00, 0x00,              // reserved2
    0x05, 0x00, 0x00, 0x00,  // advertised_size 5
    0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00,  // reserved3
    0x00, 0x00, 0x00, 0x01, 0x65,                                            // payload
};

TEST(ArDrone2Pave, HandWrittenHeaderDecodesFieldByField) {
  ASSERT_EQ(kPaveFrame.size(), 64u + 5);
  PaveHeader h;
  std::string why;
  ASSERT_TRUE(parse_pave_header(kPaveFrame, h, &why)) << why;
  EXPECT_EQ(h.version, 3);
  EXPECT_EQ(h.video_codec, kCodecMpeg4Avc);
  EXPECT_EQ(h.header_size, 64);
  EXPECT_EQ(h.payload_size, 5u);
  EXPECT_EQ(h.encoded_stream_width, 640);
  EXPECT_EQ(h.encoded_stream_height, 368);
  EXPECT_EQ(h.display_width, 640);
  EXPECT_EQ(h.display_height, 360);
  EXPECT_EQ(h.frame_number, 42u);
  EXPECT_EQ(h.timestamp_ms, 123456u);
  EXPECT_EQ(h.total_chunks, 1);
  EXPECT_EQ(h.frame_type, kFrameTypeIdr);
  EXPECT_EQ(h.control, 0);
  EXPECT_EQ(h.stream_byte_position_lw, 4096u);
  EXPECT_EQ(h.stream_id, 1);
  EXPECT_EQ(h.total_slices, 1);
  EXPECT_EQ(h.header1_size, 11);
  EXPECT_EQ(h.header2_size, 4);
  EXPECT_EQ(h.advertised_size, 5u);
  const Bytes payload(kPaveFrame.end() - 5, kPaveFrame.end());
  EXPECT_EQ(encode_pave(h, payload), kPaveFrame);
}

TEST(ArDrone2Pave, BadHeadersAreRefused) {
  PaveHeader h;
  std::string why;
  EXPECT_FALSE(parse_pave_header(std::span(kPaveFrame).first(63), h, &why));
  EXPECT_NE(why.find("64"), std::string::npos);
  Bytes sig = kPaveFrame;
  sig[3] = 'F';
  EXPECT_FALSE(parse_pave_header(sig, h, &why));
  EXPECT_NE(why.find("signature"), std::string::npos);
  Bytes small = kPaveFrame;
  small[6] = 32;
  EXPECT_FALSE(parse_pave_header(small, h, &why));
  EXPECT_NE(why.find("header_size 32"), std::string::npos);
  Bytes big = kPaveFrame;
  big[11] = 0x01;  // payload_size 16 MiB + 5
  EXPECT_FALSE(parse_pave_header(big, h, &why));
  EXPECT_NE(why.find("payload_size"), std::string::npos);
}

Bytes frame(std::uint32_t number, std::size_t payload_size) {
  PaveHeader h;
  h.frame_number = number;
  h.frame_type = number % 5 == 0 ? kFrameTypeIdr : kFrameTypeP;
  Bytes payload(payload_size);
  for (std::size_t i = 0; i < payload_size; ++i)
    payload[i] = static_cast<std::uint8_t>(number * 31 + i);
  return encode_pave(h, payload);
}

TEST(ArDrone2Pave, StreamSplitAtEveryByteBoundaryYieldsTheSameFrames) {
  Bytes stream;
  for (std::uint32_t k = 0; k < 3; ++k) {
    const Bytes f = frame(k, 10 + k);
    stream.insert(stream.end(), f.begin(), f.end());
  }
  for (std::size_t cut = 0; cut <= stream.size(); ++cut) {
    PaveStream s;
    std::vector<PaveFrame> got;
    PaveFrame f;
    s.feed(std::span(stream).first(cut));
    while (s.next(f)) got.push_back(f);
    s.feed(std::span(stream).subspan(cut));
    while (s.next(f)) got.push_back(f);
    ASSERT_EQ(got.size(), 3u) << "cut at " << cut;
    for (std::uint32_t k = 0; k < 3; ++k) {
      EXPECT_EQ(got[k].header.frame_number, k);
      EXPECT_EQ(got[k].payload.size(), 10u + k);
    }
    EXPECT_EQ(s.garbage_bytes(), 0u);
    EXPECT_EQ(s.buffered(), 0u);
  }
  // and fed one byte at a time
  PaveStream s;
  PaveFrame f;
  int n = 0;
  for (const std::uint8_t b : stream) {
    s.feed(std::span(&b, 1));
    while (s.next(f)) ++n;
  }
  EXPECT_EQ(n, 3);
  EXPECT_EQ(s.frames(), 3u);
}

TEST(ArDrone2Pave, GarbageIsSkippedCountedAndResynchronisedOn) {
  const Bytes junk1 = {'x', 'P', 'a', 'V', 0x00, 0x11};  // a partial signature
  Bytes bad_header = frame(99, 4);
  bad_header[6] = 8;  // "PaVE" with header_size 8: not a frame
  Bytes stream(junk1);
  for (const Bytes& part :
       {frame(1, 20), bad_header, frame(2, 7), Bytes{'z', 'z', 'z'}, frame(3, 1)})
    stream.insert(stream.end(), part.begin(), part.end());
  PaveStream s;
  s.feed(stream);
  PaveFrame f;
  std::vector<std::uint32_t> numbers;
  while (s.next(f)) numbers.push_back(f.header.frame_number);
  EXPECT_EQ(numbers, (std::vector<std::uint32_t>{1, 2, 3}));
  EXPECT_EQ(s.garbage_bytes(), junk1.size() + bad_header.size() + 3);
  EXPECT_EQ(s.resyncs(), 3u);
  EXPECT_EQ(s.buffered(), 0u);
}

TEST(ArDrone2Pave, TruncatedFrameWaitsAndLongerHeaderIsSkipped) {
  Bytes f1 = frame(7, 9);
  PaveStream s;
  s.feed(std::span(f1).first(f1.size() - 1));
  PaveFrame f;
  EXPECT_FALSE(s.next(f));
  EXPECT_EQ(s.buffered(), f1.size() - 1);
  // a header 4 bytes longer than documented: the extra bytes are not payload
  Bytes longer = frame(8, 3);
  longer[6] = 68;
  longer.insert(longer.begin() + 64, {0xEE, 0xEE, 0xEE, 0xEE});
  PaveStream t;
  t.feed(longer);
  ASSERT_TRUE(t.next(f));
  EXPECT_EQ(f.header.header_size, 68);
  EXPECT_EQ(f.payload,
            (Bytes{static_cast<std::uint8_t>(8 * 31), static_cast<std::uint8_t>(8 * 31 + 1),
                   static_cast<std::uint8_t>(8 * 31 + 2)}));
}

}  // namespace
}  // namespace forestpilot::drivers::ardrone2
