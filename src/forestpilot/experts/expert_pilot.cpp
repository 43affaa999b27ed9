#include "forestpilot/experts/expert_pilot.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "forestpilot/core/error.hpp"
#include "forestpilot/core/types.hpp"

namespace forestpilot {

namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kFar = 1e9;

int steps_of(double t_s, double step_s) {
  return std::max(1, static_cast<int>(std::lround(t_s / step_s)));
}

}  // namespace

std::string to_string(ExpertKnowledge k) {
  return k == ExpertKnowledge::visible ? "visible" : "full_map";
}

ExpertKnowledge parse_expert_knowledge(const std::string& name, const std::string& field) {
  if (name == "visible") return ExpertKnowledge::visible;
  if (name == "full_map" || name == "full-map") return ExpertKnowledge::full_map;
  throw Error(field + ": unknown expert knowledge '" + name + "'; use visible or full_map");
}

Validity ExpertOptions::is_valid() const {
  if (!(step_s >= 0.01 && step_s <= 0.5)) return Invalid{"step_s", "must be in [0.01, 0.5]"};
  if (!(horizon_s >= step_s && horizon_s <= 10.0))
    return Invalid{"horizon_s", "must be in [step_s, 10]"};
  if (!(switch_s > 0.0 && switch_s <= horizon_s))
    return Invalid{"switch_s", "must be in (0, horizon_s]"};
  if (command_levels < 3 || command_levels > 41 || command_levels % 2 == 0)
    return Invalid{"command_levels", "must be odd and in [3, 41]"};
  if (!(memory_s >= 0.0)) return Invalid{"memory_s", "must be >= 0"};
  if (!(view_range_m > 0.0)) return Invalid{"view_range_m", "must be > 0"};
  if (!(safety_margin_m > 0.0)) return Invalid{"safety_margin_m", "must be > 0"};
  if (!(w_clearance >= 0.0)) return Invalid{"w_clearance", "must be >= 0"};
  if (!(room_distance_m > 0.0 && room_distance_m <= 5.0))
    return Invalid{"room_distance_m", "must be in (0, 5]"};
  if (!(w_room >= 0.0)) return Invalid{"w_room", "must be >= 0"};
  if (!(w_deviation >= 0.0)) return Invalid{"w_deviation", "must be >= 0"};
  if (!(w_effort >= 0.0)) return Invalid{"w_effort", "must be >= 0"};
  if (!(w_smoothness >= 0.0)) return Invalid{"w_smoothness", "must be >= 0"};
  if (!(blend_temperature >= 0.0 && blend_temperature <= 100.0))
    return Invalid{"blend_temperature", "must be in [0, 100]"};
  if (!(takeover_lookahead_s >= step_s && takeover_lookahead_s <= horizon_s))
    return Invalid{"takeover_lookahead_s", "must be in [step_s, horizon_s]"};
  if (!(takeover_margin_m >= 0.0 && takeover_margin_m < 5.0))
    return Invalid{"takeover_margin_m", "must be in [0, 5)"};
  if (!(reaction_delay_s >= 0.0 && reaction_delay_s <= 5.0))
    return Invalid{"reaction_delay_s", "must be in [0, 5]"};
  if (!(noise_stddev >= 0.0 && noise_stddev <= 10.0))
    return Invalid{"noise_stddev", "must be in [0, 10]"};
  if (!(overcorrection_gain > 0.0 && overcorrection_gain <= 10.0))
    return Invalid{"overcorrection_gain", "must be in (0, 10]"};
  return {};
}

ExpertPilot::ExpertPilot(sim::SimVehicle& vehicle, const ExpertOptions& options)
    : vehicle_(&vehicle), options_(options), noise_rng_(options.seed, "expert/noise") {
  if (const Validity v = options.is_valid(); !v) throw Error("expert options: " + v.message());
  predict_ = vehicle.vehicle_params();
  predict_.physics_dt_s = options.step_s;
  altitude_m_ = predict_.altitude_m;
  const int n = options.command_levels;
  for (int i = 0; i < n; ++i) levels_.push_back(-1.0 + 2.0 * i / (n - 1));
  for (int i = 0; i < n / 2; ++i) levels_[n - 1 - i] = -levels_[i];  // exactly symmetric
  levels_[static_cast<std::size_t>(n / 2)] = 0.0;                    // exact zero
  mid_states_.resize(levels_.size());
  first_cost_.resize(levels_.size());
  first_clear_.resize(levels_.size());
  first_hit_.resize(levels_.size());
  candidate_cost_.resize(levels_.size() * levels_.size());
  level_weight_.resize(levels_.size());
  reset();
}

