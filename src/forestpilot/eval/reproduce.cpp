#include "forestpilot/eval/reproduce.hpp"

#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <nlohmann/json.hpp>

#include "forestpilot/core/error.hpp"
#include "forestpilot/core/stopwatch.hpp"
#include "forestpilot/data/datasets.hpp"
#include "forestpilot/eval/report.hpp"
#include "forestpilot/learning/learner.hpp"
#include "forestpilot/pilots/pilot_factory.hpp"

namespace forestpilot {

namespace fs = std::filesystem;

ExperimentScale ExperimentScale::paper() {
  return {};
}

ExperimentScale ExperimentScale::quick() {
  ExperimentScale s;
  s.park_training_m = 240.0;
  s.park_test_m = 100.0;
  s.dense_training_m = 180.0;
  s.dense_test_m = 120.0;
  s.beyond_test_m = 120.0;
  s.beyond_test_lines = 4;
  s.flights_per_iteration = 2;
  // 8 x 4 windows: 1865 features, so that each ridge solve takes about a second, not twenty
  s.grid_x = 8;
  s.grid_y = 4;
  return s;
}

Validity ExperimentScale::is_valid() const {
  if (arena_test_rounds < 1) return Invalid{"arena_test_rounds", "must be at least 1"};
  if (!(park_training_m > 0)) return Invalid{"park_training_m", "must be positive"};
  if (!(park_test_m > 0)) return Invalid{"park_test_m", "must be positive"};
  if (!(dense_training_m > 0)) return Invalid{"dense_training_m", "must be positive"};
  if (!(dense_test_m > 0)) return Invalid{"dense_test_m", "must be positive"};
  if (!(beyond_test_m > 0)) return Invalid{"beyond_test_m", "must be positive"};
  if (beyond_test_lines < 1) return Invalid{"beyond_test_lines", "must be at least 1"};
  if (flights_per_iteration < 1) return Invalid{"flights_per_iteration", "must be at least 1"};
  if (grid_x < 1) return Invalid{"grid_x", "must be at least 1"};
  if (grid_y < 1) return Invalid{"grid_y", "must be at least 1"};
  return {};
}

Validity ReproduceOptions::is_valid() const {
  if (out_dir.empty()) return Invalid{"out_dir", "must be given"};
  if (scale)
    if (const Validity v = scale->is_valid(); !v) return v.within("scale");
  const std::pair<const char*, const std::string*> named[] = {
      {"worlds.arena", &worlds.arena},
      {"worlds.park", &worlds.park},
      {"worlds.park_test", &worlds.park_test},
      {"worlds.dense", &worlds.dense}};
  for (const auto& [field, w] : named)
    if (w->empty()) return Invalid{field, "must be named (a preset or a .yaml file)"};
  if (threads < 1) return Invalid{"threads", "must be at least 1"};
  for (const auto& e : experiments)
    if (e != "arena" && e != "park" && e != "dense" && e != "features" && e != "beyond")
      return Invalid{"experiments", "has an unknown experiment '" + e +
                                        "'; use arena, park, dense, features or beyond"};
  return {};
}

namespace {

void save_json(const fs::path& path, const nlohmann::json& j) {
  std::ofstream out(path);
  out << j.dump(2) << "\n";
  if (!out) throw Error(path.string() + ": cannot write; check the disk");
}

ExperimentResult run_experiment(const std::string& name, const std::string& world_name,
                                const std::string& second_world, double training_m, double test_m,
                                const ReproduceOptions& options, const ExperimentScale& scale,
                                const std::function<void(std::string_view)>& progress) {
  ExperimentResult ex;
  ex.name = name;
  ex.world = world_name;
  ex.second_world = second_world;
  const fs::path dir = fs::path(options.out_dir) / name;
  fs::create_directories(dir);
  const sim::World world = sim::World::load(world_name, options.seed);
  if ((name == "arena") != world.params().arena)
    throw Error(name + ": world '" + world_name + "' " +
                (world.params().arena ? "is an arena" : "is not an arena (arena: true)"));
  ex.speed_mps = world.params().vehicle.forward_speed_mps;
  const Team& team = options.team ? *options.team : solo_team();
  auto say = [&](const std::string& line) {
    if (progress && team.leader()) progress(name + ": " + line);
  };

  // DAgger, then behaviour cloning with as many labelled frames
  DaggerOptions d;
  d.world = world_name;
  d.seed = options.seed;
  d.iterations = 3;
  d.distance_per_iteration_m = training_m / 3.0;
  d.flights_per_iteration = scale.flights_per_iteration;
  d.threads = options.threads;
  d.rollout.features.grid_x = scale.grid_x;
  d.rollout.features.grid_y = scale.grid_y;
  d.out_dir = (dir / "dagger").string();
  d.team = options.team;
  d.learner = options.learner;
  d.resume = fs::exists(dir / "dagger" / "state.json");
  ex.dagger = run_dagger(d, [&](std::string_view l) { say(std::string(l)); });
  if (!ex.dagger.pending.empty()) throw Error(name + ": " + ex.dagger.pending);
  DaggerOptions bc = d;
  bc.out_dir = (dir / "cloning").string();
  bc.resume = false;
  if (team.leader()) fs::remove_all(bc.out_dir);
  team.barrier();
  ex.cloning = run_behaviour_cloning(bc, ex.dagger.labelled_frames,
                                     [&](std::string_view l) { say(std::string(l)); });

  // the test lines: every DAgger policy, then cloning and the baselines
  EvaluationOptions eo;
  eo.rollout.features = d.rollout.features;
  eo.rollout.teacher = d.rollout.teacher;
  eo.threads = options.threads;
  eo.team = options.team;
  // the test seeds: the run's, and in the arena one more per extra pass over the scenarios
  eo.seeds = {options.seed};
  if (world.params().arena)
    for (int k = 1; k < scale.arena_test_rounds; ++k)
      eo.seeds.push_back(options.seed + static_cast<std::uint64_t>(k));
  eo.flights_per_seed = world.params().arena ? 1 : scale.flights_per_iteration;
  // the arena flies its scenarios to their goals: the distance is theirs
  eo.distance_m = world.params().arena ? 1.0 : test_m;  // in each test world
  auto policy = [](const std::string& path, const std::string& pilot) {
    return policy_pilot_factory(load_policy(path), false, pilot);
  };
  auto log = [&](std::string_view l) { say(std::string(l)); };
  for (const auto& it : ex.dagger.iterations)
    ex.per_iteration.push_back(evaluate(world, policy(it.model_path, "dagger"),
                                        "dagger-" + std::to_string(it.iteration), eo, log));
  auto pilots_on = [&](const sim::World& w, bool training_world) {
    std::vector<EvaluationResult> r;
    if (training_world) {
      // the returned policy flew these very lines above: the same flights, no need to fly again
      r.push_back(ex.per_iteration[ex.dagger.best_policy - 1]);
      r.back().pilot = "dagger";
    } else {
      r.push_back(evaluate(w, policy(ex.dagger.best_model_path, "dagger"), "dagger", eo, log));
    }
    r.push_back(evaluate(w, policy(ex.cloning.best_model_path, "cloning"), "cloning", eo, log));
    r.push_back(evaluate(w, {}, "expert", eo, log));  // an empty factory: the expert flies
    for (const auto& baseline : baseline_names())
      r.push_back(evaluate(w, baseline_pilot_factory(baseline), baseline, eo, log));
    return r;
  };
  ex.test = pilots_on(world, true);
  if (!second_world.empty())
    ex.test_second = pilots_on(sim::World::load(second_world, options.seed), false);

  nlohmann::json j = {{"format", "forestpilot-experiment-evaluation"},
                      {"version", 1},
                      {"experiment", name},
                      {"world", world_name}};
  for (const auto& r : ex.per_iteration) j["per_iteration"].push_back(r.to_json());
  for (const auto& r : ex.test) j["test"].push_back(r.to_json());
  for (const auto& r : ex.test_second) j["test_" + second_world].push_back(r.to_json());
  if (team.leader()) save_json(dir / "evaluation.json", j);
  say("\n" + metrics_table(ex.test));
  return ex;
}

}  // namespace

namespace {

// A dataset with one group's features held at 0 (so their weights are 0): the ablation's data.
class WithoutGroup : public Dataset {
 public:
  WithoutGroup(const Dataset& data, int group) : data_(data), x_(data.layout().dim()) {
    const auto g = data.layout().group_of_features();
    for (int i = 0; i < data.layout().dim(); ++i)
      if (g[i] == group) zero_.push_back(i);
  }
  const FeatureLayout& layout() const override { return data_.layout(); }
  std::optional<CameraSpec> camera() const override { return data_.camera(); }
  std::vector<FlightInfo> flights() const override { return data_.flights(); }
  std::vector<std::string> sources() const override { return data_.sources(); }
  std::vector<int> iterations() const override { return data_.iterations(); }
  void for_each(const Visit& visit) const override {
    for_each_in(0, std::numeric_limits<int>::max(), visit);
  }
  void for_each_in(int first, int last, const Visit& visit) const override {
    data_.for_each_in(first, last, [&](int flight, std::span<const float> features, double label) {
      std::copy(features.begin(), features.end(), x_.begin());
      for (int i : zero_) x_[i] = 0.0f;
      visit(flight, x_, label);
    });
  }

