#include "forestpilot/field/drone_flight.hpp"

#include <cmath>
#include <cstdio>
#include <iostream>
#include <string>

#include "forestpilot/core/error.hpp"
#include "forestpilot/data/recording_observer.hpp"
#include "forestpilot/drivers/camera_source.hpp"
#include "forestpilot/sim/obstacle.hpp"

namespace forestpilot {

namespace {

sim::ObstacleKind kind_from_string(std::string_view name) {
  for (int k = 0; k < sim::kObstacleKindCount; ++k)
    if (sim::to_string(static_cast<sim::ObstacleKind>(k)) == name)
      return static_cast<sim::ObstacleKind>(k);
  return sim::ObstacleKind::tree;
}

// The address of --vehicle with the camera of --camera, for a kind that takes one.
drivers::VehicleUrl vehicle_url(const DroneFlightOptions& o) {
  drivers::VehicleUrl url = drivers::parse_vehicle_url(o.url);
  if (o.camera.empty()) return url;
  const drivers::DroneKind& kind = drivers::drone_kind(url.scheme);
  if (!kind.separate_camera)
    throw Error("--camera " + o.camera + ": the " + kind.title +
                " sends its own camera's video; --camera is for a drone with a companion "
                "computer's camera (mavlink://, px4://, ardupilot://)");
  // its own error before anything connects; the camera's field of view and rate, where it states
  // them, are the ones the frames have
  const drivers::CameraUrl camera = drivers::parse_camera_url(o.camera);
  if (camera.hfov_deg > 0) url.hfov_deg = camera.hfov_deg;
  if (camera.rate_hz > 0) url.rate_hz = camera.rate_hz;
  url.camera = o.camera;
  return url;
}

// the kind's link, with its gains checked first
std::unique_ptr<drivers::DroneLink> make_link(const DroneFlightOptions& o,
                                              const drivers::VehicleUrl& url) {
  if (const Validity v = drivers::drone_kind(url.scheme).gains_valid(o.gains); !v)
    throw Error(v.message());
  return drivers::make_drone_link(url, o.gains);
}

drivers::DroneOptions drone_options(const DroneFlightOptions& o, const drivers::VehicleUrl& url) {
  drivers::DroneOptions d = o.drone;
  d.truth_port = url.truth_port;
  if (url.hfov_deg > 0) d.hfov_deg = url.hfov_deg;
  if (url.rate_hz > 0) d.rate_hz = url.rate_hz;
  return d;
}

// Fills the flight's result from the steps (ground truth when the drone has it) and ends the
// flight at the spec's distance.
class DroneResultObserver : public FlightObserver {
 public:
  DroneResultObserver(FlightResult& result, RecordingObserver& recording, FlightObserver* watcher)
      : result_(result), recording_(recording), watcher_(watcher) {}

  void on_step(const FlightStep& step) override {
    recording_.on_step(step);
    if (watcher_) watcher_->on_step(step);
    TrajectoryPoint p;
    p.time_s = step.observation.time_s;
    p.command = step.command;
    p.intervention = step.intervention;
    if (step.truth) {
      const PoseTruth pose = step.truth->pose();
      p.x_m = pose.x_m;
      p.y_m = pose.y_m;
      distance_m_ = step.truth->distance_flown_m();
      for (const auto& c : step.truth->contacts_last_step()) {
        sim::CollisionEvent e;
        e.obstacle_id = static_cast<std::int32_t>(c.obstacle_id);
        e.kind = kind_from_string(c.kind);
        e.time_s = step.observation.time_s;
        e.x_m = pose.x_m;
        e.y_m = pose.y_m;
        result_.collisions.push_back(e);
      }
    }
    result_.trajectory.push_back(p);
    if (step.label && !step.self_labelled) {
      const double d = step.pilot_command - *step.label;
      result_.imitation_sse += d * d;
      ++result_.labelled;
    }
  }
  bool done() override {
    if (watcher_ && watcher_->done()) return true;
    return has_truth_ && distance_m_ >= goal_m_;
  }
  bool uses_visual_features() const override {
    return recording_.uses_visual_features() || (watcher_ && watcher_->uses_visual_features());
  }

  void set_goal(double goal_m, bool has_truth) {
    goal_m_ = goal_m;
    has_truth_ = has_truth;
  }
  double distance_m() const { return distance_m_; }

