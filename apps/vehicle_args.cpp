#include "apps/vehicle_args.hpp"

#include <unistd.h>

#include <csignal>

#include "apps/option_error.hpp"
#include "forestpilot/core/error.hpp"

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

void VehicleArgs::add_to(CLI::App& cmd) {
  cmd.add_option("--vehicle", vehicle,
                 "sim (the embedded simulator), ardrone2://HOST or tello://HOST "
                 "(ports: HOST:CMD?state=P&video=P&truth=P)")
      ->capture_default_str();
  cmd.add_option("--connect-timeout", connect_timeout_s,
                 "Drone: link check limit (s); nothing takes off before it passes")
      ->capture_default_str();
  cmd.add_option("--battery-land", battery_land_percent,
                 "Drone: land below this battery level (%, 0 = off)")
      ->capture_default_str();
  cmd.add_option("--keys", keys,
                 "Drone: terminal keys (t takeover, arrows, l land, e emergency): auto, on, off")
      ->capture_default_str();
  cmd.add_option("--tello-lateral-percent", tello_lateral_percent,
                 "Tello: rc left-right input at a full lateral command (%)")
      ->capture_default_str();
  cmd.add_option("--ardrone2-lateral-tilt", ardrone2_lateral_tilt,
                 "AR.Drone 2.0: roll at a full lateral command (fraction of the maximum tilt)")
      ->capture_default_str();
  cmd.add_option("--max-time", max_time_s, "Drone: flight time limit (s)")->capture_default_str();
}

DroneFlightOptions VehicleArgs::options(int width, int height,
                                        drivers::PersonAtKeys* person) const {
  DroneFlightOptions o;
  o.url = vehicle;
  drivers::parse_vehicle_url(vehicle);  // the address's own error first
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
  o.tello.lateral_percent = tello_lateral_percent;
  o.ardrone2.lateral_tilt = ardrone2_lateral_tilt;
  if (!(max_time_s > 0)) throw Error("--max-time must be positive (s)");
  o.max_time_s = max_time_s;
  static constexpr OptionOfField kOptions[] = {
      {"link_timeout_s", "--connect-timeout"},
      {"failsafe.battery_land_percent", "--battery-land", "e.g. 20 (0: off)"}};
  if (const Validity v = o.drone.is_valid(); !v)
    throw option_error(v.invalid(), kOptions, "--vehicle " + vehicle);
  if (!(tello_lateral_percent > 0 && tello_lateral_percent <= 100))
    throw Error("--tello-lateral-percent must be in (0, 100]");
  if (!(ardrone2_lateral_tilt > 0 && ardrone2_lateral_tilt <= 1))
    throw Error("--ardrone2-lateral-tilt must be in (0, 1]");
  return o;
}

}  // namespace forestpilot::app
