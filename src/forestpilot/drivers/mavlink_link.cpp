#include "forestpilot/drivers/mavlink_link.hpp"

#include <spdlog/spdlog.h>

#include <atomic>
#include <cmath>
#include <condition_variable>
#include <limits>
#include <mutex>
#include <optional>
#include <thread>

#include "forestpilot/drivers/camera_source.hpp"
#include "forestpilot/drivers/latest_frame.hpp"
#include "forestpilot/drivers/link_clock.hpp"
#include "forestpilot/drivers/mavlink_protocol.hpp"
#include "forestpilot/drivers/mavlink_transport.hpp"
#include "forestpilot/drivers/net.hpp"

namespace forestpilot::drivers {

namespace {

namespace mav = mavlink;

constexpr double kResendS = 0.5;               // a command not yet done goes again after this
constexpr double kOffboardStreamS = 0.5;       // setpoints before PX4 is asked for offboard
constexpr float kStreamIntervalUs = 50000.0f;  // the telemetry asked for: 20 Hz
constexpr std::uint32_t kStreamed[] = {mav::Attitude::kId, mav::LocalPositionNed::kId,
                                       mav::ExtendedSysState::kId, mav::SysStatus::kId};

const char* autopilot_title(Autopilot a) {
  switch (a) {
    case Autopilot::px4:
      return "PX4";
    case Autopilot::ardupilot:
      return "ArduPilot";
    case Autopilot::either:
      break;
  }
  return "MAVLink autopilot";
}
std::uint8_t autopilot_id(Autopilot a) {
  return a == Autopilot::px4 ? mav::mav_autopilot::px4 : mav::mav_autopilot::ardupilotmega;
}

// What the sequence of takeoff(), land() and emergency() is doing (mavlink_link.hpp).
enum class Phase { idle, set_guided, arming, taking_off, engaging, flying, landing, killing };

class MavlinkLink : public DroneLink {
 public:
  MavlinkLink(const VehicleUrl& url, const MavlinkOptions& options)
      : url_(url),
        options_(options),
        autopilot_(options.autopilot),
        transport_(make_mavlink_transport(url)),
        camera_url_(url.camera.empty() ? rtp_camera_url(url.video_port)
                                       : parse_camera_url(url.camera)),
        camera_(make_camera_source(camera_url_)) {}

  ~MavlinkLink() override {
    quit_ = true;
    if (mavlink_thread_.joinable()) mavlink_thread_.join();
  }

  std::string name() const override {
    return std::string(autopilot_title(autopilot_)) + " at " + where();
  }
  CameraSpec stream_camera() const override {
    CameraSpec c = kCompanionCamera;
    if (url_.hfov_deg > 0) c.hfov_deg = url_.hfov_deg;
    if (url_.rate_hz > 0) c.rate_hz = url_.rate_hz;
    return camera_spec(camera_url_, c);
  }
  double command_period_s() const override { return options_.command_period_s; }
  double now_s() const override { return clock_.now_s(); }

  LinkCheck connect(double timeout_s) override {
    transport_->open();
    camera_->start(clock_, latest_);
    mavlink_thread_ = std::thread([this] { receive_mavlink(); });

    const double deadline = now_s() + timeout_s;
    std::unique_lock lock(mutex_);
    while (now_s() < deadline && !(streams_accepted_ && attitude_s_ >= 0 && position_s_ >= 0 &&
                                   latest_.received_s() >= 0)) {
      if (!streams_accepted_ && autopilot_seen_) {
        for (const std::uint32_t id : kStreamed) {
          mav::CommandLong c = command(mav::mav_cmd::set_message_interval);
          c.param1 = static_cast<float>(id);
          c.param2 = kStreamIntervalUs;
          send_locked(c);
        }
      }
      changed_.wait_for(lock, std::chrono::duration<double>(std::min(kResendS, timeout_s)));
    }
    return check_locked();
  }

