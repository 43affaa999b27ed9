#include "forestpilot/control/controller.hpp"

#include <algorithm>

#include "forestpilot/core/error.hpp"
#include "forestpilot/core/stopwatch.hpp"

namespace forestpilot {

Validity FlightOptions::is_valid() const {
  if (!(max_time_s > 0)) return Invalid{"max_time_s", "must be positive"};
  if (!(beta >= 0 && beta <= 1)) return Invalid{"beta", "must be in [0, 1]"};
  if (!(stall_timeout_s > 0)) return Invalid{"stall_timeout_s", "must be positive"};
  return {};
}

SpineFeatures::SpineFeatures(FeatureExtractor& extractor)
    : extractor_(extractor),
      flight_(extractor.layout()),
      memory_(extractor.layout()),
      features_(static_cast<std::size_t>(extractor.layout().dim()), 0.0f) {}

bool SpineFeatures::compute(const Observation& obs, double executed, bool visual) {
  const bool new_segment = !started_ || obs.segment != segment_;
  const double dt_s = new_segment ? 0.0 : std::max(0.0, obs.time_s - previous_time_s_);
  if (new_segment) {
    // a new segment (start, respawn): no flow across it, no command history, no memory
    started_ = true;
    segment_ = obs.segment;
    extractor_.reset();
    flight_.reset();
    memory_.reset();
  } else {
    // the last command held from the previous observation to this one (measured, not nominal)
    flight_.update(executed, dt_s);
  }
  previous_time_s_ = obs.time_s;
  if (visual) extractor_.compute(obs.frame, features_);
  flight_.observe_drift(obs.imu.lateral_velocity_mps, dt_s);
  flight_.write(obs, features_);
  if (visual) memory_.update(features_, dt_s);
  return new_segment;
}

namespace {

// The loop itself; fly() wraps it in the fail-safe.
FlightSummary run_loop(Vehicle& vehicle, FeatureExtractor& extractor, Pilot& pilot, Pilot* labeller,
                       SafetyMonitor* monitor, FlightObserver* observer,
                       const FlightOptions& options) {
  SpineFeatures spine(extractor);
  Rng mix_rng(options.mix_seed, "beta-mixing");
  const bool self_labelled = labeller == &pilot;
  // the paper's 6099 features only for whoever reads them
  const bool visual = pilot.uses_visual_features() ||
                      (labeller && labeller->uses_visual_features()) ||
                      (monitor && monitor->uses_visual_features()) ||
                      (observer && observer->uses_visual_features());

  FlightSummary summary;
  Observation obs;
  double executed = 0.0;
  Stopwatch watch;
  while (true) {
    // 1. the vehicle's observation
    watch.lap();
    const bool more = vehicle.next_observation(obs);
    summary.total.vehicle_s += watch.lap();
    if (!more) {
      summary.vehicle_ended = true;
      break;
    }
    if (obs.time_s > options.max_time_s) break;

    // 2. the feature vector; at a new segment (start, respawn) the pilots forget
    if (spine.compute(obs, executed, visual)) {
      if (summary.steps > 0) ++summary.segments;
      pilot.reset();
      if (labeller && !self_labelled) labeller->reset();
      executed = 0.0;
    }
    const std::span<const float> features = spine.features();
    summary.total.features_s += watch.lap();

    // 3-4. the pilot in control, the label, the safety monitor
    const PilotInput input{obs, features, executed};
    const double proposed = clamp_command(pilot.decide(input));
    std::optional<double> label;
    if (self_labelled)
      label = proposed;
    else if (labeller)
      label = clamp_command(labeller->decide(input));
    double command = proposed;
    bool mixed = false, intervention = false;
    if (label && !self_labelled && options.beta > 0.0 && mix_rng.bernoulli(options.beta)) {
      command = *label;
      mixed = true;
    }
    if (monitor && !mixed && monitor->should_take_over(input, command)) {
      command = clamp_command(monitor->takeover_command(input));
      intervention = true;
      ++summary.interventions;
      if (monitor->takeover_is_label()) label = command;
    }
    summary.total.pilot_s += watch.lap();

    // 5. the command (stale after a stall: hover instead)
    const bool stalled = vehicle.now_s() - obs.time_s > options.stall_timeout_s;
    if (stalled) {
      command = 0.0;
      ++summary.stalled_steps;
    }
    vehicle.send_command(command);
    executed = command;
    summary.total.vehicle_s += watch.lap();
    ++summary.steps;
    summary.flight_time_s = obs.time_s;

    // 6. the observer
    if (observer) {
      observer->on_step({summary.steps - 1, obs, features, command, proposed, label, self_labelled,
                         intervention, mixed, stalled, vehicle.ground_truth()});
      if (observer->done()) break;
    }
  }
  return summary;
}

}  // namespace

FlightSummary fly(Vehicle& vehicle, FeatureExtractor& extractor, Pilot& pilot, Pilot* labeller,
                  SafetyMonitor* monitor, FlightObserver* observer, const FlightOptions& options) {
  if (const Validity v = options.is_valid(); !v) throw Error("flight options: " + v.message());
  FlightSummary summary;
  try {
    summary = run_loop(vehicle, extractor, pilot, labeller, monitor, observer, options);
  } catch (...) {
    // whatever failed, the vehicle's last command is a hover; then the error goes on
    try {
      vehicle.send_command(0.0);
    } catch (...) {  // the vehicle itself failed: the original error says more
    }
    throw;
  }
  vehicle.send_command(0.0);
  return summary;
}

}  // namespace forestpilot
