#include "forestpilot/dagger/dagger.hpp"

#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "forestpilot/core/error.hpp"
#include "forestpilot/core/stopwatch.hpp"
#include "forestpilot/dagger/lines.hpp"
#include "forestpilot/dagger/teachers.hpp"
#include "forestpilot/data/datasets.hpp"

namespace forestpilot {

namespace fs = std::filesystem;

std::string iteration_recording(const std::string& out_dir, int iteration) {
  return (fs::path(out_dir) / ("iteration-" + std::to_string(iteration) + ".db")).string();
}

std::string validation_recording(const std::string& out_dir) {
  return (fs::path(out_dir) / "validation.db").string();
}

namespace {

// policy-N with the extension of the run's learner's files (.json; .pt for a TorchScript archive)
std::string policy_path(const DaggerOptions& options, int n) {
  const std::string extension = options.learner ? options.learner->policy_extension() : ".json";
  return (fs::path(options.out_dir) / ("policy-" + std::to_string(n) + extension)).string();
}

const Team& team_of(const DaggerOptions& options) {
  return options.team ? *options.team : solo_team();
}

// The version of state.json this forestpilot writes. Version 2 (forestpilot 0.x up to the
// teacher registry) named the simulated expert's settings in "options"."expert", its weights,
// takeover and imperfections as arrays; it is read and upgraded (upgrade_state_v2).
constexpr int kStateVersion = 3;

// The options that must match for a resume.
nlohmann::json fingerprint(const DaggerOptions& o) {
  nlohmann::json j = {{"world", o.world},
                      {"seed", o.seed},
                      {"distance_per_iteration_m", o.distance_per_iteration_m},
                      {"validation_distance_m", o.validation_distance_m},
                      {"flights_per_iteration", o.flights_per_iteration},
                      {"beta", o.beta},
                      {"learner", o.learner->fingerprint()},
                      {"label_source", o.label_source},
                      {"label_fraction", o.label_fraction},
                      {"frames", to_string(o.recording.frames)},
                      {"layout", o.rollout.features.layout().to_json()},
                      {"flow", to_string(o.rollout.features.flow_method)},
                      {"teacher", rollout_teacher(o.rollout).fingerprint()},
                      {"safety_takeover", o.rollout.safety_takeover}};
  if (o.view.on()) j["view"] = {{"hfov_deg", o.view.hfov_deg}, {"views", o.view.views}};
  return j;
}

}  // namespace

void to_json(nlohmann::json& j, const IterationSummary& s) {
  j = {{"iteration", s.iteration},
       {"pilot", s.pilot},
       {"flights", s.flights},
       {"distance_m", s.distance_m},
       {"collisions", s.collisions},
       {"interventions", s.interventions},
       {"flights_with_intervention", s.flights_with_intervention},
       {"frames", s.frames},
       {"imitation_mse",
        std::isnan(s.imitation_mse) ? nlohmann::json() : nlohmann::json(s.imitation_mse)},
       {"seconds", s.seconds}};
}

void from_json(const nlohmann::json& j, IterationSummary& s) {
  s = IterationSummary{};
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
}

namespace {

nlohmann::json to_json(const IterationSummary& s) {
  return s;
}
IterationSummary iteration_from_json(const nlohmann::json& j) {
  return j.get<IterationSummary>();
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

// Flies `specs` into a fresh recording `db` (each file complete only once renamed from .partial).
// On a team each rank flies its share into its shard of `db`; the results of every flight, in
// order, are returned on rank 0 (the others get their own).
std::vector<FlightResult> fly_and_record(const sim::World& world,
                                         const std::vector<RolloutSpec>& all_specs,
                                         const DaggerOptions& options, double beta,
                                         const std::string& db, const ProgressFn& progress,
                                         const std::string& given_what) {
  const Team& team = team_of(options);
  if (team.leader()) remove_recording(db);  // whatever an interrupted attempt left
  team.barrier();
  const auto [first, last] = team.share(static_cast<int>(all_specs.size()));
  const std::vector<RolloutSpec> specs(all_specs.begin() + first, all_specs.begin() + last);
  const std::string file = team.size() == 1 ? db : recording_shard(db, team.rank(), team.size());
  const std::string what = team.size() == 1
                               ? given_what
                               : given_what + " (rank 0 of " + std::to_string(team.size()) + ", " +
                                     std::to_string(specs.size()) + " of " +
                                     std::to_string(all_specs.size()) + " flights)";
  const std::string partial = file + ".partial";
  RolloutOptions ro = options.rollout;
  ro.beta = beta;
  std::vector<FlightResult> results;
  {
    const CameraSpec camera = options.camera.value_or(world.params().camera.spec());
    Recorder recorder(partial, options.rollout.features.layout(),
                      {world.params().name, options.seed, camera}, options.recording);
    std::mutex mutex;
    std::size_t done = 0;
    const FlightRunner runner =
        options.runner ? options.runner
                       : FlightRunner([](const sim::World& w, const std::vector<RolloutSpec>& s,
                                         const RolloutOptions& o, int threads, SharedRecorder rec,
                                         const std::function<void(const FlightResult&)>& on_done) {
                           return run_rollouts(w, s, o, threads, rec, {}, on_done);
                         });
    results =
        runner(world, specs, ro, options.threads, {&recorder, &mutex}, [&](const FlightResult& r) {
          ++done;
          if (progress && team.leader())
            progress(what + ": flight " + std::to_string(done) + "/" +
                     std::to_string(specs.size()) + " done, " + fmt(r.distance_m) + " m, " +
                     std::to_string(r.collisions.size()) + " collisions, " +
                     std::to_string(r.interventions) + " interventions");
        });
  }
  // the recording is complete: a resumed run may use it from here on (its WAL, if SQLite left
  // one, moves with it)
  for (const char* suffix : {"-wal", "-shm", ""})
    if (fs::exists(partial + suffix)) fs::rename(partial + suffix, file + suffix);
  if (team.size() == 1) return results;
  nlohmann::json mine = nlohmann::json::array();
  for (const auto& r : results) mine.push_back(to_json(r));
  const std::vector<std::string> parts = team.gather(mine.dump());
  if (!team.leader()) return results;
  results.clear();
  for (const auto& part : parts)
    for (const auto& r : nlohmann::json::parse(part)) results.push_back(flight_result_from_json(r));
  return results;
}

// The train stage: the learner on the labelled frames of `dbs`, into `policy`.
FitSummary train(const std::vector<std::string>& dbs, const DaggerOptions& options,
                 const std::string& policy, const ProgressFn& progress) {
  SampleFilter filter;
  filter.label_source = options.label_source;
  const RecordingDataset data(dbs, filter);
  const Team& team = team_of(options);
  return options.learner->fit(data, policy, team.leader() ? progress : ProgressFn(), team);
}

// The label stage: how many of the frames of `db` (all its shards) have a label of the run's
// source.
LabelCoverage label_coverage(const std::string& db, const DaggerOptions& options) {
  LabelCoverage total;
  for (const auto& file : recording_files(db)) {
    const LabelCoverage c = RecordingReader(file).label_coverage(options.label_source);
    total.frames += c.frames;
    total.labelled += c.labelled;
  }
  return total;
}

// The directory of the run is one that every rank sees: rank 0 writes a token there, which every
// other rank must read back.
void check_shared_directory(const DaggerOptions& options) {
  const Team& team = team_of(options);
  if (team.size() == 1) return;
  const fs::path check = fs::path(options.out_dir) / ".ranks";
  std::string token;
  if (team.leader()) {
    token = std::to_string(std::chrono::steady_clock::now().time_since_epoch().count());
    std::ofstream(check) << token;
  }
  team.broadcast(token);
  team.barrier();
  std::string seen;
  std::ifstream(check) >> seen;
  if (seen != token)
    throw Error("rank " + std::to_string(team.rank()) + " of " + std::to_string(team.size()) +
                " does not see " + check.string() +
                " that rank 0 wrote: --out must be a directory every rank shares (a network "
                "filesystem on a cluster; docs/cluster.md)");
  team.barrier();
  if (team.leader()) fs::remove(check);
}

}  // namespace

Validity DaggerOptions::is_valid() const {
  if (iterations < 1) return Invalid{"iterations", "must be at least 1"};
  if (!(distance_per_iteration_m > 0))
    return Invalid{"distance_per_iteration_m", "must be positive"};
  if (flights_per_iteration < 1) return Invalid{"flights_per_iteration", "must be at least 1"};
  if (validation_distance_m < 0) return Invalid{"validation_distance_m", "must be >= 0"};
  for (double b : beta)
    if (!(b >= 0 && b <= 1)) return Invalid{"beta", "must be in [0, 1] (every iteration's)"};
  if (threads < 1) return Invalid{"threads", "must be at least 1"};
  if (out_dir.empty()) return Invalid{"out_dir", "must be given"};
  if (label_source.empty()) return Invalid{"label_source", "must not be empty"};
  if (!(label_fraction > 0 && label_fraction <= 1))
    return Invalid{"label_fraction", "must be in (0, 1]"};
  if (const Validity v = rollout.is_valid(); !v) return v.within("rollout");
  if (const Validity v = recording.is_valid(); !v) return v.within("recording");
  if (learner && learner->reads_frames() && recording.frames == FrameEncoding::none)
    return Invalid{"learner", learner->name() +
                                  " trains on the camera frames, which the recording must keep "
                                  "(--frames jpeg, the default, or png)"};
  if (team && team->size() > 1 && runner)
    return Invalid{"team", "must be one process when a drone flies: start the run without mpirun"};
  const Teacher& teacher = rollout_teacher(rollout);
  const bool labelled_while_flying =
      teacher.labels_online() && teacher.label_source() == label_source;
  if (team && team->size() > 1 && !labelled_while_flying)
    return Invalid{"team", "must be one process for labels of '" + label_source +
                               "', written after the flights (a person relabels in the studio): "
                               "start the run without mpirun"};
  return {};
}

RecorderOptions DaggerOptions::default_recording() {
  RecorderOptions r;
  r.frames = FrameEncoding::jpeg;
  r.jpeg_quality = 90;
  return r;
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
    spec.start_y_m = start_line_y(
        LineArea::training, static_cast<std::int64_t>(iteration - 1) * n + k,
        std::to_string(iteration) + " iterations of " + std::to_string(n) + " flights");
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
    if (specs[k].scenario < 0)
      specs[k].start_y_m =
          start_line_y(LineArea::validation, static_cast<std::int64_t>(k), "validation");
  }
  return specs;
}

}  // namespace

