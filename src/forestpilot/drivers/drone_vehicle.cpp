#include "forestpilot/drivers/drone_vehicle.hpp"

#include <spdlog/spdlog.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <opencv2/imgproc.hpp>
#include <set>

#include "forestpilot/core/error.hpp"
#include "forestpilot/drivers/net.hpp"

namespace forestpilot::drivers {

namespace {

std::string format_seconds(double s) {
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%g s", s);
  return buf;
}

void sleep_for_s(double s) {
  if (s > 0) std::this_thread::sleep_for(std::chrono::duration<double>(s));
}

// ContactTruth::kind wants static storage: kinds seen on the truth channel live here.
std::string_view intern_kind(const std::string& kind) {
  static std::mutex mutex;
  static std::set<std::string> kinds;
  std::lock_guard lock(mutex);
  return *kinds.insert(kind).first;
}

}  // namespace

Validity DroneOptions::is_valid() const {
  if (!(control_rate_hz > 0 && control_rate_hz <= 100))
    return Invalid{"control_rate_hz", "must be in (0, 100] Hz"};
  if (!(forward >= 0 && forward <= 1)) return Invalid{"forward", "must be in [0, 1]"};
  if (width < 0) return Invalid{"width", "must be >= 0 (0: the stream's)"};
  if (height < 0) return Invalid{"height", "must be >= 0 (0: the stream's)"};
  if ((width > 0) != (height > 0))
    return Invalid{width > 0 ? "height" : "width",
                   "must be > 0 with the other side, or both 0 (the stream's size)"};
  if (!(link_timeout_s > 0)) return Invalid{"link_timeout_s", "must be positive"};
  if (!(takeoff_timeout_s > 0)) return Invalid{"takeoff_timeout_s", "must be positive"};
  if (person == nullptr && key_fd >= 0)
    return Invalid{"key_fd", "needs a person to receive the keys"};
  return failsafe.is_valid().within("failsafe");
}

DroneVehicle::DroneVehicle(std::unique_ptr<DroneLink> link, const DroneOptions& options)
    : link_(std::move(link)), options_(options), failsafe_(options.failsafe) {
  if (const Validity v = options_.is_valid(); !v) throw Error("drone options: " + v.message());
  name_ = link_->name();
  camera_ = link_->stream_camera();
  if (options_.width > 0) {
    camera_.width = options_.width;
    camera_.height = options_.height;
  }
  if (options_.hfov_deg > 0) camera_.hfov_deg = options_.hfov_deg;
  if (options_.rate_hz > 0) camera_.rate_hz = options_.rate_hz;
}

DroneVehicle::~DroneVehicle() {
  try {
    land();
  } catch (...) {  // a destructor never throws; land() sends without waiting for answers
  }
  quit_ = true;
  if (commands_.joinable()) commands_.join();
  if (truth_thread_.joinable()) truth_thread_.join();
}

CameraSpec DroneVehicle::camera() const {
  return camera_;
}

void DroneVehicle::connect() {
  {
    std::lock_guard lock(mutex_);
    if (connect_called_) throw Error(name_ + ": connect() called twice; make a new DroneVehicle");
    connect_called_ = true;
  }
  // one limit for the whole check: the handshake, telemetry, a decoded frame, the truth
  const double deadline = link_->now_s() + options_.link_timeout_s;
  if (options_.truth_port > 0) {
    // bound here, so that a port in use is this call's error, not a thread's
    UdpSocket socket = UdpSocket::bind("0.0.0.0", options_.truth_port);
    truth_thread_ =
        std::thread([this, s = std::move(socket)]() mutable { truth_thread(std::move(s)); });
  }
  const LinkCheck first = link_->connect(options_.link_timeout_s);
  LinkCheck check = first;
  bool truth = false;
  cv::Mat probe;
  std::int64_t index = -1;
  double t = 0;
  while (true) {  // looked at once at least, even when the handshake used up the time
    check.telemetry = link_->telemetry().received_s >= 0;
    check.video = link_->frame(-1, probe, index, t);
    truth = options_.truth_port == 0 || emulator_expert_command().has_value();
    if ((check.command && check.telemetry && check.video && truth) || link_->now_s() >= deadline)
      break;
    sleep_for_s(0.02);
  }
  if (!(check.command && check.telemetry && check.video && truth)) {
    std::string what;
    auto add = [&](bool ok, const std::string& piece) {
      if (!ok) what += (what.empty() ? "" : ", ") + piece;
    };
    add(check.command, "no reply to commands");
    add(check.telemetry, "no telemetry");
    add(check.video, "no decoded video frame");
    add(truth, "no ground truth on UDP port " + std::to_string(options_.truth_port));
    throw Error(name_ + ": link check failed after " + format_seconds(options_.link_timeout_s) +
                ": " + what + (check.missing.empty() ? "" : " (" + check.missing + ")") +
                "; is the drone on, this computer on its WiFi, and the address right? Nothing "
                "took off.");
  }
  {
    std::lock_guard lock(mutex_);
    connected_ = true;
  }
  if (!commands_.joinable()) commands_ = std::thread([this] { command_thread(); });
}

bool DroneVehicle::stop_requested_locked() const {
  return stop_ || (options_.stop && options_.stop->load()) ||
         (options_.person && options_.person->land_requested());
}

void DroneVehicle::takeoff() {
  {
    std::lock_guard lock(mutex_);
    if (!connected_) throw Error(name_ + ": takeoff before the link check; call connect() first");
    if (ended_) throw Error(name_ + ": the flight has ended (" + stats_.failsafe_reason + ")");
    if (options_.person) options_.person->begin_flight();
    if (options_.person && options_.person->emergency_requested())
      throw Error(name_ + ": the emergency key was pressed; no takeoff until the program restarts");
    if (stop_requested_locked()) throw Error(name_ + ": stop requested; no takeoff");
    taking_off_ = true;  // the command thread keeps the link alive (AT*REF repeated) meanwhile
  }
  link_->takeoff();
  const double deadline = link_->now_s() + options_.takeoff_timeout_s;
  while (!link_->telemetry().flying) {
    std::string why;
    {
      std::lock_guard lock(mutex_);
      if (stop_requested_locked()) why = "stop requested during the takeoff";
      if (options_.person && options_.person->emergency_requested()) why = "the emergency key";
    }
    if (why.empty() && link_->now_s() > deadline)
      why = "did not report flying within " + format_seconds(options_.takeoff_timeout_s) +
            " of the takeoff command; check the battery and the propellers";
    if (!why.empty()) {
      {
        std::lock_guard lock(mutex_);
        taking_off_ = false;
        ended_ = true;
      }
      link_->land();
      throw Error(name_ + ": " + why + "; landing");
    }
    sleep_for_s(0.02);
  }
  std::lock_guard lock(mutex_);
  reference_yaw_rad_ = link_->telemetry().yaw_rad;
  takeoff_s_ = link_->now_s();
  // the emulator counts from its launch: this flight's distance and collisions start here
  if (truth_) {
    seen_collisions_ = truth_->collisions;
    distance_base_m_ = truth_->distance_m;
  }
  failsafe_.arm(link_->now_s());
  last_command_s_ = link_->now_s();
  command_ = 0.0;
  taking_off_ = false;
  flying_ = true;
  changed_.notify_all();
}

void DroneVehicle::land() {
  std::unique_lock lock(mutex_);
  stop_ = true;
  if (!flying_) return;
  // the command thread lands on its next tick and resends the land; wait until it is done
  const bool done =
      changed_.wait_for(lock, std::chrono::duration<double>(20 * link_->command_period_s() + 1.0),
                        [&] { return landing_done_; });
  if (!done) {  // the command thread is stuck: land from here
    ended_ = true;
    landing_done_ = true;
    lock.unlock();
    link_->land();
  }
}

void DroneVehicle::end_flight(FailsafeAction action, const std::string& reason) {
  if (action == FailsafeAction::emergency)
    link_->emergency();
  else
    link_->land();
  std::lock_guard lock(mutex_);
  // the end of a flight as asked (land(), Ctrl-C) is news; a failsafe's land is a warning
  if (!ended_ && reason.rfind("stop requested", 0) == 0)
    spdlog::info("{}: {}", name_, reason);
  else if (!ended_)
    spdlog::warn("{}: {}", name_, reason);
  ended_ = true;
  stats_.final_action = action;
  stats_.failsafe_reason = reason;
  changed_.notify_all();
}

void DroneVehicle::command_thread() {
  std::optional<TerminalKeys> keys;
  if (options_.key_fd >= 0) keys.emplace(options_.key_fd);
  std::vector<Key> pressed;
  const double period = link_->command_period_s();
  constexpr int kLandResends = 10;  // one lost datagram must not leave the drone in the air
  double next = link_->now_s();
  int land_resends = 0;
  bool emergency_sent = false;
  while (!quit_) {
    const double now = link_->now_s();
    // the person's keys first: the emergency key works whatever the loop does, in every state
    if (keys && options_.person) {
      pressed.clear();
      keys->poll(pressed);
      if (!pressed.empty()) options_.person->on_keys(pressed, now);
      options_.person->advance(now);
    }
    FailsafeInputs in;
    double command = 0.0;
    bool flying = false, ended = false, taking_off = false;
    {
      std::lock_guard lock(mutex_);
      flying = flying_;
      ended = ended_;
      taking_off = taking_off_;
      in.last_command_s = last_command_s_;
      command = command_;
      in.stop_requested = stop_requested_locked();
      in.emergency = options_.person && options_.person->emergency_requested();
    }
    const Telemetry tm = link_->telemetry();
    in.last_telemetry_s = tm.received_s;
    in.battery_percent = tm.battery_percent;
    in.last_video_s = link_->last_frame_s();

    if (in.emergency && !emergency_sent) {
      // before takeoff, while flying, while landing: motors cut
      end_flight(FailsafeAction::emergency, "the emergency key: motors cut");
      emergency_sent = true;
      land_resends = kLandResends;
    } else if (flying && !ended) {
      const FailsafeAction a = failsafe_.update(now, in);
      if (a == FailsafeAction::land || a == FailsafeAction::emergency) {
        end_flight(a, failsafe_.reason());
        emergency_sent = a == FailsafeAction::emergency;
        land_resends = kLandResends;
      } else {
        link_->move(a == FailsafeAction::fly ? Motion{command, options_.forward} : Motion{});
        std::lock_guard lock(mutex_);
        ++stats_.commands_sent;
        if (a == FailsafeAction::hover) {
          ++stats_.hover_ticks;
          stats_.failsafe_reason = failsafe_.reason();
        }
      }
    } else if (taking_off && !ended) {
      link_->move(Motion{});  // hover while taking off: the link's repeats and watchdog
    } else if (ended && land_resends > 0) {
      --land_resends;
      if (emergency_sent)
        link_->emergency();  // the link sends it only while the drone does not report it
      else
        link_->land();
      if (land_resends == 0) {
        std::lock_guard lock(mutex_);
        landing_done_ = true;
        changed_.notify_all();
      }
    }
    next += period;
    const double wait = next - link_->now_s();
    if (wait < -period) next = link_->now_s();  // late by more than a tick: do not catch up
    sleep_for_s(wait);
  }
}

void DroneVehicle::truth_thread(UdpSocket socket) {
  std::vector<std::uint8_t> buf(65536);
  std::string error;
  while (!quit_) {
    const auto n = socket.receive(buf, 0.1);
    if (!n) continue;
    TruthPacket p;
    if (!parse_truth({reinterpret_cast<const char*>(buf.data()), *n}, p, &error)) continue;
    std::lock_guard lock(mutex_);
    if (!truth_ || p.time_s >= truth_->time_s) truth_ = std::move(p);
  }
}

bool DroneVehicle::next_observation(Observation& obs) {
  const double period = control_period_s();
  // wait for the tick (the first one is now)
  double now = link_->now_s();
  if (next_tick_s_ < 0) next_tick_s_ = now;
  sleep_for_s(next_tick_s_ - now);
  now = link_->now_s();
  next_tick_s_ += period;
  if (next_tick_s_ < now - period) next_tick_s_ = now;  // a slow step: no burst to catch up
  {
    std::lock_guard lock(mutex_);
    if (ended_ || stop_ || !flying_) return false;
    if (options_.stop && options_.stop->load()) return false;
  }

  // the latest frame, resized to the policy's camera
  std::int64_t index = frame_index_;
  double received = frame_time_s_;
  if (link_->frame(frame_index_, stream_frame_, index, received)) {
    frame_index_ = index;
    frame_time_s_ = received;
    if (stream_frame_.cols != camera_.width || stream_frame_.rows != camera_.height)
      cv::resize(stream_frame_, frame_, cv::Size(camera_.width, camera_.height), 0, 0,
                 cv::INTER_AREA);
    else
      stream_frame_.copyTo(frame_);
    std::lock_guard lock(mutex_);
    ++stats_.frames;
  }
  if (frame_.empty()) {
    // no frame yet (cannot happen after connect(); guards a link that lost its first frames)
    frame_ = cv::Mat(camera_.height, camera_.width, CV_8UC3, cv::Scalar(0, 0, 0));
  }
  const Telemetry tm = link_->telemetry();
  obs.time_s = now - takeoff_s_;
  obs.frame_time_s = std::min(now, frame_time_s_) - takeoff_s_;
  obs.frame_index = ++step_index_;  // one per step: a frame the link repeated is a new step
  obs.frame = frame_;
  obs.imu.lateral_velocity_mps = tm.lateral_velocity_mps;
  obs.imu.yaw_rad = tm.yaw_rad;
  obs.reference_yaw_rad = reference_yaw_rad_;

  // ground truth of this step (emulator)
  contacts_.clear();
  if (options_.truth_port > 0) {
    std::lock_guard lock(mutex_);
    if (truth_) {
      step_truth_ = *truth_;
      const std::int64_t fresh = step_truth_.collisions - seen_collisions_;
      const std::size_t n = step_truth_.recent.size();
      for (std::int64_t k = std::min<std::int64_t>(fresh, static_cast<std::int64_t>(n)); k > 0;
           --k) {
        const auto& [id, kind] = step_truth_.recent[n - static_cast<std::size_t>(k)];
        contacts_.push_back({id, intern_kind(kind)});
      }
      seen_collisions_ = step_truth_.collisions;
    }
    obs.segment = step_truth_.segment;
  }
  return true;
}

void DroneVehicle::send_command(double lateral) {
  std::lock_guard lock(mutex_);
  command_ = clamp_command(lateral);
  last_command_s_ = link_->now_s();
}

PoseTruth DroneVehicle::pose() const {
  return {step_truth_.x_m, step_truth_.y_m, step_truth_.yaw_rad, step_truth_.lateral_velocity_mps,
          step_truth_.roll_rad};
}

double DroneVehicle::distance_flown_m() const {
  return std::max(0.0, step_truth_.distance_m - distance_base_m_);
}

std::optional<double> DroneVehicle::emulator_expert_command() const {
  std::lock_guard lock(mutex_);
  if (!truth_) return std::nullopt;
  return truth_->expert_command;
}

DroneStats DroneVehicle::stats() const {
  std::lock_guard lock(mutex_);
  return stats_;
}

double EmulatorExpertPilot::decide(const PilotInput&) {
  if (!drone_.ground_truth())
    throw Error(drone_.name() +
                ": --pilot expert needs the simulated expert of an emulator (a truth=PORT in "
                "--vehicle); on a real drone fly a --policy and take over with the keys");
  const auto c = drone_.emulator_expert_command();
  if (!c) throw Error(drone_.name() + ": no expert command on the truth channel yet");
  return *c;
}

}  // namespace forestpilot::drivers
