#include "forestpilot/drivers/serial_port.hpp"

#include <gtest/gtest.h>

#include <array>
#include <vector>

#include "forestpilot/core/error.hpp"

namespace forestpilot::drivers {
namespace {

std::string open_error(const std::string& device, int baud) {
  try {
    SerialPort::open(device, baud);
  } catch (const Error& e) {
    return e.what();
  }
  return "no error";
}

TEST(SerialPort, BytesCrossAPseudoTerminalBothWaysUnchanged) {
  PseudoTerminal pty = PseudoTerminal::open();
  SerialPort line = SerialPort::open(pty.slave_path, 921600);
  // every byte value, control characters included: raw, no echo, no line editing
  std::vector<std::uint8_t> all(256);
  for (int i = 0; i < 256; ++i) all[i] = static_cast<std::uint8_t>(i);
  ASSERT_TRUE(pty.master.write(all));
  std::vector<std::uint8_t> got;
  std::array<std::uint8_t, 64> buf;
  while (got.size() < all.size()) {
    const std::size_t n = line.read(buf, 1.0);
    if (n == 0) break;
    got.insert(got.end(), buf.begin(), buf.begin() + n);
  }
  EXPECT_EQ(got, all);
  const std::array<std::uint8_t, 3> back = {0xFD, 0x0A, 0x03};
  ASSERT_TRUE(line.write(back));
  ASSERT_EQ(pty.master.read(buf, 1.0), 3u);
  EXPECT_EQ(buf[1], 0x0A);
  EXPECT_EQ(pty.master.read(buf, 0.0), 0u);  // nothing echoed
}

TEST(SerialPort, ALineWhoseOtherSideClosedIsGone) {
  auto pty = std::make_unique<PseudoTerminal>(PseudoTerminal::open());
  const std::string path = pty->slave_path;
  SerialPort line = SerialPort::open(path, 115200);
  pty.reset();  // the master closes: as a USB port unplugged
  std::array<std::uint8_t, 16> buf;
  EXPECT_EQ(line.read(buf, 0.5), 0u);
  EXPECT_TRUE(line.is_gone());
  EXPECT_FALSE(line.write(buf));
}

TEST(SerialPort, OpeningNamesTheDeviceAndTheFix) {
  EXPECT_NE(open_error("/dev/ttyACM97", 921600).find("is the flight controller plugged in"),
            std::string::npos);
  EXPECT_NE(open_error("/dev/null", 921600).find("not a serial device"), std::string::npos);
  EXPECT_NE(open_error("/dev/ttyACM0", 12345).find("baud 12345 is not one of 9600"),
            std::string::npos);
  EXPECT_TRUE(is_standard_baud(57600));
  EXPECT_FALSE(is_standard_baud(0));
}

}  // namespace
}  // namespace forestpilot::drivers