 private:
  FlightResult& result_;
  RecordingObserver& recording_;
  FlightObserver* watcher_;
  double goal_m_ = 0.0;
  bool has_truth_ = false;
  double distance_m_ = 0.0;
};

// Between two flights of a real drone: the person carries it to the next start line.
bool wait_for_person(std::size_t flight, std::size_t flights) {
  std::fprintf(stderr,
               "flight %zu of %zu: put the drone at its start line, then press Enter (Ctrl-C "
               "stops)\n",
               flight, flights);
  std::string line;
  return static_cast<bool>(std::getline(std::cin, line));
}

}  // namespace

std::string failsafe_ending(const drivers::DroneStats& stats, double flown_m, double goal_m) {
  const bool ended = stats.final_action == drivers::FailsafeAction::land ||
                     stats.final_action == drivers::FailsafeAction::emergency;
  // the flight's own end, Ctrl-C and SIGTERM land as asked
  if (!ended || stats.failsafe_reason.rfind("stop requested", 0) == 0) return {};
  if (goal_m > 0 && flown_m >= goal_m) return {};  // it had flown its distance
  return stats.failsafe_reason;
}

CameraSpec drone_camera(const DroneFlightOptions& options) {
  const drivers::VehicleUrl url = vehicle_url(options);
  drivers::DroneVehicle drone(make_link(options, url), drone_options(options, url));
  return drone.camera();
}

FlightResult fly_drone(const DroneFlightOptions& options, const RolloutSpec& spec,
                       const RolloutOptions& rollout, SharedRecorder recorder,
                       const ProgressFn& progress) {
  if (const Validity v = rollout.is_valid(); !v) throw Error("rollout options: " + v.message());
  if (!(spec.distance_m > 0)) throw Error("the flight's distance must be positive (m)");
  const drivers::VehicleUrl url = vehicle_url(options);
  const bool emulated = url.truth_port > 0;
  drivers::DroneVehicle drone(make_link(options, url), drone_options(options, url));
  FeatureExtractor extractor(rollout.features);
  // the teacher on this drone (a person), or none: the simulated expert has no simulator here,
  // and through an emulator the emulator's expert stands in for it
  const Teacher& teacher = rollout_teacher(rollout);
  const std::unique_ptr<FlightTeacher> taught = teacher.teach({drone, spec.seed});
  drivers::EmulatorExpertPilot expert(drone);
  if (!spec.pilot && !taught && !emulated)
    throw Error(
        "--vehicle " + options.url +
        ": no pilot to fly; a real drone has no simulated expert: pass --policy FILE (and take "
        "over with the keys), or fly an emulator's expert with truth=PORT in the address");
  // the pilot first: a policy for another camera is refused before anything flies
  std::unique_ptr<Pilot> flier;
  const CameraSpec camera = drone.camera();
  if (spec.pilot) flier = spec.pilot(PilotContext{extractor.layout(), camera});
  Pilot* demonstrator = flier ? nullptr : taught ? taught->demonstrator() : &expert;
  if (!flier && !demonstrator)
    throw Error("--vehicle " + options.url + ": no pilot to fly; the teacher '" + teacher.name() +
                "' flies no demonstrations: pass --policy FILE");
  Pilot& pilot = flier ? *flier : *demonstrator;
  // a demonstration labels itself; the teacher (or the emulator's expert) labels another pilot
  Pilot* labeller = nullptr;
  if (rollout.label && !flier && (taught || emulated)) labeller = &pilot;
  if (rollout.label && flier) labeller = taught ? taught->labeller() : emulated ? &expert : nullptr;
  SafetyMonitor* monitor = taught && rollout.safety_takeover ? taught->monitor(pilot) : nullptr;
  if (!monitor) monitor = options.drone.person;  // the person's keys

  if (progress) progress("connecting to " + drone.name() + " (" + url.str() + ")");
  drone.connect();
  if (progress) progress(drone.name() + ": link check passed; taking off");

  FlightResult result;
  result.spec = spec;
  const FlightTag tag{spec.flight_id,
                      spec.iteration,
                      spec.pilot_name,
                      url.str(),
                      spec.seed,
                      taught || labeller ? teacher.label_source() : std::string("human"),
                      taught ? teacher.labeller() : std::string()};
  RecordingObserver recording(recorder, tag, extractor.layout());
  DroneResultObserver observer(result, recording, rollout.watcher);
  observer.set_goal(spec.distance_m, emulated);

  FlightOptions flight;
  flight.max_time_s = spec.max_time_s > 0 ? spec.max_time_s : options.max_time_s;
  FlightSummary summary;
  try {
    drone.takeoff();
    summary = fly(drone, extractor, pilot, labeller, monitor, &observer, flight);
  } catch (...) {
    drone.land();  // an exception lands the drone; the recording keeps what was flown
    try {
      recording.flush();
    } catch (...) {  // the first error says more (a full disk fails both)
    }
    throw;
  }
  drone.land();
  recording.flush();
  const drivers::DroneStats stats = drone.stats();
  if (progress && stats.final_action != drivers::FailsafeAction::fly)
    progress(drone.name() + ": " + stats.failsafe_reason);

  result.distance_m = observer.distance_m();
  result.failsafe = failsafe_ending(stats, result.distance_m, spec.distance_m);
  result.flight_time_s = summary.flight_time_s;
  result.steps = summary.steps;
  result.interventions = summary.interventions;
  result.segments = summary.segments;
  result.times = summary.total;
  return result;
}

FlightRunner drone_runner(DroneFlightOptions options) {
  return [options](const sim::World&, const std::vector<RolloutSpec>& specs,
                   const RolloutOptions& rollout, int, SharedRecorder recorder,
                   const std::function<void(const FlightResult&)>& on_done) {
    const bool emulated = drivers::parse_vehicle_url(options.url).truth_port > 0;
    std::vector<FlightResult> results;
    for (std::size_t i = 0; i < specs.size(); ++i) {
      if (options.drone.stop && options.drone.stop->load())
        throw Error("stopped before flight " + std::to_string(i + 1) + " of " +
                    std::to_string(specs.size()) + "; --resume flies this stage again");
      if (i > 0 && !emulated && !wait_for_person(i + 1, specs.size()))
        throw Error("flight " + std::to_string(i + 1) + " of " + std::to_string(specs.size()) +
                    ": a real drone needs a person to put it at the next start line, and standard "
                    "input gave no Enter; --resume flies this stage again");
      results.push_back(fly_drone(options, specs[i], rollout, recorder));
      if (on_done) on_done(results.back());
    }
    return results;
  };
}

}  // namespace forestpilot
