// The spine, run once per control step:
//
//     vehicle --frame, imu--> feature extractor --feature vector--> pilot --lateral command-->
//     vehicle
//
// fly() is the one control loop of forestpilot: the same code flies the simulator, a real drone or
// a replayed recording (anything behind control/vehicle.hpp). Per step it
//   1. takes the vehicle's observation (frame and navdata),
//   2. computes the feature vector: the flight features (flight_features.hpp), and the visual
//      groups (vision/feature_extractor.hpp) when the pilots, the monitor or the observer use
//      them (a policy on the paper's features, a recording of them; not the expert on its own),
//   3. asks the pilot in control for its command, and a labelling pilot (the expert, in DAgger)
//      for what it would have done,
//   4. lets a safety monitor take over when it judges a collision imminent (an intervention),
//   5. sends the executed command (a hover instead when the step stalled),
//   6. reports the step to an observer (recording, metrics) and stops when it says so.
// The command history advances by the measured time between observations, not the nominal period
// (frames jitter on real links).
//
// Fail-safe: whatever ends the flight (the vehicle, the time limit, the observer, an exception of
// the extractor, a pilot or the observer), the last command the vehicle receives is a hover (0);
// an exception is rethrown after it. After the first step the loop allocates nothing of its own.
#pragma once

#include <cstdint>
#include <optional>
#include <span>
#include <vector>

#include "forestpilot/control/flight_features.hpp"
#include "forestpilot/control/pilot.hpp"
#include "forestpilot/control/vehicle.hpp"
#include "forestpilot/control/visual_memory.hpp"
#include "forestpilot/core/rng.hpp"
#include "forestpilot/core/validity.hpp"
#include "forestpilot/vision/feature_extractor.hpp"

namespace forestpilot {

// Decides whether a safer pilot should take over from the proposed command (DAgger's safety).
class SafetyMonitor {
 public:
  virtual ~SafetyMonitor() = default;
  // True when executing `proposed` now would lead to an imminent collision.
  virtual bool should_take_over(const PilotInput& input, double proposed) = 0;
  // The command to execute instead.
  virtual double takeover_command(const PilotInput& input) = 0;
  // True when the takeover command is also the frame's label: a person who takes over says what
  // should be done (the paper's safety pilot). False for the simulated expert, whose label comes
  // from the labelling pilot anyway.
  virtual bool takeover_is_label() const { return false; }
  // True when should_take_over() or takeover_command() read the visual features (see
  // Pilot::uses_visual_features).
  virtual bool uses_visual_features() const { return true; }
};

// One control step, as the observer sees it.
struct FlightStep {
  std::int64_t step = 0;
  const Observation& observation;
  std::span<const float> features;     // the full vector of this frame (see PilotInput)
  double command = 0.0;                // executed lateral command
  double pilot_command = 0.0;          // what the pilot in control proposed
  std::optional<double> label;         // the labelling pilot's command, if there is one
  bool self_labelled = false;          // the labeller is the pilot in control (a demonstration)
  bool intervention = false;           // the safety monitor executed its own command
  bool mixed = false;                  // the label was executed by the beta mixing rule
  bool stalled = false;                // the step took longer than the stall timeout: hovered
  const GroundTruth* truth = nullptr;  // the vehicle's ground truth after the step (or null)
};

class FlightObserver {
 public:
  virtual ~FlightObserver() = default;
  virtual void on_step(const FlightStep& step) = 0;
  // Asked after every step: true ends the flight.
  virtual bool done() { return false; }
  // True when on_step() reads the visual features (a recording that stores them; see
  // Pilot::uses_visual_features). Asked once, before the first step.
  virtual bool uses_visual_features() const { return true; }
};

struct FlightOptions {
  double max_time_s = 60.0;  // flight time limit (s)
  // Probability that the labelling pilot's command is executed instead of the controlling pilot's
  // (DAgger's beta_n; 0 = the pilot in control always flies). Drawn from Rng(mix_seed).
  double beta = 0.0;
  std::uint64_t mix_seed = 0;
  // A command ready later than this after its observation (on the vehicle's clock) is stale: the
  // vehicle hovers instead. Never happens in the simulator, whose clock waits for the loop.
  double stall_timeout_s = 0.25;
  Validity is_valid() const;
};

struct StageTimes {
  double features_s = 0.0;  // feature extraction (visual and flight)
  double pilot_s = 0.0;     // pilot, labeller and safety monitor
  double vehicle_s = 0.0;   // next_observation and send_command (for the simulator: physics and
                            // rendering; for a drone: waiting for the next frame)
};

struct FlightSummary {
  std::int64_t steps = 0;
  double flight_time_s = 0.0;
  std::int64_t interventions = 0;
  std::int64_t stalled_steps = 0;  // steps that hovered because they were late
  std::int64_t segments = 1;       // 1 + the vehicle's segment changes (respawns)
  StageTimes total;                // summed over the steps
  bool vehicle_ended = false;      // the vehicle reported the end (goal reached, recording over)
};

// Steps 1-2 of the spine for one observation: the feature vector of its frame (visual groups), of
// the commands executed so far (flight groups) and, when the layout holds them, the memory of
// recent frames and the latency compensation (beyond the paper). A new segment (the first
// observation, a respawn) forgets flow, command history and memory. fly() runs it every step; so
// does a loop driven from outside, one step per call (the Python module's simulator environment).
class SpineFeatures {
 public:
  explicit SpineFeatures(FeatureExtractor& extractor);
  // Computes the features of `obs`; `executed` is the command the vehicle held since the previous
  // observation (ignored at a new segment). `visual` false computes the flight groups only (the
  // visual groups and the memory stay zero). Returns true when `obs` begins a new segment: pilots
  // forget their per-flight memory then. Throws what the extractor throws (a NaN or wrong frame).
  bool compute(const Observation& obs, double executed, bool visual = true);
  // The full vector of the last observation (layout().dim() values).
  std::span<const float> features() const { return features_; }
  const FeatureLayout& layout() const { return extractor_.layout(); }

 private:
  FeatureExtractor& extractor_;
  FlightFeatures flight_;
  VisualMemory memory_;
  std::vector<float> features_;
  std::int64_t segment_ = -1;
  bool started_ = false;
  double previous_time_s_ = 0.0;
};

// Runs the spine until the vehicle ends, the time limit, or the observer says done. `labeller`,
// `monitor` and `observer` may be null; `labeller` may be `&pilot` (the pilot labels its own
// flight: a demonstration, asked once per step). The extractor's layout fixes the vector (its
// flight groups are written by this loop). Throws forestpilot::Error on invalid options, or
// rethrows, after the hover, what the vehicle, extractor, pilots or observer throw (a NaN frame,
// an unreachable drone, a full disk).
FlightSummary fly(Vehicle& vehicle, FeatureExtractor& extractor, Pilot& pilot, Pilot* labeller,
                  SafetyMonitor* monitor, FlightObserver* observer, const FlightOptions& options);

}  // namespace forestpilot