namespace {

// A state.json of version 2 as version 3: its options named the simulated expert's settings
// ("expert", with arrays); version 3 names the run's teacher and its settings field by field.
nlohmann::json upgrade_state_v2(nlohmann::json state) {
  nlohmann::json& options = state["options"];
  if (options.is_object() && options.contains("expert")) {
    const nlohmann::json e = options["expert"];
    nlohmann::json settings = e;
    for (const char* key : {"weights", "takeover", "imperfections"}) settings.erase(key);
    const auto& w = e.at("weights");
    settings["w_clearance"] = w.at(0);
    settings["w_room"] = w.at(1);
    settings["w_deviation"] = w.at(2);
    settings["w_effort"] = w.at(3);
    settings["w_smoothness"] = w.at(4);
    settings["takeover_lookahead_s"] = e.at("takeover").at(0);
    settings["takeover_margin_m"] = e.at("takeover").at(1);
    settings["reaction_delay_s"] = e.at("imperfections").at(0);
    settings["noise_stddev"] = e.at("imperfections").at(1);
    settings["overcorrection_gain"] = e.at("imperfections").at(2);
    options.erase("expert");
    options["teacher"] = {{"name", "expert"}, {"settings", settings}};
  }
  state["version"] = kStateVersion;
  return state;
}

// What an earlier run of this directory did (or a fresh state).
nlohmann::json load_state(const DaggerOptions& options) {
  const auto state_path = fs::path(options.out_dir) / "state.json";
  nlohmann::json state = {{"format", "forestpilot-dagger-run"},
                          {"version", kStateVersion},
                          {"options", fingerprint(options)},
                          {"iterations", nlohmann::json::array()}};
  if (!fs::exists(state_path)) return state;
  if (!options.resume)
    throw Error(options.out_dir +
                " already holds a run (state.json); pass --resume to continue it or choose "
                "another --out");
  std::ifstream in(state_path);
  nlohmann::json old;
  try {
    old = nlohmann::json::parse(in);
    const int version = old.value("version", 0);
    if (version == 2) old = upgrade_state_v2(std::move(old));
    if (version != 2 && version != kStateVersion)
      throw Error(state_path.string() + ": a run of another forestpilot (state version " +
                  std::to_string(version) + "; this one reads 2 and " +
                  std::to_string(kStateVersion) + "); start a new run in another --out directory");
  } catch (const nlohmann::json::exception& e) {
    throw Error(state_path.string() + ": corrupt run state (" + e.what() +
                "); remove the directory to start over");
  }
  if (old.value("options", nlohmann::json()) != state["options"])
    throw Error(options.out_dir + ": --resume with other options than the run was started with (" +
                old.value("options", nlohmann::json()).dump() + "); use the same options");
  return old;
}

// The stage of iteration `it` (1-based) that is pending in `state`.
std::string pending_stage(const nlohmann::json& state, int it) {
  const auto& its = state["iterations"];
  if (it > static_cast<int>(its.size())) return "collect";
  const auto& s = its[it - 1];
  if (!s.contains("label")) return "label";
  if (!s.contains("train")) return "train";
  return "";
}

// One DAgger run as it goes from stage to stage: its options, world and team, and the state that
// rank 0 keeps in state.json (every rank holds the same copy).
struct Run {
  const DaggerOptions& options;
  const sim::World& world;
  const Team& team;
  ProgressFn say;       // progress lines, on rank 0 only
  ProgressFn progress;  // the caller's (the learner reports through it)
  nlohmann::json state;

