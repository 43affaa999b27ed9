#include "forestpilot/drivers/serial_port.hpp"

#include <fcntl.h>
#include <poll.h>
#include <termios.h>
#include <unistd.h>

#include <cerrno>
#include <cstdlib>
#include <system_error>
#include <utility>

#include "forestpilot/core/error.hpp"

namespace forestpilot::drivers {

namespace {

struct Baud {
  int rate;
  speed_t code;
};
constexpr Baud kBauds[] = {{9600, B9600},       {19200, B19200},     {38400, B38400},
                           {57600, B57600},     {115200, B115200},   {230400, B230400},
                           {460800, B460800},   {500000, B500000},   {576000, B576000},
                           {921600, B921600},   {1000000, B1000000}, {1500000, B1500000},
                           {2000000, B2000000}, {3000000, B3000000}};

std::string reason(int err) {
  return std::error_code(err, std::generic_category()).message();
}

// Raw 8N1 at `code`, no flow control; false with errno set when the line refuses.
bool set_raw(int fd, speed_t code) {
  termios t{};
  if (::tcgetattr(fd, &t) != 0) return false;
  ::cfmakeraw(&t);
  t.c_cflag |= CLOCAL | CREAD;
  t.c_cflag &= ~static_cast<tcflag_t>(CRTSCTS | CSTOPB);
  t.c_cc[VMIN] = 0;
  t.c_cc[VTIME] = 0;
  if (::cfsetispeed(&t, code) != 0 || ::cfsetospeed(&t, code) != 0) return false;
  return ::tcsetattr(fd, TCSANOW, &t) == 0;
}

std::string open_error(const std::string& device, int err) {
  std::string s = "serial " + device + ": cannot open (" + reason(err) + ")";
  if (err == ENOENT)
    s += "; is the flight controller plugged in and powered? `ls /dev/serial/by-id/` lists the "
         "serial devices";
  else if (err == EACCES || err == EPERM)
    s += "; add this user to the dialout group (sudo adduser $USER dialout, then log in again)";
  else if (err == EBUSY)
    s += "; another program holds it (a ground station, mavlink-router, ModemManager)";
  return s;
}

}  // namespace

bool is_standard_baud(int baud) {
  for (const Baud& b : kBauds)
    if (b.rate == baud) return true;
  return false;
}

std::string standard_bauds() {
  std::string s;
  for (std::size_t i = 0; i < std::size(kBauds); ++i)
    s += (i == 0                       ? ""
          : i + 1 == std::size(kBauds) ? " or "
                                       : ", ") +
         std::to_string(kBauds[i].rate);
  return s;
}

SerialPort SerialPort::open(const std::string& device, int baud) {
  speed_t code = 0;
  for (const Baud& b : kBauds)
    if (b.rate == baud) code = b.code;
  if (code == 0)
    throw Error("serial " + device + ": baud " + std::to_string(baud) + " is not one of " +
                standard_bauds() + " (PX4 and ArduPilot's USB port: 115200 or 921600)");
  SocketFd fd(::open(device.c_str(), O_RDWR | O_NOCTTY | O_NONBLOCK | O_CLOEXEC));
  if (fd.get() < 0) throw Error(open_error(device, errno));
  if (!::isatty(fd.get()))
    throw Error("serial " + device +
                ": not a serial device (a terminal); give the flight "
                "controller's port, e.g. /dev/ttyACM0");
  if (!set_raw(fd.get(), code))
    throw Error("serial " + device + ": cannot set it to raw 8N1 at " + std::to_string(baud) +
                " baud (" + reason(errno) + ")");
  ::tcflush(fd.get(), TCIOFLUSH);  // what an earlier program left in the buffers
  return SerialPort(std::move(fd));
}

std::size_t SerialPort::read(std::span<std::uint8_t> buf, double timeout_s) {
  if (!is_open() || gone_ || buf.empty()) return 0;
  if (!wait_ready(fd(), POLLIN, timeout_s)) return 0;
  for (;;) {
    const ssize_t n = ::read(fd(), buf.data(), buf.size());
    if (n > 0) return static_cast<std::size_t>(n);
    if (n < 0 && errno == EINTR) continue;
    // EOF, EIO: the device is gone (unplugged, the other side of a pty closed)
    if (n == 0 || (errno != EAGAIN && errno != EWOULDBLOCK)) gone_ = true;
    return 0;
  }
}

bool SerialPort::write(std::span<const std::uint8_t> bytes, double timeout_s) {
  if (!is_open() || gone_) return false;
  while (!bytes.empty()) {
    const ssize_t n = ::write(fd(), bytes.data(), bytes.size());
    if (n > 0) {
      bytes = bytes.subspan(static_cast<std::size_t>(n));
      continue;
    }
    if (n < 0 && errno == EINTR) continue;
    if (n < 0 && (errno == EAGAIN || errno == EWOULDBLOCK)) {
      if (!wait_ready(fd(), POLLOUT, timeout_s)) return false;
      continue;
    }
    gone_ = true;
    return false;
  }
  return true;
}

PseudoTerminal PseudoTerminal::open() {
  SocketFd master(::posix_openpt(O_RDWR | O_NOCTTY | O_CLOEXEC));
  if (master.get() < 0 || ::grantpt(master.get()) != 0 || ::unlockpt(master.get()) != 0)
    throw Error("cannot make a pseudo-terminal (" + reason(errno) +
                "); is /dev/pts mounted, and are any left?");
  ::fcntl(master.get(), F_SETFL, ::fcntl(master.get(), F_GETFL) | O_NONBLOCK);
  char name[128];
  if (::ptsname_r(master.get(), name, sizeof(name)) != 0)
    throw Error("cannot name the pseudo-terminal (" + reason(errno) + ")");
  PseudoTerminal p;
  p.slave_path = name;
  // opened and set raw here once, and kept open: no echo, no line editing, and no EIO on the
  // master while no link holds the slave
  p.slave_keeper = SocketFd(::open(name, O_RDWR | O_NOCTTY | O_NONBLOCK | O_CLOEXEC));
  if (p.slave_keeper.get() < 0 || !set_raw(p.slave_keeper.get(), B921600))
    throw Error("cannot open the pseudo-terminal " + p.slave_path + " (" + reason(errno) + ")");
  p.master = SerialPort(std::move(master));
  return p;
}

}  // namespace forestpilot::drivers
