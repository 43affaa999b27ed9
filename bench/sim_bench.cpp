// Benchmarks of the embedded simulator (single thread): frames per second of the renderer at
// the paper's resolutions, with and without ground-truth buffers, and vehicle steps per second.
// Run: build/bench/sim_bench --benchmark_min_time=1
#include <benchmark/benchmark.h>

#include <opencv2/core.hpp>

#include "forestpilot/sim/dynamics.hpp"
#include "forestpilot/sim/renderer.hpp"
#include "forestpilot/sim/sim_vehicle.hpp"
#include "forestpilot/sim/world.hpp"

namespace {

using namespace forestpilot;

sim::World world_at(const char* preset, int width, int height) {
  const sim::World base = sim::World::from_preset(preset, 3);
  sim::WorldParams p = base.params();
  p.camera.width = width;
  p.camera.height = height;
  return sim::World(p, {}, {}, 3);
}

// Renders a forward flight with a small roll, like a flying vehicle (tile cache warm).
void render(benchmark::State& state, const char* preset, bool buffers) {
  const auto w = static_cast<int>(state.range(0)), h = static_cast<int>(state.range(1));
  const sim::World world = world_at(preset, w, h);
  const sim::Renderer renderer(world);
  sim::RenderScratch scratch;
  cv::Mat frame, depth, ids;
  sim::RenderBuffers b;
  if (buffers) {
    b.depth_m = &depth;
    b.ids = &ids;
  }
  std::uint64_t i = 0;
  for (auto _ : state) {
    sim::CameraPose pose;
    pose.x_m = 0.05 * static_cast<double>(i % 4000);
    pose.y_m = 0.3 * std::sin(0.01 * static_cast<double>(i));
    pose.roll_rad = 0.06 * std::sin(0.02 * static_cast<double>(i));
    pose.z_m = world.params().vehicle.altitude_m;
    renderer.render(pose, -1, i, scratch, frame, b);
    benchmark::DoNotOptimize(frame.data);
    ++i;
  }
  state.counters["fps"] =
      benchmark::Counter(static_cast<double>(state.iterations()), benchmark::Counter::kIsRate);
}

void BM_RenderDense(benchmark::State& s) {
  render(s, "dense", false);
}
void BM_RenderDenseBuffers(benchmark::State& s) {
  render(s, "dense", true);
}
void BM_RenderPark(benchmark::State& s) {
  render(s, "park", false);
}
void BM_RenderParkBuffers(benchmark::State& s) {
  render(s, "park", true);
}
BENCHMARK(BM_RenderDense)->Args({320, 240})->Args({640, 360})->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_RenderDenseBuffers)->Args({320, 240})->Args({640, 360})->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_RenderPark)->Args({320, 240})->Args({640, 360})->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_RenderParkBuffers)->Args({320, 240})->Args({640, 360})->Unit(benchmark::kMicrosecond);

// Pure dynamics: one physics step of the noise-free model.
void BM_StepDynamics(benchmark::State& state) {
  const sim::VehicleParams p;
  sim::VehicleState s;
  int i = 0;
  for (auto _ : state) {
    if (i % 20 == 0) sim::push_command(p, s, (i / 20) % 2 ? 0.7 : -0.7);
    sim::step_dynamics(p, s, p.physics_dt_s);
    benchmark::DoNotOptimize(s.y_m);
    ++i;
  }
  state.counters["steps/s"] =
      benchmark::Counter(static_cast<double>(state.iterations()), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_StepDynamics);

// A control step of the simulated vehicle without rendering (physics + collisions), in dense.
void BM_VehicleControlStepNoRender(benchmark::State& state) {
  const sim::World world = sim::World::from_preset("dense", 3);
  sim::SimOptions o;
  o.render = false;
  auto drone = std::make_unique<sim::SimVehicle>(world, o);
  Observation obs;
  int i = 0;
  for (auto _ : state) {
    drone->next_observation(obs);
    drone->send_command(std::sin(0.05 * i++));
  }
  state.counters["steps/s"] =
      benchmark::Counter(static_cast<double>(state.iterations()), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_VehicleControlStepNoRender)->Unit(benchmark::kMicrosecond);

}  // namespace
BENCHMARK_MAIN();
