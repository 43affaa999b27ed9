#include "forestpilot/dagger/rollout.hpp"

#include <atomic>
#include <cmath>
#include <exception>
#include <thread>

#include "forestpilot/control/pilots.hpp"
#include "forestpilot/core/error.hpp"

namespace forestpilot {

std::string to_string(Controller c) {
  switch (c) {
    case Controller::expert:
      return "expert";
    case Controller::policy:
      return "policy";
    case Controller::straight:
      return "straight";
    case Controller::flow_balance:
      return "flow-balance";
  }
  return "?";
}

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

// Records the flight segment by segment, tracks distance, collisions and imitation, and ends the
// flight at the requested distance.
class RolloutObserver : public FlightObserver {
 public:
  RolloutObserver(const sim::SimVehicle& vehicle, const RolloutSpec& spec, FlightResult& result,
                  SharedRecorder recorder, const FeatureLayout& layout, bool store_frames,
                  FlightObserver* extra)
      : vehicle_(vehicle),
        spec_(spec),
        result_(result),
        recorder_(recorder),
        dim_(layout.dim()),
        store_frames_(store_frames),
        extra_(extra) {}

  void on_step(const FlightStep& step) override {
    const auto& state = vehicle_.state();
    const bool expert_flies = spec_.controller == Controller::expert;
    const std::optional<double> label =
        expert_flies ? std::optional(step.pilot_command) : step.label;
    for (const auto& c : vehicle_.collisions_last_step()) result_.collisions.push_back(c);
    if (label && !expert_flies) {
      const double e = step.pilot_command - *label;
      result_.imitation_sse += e * e;
      ++result_.labelled;
    }
    result_.trajectory.push_back(
        {step.observation.time_s, state.x_m, state.y_m, step.command, step.intervention});

    if (recorder_.recorder) {
      if (step.observation.segment != segment_) {
        flush();
        segment_ = step.observation.segment;
        segment_start_s_ = step.observation.time_s;
      }
      FrameRecord b;  // features are placed at flush, once the buffer no longer moves
      b.frame_index = step.observation.frame_index;
      b.time_s = step.observation.time_s;
      b.command = step.command;
      b.expert_label = label;
      if (!expert_flies) b.policy_command = step.pilot_command;
      b.intervention = step.intervention;
      b.state = {state.x_m, state.y_m, state.yaw_rad, state.lateral_velocity_mps, state.roll_rad};
      if (!vehicle_.collisions_last_step().empty()) {
        const auto& c = vehicle_.collisions_last_step().front();
        b.collision = CollisionRecord{c.obstacle_id, std::string(sim::to_string(c.kind))};
      }
      if (store_frames_) b.frame = step.observation.frame.clone();
      features_.insert(features_.end(), step.features.begin(), step.features.end());
      frames_.push_back(std::move(b));
    }
    if (extra_) extra_->on_step(step);
  }

  bool done() override {
    if (extra_ && extra_->done()) return true;
    return spec_.scenario < 0 && vehicle_.distance_flown_m() >= spec_.distance_m;
  }

  // Writes the buffered segment as one transaction.
  void flush() {
    if (!recorder_.recorder || frames_.empty()) return;
    std::lock_guard<std::mutex> lock(*recorder_.mutex);
    SegmentInfo info;
    info.flight_id = spec_.flight_id;
    info.iteration = spec_.iteration;
    info.pilot = spec_.pilot_name;
    info.world = vehicle_.world().params().name;
    info.seed = spec_.seed;
    info.start_time_s = segment_start_s_;
    recorder_.recorder->begin_segment(info);
    for (std::size_t i = 0; i < frames_.size(); ++i) {
      frames_[i].features = std::span<const float>(features_.data() + i * dim_, dim_);
      recorder_.recorder->add_frame(frames_[i]);
    }
    recorder_.recorder->commit_segment();
    frames_.clear();
    features_.clear();
  }

 private:
  const sim::SimVehicle& vehicle_;
  const RolloutSpec& spec_;
  FlightResult& result_;
  SharedRecorder recorder_;
  std::size_t dim_;
  bool store_frames_;
  FlightObserver* extra_;
  std::int64_t segment_ = -1;
  double segment_start_s_ = 0.0;
  std::vector<FrameRecord> frames_;
  std::vector<float> features_;
};

}  // namespace

FlightResult run_rollout(const sim::World& world, std::shared_ptr<const sim::Renderer> renderer,
                         const RolloutSpec& spec, const RolloutOptions& options,
                         SharedRecorder recorder, FlightObserver* extra,
                         const ObserverFactory& make_extra, std::size_t index) {
  std::string error;
  if (!options.is_valid(&error)) throw Error("rollout options: " + error);
  if (spec.controller == Controller::policy && !spec.model)
    throw Error("rollout of flight " + std::to_string(spec.flight_id) + ": a policy needs a model");

  // the vehicle, the features, the pilots
  sim::SimOptions sim_options;
  sim_options.seed = derive_seed(spec.seed, "vehicle");
  sim_options.scenario = spec.scenario;
  sim_options.start_x_m = spec.start_x_m;
  sim_options.start_y_m = spec.start_y_m;
  sim_options.free_start = true;  // a test or training line never starts inside a tree
  sim_options.render_ids =
      options.render_ids || options.expert.knowledge == ExpertKnowledge::visible;
  sim::SimVehicle vehicle(world, sim_options, std::move(renderer));
  FeatureExtractor extractor(options.features);

  ExpertOptions expert_options = options.expert;
  expert_options.seed = derive_seed(spec.seed, "expert");
  ExpertPilot expert(vehicle, expert_options);
  ExpertSupervisor supervisor(expert);
  std::unique_ptr<Pilot> flier;
  switch (spec.controller) {
    case Controller::expert:
      break;
    case Controller::policy:
      flier = std::make_unique<PolicyPilot>(*spec.model, extractor.layout(), spec.pilot_name);
      break;
    case Controller::straight:
      flier = std::make_unique<StraightPilot>();
      break;
    case Controller::flow_balance:
      flier = std::make_unique<FlowBalancePilot>(extractor.layout());
      break;
  }
  Pilot& pilot = flier ? *flier : static_cast<Pilot&>(expert);
  Pilot* labeller = flier && options.label ? &supervisor : nullptr;
  SafetyMonitor* monitor = flier && options.safety_takeover ? &supervisor : nullptr;

  FlightOptions flight;
  const double speed = world.params().vehicle.forward_speed_mps;
  flight.max_time_s = spec.max_time_s > 0 ? spec.max_time_s : 3.0 * spec.distance_m / speed + 10.0;
  flight.beta = flier ? options.beta : 0.0;
  flight.mix_seed = derive_seed(spec.seed, "beta");

  FlightResult result;
  result.spec = spec;
  if (make_extra) extra = make_extra(index, vehicle);
  RolloutObserver observer(vehicle, spec, result, recorder, extractor.layout(),
                           options.store_frames, extra);
  const FlightSummary summary =
      fly(vehicle, extractor, pilot, labeller, monitor, &observer, flight);
  observer.flush();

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