void ExpertPilot::reset() {
  known_.clear();
  history_.clear();
  prev_plan_ = 0.0;
  observed_ = false;
  ref_x_m_ = vehicle_->state().x_m;
  ref_y_m_ = vehicle_->state().y_m;
}

bool ExpertPilot::knows(std::int32_t id) const {
  if (options_.knowledge == ExpertKnowledge::full_map) return true;
  return std::any_of(known_.begin(), known_.end(),
                     [id](const Known& k) { return k.shape.id == id; });
}

void ExpertPilot::mark_seen(const experts::Capsule& c, double t) {
  for (auto& k : known_) {
    if (k.shape.id == c.id) {
      k.last_seen_s = t;
      return;
    }
  }
  known_.push_back({c, t});
}

void ExpertPilot::observe() {
  const double t = vehicle_->state().time_s;
  if (observed_ && t == observed_time_s_) return;
  observed_ = true;
  observed_time_s_ = t;
  if (options_.knowledge == ExpertKnowledge::visible) {
    // candidates: obstacles touching the bounding box of the view wedge
    const sim::CameraPose& pose = vehicle_->frame_pose();
    const double hfov = vehicle_->world().params().camera.hfov_deg;
    const double half = 0.5 * hfov * kPi / 180.0, r = options_.view_range_m;
    double xmin = pose.x_m, xmax = pose.x_m, ymin = pose.y_m, ymax = pose.y_m;
    for (int i = 0; i <= 8; ++i) {
      const double a = pose.yaw_rad - half + 2.0 * half * i / 8.0;
      const double x = pose.x_m + r * std::cos(a), y = pose.y_m + r * std::sin(a);
      xmin = std::min(xmin, x), xmax = std::max(xmax, x);
      ymin = std::min(ymin, y), ymax = std::max(ymax, y);
    }
    vehicle_->obstacles_in({xmin - 0.5, xmax + 0.5, ymin - 0.5, ymax + 0.5}, query_);
    const cv::Mat& ids = vehicle_->ids();
    const bool use_ids = !ids.empty() && ids.type() == CV_32SC1;
    if (use_ids) {
      // distinct ids of the frame (runs along rows keep this cheap)
      seen_ids_.clear();
      for (int row = 0; row < ids.rows; ++row) {
        const auto* p = ids.ptr<std::int32_t>(row);
        std::int32_t last = 0;
        for (int col = 0; col < ids.cols; ++col) {
          if (p[col] != last) {
            last = p[col];
            if (last != 0) seen_ids_.push_back(last);
          }
        }
        if (seen_ids_.size() > 4096) {
          std::sort(seen_ids_.begin(), seen_ids_.end());
          seen_ids_.erase(std::unique(seen_ids_.begin(), seen_ids_.end()), seen_ids_.end());
        }
      }
      std::sort(seen_ids_.begin(), seen_ids_.end());
      seen_ids_.erase(std::unique(seen_ids_.begin(), seen_ids_.end()), seen_ids_.end());
    }
    experts::Capsule c;
    for (const auto& o : query_) {
      if (!experts::cross_section(o, altitude_m_, &c)) continue;
      const bool seen = use_ids ? std::binary_search(seen_ids_.begin(), seen_ids_.end(), o.id)
                                : experts::in_view(c, pose.x_m, pose.y_m, pose.yaw_rad, hfov, r);
      if (seen) mark_seen(c, t);
    }
    // forget what has not been seen for memory_s
    const double forget = t - options_.memory_s;
    known_.erase(std::remove_if(known_.begin(), known_.end(),
                                [forget](const Known& k) { return k.last_seen_s < forget; }),
                 known_.end());
  }
  gather_relevant();
}

