// The feature layout: which groups a feature vector holds, where, and how large they are.
//
// The layout is data that travels with every vector, model and dataset, so that per-group
// regularization, ablation (dropping a group) and attribution (contribution per window and group)
// need no hard-coded offsets. The paper's layout (spec/features.md):
//
//     for each of the nx * ny windows, row-major from the top-left:
//         radon (30) | structure_tensor (15) | laws (8) | flow (5)
//     then: command_history (7) | drift (1) | yaw_deviation (1)
//
// 15 x 7 windows give 105 * 58 + 9 = 6099 values. Any group can be switched off; the offsets of the
// others close up.
//
// Beyond the paper (docs/beyond.md), off by default, more flight-like groups follow, each named
// with its parameter so that a policy flies only the features it was trained on:
//     memory_<tau>s (nx * window stride): the exponential average, time constant tau, of the
//         column profile of the visual features (each window column's mean over its rows);
//     ahead_command_history_<L>s (7), ahead_drift_<L>s (1): latency compensation, the command
//         history and the drift extrapolated L seconds ahead.
#pragma once

#include <nlohmann/json_fwd.hpp>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace forestpilot {

// Group names and sizes of the paper (values per window for visual groups, in total for flight).
inline constexpr std::string_view kRadon = "radon";
inline constexpr std::string_view kStructureTensor = "structure_tensor";
inline constexpr std::string_view kLaws = "laws";
inline constexpr std::string_view kFlow = "flow";
inline constexpr std::string_view kCommandHistory = "command_history";
inline constexpr std::string_view kDrift = "drift";
inline constexpr std::string_view kYawDeviation = "yaw_deviation";
inline constexpr int kRadonSize = 30;
inline constexpr int kStructureTensorSize = 15;
inline constexpr int kLawsSize = 8;
inline constexpr int kFlowSize = 5;
inline constexpr int kCommandHistorySize = 7;
inline constexpr std::string_view kMemoryPrefix = "memory_";
inline constexpr std::string_view kAheadHistoryPrefix = "ahead_command_history_";
inline constexpr std::string_view kAheadDriftPrefix = "ahead_drift_";

// "memory_0.5s" from (kMemoryPrefix, 0.5); the seconds printed exactly (%g of a value that
// round-trips), so that the name parses back to the same number.
std::string seconds_group_name(std::string_view prefix, double seconds);
// The seconds of a group named by seconds_group_name() with `prefix`, or nothing when `name` is
// not such a group.
std::optional<double> seconds_of_group(std::string_view name, std::string_view prefix);

struct FeatureGroup {
  std::string name;
  int size = 0;            // values per window (visual) or in total (flight)
  bool per_window = true;  // visual group repeated in every window, or one flight group
  bool operator==(const FeatureGroup&) const = default;
};

// Which of the paper's groups a layout holds (all by default).
struct GroupSelection {
  bool radon = true;
  bool structure_tensor = true;
  bool laws = true;
  bool flow = true;
  bool command_history = true;
  bool drift = true;
  bool yaw_deviation = true;
  bool operator==(const GroupSelection&) const = default;
};

class FeatureLayout {
 public:
  // The paper's layout over an nx x ny window grid with the selected groups.
  static FeatureLayout paper(int nx = 15, int ny = 7, const GroupSelection& groups = {});

  // A layout from explicit groups, in order; visual groups must come before flight groups.
  FeatureLayout(int nx, int ny, std::vector<FeatureGroup> groups);

  int grid_x() const { return nx_; }
  int grid_y() const { return ny_; }
  int window_count() const { return nx_ * ny_; }
  // Number of values in the vector.
  int dim() const { return dim_; }
  // Values per window (sum of the visual groups' sizes).
  int window_stride() const { return window_stride_; }
  // Number of visual values (window_count() * window_stride()); flight features follow them.
  int visual_dim() const { return window_count() * window_stride_; }

  const std::vector<FeatureGroup>& groups() const { return groups_; }
  // Index of the group named `name` in groups(), or -1.
  int find_group(std::string_view name) const;
  bool has_group(std::string_view name) const { return find_group(name) >= 0; }
  // Offset of visual group `group` inside window `window`, or of flight group `group`.
  int offset(int group, int window = 0) const;
  // Total number of values of group `group` in the vector (|g| in the paper's regularization).
  int group_total(int group) const;
  // Group index of every feature (size dim()).
  std::vector<int> group_of_features() const;
  // Window of every feature, -1 for flight features (size dim()).
  std::vector<int> window_of_features() const;
  // "radon[37]": group name and the index within the group, in layout order (CSV column names).
  std::string feature_name(int feature) const;

  nlohmann::json to_json() const;
  // Parses to_json()'s output; throws forestpilot::Error naming `what` on a malformed layout.
  static FeatureLayout from_json(const nlohmann::json& j, std::string_view what = "layout");

  // Short description, e.g. "15x7 windows, radon+structure_tensor+laws+flow, 6099 values".
  std::string describe() const;

  bool operator==(const FeatureLayout& other) const {
    return nx_ == other.nx_ && ny_ == other.ny_ && groups_ == other.groups_;
  }

 private:
  int nx_ = 0;
  int ny_ = 0;
  std::vector<FeatureGroup> groups_;
  std::vector<int> offsets_;  // in-window offset (visual) or absolute offset (flight)
  int window_stride_ = 0;
  int dim_ = 0;
};

}  // namespace forestpilot
