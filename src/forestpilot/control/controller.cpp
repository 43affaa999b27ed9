#include "forestpilot/control/controller.hpp"

#include "forestpilot/core/error.hpp"
#include "forestpilot/core/stopwatch.hpp"

namespace forestpilot {

bool FlightOptions::is_valid(std::string* error) const {
  auto fail = [&](const std::string& m) {
    if (error) *error = m;
    return false;
  };
  if (!(max_time_s > 0)) return fail("max_time_s must be positive");
  if (!(beta >= 0 && beta <= 1)) return fail("beta must be in [0, 1]");
  return true;
}

FlightSummary fly(Vehicle& vehicle, FeatureExtractor& extractor, Pilot& pilot, Pilot* labeller,
                  SafetyMonitor* monitor, FlightObserver* observer, const FlightOptions& options) {
  std::string error;
  if (!options.is_valid(&error)) throw Error("flight options: " + error);
  const FeatureLayout& layout = extractor.layout();
  FlightFeatures flight(layout);
  std::vector<float> features(layout.dim(), 0.0f);
  Rng mix_rng(options.mix_seed, "beta-mixing");
  const double dt = vehicle.control_period_s();

  FlightSummary summary;
  Observation obs;
  double executed = 0.0;
  std::int64_t segment = -1;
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
    if (obs.segment != segment) {
      // a new segment (start, respawn): no flow across it, no command history, pilots forget
      if (segment >= 0) ++summary.segments;
      segment = obs.segment;
      extractor.reset();
      flight.reset();
      pilot.reset();
      if (labeller) labeller->reset();
      executed = 0.0;
    }

    // 2. the feature vector
    extractor.compute(obs.frame, features);
    flight.write(obs, features);
    summary.total.features_s += watch.lap();

    // 3-4. the pilot in control, the label, the safety monitor
    const PilotInput input{obs, features, executed};
    const double proposed = clamp_command(pilot.decide(input));
    std::optional<double> label;
    if (labeller) label = clamp_command(labeller->decide(input));
    double command = proposed;
    bool mixed = false, intervention = false;
    if (label && options.beta > 0.0 && mix_rng.bernoulli(options.beta)) {
      command = *label;
      mixed = true;
    }
    if (monitor && !mixed && monitor->should_take_over(input, command)) {
      command = clamp_command(monitor->takeover_command(input));
      intervention = true;
      ++summary.interventions;
    }
    summary.total.pilot_s += watch.lap();

    // 5. the command, and its place in the history
    vehicle.send_command(command);
    flight.update(command, dt);
    executed = command;
    summary.total.vehicle_s += watch.lap();
    ++summary.steps;
    summary.flight_time_s = obs.time_s;

    // 6. the observer
    if (observer) {
      observer->on_step(
          {summary.steps - 1, obs, features, command, proposed, label, intervention, mixed});
      if (observer->done()) break;
    }
  }
  return summary;
}

}  // namespace forestpilot
