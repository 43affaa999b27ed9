// One control step of the spine without the vehicle: the feature vector of a 640x360 frame
// (SpineFeatures: visual groups, flight groups and, beyond the paper, the memory and the latency
// compensation) and a linear policy's command on it, one thread. The arms' difference to the
// paper's is what the extensions add per step (docs/beyond.md).
//
//   build/bench/control_bench --benchmark_repetitions=5 --benchmark_report_aggregates_only=true
#include <benchmark/benchmark.h>

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <vector>

#include "bench_frames.hpp"
#include "forestpilot/control/controller.hpp"
#include "forestpilot/core/rng.hpp"
#include "forestpilot/learning/linear_model.hpp"

namespace {

using namespace forestpilot;

// range(0): 0 the paper, 1 + memory (0.5 s, 2 s), 2 + latency compensation (0.1 s), 3 both.
FeatureOptions arm_features(int arm) {
  FeatureOptions o;
  if (arm == 1 || arm == 3) o.memory_s = {0.5, 2.0};
  if (arm == 2 || arm == 3) o.lookahead_s = 0.1;
  return o;
}

void BM_ControlStep(benchmark::State& state) {
  cv::setNumThreads(1);
  FeatureExtractor extractor(arm_features(static_cast<int>(state.range(0))));
  SpineFeatures spine(extractor);
  const FeatureLayout& layout = spine.layout();
  LinearModel m{layout, {}, Eigen::VectorXd::Constant(layout.dim(), 1e-4), 0.0, 1.0, {}, {}};
  m.normalization.mean = Eigen::VectorXd::Zero(layout.dim());
  m.normalization.scale = Eigen::VectorXd::Ones(layout.dim());
  const LinearPolicy policy(m);
  const auto f = bench::shifted_frames(640, 360, 4);
  Observation obs;
  std::int64_t i = 0;
  double command = 0.0;
  for (auto _ : state) {
    obs.frame = f[static_cast<std::size_t>(i % 4)];
    obs.time_s = 0.1 * static_cast<double>(i);
    obs.imu.lateral_velocity_mps = 0.01 * static_cast<double>(i % 50);
    spine.compute(obs, command);
    command = policy.predict(spine.features());
    benchmark::DoNotOptimize(command);
    ++i;
  }
  state.counters["dim"] = layout.dim();
}
BENCHMARK(BM_ControlStep)->DenseRange(0, 3)->Unit(benchmark::kMicrosecond);

// The extensions alone: SpineFeatures' memory and lookahead on a ready visual vector.
void BM_MemoryUpdate(benchmark::State& state) {
  const FeatureLayout layout = arm_features(3).layout();
  VisualMemory memory(layout);
  Rng rng(3);
  std::vector<float> x(static_cast<std::size_t>(layout.dim()));
  for (auto& v : x) v = static_cast<float>(rng.uniform(-1.0, 1.0));
  for (auto _ : state) {
    memory.update(x, 0.033);
    benchmark::DoNotOptimize(x.data());
  }
}
BENCHMARK(BM_MemoryUpdate)->Unit(benchmark::kMicrosecond);

}  // namespace

BENCHMARK_MAIN();
