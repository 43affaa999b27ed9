// forestpilot features FRAME.png [--prev PREV.png] [--grid 15x7] [--format text|json|csv]
//
// Prints the feature vector of one camera frame in layout order (visual part first, then the flight
// features, which are zero for a lone frame: no command history, drift or yaw).
#include <cstdio>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "apps/commands.hpp"
#include "apps/run_options.hpp"
#include "forestpilot/core/error.hpp"
#include "forestpilot/vision/feature_extractor.hpp"
#include "forestpilot/vision/windows.hpp"

namespace forestpilot::app {
namespace {

struct FeaturesArgs {
  std::string frame;
  std::string prev;
  std::string format = "text";
  FeatureArgs features;
};

// Reads an 8-bit BGR image; a missing or unreadable file is an error naming `option` and the path.
cv::Mat read_frame(const std::string& path, const std::string& option) {
  if (!std::filesystem::exists(path))
    throw Error(option + " " + path +
                ": no such file; give the path of a PNG or JPEG camera frame");
  cv::Mat img = cv::imread(path, cv::IMREAD_COLOR);
  if (img.empty())
    throw Error(
        option + " " + path +
        ": not an image OpenCV can read (corrupt or not PNG/JPEG/BMP); re-export the frame");
  return img;
}

std::string value_text(float v) {
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%.9g", static_cast<double>(v));
  return buf;
}

void run(const FeaturesArgs& args) {
  const FeatureOptions options = args.features.options();
  if (!options.memory_s.empty() || options.lookahead_s > 0.0)
    throw Error(
        "--memory and --latency-compensation are features of a flight (fly, dagger, evaluate); "
        "'features' computes one frame: drop them");

  const cv::Mat frame = read_frame(args.frame, "FRAME");
  cv::Mat prev;
  if (!args.prev.empty()) {
    prev = read_frame(args.prev, "--prev");
    if (prev.size() != frame.size())
      throw Error("--prev " + args.prev + " is " + std::to_string(prev.cols) + "x" +
                  std::to_string(prev.rows) + " but FRAME " + args.frame + " is " +
                  std::to_string(frame.cols) + "x" + std::to_string(frame.rows) +
                  "; flow needs two frames of the same size");
  }
  try {
    make_window_grid(frame.cols, frame.rows, options.grid_x, options.grid_y);
  } catch (const Error& e) {
    throw Error(std::string("--grid ") + args.features.grid + ": " + e.what());
  }

  FeatureExtractor extractor(options);
  std::vector<float> values(extractor.layout().dim(), 0.0f);
  if (!prev.empty()) extractor.compute(prev, values);
  extractor.compute(frame, values);
  const FeatureLayout& layout = extractor.layout();

  std::ostringstream out;
  if (args.format == "text") {
    for (float v : values) out << value_text(v) << "\n";
  } else if (args.format == "csv") {
    for (int i = 0; i < layout.dim(); ++i) out << (i ? "," : "") << layout.feature_name(i);
    out << "\n";
    for (int i = 0; i < layout.dim(); ++i) out << (i ? "," : "") << value_text(values[i]);
    out << "\n";
  } else if (args.format == "json") {
    const auto& t = extractor.last_timings();
    nlohmann::json j = {{"frame", args.frame},
                        {"prev", args.prev.empty() ? nlohmann::json() : nlohmann::json(args.prev)},
                        {"width", frame.cols},
                        {"height", frame.rows},
                        {"flow_method", to_string(options.flow_method)},
                        {"layout", layout.to_json()},
                        {"values", values},
                        {"timings_s",
                         {{"color", t.color_s},
                          {"radon", t.radon_s},
                          {"structure_tensor", t.structure_tensor_s},
                          {"laws", t.laws_s},
                          {"flow", t.flow_s},
                          {"total", t.total_s}}}};
    out << j.dump() << "\n";
  } else {
    throw Error("--format '" + args.format + "': use text, json or csv");
  }
  std::fputs(out.str().c_str(), stdout);
}

}  // namespace

void add_features_command(CLI::App& app) {
  auto args = std::make_shared<FeaturesArgs>();
  auto* cmd = app.add_subcommand(
      "features", "Print the feature vector of one camera frame (spec/features.md layout)");
  cmd->add_option("FRAME", args->frame, "Camera frame (PNG, JPEG, ...)")->required();
  cmd->add_option("--prev", args->prev, "Previous frame, for optical flow (same size)");
  cmd->add_option("--format", args->format, "text (one value per line), json or csv")
      ->capture_default_str();
  args->features.add_to(*cmd);
  cmd->callback([args] { run(*args); });
}

}  // namespace forestpilot::app
