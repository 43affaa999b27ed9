// The AR.Drone 2.0's side of its SDK protocol, for the emulator.
#include <cmath>
#include <numbers>
#include <vector>

#include "forestpilot/drivers/ardrone2_protocol.hpp"
#include "forestpilot/drivers/drone_kind.hpp"
#include "forestpilot/drivers/net.hpp"
#include "forestpilot/emulators/emulated_drone.hpp"

namespace forestpilot::emulators {

namespace {

using namespace drivers::ardrone2;
using drivers::Endpoint;
using drivers::TcpListener;
using drivers::TcpStream;
using drivers::UdpSocket;

class ArDrone2Server : public ProtocolServer {
 public:
  explicit ArDrone2Server(const EmulatorOptions& o)
      : options_(o),
        lateral_tilt_(drivers::drone_kind("ardrone2").gain(o.gains, "lateral-tilt")),
        at_(UdpSocket::bind(o.host, o.port > 0 ? o.port : 5556)),
        navdata_(UdpSocket::bind(o.host, o.state_port > 0 ? o.state_port : 5554)),
        video_(TcpListener::bind(o.host, o.video_port > 0 ? o.video_port : 5555)) {}

  void receive(double timeout_s, DroneInputs& in, bool reply) override {
    // a navdata client says hello on the navdata port; a video client connects
    std::uint8_t buf[2048];
    Endpoint from;
    while (const auto n = navdata_.receive(buf, 0.0, &from)) navdata_client_ = from;
    if (!video_client_) {
      if (auto s = video_.accept(0.0)) video_client_.emplace(std::move(*s));
    }
    double wait = timeout_s;
    std::vector<AtCommand> commands;
    std::string error;
    while (true) {
      const auto n = at_.receive(buf, wait, &from);
      if (!n) return;
      wait = 0.0;
      at_client_ = from;
      commands.clear();
      if (!parse_at_packet({buf, *n}, commands, &error)) continue;  // the drone ignores it
      for (const auto& c : commands) apply(c, in, reply);
    }
  }

  bool send_frame(std::span<const std::uint8_t> au, bool keyframe, std::int64_t number,
                  double time_s) override {
    if (!video_client_) return false;
    PaveHeader h;
    h.encoded_stream_width = h.display_width = 640;
    h.encoded_stream_height = h.display_height = 368;  // 360 rounded up to macroblocks
    h.display_height = 360;
    h.frame_number = static_cast<std::uint32_t>(number);
    h.timestamp_ms = static_cast<std::uint32_t>(time_s * 1000.0);
    h.frame_type = keyframe ? kFrameTypeIdr : kFrameTypeP;
    const auto bytes = encode_pave(h, au);
    if (!video_client_->write_all(bytes)) {
      video_client_.reset();  // the client went away; the next one may connect
      return false;
    }
    return true;
  }

  void send_telemetry(const DroneTelemetry& t) override {
    if (!navdata_client_) return;
    Navdata nd;
    nd.sequence = ++sequence_;
    nd.drone_state =
        state_bit::navdata_bootstrap * (demo_ ? 0u : 1u) | (t.flying ? state_bit::flying : 0u) |
        (t.emergency ? state_bit::emergency : 0u) | (ack_ ? state_bit::command_ack : 0u) |
        (t.watchdog ? state_bit::com_watchdog : 0u) |
        (t.battery_percent < 20 ? state_bit::battery_low : 0u);
    if (demo_) {
      NavdataDemo d;
      d.ctrl_state = t.flying ? (3u << 16) : (2u << 16);  // flying / landed major states
      d.battery_percent = static_cast<std::uint32_t>(std::floor(t.battery_percent));
      d.pitch_mdeg = static_cast<float>(-t.pitch_rad * 180.0 / std::numbers::pi * 1000.0);
      d.roll_mdeg = static_cast<float>(-t.roll_rad * 180.0 / std::numbers::pi * 1000.0);
      d.yaw_mdeg = static_cast<float>(-t.yaw_rad * 180.0 / std::numbers::pi * 1000.0);
      d.altitude_mm = static_cast<std::int32_t>(std::lround(t.altitude_m * 1000.0));
      d.vy_mmps = static_cast<float>(-t.lateral_velocity_mps * 1000.0);
      nd.demo = d;
    }
    const double sec = std::floor(t.time_s);
    nd.time_raw = (static_cast<std::uint32_t>(sec) << 21) |
                  static_cast<std::uint32_t>((t.time_s - sec) * 1e6);
    navdata_.send_to(*navdata_client_, encode_navdata(nd));
  }

