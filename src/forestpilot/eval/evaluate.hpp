// Evaluation flights: a pilot (a learned policy or a baseline) flown on test lines of a world, with
// the paper's metrics (metrics.hpp) and the imitation loss against the expert.
//
// Test lines are in the test area of dagger/lines.hpp (y >= 20 km), away from every training line
// (y < 20 km by construction) and validation line (y <= -40 km), so a policy is tested on forest
// it never saw; every pilot flies the same lines with the same seeds. In the arena every scenario
// is flown once per seed.
#pragma once

#include <memory>
#include <nlohmann/json_fwd.hpp>
#include <string>
#include <vector>

#include "forestpilot/core/progress.hpp"
#include "forestpilot/core/team.hpp"
#include "forestpilot/core/validity.hpp"
#include "forestpilot/dagger/rollout.hpp"
#include "forestpilot/eval/metrics.hpp"

namespace forestpilot {

struct EvaluationOptions {
  double distance_m = 1000.0;  // per seed (split over flights_per_seed flights)
  std::vector<std::uint64_t> seeds = {1, 2, 3, 4, 5};
  int flights_per_seed = 1;
  int threads = 2;
  RolloutOptions rollout;  // features, expert (labels); takeover off by default
  // The processes of the run (core/team.hpp): null = this one. Each rank flies its contiguous
  // share of the test lines; the result is complete on rank 0 (the same as one process gives).
  const Team* team = nullptr;
  EvaluationOptions();
  Validity is_valid() const;
};

struct EvaluationResult {
  std::string pilot;
  std::string world;
  MetricsTotals totals;
  std::vector<MetricsTotals> per_flight;
  std::vector<FailureType> failure_types;  // every failure, flight by flight
  double imitation_mse = 0.0;              // NaN for the expert
  std::vector<FlightResult> flights;       // trajectories, collisions
  double seconds = 0.0;
  // The file `evaluate --out` writes (spec/evaluation.md): "format": kEvaluationFormat, "version":
  // kEvaluationVersion, the totals with named fields and one row per flight.
  nlohmann::json to_json() const;
};
inline constexpr const char* kEvaluationFormat = "forestpilot-evaluation";
inline constexpr int kEvaluationVersion = 1;

// The test lines of `world` for `options` (flight ids 500001...).
std::vector<RolloutSpec> test_flights(const sim::World& world, const EvaluationOptions& options);

// Flies the pilot `pilot` makes (empty: the simulated expert) on the test lines. `name` labels
// the pilot.
EvaluationResult evaluate(const sim::World& world, const PilotFactory& pilot,
                          const std::string& name, const EvaluationOptions& options,
                          const ProgressFn& progress = {});

// A terminal table of several results side by side.
std::string metrics_table(const std::vector<EvaluationResult>& results);

}  // namespace forestpilot
