#include "forestpilot/drivers/mavlink_transport.hpp"

#include "forestpilot/drivers/net.hpp"
#include "forestpilot/drivers/serial_port.hpp"

namespace forestpilot::drivers {

namespace {

class UdpTransport : public MavlinkTransport {
 public:
  explicit UdpTransport(const VehicleUrl& url)
      : listen_port_(url.state_port), to_{url.host, url.command_port} {}
  void open() override { socket_ = UdpSocket::bind("0.0.0.0", listen_port_); }
  std::size_t receive(std::span<std::uint8_t> buf, double timeout_s) override {
    return socket_.receive(buf, timeout_s, &last_from_).value_or(0);
  }
  void send(std::span<const std::uint8_t> frame) override { socket_.send_to(to_, frame); }
  // on the receiving thread, right after the receive() that got the heartbeat
  void answer_last_sender() override { to_ = last_from_; }
  bool whole_frames() const override { return true; }
  std::string receives_on() const override { return "UDP port " + std::to_string(listen_port_); }
  std::string sends_to() const override { return to_.str(); }

 private:
  int listen_port_;
  UdpSocket socket_;
  Endpoint last_from_;  // written by receive(), read by answer_last_sender(): one thread
  Endpoint to_;         // under the link's lock
};

class SerialTransport : public MavlinkTransport {
 public:
  explicit SerialTransport(const VehicleUrl& url) : device_(url.serial_device), baud_(url.baud) {}
  void open() override { line_ = SerialPort::open(device_, baud_); }
  std::size_t receive(std::span<std::uint8_t> buf, double timeout_s) override {
    return line_.read(buf, timeout_s);
  }
  void send(std::span<const std::uint8_t> frame) override { line_.write(frame); }
  void answer_last_sender() override {}
  bool whole_frames() const override { return false; }
  std::string receives_on() const override {
    return "serial " + device_ + " at " + std::to_string(baud_) + " baud";
  }
  std::string sends_to() const override { return device_; }

 private:
  std::string device_;
  int baud_;
  SerialPort line_;
};

}  // namespace

std::unique_ptr<MavlinkTransport> make_mavlink_transport(const VehicleUrl& url) {
  if (url.is_serial()) return std::make_unique<SerialTransport>(url);
  return std::make_unique<UdpTransport>(url);
}

}  // namespace forestpilot::drivers