void ExpertPilot::gather_relevant() {
  // the region the horizon can reach, in the heading frame, widened by what can touch the body
  const sim::VehicleState& s = vehicle_->state();
  const double pad =
      predict_.body_radius_m + std::max(options_.safety_margin_m, options_.room_distance_m) + 0.1;
  const double ahead = predict_.forward_speed_mps * options_.horizon_s + pad;
  const double back = pad;
  const double side = predict_.max_lateral_speed_mps * options_.horizon_s + pad;
  const double cs = std::cos(s.yaw_rad), sn = std::sin(s.yaw_rad);
  relevant_.clear();
  const auto keep = [&](const experts::Capsule& c) {
    const double ax = c.ax_m - s.x_m, ay = c.ay_m - s.y_m;
    const double bx = c.bx_m - s.x_m, by = c.by_m - s.y_m;
    const double fa = cs * ax + sn * ay, fb = cs * bx + sn * by;
    const double la = -sn * ax + cs * ay, lb = -sn * bx + cs * by;
    const double r = c.radius_m;
    if (std::max(fa, fb) + r < -back || std::min(fa, fb) - r > ahead) return;
    if (std::max(la, lb) + r < -side || std::min(la, lb) - r > side) return;
    relevant_.push_back(c);
  };
  if (options_.knowledge == ExpertKnowledge::full_map) {
    // bounding box of the reach (yaw arbitrary)
    const double reach = std::hypot(ahead, side);
    vehicle_->obstacles_in({s.x_m - reach, s.x_m + reach, s.y_m - reach, s.y_m + reach}, query_);
    experts::Capsule c;
    for (const auto& o : query_) {
      if (experts::cross_section(o, altitude_m_, &c)) keep(c);
    }
  } else {
    for (const auto& k : known_) keep(k.shape);
  }
}

double ExpertPilot::clearance_at(double x, double y) const {
  double best = kFar;
  for (const auto& c : relevant_) {
    const double dx = c.bx_m - c.ax_m, dy = c.by_m - c.ay_m;
    const double px = x - c.ax_m, py = y - c.ay_m;
    const double len2 = dx * dx + dy * dy;
    double ex = px, ey = py;
    if (len2 > 0.0) {
      const double u = std::clamp((px * dx + py * dy) / len2, 0.0, 1.0);
      ex -= u * dx;
      ey -= u * dy;
    }
    const double d2 = ex * ex + ey * ey;
    const double reach = best + c.radius_m;
    if (reach > 0.0 && d2 >= reach * reach) continue;
    best = std::min(best, std::sqrt(d2) - c.radius_m);
  }
  return best - predict_.body_radius_m;
}

double ExpertPilot::plan(double* second, double* cost_out, double* min_clear, bool* collision) {
  const sim::VehicleState& s0 = vehicle_->state();
  const ExpertOptions& o = options_;
  const int k_total = steps_of(o.horizon_s, o.step_s);
  const int k_switch = std::min(k_total, steps_of(o.switch_s, o.step_s));
  const double ref = vehicle_->reference_yaw_rad();
  const double rs = std::sin(ref), rc = std::cos(ref);
  const double m = o.safety_margin_m;
  const auto point_cost = [&](const sim::VehicleState& s, double c) {
    const double e = -(s.x_m - ref_x_m_) * rs + (s.y_m - ref_y_m_) * rc;
    const double v = c < m ? (m - c) / m : 0.0;
    const double ae = std::abs(e);
    const double dev = ae < 1.0 ? e * e : 2.0 * ae - 1.0;  // Huber: the yaw drift can take the
                                                           // line far away; do not let it dominate
    const double w = c < o.room_distance_m ? (o.room_distance_m - c) / o.room_distance_m : 0.0;
    return o.step_s * (o.w_clearance * v * v + o.w_room * w * w + o.w_deviation * dev);
  };
  const std::size_t n = levels_.size();
  // first segments: u1 held until the switch
  for (std::size_t i = 0; i < n; ++i) {
    sim::VehicleState s = s0;
    double cost = 0.0, minc = kFar;
    int hit = -1;
    for (int k = 1; k <= k_switch; ++k) {
      sim::step_dynamics(predict_, s, levels_[i], o.step_s);
      const double c = clearance_at(s.x_m, s.y_m);
      minc = std::min(minc, c);
      if (c < 0.0) {
        hit = k;
        break;
      }
      cost += point_cost(s, c);
    }
    mid_states_[i] = s;
    first_cost_[i] = cost;
    first_clear_[i] = minc;
    first_hit_[i] = hit;
  }
  // second segments: u2 to the horizon
  const double t1 = k_switch * o.step_s, t2 = (k_total - k_switch) * o.step_s;
  double best = std::numeric_limits<double>::infinity();
  double best_u1 = 0.0, best_u2 = 0.0, best_clear = kFar;
  for (std::size_t i = 0; i < n; ++i) {
    const double u1 = levels_[i];
    for (std::size_t j = 0; j < n; ++j) {
      const double u2 = levels_[j];
      double cost = first_cost_[i], minc = first_clear_[i];
      int hit = first_hit_[i];
      if (hit < 0) {
        sim::VehicleState s = mid_states_[i];
        for (int k = k_switch + 1; k <= k_total; ++k) {
          sim::step_dynamics(predict_, s, u2, o.step_s);
          const double c = clearance_at(s.x_m, s.y_m);
          minc = std::min(minc, c);
          if (c < 0.0) {
            hit = k;
            break;
          }
          cost += point_cost(s, c);
        }
      }
      if (hit >= 0) cost += kCollisionCost * (2.0 - static_cast<double>(hit) / k_total);
      cost += o.w_effort * (u1 * u1 * t1 + u2 * u2 * t2);
      cost +=
          o.w_smoothness * ((u1 - prev_plan_) * (u1 - prev_plan_) + 0.5 * (u2 - u1) * (u2 - u1));
      candidate_cost_[i * n + j] = cost;
      if (cost < best) {
        best = cost;
        best_u1 = u1;
        best_u2 = u2;
        best_clear = minc;
      }
    }
  }
  if (o.blend_temperature > 0.0 && best < kCollisionCost) {
    // The weight of each first command, summed over u2 in mirrored pairs (j, n-1-j), then the
    // blend over u1 in mirrored pairs too: the levels are symmetric, so a mirror-symmetric
    // situation blends to exactly 0 and its mirror image to exactly the opposite command.
    const std::size_t mid = n / 2;
    auto weight = [&](std::size_t i, std::size_t j) {
      const double cost = candidate_cost_[i * n + j];
      return cost >= kCollisionCost ? 0.0 : std::exp(-(cost - best) / o.blend_temperature);
    };
    for (std::size_t i = 0; i < n; ++i) {
      double w = 0.0;
      for (std::size_t j = 0; j < mid; ++j) w += weight(i, j) + weight(i, n - 1 - j);
      level_weight_[i] = w + weight(i, mid);
    }
    double weight_sum = level_weight_[mid], command_sum = 0.0;
    for (std::size_t i = 0; i < mid; ++i) {
      weight_sum += level_weight_[i] + level_weight_[n - 1 - i];
      command_sum += level_weight_[i] * levels_[i] + level_weight_[n - 1 - i] * levels_[n - 1 - i];
    }
    best_u1 = command_sum / weight_sum;  // the cheapest candidate weighs 1: never 0 / 0
  }
  *second = best_u2;
  *cost_out = best;
  *min_clear = best_clear;
  *collision = best >= kCollisionCost;
  return best_u1;
}