  void send_garbage(std::span<const std::uint8_t> bytes) override {
    if (navdata_client_) navdata_.send_to(*navdata_client_, bytes);
    if (video_client_ && !video_client_->write_all(bytes)) video_client_.reset();
  }

  std::optional<std::string> client_host() const override {
    if (navdata_client_) return navdata_client_->host;
    if (at_client_) return at_client_->host;
    return std::nullopt;
  }
  bool video_started() const override { return video_client_.has_value(); }
  std::string url() const override {
    std::string u = "ardrone2://" + options_.host + ":" + std::to_string(at_.local_port()) +
                    "?state=" + std::to_string(navdata_.local_port()) +
                    "&video=" + std::to_string(video_.local_port());
    if (options_.truth_port > 0) u += "&truth=" + std::to_string(options_.truth_port);
    return u;
  }
  int stream_width() const override { return 640; }
  int stream_height() const override { return 360; }

 private:
  void apply(const AtCommand& c, DroneInputs& in, bool reply) {
    if (c.name == "REF") {
      std::int64_t v = 0;
      if (!arg_int(c, 0, v)) return;
      const auto bits = static_cast<std::uint32_t>(v);
      // the emergency bit toggles the emergency state (motors cut / reset), as on the drone
      if (bits & (1u << 8)) {
        if (emergency_)
          in.emergency_reset = true;
        else
          in.emergency = true;
        emergency_ = !emergency_;
        return;
      }
      if (bits & (1u << 9))
        in.takeoff = true;
      else if (!(bits & (1u << 8)))
        in.land = true;
    } else if (c.name == "PCMD") {
      std::int64_t flag = 0;
      float roll = 0, pitch = 0;
      if (!arg_int(c, 0, flag) || !arg_float(c, 1, roll) || !arg_float(c, 2, pitch)) return;
      in.motion = true;
      ++in.motions;
      if (flag == 0 || pitch >= 0) ++in.hovers;
      if (flag == 0) {
        in.lateral = 0.0;
        in.forward = false;
      } else {
        // roll < 0 tilts left (+ lateral); pitch < 0 flies forward
        in.lateral = std::clamp(-static_cast<double>(roll) / lateral_tilt_, -1.0, 1.0);
        in.forward = pitch < 0;
      }
    } else if (c.name == "CONFIG") {
      if (c.args.size() >= 2 && c.args[0] == "general:navdata_demo") demo_ = c.args[1] == "TRUE";
      if (reply) ack_ = true;  // acknowledged in the next navdata's state bits
    } else if (c.name == "CTRL") {
      std::int64_t mode = 0;
      if (arg_int(c, 0, mode) && mode == 5) ack_ = false;
    }
    // FTRIM, COMWDG, CONFIG_IDS and the rest need no answer here
  }

  EmulatorOptions options_;
  double lateral_tilt_;  // the driver's gain (ardrone2_link.hpp)
  UdpSocket at_, navdata_;
  TcpListener video_;
  std::optional<TcpStream> video_client_;
  std::optional<Endpoint> navdata_client_, at_client_;
  std::uint32_t sequence_ = 0;
  bool demo_ = false;
  bool ack_ = false;
  bool emergency_ = false;
};

}  // namespace

EmulatedDrone ardrone2_emulated_drone() {
  EmulatedDrone d;
  d.scheme = "ardrone2";
  d.hover_after_s = 2.0;  // the communication watchdog: it hovers after 2 s without a command
  d.state_port_help = "navdata, ours, 5554";
  d.video_port_help = "TCP, ours, 5555";
  d.make_server = [](const EmulatorOptions& o) { return std::make_unique<ArDrone2Server>(o); };
  return d;
}

}  // namespace forestpilot::emulators
