#include "apps/vehicle_args.hpp"

#include <unistd.h>

#include <csignal>
#include <cstdio>

#include "apps/commands.hpp"
#include "apps/option_error.hpp"
#include "forestpilot/core/error.hpp"
#include "forestpilot/dagger/rollout.hpp"

namespace forestpilot::app {

namespace {
std::atomic<bool> g_stop{false};
struct sigaction g_old_int, g_old_term;

void on_signal(int sig) {
  g_stop.store(true);
  // the next one ends the process as usual
  sigaction(sig, sig == SIGINT ? &g_old_int : &g_old_term, nullptr);
}
}  // namespace

StopSignals::StopSignals() {
  g_stop = false;
  struct sigaction sa {};
  sa.sa_handler = on_signal;
  sigemptyset(&sa.sa_mask);
  sigaction(SIGINT, &sa, &g_old_int);
  sigaction(SIGTERM, &sa, &g_old_term);
}

StopSignals::~StopSignals() {
  sigaction(SIGINT, &g_old_int, nullptr);
  sigaction(SIGTERM, &g_old_term, nullptr);
}

const std::atomic<bool>* StopSignals::flag() {
  return &g_stop;
}

void exit_if_failsafe_ended(const FlightResult& result) {
  if (result.failsafe.empty()) return;
  std::fflush(stdout);
  if (result.spec.distance_m > 0 && result.distance_m > 0)
    std::fprintf(stderr, "error: the failsafe ended the flight at %.1f of %.1f m: %s\n",
                 result.distance_m, result.spec.distance_m, result.failsafe.c_str());
  else
    std::fprintf(stderr, "error: the failsafe ended the flight after %.1f s: %s\n",
                 result.flight_time_s, result.failsafe.c_str());
  throw CommandExit{kExitFailsafe};
}

void add_gain_options(CLI::App& cmd, drivers::DroneGains& gains, bool emulator) {
  // one option per gain of every registered kind: --tello-lateral-percent, --ardrone2-lateral-tilt
  for (const drivers::DroneKind* kind : drivers::drone_kinds())
    for (const auto& g : kind->gains) {
      double& value = gains[kind->gain_key(g)];  // a std::map's elements stay where they are
      value = g.default_value;
      cmd.add_option("--" + kind->gain_key(g), value,
                     emulator ? "The driver's " + kind->title + " gain (as fly's option)"
                              : kind->title + ": " + g.help)
          ->capture_default_str();
    }
}

void VehicleArgs::add_to(CLI::App& cmd) {
  cmd.add_option("--vehicle", vehicle, drivers::vehicle_option_help())->capture_default_str();
  cmd.add_option("--camera", camera,
                 "Drone with a companion computer (mavlink://, px4://, ardupilot://): its camera, "
                 "apart from the autopilot: udp://:5600 (H.264 over RTP, the default), "
                 "v4l2:///dev/video0, rtsp://HOST:PORT/PATH or a video file; "
                 "?hfov=DEG&rate=HZ state it");
  cmd.add_option("--connect-timeout", connect_timeout_s,
                 "Drone: link check limit (s); nothing takes off before it passes")
      ->capture_default_str();
  cmd.add_option("--battery-land", battery_land_percent,
                 "Drone: land below this battery level (%, 0 = off)")
      ->capture_default_str();
  cmd.add_option("--keys", keys,
                 "Drone: terminal keys (t takeover, arrows, l land, e emergency): auto, on, off")
      ->capture_default_str();
  add_gain_options(cmd, gains, false);
  cmd.add_option("--max-time", max_time_s, "Drone: flight time limit (s)")->capture_default_str();
}

DroneFlightOptions VehicleArgs::options(int width, int height,
                                        drivers::PersonAtKeys* person) const {
  DroneFlightOptions o;
  o.url = vehicle;
  drivers::parse_vehicle_url(vehicle);  // the address's own error first
  o.camera = camera;
  o.drone.width = width;
  o.drone.height = height;
  o.drone.link_timeout_s = connect_timeout_s;
  o.drone.failsafe.battery_land_percent = battery_land_percent;
  o.drone.stop = StopSignals::flag();
  if (keys != "auto" && keys != "on" && keys != "off")
    throw Error("--keys '" + keys + "': use auto, on or off");
  const bool use_keys = keys == "on" || (keys == "auto" && ::isatty(STDIN_FILENO));
  if (use_keys) {
    o.drone.key_fd = STDIN_FILENO;
    o.drone.person = person;
  } else {
    o.drone.person = nullptr;
  }
  o.gains = gains;
  if (!(max_time_s > 0)) throw Error("--max-time must be positive (s)");
  o.max_time_s = max_time_s;
  static constexpr OptionOfField kOptions[] = {
      {"link_timeout_s", "--connect-timeout"},
      {"failsafe.battery_land_percent", "--battery-land", "e.g. 20 (0: off)"}};
  if (const Validity v = o.drone.is_valid(); !v)
    throw option_error(v.invalid(), kOptions, "--vehicle " + vehicle);
  // every kind's gain options are the user's (--<scheme>-<gain>): each is checked where it is given
  for (const drivers::DroneKind* kind : drivers::drone_kinds())
    if (const Validity v = kind->gains_valid(gains); !v) throw Error(v.message());
  return o;
}

}  // namespace forestpilot::app
