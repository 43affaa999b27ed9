// Tests src/forestpilot/dagger/dagger.cpp: DAgger against behaviour cloning, resume, run
// directories, and determinism over thread counts.
#include "forestpilot/dagger/dagger.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>

#include "forestpilot/core/error.hpp"
#include "forestpilot/eval/evaluate.hpp"
#include "query.hpp"
#include "test_worlds.hpp"

namespace forestpilot {
namespace {

namespace fs = std::filesystem;
using testing::read_bytes;
using testing::TempDir;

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
  o.lambda = 100.0;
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

// Compounding errors (issue 4). With 0.25 s of command latency the expert's flights show only
// early, smooth avoidance; a policy cloned from them reacts late, drifts close to trees, and is
// then in states the expert never visited. DAgger labels those states. Both learners get the
// same number of labelled frames (about 3000) and fly the same test lines (160 m); the verdict is
// distance per failure. Run seed 1: DAgger 1 failure, cloning 10. Over run seeds 1-5 of this
// exact setting DAgger had 1/2/2/5/0 failures against cloning's 10/4/10/2/10. The imitation loss
// on the pilot's own flights is not asserted: it favoured DAgger on only 2 of those 5 seeds
// (seed 1: 0.237 against 0.312).
TEST(Dagger, BeatsBehaviourCloningWhenLatencyCompoundsErrors) {
  TempDir dir("dagger_vs_cloning");
  const std::string world = dir.path("world.yaml");
  testing::write_text(world, testing::forest_yaml(0.1, "latency-forest", 0.25));
  DaggerOptions o;
  o.world = world;
  o.seed = 1;
  o.iterations = 3;
  o.distance_per_iteration_m = 100.0;
  o.flights_per_iteration = 2;
  o.validation_distance_m = 20.0;
  o.threads = 2;
  o.rollout.features = testing::small_features();
  o.out_dir = dir.path("dagger");
  const DaggerSummary dagger = run_dagger(o);
  DaggerOptions b = o;
  b.out_dir = dir.path("cloning");
  const DaggerSummary cloning = run_behaviour_cloning(b, dagger.labelled_frames);
  EXPECT_NEAR(static_cast<double>(cloning.labelled_frames),
              static_cast<double>(dagger.labelled_frames), 0.02 * dagger.labelled_frames);

  const auto w = sim::World::load(world, o.seed);
  EvaluationOptions eo;
  eo.distance_m = 40.0;
  eo.seeds = {1, 2, 3, 4};
  eo.rollout.features = o.rollout.features;
  eo.rollout.expert = o.rollout.expert;
  auto load = [](const std::string& p) {
    return std::make_shared<const LinearModel>(LinearModel::load(p));
  };
  const auto d = evaluate(w, Controller::policy, load(dagger.best_model_path), "dagger", eo);
  const auto c = evaluate(w, Controller::policy, load(cloning.best_model_path), "cloning", eo);
  const auto e = evaluate(w, Controller::expert, nullptr, "expert", eo);
  const std::string table = metrics_table({d, c, e});
  std::printf("%s", table.c_str());  // the numbers behind the verdict, in the test log
  EXPECT_GT(d.totals.distance_per_failure(), c.totals.distance_per_failure()) << table;
  EXPECT_GT(e.totals.distance_per_failure(), d.totals.distance_per_failure()) << table;
  EXPECT_GE(c.totals.failure_count(), 2) << "cloning should suffer here\n" << table;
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
  other_lambda.lambda = 10.0;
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

  fs::remove(run / "policy-1.json");
  try {
    run_dagger(more);
    ADD_FAILURE() << "a finished iteration without its policy file was accepted";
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
      db1,
      "SELECT COUNT(*), SUM(command = expert_label), SUM(policy_command <> expert_label), "
      "SUM(intervention) FROM frames");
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
  one.lambda.reset();  // the lambda search too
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

TEST(Dagger, InvalidOptionsNameTheField) {
  DaggerOptions o;
  o.out_dir = "x";
  std::string why;
  EXPECT_TRUE(o.is_valid(&why)) << why;
  o.iterations = 0;
  EXPECT_FALSE(o.is_valid(&why));
  EXPECT_NE(why.find("iterations"), std::string::npos);
  o = DaggerOptions{};
  o.out_dir = "x";
  o.beta = {0.5, 1.5};
  EXPECT_FALSE(o.is_valid(&why));
  EXPECT_NE(why.find("beta"), std::string::npos);
  o = DaggerOptions{};
  EXPECT_FALSE(o.is_valid(&why));
  EXPECT_NE(why.find("out_dir"), std::string::npos);
  EXPECT_THROW(run_dagger(o), Error);
}

}  // namespace
}  // namespace forestpilot
