// The drone registry: every kind of drone forestpilot flies, described once and found by its
// `--vehicle` URL scheme.
//
// A DroneKind says everything the layers above the drivers need to know about one drone: its
// scheme (`tello` in tello://HOST, also the name of `forestpilot emulate tello`), its documented
// address and ports, its stream camera, the gains a user may set on the command line, a line of
// documentation for --help, and how to make its link (drone_link.hpp). Nothing above `drivers`
// branches on the kind: the address is parsed through the registry (vehicle_url.hpp), the link is
// made by make_drone_link(), the command line adds one option per gain of every kind, and the
// emulators (emulators/emulated_drone.hpp) keep a registry of their own keyed by the same scheme.
//
// Adding a drone (as mavlink_link.cpp added PX4 and ArduPilot): a new link file that defines its
// DroneKind, and one line in register_builtin_drone_kinds() (drone_kind.cpp). A test, or a program
// built on the installed library, registers its own kinds with register_drone_kind().
//
//     drivers::DroneKind k;
//     k.scheme = "bebop";  k.title = "Parrot Bebop";  k.summary = "...";
//     k.default_host = "192.168.42.1";  k.command_port = 44444;  ...
//     k.camera = {640, 368, 30.0, 80.0};
//     k.gains = {{"lateral-speed", "m/s at a full lateral command", 1.0, 0.0, 5.0}};
//     k.make_link = [](const VehicleUrl& url, const DroneGains& g) { ... };
//     drivers::register_drone_kind(std::move(k));
#pragma once

#include <functional>
#include <map>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "forestpilot/core/camera.hpp"
#include "forestpilot/core/validity.hpp"
#include "forestpilot/drivers/drone_link.hpp"
#include "forestpilot/drivers/vehicle_url.hpp"

namespace forestpilot::drivers {

// A number of a kind's link a user may set: `--<scheme>-<name>` on fly, dagger, evaluate and
// emulate (an emulator turns the drone's inputs back into commands with the driver's gain).
struct DroneGain {
  std::string name;  // "lateral-percent": the option --tello-lateral-percent
  std::string help;  // "rc left-right input at a full lateral command (%)"
  double default_value = 0.0;
  double min_exclusive = 0.0;  // valid values are in (min_exclusive, max_inclusive]
  double max_inclusive = 0.0;
};

// Gains set by the user, keyed by option name without the dashes ("tello-lateral-percent"); one
// map for every kind, since options are parsed before the address says which kind flies. A gain
// not in the map has its default.
using DroneGains = std::map<std::string, double, std::less<>>;

struct DroneKind {
  std::string scheme;        // "tello": the URL scheme and the emulator's name; [a-z0-9]+
  std::string title;         // "Tello": for messages and --help
  std::string summary;       // one line for --help: the drone and its ports
  std::string default_host;  // the drone's address on its own network
  // The documented ports: the command port, and the telemetry and video ports (on the drone or
  // on this computer, as the protocol has it; the address's `state` and `video` keys).
  int command_port = 0;
  int state_port = 0;
  int video_port = 0;
  CameraSpec camera;  // the documented stream camera (the address's hfov and rate override it)
  // The link takes its frames from a camera apart from the drone (--camera, VehicleUrl::camera,
  // camera_source.hpp) when one is given: a companion computer's.
  bool separate_camera = false;
  // The link also runs over a serial line: SCHEME+serial:///dev/ttyACM0?baud=921600
  // (VehicleUrl::serial_device).
  bool serial_line = false;
  std::vector<DroneGain> gains;
  // Makes the link to the drone at `url` (every port resolved) with the user's gains (read them
  // with gain()). Must not open sockets: DroneLink::connect() does.
  std::function<std::unique_ptr<DroneLink>(const VehicleUrl& url, const DroneGains& gains)>
      make_link;

  // "tello-lateral-percent": the option's name and the key in DroneGains.
  std::string gain_key(const DroneGain& gain) const { return scheme + "-" + gain.name; }
  // The value of the gain `name` in `values`, or its default. Throws forestpilot::Error when the
  // kind has no such gain (a mistake of the kind's own code).
  double gain(const DroneGains& values, std::string_view name) const;
  // Every gain of this kind in `values` within its range; else the gain's option is the field
  // ("--tello-lateral-percent must be in (0, 100]").
  Validity gains_valid(const DroneGains& values) const;
  // A complete description: scheme, title, ports in 1-65535, a valid camera, gains with a name,
  // a default in range, and a link factory; names the first field that is not.
  Validity is_valid() const;
};

// Adds a kind. Throws forestpilot::Error when it is not valid or its scheme is taken. Thread-safe;
// a kind stays registered for the life of the process.
void register_drone_kind(DroneKind kind);

// The kind of `scheme`, or null when none is registered. Thread-safe; the kind lives as long as
// the process.
const DroneKind* find_drone_kind(std::string_view scheme);
// The kind of `scheme`; throws forestpilot::Error naming it and the registered schemes.
const DroneKind& drone_kind(std::string_view scheme);

// Every registered kind, sorted by scheme.
std::vector<const DroneKind*> drone_kinds();
// "ardrone2 or tello": the registered schemes, sorted, for messages.
std::string drone_scheme_list();

// The link of the drone at `url`, made by its kind with `gains`. Throws forestpilot::Error for a
// scheme no kind has registered.
std::unique_ptr<DroneLink> make_drone_link(const VehicleUrl& url, const DroneGains& gains = {});

// The help of --vehicle: "sim (the embedded simulator), ardrone2://HOST (Parrot AR.Drone 2.0:
// ...) or tello://HOST (...); ports: HOST:CMD?state=P&video=P&truth=P".
std::string vehicle_option_help();

}  // namespace forestpilot::drivers
