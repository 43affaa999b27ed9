#include "forestpilot/control/paced_vehicle.hpp"

#include <thread>

namespace forestpilot {

bool PacedVehicle::next_observation(Observation& obs) {
  if (!inner_.next_observation(obs)) return false;
  if (pace_ <= 0) return true;
  const Clock::time_point now = Clock::now();
  if (!started_) {
    started_ = true;
    wall_origin_ = now;
    time_origin_s_ = obs.time_s;
    return true;
  }
  const auto due =
      wall_origin_ + std::chrono::duration_cast<Clock::duration>(
                         std::chrono::duration<double>((obs.time_s - time_origin_s_) / pace_));
  if (due > now) {
    std::this_thread::sleep_until(due);
  } else {
    // late: pace from here on, never race to catch up
    wall_origin_ = now;
    time_origin_s_ = obs.time_s;
  }
  return true;
}

}  // namespace forestpilot
