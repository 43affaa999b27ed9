// The autopilot's side of MAVLink 2, PX4 or ArduPilot Copter, and the companion camera's RTP
// video, for the emulator (drivers/mavlink_link.hpp is the client).
//
// What the emulated autopilot does, as the real ones document it:
//   - HEARTBEAT at 1 Hz (a quadrotor, its autopilot, armed bit and custom mode); ATTITUDE,
//     LOCAL_POSITION_NED, EXTENDED_SYS_STATE and SYS_STATUS with every telemetry tick;
//   - arms on MAV_CMD_COMPONENT_ARM_DISARM (refused in the air unless forced: the forced disarm
//     is the emergency, the motors stop); takes off on MAV_CMD_NAV_TAKEOFF once armed (refused
//     before); lands on MAV_CMD_NAV_LAND or a land mode; disarms once landed;
//   - PX4: takeoff in AUTO.TAKEOFF, then AUTO.LOITER in the air; OFFBOARD only while setpoints
//     arrive (the last within 0.5 s: PX4 wants more than 2 Hz), and out of it to AUTO.LOITER
//     after COM_OF_LOSS_T (1 s) without one (COM_OBL_ACT as hold);
//   - ArduPilot: velocity setpoints obeyed in GUIDED, which times them out after 3 s;
//   - every command answered by COMMAND_ACK (unless the replies fault), a refusal with a
//     STATUSTEXT saying why.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <numbers>
#include <vector>

#include "forestpilot/drivers/drone_kind.hpp"
#include "forestpilot/drivers/mavlink_link.hpp"
#include "forestpilot/drivers/mavlink_protocol.hpp"
#include "forestpilot/drivers/net.hpp"
#include "forestpilot/drivers/rtp_h264.hpp"
#include "forestpilot/drivers/serial_port.hpp"
#include "forestpilot/emulators/emulated_drone.hpp"

namespace forestpilot::emulators {

namespace {

namespace mav = drivers::mavlink;
using drivers::Autopilot;
using drivers::Endpoint;
using drivers::UdpSocket;

constexpr double kOffboardRateS = 0.5;   // PX4 engages offboard only under setpoints this recent
constexpr double kOffboardLossS = 1.0;   // COM_OF_LOSS_T's default
constexpr double kGuidedTimeoutS = 3.0;  // ArduPilot's guided velocity timeout

double seconds_now() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

class MavlinkServer : public ProtocolServer {
 public:
  MavlinkServer(const EmulatorOptions& o, Autopilot autopilot)
      : options_(o),
        autopilot_(autopilot),
        scheme_(autopilot == Autopilot::px4 ? "px4" : "ardupilot"),
        lateral_speed_(drivers::drone_kind(scheme_).gain(o.gains, "lateral-speed")),
        forward_speed_(drivers::drone_kind(scheme_).gain(o.gains, "forward-speed")),
        socket_(o.serial
                    ? UdpSocket()
                    : UdpSocket::bind(o.host, o.port > 0 ? o.port : drivers::kMavlinkCommandPort)),
        video_out_(UdpSocket::bind(o.host, 0)),
        state_port_(o.state_port > 0 ? o.state_port : drivers::kMavlinkStatePort),
        video_port_(o.video_port > 0 ? o.video_port : drivers::kRtpVideoPort),
        packetizer_(0x46505256) {  // "FPRV"
    if (o.serial) line_ = drivers::PseudoTerminal::open();
    mode_ = autopilot == Autopilot::px4
                ? mav::px4_custom_mode(mav::px4_main_mode::auto_, mav::px4_auto_sub_mode::loiter)
                : mav::copter_mode::stabilize;
  }

  void receive(double timeout_s, DroneInputs& in, bool reply) override {
    std::uint8_t buf[2048];
    double wait = timeout_s;
    while (const std::size_t n = receive_bytes(buf, wait)) {
      wait = 0.0;  // drain what is there, then back to the loop
      std::span<const std::uint8_t> bytes(buf, n);
      mav::ParseResult r;
      while (parser_.next(bytes, r))
        if (r.event == mav::Event::frame) handle(r.frame, in, reply);
      while (!line_ && parser_.flush(r))  // a datagram holds whole frames; a line does not
        if (r.event == mav::Event::frame) handle(r.frame, in, reply);
    }
  }

