#include "forestpilot/eval/metrics.hpp"

#include <algorithm>
#include <boost/math/special_functions/gamma.hpp>
#include <cmath>
#include <cstdio>
#include <limits>
#include <nlohmann/json.hpp>

#include "forestpilot/core/error.hpp"

namespace forestpilot {

std::string to_string(FailureType t) {
  switch (t) {
    case FailureType::large_tree:
      return "large tree";
    case FailureType::thin_tree:
      return "thin tree";
    case FailureType::leaves_and_branches:
      return "leaves and branches";
    case FailureType::other:
      return "other obstacle";
    case FailureType::too_narrow_fov:
      return "too narrow FOV";
  }
  return "?";
}

FailureType failure_type_from_string(const std::string& name) {
  std::string known;
  for (int t = 0; t < kFailureTypes; ++t) {
    const auto type = static_cast<FailureType>(t);
    if (to_string(type) == name) return type;
    known += (t ? ", \"" : "\"") + to_string(type) + "\"";
  }
  throw Error("unknown failure type \"" + name + "\"; expected one of " + known);
}

int MetricsTotals::failure_count() const {
  int n = 0;
  for (int f : failures) n += f;
  return n;
}

int MetricsTotals::failure_count_excluding_fov_and_foliage() const {
  return failure_count() - failures[static_cast<int>(FailureType::too_narrow_fov)] -
         failures[static_cast<int>(FailureType::leaves_and_branches)];
}

namespace {
double per(double distance, int count) {
  return count > 0 ? distance / count : std::numeric_limits<double>::infinity();
}
}  // namespace

DistancePerFailure distance_per_failure(double distance_m, int failures) {
  DistancePerFailure d;
  d.distance_m = distance_m;
  d.failures = failures;
  d.value_m = per(distance_m, failures);
  // chi2(p; 2k) / 2 is the p-quantile of a Gamma(k, 1): boost's gamma_p_inv
  const double rate_low = failures > 0 ? boost::math::gamma_p_inv(failures, 0.025) : 0.0;
  const double rate_high = boost::math::gamma_p_inv(failures + 1, 0.975);
  d.low_m = distance_m / rate_high;
  d.high_m = rate_low > 0 ? distance_m / rate_low : std::numeric_limits<double>::infinity();
  return d;
}

std::string DistancePerFailure::str() const {
  char buf[96];
  if (failures == 0)
    std::snprintf(buf, sizeof(buf), "none in %.0f m [>= %.1f]", distance_m, low_m);
  else
    std::snprintf(buf, sizeof(buf), "%.1f [%.1f, %.1f]", value_m, low_m, high_m);
  return buf;
}

DistancePerFailure MetricsTotals::per_failure() const {
  return forestpilot::distance_per_failure(distance_m, failure_count());
}
DistancePerFailure MetricsTotals::per_failure_excluding_fov_and_foliage() const {
  return forestpilot::distance_per_failure(distance_m, failure_count_excluding_fov_and_foliage());
}

double MetricsTotals::distance_per_failure() const {
  return per(distance_m, failure_count());
}
double MetricsTotals::distance_per_failure_excluding_fov_and_foliage() const {
  return per(distance_m, failure_count_excluding_fov_and_foliage());
}
double MetricsTotals::metres_per_tree_passed() const {
  return per(distance_m, trees_passed);
}
double MetricsTotals::active_share() const {
  return trees_passed > 0 ? static_cast<double>(actively_avoided) / trees_passed : std::nan("");
}
double MetricsTotals::intervention_share() const {
  return flights > 0 ? static_cast<double>(flights_with_intervention) / flights : std::nan("");
}

MetricsTotals& MetricsTotals::operator+=(const MetricsTotals& o) {
  flights += o.flights;
  distance_m += o.distance_m;
  for (int i = 0; i < kFailureTypes; ++i) failures[i] += o.failures[i];
  trees_passed += o.trees_passed;
  actively_avoided += o.actively_avoided;
  flights_with_intervention += o.flights_with_intervention;
  interventions += o.interventions;
  steps += o.steps;
  strong_steps += o.strong_steps;
  return *this;
}

void to_json(nlohmann::json& j, const MetricsTotals& m) {
  nlohmann::json failures = nlohmann::json::object();
  for (int t = 0; t < kFailureTypes; ++t)
    failures[to_string(static_cast<FailureType>(t))] = m.failures[t];
  j = {{"flights", m.flights},
       {"distance_m", m.distance_m},
       {"failures", failures},
       {"trees_passed", m.trees_passed},
       {"actively_avoided", m.actively_avoided},
       {"flights_with_intervention", m.flights_with_intervention},
       {"interventions", m.interventions},
       {"steps", m.steps},
       {"strong_steps", m.strong_steps}};
}

namespace {

// Field `key` of the metrics object `j` (`where`: the object's name in the message), or an error
// naming it.
template <typename T>
T metrics_field(const nlohmann::json& j, const std::string& key, const char* where = "metrics") {
  const auto it = j.find(key);
  if (it == j.end()) throw Error(std::string(where) + ": missing field \"" + key + "\"");
  if (!it->is_number())
    throw Error(std::string(where) + ": \"" + key + "\" must be a number, got " + it->dump());
  return it->get<T>();
}

}  // namespace

void from_json(const nlohmann::json& j, MetricsTotals& m) {
  if (!j.is_object())
    throw Error(std::string("metrics: expected an object of named fields, got ") + j.type_name());
  m.flights = metrics_field<int>(j, "flights");
  m.distance_m = metrics_field<double>(j, "distance_m");
  const auto failures = j.find("failures");
  if (failures == j.end() || !failures->is_object())
    throw Error("metrics: \"failures\" must be an object with a count per failure type");
  for (int t = 0; t < kFailureTypes; ++t)
    m.failures[t] =
        metrics_field<int>(*failures, to_string(static_cast<FailureType>(t)), "metrics: failures");
  m.trees_passed = metrics_field<int>(j, "trees_passed");
  m.actively_avoided = metrics_field<int>(j, "actively_avoided");
  m.flights_with_intervention = metrics_field<int>(j, "flights_with_intervention");
  m.interventions = metrics_field<std::int64_t>(j, "interventions");
  m.steps = metrics_field<std::int64_t>(j, "steps");
  m.strong_steps = metrics_field<std::int64_t>(j, "strong_steps");
}

void FlightMetrics::close_track(std::int32_t, Track& t) {
  // the tree left the image: through a side edge and near, it was passed
  if (t.passed || t.kind != sim::ObstacleKind::tree || !t.last_at_edge ||
      t.last_distance_m > kPassedWithin_m)
    return;
  t.passed = true;
  ++totals_.trees_passed;
  const double from = std::max(t.first_visible_s, t.last_visible_s - kActiveWindow_s);
  for (const auto& [time, magnitude] : commands_)
    if (time >= from - 1e-9 && time <= t.last_visible_s + 1e-9 && magnitude > kStrongCommand) {
      ++totals_.actively_avoided;
      break;
    }
}

void FlightMetrics::add(const FrameFacts& frame) {
  const double previous_s = time_s_;
  const bool first = totals_.steps == 0;
  time_s_ = frame.time_s;
  ++totals_.steps;
  if (std::abs(frame.command) > kStrongCommand) ++totals_.strong_steps;
  if (frame.intervention) ++totals_.interventions;

  // 1. impacts, classified by what the frames before them showed
  for (const Impact& impact : frame.impacts) {
    const auto it = tracks_.find(impact.obstacle_id);
    const bool seen = it != tracks_.end() && it->second.last_visible_s >= time_s_ - kFovLookback_s;
    FailureType type = FailureType::too_narrow_fov;
    if (seen) {
      switch (impact.kind) {
        case sim::ObstacleKind::tree:
          type = impact.thin_tree ? FailureType::thin_tree : FailureType::large_tree;
          break;
        case sim::ObstacleKind::branch:
        case sim::ObstacleKind::foliage:
          type = FailureType::leaves_and_branches;
          break;
        default:
          type = FailureType::other;
          break;
      }
    }
    ++totals_.failures[static_cast<int>(type)];
    types_.push_back(type);
  }
  if (!frame.impacts.empty()) {
    // the vehicle was put back elsewhere: what it saw before is not passed
    tracks_.clear();
    commands_.clear();
  }

  // 2. this frame's visibility
  commands_.emplace_back(time_s_, std::abs(frame.command));
  while (!commands_.empty() && commands_.front().first < time_s_ - kActiveWindow_s - 1.0)
    commands_.erase(commands_.begin());
  for (const SeenObstacle& s : frame.seen) {
    if (s.pixels < kVisiblePixels) continue;
    Track& t = tracks_[s.id];
    if (t.last_visible_s < previous_s - 1e-9 || first) t.first_visible_s = time_s_;
    t.kind = s.kind;
    t.thin_tree = s.thin_tree;
    t.last_visible_s = time_s_;
    t.last_at_edge = s.at_left_edge || s.at_right_edge;
    t.last_distance_m = s.distance_m;
  }
  // 3. trees visible in the previous frame and not in this one have left the image
  for (auto it = tracks_.begin(); it != tracks_.end();) {
    Track& t = it->second;
    if (t.last_visible_s < time_s_ - 1e-9 && t.last_visible_s >= previous_s - 1e-9 && !first)
      close_track(it->first, t);
    // forget what has been out of sight for a while
    if (t.last_visible_s < time_s_ - 2 * kActiveWindow_s)
      it = tracks_.erase(it);
    else
      ++it;
  }
}

MetricsTotals FlightMetrics::finish(double distance_m) {
  MetricsTotals t = totals_;
  t.flights = 1;
  t.distance_m = distance_m;
  t.flights_with_intervention = t.interventions > 0 ? 1 : 0;
  return t;
}

MetricsObserver::MetricsObserver(const sim::SimVehicle& vehicle) : vehicle_(vehicle) {}

void MetricsObserver::on_step(const FlightStep& step) {
  facts_.time_s = step.observation.time_s;
  facts_.command = step.command;
  facts_.intervention = step.intervention;
  facts_.impacts.clear();
  for (const auto& c : vehicle_.collisions_last_step())
    facts_.impacts.push_back({c.obstacle_id, c.kind, c.thin_tree});

  // obstacles in the id buffer: pixels and whether they touch a side edge
  facts_.seen.clear();
  scan_.clear();
  const cv::Mat& ids = vehicle_.ids();
  if (!ids.empty()) {
    const int last = ids.cols - 1;
    for (int r = 0; r < ids.rows; ++r) {
      const std::int32_t* row = ids.ptr<std::int32_t>(r);
      std::int32_t run_id = 0;
      SeenObstacle* run = nullptr;
      for (int c = 0; c <= last; ++c) {
        const std::int32_t id = row[c];
        if (id == 0) continue;
        if (id != run_id) {
          run = &scan_[id];
          run->id = id;
          run_id = id;
        }
        ++run->pixels;
        if (c == 0) run->at_left_edge = true;
        if (c == last) run->at_right_edge = true;
      }
    }
    // kind and distance of the ones near enough to matter (passing within 10 m)
    const auto& s = vehicle_.state();
    const double reach = kPassedWithin_m + 2.0;
    vehicle_.world().obstacles_in(
        sim::Rect{s.x_m - reach, s.x_m + reach, s.y_m - reach, s.y_m + reach}, near_,
        vehicle_.scenario());
    for (auto& [id, seen] : scan_) {
      seen.kind = sim::ObstacleKind::rock;  // far: not a tree that can be passed
      seen.distance_m = std::numeric_limits<double>::infinity();
      for (const auto& o : near_)
        if (o.id == id) {
          seen.kind = o.kind;
          seen.thin_tree = o.is_thin_tree();
          seen.distance_m = std::hypot(o.x_m - s.x_m, o.y_m - s.y_m);
          break;
        }
      facts_.seen.push_back(seen);
    }
  }
  metrics_.add(facts_);
}

}  // namespace forestpilot
