#include "forestpilot/eval/reproduce.hpp"

#include <cmath>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>

#include "forestpilot/core/error.hpp"
#include "forestpilot/core/stopwatch.hpp"
#include "forestpilot/data/recording.hpp"
#include "forestpilot/eval/report.hpp"
#include "forestpilot/learning/trainer.hpp"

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
  s.flights_per_iteration = 2;
  // 8 x 4 windows: 1865 features, so that each ridge solve takes about a second, not twenty
  s.grid_x = 8;
  s.grid_y = 4;
  return s;
}

bool ReproduceOptions::is_valid(std::string* error) const {
  auto fail = [&](const std::string& m) {
    if (error) *error = m;
    return false;
  };
  if (out_dir.empty()) return fail("out_dir must be given");
  if (threads < 1) return fail("threads must be at least 1");
  for (const auto& e : experiments)
    if (e != "arena" && e != "park" && e != "dense" && e != "features")
      return fail("unknown experiment '" + e + "'; use arena, park, dense or features");
  return true;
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
  ex.speed_mps = world.params().vehicle.forward_speed_mps;
  auto say = [&](const std::string& line) {
    if (progress) progress(name + ": " + line);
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
  d.resume = fs::exists(dir / "dagger" / "state.json");
  ex.dagger = run_dagger(d, [&](std::string_view l) { say(std::string(l)); });
  DaggerOptions bc = d;
  bc.out_dir = (dir / "cloning").string();
  bc.resume = false;
  fs::remove_all(bc.out_dir);
  ex.cloning = run_behaviour_cloning(bc, ex.dagger.labelled_frames,
                                     [&](std::string_view l) { say(std::string(l)); });

  // the test lines: every DAgger policy, then cloning and the baselines
  EvaluationOptions eo;
  eo.rollout.features = d.rollout.features;
  eo.rollout.expert = d.rollout.expert;
  eo.threads = options.threads;
  eo.seeds = {options.seed};
  eo.flights_per_seed = world.params().arena ? 1 : scale.flights_per_iteration;
  // the arena flies its scenarios to their goals: the distance is theirs
  eo.distance_m = world.params().arena ? 1.0 : test_m;  // in each test world
  auto load = [](const std::string& path) {
    return std::make_shared<const LinearModel>(LinearModel::load(path));
  };
  auto log = [&](std::string_view l) { say(std::string(l)); };
  for (const auto& it : ex.dagger.iterations)
    ex.per_iteration.push_back(evaluate(world, Controller::policy, load(it.model_path),
                                        "dagger-" + std::to_string(it.iteration), eo, log));
  auto pilots_on = [&](const sim::World& w, bool training_world) {
    std::vector<EvaluationResult> r;
    if (training_world) {
      // the returned policy flew these very lines above: the same flights, no need to fly again
      r.push_back(ex.per_iteration[ex.dagger.best_policy - 1]);
      r.back().pilot = "dagger";
    } else {
      r.push_back(
          evaluate(w, Controller::policy, load(ex.dagger.best_model_path), "dagger", eo, log));
    }
    r.push_back(
        evaluate(w, Controller::policy, load(ex.cloning.best_model_path), "cloning", eo, log));
    r.push_back(evaluate(w, Controller::expert, nullptr, "expert", eo, log));
    r.push_back(evaluate(w, Controller::flow_balance, nullptr, "flow-balance", eo, log));
    r.push_back(evaluate(w, Controller::straight, nullptr, "straight", eo, log));
    return r;
  };
  ex.test = pilots_on(world, true);
  if (!second_world.empty())
    ex.test_second = pilots_on(sim::World::load(second_world, options.seed), false);

  nlohmann::json j = {{"experiment", name}, {"world", world_name}};
  for (const auto& r : ex.per_iteration) j["per_iteration"].push_back(r.to_json());
  for (const auto& r : ex.test) j["test"].push_back(r.to_json());
  for (const auto& r : ex.test_second) j["test_" + second_world].push_back(r.to_json());
  save_json(dir / "evaluation.json", j);
  say("\n" + metrics_table(ex.test));
  return ex;
}

}  // namespace

