// The paper's metrics (spec/evaluation.md), from the simulator's ground truth.
//
//   distance per failure   autonomous distance along the reference direction / failures; for all
//                          failures, and for all but "too narrow FOV" and "leaves and branches".
//   failure type           of each collision: large tree, thin tree, leaves and branches (branch,
//                          foliage), other obstacle (pole, sign, bush, rock), or too narrow FOV
//                          when the obstacle hit was not visible (fewer than 20 pixels of it in the
//                          obstacle-id buffer) in any frame of the last 1.0 s before impact.
//   trees passed           a tree that was visible leaves the image through its left or right edge
//                          while within 10 m; reported as metres per tree passed.
//   actively avoided       a passed tree during whose last 2 s of visibility the executed command
//                          was strong (|u| > 0.25); reported as the share of passed trees.
//   interventions          share of flights (scenarios in the arena) in which the expert took over.
//
// FlightMetrics consumes one FrameFacts per control step, so it can be fed by the simulator
// (MetricsObserver, below) or by hand-built flights in tests.
#pragma once

#include <array>
#include <cstdint>
#include <nlohmann/json_fwd.hpp>
#include <string>
#include <unordered_map>
#include <vector>

#include "forestpilot/control/controller.hpp"
#include "forestpilot/sim/sim_vehicle.hpp"

namespace forestpilot {

enum class FailureType { large_tree, thin_tree, leaves_and_branches, other, too_narrow_fov };
inline constexpr int kFailureTypes = 5;
std::string to_string(FailureType t);  // "large tree", "thin tree", ...
// The failure type that to_string names `name`; throws forestpilot::Error for any other name.
FailureType failure_type_from_string(const std::string& name);

inline constexpr int kVisiblePixels = 20;        // fewer pixels: not visible
inline constexpr double kFovLookback_s = 1.0;    // visibility window before an impact (s)
inline constexpr double kPassedWithin_m = 10.0;  // a tree passes the edge within this (m)
inline constexpr double kActiveWindow_s = 2.0;   // last seconds of visibility for "active" (s)

// An obstacle as one frame shows it.
struct SeenObstacle {
  std::int32_t id = 0;
  sim::ObstacleKind kind = sim::ObstacleKind::tree;
  bool thin_tree = false;
  int pixels = 0;              // in the obstacle-id buffer
  bool at_left_edge = false;   // some pixel in the image's first column
  bool at_right_edge = false;  // some pixel in the last column
  double distance_m = 0.0;     // horizontal distance from the vehicle to the obstacle's anchor
};

struct Impact {
  std::int32_t obstacle_id = 0;
  sim::ObstacleKind kind = sim::ObstacleKind::tree;
  bool thin_tree = false;
};

// What one control step contributes to the metrics.
struct FrameFacts {
  double time_s = 0.0;
  double command = 0.0;  // executed lateral command
  bool intervention = false;
  std::vector<SeenObstacle> seen;  // obstacles with at least one pixel in this frame
  std::vector<Impact> impacts;     // collisions during the step that led to this frame
};

// A distance per failure with its 95% interval. Failures are taken as a Poisson process over the
// distance flown: with k failures in D metres the exact (Garwood) interval of the failure rate is
// [chi2(0.025; 2k) / 2, chi2(0.975; 2k + 2) / 2] / D, so 10 failures in 360 m give [20, 75] m per
// failure; with no failure the interval is [D / 3.69, infinity).
struct DistancePerFailure {
  double distance_m = 0.0;  // what it was measured over
  int failures = 0;
  double value_m = 0.0;  // distance / failures (+inf without failure)
  double low_m = 0.0;    // 95% interval
  double high_m = 0.0;   // +inf without failure
  // "36.0 [19.6, 75.1]" (m, value and 95% interval: 10 failures in 360 m); without failure
  // "none in 400 m [>= 108.4]"
  std::string str() const;
  // True when the two 95% intervals overlap: the test does not rank the two pilots.
  bool overlaps(const DistancePerFailure& o) const {
    return low_m <= o.high_m && o.low_m <= high_m;
  }
};
DistancePerFailure distance_per_failure(double distance_m, int failures);

struct MetricsTotals {
  int flights = 0;
  double distance_m = 0.0;
  std::array<int, kFailureTypes> failures{};
  int trees_passed = 0;
  int actively_avoided = 0;
  int flights_with_intervention = 0;
  std::int64_t interventions = 0;
  std::int64_t steps = 0;
  std::int64_t strong_steps = 0;  // |u| > 0.25

  int failure_count() const;
  // All failures but too narrow FOV and leaves and branches.
  int failure_count_excluding_fov_and_foliage() const;
  // distance / failures; +inf with no failure.
  double distance_per_failure() const;
  double distance_per_failure_excluding_fov_and_foliage() const;
  // The same with their 95% intervals.
  DistancePerFailure per_failure() const;
  DistancePerFailure per_failure_excluding_fov_and_foliage() const;
  double metres_per_tree_passed() const;  // +inf when none passed
  double active_share() const;            // NaN when none passed
  double intervention_share() const;      // of flights
  MetricsTotals& operator+=(const MetricsTotals& o);
};
// MetricsTotals as JSON with named fields: {"flights", "distance_m", "failures": {"large tree": n,
// ... one per failure type}, "trees_passed", "actively_avoided", "flights_with_intervention",
// "interventions", "steps", "strong_steps"} (nlohmann's to_json / from_json: `json j = totals;`,
// `j.get<MetricsTotals>()`). from_json throws forestpilot::Error naming a missing or wrong field.
void to_json(nlohmann::json& j, const MetricsTotals& m);
void from_json(const nlohmann::json& j, MetricsTotals& m);

class FlightMetrics {
 public:
  // One control step (in time order).
  void add(const FrameFacts& frame);
  // End of the flight: `distance_m` is the autonomous distance it flew.
  MetricsTotals finish(double distance_m);
  // Types of the failures so far, in order.
  const std::vector<FailureType>& failure_types() const { return types_; }

 private:
  struct Track {
    sim::ObstacleKind kind = sim::ObstacleKind::tree;
    bool thin_tree = false;
    double first_visible_s = -1.0;  // start of the current run of visible frames
    double last_visible_s = -1e9;   // last frame with >= kVisiblePixels
    bool last_at_edge = false;      // that frame touched the left or right edge
    double last_distance_m = 1e9;
    bool passed = false;
  };
  void close_track(std::int32_t id, Track& t);

  std::unordered_map<std::int32_t, Track> tracks_;
  std::vector<std::pair<double, double>> commands_;  // (time, |u|) of the last kActiveWindow_s
  std::vector<FailureType> types_;
  MetricsTotals totals_;
  double time_s_ = 0.0;
};

// Feeds FlightMetrics from a SimVehicle that renders obstacle-id buffers.
class MetricsObserver : public FlightObserver {
 public:
  explicit MetricsObserver(const sim::SimVehicle& vehicle);
  void on_step(const FlightStep& step) override;
  bool uses_visual_features() const override { return false; }
  // End of the flight (the vehicle may be gone by then): `distance_m` it flew autonomously.
  MetricsTotals finish(double distance_m) { return metrics_.finish(distance_m); }
  const std::vector<FailureType>& failure_types() const { return metrics_.failure_types(); }

 private:
  const sim::SimVehicle& vehicle_;
  FlightMetrics metrics_;
  FrameFacts facts_;
  std::unordered_map<std::int32_t, SeenObstacle> scan_;
  std::vector<sim::Obstacle> near_;
};

}  // namespace forestpilot
