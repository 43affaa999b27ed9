// Sockets of the drone links: UDP datagrams (AT commands, navdata, Tello SDK and state, Tello
// video) and TCP streams (AR.Drone PaVE video), IPv4 only, POSIX.
//
// Each class owns one file descriptor (RAII, move-only; a moved-from or default-constructed object
// holds none, fd() == -1, and every call on it is a no-op that reports failure). Descriptors are
// close-on-exec and non-blocking; every wait is an explicit timeout in seconds (0: poll once), so a
// control loop never blocks longer than it asked. Not thread-safe: one thread per object.
//
// Errors: setting a socket up (bind, connect, listen) throws forestpilot::Error naming the address
// and what to do; traffic never throws, because a drone link is lossy: a refused send returns
// false, a silent peer is a timeout (std::nullopt), a closed one a 0-byte read or a false write.
// SIGPIPE is never raised (MSG_NOSIGNAL).
//
// Hosts are numeric IPv4 addresses ("192.168.10.1", "0.0.0.0") or "localhost" (127.0.0.1); no DNS
// lookup is ever made, so no call stalls on a resolver.
//
//     UdpSocket sock = UdpSocket::bind("0.0.0.0", 0);
//     sock.send_to({"192.168.10.1", 8889}, "command");
//     std::array<std::uint8_t, 2048> buf;
//     Endpoint from;
//     if (auto n = sock.receive(buf, 0.5, &from)) ...  // n bytes from `from`
#pragma once

#include <cstddef>
#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <utility>

namespace forestpilot::drivers {

// An IPv4 address and port, as given by the user ("127.0.0.1", 9001).
struct Endpoint {
  std::string host;
  int port = 0;
  // "127.0.0.1:9001".
  std::string str() const;
  friend bool operator==(const Endpoint&, const Endpoint&) = default;
};

// Waits at most timeout_s (0: poll once) until `fd` is ready for the poll(2) `events` (POLLIN,
// POLLOUT); true when ready, or in error (which the next call on it reports). EINTR waits on.
bool wait_ready(int fd, short events, double timeout_s);

// One owned file descriptor (closed on destruction).
class SocketFd {
 public:
  SocketFd() = default;
  explicit SocketFd(int fd) : fd_(fd) {}
  ~SocketFd();
  SocketFd(SocketFd&& other) noexcept;
  SocketFd& operator=(SocketFd&& other) noexcept;
  SocketFd(const SocketFd&) = delete;
  SocketFd& operator=(const SocketFd&) = delete;
  int get() const { return fd_; }

 private:
  int fd_ = -1;
};

class UdpSocket {
 public:
  // No socket (fd() == -1): sends return false, receives time out at once.
  UdpSocket() = default;

  // Binds host:port (port 0: any free port; host "0.0.0.0" for every interface or "127.0.0.1").
  // Throws forestpilot::Error naming the address, the system's reason and the fix, e.g. "cannot
  // bind UDP 127.0.0.1:9001 (Address already in use); another forestpilot emulate may hold it:
  // choose other ports". SO_REUSEADDR is not set, so two processes never share a port silently.
  static UdpSocket bind(const std::string& host, int port);

  // The bound port (the one the kernel chose for port 0).
  int local_port() const;

  // Sends one datagram to `to`. False when the host is not numeric IPv4 or "localhost", the
  // datagram exceeds 65507 bytes, or the kernel refuses (ECONNREFUSED after an ICMP unreachable,
  // ENETUNREACH, a full buffer: the datagram is dropped, as on the air). Never throws.
  bool send_to(const Endpoint& to, std::span<const std::uint8_t> bytes);
  bool send_to(const Endpoint& to, std::string_view text);

  // Waits at most timeout_s seconds (0: poll) for one datagram and copies it into `buf`. Returns
  // its size, truncated to buf.size() (the rest of a longer datagram is lost), or std::nullopt on
  // timeout. `from`, when given, gets the sender. Pending socket errors (an ICMP unreachable of an
  // earlier send) are cleared and waiting goes on.
  std::optional<std::size_t> receive(std::span<std::uint8_t> buf, double timeout_s,
                                     Endpoint* from = nullptr);

  int fd() const { return fd_.get(); }
  bool is_open() const { return fd_.get() >= 0; }

 private:
  explicit UdpSocket(SocketFd fd) : fd_(std::move(fd)) {}
  SocketFd fd_;
};

class TcpStream {
 public:
  // No connection (fd() == -1): writes return false, reads return 0 (closed).
  TcpStream() = default;

  // Connects to `to` within timeout_s seconds. Throws forestpilot::Error naming the endpoint and
  // the reason (refused: is the drone or emulator running and is the port right?; timeout: is this
  // computer on the drone's Wi-Fi?). TCP_NODELAY is set: small writes leave at once.
  static TcpStream connect(const Endpoint& to, double timeout_s);

  // Writes every byte, waiting at most timeout_s seconds in total for the peer to take them. False
  // when the peer is gone (EPIPE, ECONNRESET; no SIGPIPE) or did not read in time; the stream is
  // then in an unknown position and should be dropped.
  bool write_all(std::span<const std::uint8_t> bytes, double timeout_s = 2.0);

  // Waits at most timeout_s seconds (0: poll) for data. Returns the number of bytes read (at most
  // buf.size()), 0 when the peer closed the stream (or reset it), std::nullopt on timeout.
  std::optional<std::size_t> read_some(std::span<std::uint8_t> buf, double timeout_s);

  // The other end (as the kernel reports it).
  Endpoint peer() const;

  int fd() const { return fd_.get(); }
  bool is_open() const { return fd_.get() >= 0; }

 private:
  friend class TcpListener;
  explicit TcpStream(SocketFd fd) : fd_(std::move(fd)) {}
  SocketFd fd_;
};

class TcpListener {
 public:
  // Not listening (fd() == -1): accept() times out at once.
  TcpListener() = default;

  // Binds host:port with SO_REUSEADDR (a restarted emulator gets its port back while old
  // connections linger in TIME_WAIT) and listens. Port 0: any free port. Throws forestpilot::Error
  // naming the address, the reason and the fix.
  static TcpListener bind(const std::string& host, int port);

  int local_port() const;

  // Waits at most timeout_s seconds (0: poll) for one connection; std::nullopt on timeout.
  // The accepted stream has TCP_NODELAY set.
  std::optional<TcpStream> accept(double timeout_s);

  int fd() const { return fd_.get(); }
  bool is_open() const { return fd_.get() >= 0; }

 private:
  explicit TcpListener(SocketFd fd) : fd_(std::move(fd)) {}
  SocketFd fd_;
};

}  // namespace forestpilot::drivers