double ExpertPilot::delayed(double t, double planned) {
  if (!history_.empty() && history_.back().time_s >= t) history_.pop_back();
  history_.push_back({t, planned});
  if (options_.reaction_delay_s <= 0.0) {
    history_.erase(history_.begin(), history_.end() - 1);
    return planned;
  }
  const double target = t - options_.reaction_delay_s;
  constexpr double kEps = 1e-9;
  // drop what is older than needed (keep one entry at or before the target)
  std::size_t drop = 0;
  while (drop + 1 < history_.size() && history_[drop + 1].time_s <= target + kEps) ++drop;
  history_.erase(history_.begin(), history_.begin() + static_cast<std::ptrdiff_t>(drop));
  const Past& a = history_.front();
  if (a.time_s > target + kEps) return 0.0;  // no plan that old yet: no reaction
  if (history_.size() == 1 || a.time_s >= target - kEps) return a.planned;
  const Past& b = history_[1];
  const double w = (target - a.time_s) / (b.time_s - a.time_s);
  return a.planned + w * (b.planned - a.planned);
}

double ExpertPilot::decide(const PilotInput& /*input*/) {
  observe();
  ExpertDecision d;
  d.time_s = vehicle_->state().time_s;
  d.planned = plan(&d.second_command, &d.cost, &d.min_clearance_m, &d.collision_predicted);
  prev_plan_ = d.planned;
  double u = options_.overcorrection_gain * delayed(d.time_s, d.planned);
  if (options_.noise_stddev > 0.0) u += options_.noise_stddev * noise_rng_.normal();
  d.command = clamp_command(u);
  d.obstacles_considered = static_cast<int>(relevant_.size());
  d.known_obstacles = static_cast<int>(known_.size());
  last_ = d;
  return d.command;
}

bool ExpertPilot::imminent_collision(double proposed_command) {
  observe();
  sim::VehicleState s = vehicle_->state();
  const double limit = options_.takeover_margin_m;
  if (clearance_at(s.x_m, s.y_m) < limit) return true;
  const int k_end = steps_of(options_.takeover_lookahead_s, options_.step_s);
  for (int k = 1; k <= k_end; ++k) {
    sim::step_dynamics(predict_, s, proposed_command, options_.step_s);
    if (clearance_at(s.x_m, s.y_m) < limit) return true;
  }
  return false;
}

}  // namespace forestpilot