  bool send_frame(std::span<const std::uint8_t> au, bool, std::int64_t, double time_s) override {
    if (!client_) return false;
    const auto ts =
        static_cast<std::uint32_t>(std::llround(time_s * drivers::rtp::kVideoClockHz) & 0xFFFFFFFF);
    for (const auto& p : packetizer_.packetize(au, ts))
      video_out_.send_to({client_->host, video_port_}, p);
    return true;
  }

  void send_telemetry(const DroneTelemetry& t) override {
    follow_flight(t);
    if (!client_) return;
    const double now = seconds_now();
    if (now >= next_heartbeat_s_) {
      send(heartbeat(t));
      next_heartbeat_s_ = now + 1.0;
    }
    const auto ms = static_cast<std::uint32_t>(t.time_s * 1000.0);
    mav::Attitude a;
    a.time_boot_ms = ms;
    a.roll = static_cast<float>(t.roll_rad);  // FLU and FRD agree on roll
    a.pitch = static_cast<float>(-t.pitch_rad);
    a.yaw = static_cast<float>(-t.yaw_rad);  // clockwise from north
    send(a);
    // body velocity (forward, right) turned into north and east by the clockwise yaw
    const double c = std::cos(a.yaw), s = std::sin(a.yaw);
    const double u = t.forward_velocity_mps, v = -t.lateral_velocity_mps;
    mav::LocalPositionNed p;
    p.time_boot_ms = ms;
    p.vx = static_cast<float>(u * c - v * s);
    p.vy = static_cast<float>(u * s + v * c);
    const double dt = last_time_s_ >= 0 ? std::max(0.0, t.time_s - last_time_s_) : 0.0;
    last_time_s_ = t.time_s;
    north_m_ += p.vx * dt;
    east_m_ += p.vy * dt;
    p.x = static_cast<float>(north_m_);
    p.y = static_cast<float>(east_m_);
    p.z = static_cast<float>(-t.altitude_m);
    send(p);
    mav::ExtendedSysState e;
    e.vtol_state = mav::mav_vtol_state::mc;
    const bool climbing = px4() && mode_ == mav::px4_custom_mode(mav::px4_main_mode::auto_,
                                                                 mav::px4_auto_sub_mode::takeoff);
    e.landed_state = !t.flying  ? mav::mav_landed_state::on_ground
                     : climbing ? mav::mav_landed_state::takeoff
                                : mav::mav_landed_state::in_air;
    send(e);
    mav::SysStatus st;
    st.voltage_battery = static_cast<std::uint16_t>(3 * (3500 + 7 * t.battery_percent));  // 3S
    st.current_battery = -1;
    st.battery_remaining = static_cast<std::int8_t>(std::floor(t.battery_percent));
    send(st);
  }

  void send_garbage(std::span<const std::uint8_t> bytes) override {
    if (!client_) return;
    send_bytes(bytes);
    video_out_.send_to({client_->host, video_port_}, bytes);
  }

  std::optional<std::string> client_host() const override {
    if (!client_) return std::nullopt;
    return client_->host;
  }
  bool video_started() const override { return client_.has_value(); }
  std::string url() const override {
    std::string u =
        line_
            ? scheme_ + "+serial://" + line_->slave_path +
                  "?baud=" + std::to_string(drivers::kDefaultBaud) +
                  "&video=" + std::to_string(video_port_)
            : scheme_ + "://" + options_.host + ":" + std::to_string(socket_.local_port()) +
                  "?state=" + std::to_string(state_port_) + "&video=" + std::to_string(video_port_);
    if (options_.truth_port > 0) u += "&truth=" + std::to_string(options_.truth_port);
    return u;
  }
  int stream_width() const override { return drivers::kCompanionCamera.width; }
  int stream_height() const override { return drivers::kCompanionCamera.height; }

 private:
  bool px4() const { return autopilot_ == Autopilot::px4; }
  bool obeys_setpoints() const {
    return px4() ? mav::px4_main_mode_of(mode_) == mav::px4_main_mode::offboard
                 : mode_ == mav::copter_mode::guided;
  }

