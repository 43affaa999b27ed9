// Command-line options shared by the commands that fly (fly, dagger, evaluate, reproduce): the
// feature vector (grid, flow, groups left out) and the simulated expert.
#pragma once

#include <CLI/CLI.hpp>
#include <optional>
#include <string>
#include <vector>

#include "forestpilot/experts/expert_pilot.hpp"
#include "forestpilot/vision/feature_extractor.hpp"

namespace forestpilot::app {

struct FeatureArgs {
  std::string grid = "15x7";
  std::string flow = "dis";
  std::vector<std::string> without;
  void add_to(CLI::App& cmd);
  FeatureOptions options() const;  // throws Error naming the option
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

// "--lambda": "auto" (empty: choose on held-out flights) or a finite number >= 0; throws Error.
std::optional<double> parse_lambda(const std::string& text);

// Progress lines on stderr, prefixed with the elapsed time.
void progress_line(std::string_view line);

}  // namespace forestpilot::app
