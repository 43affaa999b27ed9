// The simulated expert as a Teacher (control/teacher.hpp): registered as "expert"
// (dagger/teachers.hpp), so that DAgger and the rollouts never name ExpertPilot.
//
// On a simulated vehicle (sim::SimVehicle) it plans over the simulator's state
// (experts/expert_pilot.hpp): it labels every step while flying (source "expert", labeller
// "simulator"), takes over from another pilot when holding the pilot's command would collide
// within takeover_lookahead_s (the label of the step is then executed), and flies
// demonstrations. On another vehicle (a drone) it declines to teach: teach() returns null.
//
// Its settings are ExpertOptions as named JSON (to_json / from_json below; a missing field keeps
// its default). The expert of a flight draws its noise from derive_seed(flight seed, "expert").
#pragma once

#include <memory>
#include <nlohmann/json.hpp>

#include "forestpilot/control/teacher.hpp"
#include "forestpilot/experts/expert_pilot.hpp"

namespace forestpilot {

// ExpertOptions as named JSON ({"horizon_s": 2.5, ..., "w_clearance": 20, ...}) and back; a
// field left out keeps its default. from_json throws forestpilot::Error naming the field of a
// wrong type or an unknown field (a typo must not silently keep a default).
void to_json(nlohmann::json& j, const ExpertOptions& o);
void from_json(const nlohmann::json& j, ExpertOptions& o);

// The expert of the flight with seed `flight_seed`: `options` with the seed its noise draws from.
ExpertOptions expert_flight_options(ExpertOptions options, std::uint64_t flight_seed);

// The expert teacher with `options` (their seed is replaced per flight). Throws
// forestpilot::Error when the options are invalid.
std::shared_ptr<const Teacher> expert_teacher(const ExpertOptions& options = {});
// The registry's factory: settings are named ExpertOptions (null or {}: the defaults).
std::shared_ptr<const Teacher> expert_teacher_from_settings(const nlohmann::json& settings);

}  // namespace forestpilot
