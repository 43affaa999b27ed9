// Command-line options shared by the commands that fly (fly, dagger, evaluate, reproduce): the
// feature vector (grid, flow, groups left out) and the simulated expert.
#pragma once

#include <CLI/CLI.hpp>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "forestpilot/data/recording.hpp"
#include "forestpilot/experts/expert_pilot.hpp"
#include "forestpilot/learning/learner.hpp"
#include "forestpilot/pilots/pilot_factory.hpp"
#include "forestpilot/sim/world.hpp"
#include "forestpilot/vision/feature_extractor.hpp"

namespace forestpilot::app {

// The feature vector: the paper's (--grid, --flow, --without) and, beyond the paper, --memory
// (time constants of the memory of recent frames) and --latency-compensation (seconds ahead).
struct FeatureArgs {
  std::string grid = "15x7";
  std::string flow = "dis";
  std::vector<std::string> without;
  std::vector<double> memory_s;
  double latency_compensation_s = 0.0;
  void add_to(CLI::App& cmd);
  FeatureOptions options() const;  // throws Error naming the option
};

// --wide-view DEG [--wide-view-cameras N]: the simulator's camera beyond the paper.
struct ViewArgs {
  double hfov_deg = 0.0;
  int cameras = 3;
  void add_to(CLI::App& cmd);
  sim::WideView view() const;  // throws Error naming the option
  // Error when the view is on and the vehicle is a drone (which flies its own camera).
  void check_sim_only(bool drone) const;
};

struct ExpertArgs {
  std::string knowledge = "visible";
  double reaction_delay_s = 0.0;
  double noise = 0.0;
  double overcorrection = 1.0;
  ExpertOptions planner;  // the planner's defaults; --expert-memory etc. override them
  void add_to(CLI::App& cmd);
  ExpertOptions options() const;  // throws Error naming the option
};

// The pilot of fly and evaluate: --policy FILE (any format load_policy() knows) or --pilot
// expert|straight|flow-balance, and --allow-camera-mismatch.
struct PilotArgs {
  std::string policy;
  std::string pilot;
  bool allow_camera_mismatch = false;
  void add_to(CLI::App& cmd);
  // The pilot's factory (empty: the simulated expert) and its name. Checks a policy against the
  // run's layout and camera now, before anything flies: Error (exit 2) naming the option, or, when
  // the camera differs and the override is on, a warning on the progress line.
  PilotFactory factory(const FeatureLayout& layout, const CameraSpec& camera,
                       std::string* name) const;
};

// The camera a world's vehicle flies with.
CameraSpec world_camera(const sim::World& world);

// --frames none|png|jpeg (+ --jpeg-quality) for the recording.
struct FrameArgs {
  std::string frames;
  int jpeg_quality = 90;
  void add_to(CLI::App& cmd, const std::string& default_frames);
  RecorderOptions options() const;  // throws Error naming the option
};

// "--lambda": "auto" (empty: choose on held-out flights) or a finite number >= 0; throws Error.
std::optional<double> parse_lambda(const std::string& text);

// --learner NAME --learner-options JSON [--lambda auto|VALUE, ridge's]: the train stage's
// learner (dagger, train).
struct LearnerArgs {
  std::string learner = "ridge";
  std::string options = "{}";
  std::string lambda = "auto";
  void add_to(CLI::App& cmd);
  std::unique_ptr<Learner> make() const;  // throws Error naming the option and the fix
};

// Progress lines on stderr, prefixed with the elapsed time.
void progress_line(std::string_view line);

}  // namespace forestpilot::app
