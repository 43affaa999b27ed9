// Flights on a drone: the drivers (drivers/) under the same rollouts, recordings, DAgger and
// evaluation as the simulator. Any registered drone kind (drivers/drone_kind.hpp) flies here; this
// file knows none by name.
//
// fly_drone() is one flight: the link check, takeoff, the spine (control/controller.hpp) with the
// pilot in control, the person's keys as a SafetyMonitor (takeover, land, emergency), the
// recording (data/recording_observer.hpp, frames included), landing whatever happens. Through an
// emulator (a `truth` port in the address) the flight also has ground truth, so its distance and
// collisions are measured and the emulator's simulated expert labels the frames or flies; on a
// real drone the labels are the person's (taking over) and the distance is not known.
//
// drone_runner() turns this into a FlightRunner (dagger/rollout.hpp): DAgger's collect stage and
// evaluation fly their specs one after the other on the drone instead of in the simulator.
#pragma once

#include <atomic>
#include <string>

#include "forestpilot/core/progress.hpp"
#include "forestpilot/dagger/rollout.hpp"
#include "forestpilot/drivers/drone_kind.hpp"
#include "forestpilot/drivers/drone_vehicle.hpp"
#include "forestpilot/drivers/vehicle_url.hpp"

namespace forestpilot {

struct DroneFlightOptions {
  std::string url;  // --vehicle: SCHEME://HOST... of a registered drone kind
  // --camera: a camera apart from the drone (drivers/camera_source.hpp), for a kind that takes
  // one (the MAVLink autopilots); empty: the drone's own stream
  std::string camera;
  drivers::DroneOptions drone;  // control rate, frame size, failsafe, keys, stop flag
  // The links' gains by option name ("tello-lateral-percent"); unset: the kind's default.
  drivers::DroneGains gains;
  // A flight ends at the spec's distance when the drone has ground truth, and at max_time_s
  // (the spec's, or this when the spec has none) in any case.
  double max_time_s = 120.0;
};

// The drone's camera as the loop sees it, without connecting (for checking a policy first).
CameraSpec drone_camera(const DroneFlightOptions& options);

// Flies `spec` once on the drone. The pilot in control is the spec's factory, or the teacher's
// demonstrator (rollout.teacher, when it teaches on a drone: a person), or else the emulator's
// expert. The labeller is the teacher's, or (the simulated expert has no simulator here) the
// emulator's expert when options.label and the vehicle has one (source "expert"), else the
// person's takeovers (source "human"); the monitor is the teacher's, else the person's keys.
// Throws forestpilot::Error on a failed link check (nothing took off) or a policy for another
// camera; any other error lands the drone first, then propagates.
FlightResult fly_drone(const DroneFlightOptions& options, const RolloutSpec& spec,
                       const RolloutOptions& rollout, SharedRecorder recorder = {},
                       const ProgressFn& progress = {});

// Why the drone's failsafe ended a flight before its distance (`goal_m`; 0: unknown, a real
// drone), from the drone's counters at the end: its reason ("no video for 2.01 s (limit 2.00 s):
// landing", "the emergency key: motors cut"); empty when the flight flew its distance or landed
// as asked (the flight's end, Ctrl-C, SIGTERM). fly_drone() puts it in FlightResult::failsafe.
std::string failsafe_ending(const drivers::DroneStats& stats, double flown_m, double goal_m);

// A FlightRunner that flies every spec on the drone, one after the other. Between two flights of
// a real drone (no truth port) it waits for the person to press Enter; a stop request ends it.
FlightRunner drone_runner(DroneFlightOptions options);

}  // namespace forestpilot
