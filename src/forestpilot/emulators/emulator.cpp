#include "forestpilot/emulators/emulator.hpp"

#include <spdlog/spdlog.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <deque>
#include <limits>
#include <opencv2/imgproc.hpp>
#include <thread>

#include "forestpilot/core/error.hpp"
#include "forestpilot/core/rng.hpp"
#include "forestpilot/drivers/h264.hpp"
#include "forestpilot/drivers/net.hpp"
#include "forestpilot/drivers/truth.hpp"
#include "forestpilot/emulators/emulated_drone.hpp"
#include "forestpilot/experts/expert_pilot.hpp"
#include "forestpilot/sim/sim_vehicle.hpp"

namespace forestpilot::emulators {

namespace {

// "2 s", "15 s"
std::string seconds(double s) {
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%g s", s);
  return buf;
}

}  // namespace

bool EmulatorFault::active(double flight_time_s, bool flying) const {
  if (always) return true;
  if (!flying) return false;
  return flight_time_s >= start_s && flight_time_s < start_s + duration_s;
}

EmulatorFault parse_fault(const std::string& text) {
  const auto at = text.find('@');
  auto bad = [&](const std::string& why) {
    return Error("--fault " + text + ": " + why +
                 "; use KIND@START+DURATION (seconds of flight) or KIND@always, KIND one of "
                 "video, telemetry, replies, stall, garbage (e.g. video@5+3)");
  };
  if (at == std::string::npos) throw bad("no '@'");
  EmulatorFault f;
  const std::string kind = text.substr(0, at), when = text.substr(at + 1);
  if (kind == "video")
    f.kind = EmulatorFault::Kind::video;
  else if (kind == "telemetry")
    f.kind = EmulatorFault::Kind::telemetry;
  else if (kind == "replies")
    f.kind = EmulatorFault::Kind::replies;
  else if (kind == "stall")
    f.kind = EmulatorFault::Kind::stall;
  else if (kind == "garbage")
    f.kind = EmulatorFault::Kind::garbage;
  else
    throw bad("unknown kind '" + kind + "'");
  if (when == "always") {
    f.always = true;
    return f;
  }
  const auto plus = when.find('+');
  if (plus == std::string::npos) throw bad("no '+DURATION'");
  try {
    std::size_t used = 0;
    f.start_s = std::stod(when.substr(0, plus), &used);
    if (used != plus) throw bad("bad start");
    const std::string d = when.substr(plus + 1);
    f.duration_s = d == "inf" ? std::numeric_limits<double>::infinity() : std::stod(d, &used);
    if (d != "inf" && used != d.size()) throw bad("bad duration");
  } catch (const std::invalid_argument&) {
    throw bad("not a number");
  }
  if (!(f.start_s >= 0) || !(f.duration_s > 0)) throw bad("start must be >= 0, duration > 0");
  return f;
}

Validity EmulatorOptions::is_valid() const {
  const std::pair<const char*, int> ports[] = {{"port", port},
                                               {"state_port", state_port},
                                               {"video_port", video_port},
                                               {"truth_port", truth_port}};
  for (const auto& [field, p] : ports)
    if (p < 0 || p > 65535) return Invalid{field, "must be in 0-65535"};
  if (!(battery_percent > 0 && battery_percent <= 100))
    return Invalid{"battery_percent", "must be in (0, 100] %"};
  if (!(battery_drain_per_s >= 0)) return Invalid{"battery_drain_per_s", "must be >= 0 %/s"};
  if (!(delay_s >= 0 && delay_s < 5)) return Invalid{"delay_s", "must be in [0, 5) s"};
  if (crf < 0 || crf > 51) return Invalid{"crf", "must be in 0-51"};
  return {};
}

struct Emulator::Impl {
  const sim::World& world;
  const EmulatedDrone& drone;  // the registry's, for the life of the process
  EmulatorOptions options;
  std::unique_ptr<ProtocolServer> server;
  std::optional<drivers::UdpSocket> truth_out;

  mutable std::mutex mutex;
  EmulatorSummary summary;

  Impl(const sim::World& w, const EmulatedDrone& d, const EmulatorOptions& o)
      : world(w), drone(d), options(o) {
    server = d.make_server(o);
    if (o.truth_port > 0) truth_out.emplace(drivers::UdpSocket::bind(o.host, 0));
  }

