#include "forestpilot/drivers/vehicle_url.hpp"

#include <gtest/gtest.h>

#include "forestpilot/core/error.hpp"

namespace forestpilot::drivers {
namespace {

// The error parsing `url` gives, or "no error".
std::string message(const std::string& url) {
  try {
    parse_vehicle_url(url);
  } catch (const Error& e) {
    return e.what();
  }
  return "no error";
}

TEST(VehicleUrl, DefaultsAreTheDocumentedPorts) {
  const VehicleUrl a = parse_vehicle_url("ardrone2://192.168.1.1");
  EXPECT_EQ(a.scheme, "ardrone2");
  EXPECT_EQ(a.command_port, 5556);
  EXPECT_EQ(a.state_port, 5554);
  EXPECT_EQ(a.video_port, 5555);
  const VehicleUrl t = parse_vehicle_url("tello://192.168.10.1");
  EXPECT_EQ(t.scheme, "tello");
  EXPECT_EQ(t.command_port, 8889);
  EXPECT_EQ(t.state_port, 8890);
  EXPECT_EQ(t.video_port, 11111);
  EXPECT_EQ(t.truth_port, 0);
}

TEST(VehicleUrl, EveryPortIsOverriddenTheSameWayForBothDrivers) {
  for (const std::string scheme : {"tello", "ardrone2"}) {
    const VehicleUrl u = parse_vehicle_url(
        scheme + "://127.0.0.1:9000?state=9001&video=9002&truth=9003&hfov=93&rate=15");
    EXPECT_EQ(u.host, "127.0.0.1");
    EXPECT_EQ(u.command_port, 9000);
    EXPECT_EQ(u.state_port, 9001);
    EXPECT_EQ(u.video_port, 9002);
    EXPECT_EQ(u.truth_port, 9003);
    EXPECT_DOUBLE_EQ(u.hfov_deg, 93.0);
    EXPECT_DOUBLE_EQ(u.rate_hz, 15.0);
    const VehicleUrl again = parse_vehicle_url(u.str());
    EXPECT_EQ(again.video_port, 9002);
    EXPECT_DOUBLE_EQ(again.hfov_deg, 93.0);
    EXPECT_DOUBLE_EQ(again.rate_hz, 15.0);
  }
}

TEST(VehicleUrl, BadAddressesNameWhatIsWrong) {
  EXPECT_NE(message("bebop://1.2.3.4").find("unknown drone 'bebop'"), std::string::npos);
  EXPECT_NE(message("tello://1.2.3.4:70000").find("not a port"), std::string::npos);
  EXPECT_NE(message("tello://1.2.3.4?video=x").find("video 'x'"), std::string::npos);
  EXPECT_NE(message("tello://1.2.3.4?speed=3").find("unknown key 'speed'"), std::string::npos);
  EXPECT_NE(message("tello://:9000").find("no host"), std::string::npos);
  EXPECT_NE(message("tello://h?hfov=-3").find("hfov"), std::string::npos);
  EXPECT_NE(message("tello://h?rate=0").find("rate '0'"), std::string::npos);
  EXPECT_FALSE(is_drone_url("sim"));
  EXPECT_TRUE(is_drone_url("tello://h"));
}

TEST(VehicleUrl, AKindWithASerialLinkTakesADeviceAndABaudRate) {
  const VehicleUrl u = parse_vehicle_url("mavlink+serial:///dev/ttyACM0?baud=57600&video=5601");
  EXPECT_EQ(u.scheme, "mavlink");
  EXPECT_TRUE(u.is_serial());
  EXPECT_EQ(u.serial_device, "/dev/ttyACM0");
  EXPECT_EQ(u.baud, 57600);
  EXPECT_EQ(u.video_port, 5601);
  const VehicleUrl again = parse_vehicle_url(u.str());
  EXPECT_EQ(again.serial_device, "/dev/ttyACM0");
  EXPECT_EQ(again.baud, 57600);
  EXPECT_EQ(parse_vehicle_url("px4+serial:///dev/ttyAMA0").baud, kDefaultBaud);
  EXPECT_FALSE(parse_vehicle_url("px4://127.0.0.1").is_serial());

  EXPECT_NE(message("tello+serial:///dev/ttyUSB0").find("the Tello has no serial link"),
            std::string::npos);
  EXPECT_NE(message("px4+serial://ttyACM0").find("no serial device"), std::string::npos);
  EXPECT_NE(message("px4+serial:///dev/ttyACM0?baud=12345").find("is not one of"),
            std::string::npos);
  EXPECT_NE(message("px4+serial:///dev/ttyACM0?state=14540").find("the keys are baud"),
            std::string::npos);
  EXPECT_NE(message("px4://127.0.0.1?baud=57600").find("unknown key 'baud'"), std::string::npos);
  EXPECT_NE(message("px4+serial:///dev/ttyACM0?baud=57600.5").find("'57600.5' is not a baud rate"),
            std::string::npos);
}

}  // namespace
}  // namespace forestpilot::drivers
