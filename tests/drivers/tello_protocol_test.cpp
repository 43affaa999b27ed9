// Tests src/forestpilot/drivers/tello_protocol.cpp: commands, replies and the state string as the
// Tello SDK 2.0 user guide writes them, round trips, and broken input.
#include "forestpilot/drivers/tello_protocol.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <string_view>

namespace forestpilot::drivers::tello {
namespace {

std::vector<std::uint8_t> bytes_of(std::string_view s) {
  return {s.begin(), s.end()};
}

// The guide's state string with every value zero (mid -1: detection on, no pad).
constexpr std::string_view kZeroState =
    "mid:-1;x:0;y:0;z:0;mpry:0,0,0;pitch:0;roll:0;yaw:0;vgx:0;vgy:0;vgz:0;templ:0;temph:0;tof:0;"
    "h:0;bat:0;baro:0.00;time:0;agx:0.00;agy:0.00;agz:0.00;\r\n";

// A state as a landed drone sends it, mission pads off.
constexpr std::string_view kLandedState =
    "mid:-2;x:-200;y:-200;z:-200;mpry:0,0,0;pitch:1;roll:-2;yaw:-45;vgx:5;vgy:-3;vgz:0;templ:62;"
    "temph:64;tof:10;h:0;bat:87;baro:186.71;time:0;agx:-15.00;agy:8.00;agz:-998.00;\r\n";

TEST(TelloRc, ClampsEachStickToTheDocumentedRange) {
  EXPECT_EQ(rc_command(0, 0, 0, 0), "rc 0 0 0 0");
  EXPECT_EQ(rc_command(-30, 50, 100, -100), "rc -30 50 100 -100");
  EXPECT_EQ(rc_command(-300, 101, 1000, -101), "rc -100 100 100 -100");
}

TEST(TelloCommand, TheSdkCommandsParse) {
  for (const std::string_view text : {"command",
                                      "takeoff",
                                      "land",
                                      "streamon",
                                      "streamoff",
                                      "emergency",
                                      "stop",
                                      "up 20",
                                      "down 500",
                                      "left 100",
                                      "right 30",
                                      "forward 250",
                                      "back 20",
                                      "cw 1",
                                      "ccw 360",
                                      "flip l",
                                      "flip b",
                                      "go 100 0 0 50",
                                      "go 0 0 30 10 m3",
                                      "curve 50 50 0 100 0 0 30",
                                      "curve 50 50 0 100 0 0 60 m8",
                                      "jump 100 100 100 40 90 m1 m2",
                                      "speed 10",
                                      "rc 10 -20 30 -40",
                                      "wifi mynet secret",
                                      "mon",
                                      "moff",
                                      "mdirection 2",
                                      "ap home password",
                                      "speed?",
                                      "battery?",
                                      "time?",
                                      "wifi?",
                                      "sdk?",
                                      "sn?"}) {
    Command c;
    std::string why;
    EXPECT_TRUE(parse_command(bytes_of(text), c, &why)) << text << ": " << why;
    EXPECT_EQ(format_command(c), text);
  }
  Command c;
  ASSERT_TRUE(parse_command(bytes_of("rc 10 -20 30 -40\r\n"), c, nullptr));
  EXPECT_EQ(c.name, "rc");
  EXPECT_EQ(c.args, (std::vector<std::string>{"10", "-20", "30", "-40"}));
}

TEST(TelloCommand, OutOfRangeOrMalformedCommandsAreRefused) {
  const std::vector<std::pair<std::string_view, std::string_view>> cases = {
      {"", "empty"},
      {"\r\n", "empty"},
      {"fly", "unknown command 'fly'"},
      {"takeoff now", "takes 0 arguments"},
      {"forward", "takes 1 argument"},
      {"forward 19", "20..500"},
      {"up 501", "20..500"},
      {"cw 0", "1..360"},
      {"ccw 361", "1..360"},
      {"flip x", "l, r, f or b"},
      {"rc 0 0 0 101", "-100..100"},
      {"rc 0 0 0", "takes 4"},
      {"rc 0  0 0 0", "single spaces"},
      {"go 10 10 10 50", "-20..20"},
      {"go 100 0 0 5", "10..100"},
      {"go 100 0 0 50 m9", "m1-m8"},
      {"curve 50 50 0 100 0 0 61", "10..60"},
      {"speed 1e2", "10..100"},
      {"land\x01", "non-printable"},
  };
  for (const auto& [text, reason] : cases) {
    Command c;
    std::string why;
    EXPECT_FALSE(parse_command(bytes_of(text), c, &why)) << text;
    EXPECT_NE(why.find(reason), std::string::npos) << text << " -> " << why;
  }
  std::string big(kMaxDatagram + 1, 'a');
  Command c;
  std::string why;
  EXPECT_FALSE(parse_command(bytes_of(big), c, &why));
  EXPECT_NE(why.find("cap"), std::string::npos);
}

TEST(TelloReply, OkErrorAndValues) {
  Reply r;
  ASSERT_TRUE(parse_reply(bytes_of("ok"), r, nullptr));
  EXPECT_EQ(r.kind, ReplyKind::ok);
  ASSERT_TRUE(parse_reply(bytes_of("error"), r, nullptr));
  EXPECT_EQ(r.kind, ReplyKind::error);
  EXPECT_EQ(r.text, "");
  ASSERT_TRUE(parse_reply(bytes_of("error Motor stop\r\n"), r, nullptr));
  EXPECT_EQ(r.kind, ReplyKind::error);
  EXPECT_EQ(r.text, "Motor stop");
  EXPECT_EQ(format_reply(r), "error Motor stop");
  ASSERT_TRUE(parse_reply(bytes_of("87\r\n"), r, nullptr));
  EXPECT_EQ(r.kind, ReplyKind::value);
  EXPECT_EQ(r.text, "87");
  std::string why;
  EXPECT_FALSE(parse_reply(bytes_of(""), r, &why));
  EXPECT_FALSE(parse_reply(bytes_of(std::string_view("o\0k", 3)), r, &why));
  EXPECT_FALSE(parse_reply(bytes_of(std::string(kMaxDatagram + 1, 'k')), r, &why));
  EXPECT_NE(why.find("cap"), std::string::npos);
}

TEST(TelloState, TheGuidesStringsParse) {
  State s;
  std::string why;
  ASSERT_TRUE(parse_state(bytes_of(kZeroState), s, &why)) << why;
  EXPECT_EQ(s, State{});
  ASSERT_TRUE(parse_state(bytes_of(kLandedState), s, &why)) << why;
  EXPECT_EQ(s.mid, -2);
  EXPECT_EQ(s.x, -200);
  EXPECT_EQ(s.pitch, 1);
  EXPECT_EQ(s.roll, -2);
  EXPECT_EQ(s.yaw, -45);
  EXPECT_EQ(s.vgx, 5);
  EXPECT_EQ(s.vgy, -3);
  EXPECT_EQ(s.templ, 62);
  EXPECT_EQ(s.temph, 64);
  EXPECT_EQ(s.tof, 10);
  EXPECT_EQ(s.bat, 87);
  EXPECT_DOUBLE_EQ(s.baro, 186.71);
  EXPECT_DOUBLE_EQ(s.agz, -998.0);
  // the guide's own format prints "baro:%.2f; time:%d" with a space
  const std::string spaced =
      "pitch:0;roll:0;yaw:0;vgx:0;vgy:0;vgz:0;templ:0;temph:0;tof:0;h:0;"
      "bat:50;baro:1.00; time:3;agx:0.00;agy:0.00;agz:0.00;mid:1;x:1;y:2;"
      "z:3;mpry:1,2,3;";
  ASSERT_TRUE(parse_state(bytes_of(spaced), s, &why)) << why;
  EXPECT_EQ(s.time, 3);
  EXPECT_EQ(s.mpry, (std::array<int, 3>{1, 2, 3}));
}

TEST(TelloState, FormatIsTheDocumentedStringAndRoundTrips) {
  State s;
  ASSERT_TRUE(parse_state(bytes_of(kLandedState), s, nullptr));
  EXPECT_EQ(format_state(s), kLandedState);
  EXPECT_EQ(format_state(State{}), kZeroState);
  State back;
  ASSERT_TRUE(parse_state(bytes_of(format_state(s)), back, nullptr));
  EXPECT_EQ(back, s);
}

TEST(TelloState, UnknownKeysAreSkippedButMissingRepeatedOrOutOfRangeFieldsAreNot) {
  std::string later(kZeroState.substr(0, kZeroState.size() - 2));
  later += "wifi:90;";
  State s;
  std::string why;
  EXPECT_TRUE(parse_state(bytes_of(later), s, &why)) << why;
  auto refused = [](std::string text, std::string_view reason) {
    State st;
    std::string w;
    EXPECT_FALSE(parse_state(bytes_of(text), st, &w)) << text;
    EXPECT_NE(w.find(reason), std::string::npos) << text << " -> " << w;
  };
  std::string no_bat(kZeroState);
  no_bat.replace(no_bat.find("bat:0;"), 6, "");
  refused(no_bat, "'bat' is missing");
  std::string twice(kZeroState.substr(0, kZeroState.size() - 2));  // the state without "\r\n"
  twice.append("bat:1;");
  refused(twice, "appears twice");
  std::string full_bat(kZeroState);
  full_bat.replace(full_bat.find("bat:0"), 5, "bat:101");
  refused(full_bat, "0..100");
  std::string bad_mpry(kZeroState);
  bad_mpry.replace(bad_mpry.find("mpry:0,0,0"), 10, "mpry:0,0");
  refused(bad_mpry, "three integers");
  std::string nan_baro(kZeroState);
  nan_baro.replace(nan_baro.find("baro:0.00"), 9, "baro:nan");
  refused(nan_baro, "'baro'");
  refused("mid:-1;x:0", "not ended by ';'");
  refused("mid-1;", "not key:value");
  refused("", "empty");
  refused(std::string(kMaxDatagram + 1, ';'), "cap");
  // every truncation of the string fails cleanly
  for (std::size_t n = 0; n + 2 < kZeroState.size(); ++n) {
    State st;
    std::string w;
    EXPECT_FALSE(parse_state(bytes_of(kZeroState.substr(0, n)), st, &w)) << n;
    EXPECT_FALSE(w.empty());
  }
}

TEST(TelloState, Rep103ConversionsFlipTheTellosRightAndClockwise) {
  State s;
  s.vgy = 10;  // 1 m/s to the Tello's right
  s.yaw = 90;  // turned 90 degrees clockwise
  EXPECT_DOUBLE_EQ(lateral_velocity_left_mps(s), -1.0);
  EXPECT_DOUBLE_EQ(yaw_left_rad(s), -std::numbers::pi / 2);
  EXPECT_DOUBLE_EQ(kVelocityUnit_mps, 0.1);
}

}  // namespace
}  // namespace forestpilot::drivers::tello
