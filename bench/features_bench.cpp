// Feature extraction speed: frames per second for the full vector and per group, one thread.
//
//   build/bench/features_bench --benchmark_min_time=0.5 --benchmark_repetitions=5
//       --benchmark_report_aggregates_only=true   (one line)
//
// items_per_second is frames per second. OpenCV is held to one thread (cv::setNumThreads(1)).
#include <benchmark/benchmark.h>

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <vector>

#include "bench_frames.hpp"
#include "forestpilot/vision/feature_extractor.hpp"

namespace {

using forestpilot::FeatureExtractor;
using forestpilot::FeatureOptions;
using forestpilot::GroupSelection;

void run(benchmark::State& state, const GroupSelection& groups) {
  cv::setNumThreads(1);
  const int width = static_cast<int>(state.range(0)), height = static_cast<int>(state.range(1));
  FeatureOptions options;
  options.groups = groups;
  FeatureExtractor fx(options);
  const auto f = forestpilot::bench::shifted_frames(width, height, 2);
  std::vector<float> out(fx.layout().dim());
  std::size_t i = 0;
  for (auto _ : state) {
    fx.compute(f[i++ & 1], out);
    benchmark::DoNotOptimize(out.data());
  }
  state.SetItemsProcessed(static_cast<std::int64_t>(state.iterations()));
}

GroupSelection only(bool radon, bool tensor, bool laws, bool flow) {
  GroupSelection g;
  g.radon = radon;
  g.structure_tensor = tensor;
  g.laws = laws;
  g.flow = flow;
  return g;
}

void BM_Full(benchmark::State& s) {
  run(s, only(true, true, true, true));
}
void BM_NoFlow(benchmark::State& s) {
  run(s, only(true, true, true, false));
}
void BM_Radon(benchmark::State& s) {
  run(s, only(true, false, false, false));
}
void BM_StructureTensor(benchmark::State& s) {
  run(s, only(false, true, false, false));
}
void BM_Laws(benchmark::State& s) {
  run(s, only(false, false, true, false));
}
void BM_Flow(benchmark::State& s) {
  run(s, only(false, false, false, true));
}
void BM_ColorOnly(benchmark::State& s) {
  run(s, only(false, false, false, false));
}

#define SIZES ->Args({320, 240})->Args({640, 360})->Unit(benchmark::kMicrosecond)
BENCHMARK(BM_Full) SIZES;
BENCHMARK(BM_NoFlow) SIZES;
BENCHMARK(BM_Radon) SIZES;
BENCHMARK(BM_StructureTensor) SIZES;
BENCHMARK(BM_Laws) SIZES;
BENCHMARK(BM_Flow) SIZES;
BENCHMARK(BM_ColorOnly) SIZES;

}  // namespace

BENCHMARK_MAIN();
