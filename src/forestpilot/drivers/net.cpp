#include "forestpilot/drivers/net.hpp"

#include <arpa/inet.h>
#include <fcntl.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstring>
#include <system_error>

#include "forestpilot/core/error.hpp"

namespace forestpilot::drivers {

namespace {

using Clock = std::chrono::steady_clock;

std::string reason(int err) {
  return std::error_code(err, std::generic_category()).message();
}

// host:port -> sockaddr_in; false when the host is not numeric IPv4 or "localhost".
bool to_sockaddr(const std::string& host, int port, sockaddr_in* out) {
  if (port < 0 || port > 65535) return false;
  std::memset(out, 0, sizeof(*out));
  out->sin_family = AF_INET;
  out->sin_port = htons(static_cast<std::uint16_t>(port));
  const char* numeric = host == "localhost" ? "127.0.0.1" : host.c_str();
  return inet_pton(AF_INET, numeric, &out->sin_addr) == 1;
}

Endpoint from_sockaddr(const sockaddr_in& a) {
  char text[INET_ADDRSTRLEN] = {};
  inet_ntop(AF_INET, &a.sin_addr, text, sizeof(text));
  return {text, ntohs(a.sin_port)};
}

sockaddr* as_sockaddr(sockaddr_in* a) {
  return reinterpret_cast<sockaddr*>(a);
}

Clock::time_point deadline_after(double timeout_s) {
  const double s = std::isfinite(timeout_s) ? std::max(0.0, std::min(timeout_s, 1e6)) : 1e6;
  return Clock::now() +
         std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(s));
}

// Waits until `fd` is ready for `events` or the deadline passes; true when ready (or in error,
// which the next call on the socket reports).
bool wait_until(int fd, short events, Clock::time_point deadline) {
  for (;;) {
    const auto left = deadline - Clock::now();
    // round up, so a wait never ends before its deadline
    const auto ms =
        std::max<std::int64_t>(0, std::chrono::ceil<std::chrono::milliseconds>(left).count());
    pollfd p{fd, events, 0};
    const int r = ::poll(&p, 1, static_cast<int>(std::min<std::int64_t>(ms, 1 << 30)));
    if (r > 0) return true;
    if (r == 0) {
      if (Clock::now() >= deadline) return false;
      continue;
    }
    if (errno != EINTR) return false;
  }
}

int local_port_of(int fd) {
  if (fd < 0) return 0;
  sockaddr_in a{};
  socklen_t len = sizeof(a);
  if (::getsockname(fd, as_sockaddr(&a), &len) != 0) return 0;
  return ntohs(a.sin_port);
}

void set_nodelay(int fd) {
  const int one = 1;
  ::setsockopt(fd, IPPROTO_TCP, TCP_NODELAY, &one, sizeof(one));
}

std::string host_help(const std::string& what, const std::string& host, int port) {
  return "cannot " + what + " " + host + ":" + std::to_string(port) +
         ": not a numeric IPv4 address and port; use e.g. 127.0.0.1:9001, 0.0.0.0:9001 or "
         "localhost:9001";
}

// A bound socket of `type`; throws Error naming `proto` host:port.
SocketFd bound_socket(int type, const char* proto, const std::string& host, int port, bool reuse) {
  const std::string where = std::string(proto) + " " + host + ":" + std::to_string(port);
  sockaddr_in a{};
  if (!to_sockaddr(host, port, &a))
    throw Error(host_help(std::string("bind ") + proto, host, port));
  SocketFd fd(::socket(AF_INET, type | SOCK_NONBLOCK | SOCK_CLOEXEC, 0));
  if (fd.get() < 0) throw Error("cannot open a " + where + " socket (" + reason(errno) + ")");
  if (reuse) {
    const int one = 1;
    ::setsockopt(fd.get(), SOL_SOCKET, SO_REUSEADDR, &one, sizeof(one));
  }
  if (::bind(fd.get(), as_sockaddr(&a), sizeof(a)) != 0) {
    const int err = errno;
    std::string fix;
    if (err == EADDRINUSE)
      fix = "; another forestpilot emulate or driver may hold it: choose other ports";
    else if (err == EADDRNOTAVAIL)
      fix = "; this computer has no such address: use 0.0.0.0 or 127.0.0.1";
    else if (err == EACCES)
      fix = "; ports below 1024 need privileges: choose a port above 1024";
    throw Error("cannot bind " + where + " (" + reason(err) + ")" + fix);
  }
  return fd;
}

}  // namespace

