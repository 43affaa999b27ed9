// The simulated expert pilot: a short-horizon planner over the simulator's ground truth.
//
// It stands in for the paper's human pilot. At each control step it copies the true vehicle
// state (pending commands of the latency queue included) and predicts, with the noise-free
// sim::step_dynamics, where each candidate command profile would take it over horizon_s:
// command u1 (re-sent every step_s, like the control loop) until switch_s, then u2, for u1 and
// u2 on an even grid of command_levels values in [-1, 1]. Each candidate is scored by
//
//     cost = sum_k step_s * ( w_clearance * max(0, (m - c_k) / m)^2
//                             + w_room * max(0, (R - c_k) / R)^2 + w_deviation * huber(e_k) )
//            + w_effort * (u1^2 switch_s + u2^2 (horizon_s - switch_s))
//            + w_smoothness * ((u1 - u_prev)^2 + (u2 - u1)^2 / 2)
//            + kCollisionCost * (2 - k_hit / K)    if the body touches an obstacle at step k_hit
//
// with c_k the predicted clearance (m) of the body disc at step k (the obstacle's cross-section
// at flight altitude minus body_radius_m), m = safety_margin_m, R = room_distance_m (a weak
// preference for the middle of gaps), huber(e) = e^2 for |e| < 1 m, 2|e| - 1 beyond (the yaw
// drift can take the line far away; it must not dominate), e_k the lateral offset (m) from
// the reference line (through the flight's start, or the spot of the last reset(), along the
// vehicle's reference heading), u_prev the previous planned command. The plan is the first
// command of the candidates blended by their cost, sum_c w_c u1_c / sum_c w_c with
// w_c = exp(-(cost_c - cost_min) / blend_temperature): a smooth function of the situation that a
// linear policy can follow better than the jumps of the cheapest candidate between command
// levels; colliding candidates weigh nothing. With blend_temperature = 0 it is the cheapest
// candidate's first command (ties: the lowest index). Either way decisions are deterministic.
//
// What it knows (ExpertKnowledge):
//   visible   (default) what a person watching the camera could know: an obstacle becomes known
//             when it appears in a camera frame and is remembered for memory_s after it was last
//             seen. When the SimVehicle renders obstacle-id buffers (SimOptions::render_ids) the
//             ids in the frame are used (exact, occlusion-aware). Otherwise a geometric test is
//             used: some part of the obstacle's cross-section at flight altitude lies within the
//             camera's horizontal field of view (CameraParams::hfov_deg, from the frame pose) and
//             within view_range_m; occlusion is ignored (so it knows a little more than a person
//             would, e.g. a thin tree hidden behind a wide one). This works without rendering.
//   full_map  every obstacle of the world (an upper bound; a person cannot do this).
//
// A person's imperfections (all off by default): the command returned at time t is the plan made
// at t - reaction_delay_s (from what it knew and where the vehicle was then: a short history of
// plans is kept; linear interpolation between control steps; 0 before the first plan that old),
// multiplied by overcorrection_gain, plus Gaussian noise of noise_stddev from
// Rng(seed, "expert/noise"), clipped to [-1, 1]. The smoothness term compares with the expert's
// own previous plan, not with the executed command (under DAgger a learned policy flies).
//
// Cost: about 0.15 ms per decision in `dense` with the defaults (121 candidates sharing 11 first
// segments; plus about 0.6 ms to scan a 640x360 id buffer when there is one), 1 us per
// imminent_collision(); bench/experts_bench.cpp measures it. Its buffers are reused (it allocates
// only when they grow). The expert keeps a reference to the vehicle, which must outlive it; one
// expert per vehicle, not thread-safe.
//
//     sim::SimVehicle drone(world, {.seed = 7, .render = false});
//     ExpertPilot expert(drone, {.knowledge = ExpertKnowledge::full_map});
//     Observation obs;
//     while (drone.next_observation(obs) && obs.time_s < 60)
//       drone.send_command(expert.decide({obs, {}, 0.0}));
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "forestpilot/control/pilot.hpp"
#include "forestpilot/core/rng.hpp"
#include "forestpilot/core/validity.hpp"
#include "forestpilot/experts/cross_section.hpp"
#include "forestpilot/sim/sim_vehicle.hpp"

