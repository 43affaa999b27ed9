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
  std::map<std::string, PolicyArchiveReader> archives;  // by magic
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

// The reader of the archive whose magic `in` starts with, if any; `in` is back at its start.
PolicyArchiveReader archive_reader(std::ifstream& in) {
  Registry& r = registry();
  std::lock_guard<std::mutex> lock(r.mutex);
  for (const auto& [magic, reader] : r.archives) {
    std::string head(magic.size(), '\0');
    in.read(head.data(), static_cast<std::streamsize>(head.size()));
    const bool match = in.gcount() == static_cast<std::streamsize>(head.size()) && head == magic;
    in.clear();
    in.seekg(0);
    if (match) return reader;
  }
  return {};
}

}  // namespace

void register_policy_format(const std::string& format, PolicyLoader loader) {
  Registry& r = registry();
  std::lock_guard<std::mutex> lock(r.mutex);
  r.loaders[format] = std::move(loader);
}

void register_policy_archive(const std::string& magic, PolicyArchiveReader header) {
  Registry& r = registry();
  std::lock_guard<std::mutex> lock(r.mutex);
  r.archives[magic] = std::move(header);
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
  if (const PolicyArchiveReader archive = archive_reader(in)) {
    in.close();
    j = archive(path);
  } else {
    try {
      j = nlohmann::json::parse(in);
    } catch (const nlohmann::json::exception& e) {
      const char* zip = "PK\x03\x04";
      in.clear();
      in.seekg(0);
      std::string head(4, '\0');
      in.read(head.data(), 4);
      if (head == zip)
        throw Error(path +
                    ": an archive (a TorchScript policy?) that this program cannot read; the "
                    "learner on pixels registers its format (register_deep_learning())");
      throw Error(path + ": not valid JSON (" + e.what() +
                  "); pass a policy file written by 'forestpilot train' or 'forestpilot dagger'");
    }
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
