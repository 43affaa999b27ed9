// The teacher registry: name -> factory, as the policy formats' (learning/policy.hpp).
//
// DAgger, the rollouts and the command line make their teacher by name here and never name the
// class behind it. Registered from the start:
//   expert  the simulated expert (experts/expert_teacher.hpp); settings: named ExpertOptions.
// A new teacher is a file implementing Teacher (control/teacher.hpp) and one call:
//
//     register_teacher("steady", [](const nlohmann::json& settings) {
//       return std::make_shared<SteadyTeacher>(settings.value("command", 0.0));
//     });
//     DaggerOptions o;
//     o.rollout.teacher = make_teacher("steady", {{"command", 0.2}});
//     o.label_source = o.rollout.teacher->label_source();
//
// A teacher that needs something of the running process (the studio's person at the page) is
// made where that lives and handed over as an object (studio/teaching.hpp).
#pragma once

#include <functional>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "forestpilot/control/teacher.hpp"

namespace forestpilot {

// Makes a teacher from its settings (null: its defaults). Throws forestpilot::Error naming the
// offending setting.
using TeacherFactory =
    std::function<std::shared_ptr<const Teacher>(const nlohmann::json& settings)>;

// Registers (or replaces) the teacher `name`. Thread-safe.
void register_teacher(const std::string& name, TeacherFactory factory);
// The names make_teacher() knows, sorted.
std::vector<std::string> teacher_names();
// Makes the teacher `name`. Throws forestpilot::Error for an unknown name (listing the known
// ones) or what its factory throws.
std::shared_ptr<const Teacher> make_teacher(const std::string& name,
                                            const nlohmann::json& settings = nullptr);
// The teacher of options that name none: the simulated expert with its default settings (made
// once, shared).
const std::shared_ptr<const Teacher>& default_teacher();

}  // namespace forestpilot
