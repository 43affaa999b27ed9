#include "forestpilot/learning/linear_model.hpp"

#include <cassert>
#include <cmath>
#include <fstream>
#include <limits>
#include <nlohmann/json.hpp>
#include <sstream>

#include "forestpilot/core/error.hpp"
#include "forestpilot/core/types.hpp"

namespace forestpilot {
namespace {

nlohmann::json to_array(const Eigen::VectorXd& v) {
  nlohmann::json out = nlohmann::json::array();
  for (Eigen::Index i = 0; i < v.size(); ++i) out.push_back(v[i]);
  return out;
}

// NaN is written as null (JSON has no NaN) and read back as NaN
nlohmann::json number_or_null(double v) {
  return std::isfinite(v) ? nlohmann::json(v) : nullptr;
}
double read_number_or_nan(const nlohmann::json& j) {
  return j.is_null() ? std::numeric_limits<double>::quiet_NaN() : j.get<double>();
}

Eigen::VectorXd read_vector(const nlohmann::json& j, const std::string& what, const char* field,
                            int dim) {
  if (!j.is_array())
    throw Error(what + ": '" + field + "' must be an array of " + std::to_string(dim) + " numbers");
  if (static_cast<int>(j.size()) != dim)
    throw Error(what + ": '" + field + "' has " + std::to_string(j.size()) +
                " values but the model's layout has " + std::to_string(dim) +
                " features; the file is corrupt or was edited, retrain the model");
  Eigen::VectorXd out(dim);
  for (int i = 0; i < dim; ++i) {
    if (!j[i].is_number())
      throw Error(what + ": '" + field + "'[" + std::to_string(i) +
                  "] is not a finite number; retrain the model");
    out[i] = j[i].get<double>();
    if (!std::isfinite(out[i]))
      throw Error(what + ": '" + field + "'[" + std::to_string(i) + "] is not finite");
  }
  return out;
}

}  // namespace

double LinearModel::predict_normalized(std::span<const float> features) const {
  assert(static_cast<int>(features.size()) == layout.dim());
  double u = bias;
  for (int i = 0; i < layout.dim(); ++i)
    if (normalization.scale[i] > 0)
      u += weights[i] * (features[i] - normalization.mean[i]) / normalization.scale[i];
  return u;
}

nlohmann::json provenance_to_json(const TrainingProvenance& training) {
  nlohmann::json iterations = nlohmann::json::array();
  for (int it : training.iterations) iterations.push_back(it);
  return {{"sources", training.sources},
          {"samples", training.samples},
          {"heldout_samples", training.heldout_samples},
          {"flights", training.flights},
          {"heldout_flights", training.heldout_flights},
          {"iterations", iterations},
          {"split_rule", training.split_rule},
          {"lambda_rule", training.lambda_rule},
          {"heldout_mse", number_or_null(training.heldout_mse)},
          {"train_mse", number_or_null(training.train_mse)}};
}

TrainingProvenance provenance_from_json(const nlohmann::json& t) {
  TrainingProvenance p;
  p.sources = t.value("sources", std::vector<std::string>{});
  p.samples = t.value("samples", std::int64_t{0});
  p.heldout_samples = t.value("heldout_samples", std::int64_t{0});
  p.flights = t.value("flights", 0);
  p.heldout_flights = t.value("heldout_flights", 0);
  p.iterations = t.value("iterations", std::vector<int>{});
  p.split_rule = t.value("split_rule", std::string());
  p.lambda_rule = t.value("lambda_rule", std::string());
  p.heldout_mse = t.contains("heldout_mse") ? read_number_or_nan(t.at("heldout_mse"))
                                            : std::numeric_limits<double>::quiet_NaN();
  p.train_mse = t.contains("train_mse") ? read_number_or_nan(t.at("train_mse"))
                                        : std::numeric_limits<double>::quiet_NaN();
  return p;
}

nlohmann::json LinearModel::to_json() const {
  return {
      {"format", kLinearModelFormat},
      {"version", kLinearModelVersion},
      {"layout", layout.to_json()},
      {"camera", camera ? camera_to_json(*camera) : nlohmann::json()},
      {"normalization",
       {{"mean", to_array(normalization.mean)}, {"scale", to_array(normalization.scale)}}},
      {"weights", to_array(weights)},
      {"bias", bias},
      {"lambda", lambda},
      {"training", provenance_to_json(training)},
  };
}

LinearModel LinearModel::from_json(const nlohmann::json& j, const std::string& what) {
  try {
    if (!j.is_object() || j.value("format", std::string()) != kLinearModelFormat)
      throw Error(what + ": not a forestpilot linear model (no \"format\": \"" +
                  std::string(kLinearModelFormat) +
                  "\"); pass a file written by 'forestpilot train'");
    const int version = j.at("version").get<int>();
    if (version < 1 || version > kLinearModelVersion)
      throw Error(what + ": model file version " + std::to_string(version) +
                  " is not supported (this forestpilot reads versions 1 to " +
                  std::to_string(kLinearModelVersion) + "); retrain the model with this version");
    LinearModel m{
        FeatureLayout::from_json(j.at("layout"), what + ": layout"), {}, {}, 0, 0, {}, {}};
    if (version >= 2 && !j.at("camera").is_null())
      m.camera = camera_from_json(j.at("camera"), what + ": camera");
    const int d = m.layout.dim();
    const auto& norm = j.at("normalization");
    m.normalization.mean = read_vector(norm.at("mean"), what, "normalization.mean", d);
    m.normalization.scale = read_vector(norm.at("scale"), what, "normalization.scale", d);
    for (int i = 0; i < d; ++i)
      if (m.normalization.scale[i] < 0)
        throw Error(what + ": normalization.scale[" + std::to_string(i) + "] is negative");
    m.weights = read_vector(j.at("weights"), what, "weights", d);
    if (!j.at("bias").is_number() || !std::isfinite(j.at("bias").get<double>()))
      throw Error(what + ": 'bias' is not a finite number");
    m.bias = j.at("bias").get<double>();
    m.lambda = j.at("lambda").get<double>();
    if (j.contains("training")) m.training = provenance_from_json(j.at("training"));
    return m;
  } catch (const nlohmann::json::exception& e) {
    throw Error(what + ": malformed model file (" + e.what() + "); retrain the model");
  }
}

void LinearModel::save(const std::string& path) const {
  write_policy_file(path, to_json(), 1);
}

LinearModel LinearModel::load(const std::string& path, const FeatureLayout* expected) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw Error(path + ": cannot open the model file; check the path");
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(in);
  } catch (const nlohmann::json::exception& e) {
    throw Error(path + ": not valid JSON (" + e.what() +
                "); pass a model written by 'forestpilot train'");
  }
  LinearModel m = from_json(j, path);
  if (expected && !(m.layout == *expected))
    throw Error(path + ": the model was trained for the layout '" + m.layout.describe() +
                "' but the feature extractor makes '" + expected->describe() +
                "'; use the extractor settings (grid, groups) the model was trained with, or "
                "retrain it on data of this layout");
  return m;
}