  // Writes the state (rank 0) and hands it to every rank.
  void commit() {
    std::string text;
    if (team.leader()) {
      write_state(options.out_dir, state);
      text = state.dump();
    }
    if (team.size() == 1) return;
    team.broadcast(text);
    state = nlohmann::json::parse(text);
  }
  // The state of iteration `it` (looked up again after every commit: a rank other than 0 gets a
  // new state object).
  nlohmann::json& entry(int it) { return state["iterations"][it - 1]; }
};

// Reads the state of an earlier run (rank 0) for every rank, and says where a resume goes on.
void open_state(Run& run) {
  std::string text;
  if (run.team.leader()) text = load_state(run.options).dump();
  run.team.broadcast(text);
  run.state = nlohmann::json::parse(text);
  if (!run.options.resume || !run.say) return;
  const int iterations = run.options.iterations;
  int it = 1;
  while (it <= iterations && pending_stage(run.state, it).empty()) ++it;
  run.say(it > iterations ? "resuming " + run.options.out_dir + ": every iteration is done"
                          : "resuming " + run.options.out_dir + " at iteration " +
                                std::to_string(it) + ", stage " + pending_stage(run.state, it));
}

// Stage 1, collect: pi_{it-1} (`previous`; the teacher in iteration 1) flies iteration `it` into
// its recording `db`; an iteration collected before is read back from the state instead.
IterationSummary collect_stage(Run& run, int it, const std::string& previous, const std::string& db,
                               const std::string& what, const Stopwatch& watch) {
  const DaggerOptions& options = run.options;
  IterationSummary s;
  if (it <= static_cast<int>(run.state["iterations"].size())) {
    s = iteration_from_json(run.entry(it)["collect"]);
    try {
      recording_files(db);
    } catch (const Error& e) {
      throw Error(options.out_dir + ": iteration " + std::to_string(it) +
                  " is recorded as collected but its recording is missing (" + e.what() +
                  "); restore it or remove the directory to start over");
    }
    return s;
  }
  s.iteration = it;
  auto specs = iteration_flights(run.world, options, it, options.distance_per_iteration_m);
  s.pilot = it == 1 ? rollout_teacher(options.rollout).name() : "policy-" + std::to_string(it - 1);
  PilotFactory pilot;
  if (it > 1) pilot = policy_pilot_factory(load_policy(previous), false, s.pilot);
  for (auto& spec : specs) {
    spec.pilot = pilot;
    spec.pilot_name = s.pilot;
  }
  const double beta =
      it >= 2 && it - 2 < static_cast<int>(options.beta.size()) ? options.beta[it - 2] : 0.0;
  s.results = fly_and_record(run.world, specs, options, beta, db, run.say,
                             what + " (" + s.pilot + " flies)");
  add_results(s, s.results);
  s.seconds = watch.elapsed();
  run.state["iterations"].push_back({{"iteration", it}, {"collect", to_json(s)}});
  run.commit();
  if (!run.team.leader()) s = iteration_from_json(run.entry(it)["collect"]);
  return s;
}

// Stage 2, label: every frame of `db` (or label_fraction of them) labelled by the run's source.
// Returns what the run waits for ("" when the labels are there).
std::string label_stage(Run& run, int it, IterationSummary& s, const std::string& db,
                        const std::string& what) {
  const DaggerOptions& options = run.options;
  const LabelCoverage coverage = label_coverage(db, options);
  s.labelled = coverage.labelled;
  if (static_cast<double>(coverage.labelled) <
      options.label_fraction * static_cast<double>(coverage.frames)) {
    run.entry(it).erase("label");
    run.entry(it).erase("train");
    run.commit();
    return what + " waits for labels: " + std::to_string(coverage.labelled) + " of " +
           std::to_string(coverage.frames) + " frames of " + db + " are labelled by '" +
           options.label_source + "' (" + fmt(100 * options.label_fraction, 0) +
           "% needed); add them to its labels table, then run again with --resume";
  }
  if (!run.entry(it).contains("label")) {
    run.entry(it)["label"] = {{"source", options.label_source},
                              {"teacher", rollout_teacher(options.rollout).name()},
                              {"frames", coverage.frames},
                              {"labelled", coverage.labelled}};
    run.commit();
  }
  return "";
}

// Stage 3, train: pi_it on the labelled frames of `dbs` (iterations 1..it), unless trained before.
void train_stage(Run& run, int it, IterationSummary& s, const std::vector<std::string>& dbs,
                 const std::string& what, const Stopwatch& watch) {
  s.model_path = policy_path(run.options, it);
  if (run.entry(it).contains("train") && fs::exists(s.model_path)) {
    s.training = fit_summary_from_json(run.entry(it)["train"]);
    if (run.say) run.say(what + ": done before, resumed");
    return;
  }
  s.training = train(dbs, run.options, s.model_path, run.progress);
  s.seconds += watch.elapsed();
  run.entry(it)["collect"]["seconds"] = s.seconds;
  run.entry(it)["train"] = to_json(s.training);
  run.commit();
  if (run.say)
    run.say(what + ": " + fmt(s.distance_m) + " m, " + std::to_string(s.collisions) +
            " collisions, " + std::to_string(s.interventions) + " interventions; trained " +
            s.model_path + " on " + std::to_string(s.training.samples) + " frames (" +
            s.training.learner + ")");
}

// The last policy (`policy`, pi_last) on validation flights of its own, with takeover; flown once
// per policy (a resume that adds no iteration reads them back).
IterationSummary validation_stage(Run& run, int last, const std::string& policy) {
  const DaggerOptions& options = run.options;
  const auto cached = run.state.value("validation", nlohmann::json());
  if (cached.is_object() && cached.value("policy", 0) == last && cached.contains("iteration") &&
      cached.contains("imitation_mse"))
    return iteration_from_json(cached);
  const double distance = options.validation_distance_m > 0 ? options.validation_distance_m
                                                            : options.distance_per_iteration_m / 2;
  const std::string name = "policy-" + std::to_string(last);
  auto specs = validation_flights(run.world, options, distance);
  const PilotFactory pilot = policy_pilot_factory(load_policy(policy), false, name);
  for (auto& spec : specs) {
    spec.pilot = pilot;
    spec.pilot_name = name;
  }
  const auto results =
      fly_and_record(run.world, specs, options, 0.0, validation_recording(options.out_dir), run.say,
                     "validation of " + name);
  IterationSummary v;
  v.iteration = last;
  v.pilot = name;
  add_results(v, results);
  run.state["validation"] = to_json(v);
  run.state["validation"]["policy"] = last;
  run.commit();
  return run.team.leader() ? v : iteration_from_json(run.state["validation"]);
}

// True when the run's labels are those its teacher gives while flying: the flights' imitation
// losses are then its scores. Otherwise the labels are written into the recordings afterwards
// (a person relabelling, another program) and the scores are read back from there.
bool labels_of_run_online(const DaggerOptions& options) {
  const Teacher& teacher = rollout_teacher(options.rollout);
  return teacher.labels_online() && options.rollout.label &&
         teacher.label_source() == options.label_source;
}

// A policy's score from the recording `db` of its own flights: the mean of (its command - the
// label of `source`)^2 over the frames with both; NaN when none has a label yet (or the
// recording is not there).
double recorded_score(const std::string& db, const std::string& source) {
  std::vector<std::string> files;
  try {
    files = recording_files(db);
  } catch (const Error&) {
    return std::nan("");
  }
  double sse = 0.0;
  std::int64_t n = 0;
  for (const auto& file : files)
    for (const FrameView& f : RecordingReader(file).frame_views(source))
      if (f.label && f.policy_command) {
        const double e = *f.policy_command - *f.label;
        sse += e * e;
        ++n;
      }
  return n > 0 ? sse / static_cast<double>(n) : std::nan("");
}

}  // namespace

