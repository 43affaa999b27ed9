// forestpilot fly --world W (--policy model.json | --pilot expert) --distance 500 --out flight.db
//     [--studio: the live view; --pilot human: the person flies from the page]
// forestpilot dagger --world W --iterations 3 --distance-per-iteration 400 --out runs/NAME
//     [--resume] [--teacher human: a person flies, watches, takes over and relabels]
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <map>
#include <memory>
#include <mutex>
#include <nlohmann/json.hpp>
#include <opencv2/core/utility.hpp>
#include <optional>

#include "apps/commands.hpp"
#include "apps/option_error.hpp"
#include "apps/run_options.hpp"
#include "apps/studio_args.hpp"
#include "apps/vehicle_args.hpp"
#include "forestpilot/cluster/mpi_team.hpp"
#include "forestpilot/core/error.hpp"
#include "forestpilot/dagger/dagger.hpp"
#include "forestpilot/dagger/teachers.hpp"
#include "forestpilot/experts/expert_teacher.hpp"
#include "forestpilot/field/drone_flight.hpp"
#include "forestpilot/studio/teaching.hpp"

namespace forestpilot::app {
namespace {

// --teacher's name for the person at the studio's page: not in the registry, since the person
// comes with the studio this command starts.
constexpr const char* kPersonTeacher = "human";

struct FlyArgs {
  std::string world = "park";
  std::uint64_t seed = 1;
  PilotArgs pilot;
  double distance_m = 500.0;
  int flights = 1;
  int threads = 2;
  std::string out;
  bool takeover = false;
  bool no_label = false;
  FrameArgs frames;
  FeatureArgs features;
  ViewArgs view;
  ExpertArgs expert;
  VehicleArgs vehicle;
  bool studio = false;
  StudioArgs studio_args;
};

// The studio's live view of the flights of one command, and the person at the page.
struct LiveStudio {
  drivers::PersonAtKeys person;
  studio::LiveView live{&person};
  std::optional<studio::StudioServer> server;
  explicit LiveStudio(const StudioArgs& args) {
    live.set_stop(StopSignals::flag());
    server.emplace(args.options());
    server->set_live(&live);
    server->start();
  }
};

// Checks --pilot/--policy for a flight with the studio: the person flies (--pilot human) or
// watches a policy or baseline and takes over; the simulated expert cannot fly under a person.
void check_studio_pilot(const FlyArgs& a) {
  if (a.pilot.pilot == "expert")
    throw Error(
        "--studio: the person at the page is the expert; fly --pilot human (you fly from the "
        "page) or --policy FILE (you watch and take over)");
  if (a.takeover)
    throw Error("--takeover: with --studio the person takes over, not the expert; drop it");
}

// fly --vehicle DRONE: one flight on the drone, recorded with its frames.
void run_fly_drone(const FlyArgs& a) {
  if (!(a.distance_m > 0)) throw Error("--distance must be positive (m)");
  if (std::filesystem::exists(a.out))
    throw Error("--out " + a.out + " exists; choose a new file (recordings are never overwritten)");
  if (a.flights != 1) throw Error("--flights: a drone flies one flight at a time; drop --flights");
  RolloutOptions ro;
  ro.features = a.features.options();
  ro.label = !a.no_label;
  ro.safety_takeover = false;  // on a drone the person takes over (the keys), not the expert
  a.view.check_sim_only(true);
  const sim::World world = sim::World::load(a.world, a.seed);  // the policy's frame size
  if (a.studio) check_studio_pilot(a);
  StopSignals signals;
  // with the studio, the keys and the page reach one person: either takes over, lands or stops
  std::optional<LiveStudio> live;
  if (a.studio) live.emplace(a.studio_args);
  drivers::PersonAtKeys own_person;
  drivers::PersonAtKeys* person = live ? &live->person : &own_person;
  DroneFlightOptions drone =
      a.vehicle.options(world.params().camera.width, world.params().camera.height, person);
  if (live) drone.drone.person = person;  // the page's takeover, land and emergency
  const CameraSpec camera = drone_camera(drone);
  RolloutSpec spec;
  spec.distance_m = a.distance_m;
  if (a.pilot.pilot != "human") {
    std::string name;
    spec.pilot = a.pilot.factory(ro.features.layout(), camera, &name);
    spec.pilot_name = name;
    if (!spec.pilot && a.pilot.pilot == "expert") spec.pilot_name = "expert";
  } else if (!a.studio) {
    throw Error("--pilot human flies from the studio's page; add --studio");
  }
  if (live) print_studio_address(*live->server, "the live view (open it to take off)");
  std::optional<Recorder> recorder;
  recorder.emplace(a.out, ro.features.layout(), RunInfo{a.vehicle.vehicle, a.seed, camera},
                   a.frames.options());
  std::mutex mutex;
  FlightResult r;
  try {
    if (live) {
      const FlightRunner runner = studio::person_runner(
          live->person, live->live, a.studio_args.options().labeller, drone_runner(drone));
      r = runner(world, {spec}, ro, 1, {&*recorder, &mutex}, {}).front();
    } else {
      r = fly_drone(drone, spec, ro, {&*recorder, &mutex}, progress_line);
    }
  } catch (const Error&) {
    // nothing flew (the link check failed, a takeoff was refused): no empty recording is left
    recorder.reset();
    if (RecordingReader(a.out).label_coverage("expert").frames == 0)
      for (const char* suffix : {"", "-wal", "-shm"}) std::filesystem::remove(a.out + suffix);
    throw;
  }
  std::printf("flew %s with %s: %.1f s, %lld control steps, %lld interventions",
              a.vehicle.vehicle.c_str(), spec.pilot_name.c_str(), r.flight_time_s,
              static_cast<long long>(r.steps), static_cast<long long>(r.interventions));
  if (r.distance_m > 0)
    std::printf(", %.1f m, %d collisions", r.distance_m, static_cast<int>(r.collisions.size()));
  std::printf("\n");
  if (r.labelled > 0)
    std::printf("imitation loss vs the emulator's expert: %.4f over %lld labelled frames\n",
                r.imitation_mse(), static_cast<long long>(r.labelled));
  std::printf("per control step: features %.2f ms, pilots %.2f ms, drone %.2f ms\n",
              1e3 * r.times.features_s / std::max<std::int64_t>(1, r.steps),
              1e3 * r.times.pilot_s / std::max<std::int64_t>(1, r.steps),
              1e3 * r.times.vehicle_s / std::max<std::int64_t>(1, r.steps));
  std::printf("recording: %s (%lld frames)\n", a.out.c_str(), static_cast<long long>(r.steps));
  exit_if_failsafe_ended(r);
}

void run_fly(const FlyArgs& a) {
  if (a.vehicle.is_drone()) return run_fly_drone(a);
  if (!(a.distance_m > 0)) throw Error("--distance must be positive (m)");
  if (a.flights < 1) throw Error("--flights must be at least 1");
  if (a.threads < 1) throw Error("--threads must be at least 1");
  if (a.takeover && a.no_label)
    throw Error(
        "--takeover needs the expert's labels (its command is what it takes over with); "
        "drop --no-label");
  if (std::filesystem::exists(a.out))
    throw Error("--out " + a.out + " exists; choose a new file (recordings are never overwritten)");
  cv::setNumThreads(0);  // rollouts run in our own threads

  RolloutOptions ro;
  ro.features = a.features.options();
  ro.teacher = make_teacher("expert", a.expert.options());
  ro.label = !a.no_label;
  ro.safety_takeover = a.takeover;
  const RecorderOptions recording = a.frames.options();

  const sim::World world = sim::load_world(a.world, a.seed, a.view.view());
  const CameraSpec camera = world_camera(world);
  std::string name = "human";
  PilotFactory pilot;  // --pilot human: empty, the studio's person flies
  if (a.studio) check_studio_pilot(a);
  if (a.pilot.pilot != "human")
    pilot = a.pilot.factory(ro.features.layout(), camera, &name);
  else if (!a.studio)
    throw Error("--pilot human flies from the studio's page; add --studio");
  // the start lines of DAgger's first iteration (the arena: its scenarios)
  DaggerOptions lines;
  lines.seed = a.seed;
  lines.flights_per_iteration = a.flights;
  auto specs = iteration_flights(world, lines, 1, a.distance_m * a.flights);
  for (auto& s : specs) {
    s.pilot = pilot;
    s.pilot_name = name;
  }
  Recorder recorder(a.out, ro.features.layout(), {world.params().name, a.seed, camera}, recording);
  std::mutex mutex;
  const auto on_done = [&](const FlightResult& r) {
    progress_line("flight " + std::to_string(r.spec.flight_id) + " done");
  };
  std::vector<FlightResult> results;
  if (a.studio) {
    // one flight at a time in real time, the person at the page watching (and flying)
    std::optional<StopSignals> signals;
    signals.emplace();
    LiveStudio live(a.studio_args);
    print_studio_address(*live.server, "the live view (open it to start)");
    const FlightRunner runner =
        studio::person_runner(live.person, live.live, a.studio_args.options().labeller);
    results = runner(world, specs, ro, 1, {&recorder, &mutex}, on_done);
  } else {
    results = run_rollouts(world, specs, ro, a.threads, {&recorder, &mutex}, {}, on_done);
  }

  // summary
  double distance = 0, sse = 0;
  std::int64_t labelled = 0, interventions = 0, steps = 0;
  std::map<std::string, int> kinds;
  int collisions = 0;
  StageTimes times;
  for (const auto& r : results) {
    distance += r.distance_m;
    sse += r.imitation_sse;
    labelled += r.labelled;
    interventions += r.interventions;
    steps += r.steps;
    times.features_s += r.times.features_s;
    times.pilot_s += r.times.pilot_s;
    times.vehicle_s += r.times.vehicle_s;
    for (const auto& c : r.collisions) {
      ++collisions;
      ++kinds[c.kind == sim::ObstacleKind::tree ? (c.thin_tree ? "thin tree" : "large tree")
                                                : std::string(sim::to_string(c.kind))];
    }
  }
  std::printf("flew %d flight(s) in %s with %s: %.1f m, %d collisions",
              static_cast<int>(results.size()), world.params().name.c_str(),
              specs.front().pilot_name.c_str(), distance, collisions);
  if (collisions > 0) std::printf(" (%.1f m per collision)", distance / collisions);
  std::printf("\n");
  for (const auto& [k, n] : kinds) std::printf("  %-18s %d\n", k.c_str(), n);
  if (labelled > 0)
    std::printf("imitation loss vs the expert: %.4f over %lld labelled frames\n",
                sse / static_cast<double>(labelled), static_cast<long long>(labelled));
  if (a.takeover) std::printf("interventions: %lld\n", static_cast<long long>(interventions));
  std::printf("per control step: features %.2f ms, pilots %.2f ms, simulator %.2f ms\n",
              1e3 * times.features_s / steps, 1e3 * times.pilot_s / steps,
              1e3 * times.vehicle_s / steps);
  std::printf("recording: %s (%lld frames)\n", a.out.c_str(), static_cast<long long>(steps));
}

struct DaggerArgs {
  std::string world = "park";
  std::uint64_t seed = 1;
  int iterations = 3;
  double distance_m = 400.0;
  int flights = 4;
  std::vector<double> beta;
  std::string select = "imitation";
  LearnerArgs learner;
  std::string label_source;  // empty: the teacher's
  double label_fraction = 1.0;
  int threads = 2;
  std::string out;
  bool resume = false;
  bool no_takeover = false;
  std::string teacher = "expert";
  StudioArgs studio_args;
  FrameArgs frames;
  FeatureArgs features;
  ViewArgs view;
  ExpertArgs expert;
  VehicleArgs vehicle;
};

DaggerOptions dagger_options(const DaggerArgs& a, drivers::PersonAtKeys* person) {
  DaggerOptions o;
  o.world = a.world;
  o.view = a.view.view();
  o.seed = a.seed;
  o.iterations = a.iterations;
  o.distance_per_iteration_m = a.distance_m;
  o.flights_per_iteration = a.flights;
  o.beta = a.beta;
  o.select = a.select == "last" ? PolicySelection::last : PolicySelection::imitation;
  o.learner = a.learner.make();
  o.label_fraction = a.label_fraction;
  o.recording = a.frames.options();
  o.threads = a.threads;
  o.team = &process_team();  // the ranks of an mpirun job, or this process
  o.rollout.features = a.features.options();
  o.rollout.safety_takeover = !a.no_takeover;
  o.out_dir = a.out;
  o.resume = a.resume;
  if (a.teacher == kPersonTeacher) {
    // the person at the studio's page: studio::teach_dagger makes the teacher with the studio
    o.label_source = "human";
    o.rollout.safety_takeover = false;  // the person takes over
  } else {
    const auto names = teacher_names();
    if (std::find(names.begin(), names.end(), a.teacher) == names.end()) {
      std::string known;
      for (const auto& n : names) known += (known.empty() ? "" : ", ") + n;
      throw Error("--teacher '" + a.teacher + "': use " + kPersonTeacher +
                  " (a person in the studio's page) or a registered teacher (" + known + ")");
    }
    // a registered teacher's settings are the --expert-* options (the simulated expert's)
    o.rollout.teacher = make_teacher(a.teacher, a.expert.options());
    o.label_source = o.rollout.teacher->label_source();
  }
  if (!a.label_source.empty()) o.label_source = a.label_source;
  if (a.vehicle.is_drone()) {
    // every flight on the drone, one after the other; the recordings carry the drone's camera
    a.view.check_sim_only(true);
    const sim::World world = sim::World::load(a.world, a.seed);
    DroneFlightOptions drone =
        a.vehicle.options(world.params().camera.width, world.params().camera.height, person);
    if (a.teacher == kPersonTeacher) drone.drone.person = person;  // the page's takeover, emergency
    o.runner = drone_runner(drone);
    o.camera = drone_camera(drone);
    o.threads = 1;
  }
  static constexpr OptionOfField kOptions[] = {
      {"iterations", "--iterations"},
      {"distance_per_iteration_m", "--distance-per-iteration"},
      {"flights_per_iteration", "--flights"},
      {"beta", "--beta"},
      {"label_source", "--label-source"},
      {"label_fraction", "--label-fraction"},
      {"threads", "--threads"},
      {"learner", "--learner"},
      {"out_dir", "--out"}};
  if (const Validity v = o.is_valid(); !v) throw option_error(v.invalid(), kOptions, "dagger");
  return o;
}

void run_dagger_command(const DaggerArgs& a) {
  cv::setNumThreads(0);
  std::optional<StopSignals> signals;
  if (a.vehicle.is_drone() || a.teacher == kPersonTeacher) signals.emplace();
  std::optional<LiveStudio> live;
  if (a.teacher == kPersonTeacher) live.emplace(a.studio_args);
  drivers::PersonAtKeys own_person;
  drivers::PersonAtKeys* person = live ? &live->person : &own_person;
  const DaggerOptions o = dagger_options(a, person);
  progress_line(
      "DAgger in " + a.world + ": " + std::to_string(a.iterations) + " iterations of " +
      std::to_string(static_cast<int>(a.distance_m)) + " m, " +
      (live ? std::string("taught by a person") : std::to_string(a.threads) + " threads") +
      ", out " + a.out);
  DaggerSummary s;
  if (live) {
    print_studio_address(*live->server, "the teaching page (live view and relabelling)");
    studio::TeachOptions teach;
    teach.stop = StopSignals::flag();
    s = studio::teach_dagger(o, *live->server, live->live, live->person,
                             a.studio_args.options().labeller, teach, progress_line);
  } else {
    s = run_dagger(o, progress_line);
  }
  if (!s.pending.empty()) {
    std::printf("waiting: %s\n", s.pending.c_str());
    throw CommandExit{kExitWaiting};
  }
  std::fputs(s.brief().c_str(), stdout);
}

}  // namespace

void add_fly_command(CLI::App& app) {
  auto a = std::make_shared<FlyArgs>();
  auto* cmd = app.add_subcommand("fly", "Fly a policy or a pilot in the simulator and record it");
  cmd->footer(kDroneExitStatus);
  cmd->add_option("--world", a->world, "Preset (arena, park, park-test, dense) or world .yaml")
      ->capture_default_str();
  cmd->add_option("--seed", a->seed, "World and flight seed")->capture_default_str();
  a->pilot.add_to(*cmd);
  cmd->add_option("--distance", a->distance_m, "Distance per flight (m)")->capture_default_str();
  cmd->add_option("--flights", a->flights, "Number of flights (from separate start lines)")
      ->capture_default_str();
  cmd->add_option("--threads", a->threads, "Flights in parallel")->capture_default_str();
  cmd->add_option("--out", a->out, "Recording to write (SQLite)")->required();
  cmd->add_flag("--takeover", a->takeover, "Let the expert take over before collisions");
  cmd->add_flag("--no-label", a->no_label, "Do not ask the expert for labels");
  a->vehicle.add_to(*cmd);
  cmd->add_flag("--studio", a->studio,
                "Show the flight live in the studio's page: the person watches, takes over, or "
                "flies it (--pilot human); one flight at a time, in real time");
  a->studio_args.add_to(*cmd, "studio-");
  a->frames.add_to(*cmd, "none");
  a->features.add_to(*cmd);
  a->view.add_to(*cmd);
  a->expert.add_to(*cmd);
  cmd->callback([a] { run_fly(*a); });
}

void add_dagger_command(CLI::App& app) {
  auto a = std::make_shared<DaggerArgs>();
  auto* cmd = app.add_subcommand("dagger", "Learn a policy with DAgger in the simulator");
  cmd->add_option("--world", a->world, "Preset or world .yaml")->capture_default_str();
  cmd->add_option("--seed", a->seed, "World and run seed")->capture_default_str();
  cmd->add_option("--iterations", a->iterations, "DAgger iterations")->capture_default_str();
  cmd->add_option("--distance-per-iteration", a->distance_m, "Distance flown per iteration (m)")
      ->capture_default_str();
  cmd->add_option("--flights", a->flights, "Flights per iteration (outdoors)")
      ->capture_default_str();
  cmd->add_option("--beta", a->beta, "beta_n for iterations 2, 3, ... (default 0)")->delimiter(',');
  cmd->add_option("--select", a->select,
                  "The policy the run returns: imitation (the lowest imitation loss on its own "
                  "flights) or last (the last trained; for a CNN on command bins)")
      ->check(CLI::IsMember({"imitation", "last"}))
      ->capture_default_str();
  a->learner.add_to(*cmd);
  cmd->add_option("--label-source", a->label_source,
                  "Labels to learn from and score on (default: the teacher's): expert (the "
                  "simulated expert, written while flying) or a source that labels the "
                  "recordings later, e.g. human");
  cmd->add_option("--label-fraction", a->label_fraction,
                  "Share of an iteration's frames that must be labelled before it trains")
      ->capture_default_str();
  cmd->add_option("--threads", a->threads, "Rollouts in parallel")->capture_default_str();
  cmd->add_option("--out", a->out, "Run directory")->required();
  cmd->add_flag("--resume", a->resume, "Continue the run in --out");
  cmd->add_flag("--no-takeover", a->no_takeover, "No safety takeover by the expert");
  cmd->add_option("--teacher", a->teacher,
                  "Who teaches: a registered teacher (expert: the simulated one) or human (a "
                  "person in the studio's page: flies iteration 1, watches and takes over, "
                  "relabels each later flight)")
      ->capture_default_str();
  a->studio_args.add_to(*cmd, "studio-");
  a->vehicle.add_to(*cmd);
  a->frames.add_to(*cmd, "jpeg");
  a->features.add_to(*cmd);
  a->view.add_to(*cmd);
  a->expert.add_to(*cmd);
  cmd->callback([a] { run_dagger_command(*a); });
}

}  // namespace forestpilot::app