  Telemetry telemetry() const override {
    std::lock_guard lock(mutex_);
    Telemetry t;
    t.received_s = std::max(attitude_s_, position_s_);
    // body axes from north and east by the clockwise yaw; + left
    const double c = std::cos(attitude_.yaw), s = std::sin(attitude_.yaw);
    const double right = -position_.vx * s + position_.vy * c;
    t.lateral_velocity_mps = -right;
    t.yaw_rad = -attitude_.yaw;
    t.altitude_m = -position_.z;
    if (sys_status_.battery_remaining >= 0) t.battery_percent = sys_status_.battery_remaining;
    t.flying = phase_ == Phase::flying;
    t.emergency = heartbeat_.system_status == mav::mav_state::emergency ||
                  heartbeat_.system_status == mav::mav_state::flight_termination;
    return t;
  }

  bool frame(std::int64_t after_index, cv::Mat& out, std::int64_t& index,
             double& received_s) const override {
    return latest_.get(after_index, out, index, received_s);
  }
  double last_frame_s() const override { return latest_.received_s(); }

  void takeoff() override {
    std::lock_guard lock(mutex_);
    begin_locked(autopilot_ == Autopilot::ardupilot ? Phase::set_guided : Phase::arming);
  }
  // The drone's command thread repeats land() and emergency() until the flight is over: a
  // sequence under way goes on, and a drone already down is left alone.
  void land() override {
    std::lock_guard lock(mutex_);
    if (phase_ == Phase::landing || phase_ == Phase::killing || (phase_ == Phase::idle && down()))
      return;
    begin_locked(Phase::landing);
  }
  void emergency() override {
    std::lock_guard lock(mutex_);
    if (phase_ == Phase::killing || (phase_ == Phase::idle && !heartbeat_.armed())) return;
    begin_locked(Phase::killing);
  }
  void move(const Motion& m) override {
    std::lock_guard lock(mutex_);
    if (phase_ != Phase::flying) return;
    send_locked(mav::velocity_body(target_system_, target_component_,
                                   static_cast<float>(options_.forward_speed_mps * m.forward),
                                   static_cast<float>(-options_.lateral_speed_mps * m.lateral),
                                   0.0f, 0.0f));
  }

 private:
  LinkCheck check_locked() const {
    LinkCheck check;
    const std::string where = transport_->receives_on();
    if (!autopilot_seen_) {
      check.missing = wrong_autopilot_.empty()
                          ? "no autopilot HEARTBEAT on " + where + " (sent ours to " +
                                transport_->sends_to() + ")"
                          : wrong_autopilot_;
      return check;
    }
    check.command = streams_accepted_;
    check.telemetry = attitude_s_ >= 0 && position_s_ >= 0;
    check.video = latest_.received_s() >= 0;
    if (!check.command)
      check.missing =
          "no accepted COMMAND_ACK to MAV_CMD_SET_MESSAGE_INTERVAL from " + transport_->sends_to();
    else if (!check.telemetry)
      check.missing = "no ATTITUDE and LOCAL_POSITION_NED on " + where +
                      " (does the autopilot have a position estimate?)";
    else if (!check.video)
      check.missing = "no frame from the camera: " + camera_->describe();
    return check;
  }

  // "127.0.0.1:14580", "/dev/ttyACM0"; and as the address has it after the scheme
  std::string where() const {
    return url_.is_serial() ? url_.serial_device
                            : url_.host + ":" + std::to_string(url_.command_port);
  }
  std::string where_in_url() const {
    return url_.is_serial() ? "+serial://" + url_.serial_device : "://" + where();
  }

  mav::CommandLong command(std::uint16_t id) const {
    mav::CommandLong c;
    c.command = id;
    c.target_system = target_system_;
    c.target_component = target_component_;
    return c;
  }

  template <class M>
  void send_locked(const M& m) {
    header_.seq = static_cast<std::uint8_t>(header_.seq + 1);
    transport_->send(mav::encode_frame(header_, m));
  }

  void begin_locked(Phase p) {
    phase_ = p;
    next_send_s_ = 0.0;  // at once
    confirmation_ = 0;
    phase_s_ = now_s();
    takeoff_accepted_ = land_accepted_ = mode_left_ = false;
    step_locked();
  }

