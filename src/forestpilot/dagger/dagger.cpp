#include "forestpilot/dagger/dagger.hpp"

#include <cmath>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "forestpilot/core/error.hpp"
#include "forestpilot/core/stopwatch.hpp"
#include "forestpilot/data/datasets.hpp"

namespace forestpilot {

namespace fs = std::filesystem;

namespace {

// Training area: start lines 100 m apart across the forest, one block of lines per iteration.
constexpr double kLineSpacing_m = 100.0;
constexpr double kValidationOffset_m = -40000.0;

std::string iteration_db(const std::string& dir, int n) {
  return (fs::path(dir) / ("iteration-" + std::to_string(n) + ".db")).string();
}
std::string policy_path(const std::string& dir, int n) {
  return (fs::path(dir) / ("policy-" + std::to_string(n) + ".json")).string();
}

void remove_db(const std::string& path) {
  for (const char* suffix : {"", "-wal", "-shm"}) fs::remove(path + suffix);
}

nlohmann::json expert_json(const ExpertOptions& e) {
  return {{"horizon_s", e.horizon_s},
          {"switch_s", e.switch_s},
          {"step_s", e.step_s},
          {"command_levels", e.command_levels},
          {"knowledge", to_string(e.knowledge)},
          {"memory_s", e.memory_s},
          {"view_range_m", e.view_range_m},
          {"safety_margin_m", e.safety_margin_m},
          {"room_distance_m", e.room_distance_m},
          {"weights", {e.w_clearance, e.w_room, e.w_deviation, e.w_effort, e.w_smoothness}},
          {"blend_temperature", e.blend_temperature},
          {"takeover", {e.takeover_lookahead_s, e.takeover_margin_m}},
          {"imperfections", {e.reaction_delay_s, e.noise_stddev, e.overcorrection_gain}}};
}

// The options that must match for a resume.
nlohmann::json fingerprint(const DaggerOptions& o) {
  return {{"world", o.world},
          {"seed", o.seed},
          {"distance_per_iteration_m", o.distance_per_iteration_m},
          {"flights_per_iteration", o.flights_per_iteration},
          {"beta", o.beta},
          {"lambda", o.lambda ? nlohmann::json(*o.lambda) : nlohmann::json()},
          {"layout", o.rollout.features.layout().to_json()},
          {"flow", to_string(o.rollout.features.flow_method)},
          {"expert", expert_json(o.rollout.expert)},
          {"safety_takeover", o.rollout.safety_takeover}};
}

nlohmann::json to_json(const IterationSummary& s) {
  return {
      {"iteration", s.iteration},
      {"pilot", s.pilot},
      {"flights", s.flights},
      {"distance_m", s.distance_m},
      {"collisions", s.collisions},
      {"interventions", s.interventions},
      {"flights_with_intervention", s.flights_with_intervention},
      {"frames", s.frames},
      {"imitation_mse",
       std::isnan(s.imitation_mse) ? nlohmann::json() : nlohmann::json(s.imitation_mse)},
      {"seconds", s.seconds},
      {"model", s.model_path},
      {"lambda", s.training.lambda},
      {"heldout_mse", std::isnan(s.training.heldout_mse) ? nlohmann::json()
                                                         : nlohmann::json(s.training.heldout_mse)},
      {"samples", s.training.samples}};
}

IterationSummary iteration_from_json(const nlohmann::json& j) {
  IterationSummary s;
  s.iteration = j.at("iteration");
  s.pilot = j.at("pilot");
  s.flights = j.at("flights");
  s.distance_m = j.at("distance_m");
  s.collisions = j.at("collisions");
  s.interventions = j.at("interventions");
  s.flights_with_intervention = j.at("flights_with_intervention");
  s.frames = j.at("frames");
  s.imitation_mse =
      j.at("imitation_mse").is_null() ? std::nan("") : j.at("imitation_mse").get<double>();
  s.seconds = j.at("seconds");
  s.model_path = j.at("model");
  s.training.lambda = j.at("lambda");
  s.training.heldout_mse =
      j.at("heldout_mse").is_null() ? std::nan("") : j.at("heldout_mse").get<double>();
  s.training.samples = j.at("samples");
  return s;
}

void write_state(const std::string& dir, const nlohmann::json& state) {
  const auto path = fs::path(dir) / "state.json";
  const auto tmp = fs::path(dir) / "state.json.tmp";
  {
    std::ofstream out(tmp);
    out << state.dump(2) << "\n";
    if (!out) throw Error(tmp.string() + ": cannot write the run state; check the disk");
  }
  fs::rename(tmp, path);  // atomic: a crash leaves the old state or the new one
}

// Sums of a set of flights.
void add_results(IterationSummary& s, const std::vector<FlightResult>& results) {
  double sse = 0.0;
  std::int64_t labelled = 0;
  for (const auto& r : results) {
    ++s.flights;
    s.distance_m += r.distance_m;
    s.collisions += static_cast<int>(r.collisions.size());
    s.interventions += r.interventions;
    s.flights_with_intervention += r.interventions > 0 ? 1 : 0;
    s.frames += r.steps;
    sse += r.imitation_sse;
    labelled += r.labelled;
  }
  s.imitation_mse = labelled > 0 ? sse / static_cast<double>(labelled) : std::nan("");
}

std::string fmt(double v, int precision = 1) {
  if (std::isnan(v)) return "-";
  std::ostringstream os;
  os.setf(std::ios::fixed);
  os.precision(precision);
  os << v;
  return os.str();
}

// Flies `specs` into a fresh recording `db` (complete only once renamed from .partial).
std::vector<FlightResult> fly_and_record(const sim::World& world,
                                         const std::vector<RolloutSpec>& specs,
                                         const DaggerOptions& options, double beta,
                                         const std::string& db, const ProgressFn& progress,
                                         const std::string& what) {
  const std::string partial = db + ".partial";
  remove_db(partial);
  remove_db(db);
  RolloutOptions ro = options.rollout;
  ro.beta = beta;
  std::vector<FlightResult> results;
  {
    Recorder recorder(partial, options.rollout.features.layout(),
                      {world.params().name, options.seed});
    std::mutex mutex;
    std::size_t done = 0;
    results = run_rollouts(
        world, specs, ro, options.threads, {&recorder, &mutex}, {}, [&](const FlightResult& r) {
          ++done;
          if (progress)
            progress(what + ": flight " + std::to_string(done) + "/" +
                     std::to_string(specs.size()) + " done, " + fmt(r.distance_m) + " m, " +
                     std::to_string(r.collisions.size()) + " collisions, " +
                     std::to_string(r.interventions) + " interventions");
        });
  }
  // the recording is complete: a resumed run may use it from here on (its WAL, if SQLite left
  // one, moves with it)
  for (const char* suffix : {"-wal", "-shm", ""})
    if (fs::exists(partial + suffix)) fs::rename(partial + suffix, db + suffix);
  return results;
}

// Trains on `dbs`; `near` (> 0) narrows the lambda search to around it.
TrainingResult train(const std::vector<std::string>& dbs, const DaggerOptions& options,
                     const ProgressFn& progress, double near = 0.0) {
  TrainerOptions to;
  to.lambda = options.lambda;
  if (near > 0) to.lambda_near = near;
  return train_on_recordings(dbs, SampleFilter{}, to, progress);
}

}  // namespace

bool DaggerOptions::is_valid(std::string* error) const {
  auto fail = [&](const std::string& m) {
    if (error) *error = m;
    return false;
  };
  if (iterations < 1) return fail("iterations must be at least 1");
  if (!(distance_per_iteration_m > 0)) return fail("distance_per_iteration_m must be positive");
  if (flights_per_iteration < 1) return fail("flights_per_iteration must be at least 1");
  if (validation_distance_m < 0) return fail("validation_distance_m must be >= 0");
  for (double b : beta)
    if (!(b >= 0 && b <= 1)) return fail("every beta must be in [0, 1]");
  if (lambda && !(*lambda >= 0)) return fail("lambda must be >= 0");
  if (threads < 1) return fail("threads must be at least 1");
  if (out_dir.empty()) return fail("out_dir must be given");
  std::string why;
  if (!rollout.is_valid(&why)) return fail("rollout: " + why);
  return true;
}

std::vector<RolloutSpec> iteration_flights(const sim::World& world, const DaggerOptions& options,
                                           int iteration, double distance_m) {
  std::vector<RolloutSpec> specs;
  if (world.params().arena) {
    for (int s = 0; s < world.scenario_count(); ++s) {
      RolloutSpec spec;
      spec.flight_id = iteration * 1000 + s + 1;
      spec.iteration = iteration;
      spec.seed = derive_seed(options.seed, "flight", static_cast<std::uint64_t>(iteration),
                              static_cast<std::uint64_t>(s));
      spec.scenario = s;
      const auto& sc = world.scenario(s);
      spec.distance_m = std::hypot(sc.goal_x_m - sc.start_x_m, sc.goal_y_m - sc.start_y_m);
      // a flight that has not reached its goal in twice the time it needs has failed
      spec.max_time_s = 2.0 * spec.distance_m / world.params().vehicle.forward_speed_mps + 5.0;
      specs.push_back(spec);
    }
    return specs;
  }
  const int n = options.flights_per_iteration;
  for (int k = 0; k < n; ++k) {
    RolloutSpec spec;
    spec.flight_id = iteration * 1000 + k + 1;
    spec.iteration = iteration;
    spec.seed = derive_seed(options.seed, "flight", static_cast<std::uint64_t>(iteration),
                            static_cast<std::uint64_t>(k));
    spec.start_x_m = 0.0;
    spec.start_y_m = kLineSpacing_m * ((iteration - 1) * n + k);
    spec.distance_m = distance_m / n;
    specs.push_back(spec);
  }
  return specs;
}

namespace {

std::vector<RolloutSpec> validation_flights(const sim::World& world, const DaggerOptions& options,
                                            double distance_m) {
  DaggerOptions o = options;
  auto specs = iteration_flights(world, o, 1, distance_m);
  for (std::size_t k = 0; k < specs.size(); ++k) {
    specs[k].flight_id = 900000 + static_cast<std::int64_t>(k) + 1;
    specs[k].iteration = 0;
    specs[k].seed = derive_seed(options.seed, "validation", k);
    if (specs[k].scenario < 0) specs[k].start_y_m = kValidationOffset_m - kLineSpacing_m * k;
  }
  return specs;
}

}  // namespace

DaggerSummary run_dagger(const DaggerOptions& options, const ProgressFn& progress) {
  std::string error;
  if (!options.is_valid(&error)) throw Error("dagger options: " + error);
  Stopwatch total;
  fs::create_directories(options.out_dir);
  const auto state_path = fs::path(options.out_dir) / "state.json";

  // what an earlier run of this directory did
  nlohmann::json state = {{"format", "forestpilot-dagger-run"},
                          {"version", 1},
                          {"options", fingerprint(options)},
                          {"iterations", nlohmann::json::array()}};
  if (fs::exists(state_path)) {
    if (!options.resume)
      throw Error(options.out_dir +
                  " already holds a run (state.json); pass --resume to continue "
                  "it or choose another --out");
    std::ifstream in(state_path);
    nlohmann::json old;
    try {
      old = nlohmann::json::parse(in);
    } catch (const std::exception& e) {
      throw Error(state_path.string() + ": corrupt run state (" + e.what() +
                  "); remove the directory to start over");
    }
    if (old.value("options", nlohmann::json()) != state["options"])
      throw Error(options.out_dir +
                  ": --resume with other options than the run was started with (" +
                  old.value("options", nlohmann::json()).dump() + "); use the same options");
    state["iterations"] = old.value("iterations", nlohmann::json::array());
    if (old.contains("validation")) state["validation"] = old["validation"];
  }

  const sim::World world = sim::World::load(options.world, options.seed);
  DaggerSummary summary;
  std::vector<std::string> dbs;
  std::shared_ptr<const LinearModel> previous;
  for (int it = 1; it <= options.iterations; ++it) {
    dbs.push_back(iteration_db(options.out_dir, it));
    if (it <= static_cast<int>(state["iterations"].size())) {
      // done before: reuse its recording and policy
      IterationSummary s = iteration_from_json(state["iterations"][it - 1]);
      if (!fs::exists(dbs.back()) || !fs::exists(s.model_path))
        throw Error(options.out_dir + ": iteration " + std::to_string(it) +
                    " is recorded as done but its files are missing; remove the directory to "
                    "start over");
      previous = std::make_shared<const LinearModel>(LinearModel::load(s.model_path, nullptr));
      if (progress) progress("iteration " + std::to_string(it) + ": done before, resumed");
      summary.iterations.push_back(std::move(s));
      continue;
    }
    Stopwatch watch;
    IterationSummary s;
    s.iteration = it;
    auto specs = iteration_flights(world, options, it, options.distance_per_iteration_m);
    for (auto& spec : specs) {
      spec.controller = it == 1 ? Controller::expert : Controller::policy;
      spec.model = previous;
      spec.pilot_name = it == 1 ? "expert" : "policy-" + std::to_string(it - 1);
    }
    s.pilot = specs.front().pilot_name;
    const double beta =
        it >= 2 && it - 2 < static_cast<int>(options.beta.size()) ? options.beta[it - 2] : 0.0;
    const std::string what = "iteration " + std::to_string(it) + "/" +
                             std::to_string(options.iterations) + " (" + s.pilot + " flies)";
    s.results = fly_and_record(world, specs, options, beta, dbs.back(), progress, what);
    add_results(s, s.results);

    // aggregate everything so far and train pi_it
    // the first iteration searches the whole lambda grid, later ones near the last choice
    const double near =
        summary.iterations.empty() ? 0.0 : summary.iterations.back().training.lambda;
    const TrainingResult trained = train(dbs, options, progress, near);
    s.training = trained.summary;
    s.model_path = policy_path(options.out_dir, it);
    trained.model.save(s.model_path);
    previous = std::make_shared<const LinearModel>(trained.model);
    s.seconds = watch.elapsed();
    if (progress)
      progress(what + ": " + fmt(s.distance_m) + " m, " + std::to_string(s.collisions) +
               " collisions, " + std::to_string(s.interventions) + " interventions; trained " +
               s.model_path + " on " + std::to_string(s.training.samples) + " frames (lambda " +
               fmt(s.training.lambda, 3) + ")");
    state["iterations"].push_back(to_json(s));
    write_state(options.out_dir, state);
    summary.iterations.push_back(std::move(s));
  }

  // every policy on flights it flew itself: pi_n on iteration n + 1, the last on validation
  for (int n = 1; n <= options.iterations; ++n) {
    if (n < options.iterations) {
      summary.policy_scores.push_back(summary.iterations[n].imitation_mse);
      continue;
    }
    // flown before for this very policy (a resume that adds no iteration)
    const auto cached = state.value("validation", nlohmann::json());
    if (cached.is_object() && cached.value("policy", 0) == n && cached.contains("iteration") &&
        cached["imitation_mse"].is_number()) {
      summary.validation = iteration_from_json(cached);
      summary.policy_scores.push_back(summary.validation.imitation_mse);
      continue;
    }
    const double distance = options.validation_distance_m > 0
                                ? options.validation_distance_m
                                : options.distance_per_iteration_m / 2;
    auto specs = validation_flights(world, options, distance);
    for (auto& spec : specs) {
      spec.controller = Controller::policy;
      spec.model = previous;
      spec.pilot_name = "policy-" + std::to_string(n);
    }
    const auto results = fly_and_record(world, specs, options, 0.0,
                                        (fs::path(options.out_dir) / "validation.db").string(),
                                        progress, "validation of policy-" + std::to_string(n));
    IterationSummary v;
    v.iteration = n;
    v.pilot = "policy-" + std::to_string(n);
    add_results(v, results);
    summary.policy_scores.push_back(v.imitation_mse);
    state["validation"] = to_json(v);
    state["validation"]["policy"] = n;
    summary.validation = std::move(v);
    write_state(options.out_dir, state);
  }
  summary.best_policy = 1;
  for (int n = 1; n <= static_cast<int>(summary.policy_scores.size()); ++n)
    if (summary.policy_scores[n - 1] < summary.policy_scores[summary.best_policy - 1])
      summary.best_policy = n;
  summary.best_model_path = summary.iterations[summary.best_policy - 1].model_path;
  summary.labelled_frames = summary.iterations.back().training.samples;
  summary.seconds = total.elapsed();
  return summary;
}

DaggerSummary run_behaviour_cloning(const DaggerOptions& options, std::int64_t frames,
                                    const ProgressFn& progress) {
  std::string error;
  if (!options.is_valid(&error)) throw Error("behaviour cloning options: " + error);
  if (frames < 1) throw Error("behaviour cloning needs a positive number of frames");
  Stopwatch total;
  fs::create_directories(options.out_dir);
  const sim::World world = sim::World::load(options.world, options.seed);
  const auto& p = world.params();

  // the expert flies the routes DAgger's iterations fly, for as many frames as DAgger labelled
  std::vector<RolloutSpec> specs;
  if (p.arena) {
    // the scenarios once per DAgger iteration, as DAgger flies them
    for (int it = 1; it <= options.iterations; ++it)
      for (auto spec : iteration_flights(world, options, it, 0.0)) specs.push_back(spec);
  } else {
    const double distance =
        static_cast<double>(frames) / p.control_rate_hz * p.vehicle.forward_speed_mps;
    const int rounds = options.iterations;
    for (int it = 1; it <= rounds; ++it)
      for (auto spec : iteration_flights(world, options, it, distance / rounds))
        specs.push_back(spec);
  }
  for (auto& spec : specs) {
    spec.controller = Controller::expert;
    spec.iteration = 1;
    spec.pilot_name = "expert";
  }
  IterationSummary s;
  s.iteration = 1;
  s.pilot = "expert";
  const std::string db = iteration_db(options.out_dir, 1);
  s.results = fly_and_record(world, specs, options, 0.0, db, progress, "behaviour cloning");
  add_results(s, s.results);
  const TrainingResult trained = train({db}, options, progress);
  s.training = trained.summary;
  s.model_path = policy_path(options.out_dir, 1);
  trained.model.save(s.model_path);
  s.seconds = total.elapsed();

  DaggerSummary summary;
  summary.iterations.push_back(std::move(s));
  summary.best_policy = 1;
  summary.best_model_path = summary.iterations[0].model_path;
  summary.labelled_frames = summary.iterations[0].training.samples;
  summary.seconds = total.elapsed();
  return summary;
}

std::string DaggerSummary::brief() const {
  std::ostringstream os;
  os << "iteration  pilot       flights  distance_m  collisions  m/collision  interventions  "
        "imitation_mse  policy_score\n";
  for (std::size_t i = 0; i < iterations.size(); ++i) {
    const auto& s = iterations[i];
    const double per = s.collisions > 0 ? s.distance_m / s.collisions : std::nan("");
    char line[256];
    std::snprintf(line, sizeof(line), "%9d  %-10s  %7d  %10.1f  %10d  %11s  %13lld  %13s  %12s\n",
                  s.iteration, s.pilot.c_str(), s.flights, s.distance_m, s.collisions,
                  s.collisions > 0 ? fmt(per).c_str() : "none",
                  static_cast<long long>(s.interventions), fmt(s.imitation_mse, 4).c_str(),
                  i < policy_scores.size() ? fmt(policy_scores[i], 4).c_str() : "-");
    os << line;
  }
  os << "best policy: policy-" << best_policy << " (" << best_model_path << "), " << labelled_frames
     << " labelled frames, " << fmt(seconds) << " s\n";
  return os.str();
}

}  // namespace forestpilot
