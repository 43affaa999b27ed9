#include "forestpilot/dagger/rollout.hpp"

#include <atomic>
#include <cmath>
#include <exception>
#include <thread>

#include "forestpilot/control/paced_vehicle.hpp"
#include "forestpilot/core/error.hpp"

namespace forestpilot {

bool RolloutOptions::is_valid(std::string* error) const {
  auto fail = [&](const std::string& m) {
    if (error) *error = m;
    return false;
  };
  std::string why;
  if (!features.is_valid(&why)) return fail("features: " + why);
  if (!expert.is_valid(&why)) return fail("expert: " + why);
  if (!(beta >= 0 && beta <= 1)) return fail("beta must be in [0, 1]");
  if (safety_takeover && !label) return fail("safety_takeover needs label (the expert's command)");
  if (label_source.empty()) return fail("label_source must not be empty");
  if (!(pace >= 0 && std::isfinite(pace))) return fail("pace must be >= 0 (1 = real time)");
  if (person && safety_takeover)
    return fail("a person watching is the safety monitor; turn safety_takeover off");
  return true;
}

double FlightResult::imitation_mse() const {
  return labelled > 0 ? imitation_sse / static_cast<double>(labelled) : std::nan("");
}

namespace {

// The expert as labeller and safety monitor at once: its label of the step is what it executes
// when it takes over.
class ExpertSupervisor : public Pilot, public SafetyMonitor {
 public:
  explicit ExpertSupervisor(ExpertPilot& expert) : expert_(expert) {}
  double decide(const PilotInput& input) override {
    last_ = expert_.decide(input);
    return last_;
  }
  void reset() override { expert_.reset(); }
  std::string name() const override { return expert_.name(); }
  bool should_take_over(const PilotInput&, double proposed) override {
    return expert_.imminent_collision(proposed);
  }
  double takeover_command(const PilotInput&) override { return last_; }

 private:
  ExpertPilot& expert_;
  double last_ = 0.0;
};

// What the simulator tells about a rollout: distance, collisions, imitation, the trajectory; ends
// the flight at the requested distance. The recording is RecordingObserver's.
class RolloutObserver : public FlightObserver {
 public:
  RolloutObserver(const sim::SimVehicle& vehicle, const RolloutSpec& spec, FlightResult& result,
                  RecordingObserver& recording, FlightObserver* extra)
      : vehicle_(vehicle), spec_(spec), result_(result), recording_(recording), extra_(extra) {}

  void on_step(const FlightStep& step) override {
    for (const auto& c : vehicle_.collisions_last_step()) result_.collisions.push_back(c);
    if (step.label && !step.self_labelled) {
      const double e = step.pilot_command - *step.label;
      result_.imitation_sse += e * e;
      ++result_.labelled;
    }
    const auto& state = vehicle_.state();
    result_.trajectory.push_back(
        {step.observation.time_s, state.x_m, state.y_m, step.command, step.intervention});
    recording_.on_step(step);
    if (extra_) extra_->on_step(step);
  }

  bool done() override {
    if (extra_ && extra_->done()) return true;
    return rollout_done(spec_, vehicle_);
  }