  // One step of the sequence: resends what is not done yet, moves on when the autopilot accepts
  // it (its COMMAND_ACK, which on_ack() also writes into the state: heartbeats come at 1 Hz only)
  // or its telemetry shows it done.
  void step_locked() {
    const double now = now_s();
    auto resend = [&](mav::CommandLong c) {
      if (now < next_send_s_) return;
      c.confirmation = confirmation_++;
      send_locked(c);
      next_send_s_ = now + kResendS;
    };
    auto advance = [&](Phase p) {
      phase_ = p;
      next_send_s_ = 0.0;
      confirmation_ = 0;
      phase_s_ = now;
    };
    const bool armed = heartbeat_.armed();
    const bool in_air = extended_.landed_state == mav::mav_landed_state::in_air;
    switch (phase_) {
      case Phase::idle:
        return;
      case Phase::set_guided:
        if (heartbeat_.custom_mode == mav::copter_mode::guided) return advance(Phase::arming);
        return resend(set_mode_command(mav::copter_mode::guided));
      case Phase::arming: {
        if (armed) return advance(Phase::taking_off);
        mav::CommandLong c = command(mav::mav_cmd::component_arm_disarm);
        c.param1 = 1.0f;
        return resend(c);
      }
      case Phase::taking_off: {
        if (autopilot_ == Autopilot::px4 && in_air) return advance(Phase::engaging);
        if (autopilot_ == Autopilot::ardupilot && in_air &&
            -position_.z >= 0.9 * options_.altitude_m)
          return advance(Phase::flying);
        if (takeoff_accepted_) return;
        mav::CommandLong c = command(mav::mav_cmd::nav_takeoff);
        c.param7 = autopilot_ == Autopilot::px4
                       ? std::numeric_limits<float>::quiet_NaN()  // MIS_TAKEOFF_ALT
                       : static_cast<float>(options_.altitude_m);
        return resend(c);
      }
      case Phase::engaging:
        if (under_our_setpoints()) return advance(Phase::flying);
        if (now - last_setpoint_s_ >= options_.command_period_s) {  // a hover, at the rate
          send_locked(mav::velocity_body(target_system_, target_component_, 0, 0, 0, 0));
          last_setpoint_s_ = now;
        }
        if (now - phase_s_ >= kOffboardStreamS)
          resend(set_mode_command(mav::px4_custom_mode(mav::px4_main_mode::offboard)));
        return;
      case Phase::flying:
        if (down()) return advance(Phase::idle);
        if (!under_our_setpoints() && !mode_left_) {
          mode_left_ = true;
          spdlog::warn(
              "{}: the autopilot left {} mode (custom mode {}): setpoints are ignored, "
              "and the link does not ask for the mode again",
              name(), autopilot_ == Autopilot::px4 ? "offboard" : "guided", heartbeat_.custom_mode);
        }
        return;
      case Phase::landing:
        if (down()) return advance(Phase::idle);
        if (land_accepted_) return;
        return resend(command(mav::mav_cmd::nav_land));
      case Phase::killing: {
        if (!armed) return advance(Phase::idle);
        mav::CommandLong c = command(mav::mav_cmd::component_arm_disarm);
        c.param1 = 0.0f;
        c.param2 = mav::kForceArmDisarm;
        return resend(c);
      }
    }
  }

  // MAV_CMD_DO_SET_MODE to `custom_mode` (PX4: the main mode in param2, the sub mode in param3).
  mav::CommandLong set_mode_command(std::uint32_t custom_mode) {
    mav::CommandLong c = command(mav::mav_cmd::do_set_mode);
    c.param1 = mav::mav_mode_flag::custom_mode_enabled;
    if (autopilot_ == Autopilot::px4) {
      c.param2 = mav::px4_main_mode_of(custom_mode);
      c.param3 = mav::px4_sub_mode_of(custom_mode);
    } else {
      c.param2 = static_cast<float>(custom_mode);
    }
    requested_mode_ = custom_mode;
    return c;
  }

  bool down() const {
    return !heartbeat_.armed() || extended_.landed_state == mav::mav_landed_state::on_ground;
  }

  bool under_our_setpoints() const {
    if (autopilot_ == Autopilot::px4)
      return mav::px4_main_mode_of(heartbeat_.custom_mode) == mav::px4_main_mode::offboard;
    return heartbeat_.custom_mode == mav::copter_mode::guided;
  }

