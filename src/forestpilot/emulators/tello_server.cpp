// The Tello's side of the SDK 2.0 protocol, for the emulator.
#include <cmath>
#include <numbers>
#include <vector>

#include "forestpilot/drivers/drone_kind.hpp"
#include "forestpilot/drivers/net.hpp"
#include "forestpilot/drivers/tello_protocol.hpp"
#include "forestpilot/emulators/emulated_drone.hpp"

namespace forestpilot::emulators {

namespace {

using drivers::Endpoint;
using drivers::UdpSocket;

constexpr std::size_t kVideoDatagram = 1460;  // the Tello cuts its stream into such datagrams

class TelloServer : public ProtocolServer {
 public:
  explicit TelloServer(const EmulatorOptions& o)
      : options_(o),
        lateral_percent_(drivers::drone_kind("tello").gain(o.gains, "lateral-percent")),
        commands_(UdpSocket::bind(o.host, o.port > 0 ? o.port : 8889)),
        out_(UdpSocket::bind(o.host, 0)),
        state_port_(o.state_port > 0 ? o.state_port : 8890),
        video_port_(o.video_port > 0 ? o.video_port : 11111) {}

  void receive(double timeout_s, DroneInputs& in, bool reply) override {
    std::uint8_t buf[2048];
    Endpoint from;
    double wait = timeout_s;
    while (true) {
      const auto n = commands_.receive(buf, wait, &from);
      if (!n) return;
      wait = 0.0;  // drain what is there, then back to the loop
      client_ = from;
      drivers::tello::Command c;
      std::string error;
      std::string answer = "ok";
      if (!drivers::tello::parse_command({buf, *n}, c, &error)) {
        answer = "error " + error;
      } else if (c.name == "command") {
        sdk_ = true;
      } else if (!sdk_) {
        answer = "error not in SDK mode (send 'command' first)";
      } else if (c.name == "streamon") {
        streaming_ = true;
      } else if (c.name == "streamoff") {
        streaming_ = false;
      } else if (c.name == "takeoff") {
        in.takeoff = true;
      } else if (c.name == "land") {
        in.land = true;
      } else if (c.name == "emergency") {
        in.emergency = true;
      } else if (c.name == "rc") {
        // rc a b c d: a + right (percent), b + forward; no reply (SDK 2.0)
        const double a = std::stod(c.args.at(0)), b = std::stod(c.args.at(1));
        in.lateral = std::clamp(-a / lateral_percent_, -1.0, 1.0);
        in.forward = b > 0;
        in.motion = true;
        ++in.motions;
        if (b <= 0) ++in.hovers;
        continue;
      } else if (c.name == "battery?") {
        answer = std::to_string(static_cast<int>(battery_));
      } else {
        answer = "error unknown command: " + c.name;
      }
      if (reply) commands_.send_to(from, answer);
    }
  }

  bool send_frame(std::span<const std::uint8_t> au, bool, std::int64_t, double) override {
    if (!client_ || !streaming_) return false;
    const Endpoint to{client_->host, video_port_};
    for (std::size_t i = 0; i < au.size(); i += kVideoDatagram)
      out_.send_to(to, au.subspan(i, std::min(kVideoDatagram, au.size() - i)));
    return true;
  }

  void send_telemetry(const DroneTelemetry& t) override {
    battery_ = t.battery_percent;
    if (!client_ || !sdk_) return;
    drivers::tello::State s;
    s.bat = static_cast<int>(std::floor(t.battery_percent));
    s.h = static_cast<int>(std::lround(t.altitude_m * 100.0));
    s.tof = s.h + 10;
    s.yaw = static_cast<int>(std::lround(-t.yaw_rad * 180.0 / std::numbers::pi));
    s.roll = static_cast<int>(std::lround(-t.roll_rad * 180.0 / std::numbers::pi));
    s.pitch = static_cast<int>(std::lround(t.pitch_rad * 180.0 / std::numbers::pi));
    s.vgy =
        static_cast<int>(std::lround(-t.lateral_velocity_mps / drivers::tello::kVelocityUnit_mps));
    s.time = static_cast<int>(t.time_s);
    s.templ = 60;
    s.temph = 62;
    s.baro = 100.0 + t.altitude_m;
    s.agz = -1000.0;
    out_.send_to({client_->host, state_port_}, drivers::tello::format_state(s));
  }

  void send_garbage(std::span<const std::uint8_t> bytes) override {
    if (!client_) return;
    out_.send_to({client_->host, video_port_}, bytes);
    out_.send_to({client_->host, state_port_}, bytes);
  }

  std::optional<std::string> client_host() const override {
    if (!client_) return std::nullopt;
    return client_->host;
  }
  bool video_started() const override { return streaming_; }
  std::string url() const override {
    std::string u =
        "tello://" + std::string(options_.host) + ":" + std::to_string(commands_.local_port()) +
        "?state=" + std::to_string(state_port_) + "&video=" + std::to_string(video_port_);
    if (options_.truth_port > 0) u += "&truth=" + std::to_string(options_.truth_port);
    return u;
  }
  int stream_width() const override { return 960; }
  int stream_height() const override { return 720; }

 private:
  EmulatorOptions options_;
  double lateral_percent_;  // the driver's gain (tello_link.hpp)
  UdpSocket commands_, out_;
  int state_port_, video_port_;
  std::optional<Endpoint> client_;
  bool sdk_ = false, streaming_ = false;
  double battery_ = 100.0;
};

}  // namespace

EmulatedDrone tello_emulated_drone() {
  EmulatedDrone d;
  d.scheme = "tello";
  d.hover_after_s = 2.0;
  d.land_after_s = 15.0;  // the Tello lands after 15 s without a command
  d.state_port_help = "the client's UDP, 8890";
  d.video_port_help = "the client's UDP, 11111";
  d.make_server = [](const EmulatorOptions& o) { return std::make_unique<TelloServer>(o); };
  return d;
}

}  // namespace forestpilot::emulators
