// The drone's failsafe: a pure decision on what the link and the person report, by time.
//
// DroneVehicle's command thread calls update() at the command rate with the clock as an argument
// (tests step a fake clock). The actions are ranked: emergency > land > hover > fly; the highest
// triggered one wins. Land and emergency latch: once chosen, the flight is over whatever clears.
// Hover clears by itself when its cause does (the link comes back, the loop sends again).
//
//   trigger                               action      clears
//   control loop silent for 0.25 s        hover       when a command arrives again
//   control loop silent for 2 s           land        never (latched)
//   no video or no telemetry for 0.5 s    hover       when both arrive again
//   no video or no telemetry for 2 s      land        never (latched)
//   battery below the threshold           land        never
//   stop requested (Ctrl-C, SIGTERM,      land        never
//     an exception, the flight's end)
//   the emergency key                     emergency   never (motors cut)
//
// The person's takeover is not a failsafe: it is a SafetyMonitor (person_keys.hpp) and flies
// through the same loop; the failsafe still watches the link while the person flies.
#pragma once

#include <optional>
#include <string>

#include "forestpilot/core/validity.hpp"

namespace forestpilot::drivers {

enum class FailsafeAction { fly, hover, land, emergency };
const char* to_string(FailsafeAction a);

struct FailsafeOptions {
  double command_stall_s = 0.25;      // control loop silent this long: hover (s)
  double command_land_s = 2.0;        // control loop silent this long: land (s)
  double link_hover_s = 0.5;          // no video or telemetry this long: hover (s)
  double link_land_s = 2.0;           // no video or telemetry this long: land (s)
  double battery_land_percent = 0.0;  // land below this battery level (%); 0 = off
  Validity is_valid() const;
};

// What the failsafe is told at each update (times on the same clock as `now`; negative = never).
struct FailsafeInputs {
  double last_command_s = -1.0;    // the control loop's last send_command
  double last_video_s = -1.0;      // the last decoded frame
  double last_telemetry_s = -1.0;  // the last navdata / state packet
  std::optional<double> battery_percent;
  bool stop_requested = false;  // Ctrl-C, SIGTERM, an exception, the end of the flight
  bool emergency = false;       // the emergency key
};

class Failsafe {
 public:
  // Throws forestpilot::Error naming the option when options are invalid.
  explicit Failsafe(const FailsafeOptions& options = {});

  // Starts watching at `now` (takeoff): silence is counted from here, not from the last packet
  // before takeoff.
  void arm(double now);

  // The action for this instant; reason() says why (for the log and the error message).
  FailsafeAction update(double now, const FailsafeInputs& in);
  const std::string& reason() const { return reason_; }
  FailsafeAction current() const { return state_; }
  const FailsafeOptions& options() const { return options_; }

 private:
  FailsafeOptions options_;
  double armed_s_ = 0.0;
  FailsafeAction state_ = FailsafeAction::fly;
  std::string reason_;
};

}  // namespace forestpilot::drivers