  void on_heartbeat(const mav::Frame& f) {
    mav::Heartbeat h;
    mav::decode(f, h);
    if (h.autopilot == mav::mav_autopilot::invalid) return;  // a camera, a gimbal, a station
    const bool px4 = h.autopilot == mav::mav_autopilot::px4;
    const bool ardupilot = h.autopilot == mav::mav_autopilot::ardupilotmega;
    if (options_.autopilot == Autopilot::either && (px4 || ardupilot) && !autopilot_seen_)
      autopilot_ = px4 ? Autopilot::px4 : Autopilot::ardupilot;  // mavlink://: the one there
    if (autopilot_ == Autopilot::either || h.autopilot != autopilot_id(autopilot_)) {
      wrong_autopilot_ =
          "the autopilot on " + transport_->receives_on() + " is " +
          (px4         ? "PX4: use px4"
           : ardupilot ? "ArduPilot: use ardupilot"
                       : "of MAV_AUTOPILOT " + std::to_string(h.autopilot)) +
          (px4 || ardupilot ? where_in_url() : std::string(", which forestpilot does not fly"));
      return;
    }
    if (!autopilot_seen_) {
      autopilot_seen_ = true;
      target_system_ = f.sysid;
      target_component_ = f.compid;
      transport_->answer_last_sender();  // where it speaks from, as a ground station does
    }
    if (h.armed() != heartbeat_.armed() || h.custom_mode != heartbeat_.custom_mode)
      spdlog::debug("{}: {}, custom mode {}", name(), h.armed() ? "armed" : "disarmed",
                    h.custom_mode);
    heartbeat_ = h;
  }

  // An accepted command is the autopilot's state from now on, until its next heartbeat says
  // otherwise: the heartbeat comes once a second, the answer at once.
  void on_ack(const mav::Frame& f) {
    mav::CommandAck a;
    mav::decode(f, a);
    const bool accepted = a.result == mav::mav_result::accepted;
    if (accepted) {
      switch (a.command) {
        case mav::mav_cmd::set_message_interval:
          streams_accepted_ = true;
          break;
        case mav::mav_cmd::nav_takeoff:
          takeoff_accepted_ = true;
          break;
        case mav::mav_cmd::nav_land:
          land_accepted_ = true;
          break;
        case mav::mav_cmd::do_set_mode:
          heartbeat_.custom_mode = requested_mode_;
          break;
        case mav::mav_cmd::component_arm_disarm:
          if (phase_ == Phase::arming) heartbeat_.base_mode |= mav::mav_mode_flag::safety_armed;
          if (phase_ == Phase::killing)
            heartbeat_.base_mode &= static_cast<std::uint8_t>(~mav::mav_mode_flag::safety_armed);
          break;
        default:
          break;
      }
    }
    if (!accepted && a.result != mav::mav_result::in_progress)
      spdlog::warn("{}: command {} {}{}", name(), a.command, mav::mav_result_name(a.result),
                   status_text_.empty() ? "" : " (" + status_text_ + ")");
  }

  void on_frame(const mav::Frame& f) {
    if (f.msgid == mav::Heartbeat::kId) return on_heartbeat(f);
    if (!autopilot_seen_ || f.sysid != target_system_) return;
    const double now = now_s();
    if (mav::decode(f, attitude_)) {
      attitude_s_ = now;
    } else if (mav::decode(f, position_)) {
      position_s_ = now;
    } else if (f.msgid == mav::CommandAck::kId) {
      on_ack(f);
    } else if (mav::Statustext t; mav::decode(f, t)) {
      status_text_ = t.text_string();
      spdlog::info("{}: {}", name(), status_text_);
    } else if (!mav::decode(f, extended_)) {
      mav::decode(f, sys_status_);
    }
  }

  void send_heartbeat_locked() {
    mav::Heartbeat h = mav::Heartbeat::ground_station();
    h.type = mav::mav_type::onboard_controller;
    send_locked(h);
  }

  void receive_mavlink() {
    std::vector<std::uint8_t> buf(2048);
    mav::Parser parser;
    mav::ParseResult r;
    double next_heartbeat_s = 0.0;
    while (!quit_) {
      const std::size_t n = transport_->receive(buf, options_.command_period_s);
      std::lock_guard lock(mutex_);
      if (n > 0) {
        std::span<const std::uint8_t> in(buf.data(), n);
        while (parser.next(in, r))
          if (r.event == mav::Event::frame) on_frame(r.frame);
        while (transport_->whole_frames() && parser.flush(r))
          if (r.event == mav::Event::frame) on_frame(r.frame);
      }
      if (now_s() >= next_heartbeat_s) {
        send_heartbeat_locked();
        next_heartbeat_s = now_s() + 1.0;
      }
      step_locked();
      changed_.notify_all();
    }
  }