namespace forestpilot {

enum class ExpertKnowledge { visible, full_map };

// "visible" or "full_map".
std::string to_string(ExpertKnowledge k);
// Parses "visible" / "full_map" (also "full-map"); throws Error naming `field` otherwise.
ExpertKnowledge parse_expert_knowledge(const std::string& name,
                                       const std::string& field = "knowledge");

struct ExpertOptions {
  // ---- planning ----
  double horizon_s = 2.5;   // prediction horizon (s)
  double switch_s = 1.0;    // time at which candidates switch from u1 to u2 (s), in (0, horizon]
  double step_s = 0.1;      // prediction step (s); the command is re-sent at every step
  int command_levels = 11;  // u1 and u2 each take this many evenly spaced values in [-1, 1] (odd)
  // ---- knowledge ----
  ExpertKnowledge knowledge = ExpertKnowledge::visible;
  double memory_s = 6.0;       // visible: an obstacle is forgotten this long after last seen (s)
  double view_range_m = 15.0;  // visible, geometric test: how far the camera "sees" (m)
  // ---- scoring ----
  double safety_margin_m = 0.35;  // clearance (beyond the body radius) below which cost rises (m)
  double w_clearance = 20.0;      // weight of the squared relative margin violation (1/s)
  double room_distance_m = 1.0;   // clearance below which a weak cost prefers more room (m)
  double w_room = 1.0;            // weight of the squared relative room shortfall (1/s)
  double w_deviation = 0.005;  // weight of the squared offset from the reference line (1/(m^2 s))
  double w_effort = 0.02;      // weight of the squared command (1/s)
  double w_smoothness = 0.1;   // weight of the squared command change
  // 0: the plan is the cheapest candidate's first command. > 0: the first commands of all
  // candidates averaged with weights exp(-(cost - cheapest) / blend_temperature), so the plan
  // moves smoothly between the command levels instead of jumping from one to the next; a
  // candidate that hits something weighs 0. See docs/expert.md.
  double blend_temperature = 0.05;
  // ---- safety takeover (imminent_collision) ----
  double takeover_lookahead_s = 1.0;  // how long the proposed command is held (s)
  double takeover_margin_m = 0.0;     // clearance beyond the body radius that counts as a hit (m)
  // ---- a person's imperfections ----
  double reaction_delay_s = 0.0;     // the answer is the plan made this long ago (s), >= 0
  double noise_stddev = 0.0;         // std of Gaussian noise added to the command, >= 0
  double overcorrection_gain = 1.0;  // > 1 exaggerates the command (then clipped), > 0
  std::uint64_t seed = 0;            // seeds the noise

  // Valid when every field is in range; otherwise the first offending field and why.
  Validity is_valid() const;
};

// What the last decision saw and chose (for tests, logs and the benchmark).
struct ExpertDecision {
  double time_s = 0.0;               // vehicle time of the decision (s)
  double planned = 0.0;              // the planner's command (before imperfections)
  double command = 0.0;              // what decide() returned
  double second_command = 0.0;       // u2 of the chosen candidate
  double cost = 0.0;                 // its cost
  double min_clearance_m = 0.0;      // its smallest predicted clearance beyond the body radius (m)
  bool collision_predicted = false;  // even the best candidate hits something
  int obstacles_considered = 0;      // cross-sections within the horizon's reach
  int known_obstacles = 0;           // visible knowledge: obstacles remembered now
};

class ExpertPilot : public Pilot {
 public:
  // Cost assigned to a candidate that hits an obstacle (scaled by how soon it does).
  static constexpr double kCollisionCost = 1e4;

  // Throws Error when the options are invalid. `vehicle` must outlive the expert.
  ExpertPilot(sim::SimVehicle& vehicle, const ExpertOptions& options = {});

  // The command for the vehicle's current state, imperfections included. Updates the knowledge
  // from the vehicle's last frame first. `input` is not needed (the expert reads ground truth).
  double decide(const PilotInput& input) override;
  // Forgets the remembered obstacles and the reaction history; the reference line moves to the
  // vehicle's current position (call at the start of a flight and after every respawn).
  void reset() override;
  std::string name() const override { return "expert"; }
  bool uses_visual_features() const override { return false; }

  // True when holding `proposed_command` for takeover_lookahead_s from the current true state
  // would bring the body within takeover_margin_m of an obstacle the expert knows (clearance
  // below the body radius). Cheap: one prediction of lookahead / step_s steps.
  bool imminent_collision(double proposed_command);

  // Updates what the expert knows from the vehicle's last frame; called by decide() and
  // imminent_collision(), once per vehicle time (further calls at the same time do nothing).
  void observe();
  // visible: whether obstacle `id` is remembered now (full_map: always true).
  bool knows(std::int32_t id) const;
  int known_count() const { return static_cast<int>(known_.size()); }

  const ExpertDecision& last_decision() const { return last_; }
  const ExpertOptions& options() const { return options_; }

 private:
  struct Known {
    experts::Capsule shape;
    double last_seen_s = 0.0;
  };
  void mark_seen(const experts::Capsule& c, double t);
  void gather_relevant();
  // smallest clearance beyond the body radius from (x, y) to the relevant cross-sections
  double clearance_at(double x, double y) const;
  double plan(double* second, double* cost, double* min_clear, bool* collision);
  double delayed(double t, double planned);

  sim::SimVehicle* vehicle_;
  ExpertOptions options_;
  sim::VehicleParams predict_;  // the vehicle's parameters with physics_dt_s = step_s
  double altitude_m_ = 1.5;
  std::vector<double> levels_;
  Rng noise_rng_;
  double ref_x_m_ = 0.0, ref_y_m_ = 0.0;
  double observed_time_s_ = -1.0;
  bool observed_ = false;
  std::vector<Known> known_;
  std::vector<experts::Capsule> relevant_;
  std::vector<sim::Obstacle> query_;
  std::vector<std::int32_t> seen_ids_;
  double prev_plan_ = 0.0;
  struct Past {
    double time_s;
    double planned;
  };
  std::vector<Past> history_;
  ExpertDecision last_;
  // per-decision scratch
  std::vector<sim::VehicleState> mid_states_;
  std::vector<double> first_cost_, first_clear_;
  std::vector<int> first_hit_;
  std::vector<double> candidate_cost_;  // n x n, u1 major
  std::vector<double> level_weight_;    // blend weight of each first command
};

}  // namespace forestpilot
