#include "forestpilot/core/camera.hpp"

#include <nlohmann/json.hpp>

#include "forestpilot/core/error.hpp"

namespace forestpilot {

nlohmann::json camera_to_json(const CameraSpec& c) {
  nlohmann::json j = {
      {"width", c.width}, {"height", c.height}, {"rate_hz", c.rate_hz}, {"hfov_deg", c.hfov_deg}};
  if (c.views != 1) j["views"] = c.views;
  return j;
}

CameraSpec camera_from_json(const nlohmann::json& j, const std::string& what) {
  CameraSpec c;
  try {
    c.width = j.at("width").get<int>();
    c.height = j.at("height").get<int>();
    c.rate_hz = j.at("rate_hz").get<double>();
    c.hfov_deg = j.at("hfov_deg").get<double>();
    if (j.contains("views")) c.views = j.at("views").get<int>();
  } catch (const nlohmann::json::exception& e) {
    throw Error(what + ": malformed camera (" + e.what() +
                "); expected {\"width\", \"height\", \"rate_hz\", \"hfov_deg\"}");
  }
  if (!c.is_valid()) throw Error(what + ": invalid camera " + c.str());
  return c;
}

}  // namespace forestpilot