  VehicleUrl url_;
  MavlinkOptions options_;
  std::atomic<Autopilot> autopilot_;  // the one flown: the address's, or the first heartbeat's
  LinkClock clock_;
  std::unique_ptr<MavlinkTransport> transport_;
  std::thread mavlink_thread_;
  std::atomic<bool> quit_{false};

  mutable std::mutex mutex_;
  std::condition_variable changed_;
  mav::Header header_{.seq = 0, .sysid = 255, .compid = mav::mav_component::onboard_computer};
  bool autopilot_seen_ = false;
  std::string wrong_autopilot_;
  std::uint8_t target_system_ = 1, target_component_ = mav::mav_component::autopilot1;
  bool streams_accepted_ = false, takeoff_accepted_ = false, land_accepted_ = false;
  std::uint32_t requested_mode_ = 0;  // of the last DO_SET_MODE sent
  bool mode_left_ = false;
  mav::Heartbeat heartbeat_;  // the autopilot's latest
  mav::Attitude attitude_;
  mav::LocalPositionNed position_;
  mav::ExtendedSysState extended_;
  mav::SysStatus sys_status_{.battery_remaining = -1};
  std::string status_text_;
  double attitude_s_ = -1.0, position_s_ = -1.0;
  Phase phase_ = Phase::idle;
  double phase_s_ = 0.0, next_send_s_ = 0.0, last_setpoint_s_ = -1.0;
  std::uint8_t confirmation_ = 0;
  LatestFrame latest_;
  CameraUrl camera_url_;
  std::unique_ptr<CameraSource> camera_;  // declared last: its thread stops first
};

DroneKind mavlink_drone_kind(Autopilot a) {
  DroneKind k;
  switch (a) {
    case Autopilot::px4:
      k.scheme = "px4";
      k.summary = "PX4";
      break;
    case Autopilot::ardupilot:
      k.scheme = "ardupilot";
      k.summary = "ArduPilot Copter";
      break;
    case Autopilot::either:
      k.scheme = "mavlink";
      k.summary = "PX4 or ArduPilot Copter, as its heartbeat says,";
      break;
  }
  k.title = autopilot_title(a);
  k.summary +=
      " over MAVLink 2: commands UDP 14580, telemetry UDP 14540 and H.264 RTP video UDP "
      "5600 on this computer";
  k.default_host = "127.0.0.1";
  k.command_port = kMavlinkCommandPort;
  k.state_port = kMavlinkStatePort;
  k.video_port = kRtpVideoPort;
  k.camera = kCompanionCamera;
  k.separate_camera = true;
  k.serial_line = true;
  const MavlinkOptions d;
  k.gains = {{"lateral-speed", "left-right speed at a full lateral command (m/s)",
              d.lateral_speed_mps, 0.0, 10.0},
             {"forward-speed", "forward speed while flying (m/s)", d.forward_speed_mps, 0.0, 10.0}};
  if (a != Autopilot::px4)
    k.gains.push_back({"altitude", "ArduPilot's takeoff altitude (m)", d.altitude_m, 0.0, 100.0});
  k.make_link = [a](const VehicleUrl& url, const DroneGains& gains) {
    const DroneKind& kind = drone_kind(url.scheme);
    MavlinkOptions o;
    o.autopilot = a;
    o.lateral_speed_mps = kind.gain(gains, "lateral-speed");
    o.forward_speed_mps = kind.gain(gains, "forward-speed");
    if (a != Autopilot::px4) o.altitude_m = kind.gain(gains, "altitude");
    return make_mavlink_link(url, o);
  };
  return k;
}

}  // namespace

std::unique_ptr<DroneLink> make_mavlink_link(const VehicleUrl& url, const MavlinkOptions& options) {
  return std::make_unique<MavlinkLink>(url, options);
}

DroneKind px4_drone_kind() {
  return mavlink_drone_kind(Autopilot::px4);
}
DroneKind ardupilot_drone_kind() {
  return mavlink_drone_kind(Autopilot::ardupilot);
}
DroneKind mavlink_drone_kind() {
  return mavlink_drone_kind(Autopilot::either);
}

}  // namespace forestpilot::drivers
