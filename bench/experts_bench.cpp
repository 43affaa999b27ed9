// Benchmarks of the simulated expert (single thread): decisions per second in `dense` with each
// knowledge, and its distance per collision (a counter) over flights of a few seeds.
// Run: build/bench/experts_bench --benchmark_min_time=1
#include <benchmark/benchmark.h>

#include <chrono>
#include <cmath>

#include "forestpilot/experts/expert_pilot.hpp"

namespace {

using namespace forestpilot;

// Knowledge (full map, visible by the geometric test, visible from id buffers), then variants
// of the visible geometric expert: without blending, with a narrower camera, with a person's
// imperfections.
enum Mode {
  kFullMap = 0,
  kVisibleGeometric = 1,
  kVisibleIds = 2,
  kCheapestCandidate = 3,  // blend_temperature 0
  kCamera60 = 4,           // 60-degree camera
  kCamera40 = 5,           // 40-degree camera
  kHuman = 6,              // reaction delay 0.3 s, noise 0.1, over-correction 1.3
  kClumsyHuman = 7,        // 0.5 s, 0.2, 1.5
};

ExpertOptions options_for(int mode) {
  ExpertOptions o;
  o.knowledge = mode == kFullMap ? ExpertKnowledge::full_map : ExpertKnowledge::visible;
  if (mode == kCheapestCandidate) o.blend_temperature = 0.0;
  if (mode == kHuman || mode == kClumsyHuman) {
    const bool clumsy = mode == kClumsyHuman;
    o.reaction_delay_s = clumsy ? 0.5 : 0.3;
    o.noise_stddev = clumsy ? 0.2 : 0.1;
    o.overcorrection_gain = clumsy ? 1.5 : 1.3;
    o.seed = 9;
  }
  return o;
}

sim::World dense_for(int mode, std::uint64_t seed) {
  sim::World world = sim::World::from_preset("dense", seed);
  if (mode != kCamera60 && mode != kCamera40) return world;
  sim::WorldParams p = world.params();
  p.camera.hfov_deg = mode == kCamera60 ? 60.0 : 40.0;
  return sim::World(p, world.explicit_obstacles(), {}, seed);
}

sim::SimOptions sim_for(int mode, std::uint64_t seed) {
  sim::SimOptions s;
  s.seed = seed;
  s.render = mode == kVisibleIds;
  s.render_ids = mode == kVisibleIds;
  return s;
}

// Time of decide() alone (manual timing); the vehicle flies the expert's commands in between.
void decide(benchmark::State& state) {
  const int mode = static_cast<int>(state.range(0));
  const sim::World world = sim::World::from_preset("dense", 3);
  sim::SimVehicle v(world, sim_for(mode, 1));
  ExpertPilot expert(v, options_for(mode));
  Observation obs;
  int collisions = 0;
  for (auto _ : state) {
    v.next_observation(obs);
    if (v.collision_count() != collisions) {
      collisions = v.collision_count();
      expert.reset();
    }
    const auto t0 = std::chrono::steady_clock::now();
    const double u = expert.decide({obs, {}, 0.0});
    const auto t1 = std::chrono::steady_clock::now();
    benchmark::DoNotOptimize(u);
    state.SetIterationTime(std::chrono::duration<double>(t1 - t0).count());
    v.send_command(u);
  }
  state.SetItemsProcessed(state.iterations());
  state.counters["obstacles"] = expert.last_decision().obstacles_considered;
}
BENCHMARK(decide)->Arg(kFullMap)->Arg(kVisibleGeometric)->Arg(kVisibleIds)->UseManualTime();

// imminent_collision() for a straight command (the DAgger safety check, once per step).
void imminent(benchmark::State& state) {
  const sim::World world = sim::World::from_preset("dense", 3);
  sim::SimVehicle v(world, sim_for(kVisibleGeometric, 1));
  ExpertPilot expert(v, options_for(kVisibleGeometric));
  Observation obs;
  for (auto _ : state) {
    v.next_observation(obs);
    const double u = expert.decide({obs, {}, 0.0});
    const auto t0 = std::chrono::steady_clock::now();
    benchmark::DoNotOptimize(expert.imminent_collision(0.0));
    const auto t1 = std::chrono::steady_clock::now();
    state.SetIterationTime(std::chrono::duration<double>(t1 - t0).count());
    v.send_command(u);
  }
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(imminent)->UseManualTime();

// Distance flown per collision in `dense` (1.5 m/s): range(1) metres on each of 3 seeds (world
// and flight). Path length excludes respawn jumps; the expert is reset after every respawn.
void distance_per_collision(benchmark::State& state) {
  const int mode = static_cast<int>(state.range(0));
  const double per_seed_m = static_cast<double>(state.range(1));
  double total_m = 0.0;
  int total_collisions = 0, unseen = 0;
  for (auto _ : state) {
    total_m = 0.0;
    total_collisions = unseen = 0;
    for (std::uint64_t seed = 0; seed < 3; ++seed) {
      const sim::World world = dense_for(mode, 100 + seed);
      sim::SimVehicle v(world, sim_for(mode, seed));
      ExpertPilot expert(v, options_for(mode));
      Observation obs;
      double path = 0.0, px = v.state().x_m, py = v.state().y_m;
      int collisions = 0;
      while (path < per_seed_m && v.next_observation(obs)) {
        if (v.collision_count() != collisions) {
          for (const auto& c : v.collisions_last_step())
            unseen += expert.knows(c.obstacle_id) ? 0 : 1;
          collisions = v.collision_count();
          expert.reset();
        } else {
          path += std::hypot(v.state().x_m - px, v.state().y_m - py);
        }
        px = v.state().x_m;
        py = v.state().y_m;
        v.send_command(expert.decide({obs, {}, 0.0}));
      }
      total_m += path;
      total_collisions += collisions;
    }
  }
  state.counters["km"] = total_m / 1000.0;
  state.counters["collisions"] = total_collisions;
  state.counters["unseen_at_impact"] = unseen;
  // with no collision this is a lower bound: the distance flown
  state.counters["m_per_collision"] = total_m / std::max(1, total_collisions);
}
BENCHMARK(distance_per_collision)
    ->Args({kFullMap, 5000})
    ->Args({kVisibleGeometric, 5000})
    ->Args({kVisibleIds, 700})
    ->Args({kCheapestCandidate, 5000})
    ->Args({kCamera60, 2000})
    ->Args({kCamera40, 2000})
    ->Args({kHuman, 2000})
    ->Args({kClumsyHuman, 2000})
    ->Iterations(1)
    ->Unit(benchmark::kSecond);

}  // namespace

BENCHMARK_MAIN();
