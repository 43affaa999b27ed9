// A serial line to a flight controller: its USB port (/dev/ttyACM0, CDC ACM), a TELEM UART on a
// companion's pins (/dev/ttyAMA0, /dev/ttyTHS1), a telemetry radio (/dev/ttyUSB0), or a
// pseudo-terminal (the emulator's, the tests'). Raw 8N1: no parity, no flow control, no echo, no
// line editing, every byte as it comes, at one of the standard baud rates.
//
// Like the sockets of net.hpp: one owned descriptor (close-on-exec, non-blocking), every wait an
// explicit timeout, opening throws forestpilot::Error naming the device, the reason and the fix,
// traffic never throws. One thread may read while another writes; writes from several threads
// must be serialised by the caller.
//
//     SerialPort line = SerialPort::open("/dev/ttyACM0", 921600);
//     line.write(frame);
//     std::array<std::uint8_t, 512> buf;
//     const std::size_t n = line.read(buf, 0.05);  // 0: nothing within 50 ms
#pragma once

#include <atomic>
#include <cstddef>
#include <cstdint>
#include <span>
#include <string>

#include "forestpilot/drivers/net.hpp"

namespace forestpilot::drivers {

// True for a baud rate the line can be set to: 9600, 19200, 38400, 57600, 115200, 230400,
// 460800, 500000, 576000, 921600, 1000000, 1500000, 2000000, 3000000.
bool is_standard_baud(int baud);
// "9600, 19200, ... or 3000000", for messages.
std::string standard_bauds();

class SerialPort {
 public:
  SerialPort() = default;  // no line: writes return false, reads time out at once
  SerialPort(SerialPort&& other) noexcept : fd_(std::move(other.fd_)), gone_(other.gone_.load()) {}
  SerialPort& operator=(SerialPort&& other) noexcept {
    fd_ = std::move(other.fd_);
    gone_ = other.gone_.load();
    return *this;
  }

  // Opens `device` raw at `baud`. Throws forestpilot::Error for a baud that is not standard, a
  // device that is missing ("is the flight controller plugged in?"), not a terminal, or that this
  // user may not open ("add yourself to the dialout group").
  static SerialPort open(const std::string& device, int baud);

  // Waits at most timeout_s for bytes and reads what is there, up to buf.size(); 0 on timeout or
  // when the line is gone (a USB port unplugged: see is_gone()).
  std::size_t read(std::span<std::uint8_t> buf, double timeout_s);
  // Writes every byte, waiting at most timeout_s for room; false when the line is gone or stays
  // full (the bytes not written are dropped, as on a lossy link).
  bool write(std::span<const std::uint8_t> bytes, double timeout_s = 0.05);

  bool is_open() const { return fd_.get() >= 0; }
  bool is_gone() const { return gone_; }
  int fd() const { return fd_.get(); }

 private:
  friend struct PseudoTerminal;
  explicit SerialPort(SocketFd fd) : fd_(std::move(fd)) {}
  SocketFd fd_;
  std::atomic<bool> gone_{false};  // set by a read or a write that found the line gone
};

// A pseudo-terminal pair: the master side, which the emulator speaks on, and the path of the
// slave, which a link opens as its serial device ("/dev/pts/3"). The slave is set raw and kept
// open here as well, so that the master neither echoes nor reads EIO before a link opens it.
struct PseudoTerminal {
  SerialPort master;
  std::string slave_path;
  SocketFd slave_keeper;
  // Throws forestpilot::Error when the system has no pseudo-terminals left.
  static PseudoTerminal open();
};

}  // namespace forestpilot::drivers
