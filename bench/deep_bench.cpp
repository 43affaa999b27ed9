// One control step of a CNN policy on one core: the flight features of a 640x360 frame (the spine
// without the visual groups, which the network does not read), the frame resized to the
// network's input and the network's command (CnnPolicy::predict). The network is the default
// architecture at the default input (CnnOptions{}), trained for one epoch on a few frames: its
// cost does not depend on its weights. The third and fourth arguments make it an ensemble
// (CnnOptions::members) and mirror-averaged (CnnOptions::mirror_average), the fifth a network on
// two frames (CnnOptions::previous_frame), the sixth the measured network on 21 bins with
// continuity 1 and no command history (docs/learners.md). The step goes through the PolicyPilot
// the control loop asks, which keeps the previous frame for a network on two.
//
//   build/bench/deep_bench --benchmark_repetitions=5 --benchmark_report_aggregates_only=true
#include <benchmark/benchmark.h>
#include <unistd.h>

#include <filesystem>
#include <opencv2/core.hpp>
#include <vector>

#include "bench_frames.hpp"
#include "forestpilot/control/controller.hpp"
#include "forestpilot/deep/cnn.hpp"
#include "forestpilot/pilots/policy_pilot.hpp"

namespace {

using namespace forestpilot;

// A few labelled frames for the one-epoch fit that makes the network.
class BenchFrames : public Dataset {
 public:
  explicit BenchFrames(std::vector<cv::Mat> frames)
      : layout_(FeatureLayout::paper()), frames_(std::move(frames)) {}
  const FeatureLayout& layout() const override { return layout_; }
  std::optional<CameraSpec> camera() const override {
    return CameraSpec{frames_[0].cols, frames_[0].rows, 30.0, 93.0};
  }
  std::vector<FlightInfo> flights() const override {
    return {{"bench#1", static_cast<std::int64_t>(frames_.size())}};
  }
  std::vector<std::string> sources() const override { return {"bench"}; }
  std::vector<int> iterations() const override { return {1}; }
  void for_each(const Visit& visit) const override {
    for_each_frame([&](int f, std::span<const float> x, double y, const cv::Mat&,
                       const cv::Mat&) { visit(f, x, y); },
                   false);
  }
  void for_each_frame(const FrameVisit& visit, bool previous) const override {
    const std::vector<float> x(static_cast<std::size_t>(layout_.dim()), 0.0f);
    const cv::Mat none;
    for (std::size_t i = 0; i < frames_.size(); ++i)
      visit(0, x, 0.1 * static_cast<double>(i % 5) - 0.2, frames_[i],
            previous && i > 0 ? frames_[i - 1] : none);
  }

 private:
  FeatureLayout layout_;
  std::vector<cv::Mat> frames_;
};

std::shared_ptr<const Policy> default_network(int width, int height, int members = 1,
                                              bool mirror_average = false,
                                              bool previous_frame = false, bool bins = false) {
  register_deep_learning();
  const auto frames = bench::shifted_frames(width, height, 20);
  const std::string path = (std::filesystem::temp_directory_path() /
                            ("forestpilot_deep_bench_" + std::to_string(::getpid()) + ".pt"))
                               .string();
  CnnOptions o;
  o.epochs = 1;
  o.threads = 1;
  o.members = members;
  o.mirror_average = mirror_average;
  o.previous_frame = previous_frame;
  if (bins) {
    o.bins = 21;
    o.continuity = 1.0;
    o.flight_features = {"drift", "yaw_deviation"};
  }
  CnnLearner(o).fit(BenchFrames(frames), path);
  auto policy = load_policy(path);
  std::filesystem::remove(path);
  return policy;
}

void BM_CnnControlStep(benchmark::State& state) {
  cv::setNumThreads(1);
  const int width = static_cast<int>(state.range(0)), height = static_cast<int>(state.range(1));
  const auto policy =
      default_network(width, height, static_cast<int>(state.range(2)), state.range(3) != 0,
                      state.range(4) != 0, state.range(5) != 0);
  PolicyPilot pilot(policy, FeatureLayout::paper(), *policy->info().camera, false);
  FeatureExtractor extractor;
  SpineFeatures spine(extractor);
  const auto f = bench::shifted_frames(width, height, 4);
  Observation obs;
  std::int64_t i = 0;
  double command = 0.0;
  for (auto _ : state) {
    obs.frame = f[static_cast<std::size_t>(i % 4)];
    obs.time_s = 0.1 * static_cast<double>(i);
    obs.imu.lateral_velocity_mps = 0.01 * static_cast<double>(i % 50);
    spine.compute(obs, command, policy->uses_visual_features());
    command = pilot.decide({obs, spine.features(), command});
    benchmark::DoNotOptimize(command);
    ++i;
  }
}
BENCHMARK(BM_CnnControlStep)
    ->ArgNames({"width", "height", "members", "mirrored", "previous", "bins"})
    ->Args({640, 360, 1, 0, 0, 0})
    ->Args({640, 360, 1, 1, 0, 0})
    ->Args({640, 360, 3, 1, 0, 0})
    ->Args({640, 360, 1, 0, 1, 0})
    ->Args({640, 360, 1, 0, 0, 1})
    ->Unit(benchmark::kMicrosecond);

// The network's gradient saliency of one frame (the report's figure), for scale.
void BM_CnnSaliency(benchmark::State& state) {
  const auto policy = default_network(640, 360);
  const auto f = bench::shifted_frames(640, 360, 1);
  const std::vector<float> x(static_cast<std::size_t>(policy->info().layout.dim()), 0.0f);
  for (auto _ : state)
    benchmark::DoNotOptimize(policy->frame_saliency()->saliency({.frame = f[0], .features = x}));
}
BENCHMARK(BM_CnnSaliency)->Unit(benchmark::kMicrosecond);

}  // namespace

BENCHMARK_MAIN();