bool wait_ready(int fd, short events, double timeout_s) {
  return wait_until(fd, events,
                    Clock::now() + std::chrono::duration_cast<Clock::duration>(
                                       std::chrono::duration<double>(std::max(0.0, timeout_s))));
}

std::string Endpoint::str() const {
  return host + ":" + std::to_string(port);
}

// ---- SocketFd ----

SocketFd::~SocketFd() {
  if (fd_ >= 0) ::close(fd_);
}

SocketFd::SocketFd(SocketFd&& other) noexcept : fd_(other.fd_) {
  other.fd_ = -1;
}

SocketFd& SocketFd::operator=(SocketFd&& other) noexcept {
  if (this != &other) {
    if (fd_ >= 0) ::close(fd_);
    fd_ = other.fd_;
    other.fd_ = -1;
  }
  return *this;
}

// ---- UdpSocket ----

UdpSocket UdpSocket::bind(const std::string& host, int port) {
  return UdpSocket(bound_socket(SOCK_DGRAM, "UDP", host, port, false));
}

int UdpSocket::local_port() const {
  return local_port_of(fd());
}

bool UdpSocket::send_to(const Endpoint& to, std::span<const std::uint8_t> bytes) {
  sockaddr_in a{};
  if (fd() < 0 || bytes.size() > 65507 || !to_sockaddr(to.host, to.port, &a)) return false;
  for (;;) {
    const auto n =
        ::sendto(fd(), bytes.data(), bytes.size(), MSG_NOSIGNAL, as_sockaddr(&a), sizeof(a));
    if (n >= 0) return static_cast<std::size_t>(n) == bytes.size();
    if (errno != EINTR) return false;
  }
}

bool UdpSocket::send_to(const Endpoint& to, std::string_view text) {
  return send_to(to, std::span<const std::uint8_t>(
                         reinterpret_cast<const std::uint8_t*>(text.data()), text.size()));
}

std::optional<std::size_t> UdpSocket::receive(std::span<std::uint8_t> buf, double timeout_s,
                                              Endpoint* from) {
  if (fd() < 0) return std::nullopt;
  const auto deadline = deadline_after(timeout_s);
  for (;;) {
    sockaddr_in a{};
    socklen_t len = sizeof(a);
    const auto n = ::recvfrom(fd(), buf.data(), buf.size(), 0, as_sockaddr(&a), &len);
    if (n >= 0) {
      if (from) *from = from_sockaddr(a);
      return static_cast<std::size_t>(n);
    }
    // EAGAIN: nothing yet; ECONNREFUSED and friends: an earlier send's ICMP error, now cleared
    if (errno != EAGAIN && errno != EWOULDBLOCK && errno != EINTR && errno != ECONNREFUSED &&
        errno != EHOSTUNREACH && errno != ENETUNREACH)
      return std::nullopt;
    if (Clock::now() >= deadline || !wait_until(fd(), POLLIN, deadline)) return std::nullopt;
  }
}

// ---- TcpStream ----