 private:
  const sim::SimVehicle& vehicle_;
  const RolloutSpec& spec_;
  FlightResult& result_;
  RecordingObserver& recording_;
  FlightObserver* extra_;
};

}  // namespace

sim::SimOptions rollout_vehicle_options(const RolloutSpec& spec, const RolloutOptions& options) {
  sim::SimOptions o;
  o.seed = derive_seed(spec.seed, "vehicle");
  o.scenario = spec.scenario;
  o.start_x_m = spec.start_x_m;
  o.start_y_m = spec.start_y_m;
  o.free_start = true;  // a test or training line never starts inside a tree
  o.render_ids = options.render_ids || options.expert.knowledge == ExpertKnowledge::visible;
  return o;
}

ExpertOptions rollout_expert_options(const RolloutSpec& spec, const RolloutOptions& options) {
  ExpertOptions o = options.expert;
  o.seed = derive_seed(spec.seed, "expert");
  return o;
}

double rollout_time_limit_s(const sim::World& world, const RolloutSpec& spec) {
  const double speed = world.params().vehicle.forward_speed_mps;
  return spec.max_time_s > 0 ? spec.max_time_s : 3.0 * spec.distance_m / speed + 10.0;
}

bool rollout_done(const RolloutSpec& spec, const sim::SimVehicle& vehicle) {
  return spec.scenario < 0 && vehicle.distance_flown_m() >= spec.distance_m;
}

FlightResult run_rollout(const sim::World& world, std::shared_ptr<const sim::Renderer> renderer,
                         const RolloutSpec& spec, const RolloutOptions& options,
                         SharedRecorder recorder, FlightObserver* extra,
                         const ObserverFactory& make_extra, std::size_t index) {
  std::string error;
  if (!options.is_valid(&error)) throw Error("rollout options: " + error);

  // the vehicle, the features, the pilots
  sim::SimVehicle vehicle(world, rollout_vehicle_options(spec, options), std::move(renderer));
  FeatureExtractor extractor(options.features);
  ExpertPilot expert(vehicle, rollout_expert_options(spec, options));
  ExpertSupervisor supervisor(expert);
  const CameraSpec camera = vehicle.camera();
  std::unique_ptr<Pilot> flier;
  if (spec.pilot) flier = spec.pilot(PilotContext{extractor.layout(), camera});
  Pilot& pilot = flier ? *flier : static_cast<Pilot&>(expert);
  // the expert labels the frames; flying itself, its commands are its labels (a person's too)
  Pilot* labeller = options.label ? (flier ? static_cast<Pilot*>(&supervisor) : &pilot) : nullptr;
  if (options.pilot_labels) labeller = &pilot;
  SafetyMonitor* monitor = flier && options.safety_takeover ? &supervisor : nullptr;
  if (options.person) monitor = options.person;
  PacedVehicle paced(vehicle, options.pace);

  FlightOptions flight;
  flight.max_time_s = rollout_time_limit_s(world, spec);
  flight.beta = flier ? options.beta : 0.0;
  flight.mix_seed = derive_seed(spec.seed, "beta");

  FlightResult result;
  result.spec = spec;
  if (make_extra) extra = make_extra(index, vehicle);
  if (!extra) extra = options.watcher;
  RecordingObserver recording(recorder,
                              {spec.flight_id, spec.iteration, spec.pilot_name, world.params().name,
                               spec.seed, options.label_source, options.labeller},
                              extractor.layout());
  RolloutObserver observer(vehicle, spec, result, recording, extra);
  Vehicle& flown = options.pace > 0 ? static_cast<Vehicle&>(paced) : vehicle;
  const FlightSummary summary = fly(flown, extractor, pilot, labeller, monitor, &observer, flight);
  recording.flush();

  result.distance_m = vehicle.distance_flown_m();
  result.flight_time_s = summary.flight_time_s;
  result.steps = summary.steps;
  result.interventions = summary.interventions;
  result.segments = summary.segments;
  result.goal_reached = vehicle.goal_reached();
  result.times = summary.total;
  return result;
}

std::vector<FlightResult> run_rollouts(const sim::World& world,
                                       const std::vector<RolloutSpec>& specs,
                                       const RolloutOptions& options, int threads,
                                       SharedRecorder recorder, const ObserverFactory& make_extra,
                                       const std::function<void(const FlightResult&)>& on_done) {
  auto renderer = std::make_shared<const sim::Renderer>(world);
  std::vector<FlightResult> results(specs.size());
  std::vector<std::exception_ptr> errors(specs.size());
  std::atomic<std::size_t> next{0};
  std::mutex done_mutex;
  auto work = [&] {
    for (std::size_t i = next++; i < specs.size(); i = next++) {
      try {
        results[i] =
            run_rollout(world, renderer, specs[i], options, recorder, nullptr, make_extra, i);
        if (on_done) {
          std::lock_guard<std::mutex> lock(done_mutex);
          on_done(results[i]);
        }
      } catch (...) {
        errors[i] = std::current_exception();
      }
    }
  };
  const int n = std::max(1, std::min<int>(threads, static_cast<int>(specs.size())));
  std::vector<std::thread> pool;
  for (int t = 1; t < n; ++t) pool.emplace_back(work);
  work();
  for (auto& t : pool) t.join();
  for (auto& e : errors)
    if (e) std::rethrow_exception(e);
  return results;
}

}  // namespace forestpilot
