// Tests src/forestpilot/vision/feature_extractor.cpp: the per-frame path does not allocate.
//
// Counts calls of the global operator new (our containers and strings) while frames after the first
// are computed. OpenCV's image buffers go through cv::fastMalloc, outside this count, and are
// reused by cv::Mat::create for frames of the same size. OpenCV's optical flow allocates small
// objects of its own on every call; with flow on, the extractor may allocate exactly what the bare
// OpenCV call does on the same frames, and nothing more.
#include <gtest/gtest.h>

#include <atomic>
#include <cstdlib>
#include <new>
#include <opencv2/core/utility.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/video/tracking.hpp>
#include <vector>

#include "forestpilot/vision/feature_extractor.hpp"
#include "test_images.hpp"

namespace {
std::atomic<long> g_allocations{0};
}

void* operator new(std::size_t n) {
  ++g_allocations;
  if (void* p = std::malloc(n ? n : 1)) return p;
  throw std::bad_alloc();
}
// Not inlined: GCC at -O1 (the sanitizer build) inlines them into callers of operator new and then
// warns that free() releases memory from operator new (-Wmismatched-new-delete).
[[gnu::noinline]] void operator delete(void* p) noexcept {
  std::free(p);
}
[[gnu::noinline]] void operator delete(void* p, std::size_t) noexcept {
  std::free(p);
}

namespace forestpilot {
namespace {

std::vector<cv::Mat> test_frames(int width, int height) {
  std::vector<cv::Mat> frames;
  const cv::Mat base = testing::forest_like_frame(width, height, 9);
  for (int i = 0; i < 6; ++i) frames.push_back(testing::shifted(base, i, 0));
  return frames;
}

long allocations_over_frames(const FeatureOptions& options, int width, int height) {
  FeatureExtractor fx(options);
  const auto frames = test_frames(width, height);
  std::vector<float> v(fx.layout().dim());
  fx.compute(frames[0], v);
  fx.compute(frames[1], v);  // first frame with flow: the estimator sizes its buffers
  const long before = g_allocations.load();
  for (int i = 2; i < 6; ++i) fx.compute(frames[i], v);
  return g_allocations.load() - before;
}

TEST(Allocation, NoAllocationAfterTheFirstFramesWithoutFlow) {
  FeatureOptions o;
  o.groups.flow = false;
  EXPECT_EQ(allocations_over_frames(o, 320, 240), 0);
}

// What OpenCV's DIS flow allocates by itself on frames 2..5.
long opencv_flow_allocations(int width, int height) {
  const auto frames = test_frames(width, height);
  std::vector<cv::Mat> luma(frames.size());
  for (std::size_t i = 0; i < frames.size(); ++i) {
    cv::Mat ycrcb;
    cv::cvtColor(frames[i], ycrcb, cv::COLOR_BGR2YCrCb);
    cv::extractChannel(ycrcb, luma[i], 0);
  }
  auto dis = cv::DISOpticalFlow::create(cv::DISOpticalFlow::PRESET_ULTRAFAST);
  cv::Mat flow;
  dis->calc(luma[0], luma[1], flow);
  const long before = g_allocations.load();
  for (int i = 2; i < 6; ++i) dis->calc(luma[i - 1], luma[i], flow);
  return g_allocations.load() - before;
}

TEST(Allocation, WithFlowOnlyOpenCVsOwnAllocationsRemain) {
  // OpenCV's thread pool allocates depending on scheduling: without it, its count is exact
  cv::setNumThreads(0);
  EXPECT_EQ(allocations_over_frames(FeatureOptions{}, 320, 240), opencv_flow_allocations(320, 240));
}

}  // namespace
}  // namespace forestpilot
