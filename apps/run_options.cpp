#include "apps/run_options.hpp"

#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>

#include "apps/option_error.hpp"
#include "forestpilot/cluster/mpi_team.hpp"
#include "forestpilot/core/error.hpp"
#include "forestpilot/pilots/policy_pilot.hpp"
#include "forestpilot/vision/windows.hpp"

namespace forestpilot::app {

void FeatureArgs::add_to(CLI::App& cmd) {
  cmd.add_option("--grid", grid, "Window grid NXxNY")->capture_default_str();
  cmd.add_option("--flow", flow, "Optical flow: dis, farneback or tvl1")->capture_default_str();
  cmd.add_option("--without", without,
                 "Feature groups to leave out (ablation): radon, structure_tensor, laws, flow, "
                 "command_history, drift, yaw_deviation")
      ->delimiter(',');
  cmd.add_option("--memory", memory_s,
                 "Beyond the paper: memory of recent frames, the time constants (s) of its "
                 "averages, e.g. 0.5,2 (docs/beyond.md)")
      ->delimiter(',');
  cmd.add_option("--latency-compensation", latency_compensation_s,
                 "Beyond the paper: flight features extrapolated this far ahead (s), e.g. the "
                 "vehicle's latency 0.1; 0 = off")
      ->capture_default_str();
}

FeatureOptions FeatureArgs::options() const {
  FeatureOptions o;
  parse_grid(grid, o.grid_x, o.grid_y, "--grid");
  o.flow_method = parse_flow_method(flow, "--flow");
  for (const auto& g : without) {
    auto& s = o.groups;
    if (g == "radon")
      s.radon = false;
    else if (g == "structure_tensor")
      s.structure_tensor = false;
    else if (g == "laws")
      s.laws = false;
    else if (g == "flow")
      s.flow = false;
    else if (g == "command_history")
      s.command_history = false;
    else if (g == "drift")
      s.drift = false;
    else if (g == "yaw_deviation")
      s.yaw_deviation = false;
    else
      throw Error("--without '" + g +
                  "': unknown group; use radon, structure_tensor, laws, flow, command_history, "
                  "drift or yaw_deviation");
  }
  o.memory_s = memory_s;
  o.lookahead_s = latency_compensation_s;
  static constexpr OptionOfField kOptions[] = {
      {"grid_x", "--grid"},
      {"grid_y", "--grid"},
      {"memory_s", "--memory",
       "give increasing time constants in (0, 60] s, at most 8, e.g. 0.5,2"},
      {"lookahead_s", "--latency-compensation", "e.g. 0.1 (the vehicle's latency)"}};
  if (const Validity v = o.is_valid(); !v) throw option_error(v.invalid(), kOptions, "features");
  return o;
}

void ViewArgs::add_to(CLI::App& cmd) {
  cmd.add_option("--wide-view", hfov_deg,
                 "Beyond the paper: a wide simulated camera of this horizontal field of view "
                 "(deg, up to 180), made of --wide-view-cameras pinhole views side by side; 0 = "
                 "the world's camera")
      ->capture_default_str();
  cmd.add_option("--wide-view-cameras", cameras, "Pinhole views of the wide camera (2-4)")
      ->capture_default_str();
}

sim::WideView ViewArgs::view() const {
  if (hfov_deg == 0.0) return {};
  if (!(hfov_deg > 1.0 && hfov_deg <= 180.0))
    throw Error("--wide-view " + std::to_string(hfov_deg) +
                ": the field of view must be in (1, 180] deg, e.g. 150");
  if (cameras < 2 || cameras > 4)
    throw Error("--wide-view-cameras " + std::to_string(cameras) + ": use 2, 3 or 4 views");
  return {hfov_deg, cameras};
}

void ViewArgs::check_sim_only(bool drone) const {
  if (drone && hfov_deg != 0.0)
    throw Error("--wide-view: a drone flies its own camera; drop --wide-view with --vehicle");
}

void ExpertArgs::add_to(CLI::App& cmd) {
  cmd.add_option("--expert-knowledge", knowledge,
                 "What the expert knows: visible (obstacles seen by the camera) or full_map")
      ->capture_default_str();
  cmd.add_option("--expert-delay", reaction_delay_s, "Expert reaction delay (s)")
      ->capture_default_str();
  cmd.add_option("--expert-noise", noise, "Std of noise on the expert's commands")
      ->capture_default_str();
  cmd.add_option("--expert-overcorrection", overcorrection,
                 "Gain on the expert's commands (> 1: over-strong corrections)")
      ->capture_default_str();
  cmd.add_option("--expert-memory", planner.memory_s,
                 "How long the expert remembers an obstacle after it left the view (s)")
      ->capture_default_str();
  cmd.add_option("--expert-margin", planner.safety_margin_m,
                 "Clearance beyond the body radius the expert keeps (m)")
      ->capture_default_str();
  cmd.add_option("--expert-horizon", planner.horizon_s, "The expert's planning horizon (s)")
      ->capture_default_str();
  cmd.add_option("--expert-blend", planner.blend_temperature,
                 "Cost temperature that blends the expert's candidate commands (0: the cheapest)")
      ->capture_default_str();
}

ExpertOptions ExpertArgs::options() const {
  ExpertOptions o = planner;
  o.knowledge = parse_expert_knowledge(knowledge, "--expert-knowledge");
  o.reaction_delay_s = reaction_delay_s;
  o.noise_stddev = noise;
  o.overcorrection_gain = overcorrection;
  const double shortest = std::max(o.switch_s, o.takeover_lookahead_s);
  if (!(o.horizon_s >= shortest))
    throw Error("--expert-horizon must be at least " + std::to_string(shortest).substr(0, 4) +
                " s (the expert's switch time and takeover lookahead)");
  // name the option, not the field: "--expert-memory must be >= 0"
  static constexpr OptionOfField kOptions[] = {{"memory_s", "--expert-memory"},
                                               {"safety_margin_m", "--expert-margin"},
                                               {"horizon_s", "--expert-horizon"},
                                               {"blend_temperature", "--expert-blend"},
                                               {"reaction_delay_s", "--expert-delay"},
                                               {"noise_stddev", "--expert-noise"},
                                               {"overcorrection_gain", "--expert-overcorrection"}};
  if (const Validity v = o.is_valid(); !v) throw option_error(v.invalid(), kOptions, "expert");
  return o;
}

std::optional<double> parse_lambda(const std::string& text) {
  if (text == "auto") return std::nullopt;
  std::size_t used = 0;
  double v = -1;
  try {
    v = std::stod(text, &used);
  } catch (const std::exception&) {
    used = 0;
  }
  if (used != text.size() || !(v >= 0) || !std::isfinite(v))
    throw Error("--lambda '" + text + "': expected 'auto' or a number >= 0");
  return v;
}

void LearnerArgs::add_to(CLI::App& cmd) {
  cmd.add_option("--learner", learner,
                 "The learner: ridge (the paper's grouped ridge regression), boosted "
                 "(gradient-boosted trees) or cnn (a convolutional network on the camera frame, "
                 "docs/learners.md)")
      ->capture_default_str();
  cmd.add_option("--learner-options", options,
                 "The learner's options as a JSON object, e.g. '{\"rounds\": 200}' for boosted")
      ->capture_default_str();
  cmd.add_option("--lambda", lambda,
                 "Ridge strength: 'auto' (chosen on held-out flights) or a "
                 "number >= 0")
      ->capture_default_str();
}

std::unique_ptr<Learner> LearnerArgs::make() const {
  nlohmann::json o;
  try {
    o = nlohmann::json::parse(options);
  } catch (const nlohmann::json::exception&) {
    throw Error("--learner-options '" + options +
                "' is not JSON; write an object, e.g. '{\"rounds\": 200}'");
  }
  if (!o.is_object()) throw Error("--learner-options '" + options + "' must be a JSON object");
  if (const auto value = parse_lambda(lambda)) {
    if (learner != "ridge")
      throw Error("--lambda is ridge's; learner " + learner + " takes --learner-options");
    o["lambda"] = *value;
  }
  try {
    return make_learner(learner, o);
  } catch (const Error& e) {
    throw Error(std::string("--learner: ") + e.what());
  }
}

void PilotArgs::add_to(CLI::App& cmd) {
  cmd.add_option("--policy", policy, "Policy file to fly (written by train or dagger)");
  cmd.add_option("--pilot", pilot, "expert, straight, flow-balance, or human (with --studio)");
  cmd.add_flag("--allow-camera-mismatch", allow_camera_mismatch,
               "Fly a policy with another camera than it was trained with (says so)");
}

PilotFactory PilotArgs::factory(const FeatureLayout& layout, const CameraSpec& camera,
                                std::string* name) const {
  if (policy.empty() == pilot.empty())
    throw Error("pass either --policy FILE or --pilot expert|straight|flow-balance");
  if (!pilot.empty()) {
    *name = pilot;
    if (pilot == "expert") return {};
    try {
      return baseline_pilot_factory(pilot);
    } catch (const Error&) {
      throw Error("--pilot '" + pilot +
                  "': use expert, straight or flow-balance (or --policy FILE)");
    }
  }
  *name = std::filesystem::path(policy).stem().string();
  try {
    auto p = load_policy(policy);
    const std::string note = check_policy(*p, layout, camera, allow_camera_mismatch, policy);
    if (!note.empty()) progress_line("warning: " + note);
    return policy_pilot_factory(std::move(p), allow_camera_mismatch, *name);
  } catch (const Error& e) {
    throw Error(std::string("--policy: ") + e.what());
  }
}

CameraSpec world_camera(const sim::World& world) {
  return world.params().camera.spec();
}

void FrameArgs::add_to(CLI::App& cmd, const std::string& default_frames) {
  frames = default_frames;
  cmd.add_option("--frames", frames, "Camera frames in the recording: none, png or jpeg")
      ->capture_default_str();
  cmd.add_option("--jpeg-quality", jpeg_quality, "JPEG quality of the frames (0-100)")
      ->capture_default_str();
}

RecorderOptions FrameArgs::options() const {
  RecorderOptions o;
  try {
    o.frames = parse_frame_encoding(frames);
  } catch (const Error& e) {
    throw Error(std::string("--frames: ") + e.what());
  }
  o.jpeg_quality = jpeg_quality;
  static constexpr OptionOfField kOptions[] = {{"frames", "--frames"},
                                               {"jpeg_quality", "--jpeg-quality"}};
  if (const Validity v = o.is_valid(); !v) throw option_error(v.invalid(), kOptions, "recording");
  return o;
}

void progress_line(std::string_view line) {
  if (!process_team().leader()) return;  // under mpirun: rank 0 speaks for the job
  static const auto start = std::chrono::steady_clock::now();
  const double t = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  std::fprintf(stderr, "[%7.1f s] %.*s\n", t, static_cast<int>(line.size()), line.data());
}

}  // namespace forestpilot::app
