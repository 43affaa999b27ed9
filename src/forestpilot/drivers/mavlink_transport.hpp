// Where the bytes of a MAVLink link travel (mavlink_link.hpp): UDP datagrams, as an autopilot's
// network port, mavlink-router or a SITL has them, or the flight controller's serial line (its
// USB port, a TELEM UART). The link's sequence and parser are the same over both.
#pragma once

#include <cstddef>
#include <cstdint>
#include <memory>
#include <span>
#include <string>

#include "forestpilot/drivers/vehicle_url.hpp"

namespace forestpilot::drivers {

// Threads: receive() runs on the link's receiving thread; send(), answer_last_sender() and
// sends_to() are called with the link's lock held (from either thread), never two at once.
class MavlinkTransport {
 public:
  virtual ~MavlinkTransport() = default;
  // Opens the socket or the line. Throws forestpilot::Error naming it, the reason and the fix.
  virtual void open() = 0;
  // Waits at most timeout_s; returns the bytes of one datagram, or what the line had (frames cut
  // anywhere), copied into `buf`; 0 on timeout.
  virtual std::size_t receive(std::span<std::uint8_t> buf, double timeout_s) = 0;
  // Sends one encoded frame; a lost one is lost, as on the air.
  virtual void send(std::span<const std::uint8_t> frame) = 0;
  // The autopilot spoke in the last receive(): send where it spoke from from now on (UDP:
  // ArduPilot and mavlink-router answer from a port of their choosing). Nothing on a line.
  virtual void answer_last_sender() = 0;
  // True when a receive holds whole frames (a datagram): the parser is flushed after each.
  virtual bool whole_frames() const = 0;
  // For messages: "UDP port 14540", "serial /dev/ttyACM0 at 921600 baud"; and "127.0.0.1:14580".
  virtual std::string receives_on() const = 0;
  virtual std::string sends_to() const = 0;
};

// UDP (receiving on the address's state port, sending to its host and command port until the
// autopilot answers) or, for SCHEME+serial://, the serial line at its baud rate. Opens nothing.
std::unique_ptr<MavlinkTransport> make_mavlink_transport(const VehicleUrl& url);

}  // namespace forestpilot::drivers