LinearPolicy::LinearPolicy(const LinearModel& model, std::string source, int version)
    : info_{kLinearModelFormat, version, model.layout, model.camera, std::move(source)} {
  const int d = info_.layout.dim();
  assert(model.weights.size() == d && model.normalization.dim() == d);
  weights_.assign(d, 0.0);
  bias_ = model.bias;
  normalized_bias_ = model.bias;
  mean_.assign(model.normalization.mean.data(), model.normalization.mean.data() + d);
  for (int i = 0; i < d; ++i)
    if (model.normalization.scale[i] > 0) {
      weights_[i] = model.weights[i] / model.normalization.scale[i];
      bias_ -= weights_[i] * model.normalization.mean[i];
    }
}

double LinearPolicy::predict_raw(std::span<const float> features) const {
  assert(features.size() == weights_.size());
  double u = bias_;
  for (std::size_t i = 0; i < weights_.size(); ++i) u += weights_[i] * features[i];
  return u;
}

double LinearPolicy::predict(std::span<const float> features) const {
  return clamp_command(predict_raw(features));
}

void LinearPolicy::contributions(std::span<const float> features, std::span<double> out) const {
  assert(features.size() == weights_.size() && out.size() == weights_.size());
  for (std::size_t i = 0; i < weights_.size(); ++i)
    out[i] = weights_[i] * (static_cast<double>(features[i]) - mean_[i]);
}

}  // namespace forestpilot