  void event(double t, double ft, std::string what, std::string detail = {}) {
    spdlog::info("emulator t={:.2f} s flight {:.2f} s: {} {}", t, ft, what, detail);
    std::lock_guard lock(mutex);
    summary.events.push_back({t, ft, std::move(what), std::move(detail)});
  }

  bool fault(EmulatorFault::Kind k, double ft, bool flying) const {
    for (const auto& f : options.faults)
      if (f.kind == k && f.active(ft, flying)) return true;
    return false;
  }

  void run(const std::atomic<bool>& stop);
};

Emulator::Emulator(const sim::World& world, const std::string& scheme,
                   const EmulatorOptions& options) {
  const EmulatedDrone* drone = find_emulated_drone(scheme);
  if (!drone)
    throw Error("no emulator of the drone '" + scheme + "'; the emulated drones are " +
                emulated_drone_list());
  if (const Validity v = options.is_valid(); !v) throw Error("emulator options: " + v.message());
  const drivers::DroneKind& kind = drivers::drone_kind(scheme);
  if (const Validity v = kind.gains_valid(options.gains); !v)
    throw Error("emulator options: " + v.message());
  if (options.serial && !kind.serial_line)
    throw Error("--serial: the " + kind.title +
                " has no serial link; the emulators with one are "
                "px4 and ardupilot");
  impl_ = std::make_unique<Impl>(world, *drone, options);
}

Emulator::~Emulator() = default;

std::string Emulator::url() const {
  // the camera is the simulator's, not the drone's: the address says so
  drivers::VehicleUrl u = drivers::parse_vehicle_url(impl_->server->url());
  u.hfov_deg = impl_->world.params().camera.hfov_deg;
  u.rate_hz = impl_->world.params().camera.rate_hz;
  return u.str();
}

EmulatorSummary Emulator::summary() const {
  std::lock_guard lock(impl_->mutex);
  return impl_->summary;
}

void Emulator::run(const std::atomic<bool>& stop) {
  impl_->run(stop);
}

namespace {

// One run of the emulator: the simulated drone, what the commands asked of it, the encoder and
// the queue of delayed packets. Emulator::Impl::run() calls the stages once per control period.
class Session {
 public:
  explicit Session(Emulator::Impl& impl)
      : impl_(impl),
        drone_(impl.world, sim_options(impl.options)),
        expert_(drone_, expert_options(impl.options)),
        encoder_(encoder_options(impl, drone_.control_period_s())),
        garbage_rng_(impl.options.garbage_seed, "emulator-garbage") {
    drone_.next_observation(obs_);  // time 0, on the ground
  }

  double period_s() const { return drone_.control_period_s(); }

  // Faults run on the wall clock from takeoff (simulated time stands still while hovering).
  double fault_time(double now) const { return flying_ || landed_ ? now - takeoff_wall_ : 0.0; }
  bool replies(double now) const {
    const double t = fault_time(now);
    return !impl_.fault(EmulatorFault::Kind::replies, t, flying_) &&
           !impl_.fault(EmulatorFault::Kind::stall, t, flying_);
  }

  // 1. the commands of this tick
  void apply(const DroneInputs& in, double now) {
    const double ft = fault_time(now);
    if (in.emergency && !emergency_) {
      emergency_ = true;
      flying_ = false;
      impl_.event(now, ft, "emergency");
    }
    if (in.emergency_reset && emergency_) {
      emergency_ = false;  // the motors may start again: a driver that toggled twice
      impl_.event(now, ft, "emergency-reset");
    }
    if (in.takeoff && !flying_ && !emergency_) {
      // after a land it takes off again where it landed (a person carries a real drone back)
      flying_ = true;
      landed_ = false;
      hovering_ = true;
      last_motion_s_ = now;
      takeoff_wall_ = now;
      impl_.event(now, ft, "takeoff");
    }
    if (in.land && flying_) {
      flying_ = false;
      landed_ = true;
      impl_.event(now, ft, "land");
    }
    if (in.motion) {
      last_motion_s_ = now;
      std::lock_guard lock(impl_.mutex);
      impl_.summary.motion_commands += in.motions;
      impl_.summary.hover_commands += in.hovers;
    }
    if (in.motion && flying_) {
      const bool hover = !in.forward;
      if (hover != hovering_) impl_.event(now, ft, hover ? "hover" : "fly");
      hovering_ = hover;
      lateral_ = in.lateral.value_or(0.0);
    }
    // the drone's own watchdogs (EmulatedDrone): the AR.Drone and the Tello hover after 2 s
    // without commands, the Tello lands after 15 s
    const EmulatedDrone& drone = impl_.drone;
    watchdog_ = flying_ && now - last_motion_s_ > drone.hover_after_s;
    if (watchdog_ && !hovering_) {
      hovering_ = true;
      impl_.event(now, ft, "watchdog",
                  "no command for " + seconds(drone.hover_after_s) + ": hovering");
    }
    if (flying_ && now - last_motion_s_ > drone.land_after_s) {
      flying_ = false;
      landed_ = true;
      impl_.event(now, ft, "land", "no command for " + seconds(drone.land_after_s));
    }
  }

