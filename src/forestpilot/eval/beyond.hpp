// The experiment beyond the paper (docs/beyond.md): in `dense`, the paper's system against each
// extension alone and the best combination, on the same training budget (3 DAgger iterations
// over the dense training distance) and the same unseen test lines.
//
//   paper               the paper's features, ridge
//   memory              + the memory of recent frames (averages at 0.5 s and 2 s)
//   memory-no-history   the same without the command history (the copycat guard)
//   wide                a 150 deg camera of 3 views side by side
//   boosted             gradient-boosted trees instead of ridge
//   latency             + the flight features extrapolated over the 0.1 s latency
//   cnn                 a convolutional network on the camera frame instead of the features
//                       (deep/cnn.hpp); it does not combine with the feature extensions
//   combined            the feature extensions that beat the paper alone, together (all of them
//                       when none did; the report says which)
//
// Each arm is a DAgger run in OUT/beyond/ARM and its last policy flown on the test lines; the
// report shows distance per failure with its 95% interval, with and without the FOV and
// branch failures, failure types, imitation loss and the feature cost per control step.
#pragma once

#include <functional>
#include <string>
#include <string_view>
#include <vector>

#include "forestpilot/core/validity.hpp"
#include "forestpilot/dagger/dagger.hpp"
#include "forestpilot/eval/evaluate.hpp"

namespace forestpilot {

struct BeyondArm {
  std::string name;
  std::string flags;  // the options of dagger and evaluate that make it, e.g. "--memory 0.5,2"
  FeatureOptions features;
  sim::WideView view;
  std::string learner = "ridge";
  nlohmann::json learner_options = nlohmann::json::object();
  bool combinable = true;  // a part of the combined arm when it beats the paper alone
};

// The arms alone (paper first), on a grid of grid_x x grid_y windows.
std::vector<BeyondArm> beyond_arms(int grid_x, int grid_y);
// The combination of `helped` (names of beyond_arms(); empty = all extensions): memory (or its
// guarded form, whichever is in `helped`; the guarded one when both or none), wide, boosted,
// latency.
BeyondArm combined_arm(const std::vector<std::string>& helped, int grid_x, int grid_y);

struct BeyondResult {
  BeyondArm arm;
  DaggerSummary dagger;
  EvaluationResult test;
  double features_ms_per_step = 0.0;  // feature extraction (memory and lookahead included)
  double pilot_ms_per_step = 0.0;     // the policy, the labelling expert and the monitor
};

struct BeyondOptions {
  std::string world = "dense";
  std::uint64_t seed = 1;
  double training_m = 1200.0;  // over 3 iterations
  int flights_per_iteration = 4;
  double test_m = 2000.0;  // in all, over test_lines lines
  int test_lines = 20;
  int grid_x = 15, grid_y = 7;
  int threads = 2;
  // the cnn arm's learner options (CnnOptions::from_json): its defaults unless given (the tests
  // train a smaller network)
  nlohmann::json cnn_options = nlohmann::json::object();
  std::string out_dir;
  const Team* team = nullptr;
  Validity is_valid() const;
};

struct BeyondReport {
  std::vector<BeyondResult> arms;   // paper, each extension, combined (last)
  std::vector<std::string> helped;  // the extensions that beat the paper alone
};

// Runs every arm (each resumes its DAgger run when its state is on disk) and writes
// OUT/beyond/evaluation.json.
BeyondReport run_beyond(const BeyondOptions& options,
                        const std::function<void(std::string_view)>& progress = {});

// The report's section (markdown).
std::string beyond_section(const BeyondReport& report, const BeyondOptions& options);

}  // namespace forestpilot
