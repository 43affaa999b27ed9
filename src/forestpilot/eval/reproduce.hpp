// The paper's experiments in the simulator (spec/evaluation.md), and what the report needs.
//
//   arena     11 scenarios at 0.35 m/s, 3 DAgger iterations: interventions per iteration.
//   park      1 m/s, 3 iterations over 1 km of training flights; tested over 800 m, half in `park`
//             (new lines of the training forest) and half in `park-test` (a denser, unseen forest);
//             behaviour cloning with as many labelled frames, and the baselines, on the same lines.
//   dense     1.5 m/s, 640x360 at 30 Hz, 3 iterations over 1.2 km, tested over 400 m.
//   features  the ablation: each visual group removed from the arena data, the change in
//             imitation loss on held-out flights (the paper: +6.5% without optical flow).
//   beyond    (asked for by name, not in the default set) the extensions beyond the paper in
//             `dense`, each alone and combined, against the paper's system (eval/beyond.hpp).
//
// Every number comes from this run. `quick` scales the distances down so that the whole job runs
// in a few minutes on two cores; `scale` sets any other scale and `worlds` other worlds (a test's
// tiny run); the report says which scale it used.
#pragma once

#include <functional>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "forestpilot/core/validity.hpp"
#include "forestpilot/dagger/dagger.hpp"
#include "forestpilot/eval/beyond.hpp"
#include "forestpilot/eval/evaluate.hpp"

namespace forestpilot {

struct ExperimentScale {
  int arena_test_rounds = 1;  // test passes over the 11 scenarios (seeds seed, seed + 1, ...)
  double park_training_m = 1000.0;
  double park_test_m = 800.0;  // in `park` and again in `park-test`
  double dense_training_m = 1200.0;
  double dense_test_m = 400.0;
  double beyond_test_m = 2000.0;  // each arm of `beyond`, over beyond_test_lines lines
  int beyond_test_lines = 20;
  int flights_per_iteration = 4;
  int grid_x = 15, grid_y = 7;  // window grid of the features (quick: coarser, faster solves)
  static ExperimentScale paper();
  static ExperimentScale quick();
  Validity is_valid() const;
};

// The worlds the experiments fly: the paper's presets, or world files of the same kind (an arena
// world for the arena), e.g. small ones for a test.
struct ExperimentWorlds {
  std::string arena = "arena";
  std::string park = "park";
  std::string park_test = "park-test";  // park's second test world
  std::string dense = "dense";
};

struct ReproduceOptions {
  bool quick = false;
  std::optional<ExperimentScale> scale;  // when set, used instead of the quick or paper scale
  ExperimentWorlds worlds;
  std::string out_dir = "runs/paper";
  std::uint64_t seed = 1;
  int threads = 2;
  std::vector<std::string> experiments = {"arena", "park", "dense", "features"};
  // DAgger's and behaviour cloning's train stage: null = the paper's grouped ridge regression
  // (the feature ablation always fits ridge)
  std::shared_ptr<const Learner> learner;
  // The processes of the run (core/team.hpp): null = this one. Every rank calls reproduce();
  // rank 0 writes the report.
  const Team* team = nullptr;
  Validity is_valid() const;
};

// One outdoor (or arena) experiment.
struct ExperimentResult {
  std::string name;   // arena, park, dense
  std::string world;  // preset or world file
  double speed_mps = 0.0;
  DaggerSummary dagger;
  DaggerSummary cloning;
  // each DAgger policy pi_n on the test lines (no takeover): distance per failure by iteration
  std::vector<EvaluationResult> per_iteration;
  // on the test lines: DAgger's best policy, behaviour cloning, expert, flow balance, straight
  std::vector<EvaluationResult> test;
  // the same pilots in the second test world (park-test), when there is one
  std::vector<EvaluationResult> test_second;
  std::string second_world;
};

struct AblationRow {
  std::string removed;  // group name, or "none"
  double heldout_mse = 0.0;
  double change = 0.0;  // relative to "none"
};

struct ReproduceResult {
  ReproduceOptions options;
  ExperimentScale scale;
  std::vector<ExperimentResult> experiments;
  std::vector<AblationRow> ablation;
  std::string ablation_data;  // which recordings the ablation used
  std::optional<BeyondReport> beyond;
  BeyondOptions beyond_options;
  double seconds = 0.0;
};

// Runs the experiments, writing runs, evaluations (JSON) and the report (report.md and figures)
// into options.out_dir.
ReproduceResult reproduce(const ReproduceOptions& options,
                          const std::function<void(std::string_view)>& progress = {});

// The ablation: ridge on `recordings` with each visual group's features held constant (so its
// weights are 0), held-out MSE against the full model. Same split and lambda rule as training.
// On a team (an MPI job) every rank calls it; the rows are rank 0's (empty on the others).
std::vector<AblationRow> feature_ablation(const std::vector<std::string>& recordings,
                                          const std::function<void(std::string_view)>& progress,
                                          const Team& team = solo_team());

}  // namespace forestpilot