  template <class M>
  void send(const M& m) {
    header_.seq = static_cast<std::uint8_t>(header_.seq + 1);
    send_bytes(mav::encode_frame(header_, m));
  }

  // The client's bytes, from UDP (the client is who sent them) or from the line (the client is
  // this computer: the video goes to loopback); 0 when none came within timeout_s.
  std::size_t receive_bytes(std::span<std::uint8_t> buf, double timeout_s) {
    if (line_) {
      const std::size_t n = line_->master.read(buf, timeout_s);
      if (n > 0) client_ = Endpoint{"127.0.0.1", 0};
      return n;
    }
    Endpoint from;
    const auto n = socket_.receive(buf, timeout_s, &from);
    if (n) client_ = from;
    return n.value_or(0);
  }
  void send_bytes(std::span<const std::uint8_t> bytes) {
    if (line_)
      line_->master.write(bytes);
    else
      socket_.send_to({client_->host, state_port_}, bytes);
  }

  void say(std::uint8_t severity, const std::string& text) {
    if (client_) send(mav::Statustext::with_text(severity, text.substr(0, 50)));
  }

  mav::Heartbeat heartbeat(const DroneTelemetry& t) const {
    mav::Heartbeat h;
    h.type = mav::mav_type::quadrotor;
    h.autopilot = px4() ? mav::mav_autopilot::px4 : mav::mav_autopilot::ardupilotmega;
    h.base_mode = mav::mav_mode_flag::custom_mode_enabled | mav::mav_mode_flag::stabilize_enabled |
                  (armed_ ? mav::mav_mode_flag::safety_armed : 0);
    h.custom_mode = mode_;
    h.system_status = t.emergency ? mav::mav_state::emergency
                      : armed_    ? mav::mav_state::active
                                  : mav::mav_state::standby;
    return h;
  }

  // The mode changes the flight itself makes: the takeoff done, offboard lost, landed.
  void follow_flight(const DroneTelemetry& t) {
    const double now = seconds_now();
    if (px4() && t.flying &&
        mode_ == mav::px4_custom_mode(mav::px4_main_mode::auto_, mav::px4_auto_sub_mode::takeoff)) {
      mode_ = mav::px4_custom_mode(mav::px4_main_mode::auto_, mav::px4_auto_sub_mode::loiter);
      say(mav::mav_severity::info, "Takeoff detected");
    }
    if (px4() && obeys_setpoints() && now - last_setpoint_s_ > kOffboardLossS) {
      mode_ = mav::px4_custom_mode(mav::px4_main_mode::auto_, mav::px4_auto_sub_mode::loiter);
      say(mav::mav_severity::critical, "Failsafe: offboard lost, holding");
    }
    if (was_flying_ && !t.flying) {
      armed_ = false;  // disarmed on the ground, after a landing or the motors cut
      if (!px4()) mode_ = mav::copter_mode::land;
    }
    was_flying_ = t.flying;
  }

  void handle(const mav::Frame& f, DroneInputs& in, bool reply) {
    if (mav::SetPositionTargetLocalNed sp; mav::decode(f, sp)) return setpoint(sp, in);
    mav::CommandLong c;
    if (!mav::decode(f, c)) return;  // the companion's heartbeat, and what the server ignores
    const std::uint8_t result = command(c, in);
    if (!reply) return;
    mav::CommandAck ack;
    ack.command = c.command;
    ack.result = result;
    ack.target_system = f.sysid;
    ack.target_component = f.compid;
    send(ack);
  }

  void setpoint(const mav::SetPositionTargetLocalNed& sp, DroneInputs& in) {
    last_setpoint_s_ = seconds_now();
    if (!obeys_setpoints() || sp.coordinate_frame != mav::mav_frame::body_ned) return;
    in.lateral = std::clamp(-static_cast<double>(sp.vy) / lateral_speed_, -1.0, 1.0);
    in.forward = sp.vx > 0.05 * forward_speed_;
    in.motion = true;
    ++in.motions;
    if (!in.forward) ++in.hovers;
  }

