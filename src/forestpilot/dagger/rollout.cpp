#include "forestpilot/dagger/rollout.hpp"

#include <atomic>
#include <cmath>
#include <exception>
#include <thread>

#include "forestpilot/control/paced_vehicle.hpp"
#include "forestpilot/core/error.hpp"
#include "forestpilot/dagger/teachers.hpp"

namespace forestpilot {

Validity RolloutOptions::is_valid() const {
  if (const Validity v = features.is_valid(); !v) return v.within("features");
  if (!(beta >= 0 && beta <= 1)) return Invalid{"beta", "must be in [0, 1]"};
  const Teacher& t = rollout_teacher(*this);
  if (safety_takeover && !label && t.labels_online())
    return Invalid{"safety_takeover", "needs label (the " + t.name() + "'s command is its label)"};
  if (t.label_source().empty()) return Invalid{"teacher", "has an empty label source"};
  if (!(pace >= 0 && std::isfinite(pace))) return Invalid{"pace", "must be >= 0 (1 = real time)"};
  return {};
}

const Teacher& rollout_teacher(const RolloutOptions& options) {
  return options.teacher ? *options.teacher : *default_teacher();
}

double FlightResult::imitation_mse() const {
  return labelled > 0 ? imitation_sse / static_cast<double>(labelled) : std::nan("");
}

namespace {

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
  bool uses_visual_features() const override {
    return recording_.uses_visual_features() || (extra_ && extra_->uses_visual_features());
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
  o.render_ids = options.render_ids || rollout_teacher(options).needs_obstacle_ids();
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
  if (const Validity v = options.is_valid(); !v) throw Error("rollout options: " + v.message());

  // the vehicle, the features, the teacher, the pilots
  sim::SimVehicle vehicle(world, rollout_vehicle_options(spec, options), std::move(renderer));
  FeatureExtractor extractor(options.features);
  const Teacher& teacher = rollout_teacher(options);
  const std::unique_ptr<FlightTeacher> taught = teacher.teach({vehicle, spec.seed});
  if (!taught)
    throw Error("flight " + std::to_string(spec.flight_id) + ": the teacher '" + teacher.name() +
                "' cannot teach in the simulator; choose another teacher");
  const CameraSpec camera = vehicle.camera();
  std::unique_ptr<Pilot> flier;
  if (spec.pilot) flier = spec.pilot(PilotContext{extractor.layout(), camera});
  Pilot* demonstrator = flier ? nullptr : taught->demonstrator();
  if (!flier && !demonstrator)
    throw Error("flight " + std::to_string(spec.flight_id) + ": no pilot to fly; the teacher '" +
                teacher.name() + "' flies no demonstrations: give the flight a pilot");
  Pilot& pilot = flier ? *flier : *demonstrator;
  // the teacher labels the frames; flying itself, its commands are its labels
  Pilot* labeller = options.label ? (flier ? taught->labeller() : &pilot) : nullptr;
  SafetyMonitor* monitor =
      options.safety_takeover && teacher.takes_over() ? taught->monitor(pilot) : nullptr;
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
                               spec.seed, teacher.label_source(), teacher.labeller()},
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

namespace {

// Version 2 of a flight result's JSON: named fields. Version 1 (no "version") had arrays.
constexpr int kFlightResultVersion = 2;

sim::ObstacleKind obstacle_kind(const std::string& name) {
  for (int k = 0; k < sim::kObstacleKindCount; ++k)
    if (sim::to_string(static_cast<sim::ObstacleKind>(k)) == name)
      return static_cast<sim::ObstacleKind>(k);
  throw Error("flight result: unknown obstacle kind '" + name + "'");
}

nlohmann::json collision_json(const sim::CollisionEvent& c) {
  return {{"obstacle_id", c.obstacle_id},
          {"kind", sim::to_string(c.kind)},
          {"thin_tree", c.thin_tree},
          {"time_s", c.time_s},
          {"x_m", c.x_m},
          {"y_m", c.y_m},
          {"obstacle_x_m", c.obstacle_x_m},
          {"obstacle_y_m", c.obstacle_y_m},
          {"respawn_x_m", c.respawn_x_m},
          {"respawn_y_m", c.respawn_y_m}};
}

sim::CollisionEvent collision_from_json(const nlohmann::json& c) {
  sim::CollisionEvent e;
  e.obstacle_id = c.at("obstacle_id");
  e.kind = obstacle_kind(c.at("kind"));
  e.thin_tree = c.at("thin_tree");
  e.time_s = c.at("time_s");
  e.x_m = c.at("x_m");
  e.y_m = c.at("y_m");
  e.obstacle_x_m = c.at("obstacle_x_m");
  e.obstacle_y_m = c.at("obstacle_y_m");
  e.respawn_x_m = c.at("respawn_x_m");
  e.respawn_y_m = c.at("respawn_y_m");
  return e;
}

// Version 1: the spec, collisions, trajectory points and stage times as arrays.
FlightResult flight_result_from_v1(const nlohmann::json& j) {
  FlightResult r;
  const auto& s = j.at("spec");
  r.spec.flight_id = s.at(0);
  r.spec.iteration = s.at(1);
  r.spec.seed = s.at(2);
  r.spec.scenario = s.at(3);
  r.spec.start_x_m = s.at(4);
  r.spec.start_y_m = s.at(5);
  r.spec.distance_m = s.at(6);
  r.spec.max_time_s = s.at(7);
  r.spec.pilot_name = s.at(8);
  r.distance_m = j.at("distance_m");
  r.flight_time_s = j.at("flight_time_s");
  r.steps = j.at("steps");
  r.interventions = j.at("interventions");
  r.segments = j.at("segments");
  r.goal_reached = j.at("goal_reached");
  for (const auto& c : j.at("collisions")) {
    sim::CollisionEvent e;
    e.obstacle_id = c.at(0);
    e.kind = static_cast<sim::ObstacleKind>(c.at(1).get<int>());
    e.thin_tree = c.at(2);
    e.time_s = c.at(3);
    e.x_m = c.at(4);
    e.y_m = c.at(5);
    e.obstacle_x_m = c.at(6);
    e.obstacle_y_m = c.at(7);
    e.respawn_x_m = c.at(8);
    e.respawn_y_m = c.at(9);
    r.collisions.push_back(e);
  }
  r.imitation_sse = j.at("imitation_sse");
  r.labelled = j.at("labelled");
  for (const auto& p : j.at("trajectory"))
    r.trajectory.push_back({p.at(0), p.at(1), p.at(2), p.at(3), p.at(4)});
  const auto& t = j.at("times");
  r.times = {t.at(0), t.at(1), t.at(2)};
  return r;
}

}  // namespace

void to_json(nlohmann::json& j, const FlightResult& r) {
  nlohmann::json collisions = nlohmann::json::array();
  for (const auto& c : r.collisions) collisions.push_back(collision_json(c));
  j = {{"format", "forestpilot-flight-result"},
       {"version", kFlightResultVersion},
       {"spec", r.spec},
       {"distance_m", r.distance_m},
       {"flight_time_s", r.flight_time_s},
       {"steps", r.steps},
       {"interventions", r.interventions},
       {"segments", r.segments},
       {"goal_reached", r.goal_reached},
       {"collisions", collisions},
       {"imitation_sse", r.imitation_sse},
       {"labelled", r.labelled},
       {"trajectory", r.trajectory},
       {"times",
        {{"features_s", r.times.features_s},
         {"pilot_s", r.times.pilot_s},
         {"vehicle_s", r.times.vehicle_s}}},
       {"failsafe", r.failsafe}};
}

void from_json(const nlohmann::json& j, FlightResult& r) {
  if (!j.is_object())
    throw Error("flight result: not a JSON object (" + j.dump().substr(0, 40) + ")");
  const int version = j.contains("version") ? j.at("version").get<int>() : 1;
  try {
    if (version == 1) {
      r = flight_result_from_v1(j);
      return;
    }
    if (version != kFlightResultVersion)
      throw Error("flight result of version " + std::to_string(version) +
                  " (this forestpilot reads " + "1 and " + std::to_string(kFlightResultVersion) +
                  "); run every rank with the same forestpilot");
    r = FlightResult{};
    r.spec = j.at("spec").get<RolloutSpec>();
    r.distance_m = j.at("distance_m");
    r.flight_time_s = j.at("flight_time_s");
    r.steps = j.at("steps");
    r.interventions = j.at("interventions");
    r.segments = j.at("segments");
    r.goal_reached = j.at("goal_reached");
    for (const auto& c : j.at("collisions")) r.collisions.push_back(collision_from_json(c));
    r.imitation_sse = j.at("imitation_sse");
    r.labelled = j.at("labelled");
    r.trajectory = j.at("trajectory").get<std::vector<TrajectoryPoint>>();
    const auto& t = j.at("times");
    r.times = {t.at("features_s"), t.at("pilot_s"), t.at("vehicle_s")};
    r.failsafe = j.value("failsafe", std::string());  // (not in the first files of version 2)
  } catch (const nlohmann::json::exception& e) {
    throw Error(std::string("flight result (version ") + std::to_string(version) +
                "): missing or malformed field (" + e.what() +
                "); run every rank with the same forestpilot");
  }
}

nlohmann::json to_json(const FlightResult& result) {
  nlohmann::json j;
  to_json(j, result);
  return j;
}

FlightResult flight_result_from_json(const nlohmann::json& j) {
  return j.get<FlightResult>();
}

}  // namespace forestpilot