  // 2. the simulated drone flies forward with the lateral input, or holds still
  void step(double now) {
    if (!flying_ || hovering_) return;
    drone_.send_command(lateral_);
    executed_ = lateral_;
    drone_.next_observation(obs_);
    battery_ = std::max(0.0, battery_ - impl_.options.battery_drain_per_s * period_s());
    for (const auto& c : drone_.collisions_last_step()) {
      ++collisions_;
      recent_.emplace_back(c.obstacle_id, std::string(sim::to_string(c.kind)));
      if (recent_.size() > drivers::kMaxRecentCollisions) recent_.erase(recent_.begin());
      impl_.event(now, drone_.state().time_s, "collision", std::string(sim::to_string(c.kind)));
    }
  }

  // 3-4. the frame and the telemetry, sent once the added delay is over (the faults allowing)
  void send_outputs(double now) {
    const ProtocolServer& server = *impl_.server;
    const int width = server.stream_width(), height = server.stream_height();
    if (obs_.frame.cols != width || obs_.frame.rows != height)
      cv::resize(obs_.frame, stream_frame_, cv::Size(width, height), 0, 0, cv::INTER_LINEAR);
    else
      stream_frame_ = obs_.frame;
    bool key = false;
    const auto au = encoder_.encode(stream_frame_, &key);
    queue_.push_back(
        {now + impl_.options.delay_s, {au.begin(), au.end()}, key, frame_number_++, telemetry()});
    const double t = fault_time(now);
    const bool stall = impl_.fault(EmulatorFault::Kind::stall, t, flying_);
    while (!queue_.empty() && queue_.front().send_s <= now) {
      const Pending& p = queue_.front();
      if (!stall && !impl_.fault(EmulatorFault::Kind::video, t, flying_) &&
          impl_.server->send_frame(p.au, p.keyframe, p.number, p.telemetry.time_s)) {
        std::lock_guard lock(impl_.mutex);
        ++impl_.summary.frames_sent;
      }
      if (!stall && !impl_.fault(EmulatorFault::Kind::telemetry, t, flying_))
        impl_.server->send_telemetry(p.telemetry);
      queue_.pop_front();
    }
    if (impl_.fault(EmulatorFault::Kind::garbage, t, flying_)) {
      std::vector<std::uint8_t> junk(64 + garbage_rng_.below(1400));
      for (auto& b : junk) b = static_cast<std::uint8_t>(garbage_rng_.below(256));
      impl_.server->send_garbage(junk);
    }
  }

  // 5. the ground truth and the expert's command, for the client's truth port
  void send_truth() {
    if (!impl_.truth_out || !impl_.server->client_host()) return;
    const auto& s = drone_.state();
    drivers::TruthPacket t;
    t.time_s = s.time_s;
    t.frame_index = frame_number_ - 1;
    t.segment = obs_.segment;
    t.x_m = s.x_m;
    t.y_m = s.y_m;
    t.yaw_rad = s.yaw_rad;
    t.lateral_velocity_mps = s.lateral_velocity_mps;
    t.roll_rad = s.roll_rad;
    t.distance_m = drone_.distance_flown_m();
    t.collisions = collisions_;
    t.recent = recent_;
    t.expert_command = expert_.decide(PilotInput{obs_, {}, executed_});
    impl_.truth_out->send_to({*impl_.server->client_host(), impl_.options.truth_port},
                             drivers::encode_truth(t));
  }

