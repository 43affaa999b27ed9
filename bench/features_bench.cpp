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

#include "forestpilot/core/rng.hpp"
#include "forestpilot/vision/feature_extractor.hpp"

namespace {

using forestpilot::FeatureExtractor;
using forestpilot::FeatureOptions;
using forestpilot::GroupSelection;

// A textured frame and a copy shifted by a pixel, so that flow has work to do.
std::vector<cv::Mat> frames(int width, int height) {
  forestpilot::Rng rng(1);
  cv::Mat base(height, width, CV_8UC3);
  for (int r = 0; r < height; ++r)
    for (int c = 0; c < width; ++c)
      base.at<cv::Vec3b>(r, c) =
          cv::Vec3b(static_cast<uchar>(rng.below(256)), static_cast<uchar>(rng.below(256)),
                    static_cast<uchar>(rng.below(256)));
  cv::GaussianBlur(base, base, cv::Size(0, 0), 2.0);
  for (int i = 0; i < 8; ++i) {
    const int x = static_cast<int>(rng.below(width)),
              w = 4 + static_cast<int>(rng.below(width / 8));
    cv::rectangle(base, cv::Rect(x, 0, w, height * 3 / 4), cv::Scalar(40, 50, 60), cv::FILLED);
  }
  cv::Mat moved;
  const cv::Mat m = (cv::Mat_<double>(2, 3) << 1, 0, 1.0, 0, 1, 0.0);
  cv::warpAffine(base, moved, m, base.size(), cv::INTER_LINEAR, cv::BORDER_REPLICATE);
  return {base, moved};
}

void run(benchmark::State& state, const GroupSelection& groups) {
  cv::setNumThreads(1);
  const int width = static_cast<int>(state.range(0)), height = static_cast<int>(state.range(1));
  FeatureOptions options;
  options.groups = groups;
  FeatureExtractor fx(options);
  const auto f = frames(width, height);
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