 private:
  const Dataset& data_;
  std::vector<int> zero_;
  mutable std::vector<float> x_;  // one sample at a time
};

}  // namespace

std::vector<AblationRow> feature_ablation(const std::vector<std::string>& recordings,
                                          const std::function<void(std::string_view)>& progress,
                                          const Team& team) {
  if (recordings.empty()) throw Error("feature ablation: no recordings");
  const RecordingDataset data(recordings, SampleFilter{});
  std::vector<AblationRow> rows;
  TrainerOptions to;  // the full model chooses lambda; the ablations use the same one
  for (const std::string removed : {"none", "radon", "structure_tensor", "laws", "flow"}) {
    const int group = data.layout().find_group(removed);
    if (removed != "none" && group < 0) continue;
    // on a team every rank adds its share of the flights; rank 0 solves (the lambda it fixes for
    // the next fits changes nothing in the other ranks' part)
    const std::optional<TrainingResult> fitted =
        group < 0 ? RidgeLearner(to).fit_model(data, {}, team)
                  : RidgeLearner(to).fit_model(WithoutGroup(data, group), {}, team);
    if (!fitted) continue;
    const TrainingResult& result = *fitted;
    if (!to.lambda) to.lambda = result.summary.lambda;
    AblationRow row;
    row.removed = removed;
    row.heldout_mse = result.summary.heldout_mse;
    rows.push_back(row);
    if (progress && team.leader())
      progress("ablation: without " + removed + ": held-out MSE " +
               std::to_string(row.heldout_mse));
  }
  for (auto& row : rows) row.change = row.heldout_mse / rows.front().heldout_mse - 1.0;
  return rows;
}

ReproduceResult reproduce(const ReproduceOptions& options,
                          const std::function<void(std::string_view)>& progress) {
  if (const Validity v = options.is_valid(); !v) throw Error("reproduce options: " + v.message());
  Stopwatch watch;
  ReproduceResult result;
  result.options = options;
  result.scale = options.scale   ? *options.scale
                 : options.quick ? ExperimentScale::quick()
                                 : ExperimentScale::paper();
  const auto& s = result.scale;
  const Team& team = options.team ? *options.team : solo_team();
  fs::create_directories(options.out_dir);
  auto wants = [&](const std::string& e) {
    return std::find(options.experiments.begin(), options.experiments.end(), e) !=
           options.experiments.end();
  };
  const ExperimentWorlds& w = options.worlds;
  if (wants("arena") || wants("features"))
    result.experiments.push_back(
        run_experiment("arena", w.arena, "", 30.0, 0.0, options, s, progress));
  if (wants("park"))
    result.experiments.push_back(run_experiment("park", w.park, w.park_test, s.park_training_m,
                                                s.park_test_m, options, s, progress));
  if (wants("dense"))
    result.experiments.push_back(run_experiment("dense", w.dense, "", s.dense_training_m,
                                                s.dense_test_m, options, s, progress));
  if (wants("features")) {
    const fs::path dagger = fs::path(options.out_dir) / "arena" / "dagger";
    std::vector<std::string> dbs;
    for (int it = 1; it <= 3; ++it)
      dbs.push_back((dagger / ("iteration-" + std::to_string(it) + ".db")).string());
    result.ablation = feature_ablation(dbs, progress, team);
    result.ablation_data = "the arena's three DAgger iterations, lambda of the full model";
  }
  if (wants("beyond")) {
    BeyondOptions& b = result.beyond_options;
    b.world = w.dense;
    b.seed = options.seed;
    b.training_m = s.dense_training_m;
    b.flights_per_iteration = s.flights_per_iteration;
    b.test_m = s.beyond_test_m;
    b.test_lines = s.beyond_test_lines;
    b.grid_x = s.grid_x;
    b.grid_y = s.grid_y;
    b.threads = options.threads;
    b.out_dir = options.out_dir;
    b.team = options.team;
    result.beyond = run_beyond(b, progress);
  }
  result.seconds = watch.elapsed();
  if (team.leader()) write_report(result, options.out_dir, progress);
  return result;
}

}  // namespace forestpilot