  void publish() const {
    std::lock_guard lock(impl_.mutex);
    impl_.summary.flying = flying_;
    impl_.summary.landed = landed_;
    impl_.summary.emergency = emergency_;
    impl_.summary.distance_m = drone_.distance_flown_m();
    impl_.summary.flight_time_s = drone_.state().time_s;
    impl_.summary.collisions = collisions_;
  }

 private:
  // the simulated drone, as a rollout builds it (dagger/rollout.cpp)
  static sim::SimOptions sim_options(const EmulatorOptions& o) {
    sim::SimOptions so;
    so.seed = o.vehicle_seed;
    so.start_x_m = o.start_x_m;
    so.start_y_m = o.start_y_m;
    so.free_start = true;
    so.render_ids = true;  // the expert's "visible" knowledge
    return so;
  }
  static ExpertOptions expert_options(const EmulatorOptions& o) {
    ExpertOptions eo;
    eo.seed = o.expert_seed;
    return eo;
  }
  static drivers::H264EncoderOptions encoder_options(const Emulator::Impl& impl, double period) {
    drivers::H264EncoderOptions e;
    e.width = impl.server->stream_width();
    e.height = impl.server->stream_height();
    e.rate_hz = 1.0 / period;
    e.gop = 10;  // a keyframe a second: a decoder that lost a datagram recovers within 1 s
    e.crf = impl.options.crf;
    return e;
  }

  // what the telemetry reports now, in REP 103 units
  DroneTelemetry telemetry() const {
    DroneTelemetry tm;
    tm.flying = flying_;
    tm.emergency = emergency_;
    tm.watchdog = watchdog_;
    tm.lateral_velocity_mps = flying_ && !hovering_ ? obs_.imu.lateral_velocity_mps : 0.0;
    tm.forward_velocity_mps =
        flying_ && !hovering_ ? drone_.vehicle_params().forward_speed_mps : 0.0;
    tm.yaw_rad = obs_.imu.yaw_rad;
    tm.roll_rad = drone_.state().roll_rad;
    tm.altitude_m = flying_ ? drone_.vehicle_params().altitude_m : 0.0;
    tm.battery_percent = battery_;
    tm.time_s = drone_.state().time_s;
    return tm;
  }

  struct Pending {  // a frame and its telemetry waiting out the added delay
    double send_s;
    std::vector<std::uint8_t> au;
    bool keyframe;
    std::int64_t number;
    DroneTelemetry telemetry;
  };

  Emulator::Impl& impl_;
  sim::SimVehicle drone_;
  ExpertPilot expert_;
  drivers::H264Encoder encoder_;
  Rng garbage_rng_;
  Observation obs_;
  cv::Mat stream_frame_;
  std::deque<Pending> queue_;
  bool flying_ = false, hovering_ = true, landed_ = false, emergency_ = false, watchdog_ = false;
  double battery_ = impl_.options.battery_percent;
  double lateral_ = 0.0, executed_ = 0.0;
  double last_motion_s_ = -1.0, takeoff_wall_ = 0.0;
  std::int64_t frame_number_ = 0, collisions_ = 0;
  std::vector<std::pair<std::int64_t, std::string>> recent_;
};

}  // namespace

void Emulator::Impl::run(const std::atomic<bool>& stop) {
  using clock = std::chrono::steady_clock;
  const auto launch = clock::now();
  auto wall = [&] { return std::chrono::duration<double>(clock::now() - launch).count(); };
  Session session(*this);
  DroneInputs in;
  double next_tick = wall();
  while (!stop.load()) {
    // the commands until the tick, answered as they come
    server->receive(std::max(0.0, next_tick - wall()), in, session.replies(wall()));
    if (wall() < next_tick) continue;
    next_tick += session.period_s();
    if (next_tick < wall() - session.period_s()) next_tick = wall();  // late: no catching up
    const double now = wall();
    session.apply(in, now);
    in = {};
    session.step(now);
    session.send_outputs(now);
    session.send_truth();
    session.publish();
  }
}

}  // namespace forestpilot::emulators