int select_policy(const std::vector<double>& scores, PolicySelection rule) {
  int best = static_cast<int>(scores.size());
  if (rule == PolicySelection::last) return best;
  for (int n = 1; n <= static_cast<int>(scores.size()); ++n) {
    const double score = scores[n - 1];
    const double best_score = scores[best - 1];
    if (std::isfinite(score) &&
        (!std::isfinite(best_score) || score < best_score || (score == best_score && n < best)))
      best = n;
  }
  return best;
}

DaggerSummary run_dagger(const DaggerOptions& given, const ProgressFn& progress) {
  if (const Validity v = given.is_valid(); !v) throw Error("dagger options: " + v.message());
  DaggerOptions options = given;
  if (!options.learner) options.learner = std::make_shared<RidgeLearner>();
  Stopwatch total;
  const sim::World world = sim::load_world(options.world, options.seed, options.view);
  // every training line is in the training area, before anything is flown
  if (!world.params().arena)
    iteration_flights(world, options, options.iterations, options.distance_per_iteration_m);
  const Team& team = team_of(options);
  fs::create_directories(options.out_dir);
  check_shared_directory(options);
  // rank 0 keeps the state; every change reaches the other ranks
  Run run{options, world, team, team.leader() ? progress : ProgressFn(), progress, {}};
  open_state(run);

  DaggerSummary summary;
  std::vector<std::string> dbs;
  std::string previous;  // pi_{n-1}'s policy file
  for (int it = 1; it <= options.iterations; ++it) {
    dbs.push_back(iteration_recording(options.out_dir, it));
    const std::string what =
        "iteration " + std::to_string(it) + "/" + std::to_string(options.iterations);
    Stopwatch watch;
    IterationSummary s = collect_stage(run, it, previous, dbs.back(), what, watch);
    summary.pending = label_stage(run, it, s, dbs.back(), what);
    if (!summary.pending.empty()) {
      if (run.say) run.say(summary.pending);
      summary.iterations.push_back(std::move(s));
      summary.seconds = total.elapsed();
      return summary;
    }
    train_stage(run, it, s, dbs, what, watch);
    previous = s.model_path;
    summary.iterations.push_back(std::move(s));
  }

  // every policy on flights it flew itself: pi_n on iteration n + 1, the last on validation;
  // scored against the run's labels (the teacher's, online or written afterwards)
  const int last = options.iterations;
  const bool online = labels_of_run_online(options);
  for (int n = 1; n < last; ++n)
    summary.policy_scores.push_back(online ? summary.iterations[n].imitation_mse
                                           : recorded_score(dbs[n], options.label_source));
  summary.validation = validation_stage(run, last, previous);
  summary.policy_scores.push_back(
      online ? summary.validation.imitation_mse
             : recorded_score(validation_recording(options.out_dir), options.label_source));
  summary.best_policy = select_policy(summary.policy_scores, options.select);
  summary.selected_by = options.select;
  summary.best_model_path = summary.iterations[summary.best_policy - 1].model_path;
  summary.labelled_frames = summary.iterations.back().training.samples;
  summary.seconds = total.elapsed();
  return summary;
}

