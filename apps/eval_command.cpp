// forestpilot evaluate --world W --policy model.json --distance 1000 [--seeds 1-5] --out eval.json
// forestpilot reproduce [--quick] --out runs/paper
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <opencv2/core/utility.hpp>

#include "apps/commands.hpp"
#include "apps/option_error.hpp"
#include "apps/run_options.hpp"
#include "apps/vehicle_args.hpp"
#include "forestpilot/cluster/mpi_team.hpp"
#include "forestpilot/core/error.hpp"
#include "forestpilot/dagger/teachers.hpp"
#include "forestpilot/eval/reproduce.hpp"
#include "forestpilot/experts/expert_teacher.hpp"
#include "forestpilot/field/drone_flight.hpp"

namespace forestpilot::app {
namespace {

// "1-5" or "1,3,7" or "4".
std::vector<std::uint64_t> parse_seeds(const std::string& text) {
  std::vector<std::uint64_t> seeds;
  std::size_t pos = 0;
  auto fail = [&] {
    throw Error("--seeds '" + text + "': expected a range A-B or a list A,B,C of seeds");
  };
  while (pos < text.size()) {
    const std::size_t end = text.find(',', pos);
    const std::string part =
        text.substr(pos, end == std::string::npos ? std::string::npos : end - pos);
    const std::size_t dash = part.find('-');
    try {
      std::size_t used = 0;
      if (dash == std::string::npos) {
        seeds.push_back(std::stoull(part, &used));
        if (used != part.size()) fail();
      } else {
        const auto a = std::stoull(part.substr(0, dash)), b = std::stoull(part.substr(dash + 1));
        if (b < a) fail();
        if (b - a > 1000) throw Error("--seeds '" + text + "': a range holds at most 1001 seeds");
        for (auto s = a; s <= b; ++s) seeds.push_back(s);
      }
    } catch (const std::logic_error&) {
      fail();
    }
    if (end == std::string::npos) break;
    pos = end + 1;
  }
  if (seeds.empty()) fail();
  return seeds;
}

struct EvaluateArgs {
  std::string world = "park";
  std::uint64_t world_seed = 1;
  PilotArgs pilot;
  double distance_m = 1000.0;
  std::string seeds = "1-5";
  int threads = 2;
  std::string out;
  FeatureArgs features;
  ViewArgs view;
  ExpertArgs expert;
  VehicleArgs vehicle;
};

// evaluate --vehicle DRONE: one flight of --distance on a drone with ground truth (an emulator).
void run_evaluate_drone(const EvaluateArgs& a) {
  const drivers::VehicleUrl url = drivers::parse_vehicle_url(a.vehicle.vehicle);
  if (url.truth_port == 0)
    throw Error("--vehicle " + a.vehicle.vehicle +
                ": evaluate needs ground truth (collisions, distance), which only an emulator "
                "gives (truth=PORT in the address); on a real drone record flights with fly "
                "--vehicle and count the collisions yourself");
  RolloutOptions ro;
  ro.features = a.features.options();
  a.view.check_sim_only(true);
  const sim::World world = sim::World::load(a.world, a.world_seed);
  drivers::PersonAtKeys person;
  const DroneFlightOptions drone =
      a.vehicle.options(world.params().camera.width, world.params().camera.height, &person);
  RolloutSpec spec;
  spec.distance_m = a.distance_m;
  spec.max_time_s = 3.0 * a.distance_m / world.params().vehicle.forward_speed_mps + 10.0;
  std::string name;
  spec.pilot = a.pilot.factory(ro.features.layout(), drone_camera(drone), &name);
  spec.pilot_name = name;
  StopSignals signals;
  const FlightResult r = fly_drone(drone, spec, ro, {}, progress_line);
  const DistancePerFailure d =
      distance_per_failure(r.distance_m, static_cast<int>(r.collisions.size()));
  std::map<std::string, int> kinds;
  for (const auto& c : r.collisions) ++kinds[std::string(sim::to_string(c.kind))];
  std::printf("%s on %s: %.1f m in %.1f s, %d collisions, %s\n", name.c_str(),
              a.vehicle.vehicle.c_str(), r.distance_m, r.flight_time_s,
              static_cast<int>(r.collisions.size()), d.str().c_str());
  for (const auto& [k, n] : kinds) std::printf("  %-10s %d\n", k.c_str(), n);
  if (r.labelled > 0)
    std::printf("imitation loss vs the emulator's expert: %.4f\n", r.imitation_mse());
  if (!a.out.empty()) {
    nlohmann::json j = {
        {"format", "forestpilot-drone-evaluation"},
        {"version", 1},
        {"pilot", name},
        {"vehicle", a.vehicle.vehicle},
        {"distance_m", r.distance_m},
        {"flight_time_s", r.flight_time_s},
        {"collisions", r.collisions.size()},
        {"collisions_by_kind", kinds},
        {"steps", r.steps},
        {"imitation_mse", r.labelled > 0 ? r.imitation_mse() : -1.0},
        {"distance_per_failure_m", std::isfinite(d.value_m) ? d.value_m : -1.0},
        {"distance_per_failure_95", {d.low_m, std::isfinite(d.high_m) ? d.high_m : -1.0}},
        {"distance_per_failure_text", d.str()},
        {"failsafe", r.failsafe}};  // empty: none ended the flight early
    std::ofstream out(a.out);
    out << j.dump(2) << "\n";
    if (!out) throw Error("--out " + a.out + ": cannot write");
    std::printf("metrics: %s\n", a.out.c_str());
  }
  exit_if_failsafe_ended(r);
}

void run_evaluate(const EvaluateArgs& a) {
  if (a.vehicle.is_drone() && process_team().size() > 1)
    throw Error("evaluate on a drone runs in one process; start it without mpirun");
  if (a.vehicle.is_drone()) return run_evaluate_drone(a);
  cv::setNumThreads(0);
  if (!(a.distance_m > 0)) throw Error("--distance must be positive (m)");
  if (a.threads < 1) throw Error("--threads must be at least 1");
  EvaluationOptions eo;
  eo.distance_m = a.distance_m;
  eo.seeds = parse_seeds(a.seeds);
  eo.threads = a.threads;
  eo.rollout.features = a.features.options();
  eo.rollout.teacher = make_teacher("expert", a.expert.options());
  eo.team = &process_team();  // under mpirun the ranks share the test lines
  static constexpr OptionOfField kOptions[] = {
      {"distance_m", "--distance"}, {"seeds", "--seeds"}, {"threads", "--threads"}};
  if (const Validity v = eo.is_valid(); !v) throw option_error(v.invalid(), kOptions, "evaluate");
  const sim::World world = sim::load_world(a.world, a.world_seed, a.view.view());
  std::string name;
  const PilotFactory pilot =
      a.pilot.factory(eo.rollout.features.layout(), world_camera(world), &name);
  const EvaluationResult r = evaluate(world, pilot, name, eo, progress_line);
  if (!eo.team->leader()) return;  // rank 0 has every flight
  if (!a.out.empty()) {
    std::ofstream out(a.out);
    out << r.to_json().dump(2) << "\n";
    if (!out) throw Error("--out " + a.out + ": cannot write");
  }
  std::fputs(metrics_table({r}).c_str(), stdout);
  std::printf("failures by type:");
  for (int t = 0; t < kFailureTypes; ++t)
    std::printf(" %s %d%s", to_string(static_cast<FailureType>(t)).c_str(), r.totals.failures[t],
                t + 1 < kFailureTypes ? "," : "\n");
  if (!a.out.empty()) std::printf("metrics: %s\n", a.out.c_str());
}

struct ReproduceArgs {
  bool quick = false;
  std::string out = "runs/paper";
  std::uint64_t seed = 1;
  int threads = 2;
  std::vector<std::string> experiments;
  LearnerArgs learner;
};

void run_reproduce(const ReproduceArgs& a) {
  cv::setNumThreads(0);
  ReproduceOptions o;
  o.quick = a.quick;
  o.out_dir = a.out;
  o.seed = a.seed;
  o.threads = a.threads;
  o.team = &process_team();
  if (!a.experiments.empty()) o.experiments = a.experiments;
  if (a.learner.learner != "ridge" || a.learner.options != "{}" || a.learner.lambda != "auto")
    o.learner = a.learner.make();
  static constexpr OptionOfField kOptions[] = {
      {"experiments", "--experiments"}, {"threads", "--threads"}, {"out_dir", "--out"}};
  if (const Validity v = o.is_valid(); !v) throw option_error(v.invalid(), kOptions, "reproduce");
  progress_line(std::string("reproducing the paper's experiments") + (a.quick ? " (quick)" : "") +
                " into " + a.out);
  const ReproduceResult r = reproduce(o, progress_line);
  if (!o.team->leader()) return;
  for (const auto& ex : r.experiments) {
    std::printf("\n%s (%s):\n", ex.name.c_str(), ex.world.c_str());
    std::fputs(metrics_table(ex.test).c_str(), stdout);
  }
  if (!r.ablation.empty()) {
    std::printf("\nfeature ablation (held-out imitation loss):\n");
    for (const auto& row : r.ablation)
      std::printf("  without %-16s %.5f (%+.1f%%)\n", row.removed.c_str(), row.heldout_mse,
                  100 * row.change);
  }
  if (r.beyond) {
    std::printf("\nbeyond the paper (%s, m per failure):\n", r.beyond_options.world.c_str());
    for (const auto& arm : r.beyond->arms)
      std::printf("  %-18s %s\n", arm.arm.name.c_str(),
                  arm.test.totals.per_failure().str().c_str());
  }
  std::printf("\nreport: %s/report.md (%.1f min)\n", a.out.c_str(), r.seconds / 60.0);
}

}  // namespace

void add_evaluate_command(CLI::App& app) {
  auto a = std::make_shared<EvaluateArgs>();
  auto* cmd = app.add_subcommand("evaluate", "Fly a policy or baseline on test lines; metrics");
  cmd->footer(kDroneExitStatus);
  cmd->add_option("--world", a->world, "Preset or world .yaml")->capture_default_str();
  cmd->add_option("--world-seed", a->world_seed, "World seed (the training forest: 1)")
      ->capture_default_str();
  a->pilot.add_to(*cmd);
  cmd->add_option("--distance", a->distance_m, "Distance per seed (m)")->capture_default_str();
  cmd->add_option("--seeds", a->seeds, "Test lines: range A-B or list A,B")->capture_default_str();
  cmd->add_option("--threads", a->threads, "Flights in parallel")->capture_default_str();
  cmd->add_option("--out", a->out, "Metrics as JSON");
  a->vehicle.add_to(*cmd);
  a->features.add_to(*cmd);
  a->view.add_to(*cmd);
  a->expert.add_to(*cmd);
  cmd->callback([a] { run_evaluate(*a); });
}

void add_reproduce_command(CLI::App& app) {
  auto a = std::make_shared<ReproduceArgs>();
  auto* cmd = app.add_subcommand(
      "reproduce", "Run the paper's experiments (arena, park, dense, ablation) and write a report");
  cmd->add_flag("--quick", a->quick, "Reduced distances: a few minutes");
  cmd->add_option("--out", a->out, "Output directory")->capture_default_str();
  cmd->add_option("--seed", a->seed, "Seed")->capture_default_str();
  cmd->add_option("--threads", a->threads, "Rollouts in parallel")->capture_default_str();
  cmd->add_option("--experiments", a->experiments,
                  "Subset: arena, park, dense, features; or beyond (the extensions beyond the "
                  "paper, docs/beyond.md)")
      ->delimiter(',');
  a->learner.add_to(*cmd);
  cmd->callback([a] { run_reproduce(*a); });
}

}  // namespace forestpilot::app
