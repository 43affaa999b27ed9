// Tests src/forestpilot/dagger/dagger.cpp: DAgger against behaviour cloning, resume, run
// directories, and determinism over thread counts.
#include "forestpilot/dagger/dagger.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <vector>

#include "../support/test_scale.hpp"
#include "forestpilot/core/error.hpp"
#include "forestpilot/dagger/lines.hpp"
#include "forestpilot/data/recording.hpp"
#include "forestpilot/eval/evaluate.hpp"
#include "forestpilot/learning/linear_model.hpp"
#include "query.hpp"
#include "test_worlds.hpp"

namespace forestpilot {
namespace {

namespace fs = std::filesystem;
using testing::read_bytes;
using testing::TempDir;

std::shared_ptr<const Learner> ridge(std::optional<double> lambda) {
  TrainerOptions t;
  t.lambda = lambda;
  return std::make_shared<RidgeLearner>(t);
}

// A short DAgger run in a small forest written to `dir`/world.yaml.
DaggerOptions small_run(const TempDir& dir, const std::string& out, double trees_per_m2 = 0.1) {
  const std::string world = dir.path("world.yaml");
  if (!fs::exists(world)) testing::write_text(world, testing::forest_yaml(trees_per_m2));
  DaggerOptions o;
  o.world = world;
  o.seed = 3;
  o.iterations = 2;
  o.distance_per_iteration_m = 30.0;
  o.flights_per_iteration = 2;
  o.validation_distance_m = 10.0;
  o.learner = ridge(100.0);
  o.threads = 2;
  o.rollout.features = testing::small_features();
  o.out_dir = dir.path(out);
  return o;
}

std::string policy_bytes(const DaggerOptions& o, int n) {
  const std::string p = (fs::path(o.out_dir) / ("policy-" + std::to_string(n) + ".json")).string();
  EXPECT_TRUE(fs::exists(p)) << p;
  return read_bytes(p);
}

// Compounding errors. With 0.25 s of command latency the expert's flights show only early,
// smooth avoidance; a policy cloned from them reacts late, drifts close to trees, and is then in
// states the expert never visited. DAgger labels those states. Both learners get the same number
// of labelled frames (about 3000) and fly the same test lines (160 m per run seed); the verdict is
// distance per failure summed over three run seeds, since one seed alone can go either way (six at
// full scale, scripts/measure.sh). Under the sanitizers one seed at a third of the distances
// checks the mechanism, not the verdict. The imitation loss on the pilot's own flights is not
// asserted: it does not rank them reliably.
TEST(Dagger, BeatsBehaviourCloningWhenLatencyCompoundsErrors) {
  TempDir dir("dagger_vs_cloning");
  const std::string world = dir.path("world.yaml");
  testing::write_text(world, testing::forest_yaml(0.1, "latency-forest", 0.25));
  MetricsTotals dagger_total, cloning_total, expert_total;
  const std::vector<std::uint64_t> seeds =
      testing::by_scale<std::vector<std::uint64_t>>({1}, {1, 2, 3}, {1, 2, 3, 4, 5, 6});
  const double scale = testing::by_scale(1.0 / 3.0, 1.0, 1.0);
  for (std::uint64_t seed : seeds) {
    DaggerOptions o;
    o.world = world;
    o.seed = seed;
    o.iterations = 3;
    o.distance_per_iteration_m = 100.0 * scale;
    o.flights_per_iteration = 2;
    o.validation_distance_m = 20.0 * scale;
    o.threads = 2;
    o.rollout.features = testing::small_features();
    o.recording.frames = FrameEncoding::none;
    o.out_dir = dir.path("dagger-" + std::to_string(seed));
    const DaggerSummary dagger = run_dagger(o);
    DaggerOptions b = o;
    b.out_dir = dir.path("cloning-" + std::to_string(seed));
    const DaggerSummary cloning = run_behaviour_cloning(b, dagger.labelled_frames);
    EXPECT_NEAR(static_cast<double>(cloning.labelled_frames),
                static_cast<double>(dagger.labelled_frames), 0.02 * dagger.labelled_frames);

    const auto w = sim::World::load(world, o.seed);
    EvaluationOptions eo;
    eo.distance_m = 40.0 * scale;
    eo.seeds = {1, 2, 3, 4};
    eo.rollout.features = o.rollout.features;
    eo.rollout.teacher = o.rollout.teacher;
    auto policy = [](const std::string& p, const std::string& name) {
      return policy_pilot_factory(load_policy(p), false, name);
    };
    const auto d = evaluate(w, policy(dagger.best_model_path, "dagger"), "dagger", eo);
    const auto c = evaluate(w, policy(cloning.best_model_path, "cloning"), "cloning", eo);
    const auto e = evaluate(w, {}, "expert", eo);
    std::printf("run seed %d\n%s", static_cast<int>(seed), metrics_table({d, c, e}).c_str());
    dagger_total += d.totals;
    cloning_total += c.totals;
    expert_total += e.totals;
  }
  const std::string sums = "DAgger " + dagger_total.per_failure().str() + ", cloning " +
                           cloning_total.per_failure().str() + ", expert " +
                           expert_total.per_failure().str();
  // the numbers behind the verdict
  std::printf("over %zu seeds: %s\n", seeds.size(), sums.c_str());
  EXPECT_GT(expert_total.distance_m, 0.0);
  if (testing::test_scale() == testing::TestScale::small) return;
  EXPECT_GT(dagger_total.distance_per_failure(), cloning_total.distance_per_failure()) << sums;
  EXPECT_GT(expert_total.distance_per_failure(), dagger_total.distance_per_failure()) << sums;
  EXPECT_GE(cloning_total.failure_count(), static_cast<int>(2 * seeds.size()))
      << "cloning should suffer here: " << sums;
}

// Iteration 1 is the expert's, iteration n is policy-(n-1)'s; recordings and policies are named
// by iteration; the data aggregates.
TEST(Dagger, IterationsFlyThePreviousPolicyAndAggregateTheirData) {
  TempDir dir("dagger_iterations");
  DaggerOptions o = small_run(dir, "run");
  const DaggerSummary s = run_dagger(o);
  ASSERT_EQ(s.iterations.size(), 2u);
  EXPECT_EQ(s.iterations[0].pilot, "expert");
  EXPECT_EQ(s.iterations[1].pilot, "policy-1");
  EXPECT_EQ(s.iterations[0].interventions, 0);
  EXPECT_TRUE(std::isnan(s.iterations[0].imitation_mse));
  EXPECT_FALSE(std::isnan(s.iterations[1].imitation_mse));
  EXPECT_EQ(s.iterations[0].flights, 2);
  EXPECT_GE(s.iterations[1].distance_m, 30.0);
  EXPECT_EQ(s.iterations[1].training.samples,
            s.iterations[0].frames + s.iterations[1].frames);  // every frame is labelled
  EXPECT_EQ(s.labelled_frames, s.iterations[1].training.samples);
  ASSERT_EQ(s.policy_scores.size(), 2u);
  EXPECT_EQ(s.policy_scores[0], s.iterations[1].imitation_mse);  // pi_1 on its own flights
  EXPECT_GE(s.best_policy, 1);
  EXPECT_LE(s.best_policy, 2);
  EXPECT_EQ(s.best_model_path, s.iterations[s.best_policy - 1].model_path);
  for (const char* f : {"iteration-1.db", "iteration-2.db", "policy-1.json", "policy-2.json",
                        "state.json", "validation.db"})
    EXPECT_TRUE(fs::exists(fs::path(o.out_dir) / f)) << f;
  EXPECT_FALSE(fs::exists(fs::path(o.out_dir) / "iteration-2.db.partial"));
  const std::string brief = s.brief();
  EXPECT_NE(brief.find("policy-1"), std::string::npos) << brief;
  EXPECT_NE(brief.find("best policy: policy-"), std::string::npos) << brief;
}

// The spec's rule returns the policy that imitates the expert best on its own flights; `last`
// returns the last, whatever the scores.
TEST(Dagger, SelectionByImitationPicksTheLowestScoreAndLastPicksTheLast) {
  const double unknown = std::nan("");
  using enum PolicySelection;
  EXPECT_EQ(select_policy({0.05, 0.07, 0.06}, imitation), 1);
  EXPECT_EQ(select_policy({0.09, 0.07, 0.07}, imitation), 2);  // ties: the earlier
  EXPECT_EQ(select_policy({unknown, unknown}, imitation), 2);  // none known: the last
  EXPECT_EQ(select_policy({0.05, 0.07, 0.06}, last), 3);
}

// A run of 2 iterations resumed to 3 equals a fresh run of 3: same policies, byte for byte, and
// the same policy scores and selection.
TEST(Dagger, ResumeGivesTheSameResultAsAnUninterruptedRun) {
  // Both runs use the same directory (one after the other), since a policy file names the
  // recordings it was trained on.
  TempDir dir("dagger_resume");
  DaggerOptions fresh = small_run(dir, "run");
  fresh.iterations = 3;
  const DaggerSummary f = run_dagger(fresh);
  std::vector<std::string> fresh_policies;
  for (int n = 1; n <= 3; ++n) fresh_policies.push_back(policy_bytes(fresh, n));
  fs::rename(fresh.out_dir, dir.path("fresh"));

  DaggerOptions part = small_run(dir, "run");
  part.iterations = 2;
  run_dagger(part);
  const std::string policy2 = policy_bytes(part, 2);
  DaggerOptions more = part;
  more.iterations = 3;
  more.resume = true;
  const DaggerSummary r = run_dagger(more);

  for (int n = 1; n <= 3; ++n)
    EXPECT_TRUE(policy_bytes(more, n) == fresh_policies[n - 1]) << "policy-" << n << " differs";
  EXPECT_TRUE(policy_bytes(more, 2) == policy2) << "the finished iteration 2 was repeated";
  EXPECT_TRUE(r.iterations[0].results.empty());
  EXPECT_TRUE(r.iterations[1].results.empty());
  EXPECT_FALSE(r.iterations[2].results.empty());
  EXPECT_EQ(r.labelled_frames, f.labelled_frames);
  ASSERT_EQ(r.policy_scores.size(), 3u);
  ASSERT_EQ(f.policy_scores.size(), 3u);
  for (int n = 0; n < 3; ++n)
    EXPECT_EQ(r.policy_scores[n], f.policy_scores[n]) << "score of policy-" << n + 1;
  EXPECT_EQ(r.best_policy, f.best_policy);

  // the last policy's validation pass, flown once and then read back from state.json
  EXPECT_EQ(f.validation.iteration, 3);
  EXPECT_EQ(f.validation.pilot, "policy-3");
  EXPECT_GT(f.validation.flights, 0);
  EXPECT_GT(f.validation.frames, 0);
  const DaggerSummary again = run_dagger(more);
  EXPECT_TRUE(again.validation.results.empty());
  for (const DaggerSummary* s : {&r, &again}) {
    EXPECT_EQ(s->validation.flights, f.validation.flights);
    EXPECT_EQ(s->validation.frames, f.validation.frames);
    EXPECT_EQ(s->validation.interventions, f.validation.interventions);
    EXPECT_EQ(s->validation.flights_with_intervention, f.validation.flights_with_intervention);
    EXPECT_EQ(s->validation.collisions, f.validation.collisions);
    EXPECT_DOUBLE_EQ(s->validation.distance_m, f.validation.distance_m);
  }
}

TEST(Dagger, ARunDirectoryIsNotReusedWithoutResumeNorResumedWithOtherOptions) {
  TempDir dir("dagger_dirs");
  DaggerOptions o = small_run(dir, "run");
  o.iterations = 1;
  o.distance_per_iteration_m = 10.0;
  o.validation_distance_m = 5.0;
  run_dagger(o);
  ASSERT_TRUE(fs::exists(fs::path(o.out_dir) / "state.json"));
  const std::string before = read_bytes((fs::path(o.out_dir) / "policy-1.json").string());

  auto message = [](const DaggerOptions& opts) -> std::string {
    try {
      run_dagger(opts);
    } catch (const Error& e) {
      return e.what();
    }
    return "";
  };
  const std::string again = message(o);
  EXPECT_NE(again.find("resume"), std::string::npos) << "no error or: " << again;

  DaggerOptions other_seed = o;
  other_seed.resume = true;
  other_seed.seed = 4;
  EXPECT_NE(message(other_seed).find("other options"), std::string::npos);
  DaggerOptions other_lambda = o;
  other_lambda.resume = true;
  other_lambda.learner = ridge(10.0);
  EXPECT_NE(message(other_lambda).find("other options"), std::string::npos);
  DaggerOptions other_grid = o;
  other_grid.resume = true;
  other_grid.rollout.features.grid_x = 4;
  EXPECT_NE(message(other_grid).find("other options"), std::string::npos);
  DaggerOptions other_distance = o;
  other_distance.resume = true;
  other_distance.distance_per_iteration_m = 12.0;
  EXPECT_NE(message(other_distance).find("other options"), std::string::npos);
  // nothing was overwritten by the refused runs
  EXPECT_EQ(read_bytes((fs::path(o.out_dir) / "policy-1.json").string()), before);
  // the same options with resume: accepted, nothing to do
  DaggerOptions same = o;
  same.resume = true;
  same.threads = 1;  // the thread count is not part of the run's identity
  EXPECT_EQ(message(same), "");
}

// A crash mid-iteration leaves iteration-N.db.partial: the resumed run flies that iteration again
// and the partial file is gone. An iteration recorded as done whose files are missing is an error.
TEST(Dagger, ResumeRedoesAnInterruptedIterationAndChecksFinishedOnes) {
  TempDir dir("dagger_partial");
  DaggerOptions o = small_run(dir, "run");
  o.iterations = 1;
  o.distance_per_iteration_m = 10.0;
  o.validation_distance_m = 5.0;
  run_dagger(o);
  const fs::path run(o.out_dir);
  testing::write_text((run / "iteration-2.db.partial").string(), "half a recording");
  DaggerOptions more = o;
  more.iterations = 2;
  more.resume = true;
  const DaggerSummary s = run_dagger(more);
  ASSERT_EQ(s.iterations.size(), 2u);
  EXPECT_FALSE(s.iterations[1].results.empty());
  EXPECT_FALSE(fs::exists(run / "iteration-2.db.partial"));
  EXPECT_TRUE(fs::exists(run / "iteration-2.db"));
  EXPECT_TRUE(fs::exists(run / "policy-2.json"));

  // a lost policy file is trained again (its stage is pending); a lost recording is an error
  const std::string policy1 = read_bytes((run / "policy-1.json").string());
  fs::remove(run / "policy-1.json");
  run_dagger(more);
  EXPECT_EQ(read_bytes((run / "policy-1.json").string()), policy1);
  fs::remove(run / "iteration-1.db");
  try {
    run_dagger(more);
    ADD_FAILURE() << "a finished iteration without its recording was accepted";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("missing"), std::string::npos) << e.what();
  }
}

// beta_2 = 1: in iteration 2 the expert's label is executed on every frame although policy-1 is
// in control; with beta 0 the policy's own commands fly.
TEST(Dagger, BetaOneExecutesTheExpertsLabels) {
  TempDir dir("dagger_beta");
  DaggerOptions o = small_run(dir, "beta1");
  o.beta = {1.0};
  o.rollout.safety_takeover = false;
  run_dagger(o);
  const std::string db1 = (fs::path(o.out_dir) / "iteration-2.db").string();
  const auto mixed = testing::query_row(
      db1, std::string("SELECT COUNT(*), SUM(command = expert_label), "
                       "SUM(policy_command <> expert_label), SUM(intervention) FROM ") +
               testing::kFramesWithExpertLabel);
  ASSERT_EQ(mixed.size(), 4u);
  EXPECT_GT(mixed[0], 250.0);
  EXPECT_EQ(mixed[1], mixed[0]);
  EXPECT_GT(mixed[2], 0.0);  // the policy did propose something else
  EXPECT_EQ(mixed[3], 0.0);

  DaggerOptions plain = o;
  plain.beta = {};
  plain.out_dir = dir.path("beta0");
  run_dagger(plain);
  const auto own = testing::query_row((fs::path(plain.out_dir) / "iteration-2.db").string(),
                                      "SELECT COUNT(*), SUM(command = policy_command) FROM frames");
  ASSERT_EQ(own.size(), 2u);
  EXPECT_EQ(own[1], own[0]);
}

TEST(Dagger, ThreadCountDoesNotChangeThePolicies) {
  TempDir dir("dagger_threads");
  DaggerOptions one = small_run(dir, "run");
  one.threads = 1;
  one.flights_per_iteration = 3;
  one.learner = ridge(std::nullopt);  // the lambda search too
  const DaggerSummary a = run_dagger(one);
  std::vector<std::string> policies;
  for (int n = 1; n <= 2; ++n) policies.push_back(policy_bytes(one, n));
  fs::rename(one.out_dir, dir.path("one"));
  DaggerOptions two = one;
  two.threads = 2;
  const DaggerSummary b = run_dagger(two);
  for (int n = 1; n <= 2; ++n)
    EXPECT_TRUE(policy_bytes(two, n) == policies[n - 1]) << "policy-" << n << " differs";
  EXPECT_EQ(a.policy_scores, b.policy_scores);
  EXPECT_EQ(a.iterations[1].interventions, b.iterations[1].interventions);
  EXPECT_GT(a.iterations[1].flights, 2);
}

// The extensions beyond the paper keep per-flight state only: the thread count changes nothing.
TEST(Dagger, ThreadCountDoesNotChangeThePoliciesBeyondThePaper) {
  TempDir dir("dagger_threads_beyond");
  DaggerOptions one = small_run(dir, "run");
  one.threads = 1;
  one.flights_per_iteration = 3;
  one.rollout.features.memory_s = {0.5, 2.0};
  one.rollout.features.lookahead_s = 0.1;
  one.view = {150.0, 3};
  const DaggerSummary a = run_dagger(one);
  std::vector<std::string> policies;
  for (int n = 1; n <= 2; ++n) policies.push_back(policy_bytes(one, n));
  EXPECT_NE(policies[1].find("memory_2s"), std::string::npos);
  EXPECT_NE(policies[1].find("\"views\": 3"), std::string::npos);
  fs::rename(one.out_dir, dir.path("one"));
  DaggerOptions two = one;
  two.threads = 2;
  const DaggerSummary b = run_dagger(two);
  for (int n = 1; n <= 2; ++n)
    EXPECT_TRUE(policy_bytes(two, n) == policies[n - 1]) << "policy-" << n << " differs";
  EXPECT_EQ(a.policy_scores, b.policy_scores);
}

TEST(Dagger, BehaviourCloningFliesTheExpertForAboutTheFrames) {
  TempDir dir("cloning");
  DaggerOptions o = small_run(dir, "bc");
  const DaggerSummary s = run_behaviour_cloning(o, 400);
  ASSERT_EQ(s.iterations.size(), 1u);
  EXPECT_EQ(s.iterations[0].pilot, "expert");
  EXPECT_EQ(s.iterations[0].interventions, 0);
  EXPECT_NEAR(static_cast<double>(s.labelled_frames), 400.0, 20.0);
  EXPECT_TRUE(fs::exists(fs::path(o.out_dir) / "policy-1.json"));
  EXPECT_THROW(run_behaviour_cloning(o, 0), Error);
}

// Labels every frame of iteration `it` of the run with `value`, as a person relabelling in the
// browser would (source "human").
// Labels every frame of the recording `db` with `value`, as a person would (source "human").
void label_recording(const std::string& db, double value) {
  std::vector<LabelRecord> labels;
  {
    const RecordingReader reader(db);
    reader.for_each_sample({.require_label = false}, [&](const Sample& s) {
      labels.push_back({{s.segment_id, s.frame_index}, value});
    });
  }
  Recorder rec(db, RecordingReader(db).layout(), {});
  rec.write_labels("human", "test pilot", labels);
}

void label_iteration(const DaggerOptions& o, int it, double value) {
  label_recording((fs::path(o.out_dir) / ("iteration-" + std::to_string(it) + ".db")).string(),
                  value);
}

// The three stages: with labels of a source that is not written while flying, every iteration
// stops at its label stage until the labels are there, then trains on them alone; --resume goes
// on at the pending stage and never flies a collected iteration again.
TEST(Dagger, WaitsForLabelsOfItsSourceThenTrainsOnThem) {
  TempDir dir("dagger_stages");
  DaggerOptions o = small_run(dir, "run");
  o.label_source = "human";
  o.recording.frames = FrameEncoding::jpeg;
  const DaggerSummary first = run_dagger(o);
  ASSERT_FALSE(first.pending.empty());
  EXPECT_NE(first.pending.find("iteration 1/2 waits for labels: 0 of"), std::string::npos)
      << first.pending;
  EXPECT_NE(first.pending.find("'human'"), std::string::npos) << first.pending;
  EXPECT_FALSE(fs::exists(fs::path(o.out_dir) / "policy-1.json"));
  const std::string db1 = (fs::path(o.out_dir) / "iteration-1.db").string();
  ASSERT_TRUE(fs::exists(db1));
  // the frames are there to relabel, and the simulated expert's labels too
  EXPECT_GT(testing::query_row(db1, "SELECT COUNT(*) FROM frame_images")[0], 100.0);
  EXPECT_EQ(testing::query_row(db1, "SELECT COUNT(*) FROM labels WHERE source = 'expert'")[0],
            testing::query_row(db1, "SELECT COUNT(*) FROM frames")[0]);

  // resumed without labels: still waiting, nothing flown again
  DaggerOptions again = o;
  again.resume = true;
  std::vector<std::string> lines;
  const DaggerSummary waiting =
      run_dagger(again, [&](std::string_view l) { lines.emplace_back(l); });
  EXPECT_FALSE(waiting.pending.empty());
  EXPECT_TRUE(waiting.iterations[0].results.empty()) << "iteration 1 was flown again";
  ASSERT_FALSE(lines.empty());
  EXPECT_NE(lines.front().find("iteration 1, stage label"), std::string::npos) << lines.front();

  // a person labels iteration 1 (a constant command, to see it in the policy): it trains on
  // those labels, iteration 2 is flown by policy-1, then waits in turn
  label_iteration(o, 1, 0.3);
  const DaggerSummary second = run_dagger(again);
  EXPECT_NE(second.pending.find("iteration 2/2 waits"), std::string::npos) << second.pending;
  const auto p1 = load_policy((fs::path(o.out_dir) / "policy-1.json").string());
  std::vector<float> x(o.rollout.features.layout().dim(), 0.0f);
  const auto* linear = dynamic_cast<const LinearPolicy*>(p1.get());
  ASSERT_NE(linear, nullptr);
  EXPECT_NEAR(linear->offset(), 0.3, 1e-6);    // the mean label: the person's, not the expert's
  ASSERT_TRUE(p1->info().camera.has_value());  // the world's camera
  const sim::World world = sim::World::load(o.world, o.seed);
  const auto& camera = world.params().camera;
  EXPECT_EQ(p1->info().camera->width, camera.width);
  EXPECT_EQ(p1->info().camera->rate_hz, camera.rate_hz);

  label_iteration(o, 2, 0.3);
  const DaggerSummary done = run_dagger(again);
  EXPECT_TRUE(done.pending.empty()) << done.pending;
  EXPECT_TRUE(done.iterations[0].results.empty());
  EXPECT_TRUE(done.iterations[1].results.empty());
  EXPECT_TRUE(fs::exists(fs::path(o.out_dir) / "policy-2.json"));
  EXPECT_EQ(done.iterations[1].training.samples,
            done.iterations[0].frames + done.iterations[1].frames);
}

// Policy selection scores against the run's teacher, not the simulated expert: with labels of a
// person (source "human", written afterwards) policy 1's score is its loss against those labels
// on iteration 2's frames, the last policy has no score until its validation flights are
// labelled too, and the best policy is chosen among the known scores.
TEST(Dagger, PolicySelectionScoresAgainstTheRunsLabelsNotTheSimulatedExpert) {
  TempDir dir("dagger_selection");
  DaggerOptions o = small_run(dir, "run");
  o.label_source = "human";
  o.recording.frames = FrameEncoding::none;
  ASSERT_FALSE(run_dagger(o).pending.empty());
  DaggerOptions again = o;
  again.resume = true;
  label_iteration(o, 1, 0.3);
  ASSERT_FALSE(run_dagger(again).pending.empty());
  label_iteration(o, 2, 0.3);
  const DaggerSummary done = run_dagger(again);
  ASSERT_TRUE(done.pending.empty()) << done.pending;
  ASSERT_EQ(done.policy_scores.size(), 2u);
  const std::string db2 = (fs::path(o.out_dir) / "iteration-2.db").string();
  const std::string against = " FROM frames f JOIN labels l USING (segment_id, frame_index) WHERE ";
  const double vs_person = testing::query_row(
      db2, "SELECT AVG((f.policy_command - l.value) * (f.policy_command - l.value))" + against +
               "l.source = 'human'")[0];
  const double vs_expert = testing::query_row(
      db2, "SELECT AVG((f.policy_command - l.value) * (f.policy_command - l.value))" + against +
               "l.source = 'expert'")[0];
  EXPECT_NEAR(done.policy_scores[0], vs_person, 1e-12);
  EXPECT_GT(std::abs(vs_person - vs_expert), 1e-3) << "the test cannot tell the two apart";
  EXPECT_NEAR(done.iterations[1].imitation_mse, vs_expert, 1e-9);  // the flight's own loss
  EXPECT_TRUE(std::isnan(done.policy_scores[1]))
      << "validation flights without the person's labels";
  EXPECT_EQ(done.best_policy, 1);

  // the person labels the validation flights: the last policy is scored too
  label_recording((fs::path(o.out_dir) / "validation.db").string(), 0.3);
  const DaggerSummary scored = run_dagger(again);
  EXPECT_TRUE(scored.iterations[1].results.empty());  // nothing flown again
  const double validation =
      testing::query_row((fs::path(o.out_dir) / "validation.db").string(),
                         "SELECT AVG((f.policy_command - l.value) * (f.policy_command - l.value))" +
                             against + "l.source = 'human'")[0];
  EXPECT_NEAR(scored.policy_scores[1], validation, 1e-12);
  EXPECT_EQ(scored.best_policy, validation < scored.policy_scores[0] ? 2 : 1);
}

// state.json of version 2 (written before the teacher registry: the expert's settings with
// arrays) is still resumed; an unknown version fails with one line naming the file and the fix.
TEST(Dagger, ResumesAStateOfVersion2AndRefusesAnUnknownOne) {
  TempDir dir("dagger_state_v2");
  DaggerOptions o = small_run(dir, "run");
  o.iterations = 1;
  o.recording.frames = FrameEncoding::none;
  const DaggerSummary first = run_dagger(o);
  ASSERT_TRUE(first.pending.empty());
  const auto state_path = fs::path(o.out_dir) / "state.json";
  nlohmann::json state = nlohmann::json::parse(read_bytes(state_path.string()));
  EXPECT_EQ(state.at("version"), 3);
  EXPECT_EQ(state.at("options").at("teacher").at("name"), "expert");
  // the same run as version 2 wrote it
  const nlohmann::json e = state["options"]["teacher"]["settings"];
  state["version"] = 2;
  state["options"].erase("teacher");
  state["options"]["expert"] = {
      {"horizon_s", e["horizon_s"]},
      {"switch_s", e["switch_s"]},
      {"step_s", e["step_s"]},
      {"command_levels", e["command_levels"]},
      {"knowledge", e["knowledge"]},
      {"memory_s", e["memory_s"]},
      {"view_range_m", e["view_range_m"]},
      {"safety_margin_m", e["safety_margin_m"]},
      {"room_distance_m", e["room_distance_m"]},
      {"weights",
       {e["w_clearance"], e["w_room"], e["w_deviation"], e["w_effort"], e["w_smoothness"]}},
      {"blend_temperature", e["blend_temperature"]},
      {"takeover", {e["takeover_lookahead_s"], e["takeover_margin_m"]}},
      {"imperfections", {e["reaction_delay_s"], e["noise_stddev"], e["overcorrection_gain"]}}};
  testing::write_text(state_path.string(), state.dump(2));
  DaggerOptions again = o;
  again.resume = true;
  const DaggerSummary resumed = run_dagger(again);
  EXPECT_TRUE(resumed.pending.empty());
  EXPECT_TRUE(resumed.iterations[0].results.empty()) << "iteration 1 was flown again";
  EXPECT_EQ(resumed.best_model_path, first.best_model_path);
  EXPECT_EQ(resumed.policy_scores, first.policy_scores);
  // a version this forestpilot does not know
  state["version"] = 9;
  testing::write_text(state_path.string(), state.dump(2));
  try {
    run_dagger(again);
    FAIL() << "a state of version 9 was resumed";
  } catch (const Error& err) {
    const std::string what = err.what();
    EXPECT_NE(what.find(state_path.string()), std::string::npos) << what;
    EXPECT_NE(what.find("version 9"), std::string::npos) << what;
    EXPECT_NE(what.find("another --out"), std::string::npos) << what;
    EXPECT_EQ(what.find('\n'), std::string::npos) << what;
  }
}

// A second learner, written here without touching dagger/ or eval/: the mean label as a constant
// command, in a file format of its own registered with the policy registry.
class MeanLearner : public Learner {
 public:
  std::string name() const override { return "mean"; }
  nlohmann::json fingerprint() const override { return {{"learner", "mean"}}; }
  // (one process only: a learner that shares its work over the ranks of an MPI job uses the team)
  using Learner::fit;
  FitSummary fit(const Dataset& data, const std::string& path, const ProgressFn&,
                 const Team&) const override {
    double sum = 0.0;
    std::int64_t n = 0;
    data.for_each([&](int, std::span<const float>, double label) {
      sum += label;
      ++n;
    });
    nlohmann::json j = {{"format", "test-mean-command"},
                        {"version", 1},
                        {"layout", data.layout().to_json()},
                        {"camera", camera_to_json(*data.camera())},
                        {"command", sum / static_cast<double>(n)}};
    std::ofstream(path) << j.dump();
    FitSummary s;
    s.learner = name();
    s.policy_path = path;
    s.samples = n;
    return s;
  }
};

class MeanPolicy : public Policy {
 public:
  MeanPolicy(const nlohmann::json& j, const std::string& path)
      : info_{"test-mean-command", 1, FeatureLayout::from_json(j.at("layout"), path),
              camera_from_json(j.at("camera"), path), path},
        command_(j.at("command").get<double>()) {}
  const PolicyInfo& info() const override { return info_; }
  double predict(const PolicyInput&) const override { return command_; }