  std::uint8_t command(const mav::CommandLong& c, DroneInputs& in) {
    const bool flying = was_flying_;
    switch (c.command) {
      case mav::mav_cmd::set_message_interval:
        return mav::mav_result::accepted;  // everything goes with every telemetry tick
      case mav::mav_cmd::component_arm_disarm:
        if (c.param1 == 1.0f) {
          armed_ = true;
          return mav::mav_result::accepted;
        }
        if (c.param2 == mav::kForceArmDisarm) {
          in.emergency = true;
          armed_ = false;
          return mav::mav_result::accepted;
        }
        if (flying) {
          say(mav::mav_severity::warning, "Disarming denied: not landed");
          return mav::mav_result::denied;
        }
        armed_ = false;
        return mav::mav_result::accepted;
      case mav::mav_cmd::nav_takeoff:
        if (!armed_) {
          say(mav::mav_severity::warning, "Takeoff denied: disarmed");
          return mav::mav_result::denied;
        }
        if (!px4() && mode_ != mav::copter_mode::guided) {
          say(mav::mav_severity::warning, "Takeoff denied: not in GUIDED");
          return mav::mav_result::denied;
        }
        in.takeoff = true;
        if (px4())
          mode_ = mav::px4_custom_mode(mav::px4_main_mode::auto_, mav::px4_auto_sub_mode::takeoff);
        return mav::mav_result::accepted;
      case mav::mav_cmd::nav_land:
        in.land = true;
        mode_ = px4()
                    ? mav::px4_custom_mode(mav::px4_main_mode::auto_, mav::px4_auto_sub_mode::land)
                    : mav::copter_mode::land;
        return mav::mav_result::accepted;
      case mav::mav_cmd::do_set_mode:
        return set_mode(c, in);
      default:
        return mav::mav_result::unsupported;
    }
  }

  std::uint8_t set_mode(const mav::CommandLong& c, DroneInputs& in) {
    const auto main = static_cast<std::uint32_t>(c.param2);
    if (px4()) {
      if (main != mav::px4_main_mode::offboard) return mav::mav_result::unsupported;
      if (!armed_ || seconds_now() - last_setpoint_s_ > kOffboardRateS) {
        say(mav::mav_severity::warning, "Switching to Offboard is currently not available");
        return mav::mav_result::temporarily_rejected;
      }
      mode_ = mav::px4_custom_mode(mav::px4_main_mode::offboard);
      return mav::mav_result::accepted;
    }
    if (main != mav::copter_mode::guided && main != mav::copter_mode::land)
      return mav::mav_result::unsupported;
    mode_ = main;
    if (main == mav::copter_mode::land) in.land = true;
    return mav::mav_result::accepted;
  }

  EmulatorOptions options_;
  Autopilot autopilot_;
  std::string scheme_;
  double lateral_speed_, forward_speed_;  // the driver's gains (mavlink_link.hpp)
  UdpSocket socket_, video_out_;
  std::optional<drivers::PseudoTerminal> line_;  // the serial link, when options.serial
  int state_port_, video_port_;
  drivers::rtp::H264Packetizer packetizer_;
  mav::Parser parser_;
  mav::Header header_{.seq = 0, .sysid = 1, .compid = mav::mav_component::autopilot1};
  std::optional<Endpoint> client_;
  bool armed_ = false, was_flying_ = false;
  std::uint32_t mode_ = 0;
  double last_setpoint_s_ = -1e9, next_heartbeat_s_ = 0.0, last_time_s_ = -1.0;
  double north_m_ = 0.0, east_m_ = 0.0;
};

EmulatedDrone mavlink_emulated_drone(Autopilot a) {
  EmulatedDrone d;
  d.scheme = a == Autopilot::px4 ? "px4" : "ardupilot";
  d.hover_after_s = a == Autopilot::px4 ? kOffboardLossS : kGuidedTimeoutS;
  d.state_port_help = "MAVLink telemetry to the client's UDP, 14540";
  d.video_port_help = "RTP H.264 to the client's UDP, 5600";
  d.make_server = [a](const EmulatorOptions& o) { return std::make_unique<MavlinkServer>(o, a); };
  return d;
}

}  // namespace

EmulatedDrone px4_emulated_drone() {
  return mavlink_emulated_drone(Autopilot::px4);
}
EmulatedDrone ardupilot_emulated_drone() {
  return mavlink_emulated_drone(Autopilot::ardupilot);
}

}  // namespace forestpilot::emulators
