#include "forestpilot/vision/layout.hpp"

#include <cassert>
#include <charconv>
#include <cmath>
#include <nlohmann/json.hpp>
#include <sstream>

#include "forestpilot/core/error.hpp"

namespace forestpilot {

std::string seconds_group_name(std::string_view prefix, double seconds) {
  char buf[32];
  const auto r = std::to_chars(buf, buf + sizeof(buf), seconds);  // shortest round trip
  return std::string(prefix) + std::string(buf, r.ptr) + "s";
}

std::optional<double> seconds_of_group(std::string_view name, std::string_view prefix) {
  if (name.size() <= prefix.size() + 1 || name.substr(0, prefix.size()) != prefix ||
      name.back() != 's')
    return std::nullopt;
  const std::string_view number = name.substr(prefix.size(), name.size() - prefix.size() - 1);
  double value = 0.0;
  const auto r = std::from_chars(number.data(), number.data() + number.size(), value);
  if (r.ec != std::errc() || r.ptr != number.data() + number.size() || !std::isfinite(value) ||
      value <= 0.0)
    return std::nullopt;
  return value;
}

FeatureLayout FeatureLayout::paper(int nx, int ny, const GroupSelection& g) {
  std::vector<FeatureGroup> groups;
  auto add = [&](bool on, std::string_view name, int size, bool per_window) {
    if (on) groups.push_back({std::string(name), size, per_window});
  };
  add(g.radon, kRadon, kRadonSize, true);
  add(g.structure_tensor, kStructureTensor, kStructureTensorSize, true);
  add(g.laws, kLaws, kLawsSize, true);
  add(g.flow, kFlow, kFlowSize, true);
  add(g.command_history, kCommandHistory, kCommandHistorySize, false);
  add(g.drift, kDrift, 1, false);
  add(g.yaw_deviation, kYawDeviation, 1, false);
  return FeatureLayout(nx, ny, std::move(groups));
}

FeatureLayout::FeatureLayout(int nx, int ny, std::vector<FeatureGroup> groups)
    : nx_(nx), ny_(ny), groups_(std::move(groups)) {
  if (nx_ < 1 || ny_ < 1) throw Error("feature layout: the window grid must be at least 1x1");
  bool seen_flight = false;
  for (const auto& g : groups_) {
    if (g.size < 1) throw Error("feature layout: group '" + g.name + "' has no values");
    if (g.per_window && seen_flight)
      throw Error("feature layout: visual group '" + g.name + "' listed after a flight group");
    seen_flight = seen_flight || !g.per_window;
    for (const auto& other : groups_)
      if (&other != &g && other.name == g.name)
        throw Error("feature layout: group '" + g.name + "' listed twice");
  }
  // in-window offsets for visual groups, absolute offsets for flight groups
  for (const auto& g : groups_)
    if (g.per_window) {
      offsets_.push_back(window_stride_);
      window_stride_ += g.size;
    }
  dim_ = window_count() * window_stride_;
  for (const auto& g : groups_)
    if (!g.per_window) {
      offsets_.push_back(dim_);
      dim_ += g.size;
    }
}

int FeatureLayout::find_group(std::string_view name) const {
  for (std::size_t i = 0; i < groups_.size(); ++i)
    if (groups_[i].name == name) return static_cast<int>(i);
  return -1;
}

int FeatureLayout::offset(int group, int window) const {
  assert(group >= 0 && group < static_cast<int>(groups_.size()));
  const auto& g = groups_[group];
  if (!g.per_window) return offsets_[group];
  assert(window >= 0 && window < window_count());
  return window * window_stride_ + offsets_[group];
}

int FeatureLayout::group_total(int group) const {
  const auto& g = groups_[group];
  return g.per_window ? g.size * window_count() : g.size;
}

std::vector<int> FeatureLayout::group_of_features() const {
  std::vector<int> out(dim_, -1);
  for (int gi = 0; gi < static_cast<int>(groups_.size()); ++gi) {
    const auto& g = groups_[gi];
    const int windows = g.per_window ? window_count() : 1;
    for (int w = 0; w < windows; ++w)
      for (int k = 0; k < g.size; ++k) out[offset(gi, w) + k] = gi;
  }
  return out;
}

std::vector<int> FeatureLayout::window_of_features() const {
  std::vector<int> out(dim_, -1);
  for (int i = 0; i < visual_dim(); ++i) out[i] = i / window_stride_;
  return out;
}

std::string FeatureLayout::feature_name(int feature) const {
  assert(feature >= 0 && feature < dim_);
  if (feature >= visual_dim()) {
    for (int gi = 0; gi < static_cast<int>(groups_.size()); ++gi) {
      const auto& g = groups_[gi];
      if (!g.per_window && feature >= offsets_[gi] && feature < offsets_[gi] + g.size)
        return g.name + "[" + std::to_string(feature - offsets_[gi]) + "]";
    }
  }
  const int window = feature / window_stride_;
  const int in_window = feature % window_stride_;
  for (int gi = 0; gi < static_cast<int>(groups_.size()); ++gi) {
    const auto& g = groups_[gi];
    if (g.per_window && in_window >= offsets_[gi] && in_window < offsets_[gi] + g.size)
      return g.name + "[" + std::to_string(window * g.size + in_window - offsets_[gi]) + "]";
  }
  assert(false);
  return {};
}

nlohmann::json FeatureLayout::to_json() const {
  nlohmann::json groups = nlohmann::json::array();
  for (int gi = 0; gi < static_cast<int>(groups_.size()); ++gi) {
    const auto& g = groups_[gi];
    nlohmann::json jg = {{"name", g.name},
                         {"size", g.size},
                         {"per_window", g.per_window},
                         {"offset", offset(gi, 0)},
                         {"total", group_total(gi)}};
    if (g.per_window) jg["stride"] = window_stride_;
    groups.push_back(jg);
  }
  return {
      {"grid", {nx_, ny_}}, {"dim", dim_}, {"window_stride", window_stride_}, {"groups", groups}};
}

FeatureLayout FeatureLayout::from_json(const nlohmann::json& j, std::string_view what) {
  const std::string where(what);
  try {
    const auto& grid = j.at("grid");
    if (!grid.is_array() || grid.size() != 2) throw Error(where + ": 'grid' must be [nx, ny]");
    std::vector<FeatureGroup> groups;
    for (const auto& jg : j.at("groups"))
      groups.push_back({jg.at("name").get<std::string>(), jg.at("size").get<int>(),
                        jg.at("per_window").get<bool>()});
    FeatureLayout layout(grid[0].get<int>(), grid[1].get<int>(), std::move(groups));
    if (j.contains("dim") && j.at("dim").get<int>() != layout.dim())
      throw Error(where + ": 'dim' is " + std::to_string(j.at("dim").get<int>()) +
                  " but its groups give " + std::to_string(layout.dim()) +
                  " values; the file is corrupt");
    return layout;
  } catch (const nlohmann::json::exception& e) {
    throw Error(where + ": malformed feature layout (" + e.what() +
                "); expected {\"grid\": [nx, ny], \"groups\": [{\"name\", \"size\", "
                "\"per_window\"}, ...]}");
  } catch (const Error& e) {
    const std::string msg = e.what();
    if (msg.rfind(where, 0) == 0) throw;
    throw Error(where + ": " + msg);
  }
}

std::string FeatureLayout::describe() const {
  std::ostringstream os;
  os << nx_ << "x" << ny_ << " windows, ";
  bool first = true;
  for (const auto& g : groups_) {
    os << (first ? "" : "+") << g.name;
    first = false;
  }
  os << ", " << dim_ << " values";
  return os.str();
}

}  // namespace forestpilot
