// A real drone as a forestpilot::Vehicle: the same fly() loop that flies the simulator flies it.
//
//     auto link = make_drone_link(parse_vehicle_url("tello://192.168.10.1"));  // drone_kind.hpp
//     DroneVehicle drone(std::move(link), options);
//     drone.connect();   // link check: a command reply, telemetry, a decoded frame, or Error
//     drone.takeoff();
//     fly(drone, extractor, pilot, nullptr, &person, &recorder, flight);
//     drone.land();      // also what the destructor does
//
// The control loop runs at control_rate_hz on the wall clock: next_observation() waits for the
// next tick and hands over the latest decoded frame (resized to the policy's camera) with the
// telemetry; send_command() stores the command. A command thread of its own resends the latest
// command at the link's rate (the drones' watchdogs) and runs the Failsafe (failsafe.hpp) on
// every tick: it hovers when the loop or the link goes silent and lands when the link stays lost,
// the battery runs low, a stop is requested (Ctrl-C, SIGTERM through `stop`, an exception ending
// fly(), the destructor) or the person presses the land key; the emergency key cuts the motors.
// After a land or emergency, next_observation() returns false: the flight is over. Takeoff is
// refused after a stop request or the emergency key. Observation::frame_index counts control
// steps (a frame the link did not renew in time is handed over again, as a new step).
//
// Through an emulator (`truth` port), ground_truth() gives the simulator's pose, distance and
// collisions, so evaluate measures the flight; on a real drone it is null.
#pragma once

#include <atomic>
#include <condition_variable>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "forestpilot/control/pilot.hpp"
#include "forestpilot/control/vehicle.hpp"
#include "forestpilot/core/validity.hpp"
#include "forestpilot/drivers/drone_link.hpp"
#include "forestpilot/drivers/failsafe.hpp"
#include "forestpilot/drivers/net.hpp"
#include "forestpilot/drivers/person_keys.hpp"
#include "forestpilot/drivers/truth.hpp"

namespace forestpilot::drivers {

struct DroneOptions {
  double control_rate_hz = 10.0;  // the paper's 10 Hz control loop
  double forward = 1.0;           // forward input in [0, 1] while flying (the link's gain)
  // Frames are resized to this size (0: the stream's size); hfov_deg and rate_hz > 0 replace
  // the stream's field of view and frame rate in camera() (the address's `hfov` and `rate`).
  int width = 0, height = 0;
  double hfov_deg = 0.0;
  double rate_hz = 0.0;
  FailsafeOptions failsafe;
  double link_timeout_s = 5.0;              // connect(): the link check's limit (s)
  double takeoff_timeout_s = 15.0;          // takeoff(): until the drone reports flying (s)
  int truth_port = 0;                       // the emulator's ground truth (0: none)
  int key_fd = -1;                          // terminal keys (-1: none); see person_keys.hpp
  PersonAtKeys* person = nullptr;           // receives the keys (takeover, land, emergency)
  const std::atomic<bool>* stop = nullptr;  // set by a signal handler: land
  Validity is_valid() const;
};

// Counters of what the command thread did, for the summary and the tests.
struct DroneStats {
  std::int64_t commands_sent = 0;
  std::int64_t hover_ticks = 0;  // ticks the failsafe hovered
  std::int64_t frames = 0;       // decoded frames handed to the loop
  FailsafeAction final_action = FailsafeAction::fly;
  std::string failsafe_reason;  // the last non-fly reason
};

class DroneVehicle : public Vehicle, public GroundTruth {
 public:
  DroneVehicle(std::unique_ptr<DroneLink> link, const DroneOptions& options);
  ~DroneVehicle() override;  // lands if flying, stops the threads
  DroneVehicle(const DroneVehicle&) = delete;
  DroneVehicle& operator=(const DroneVehicle&) = delete;

  // The link check: throws forestpilot::Error naming what did not answer (command, telemetry,
  // video) and where, within link_timeout_s. Nothing flies before it passes.
  void connect();
  // Takes off and waits until the drone reports flying; arms the failsafe. Error on timeout.
  void takeoff();
  // Lands (idempotent) and stops the command thread; what the destructor does.
  void land();

  // ---- Vehicle ----
  bool next_observation(Observation& obs) override;
  void send_command(double lateral) override;
  double control_period_s() const override { return 1.0 / options_.control_rate_hz; }
  CameraSpec camera() const override;
  // The wall clock from takeoff (s): flight time, as the simulator's clock (before takeoff, the
  // link's clock).
  double now_s() const override { return link_->now_s() - takeoff_s_; }
  const GroundTruth* ground_truth() const override {
    return options_.truth_port > 0 ? this : nullptr;
  }

  // ---- GroundTruth (through an emulator only; distance and collisions since takeoff) ----
  PoseTruth pose() const override;
  double distance_flown_m() const override;
  std::span<const ContactTruth> contacts_last_step() const override { return contacts_; }

  // The emulator's expert command of the latest truth packet, if any.
  std::optional<double> emulator_expert_command() const;
  DroneStats stats() const;
  const std::string& name() const { return name_; }

 private:
  void command_thread();
  void truth_thread(UdpSocket socket);
  bool stop_requested_locked() const;  // under mutex_
  void end_flight(FailsafeAction action, const std::string& reason);

  std::unique_ptr<DroneLink> link_;
  DroneOptions options_;
  std::string name_;
  CameraSpec camera_;
  Failsafe failsafe_;

  mutable std::mutex mutex_;
  std::condition_variable changed_;
  bool connect_called_ = false;
  bool connected_ = false;
  bool taking_off_ = false;
  bool flying_ = false;
  bool ended_ = false;            // land or emergency sent: the flight is over
  bool landing_done_ = false;     // and resent: land() may return
  bool stop_ = false;             // land requested (land(), destructor, key, signal)
  double last_command_s_ = -1.0;  // of the control loop
  double command_ = 0.0;
  DroneStats stats_;
  std::atomic<bool> quit_{false};
  std::thread commands_, truth_thread_;

  double takeoff_s_ = 0.0;  // the link's clock at takeoff

  // control loop state (the loop's thread only)
  double next_tick_s_ = -1.0;
  std::int64_t frame_index_ = -1;  // the link's latest frame
  std::int64_t step_index_ = -1;   // Observation::frame_index: one per control step
  double frame_time_s_ = -1.0;
  cv::Mat stream_frame_;
  cv::Mat frame_;
  double reference_yaw_rad_ = 0.0;
  std::int64_t seen_collisions_ = 0;
  double distance_base_m_ = 0.0;  // the emulator's distance at takeoff
  std::vector<ContactTruth> contacts_;
  TruthPacket step_truth_;

  // latest truth packet (truth thread)
  std::optional<TruthPacket> truth_;
};

// A pilot that flies what the emulator's simulated expert would (the `expert` field of the truth
// channel): `--pilot expert` through an emulator. Throws forestpilot::Error on a drone without a
// truth channel, and when no truth packet arrived.
class EmulatorExpertPilot : public Pilot {
 public:
  explicit EmulatorExpertPilot(const DroneVehicle& drone) : drone_(drone) {}
  double decide(const PilotInput& input) override;
  std::string name() const override { return "expert"; }
  bool uses_visual_features() const override { return false; }

 private:
  const DroneVehicle& drone_;
};

}  // namespace forestpilot::drivers
