#include "forestpilot/learning/learner.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <map>
#include <mutex>

#include "forestpilot/core/error.hpp"
#include "forestpilot/learning/boosted_learner.hpp"

namespace forestpilot {

RidgeLearner::RidgeLearner(TrainerOptions options) : options_(std::move(options)) {
  if (const Validity v = options_.is_valid(); !v) throw Error("ridge learner: " + v.message());
}

nlohmann::json RidgeLearner::fingerprint() const {
  return {{"learner", name()},
          {"lambda", options_.lambda ? nlohmann::json(*options_.lambda) : nlohmann::json()},
          {"precision",
           options_.statistics.precision == BatchPrecision::kFloat64 ? "float64" : "float32"},
          {"heldout_fraction", options_.heldout_fraction}};
}

void Dataset::for_each_in(int first, int last, const Visit& visit) const {
  for_each([&](int flight, std::span<const float> features, double label) {
    if (flight >= first && flight < last) visit(flight, features, label);
  });
}

void Dataset::for_each_frame(const FrameVisit&, bool) const {
  const auto files = sources();
  throw Error((files.empty() ? std::string("the data") : files.front()) +
              ": keeps no camera frames, which a learner on pixels needs; train on recordings "
              "flown with --frames jpeg (dagger's default) or png");
}

nlohmann::json to_json(const FitSummary& f) {
  auto number = [](double v) { return std::isnan(v) ? nlohmann::json() : nlohmann::json(v); };
  return {{"learner", f.learner},
          {"policy", f.policy_path},
          {"samples", f.samples},
          {"heldout_mse", number(f.heldout_mse)},
          {"train_mse", number(f.train_mse)},
          {"details", f.details}};
}

FitSummary fit_summary_from_json(const nlohmann::json& j) {
  auto number = [&](const char* key) {
    return j.at(key).is_null() ? std::nan("") : j.at(key).get<double>();
  };
  FitSummary f;
  f.learner = j.at("learner");
  f.policy_path = j.at("policy");
  f.samples = j.at("samples");
  f.heldout_mse = number("heldout_mse");
  f.train_mse = number("train_mse");
  f.details = j.at("details");
  return f;
}

std::optional<TrainingResult> RidgeLearner::fit_model(const Dataset& data,
                                                      const ProgressFn& progress,
                                                      const Team& team) const {
  const std::vector<FlightInfo> flights = data.flights();
  std::int64_t total = 0;
  for (const auto& f : flights) total += f.frames;
  if (progress)
    progress(std::to_string(total) + " labelled frames in " + std::to_string(flights.size()) +
             " flight(s)" +
             (team.size() > 1 ? ", shared by " + std::to_string(team.size()) + " ranks" : ""));
  if (total == 0) throw Error("the data hold no labelled frame; label the frames first");
  RidgeTrainer trainer(data.layout(), flights, options_);
  std::int64_t done = 0;
  trainer.accumulate(team, [&](int first, int last) {
    data.for_each_in(first, last, [&](int flight, std::span<const float> features, double label) {
      trainer.add(flight, features, label);
      if (++done % 20000 == 0 && progress) progress("read " + std::to_string(done) + " frames");
    });
  });
  if (!team.leader()) return std::nullopt;
  TrainingResult result = trainer.finish(progress);
  result.model.camera = data.camera();
  result.model.training.sources = data.sources();
  result.model.training.iterations = data.iterations();
  return result;
}

FitSummary RidgeLearner::fit(const Dataset& data, const std::string& policy_path,
                             const ProgressFn& progress, const Team& team) const {
  // rank 0 solves and writes; the others learn the summary from it
  std::optional<FitSummary> leader_summary;
  if (team.leader()) {
    const TrainingResult r = *fit_model(data, progress, team);
    r.model.save(policy_path);
    FitSummary& s = leader_summary.emplace();
    s.learner = name();
    s.policy_path = policy_path;
    s.samples = r.summary.samples;
    s.heldout_mse = r.summary.heldout_mse;
    s.train_mse = r.summary.train_mse;
    nlohmann::json trials = nlohmann::json::array();
    for (const auto& t : r.summary.trials)  // null: a lambda that gave no held-out error
      trials.push_back({{"lambda", t.lambda},
                        {"heldout_mse", std::isfinite(t.heldout_mse) ? nlohmann::json(t.heldout_mse)
                                                                     : nlohmann::json()}});
    s.details = {{"lambda", r.summary.lambda},
                 {"lambda_chosen", r.summary.lambda_chosen},
                 {"trials", trials},
                 {"split_rule", r.summary.split_rule}};
    s.brief = r.summary.brief();
  } else {
    fit_model(data, {}, team);
  }
  return broadcast_fit_summary(team, leader_summary ? &*leader_summary : nullptr);
}

FitSummary broadcast_fit_summary(const Team& team, const FitSummary* leader_summary) {
  if (team.size() == 1) return *leader_summary;
  std::string message;
  if (team.leader()) {
    nlohmann::json j = to_json(*leader_summary);
    j["brief"] = leader_summary->brief;
    message = j.dump();
  }
  team.broadcast(message);
  // every rank, the leader too, takes the same parsed summary
  const nlohmann::json j = nlohmann::json::parse(message);
  FitSummary s = fit_summary_from_json(j);
  s.brief = j.at("brief");
  return s;
}

namespace {

std::unique_ptr<Learner> make_ridge(const nlohmann::json& options) {
  TrainerOptions o;
  read_learner_options("ridge", options, "lambda", [&](const LearnerOption& v) {
    if (v.key() != "lambda") return false;
    if (!v.value().is_null()) o.lambda = v.number(0.0, std::numeric_limits<double>::max());
    return true;
  });
  return std::make_unique<RidgeLearner>(o);
}

std::string option_number_text(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.6g", v);
  return buf;
}

struct LearnerRegistry {
  std::mutex mutex;
  std::map<std::string, LearnerMaker> makers{
      {"ridge", make_ridge},
      {"boosted", [](const nlohmann::json& o) -> std::unique_ptr<Learner> {
         return std::make_unique<BoostedLearner>(BoostedOptions::from_json(o));
       }}};
};

LearnerRegistry& learners() {
  static LearnerRegistry r;
  return r;
}

}  // namespace

void LearnerOption::reject(std::string_view must) const {
  throw Error(std::string("learner ")
                  .append(learner_)
                  .append(": option ")
                  .append(key_)
                  .append(" must be ")
                  .append(must)
                  .append(" (got ")
                  .append(value_.dump())
                  .append(")"));
}

double LearnerOption::number(double lo, double hi) const {
  if (!value_.is_number() || !(value_.get<double>() >= lo && value_.get<double>() <= hi))
    reject(hi == std::numeric_limits<double>::max()
               ? "a number >= " + option_number_text(lo)
               : "a number in [" + option_number_text(lo) + ", " + option_number_text(hi) + "]");
  return value_.get<double>();
}

int LearnerOption::integer(int lo, int hi) const {
  const double x = number(lo, hi);
  if (x != std::floor(x)) reject("an integer");
  return static_cast<int>(x);
}

int LearnerOption::integer_or_zero(int lo, int hi) const {
  if (value_.is_number() && value_.get<double>() == 0.0) return 0;
  if (!value_.is_number() || value_.get<double>() < lo || value_.get<double>() > hi ||
      value_.get<double>() != std::floor(value_.get<double>()))
    reject(std::string("0 or an integer in [")
               .append(std::to_string(lo))
               .append(", ")
               .append(std::to_string(hi))
               .append("]"));
  return value_.get<int>();
}

bool LearnerOption::boolean() const {
  if (!value_.is_boolean()) reject("true or false");
  return value_.get<bool>();
}

std::vector<std::string> LearnerOption::subset(const std::vector<std::string>& allowed) const {
  if (value_.is_boolean()) return value_.get<bool>() ? allowed : std::vector<std::string>{};
  std::string names;
  for (const auto& a : allowed) names.append(names.empty() ? "" : ", ").append(a);
  const std::string must = "true, false or a list of distinct names out of " + names;
  if (!value_.is_array()) reject(must);
  std::vector<bool> chosen(allowed.size(), false);
  for (const auto& v : value_) {
    const auto at = v.is_string() ? std::find(allowed.begin(), allowed.end(), v.get<std::string>())
                                  : allowed.end();
    if (at == allowed.end() || chosen[static_cast<std::size_t>(at - allowed.begin())]) reject(must);
    chosen[static_cast<std::size_t>(at - allowed.begin())] = true;
  }
  std::vector<std::string> out;
  for (std::size_t i = 0; i < allowed.size(); ++i)
    if (chosen[i]) out.push_back(allowed[i]);
  return out;
}

void read_learner_options(std::string_view learner, const nlohmann::json& options,
                          std::string_view known,
                          const std::function<bool(const LearnerOption&)>& read) {
  if (!options.is_object())
    throw Error(std::string("learner ").append(learner).append(": options must be a JSON object"));
  for (const auto& [key, value] : options.items())
    if (!read(LearnerOption(learner, key, value)))
      throw Error(std::string("learner ")
                      .append(learner)
                      .append(": unknown option '")
                      .append(key)
                      .append("' (it takes: ")
                      .append(known)
                      .append(")"));
}

void register_learner(const std::string& name, LearnerMaker maker) {
  LearnerRegistry& r = learners();
  std::lock_guard<std::mutex> lock(r.mutex);
  r.makers[name] = std::move(maker);
}

std::vector<std::string> learner_names() {
  LearnerRegistry& r = learners();
  std::lock_guard<std::mutex> lock(r.mutex);
  std::vector<std::string> names;
  for (const auto& [name, maker] : r.makers) names.push_back(name);
  return names;
}

std::unique_ptr<Learner> make_learner(const std::string& name, const nlohmann::json& options) {
  LearnerMaker maker;
  {
    LearnerRegistry& r = learners();
    std::lock_guard<std::mutex> lock(r.mutex);
    if (const auto it = r.makers.find(name); it != r.makers.end()) maker = it->second;
  }
  if (!maker) {
    std::string names;
    for (const auto& n : learner_names()) names += (names.empty() ? "" : ", ") + n;
    throw Error("unknown learner '" + name + "'; choose one of: " + names);
  }
  return maker(options);
}

}  // namespace forestpilot