TcpStream TcpStream::connect(const Endpoint& to, double timeout_s) {
  sockaddr_in a{};
  if (!to_sockaddr(to.host, to.port, &a) || to.port == 0)
    throw Error(host_help("connect TCP", to.host, to.port));
  SocketFd fd(::socket(AF_INET, SOCK_STREAM | SOCK_NONBLOCK | SOCK_CLOEXEC, 0));
  if (fd.get() < 0)
    throw Error("cannot open a TCP socket for " + to.str() + " (" + reason(errno) + ")");
  const std::string hint =
      "; is the drone (or forestpilot emulate) running, is this computer on "
      "its network and is the port right?";
  if (::connect(fd.get(), as_sockaddr(&a), sizeof(a)) != 0) {
    if (errno != EINPROGRESS)
      throw Error("cannot connect TCP " + to.str() + " (" + reason(errno) + ")" + hint);
    if (!wait_until(fd.get(), POLLOUT, deadline_after(timeout_s)))
      throw Error("cannot connect TCP " + to.str() + ": no answer within " +
                  std::to_string(timeout_s) + " s" + hint);
    int err = 0;
    socklen_t len = sizeof(err);
    ::getsockopt(fd.get(), SOL_SOCKET, SO_ERROR, &err, &len);
    if (err != 0) throw Error("cannot connect TCP " + to.str() + " (" + reason(err) + ")" + hint);
  }
  set_nodelay(fd.get());
  return TcpStream(std::move(fd));
}

bool TcpStream::write_all(std::span<const std::uint8_t> bytes, double timeout_s) {
  if (fd() < 0) return false;
  const auto deadline = deadline_after(timeout_s);
  std::size_t done = 0;
  while (done < bytes.size()) {
    const auto n = ::send(fd(), bytes.data() + done, bytes.size() - done, MSG_NOSIGNAL);
    if (n > 0) {
      done += static_cast<std::size_t>(n);
      continue;
    }
    if (n < 0 && errno == EINTR) continue;
    if (n < 0 && (errno == EAGAIN || errno == EWOULDBLOCK)) {
      if (!wait_until(fd(), POLLOUT, deadline)) return false;
      continue;
    }
    return false;  // EPIPE, ECONNRESET, ...
  }
  return true;
}

std::optional<std::size_t> TcpStream::read_some(std::span<std::uint8_t> buf, double timeout_s) {
  if (fd() < 0) return 0;
  const auto deadline = deadline_after(timeout_s);
  for (;;) {
    const auto n = ::recv(fd(), buf.data(), buf.size(), 0);
    if (n >= 0) return static_cast<std::size_t>(n);
    if (errno != EAGAIN && errno != EWOULDBLOCK && errno != EINTR) return 0;  // reset: closed
    if (Clock::now() >= deadline || !wait_until(fd(), POLLIN, deadline)) return std::nullopt;
  }
}

Endpoint TcpStream::peer() const {
  sockaddr_in a{};
  socklen_t len = sizeof(a);
  if (fd() < 0 || ::getpeername(fd(), as_sockaddr(&a), &len) != 0) return {};
  return from_sockaddr(a);
}

// ---- TcpListener ----

TcpListener TcpListener::bind(const std::string& host, int port) {
  SocketFd fd = bound_socket(SOCK_STREAM, "TCP", host, port, true);
  if (::listen(fd.get(), 8) != 0)
    throw Error("cannot listen on TCP " + host + ":" + std::to_string(port) + " (" + reason(errno) +
                "); choose another port");
  return TcpListener(std::move(fd));
}

int TcpListener::local_port() const {
  return local_port_of(fd());
}

std::optional<TcpStream> TcpListener::accept(double timeout_s) {
  if (fd() < 0) return std::nullopt;
  const auto deadline = deadline_after(timeout_s);
  for (;;) {
    const int c = ::accept4(fd(), nullptr, nullptr, SOCK_NONBLOCK | SOCK_CLOEXEC);
    if (c >= 0) {
      set_nodelay(c);
      return TcpStream(SocketFd(c));
    }
    // EAGAIN: none yet; ECONNABORTED and friends: a client gave up in the queue, go on waiting
    if (errno != EAGAIN && errno != EWOULDBLOCK && errno != EINTR && errno != ECONNABORTED &&
        errno != EPROTO)
      return std::nullopt;
    if (Clock::now() >= deadline || !wait_until(fd(), POLLIN, deadline)) return std::nullopt;
  }
}

}  // namespace forestpilot::drivers
