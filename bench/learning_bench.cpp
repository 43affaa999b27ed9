// Benchmarks of the learner at the paper's dimension (d = 6099): accumulating sufficient
// statistics (samples per second), one ridge solve, one merge of two flights' statistics (the
// reduction over MPI ranks), and training end to end from a recording.
//
//     build/bench/learning_bench --benchmark_filter=Accumulate
//     build/bench/learning_bench --benchmark_filter=TrainRecording/100000   # 2.4 GB of /tmp
//
// Times are wall-clock (OpenBLAS runs on 2 threads). Peak memory (resident set, MB) is reported as
// the counter peak_rss_mb of the process so far.
#include <benchmark/benchmark.h>
#include <sys/resource.h>
#include <unistd.h>

#include <algorithm>
#include <filesystem>
#include <optional>
#include <vector>

#include "forestpilot/core/rng.hpp"
#include "forestpilot/data/datasets.hpp"
#include "forestpilot/learning/flight_tree.hpp"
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

// Synthetic frames of the paper's layout: fresh uniform features for every sample (so that the
// statistics have full rank, as real data does) and a label that depends on a few of them.
struct Frames {
  FeatureLayout layout = FeatureLayout::paper();
  std::vector<float> x = std::vector<float>(layout.dim());
  // Fills x with frame i and returns its label.
  double make(std::int64_t i) {
    Rng rng(1, "learning-bench", static_cast<std::uint64_t>(i));
    for (auto& v : x) v = static_cast<float>(rng.uniform(-1.0, 1.0));
    return std::clamp(0.5 * x[0] - 0.3 * x[6097] + 0.05 * rng.normal(), -1.0, 1.0);
  }
};

void BM_Accumulate(benchmark::State& state) {
  Frames f;
  const auto precision = state.range(0) == 32 ? BatchPrecision::kFloat32 : BatchPrecision::kFloat64;
  SufficientStatistics stats(f.layout.dim(), {.batch_size = 1024, .precision = precision});
  // the frames are made outside the timed region, a batch at a time
  std::vector<float> batch(static_cast<std::size_t>(1024) * f.layout.dim());
  std::vector<double> labels(1024);
  const std::size_t d = f.layout.dim();
  std::int64_t i = 0;
  for (auto _ : state) {
    state.PauseTiming();
    for (int k = 0; k < 1024; ++k) {
      labels[k] = f.make(i + k);
      std::copy(f.x.begin(), f.x.end(), batch.begin() + static_cast<std::ptrdiff_t>(k * d));
    }
    state.ResumeTiming();
    // one full batch per iteration
    for (int k = 0; k < 1024; ++k, ++i) stats.add({batch.data() + k * d, d}, labels[k]);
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
  Frames f;
  SufficientStatistics stats(f.layout.dim());
  for (std::int64_t i = 0; i < 8192; ++i) stats.add(f.x, f.make(i));
  stats.release_buffers();
  const SufficientStatistics* parts[] = {&stats};
  const Normalization norm = Normalization::from_statistics(parts);
  RidgeSystem system(parts, norm, group_penalty(f.layout));
  for (auto _ : state) benchmark::DoNotOptimize(system.solve(100.0).bias);
  state.counters["peak_rss_mb"] = peak_rss_mb();
}
BENCHMARK(BM_RidgeSolve)->Unit(benchmark::kMillisecond)->Iterations(3)->UseRealTime();

// One step of the reduction over flights (learning/flight_tree.hpp) at d = 6099: a node absorbs
// another (re-referenced sums, the d x d matrix added). What a rank adds per node it receives.
void BM_MergeNodes(benchmark::State& state) {
  Frames f;
  const int d = f.layout.dim();
  auto node = [&](std::int64_t first) {
    std::optional<StatisticsPair> n(SufficientStatistics::make_pair(d));
    for (std::int64_t i = first; i < first + 256; ++i) {
      const double y = f.make(i);
      (i % 5 == 0 ? n->second : n->first).add(f.x, y);
    }
    n->first.release_buffers();
    n->second.release_buffers();
    return n;
  };
  std::optional<StatisticsPair> left = node(0);
  std::int64_t next = 256;
  for (auto _ : state) {
    state.PauseTiming();
    std::optional<StatisticsPair> right = node(next);
    next += 256;
    state.ResumeTiming();
    merge_nodes(left, right);
  }
  state.counters["peak_rss_mb"] = peak_rss_mb();
}
BENCHMARK(BM_MergeNodes)->Unit(benchmark::kMillisecond)->Iterations(5)->UseRealTime();

// Training end to end on a recording of range(0) frames in 50 flights: reading, statistics, the
// lambda trials on held-out flights (counter `trials`: 17 on the full grid), refit. The recording
// is written once (not timed).
void BM_TrainRecording(benchmark::State& state) {
  Frames f;
  const std::int64_t frames = state.range(0);
  const std::string path = (std::filesystem::temp_directory_path() /
                            ("forestpilot_learning_bench_" + std::to_string(frames) + ".db"))
                               .string();
  if (!std::filesystem::exists(path)) {
    // written under another name and renamed when complete, so an interrupted run is not reused
    const std::string partial = path + ".partial";
    for (const char* ext : {"", "-wal", "-shm"}) std::filesystem::remove(partial + ext);
    {
      Recorder rec(partial, f.layout, {.world = "bench", .seed = 1});
      const std::int64_t per_flight = frames / 50;
      for (std::int64_t i = 0; i < frames; ++i) {
        if (i % per_flight == 0) {
          if (rec.segment_open()) rec.commit_segment();
          rec.begin_segment({.flight_id = i / per_flight + 1, .iteration = 1, .pilot = "expert"});
        }
        const double label = f.make(i);
        rec.add_frame({.frame_index = i, .features = f.x, .label = label});
      }
      rec.commit_segment();
    }
    std::filesystem::rename(partial, path);
  }
  TrainingSummary summary;
  for (auto _ : state) summary = train_on_recordings({path}, {}, {}).summary;
  state.SetItemsProcessed(frames * static_cast<std::int64_t>(state.iterations()));
  state.counters["accumulate_s"] = summary.accumulate_seconds;
  state.counters["solve_s"] = summary.solve_seconds;
  state.counters["trials"] = static_cast<double>(summary.trials.size());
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
