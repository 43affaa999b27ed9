// forestpilot emulate ardrone2|tello|... --world park [--test-line 1] [--port 9000
//     --state-port 9001 --video-port 9002 --truth-port 9003] [--serial] [--fault video@5+3 ...]
//     [--seconds 60]
//
// Any emulated drone registered (emulators/emulated_drone.hpp); the help and the errors list them.
#include <CLI/CLI.hpp>
#include <atomic>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <fstream>
#include <functional>
#include <nlohmann/json.hpp>
#include <thread>

#include "apps/commands.hpp"
#include "apps/option_error.hpp"
#include "apps/run_options.hpp"
#include "apps/vehicle_args.hpp"
#include "forestpilot/core/error.hpp"
#include "forestpilot/core/rng.hpp"
#include "forestpilot/emulators/emulated_drone.hpp"
#include "forestpilot/emulators/emulator.hpp"
#include "forestpilot/eval/evaluate.hpp"

namespace forestpilot::app {

namespace {

struct EmulateArgs {
  std::string drone;
  std::string world = "park";
  std::uint64_t world_seed = 1;
  std::uint64_t test_line = 1;
  std::vector<double> start;
  std::string host = "127.0.0.1";
  int port = 0, state_port = 0, video_port = 0, truth_port = 0;
  bool serial = false;
  std::vector<std::string> faults;
  double battery = 100.0, battery_drain = 0.0, delay_ms = 0.0, seconds = 0.0;
  drivers::DroneGains gains;  // --<scheme>-<gain> (vehicle_args.hpp)
  std::string log;
};

// The emulator's options from the command line, in `world`.
emulators::EmulatorOptions emulator_options(const EmulateArgs& a, const sim::World& world) {
  emulators::EmulatorOptions o;
  // the start: the test line of evaluate --seeds N (its first flight), unless --start X,Y
  EvaluationOptions eo;
  eo.seeds = {a.test_line};
  eo.distance_m = 1000.0;
  const RolloutSpec line = test_flights(world, eo).front();
  o.start_x_m = line.start_x_m;
  o.start_y_m = line.start_y_m;
  o.vehicle_seed = derive_seed(line.seed, "vehicle");
  o.expert_seed = derive_seed(line.seed, "expert");
  if (!a.start.empty()) {
    if (a.start.size() != 2) throw Error("--start X,Y: two numbers (m)");
    o.start_x_m = a.start[0];
    o.start_y_m = a.start[1];
  }
  o.host = a.host;
  o.port = a.port;
  o.state_port = a.state_port;
  o.video_port = a.video_port;
  o.serial = a.serial;
  o.truth_port = a.truth_port;
  for (const auto& f : a.faults) o.faults.push_back(emulators::parse_fault(f));
  o.battery_percent = a.battery;
  o.battery_drain_per_s = a.battery_drain;
  o.delay_s = a.delay_ms / 1000.0;
  o.gains = a.gains;
  return o;
}

// --log: what happened, as JSON.
void write_log(const EmulateArgs& a, const sim::World& world, const emulators::EmulatorSummary& s) {
  nlohmann::json events = nlohmann::json::array();
  for (const auto& e : s.events)
    events.push_back({{"time_s", e.time_s},
                      {"flight_time_s", e.flight_time_s},
                      {"event", e.what},
                      {"detail", e.detail}});
  const nlohmann::json j = {{"drone", a.drone},
                            {"world", world.params().name},
                            {"distance_m", s.distance_m},
                            {"flight_time_s", s.flight_time_s},
                            {"collisions", s.collisions},
                            {"frames_sent", s.frames_sent},
                            {"motion_commands", s.motion_commands},
                            {"hover_commands", s.hover_commands},
                            {"landed", s.landed},
                            {"emergency", s.emergency},
                            {"events", events}};
  std::ofstream out(a.log);
  out << j.dump(2) << "\n";
  if (!out) throw Error("--log " + a.log + ": cannot write");
}

void run_emulate(const EmulateArgs& a) {
  if (!emulators::find_emulated_drone(a.drone))
    throw Error("emulate '" + a.drone + "': use " + emulators::emulated_drone_list());
  const sim::World world = sim::World::load(a.world, a.world_seed);
  const emulators::EmulatorOptions o = emulator_options(a, world);
  static constexpr OptionOfField kOptions[] = {{"port", "--port"},
                                               {"state_port", "--state-port"},
                                               {"video_port", "--video-port"},
                                               {"truth_port", "--truth-port"},
                                               {"battery_percent", "--battery"},
                                               {"battery_drain_per_s", "--battery-drain"}};
  if (const Validity v = o.is_valid(); !v) throw option_error(v.invalid(), kOptions, "emulate");
  // the gains' fields are their options already (--tello-lateral-percent)
  if (const Validity v = drivers::drone_kind(a.drone).gains_valid(o.gains); !v)
    throw Error(v.message());
  emulators::Emulator emulator(world, a.drone, o);
  StopSignals signals;
  std::printf("emulating %s in %s (test line %llu) at %s\n", a.drone.c_str(),
              world.params().name.c_str(), static_cast<unsigned long long>(a.test_line),
              emulator.url().c_str());
  std::fflush(stdout);
  std::atomic<bool> stop{false};
  std::thread watch([&] {
    const auto start = std::chrono::steady_clock::now();
    while (!stop) {
      if (StopSignals::flag()->load()) stop = true;
      if (a.seconds > 0 &&
          std::chrono::steady_clock::now() - start > std::chrono::duration<double>(a.seconds))
        stop = true;
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
  });
  try {
    emulator.run(stop);
  } catch (...) {
    stop = true;
    watch.join();
    throw;
  }
  watch.join();
  const auto s = emulator.summary();
  std::printf("flown %.1f m in %.1f s of flight, %lld collisions, %lld frames sent%s%s\n",
              s.distance_m, s.flight_time_s, static_cast<long long>(s.collisions),
              static_cast<long long>(s.frames_sent), s.landed ? ", landed" : "",
              s.emergency ? ", emergency" : "");
  if (!a.log.empty()) write_log(a, world, s);
}

// "ardrone2: X; tello: Y" over the emulated drones, X and Y from `what` (for the help)
std::string per_drone(const std::function<std::string(const drivers::DroneKind&,
                                                      const emulators::EmulatedDrone&)>& what) {
  std::string s;
  for (const emulators::EmulatedDrone* e : emulators::emulated_drones())
    s += (s.empty() ? "" : "; ") + e->scheme + ": " + what(drivers::drone_kind(e->scheme), *e);
  return s;
}

}  // namespace

void add_emulate_command(CLI::App& app) {
  auto a = std::make_shared<EmulateArgs>();
  auto* cmd = app.add_subcommand("emulate", "Serve a drone (" + emulators::emulated_drone_list() +
                                                ") on loopback, backed by the simulator");
  cmd->add_option("drone", a->drone, emulators::emulated_drone_list())->required();
  cmd->add_option("--world", a->world, "Preset or world .yaml")->capture_default_str();
  cmd->add_option("--world-seed", a->world_seed, "World seed")->capture_default_str();
  cmd->add_option("--test-line", a->test_line,
                  "Start on the test line of evaluate --seeds N (its vehicle and expert seeds)")
      ->capture_default_str();
  cmd->add_option("--start", a->start, "Start at X,Y (m) instead")->delimiter(',');
  cmd->add_option("--host", a->host, "Address to bind")->capture_default_str();
  cmd->add_option("--port", a->port,
                  "Command port (0: the drone's; " + per_drone([](auto& k, auto&) {
                    return std::to_string(k.command_port);
                  }) + ")");
  cmd->add_option("--state-port", a->state_port,
                  "Telemetry port (0: the drone's; " +
                      per_drone([](auto&, auto& e) { return e.state_port_help; }) + ")");
  cmd->add_option("--video-port", a->video_port,
                  "Video port (0: the drone's; " +
                      per_drone([](auto&, auto& e) { return e.video_port_help; }) + ")");
  cmd->add_option("--truth-port", a->truth_port,
                  "The client's port for the ground truth and the expert (0: none)");
  cmd->add_flag("--serial", a->serial,
                "px4, ardupilot: speak MAVLink over a pseudo-terminal, as over the flight "
                "controller's USB port (the address printed names it: px4+serial:///dev/pts/N)");
  cmd->add_option("--fault", a->faults,
                  "KIND@START+DURATION or KIND@always; KIND: video, telemetry, replies, stall, "
                  "garbage (repeatable)");
  cmd->add_option("--battery", a->battery, "Battery at launch (%)")->capture_default_str();
  cmd->add_option("--battery-drain", a->battery_drain, "Battery drain while flying (%/s)")
      ->capture_default_str();
  cmd->add_option("--delay-ms", a->delay_ms, "Added delay of video and telemetry (ms)")
      ->capture_default_str();
  add_gain_options(*cmd, a->gains, true);
  cmd->add_option("--seconds", a->seconds, "Stop after this many seconds (0: at Ctrl-C)")
      ->capture_default_str();
  cmd->add_option("--log", a->log, "Write what happened (events, distance, collisions) as JSON");
  cmd->callback([a] { run_emulate(*a); });
}

}  // namespace forestpilot::app
