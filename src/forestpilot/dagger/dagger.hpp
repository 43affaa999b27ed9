// DAgger (Ross, Gordon and Bagnell 2011) as docs/spec/learning.md describes it, and behaviour
// cloning, as three stages per iteration over recordings, taught by the run's teacher
// (options.rollout.teacher, control/teacher.hpp: the simulated expert unless told otherwise):
//
//   collect   iteration 1: the teacher flies (a demonstration); iteration n: pi_{n-1} flies
//             while the teacher labels every frame it can while flying (executed with
//             probability beta_n; 0 by default) and takes over when a collision is imminent.
//             Frames, features, commands, the simulator's ground truth and the teacher's labels
//             (the expert's: source "expert") go into iteration-N.db, complete once renamed from
//             iteration-N.db.partial.
//   label     the iteration's frames need labels of the run's label source: a teacher labelling
//             while flying has written them; any other source (a person relabelling in the
//             browser, another program) writes them into the recording's labels table later.
//             Until label_fraction of the frames have one, the run stops here and says so.
//   train     the Learner (ridge regression unless told otherwise) fits pi_n to the labelled
//             frames of iterations 1..n and writes policy-N.json.
//   selection every policy is scored on flights it flew itself and never trained on (pi_n on
//             iteration n + 1's flights, the last one on validation flights) against the run's
//             labels: the flights' imitation losses when the teacher gives them while flying,
//             else read back from the recordings (iteration-N.db, validation.db) once their
//             labels are written; the one that mimics the teacher best on its own distribution
//             is returned. A policy whose flights have no labels yet has no score; none known:
//             the last policy is returned.
//
// On the ranks of an MPI job (options.team; docs/cluster.md) every rank flies its contiguous share
// of each stage's flights into its own shard of the recording (recording_shard()), rank 0 gathers
// the results and keeps state.json, the learner reduces the statistics of every rank (the same
// model bit for bit as one process), and every rank reads the policy for the next stage from
// OUT_DIR, which must be a directory all ranks share.
//
// state.json (version 3; named fields; version 2 is read and upgraded) records each finished
// stage. --resume continues at whichever stage is pending and says which; a resumed run repeats
// no finished stage and gives the same policies as an uninterrupted one; the thread count changes
// nothing either.
#pragma once

#include <functional>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "forestpilot/core/progress.hpp"
#include "forestpilot/core/team.hpp"
#include "forestpilot/core/validity.hpp"
#include "forestpilot/dagger/rollout.hpp"
#include "forestpilot/data/recording.hpp"
#include "forestpilot/learning/learner.hpp"

