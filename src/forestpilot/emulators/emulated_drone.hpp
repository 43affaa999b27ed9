// The emulator registry: how `forestpilot emulate SCHEME` serves each drone kind on loopback.
//
// The drone kinds are the drivers' (drivers/drone_kind.hpp); an emulator is registered under the
// same scheme, for a kind that is registered already. It gives the server side of the kind's
// protocol (protocol_server.hpp) and the drone's own watchdogs; Emulator (emulator.hpp) runs the
// simulated drone, the faults and the truth channel the same way for every kind, and the command
// line lists the registered emulators in its help and errors.
//
// Adding an emulator: a server file that defines its EmulatedDrone, and one line in
// register_builtin_emulated_drones() (emulated_drone.cpp). A test registers its own with
// register_emulated_drone().
#pragma once

#include <functional>
#include <limits>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "forestpilot/emulators/protocol_server.hpp"

namespace forestpilot::emulators {

struct EmulatedDrone {
  std::string scheme;  // a registered drone kind's (drivers/drone_kind.hpp)
  // The drone's own watchdogs, on the emulator's wall clock: without a motion command for
  // hover_after_s a flying drone hovers; for land_after_s it lands (infinity: never).
  double hover_after_s = 2.0;
  double land_after_s = std::numeric_limits<double>::infinity();
  // For the help of emulate's --state-port and --video-port: what each port is and whose
  // ("navdata, ours, 5554"; "the client's UDP, 11111").
  std::string state_port_help;
  std::string video_port_help;
  // The server side of the protocol, bound to the options' host and ports (0: the kind's
  // documented port). Throws forestpilot::Error naming a port that is taken.
  std::function<std::unique_ptr<ProtocolServer>(const EmulatorOptions& options)> make_server;
};

// Adds an emulator. Throws forestpilot::Error when its scheme is no registered drone kind, it is
// taken, or a field is missing. Thread-safe.
void register_emulated_drone(EmulatedDrone drone);
// The emulator of `scheme`, or null. Thread-safe; it lives as long as the process.
const EmulatedDrone* find_emulated_drone(std::string_view scheme);
// Every registered emulator, sorted by scheme.
std::vector<const EmulatedDrone*> emulated_drones();
// "ardrone2 or tello": the emulated schemes, for messages.
std::string emulated_drone_list();

}  // namespace forestpilot::emulators
