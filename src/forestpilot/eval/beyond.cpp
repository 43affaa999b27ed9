#include "forestpilot/eval/beyond.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "forestpilot/core/error.hpp"
#include "forestpilot/deep/cnn.hpp"
#include "forestpilot/learning/learner.hpp"
#include "forestpilot/pilots/pilot_factory.hpp"

namespace forestpilot {

namespace fs = std::filesystem;

namespace {

constexpr double kMemory_s[] = {0.5, 2.0};
constexpr double kWideFov_deg = 150.0;
constexpr int kWideViews = 3;
constexpr double kLookahead_s = 0.1;  // the simulator's command latency

FeatureOptions grid_features(int grid_x, int grid_y) {
  FeatureOptions f;
  f.grid_x = grid_x;
  f.grid_y = grid_y;
  return f;
}

// The parts of the combination, applied to `arm`.
void add_memory(BeyondArm& arm, bool guarded) {
  arm.features.memory_s.assign(std::begin(kMemory_s), std::end(kMemory_s));
  arm.flags += " --memory 0.5,2";
  if (guarded) {
    arm.features.groups.command_history = false;
    arm.flags += " --without command_history";
  }
}
void add_wide(BeyondArm& arm) {
  arm.view = {kWideFov_deg, kWideViews};
  arm.flags += " --wide-view 150";
}
void add_boosted(BeyondArm& arm) {
  arm.learner = "boosted";
  arm.learner_options = {{"max_bin", 64}};
  arm.flags += " --learner boosted --learner-options '{\"max_bin\":64}'";
}
void add_cnn(BeyondArm& arm) {
  arm.learner = "cnn";
  arm.flags += " --learner cnn";
  arm.combinable = false;
}
void add_latency(BeyondArm& arm) {
  arm.features.lookahead_s = kLookahead_s;
  arm.flags += " --latency-compensation 0.1";
}

BeyondArm base_arm(const std::string& name, int grid_x, int grid_y) {
  BeyondArm arm;
  arm.name = name;
  arm.features = grid_features(grid_x, grid_y);
  return arm;
}

void trim_flags(BeyondArm& arm) {
  if (!arm.flags.empty() && arm.flags.front() == ' ') arm.flags.erase(0, 1);
}

std::string num(double v, int precision = 1) {
  if (!std::isfinite(v)) return "-";
  std::ostringstream os;
  os.setf(std::ios::fixed);
  os.precision(precision);
  os << v;
  return os.str();
}

}  // namespace

std::vector<BeyondArm> beyond_arms(int grid_x, int grid_y) {
  std::vector<BeyondArm> arms;
  arms.push_back(base_arm("paper", grid_x, grid_y));
  arms.push_back(base_arm("memory", grid_x, grid_y));
  add_memory(arms.back(), false);
  arms.push_back(base_arm("memory-no-history", grid_x, grid_y));
  add_memory(arms.back(), true);
  arms.push_back(base_arm("wide", grid_x, grid_y));
  add_wide(arms.back());
  arms.push_back(base_arm("boosted", grid_x, grid_y));
  add_boosted(arms.back());
  arms.push_back(base_arm("latency", grid_x, grid_y));
  add_latency(arms.back());
  arms.push_back(base_arm("cnn", grid_x, grid_y));
  add_cnn(arms.back());
  for (auto& a : arms) trim_flags(a);
  return arms;
}

BeyondArm combined_arm(const std::vector<std::string>& helped, int grid_x, int grid_y) {
  const auto has = [&](const char* name) {
    return helped.empty() || std::find(helped.begin(), helped.end(), name) != helped.end();
  };
  BeyondArm arm = base_arm("combined", grid_x, grid_y);
  const bool memory = helped.empty() || has("memory") || has("memory-no-history");
  if (memory) add_memory(arm, helped.empty() || has("memory-no-history"));
  if (has("wide")) add_wide(arm);
  if (has("boosted")) add_boosted(arm);
  if (has("latency")) add_latency(arm);
  trim_flags(arm);
  return arm;
}

Validity BeyondOptions::is_valid() const {
  if (world.empty()) return Invalid{"world", "must be named"};
  if (!(training_m > 0)) return Invalid{"training_m", "must be positive"};
  if (!(test_m > 0)) return Invalid{"test_m", "must be positive"};
  if (test_lines < 1) return Invalid{"test_lines", "must be at least 1"};
  if (flights_per_iteration < 1) return Invalid{"flights_per_iteration", "must be at least 1"};
  if (grid_x < 1) return Invalid{"grid_x", "must be at least 1"};
  if (grid_y < 1) return Invalid{"grid_y", "must be at least 1"};
  if (threads < 1) return Invalid{"threads", "must be at least 1"};
  if (out_dir.empty()) return Invalid{"out_dir", "must be given"};
  return {};
}

namespace {

BeyondResult run_arm(const BeyondArm& arm, const BeyondOptions& options,
                     const std::function<void(std::string_view)>& progress) {
  const Team& team = options.team ? *options.team : solo_team();
  auto say = [&](std::string_view line) {
    if (progress && team.leader()) progress("beyond/" + arm.name + ": " + std::string(line));
  };
  const fs::path dir = fs::path(options.out_dir) / "beyond" / arm.name;
  DaggerOptions d;
  d.world = options.world;
  d.view = arm.view;
  d.seed = options.seed;
  d.iterations = 3;
  d.distance_per_iteration_m = options.training_m / 3.0;
  d.flights_per_iteration = options.flights_per_iteration;
  d.threads = options.threads;
  d.rollout.features = arm.features;
  d.learner = make_learner(arm.learner, arm.learner_options);
  // nobody relabels these runs: frames only for a learner that trains on them
  d.recording = DaggerOptions::default_recording();
  if (!d.learner->reads_frames()) d.recording.frames = FrameEncoding::none;
  d.out_dir = (dir / "dagger").string();
  d.team = options.team;
  d.resume = fs::exists(dir / "dagger" / "state.json");

  BeyondResult r;
  r.arm = arm;
  say(arm.flags.empty() ? "the paper's system" : arm.flags);
  r.dagger = run_dagger(d, say);
  if (!r.dagger.pending.empty()) throw Error("beyond/" + arm.name + ": " + r.dagger.pending);

  // the same unseen lines of the training forest for every arm
  EvaluationOptions eo;
  eo.rollout.features = arm.features;
  eo.rollout.teacher = d.rollout.teacher;
  eo.threads = options.threads;
  eo.team = options.team;
  eo.seeds.clear();
  for (int k = 0; k < options.test_lines; ++k)
    eo.seeds.push_back(options.seed + 10 + static_cast<std::uint64_t>(k));
  eo.distance_m = options.test_m / options.test_lines;
  const sim::World world = sim::load_world(options.world, options.seed, arm.view);
  // the policy after the 3 iterations: the same training budget for every arm
  const std::string& model = r.dagger.iterations.back().model_path;
  r.test =
      evaluate(world, policy_pilot_factory(load_policy(model), false, arm.name), arm.name, eo, say);
  StageTimes t;
  std::int64_t steps = 0;
  for (const auto& f : r.test.flights) {
    t.features_s += f.times.features_s;
    t.pilot_s += f.times.pilot_s;
    steps += f.steps;
  }
  if (steps > 0) {
    r.features_ms_per_step = 1e3 * t.features_s / static_cast<double>(steps);
    r.pilot_ms_per_step = 1e3 * t.pilot_s / static_cast<double>(steps);
  }
  say("distance per failure " + r.test.totals.per_failure().str());
  return r;
}

nlohmann::json to_json(const BeyondResult& r) {
  return {{"arm", r.arm.name},
          {"flags", r.arm.flags},
          {"model", r.dagger.iterations.back().model_path},
          {"features_ms_per_step", r.features_ms_per_step},
          {"pilot_ms_per_step", r.pilot_ms_per_step},
          {"test", r.test.to_json()}};
}

}  // namespace

BeyondReport run_beyond(const BeyondOptions& options,
                        const std::function<void(std::string_view)>& progress) {
  if (const Validity v = options.is_valid(); !v) throw Error("beyond options: " + v.message());
  register_deep_learning();  // the cnn arm's learner and policy files
  BeyondReport report;
  for (BeyondArm arm : beyond_arms(options.grid_x, options.grid_y)) {
    if (arm.learner == "cnn" && !options.cnn_options.empty()) {
      arm.learner_options.update(options.cnn_options);
      arm.flags.append(" --learner-options '").append(arm.learner_options.dump()).append("'");
    }
    report.arms.push_back(run_arm(arm, options, progress));
  }
  const double paper = report.arms.front().test.totals.distance_per_failure();
  for (std::size_t i = 1; i < report.arms.size(); ++i)
    if (report.arms[i].arm.combinable && report.arms[i].test.totals.distance_per_failure() > paper)
      report.helped.push_back(report.arms[i].arm.name);
  report.arms.push_back(
      run_arm(combined_arm(report.helped, options.grid_x, options.grid_y), options, progress));

  const Team& team = options.team ? *options.team : solo_team();
  if (team.leader()) {
    nlohmann::json j = {{"format", "forestpilot-beyond-evaluation"},
                        {"version", 1},
                        {"world", options.world},
                        {"helped", report.helped}};
    for (const auto& r : report.arms) j["arms"].push_back(to_json(r));
    const fs::path path = fs::path(options.out_dir) / "beyond" / "evaluation.json";
    std::ofstream out(path);
    out << j.dump(2) << "\n";
    if (!out) throw Error(path.string() + ": cannot write; check the disk");
  }
  return report;
}

std::string beyond_section(const BeyondReport& report, const BeyondOptions& options) {
  std::ostringstream md;
  md << "## Beyond the paper (dense)\n\n"
     << "Each arm: 3 DAgger iterations over " << num(options.training_m, 0) << " m in `"
     << options.world << "` (seed " << options.seed
     << "), its policy after the third iteration flown over " << num(options.test_m, 0) << " m of "
     << options.test_lines
     << " unseen lines of the training forest (the same lines for every arm). Distance per "
        "failure with its 95% interval; \"excl.\" leaves out the too narrow FOV and the leaves "
        "and branches. docs/beyond.md says what each arm is.\n\n"
     << "| arm | options | m per failure | excl. FOV, branches | large | thin | branches | other "
        "| FOV | imitation loss | features (ms/step) |\n"
     << "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |\n";
  for (const auto& r : report.arms) {
    const MetricsTotals& t = r.test.totals;
    md << "| " << r.arm.name << " | "
       << (r.arm.flags.empty() ? "(the paper)" : "`" + r.arm.flags + "`") << " | "
       << t.per_failure().str() << " | " << t.per_failure_excluding_fov_and_foliage().str();
    for (FailureType f :
         {FailureType::large_tree, FailureType::thin_tree, FailureType::leaves_and_branches,
          FailureType::other, FailureType::too_narrow_fov})
      md << " | " << t.failures[static_cast<std::size_t>(f)];
    md << " | " << num(r.test.imitation_mse, 3) << " | " << num(r.features_ms_per_step, 2)
       << " |\n";
  }
  md << "\n\"features\" is the feature step's mean time per control step on the test flights, as "
        "this run's machine gave it (other work on the machine shows there); "
        "`build/bench/control_bench` measures it on one quiet core.\n\nThe combination: ";
  if (report.helped.empty())
    md << "no extension beat the paper alone, so `combined` holds them all.\n\n";
  else {
    md << "the extensions that beat the paper alone:";
    for (const auto& h : report.helped) md << " " << h;
    md << ".\n\n";
  }
  return md.str();
}

}  // namespace forestpilot
