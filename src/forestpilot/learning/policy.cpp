#include "forestpilot/learning/policy.hpp"

#include <fstream>
#include <map>
#include <mutex>
#include <nlohmann/json.hpp>

#include "forestpilot/core/error.hpp"
#include "forestpilot/learning/linear_model.hpp"
#include "forestpilot/learning/tree_ensemble.hpp"

namespace forestpilot {
namespace {

struct Registry {
  std::mutex mutex;
  std::map<std::string, PolicyLoader> loaders;
  Registry() {
    // the paper's learner's format and the boosted learner's are always known
    loaders[kLinearModelFormat] = [](const nlohmann::json& j, const std::string& path) {
      return std::make_shared<const LinearPolicy>(LinearModel::from_json(j, path), path,
                                                  j.at("version").get<int>());
    };
    loaders[kTreeEnsembleFormat] = [](const nlohmann::json& j, const std::string& path) {
      return std::make_shared<const TreeEnsemblePolicy>(TreeEnsemble::from_json(j, path), path);
    };
  }
};

Registry& registry() {
  static Registry r;
  return r;
}

std::string joined(const std::vector<std::string>& names) {
  std::string s;
  for (const auto& n : names) s += (s.empty() ? "" : ", ") + n;
  return s;
}

}  // namespace

void register_policy_format(const std::string& format, PolicyLoader loader) {
  Registry& r = registry();
  std::lock_guard<std::mutex> lock(r.mutex);
  r.loaders[format] = std::move(loader);
}

std::vector<std::string> policy_formats() {
  Registry& r = registry();
  std::lock_guard<std::mutex> lock(r.mutex);
  std::vector<std::string> names;
  for (const auto& [name, loader] : r.loaders) names.push_back(name);
  return names;
}

void write_policy_file(const std::string& path, const nlohmann::json& file, int indent) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  if (!out) throw Error(path + ": cannot write the model file; check the directory exists");
  out << file.dump(indent) << "\n";
  if (!out) throw Error(path + ": writing the model file failed (disk full?)");
}

std::shared_ptr<const Policy> load_policy(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw Error(path + ": cannot open the policy file; check the path");
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(in);
  } catch (const nlohmann::json::exception& e) {
    throw Error(path + ": not valid JSON (" + e.what() +
                "); pass a policy file written by 'forestpilot train' or 'forestpilot dagger'");
  }
  const std::string format = j.is_object() && j.contains("format") && j["format"].is_string()
                                 ? j["format"].get<std::string>()
                                 : std::string();
  PolicyLoader loader;
  {
    Registry& r = registry();
    std::lock_guard<std::mutex> lock(r.mutex);
    const auto it = r.loaders.find(format);
    if (it != r.loaders.end()) loader = it->second;
  }
  if (!loader)
    throw Error(path + ": " +
                (format.empty() ? std::string("no \"format\" field")
                                : "unknown policy format '" + format + "'") +
                "; this forestpilot reads " + joined(policy_formats()) +
                " (pass a file written by 'forestpilot train' or 'forestpilot dagger')");
  return loader(j, path);
}

}  // namespace forestpilot
