// Small worlds and helpers shared by the dagger, eval and command tests: a 160x120 camera at the
// control rate and a coarse 5x3 feature grid keep a flight of 20 m well under a second.
#pragma once

#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include "../support/temp_dir.hpp"
#include "forestpilot/dagger/rollout.hpp"
#include "forestpilot/learning/linear_model.hpp"
#include "forestpilot/sim/world.hpp"

namespace forestpilot::testing {

// A procedural forest of large and thin trees, `trees_per_m2` in all, seen by a small camera.
inline std::string forest_yaml(double trees_per_m2, const std::string& name = "test-forest",
                               double latency_s = 0.1) {
  std::ostringstream os;
  os << "name: " << name << "\n"
     << "base: park\n"
     << "flight: {speed_mps: 1.0, altitude_m: 1.5}\n"
     << "camera: {width: 160, height: 120, hfov_deg: 93, rate_hz: 10}\n"
     << "control: {rate_hz: 10}\n"
     << "vehicle: {latency_s: " << latency_s << "}\n"
     << "forest:\n"
     << "  tile_size_m: 20\n"
     << "  clear_radius_m: 3\n"
     << "  populations:\n"
     << "    - {kind: tree, density_per_m2: " << 0.8 * trees_per_m2
     << ", radius_m: [0.12, 0.35], height_m: [8, 14]}\n"
     << "    - {kind: tree, density_per_m2: " << 0.2 * trees_per_m2
     << ", radius_m: [0.04, 0.09], height_m: [4, 8]}\n";
  return os.str();
}

// No procedural forest; a straight wall of trunks 1.6 m to the left of the start line, from
// x = 2 m to x = 60 m, 0.5 m apart: a pilot that always steers full left runs into it.
inline std::string left_wall_yaml() {
  std::ostringstream os;
  os << "name: left-wall\n"
     << "base: park\n"
     << "camera: {width: 160, height: 120, hfov_deg: 93, rate_hz: 10}\n"
     << "control: {rate_hz: 10}\n"
     << "forest:\n"
     << "  populations:\n"
     << "    - {kind: tree, density_per_m2: 0}\n"
     << "obstacles:\n";
  for (double x = 2.0; x <= 60.0; x += 0.5)
    os << "  - {kind: tree, x_m: " << x
       << ", y_m: 1.6, radius_m: 0.2, height_m: 10, crown_radius_m: 1, crown_base_m: 6}\n";
  return os.str();
}

// The coarse features of every test.
inline FeatureOptions small_features() {
  FeatureOptions f;
  f.grid_x = 5;
  f.grid_y = 3;
  return f;
}

// A policy that always commands `command` (zero weights, bias = command).
inline LinearModel constant_model(const FeatureLayout& layout, double command) {
  LinearModel m{layout, {}, {}, 0.0, 0.0, {}, {}};
  m.normalization.mean = Eigen::VectorXd::Zero(layout.dim());
  m.normalization.scale = Eigen::VectorXd::Ones(layout.dim());
  m.weights = Eigen::VectorXd::Zero(layout.dim());
  m.bias = command;
  m.lambda = 1.0;
  return m;
}

// A pilot factory flying constant_model(layout, command).
inline PilotFactory constant_pilot(const FeatureLayout& layout, double command,
                                   const std::string& name = "constant") {
  return policy_pilot_factory(std::make_shared<const LinearPolicy>(constant_model(layout, command)),
                              false, name);
}

}  // namespace forestpilot::testing
