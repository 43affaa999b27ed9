// Drone emulators: the AR.Drone 2.0, the Tello, and any emulated drone registered
// (emulated_drone.hpp), served on loopback, backed by the simulator.
//
// `forestpilot emulate ardrone2|tello --world W` answers the drone's real protocol (the codecs
// of drivers/ardrone2_protocol.hpp and drivers/tello_protocol.hpp) so that the drivers, the
// failsafes and `fly --vehicle ...` are tested end to end without a drone:
//
//   every control period (the world's, 10 Hz) on the wall clock
//     1. take the commands that arrived (takeoff, land, emergency, motion), answer them
//     2. flying with a forward input: step the simulated drone with the lateral input divided by
//        the driver's gain; hovering or on the ground: the simulated drone holds still
//     3. render, encode H.264 (libx264) and send the frame (PaVE over TCP, or UDP datagrams)
//     4. send the telemetry (navdata with demo, time and checksum options, or the state string)
//     5. send the ground truth and the simulated expert's command on the truth port, if any
//
// Faults are injected by option (EmulatorFault): the video, the telemetry, the replies or all of
// them silent for a while, garbage bytes on the video and telemetry, a constant added delay, a
// battery that drains. Everything the emulator saw is kept as events (takeoff, land, emergency,
// hover, collision) for the tests and the log file.
#pragma once

#include <atomic>
#include <cstdint>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

#include "forestpilot/core/validity.hpp"
#include "forestpilot/drivers/drone_kind.hpp"
#include "forestpilot/sim/world.hpp"

namespace forestpilot::emulators {

// A fault of the link, from `start_s` for `duration_s` seconds after takeoff (wall clock;
// `always`: from launch, forever). Parsed from "KIND@START+DURATION" or "KIND@always".
struct EmulatorFault {
  enum class Kind { video, telemetry, replies, stall, garbage };
  Kind kind = Kind::video;
  double start_s = 0.0;
  double duration_s = 0.0;
  bool always = false;
  bool active(double flight_time_s, bool flying) const;
};
// Throws forestpilot::Error naming the text and the valid kinds.
EmulatorFault parse_fault(const std::string& text);

struct EmulatorOptions {
  std::string host = "127.0.0.1";  // bind address
  // Ports (0: the drone's documented one). For the Tello, state, video and truth are the
  // client's ports the emulator sends to; for the AR.Drone, state and video are the emulator's.
  int port = 0, state_port = 0, video_port = 0;
  int truth_port = 0;              // the client's truth port (0: no truth channel)
  std::uint64_t vehicle_seed = 0;  // the simulated drone's noise (SimOptions::seed)
  std::uint64_t expert_seed = 0;
  double start_x_m = 0.0, start_y_m = 0.0;
  // The drivers' gains by option name (drivers/drone_kind.hpp: "tello-lateral-percent"), to turn
  // inputs back into commands; unset: the kind's default.
  drivers::DroneGains gains;
  double battery_percent = 100.0;    // at launch
  double battery_drain_per_s = 0.0;  // while flying (%/s)
  double delay_s = 0.0;              // added to every frame and telemetry packet (s)
  std::vector<EmulatorFault> faults;
  int crf = 23;  // H.264 quality (libx264 CRF)
  // A drone with a serial link (DroneKind::serial_line: the MAVLink autopilots) speaks over a
  // pseudo-terminal instead of UDP; url() names its slave (px4+serial:///dev/pts/N?...).
  bool serial = false;
  std::uint64_t garbage_seed = 1;
  Validity is_valid() const;
};

struct EmulatorEvent {
  double time_s = 0.0;         // emulator wall clock since launch
  double flight_time_s = 0.0;  // simulated flight time
  std::string what;  // "takeoff", "land", "emergency", "hover", "fly", "collision", "watchdog"
  std::string detail;
};

struct EmulatorSummary {
  bool flying = false;
  bool landed = false;  // a land after a takeoff
  bool emergency = false;
  double distance_m = 0.0;  // along the reference line
  double flight_time_s = 0.0;
  std::int64_t collisions = 0;
  std::int64_t frames_sent = 0;
  std::int64_t motion_commands = 0;  // rc / PCMD received
  std::int64_t hover_commands = 0;   // of them, hovers
  std::vector<EmulatorEvent> events;
};

class Emulator {
 public:
  // Serves the emulated drone of `scheme` (emulated_drone.hpp). Binds the sockets. Throws
  // forestpilot::Error for a scheme without an emulator (naming the emulated ones), invalid
  // options or gains, and a port that is taken. `world` must outlive this.
  Emulator(const sim::World& world, const std::string& scheme, const EmulatorOptions& options);
  ~Emulator();
  Emulator(const Emulator&) = delete;
  Emulator& operator=(const Emulator&) = delete;

  // Serves until `stop` is set (Ctrl-C in `forestpilot emulate`, the test's end).
  void run(const std::atomic<bool>& stop);

  // The address a driver connects to ("tello://127.0.0.1:9000?state=...&video=...").
  std::string url() const;
  EmulatorSummary summary() const;  // thread-safe: tests read it while run() serves

  struct Impl;

 private:
  std::unique_ptr<Impl> impl_;
};

}  // namespace forestpilot::emulators