 private:
  PolicyInfo info_;
  double command_;
};

TEST(Dagger, ASecondLearnerPlugsInThroughTheRegistries) {
  register_policy_format("test-mean-command", [](const nlohmann::json& j, const std::string& p) {
    return std::make_shared<const MeanPolicy>(j, p);
  });
  register_learner("mean", [](const nlohmann::json&) { return std::make_unique<MeanLearner>(); });
  TempDir dir("dagger_second_learner");
  DaggerOptions o = small_run(dir, "run");
  o.learner = make_learner("mean");
  const DaggerSummary s = run_dagger(o);
  ASSERT_TRUE(s.pending.empty()) << s.pending;
  EXPECT_EQ(s.iterations[1].pilot, "policy-1");
  EXPECT_EQ(s.iterations[1].training.learner, "mean");
  const auto p2 = load_policy(s.iterations[1].model_path);
  EXPECT_EQ(p2->info().format, "test-mean-command");
  EXPECT_EQ(p2->attribution(), nullptr);
  // policy-1 flew iteration 2: every executed command without intervention is its constant
  const std::string db2 = (fs::path(o.out_dir) / "iteration-2.db").string();
  const auto row = testing::query_row(
      db2, "SELECT COUNT(DISTINCT policy_command), MIN(policy_command) FROM frames");
  ASSERT_EQ(row.size(), 2u);
  EXPECT_EQ(row[0], 1.0);
  const auto p1 = load_policy(s.iterations[0].model_path);
  std::vector<float> x(o.rollout.features.layout().dim(), 0.0f);
  EXPECT_NEAR(row[1], p1->predict({.features = x}), 1e-12);
  // evaluation takes it like any other pilot
  EvaluationOptions eo;
  eo.distance_m = 5.0;
  eo.seeds = {1};
  eo.rollout.features = o.rollout.features;
  const auto r = evaluate(sim::World::load(o.world, o.seed),
                          policy_pilot_factory(p2, false, "mean"), "mean", eo);
  EXPECT_GE(r.totals.distance_m, 5.0);
  EXPECT_THROW(make_learner("boosted-trees"), Error);
}

// Training lines are in the training area by construction: more lines than it holds is an error
// before anything flies, not a training flight over the test lines.
TEST(Dagger, TrainingLinesNeverReachTheTestArea) {
  TempDir dir("dagger_lines");
  DaggerOptions o = small_run(dir, "run");
  o.iterations = 41;
  o.flights_per_iteration = 5;  // 205 lines of 100 m: past y = 20 km
  try {
    run_dagger(o);
    FAIL() << "no error";
  } catch (const Error& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("training area"), std::string::npos) << m;
    EXPECT_NE(m.find("41 iterations of 5 flights"), std::string::npos) << m;
  }
  EXPECT_FALSE(fs::exists(fs::path(o.out_dir) / "iteration-1.db"));
  o.iterations = 40;  // 200 lines: the whole training area, accepted
  const auto world = sim::World::load(o.world, o.seed);
  const auto last = iteration_flights(world, o, 40, 100.0);
  EXPECT_LT(last.back().start_y_m, kTestAreaStart_m);
  for (const auto& spec : last) EXPECT_GE(spec.start_y_m, 0.0);
}

TEST(Dagger, InvalidOptionsNameTheField) {
  DaggerOptions o;
  o.out_dir = "x";
  EXPECT_TRUE(o.is_valid()) << o.is_valid().message();
  o.iterations = 0;
  EXPECT_EQ(o.is_valid().message(), "iterations must be at least 1");
  o = DaggerOptions{};
  o.out_dir = "x";
  o.beta = {0.5, 1.5};
  EXPECT_EQ(o.is_valid().message(), "beta must be in [0, 1] (every iteration's)");
  // a nested struct's field comes with its path
  o.beta = {};
  o.rollout.features.memory_s = {2.0, 0.5};
  const Validity nested = o.is_valid();
  ASSERT_FALSE(nested);
  EXPECT_EQ(nested.invalid().field, "rollout.features.memory_s");
  o = DaggerOptions{};
  EXPECT_EQ(o.is_valid().message(), "out_dir must be given");
  EXPECT_THROW(run_dagger(o), Error);
}

}  // namespace
}  // namespace forestpilot
