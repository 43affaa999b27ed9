#include "forestpilot/dagger/teachers.hpp"

#include <map>
#include <mutex>

#include "forestpilot/core/error.hpp"
#include "forestpilot/experts/expert_teacher.hpp"

namespace forestpilot {

namespace {

struct Registry {
  std::mutex mutex;
  std::map<std::string, TeacherFactory> factories;
  Registry() { factories["expert"] = expert_teacher_from_settings; }
};

Registry& registry() {
  static Registry r;
  return r;
}

}  // namespace

void register_teacher(const std::string& name, TeacherFactory factory) {
  if (name.empty() || !factory)
    throw Error("register_teacher: a teacher needs a name and a factory");
  Registry& r = registry();
  std::lock_guard<std::mutex> lock(r.mutex);
  r.factories[name] = std::move(factory);
}

std::vector<std::string> teacher_names() {
  Registry& r = registry();
  std::lock_guard<std::mutex> lock(r.mutex);
  std::vector<std::string> names;
  for (const auto& [name, factory] : r.factories) names.push_back(name);
  return names;
}

std::shared_ptr<const Teacher> make_teacher(const std::string& name,
                                            const nlohmann::json& settings) {
  TeacherFactory factory;
  {
    Registry& r = registry();
    std::lock_guard<std::mutex> lock(r.mutex);
    const auto it = r.factories.find(name);
    if (it != r.factories.end()) factory = it->second;
  }
  if (!factory) {
    std::string known;
    for (const auto& n : teacher_names()) known += (known.empty() ? "" : ", ") + n;
    throw Error("unknown teacher '" + name + "'; known: " + known);
  }
  auto teacher = factory(settings);
  if (!teacher) throw Error("teacher '" + name + "': its factory made none");
  return teacher;
}

const std::shared_ptr<const Teacher>& default_teacher() {
  static const std::shared_ptr<const Teacher> expert = make_teacher("expert");
  return expert;
}

}  // namespace forestpilot
