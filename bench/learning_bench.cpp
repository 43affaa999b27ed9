// Benchmarks of the learner at the paper's dimension (d = 6099): accumulating sufficient
// statistics (samples per second), one ridge solve, and training end to end from a recording.
//
//     build/bench/learning_bench --benchmark_filter=Accumulate
//     build/bench/learning_bench --benchmark_filter=TrainRecording/100000   # 2.4 GB of /tmp
//
// Times are wall-clock (OpenBLAS runs on 2 threads). Peak memory (resident set, MB) is reported as
// the counter peak_rss_mb of the process so far.
#include <benchmark/benchmark.h>
#include <sys/resource.h>
#include <unistd.h>

#include <filesystem>
#include <vector>

#include "forestpilot/core/rng.hpp"
#include "forestpilot/data/datasets.hpp"
#include "forestpilot/learning/ridge.hpp"
#include "forestpilot/learning/statistics.hpp"
#include "forestpilot/learning/trainer.hpp"

namespace forestpilot {
namespace {

double peak_rss_mb() {
  rusage usage{};
  getrusage(RUSAGE_SELF, &usage);
  return static_cast<double>(usage.ru_maxrss) / 1024.0;
}

// A pool of random feature vectors of the paper's layout, cycled through (drawing fresh normals
// for every sample would cost more than the statistics).
struct Pool {
  FeatureLayout layout = FeatureLayout::paper();
  int size = 2048;
  std::vector<float> x;
  std::vector<double> y;
  Pool() : x(static_cast<std::size_t>(size) * layout.dim()), y(size) {
    Rng rng(1, "learning-bench");
    for (auto& v : x) v = static_cast<float>(rng.normal());
    for (int i = 0; i < size; ++i) y[i] = 0.1 * x[static_cast<std::size_t>(i) * layout.dim()];
  }
  std::span<const float> row(std::int64_t i) const {
    const std::size_t d = layout.dim();
    return {x.data() + static_cast<std::size_t>(i % size) * d, d};
  }
};

const Pool& pool() {
  static const Pool p;
  return p;
}

void BM_Accumulate(benchmark::State& state) {
  const Pool& p = pool();
  const auto precision = state.range(0) == 32 ? BatchPrecision::kFloat32 : BatchPrecision::kFloat64;
  SufficientStatistics stats(p.layout.dim(), {.batch_size = 1024, .precision = precision});
  std::int64_t i = 0;
  for (auto _ : state) {
    // one full batch per iteration
    for (int k = 0; k < 1024; ++k, ++i) stats.add(p.row(i), p.y[i % p.size]);
  }
  state.SetItemsProcessed(i);
  state.counters["peak_rss_mb"] = peak_rss_mb();
}
BENCHMARK(BM_Accumulate)
    ->Arg(32)
    ->Arg(64)
    ->Unit(benchmark::kMillisecond)
    ->MinTime(2.0)
    ->UseRealTime();

void BM_RidgeSolve(benchmark::State& state) {
  const Pool& p = pool();
  SufficientStatistics stats(p.layout.dim());
  for (std::int64_t i = 0; i < 8192; ++i) stats.add(p.row(i), p.y[i % p.size]);
  stats.flush();
  const SufficientStatistics* parts[] = {&stats};
  const Normalization norm = Normalization::from_statistics(parts);
  RidgeSystem system(parts, norm, group_penalty(p.layout));
  for (auto _ : state) benchmark::DoNotOptimize(system.solve(100.0).bias);
  state.counters["peak_rss_mb"] = peak_rss_mb();
}
BENCHMARK(BM_RidgeSolve)->Unit(benchmark::kMillisecond)->Iterations(3)->UseRealTime();

// Training end to end on a recording of range(0) frames in 50 flights: reading, statistics,
// 11 lambda solves on held-out flights, refit. The recording is written once (not timed).
void BM_TrainRecording(benchmark::State& state) {
  const Pool& p = pool();
  const std::int64_t frames = state.range(0);
  const std::string path = (std::filesystem::temp_directory_path() /
                            ("forestpilot_learning_bench_" + std::to_string(frames) + ".db"))
                               .string();
  if (!std::filesystem::exists(path)) {
    Recorder rec(path, p.layout, {.world = "bench", .seed = 1});
    const std::int64_t per_flight = frames / 50;
    for (std::int64_t i = 0; i < frames; ++i) {
      if (i % per_flight == 0) {
        if (rec.segment_open()) rec.commit_segment();
        rec.begin_segment({.flight_id = i / per_flight + 1, .iteration = 1, .pilot = "expert"});
      }
      rec.add_frame({.frame_index = i, .features = p.row(i), .expert_label = p.y[i % p.size]});
    }
    rec.commit_segment();
  }
  TrainingSummary summary;
  for (auto _ : state) summary = train_on_recordings({path}, {}, {}).summary;
  state.SetItemsProcessed(frames * static_cast<std::int64_t>(state.iterations()));
  state.counters["accumulate_s"] = summary.accumulate_seconds;
  state.counters["solve_s"] = summary.solve_seconds;
  state.counters["peak_rss_mb"] = peak_rss_mb();
}
BENCHMARK(BM_TrainRecording)
    ->Arg(20000)
    ->Arg(100000)
    ->Unit(benchmark::kSecond)
    ->Iterations(1)
    ->UseRealTime();

}  // namespace
}  // namespace forestpilot

BENCHMARK_MAIN();