std::vector<AblationRow> feature_ablation(const std::vector<std::string>& recordings,
                                          const std::function<void(std::string_view)>& progress) {
  if (recordings.empty()) throw Error("feature ablation: no recordings");
  std::vector<std::unique_ptr<RecordingReader>> readers;
  for (const auto& p : recordings) readers.push_back(std::make_unique<RecordingReader>(p));
  const FeatureLayout layout = readers.front()->layout();
  std::vector<FlightInfo> flights;
  std::vector<std::pair<std::size_t, std::int64_t>> keys;  // (reader, flight id)
  for (std::size_t r = 0; r < readers.size(); ++r)
    for (const auto& f : readers[r]->flights()) {
      flights.push_back({recordings[r] + "#" + std::to_string(f.flight_id), f.samples});
      keys.emplace_back(r, f.flight_id);
    }

  std::vector<AblationRow> rows;
  TrainerOptions to;  // the full model chooses lambda; the ablations use the same one
  for (const std::string removed : {"none", "radon", "structure_tensor", "laws", "flow"}) {
    const int group = layout.find_group(removed);
    if (removed != "none" && group < 0) continue;
    std::vector<int> zero;  // feature indices held constant
    if (group >= 0) {
      const auto g = layout.group_of_features();
      for (int i = 0; i < layout.dim(); ++i)
        if (g[i] == group) zero.push_back(i);
    }
    RidgeTrainer trainer(layout, flights, to);
    std::vector<float> x(layout.dim());
    for (std::size_t r = 0; r < readers.size(); ++r)
      readers[r]->for_each_sample({}, [&](const Sample& s) {
        std::copy(s.features.begin(), s.features.end(), x.begin());
        for (int i : zero) x[i] = 0.0f;
        int index = 0;
        while (keys[index] != std::pair(r, s.flight_id)) ++index;
        trainer.add(index, x, s.label);
      });
    const TrainingResult result = trainer.finish();
    if (!to.lambda) to.lambda = result.summary.lambda;
    AblationRow row;
    row.removed = removed;
    row.heldout_mse = result.summary.heldout_mse;
    rows.push_back(row);
    if (progress)
      progress("ablation: without " + removed + ": held-out MSE " +
               std::to_string(row.heldout_mse));
  }
  for (auto& row : rows) row.change = row.heldout_mse / rows.front().heldout_mse - 1.0;
  return rows;
}

ReproduceResult reproduce(const ReproduceOptions& options,
                          const std::function<void(std::string_view)>& progress) {
  std::string error;
  if (!options.is_valid(&error)) throw Error("reproduce options: " + error);
  Stopwatch watch;
  ReproduceResult result;
  result.options = options;
  result.scale = options.quick ? ExperimentScale::quick() : ExperimentScale::paper();
  const auto& s = result.scale;
  fs::create_directories(options.out_dir);
  auto wants = [&](const std::string& e) {
    return std::find(options.experiments.begin(), options.experiments.end(), e) !=
           options.experiments.end();
  };
  if (wants("arena") || wants("features"))
    result.experiments.push_back(
        run_experiment("arena", "arena", "", 30.0, 0.0, options, s, progress));
  if (wants("park"))
    result.experiments.push_back(run_experiment("park", "park", "park-test", s.park_training_m,
                                                s.park_test_m, options, s, progress));
  if (wants("dense"))
    result.experiments.push_back(run_experiment("dense", "dense", "", s.dense_training_m,
                                                s.dense_test_m, options, s, progress));
  if (wants("features")) {
    const fs::path dagger = fs::path(options.out_dir) / "arena" / "dagger";
    std::vector<std::string> dbs;
    for (int it = 1; it <= 3; ++it)
      dbs.push_back((dagger / ("iteration-" + std::to_string(it) + ".db")).string());
    result.ablation = feature_ablation(dbs, progress);
    result.ablation_data = "the arena's three DAgger iterations, lambda of the full model";
  }
  result.seconds = watch.elapsed();
  write_report(result, options.out_dir, progress);
  return result;
}

}  // namespace forestpilot
