// --vehicle and the drone options of fly, dagger and evaluate (field/drone_flight.hpp): sim (the
// default) or a drone address (drivers/vehicle_url.hpp), the failsafe's battery threshold, the
// terminal keys, the drivers' gains, and Ctrl-C / SIGTERM landing the drone.
#pragma once

#include <CLI/CLI.hpp>
#include <atomic>
#include <string>

#include "forestpilot/drivers/person_keys.hpp"
#include "forestpilot/field/drone_flight.hpp"

namespace forestpilot::app {

struct VehicleArgs {
  std::string vehicle = "sim";
  std::string camera;  // --camera (drivers/camera_source.hpp); empty: the drone's own stream
  double connect_timeout_s = 5.0;
  double battery_land_percent = 15.0;
  std::string keys = "auto";  // auto (the terminal, when stdin is one), on, off
  // --<scheme>-<gain> of every registered drone kind (drivers/drone_kind.hpp), by option name;
  // the defaults are filled in by add_to()
  drivers::DroneGains gains;
  double max_time_s = 120.0;
  // Adds the options to `cmd`; they write into this object, which must outlive the parse.
  void add_to(CLI::App& cmd);
  bool is_drone() const { return vehicle != "sim"; }
  // The drone's options for a policy of `width` x `height` frames. Keys go to `person`; the
  // stop flag is the one StopSignals sets. Throws Error naming the option.
  DroneFlightOptions options(int width, int height, drivers::PersonAtKeys* person) const;
};

// Adds --<scheme>-<gain> for every gain of every registered drone kind, writing into `gains`
// (which must outlive the parse) with the defaults filled in; `emulator`: the help of emulate's.
void add_gain_options(CLI::App& cmd, drivers::DroneGains& gains, bool emulator);

// While alive, SIGINT and SIGTERM set flag() instead of ending the process, so a drone in the air
// lands and the recording is written; a second signal gets the handling the process had before
// (the default ends it at once).
class StopSignals {
 public:
  StopSignals();
  ~StopSignals();
  StopSignals(const StopSignals&) = delete;
  StopSignals& operator=(const StopSignals&) = delete;
  static const std::atomic<bool>* flag();
};

}  // namespace forestpilot::app
