// The whole per-frame path allocates nothing after the first frames: the simulator's step and
// render, the feature extractor, a learned policy and the control loop itself (fly()), as a real
// drone would run them (no recorder, no expert). The one exception is the simulator's world
// generation: entering a procedural forest tile generates it (a map node and its obstacles), so
// the world here is an avenue of explicit trees with no procedural population (and a procedural
// forest, for contrast, does allocate).
//
// Counts calls of the global operator new between the observer's view of step 3 and of step 40.
// OpenCV's image buffers go through cv::fastMalloc, outside this count; OpenCV's optical flow
// allocates small objects of its own on every call, so with flow on the loop may allocate what the
// bare OpenCV call does per frame, and nothing more.
#include <gtest/gtest.h>

#include <atomic>
#include <cstdlib>
#include <new>
#include <opencv2/core/utility.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/video/tracking.hpp>
#include <sstream>
#include <string>

#include "forestpilot/control/controller.hpp"
#include "forestpilot/pilots/policy_pilot.hpp"
#include "forestpilot/sim/sim_vehicle.hpp"
#include "test_worlds.hpp"

namespace {
std::atomic<long> g_allocations{0};
}

[[gnu::noinline]] void* operator new(std::size_t n) {
  ++g_allocations;
  if (void* p = std::malloc(n ? n : 1)) return p;
  throw std::bad_alloc();
}
// Not inlined (new and delete): GCC inlines them into their callers and then
// warns that free() releases memory from operator new (-Wmismatched-new-delete).
[[gnu::noinline]] void operator delete(void* p) noexcept {
  std::free(p);
}
[[gnu::noinline]] void operator delete(void* p, std::size_t) noexcept {
  std::free(p);
}

namespace forestpilot {
namespace {

constexpr int kFirst = 3, kLast = 40;

// Snapshots the allocation count at steps kFirst and kLast; allocates nothing itself.
class AllocationWindow : public FlightObserver {
 public:
  void on_step(const FlightStep& s) override {
    if (s.step == kFirst) start_ = g_allocations.load();
    if (s.step == kLast) end_ = g_allocations.load();
  }
  bool done() override { return end_ >= 0; }
  long allocations() const { return end_ - start_; }

 private:
  long start_ = -1, end_ = -1;
};

// Trees on both sides of the route, every 2 m for 60 m, and nothing procedural.
std::string avenue_yaml() {
  std::ostringstream os;
  os << "name: avenue\n"
     << "base: park\n"
     << "forest:\n"
     << "  populations: []\n"
     << "obstacles:\n";
  for (double x = 3.0; x <= 60.0; x += 2.0)
    for (double y : {-2.5, 2.5})
      os << "  - {kind: tree, x_m: " << x << ", y_m: " << y
         << ", radius_m: 0.2, height_m: 10, crown_radius_m: 1, crown_base_m: 6}\n";
  return os.str();
}

long loop_allocations(const std::string& yaml, const FeatureOptions& features) {
  const auto world = sim::World::from_yaml_string(yaml, 2);
  sim::SimOptions so;
  so.seed = 5;
  so.free_start = true;
  sim::SimVehicle vehicle(world, so);
  FeatureExtractor extractor(features);
  // a policy that steers with the features (all weights non-zero), not a constant
  LinearModel m = testing::constant_model(extractor.layout(), 0.0);
  for (int i = 0; i < extractor.layout().dim(); ++i) m.weights[i] = 1e-4 * ((i % 7) - 3);
  PolicyPilot pilot(std::make_shared<const LinearPolicy>(m), extractor.layout(), vehicle.camera(),
                    false);
  AllocationWindow window;
  fly(vehicle, extractor, pilot, nullptr, nullptr, &window, {});
  return window.allocations();
}

TEST(LoopAllocation, NoAllocationPerStepWithoutFlow) {
  FeatureOptions f = testing::small_features();
  f.groups.flow = false;
  EXPECT_EQ(loop_allocations(avenue_yaml(), f), 0);
  // in a procedural forest the simulator generates the tiles it enters, and allocates for them
  EXPECT_GT(loop_allocations(testing::forest_yaml(0.1), f), 0);
}

// What OpenCV's DIS flow allocates by itself per call on frames of the simulator's size.
long opencv_flow_allocations_per_call() {
  cv::Mat a(240, 320, CV_8UC1), b(240, 320, CV_8UC1);
  cv::randu(a, 0, 255);
  cv::GaussianBlur(a, a, {7, 7}, 2.0);
  a(cv::Rect(2, 0, 318, 240)).copyTo(b(cv::Rect(0, 0, 318, 240)));
  auto dis = cv::DISOpticalFlow::create(cv::DISOpticalFlow::PRESET_ULTRAFAST);
  cv::Mat flow;
  dis->calc(a, b, flow);
  const long before = g_allocations.load();
  dis->calc(b, a, flow);
  return g_allocations.load() - before;
}

TEST(LoopAllocation, WithFlowOnlyOpenCVsOwnAllocationsRemain) {
  cv::setNumThreads(0);  // OpenCV's thread pool allocates depending on scheduling
  const long per_call = opencv_flow_allocations_per_call();
  EXPECT_LE(loop_allocations(avenue_yaml(), testing::small_features()),
            per_call * (kLast - kFirst));
}

}  // namespace
}  // namespace forestpilot
