#include "forestpilot/experts/expert_teacher.hpp"

#include <string>

#include "forestpilot/core/error.hpp"
#include "forestpilot/sim/sim_vehicle.hpp"

namespace forestpilot {

void to_json(nlohmann::json& j, const ExpertOptions& o) {
  j = {{"horizon_s", o.horizon_s},
       {"switch_s", o.switch_s},
       {"step_s", o.step_s},
       {"command_levels", o.command_levels},
       {"knowledge", to_string(o.knowledge)},
       {"memory_s", o.memory_s},
       {"view_range_m", o.view_range_m},
       {"safety_margin_m", o.safety_margin_m},
       {"w_clearance", o.w_clearance},
       {"room_distance_m", o.room_distance_m},
       {"w_room", o.w_room},
       {"w_deviation", o.w_deviation},
       {"w_effort", o.w_effort},
       {"w_smoothness", o.w_smoothness},
       {"blend_temperature", o.blend_temperature},
       {"takeover_lookahead_s", o.takeover_lookahead_s},
       {"takeover_margin_m", o.takeover_margin_m},
       {"reaction_delay_s", o.reaction_delay_s},
       {"noise_stddev", o.noise_stddev},
       {"overcorrection_gain", o.overcorrection_gain},
       {"seed", o.seed}};
}

void from_json(const nlohmann::json& j, ExpertOptions& o) {
  if (j.is_null()) return;
  if (!j.is_object()) throw Error("expert settings must be a JSON object of named fields");
  const nlohmann::json known = ExpertOptions{};
  for (const auto& [key, value] : j.items())
    if (!known.contains(key)) throw Error("expert settings: unknown field '" + key + "'");
  auto read = [&](const char* key, auto& field) {
    if (!j.contains(key)) return;
    try {
      j.at(key).get_to(field);
    } catch (const nlohmann::json::exception&) {
      throw Error(std::string("expert settings: '") + key + "' has the wrong type (" +
                  j.at(key).dump() + ")");
    }
  };
  read("horizon_s", o.horizon_s);
  read("switch_s", o.switch_s);
  read("step_s", o.step_s);
  read("command_levels", o.command_levels);
  std::string knowledge = to_string(o.knowledge);
  read("knowledge", knowledge);
  o.knowledge = parse_expert_knowledge(knowledge, "expert settings: knowledge");
  read("memory_s", o.memory_s);
  read("view_range_m", o.view_range_m);
  read("safety_margin_m", o.safety_margin_m);
  read("w_clearance", o.w_clearance);
  read("room_distance_m", o.room_distance_m);
  read("w_room", o.w_room);
  read("w_deviation", o.w_deviation);
  read("w_effort", o.w_effort);
  read("w_smoothness", o.w_smoothness);
  read("blend_temperature", o.blend_temperature);
  read("takeover_lookahead_s", o.takeover_lookahead_s);
  read("takeover_margin_m", o.takeover_margin_m);
  read("reaction_delay_s", o.reaction_delay_s);
  read("noise_stddev", o.noise_stddev);
  read("overcorrection_gain", o.overcorrection_gain);
  read("seed", o.seed);
}

ExpertOptions expert_flight_options(ExpertOptions options, std::uint64_t flight_seed) {
  options.seed = derive_seed(flight_seed, "expert");
  return options;
}

namespace {

// The expert of one flight, as labeller and safety monitor at once: its label of the step is
// what it executes when it takes over. It never watches itself (its own demonstrations).
class ExpertFlightTeacher : public FlightTeacher, public Pilot, public SafetyMonitor {
 public:
  ExpertFlightTeacher(sim::SimVehicle& vehicle, const ExpertOptions& options)
      : expert_(vehicle, options) {}

  Pilot* labeller() override { return this; }
  Pilot* demonstrator() override { return &expert_; }
  SafetyMonitor* monitor(const Pilot& flying) override {
    return &flying == &expert_ ? nullptr : this;
  }

  // labeller
  double decide(const PilotInput& input) override {
    last_ = expert_.decide(input);
    return last_;
  }
  void reset() override { expert_.reset(); }
  std::string name() const override { return expert_.name(); }
  // as labeller and as monitor: the ground truth, not the features
  bool uses_visual_features() const override { return false; }

  // safety monitor
  bool should_take_over(const PilotInput&, double proposed) override {
    return expert_.imminent_collision(proposed);
  }
  double takeover_command(const PilotInput&) override { return last_; }

 private:
  ExpertPilot expert_;
  double last_ = 0.0;
};

class ExpertTeacher : public Teacher {
 public:
  explicit ExpertTeacher(const ExpertOptions& options) : options_(options) {
    if (const Validity v = options_.is_valid(); !v) throw Error("expert options: " + v.message());
  }
  std::string name() const override { return "expert"; }
  std::string label_source() const override { return "expert"; }
  std::string labeller() const override { return "simulator"; }
  bool labels_online() const override { return true; }
  bool takes_over() const override { return true; }
  bool needs_obstacle_ids() const override {
    return options_.knowledge == ExpertKnowledge::visible;
  }
  nlohmann::json fingerprint() const override {
    nlohmann::json settings = options_;
    settings.erase("seed");  // each flight's comes from the run's seed
    return {{"name", name()}, {"settings", settings}};
  }
  std::unique_ptr<FlightTeacher> teach(const TeacherContext& context) const override {
    auto* sim = dynamic_cast<sim::SimVehicle*>(&context.vehicle);
    if (!sim) return nullptr;  // no simulator to plan in
    return std::make_unique<ExpertFlightTeacher>(*sim,
                                                 expert_flight_options(options_, context.seed));
  }

 private:
  ExpertOptions options_;
};

}  // namespace

std::shared_ptr<const Teacher> expert_teacher(const ExpertOptions& options) {
  return std::make_shared<ExpertTeacher>(options);
}

std::shared_ptr<const Teacher> expert_teacher_from_settings(const nlohmann::json& settings) {
  return expert_teacher(settings.is_null() ? ExpertOptions{} : settings.get<ExpertOptions>());
}

}  // namespace forestpilot