DaggerSummary run_behaviour_cloning(const DaggerOptions& given, std::int64_t frames,
                                    const ProgressFn& progress) {
  if (const Validity v = given.is_valid(); !v)
    throw Error("behaviour cloning options: " + v.message());
  if (frames < 1) throw Error("behaviour cloning needs a positive number of frames");
  DaggerOptions options = given;
  if (!options.learner) options.learner = std::make_shared<RidgeLearner>();
  Stopwatch total;
  fs::create_directories(options.out_dir);
  const sim::World world = sim::load_world(options.world, options.seed, options.view);
  const auto& p = world.params();

  // the teacher flies the routes DAgger's iterations fly, for as many frames as DAgger labelled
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
  for (auto& spec : specs) {  // the teacher flies: an empty PilotFactory
    spec.iteration = 1;
    spec.pilot_name = rollout_teacher(options.rollout).name();
  }
  IterationSummary s;
  s.iteration = 1;
  s.pilot = rollout_teacher(options.rollout).name();
  const std::string db = iteration_recording(options.out_dir, 1);
  s.results = fly_and_record(world, specs, options, 0.0, db, progress, "behaviour cloning");
  add_results(s, s.results);
  s.labelled = label_coverage(db, options).labelled;
  s.model_path = policy_path(options, 1);
  s.training = train({db}, options, s.model_path, progress);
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
     << " labelled frames, " << fmt(seconds) << " s"
     << (selected_by == PolicySelection::last ? "; the last one (--select last)" : "") << "\n";
  return os.str();
}

}  // namespace forestpilot
