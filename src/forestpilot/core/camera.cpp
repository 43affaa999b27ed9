#include "forestpilot/core/camera.hpp"

#include <nlohmann/json.hpp>

#include "forestpilot/core/error.hpp"

namespace forestpilot {

nlohmann::json camera_to_json(const CameraSpec& c) {
  return {
      {"width", c.width}, {"height", c.height}, {"rate_hz", c.rate_hz}, {"hfov_deg", c.hfov_deg}};
}

CameraSpec camera_from_json(const nlohmann::json& j, const std::string& what) {
  CameraSpec c;
  try {
    c.width = j.at("width").get<int>();
    c.height = j.at("height").get<int>();
    c.rate_hz = j.at("rate_hz").get<double>();
    c.hfov_deg = j.at("hfov_deg").get<double>();
  } catch (const nlohmann::json::exception& e) {
    throw Error(what + ": malformed camera (" + e.what() +
                "); expected {\"width\", \"height\", \"rate_hz\", \"hfov_deg\"}");
  }
  if (!c.is_valid()) throw Error(what + ": invalid camera " + c.str());
  return c;
}

}  // namespace forestpilot