namespace forestpilot {

// Which policy a run returns. imitation (the spec's, the default): the one with the lowest
// imitation loss on flights it flew itself. last: the last one trained, on all the data; for a
// network on command bins, whose decisive command errs more in squared error than a hesitant one
// while it flies farther (docs/learners.md#the-cnn-learner).
enum class PolicySelection { imitation, last };

// The 1-based policy `rule` picks from the policies' scores (the imitation loss of pi_n on its own
// flights, n = 1..N): imitation the lowest (ties: the earlier; none known: the last), last N.
int select_policy(const std::vector<double>& scores, PolicySelection rule);

struct DaggerOptions {
  std::string world = "park";  // preset or world .yaml
  sim::WideView view;          // the world's camera unless on (beyond the paper)
  std::uint64_t seed = 1;      // world and run seed
  int iterations = 3;
  double distance_per_iteration_m = 400.0;  // outdoors: split over flights_per_iteration
  int flights_per_iteration = 4;            // outdoors; the arena flies its scenarios
  double validation_distance_m = 0.0;       // flights of the last policy for selection; 0 = 1/2 of
                                            // an iteration's distance
  std::vector<double> beta;  // beta_n for n = 2, 3, ...; missing entries are 0 (the paper)
  PolicySelection select = PolicySelection::imitation;  // the policy the run returns
  int threads = 2;                                      // rollouts in parallel
  RolloutOptions rollout;                               // features, teacher, takeover
  // the train stage: null = grouped ridge regression with lambda chosen on held-out flights
  std::shared_ptr<const Learner> learner;
  std::string label_source = "expert";  // whose labels the policies learn and are scored on
  double label_fraction = 1.0;  // share of an iteration's frames that must be labelled to train
  RecorderOptions recording = default_recording();  // camera frames kept for relabelling
  std::string out_dir;
  bool resume = false;
  // Who flies the collect stage and the validation flights: empty = the simulator's rollouts;
  // field/drone_flight.hpp's drone_runner() flies them on a drone. `camera` is then the drone's
  // (recorded in the recordings, so the policies carry it); empty = the world's.
  FlightRunner runner;
  std::optional<CameraSpec> camera;
  // The processes of the run (core/team.hpp): null = this one alone. Every rank calls run_dagger
  // with the same options; the summary is complete on rank 0.
  const Team* team = nullptr;
  Validity is_valid() const;
  // JPEG frames (quality 90) at the camera size: what a person needs to relabel a flight.
  static RecorderOptions default_recording();
};

struct IterationSummary {
  int iteration = 0;
  std::string pilot;  // pilot in control
  int flights = 0;
  double distance_m = 0.0;
  int collisions = 0;
  std::int64_t interventions = 0;
  int flights_with_intervention = 0;  // scenarios (arena) or flights with at least one
  std::int64_t frames = 0;
  double imitation_mse = 0.0;  // of the pilot in control vs the teacher's labels while flying
                               // (NaN without: the teacher flew, or labels come afterwards)
  double seconds = 0.0;        // wall time of the rollouts and training
  std::int64_t labelled = 0;   // frames with a label of the run's source (label stage)
  std::string model_path;      // policy-N.json trained after this iteration
  FitSummary training;
  std::vector<FlightResult> results;  // this run only (empty for iterations resumed from disk)
};

struct DaggerSummary {
  std::vector<IterationSummary> iterations;
  // imitation MSE of pi_n on its own flights against the run's labels (n = 1..N; NaN: unknown)
  std::vector<double> policy_scores;
  // The last policy's own flights (validation.db, with takeover): its interventions are the
  // paper's "after the last iteration" (the arena: scenarios in which the teacher took over).
  IterationSummary validation;
  int best_policy = 0;  // 1-based
  PolicySelection selected_by = PolicySelection::imitation;
  std::string best_model_path;
  std::int64_t labelled_frames = 0;  // aggregated over all iterations
  // Not empty when the run stopped at a pending stage (labels missing): what it waits for. The
  // policies and scores above are then those of the finished iterations only.
  std::string pending;
  double seconds = 0.0;
  std::string brief() const;  // a table for the terminal
};

// The spec's flights of iteration `iteration` in `world` (outdoors: flights_per_iteration flights
// from separate start lines of the training area; the arena: its scenarios).
std::vector<RolloutSpec> iteration_flights(const sim::World& world, const DaggerOptions& options,
                                           int iteration, double distance_m);

// The recording of iteration `iteration` in a run's directory: OUT_DIR/iteration-N.db; the last
// policy's validation flights: OUT_DIR/validation.db.
std::string iteration_recording(const std::string& out_dir, int iteration);
std::string validation_recording(const std::string& out_dir);

// An iteration's summary as state.json keeps it, by name ({"iteration": 1, "pilot": "expert",
// ..., "imitation_mse": null when unknown}); the flight results and training are not part of it.
void to_json(nlohmann::json& j, const IterationSummary& summary);
void from_json(const nlohmann::json& j, IterationSummary& summary);

// Runs DAgger. Throws forestpilot::Error on invalid options, an out_dir that holds another run
// (without resume), or a resume whose options differ from the recorded ones.
DaggerSummary run_dagger(const DaggerOptions& options, const ProgressFn& progress = {});

// Behaviour cloning with (about) `frames` labelled frames, all flown by the teacher, trained once;
// files in options.out_dir as for DAgger (iteration-1.db, policy-1.json).
DaggerSummary run_behaviour_cloning(const DaggerOptions& options, std::int64_t frames,
                                    const ProgressFn& progress = {});

}  // namespace forestpilot
