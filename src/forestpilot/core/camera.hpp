// The camera a vehicle flies with, and a policy was trained with.
//
// Flow features are in pixels per frame and every window is a fixed fraction of the image, so a
// policy is only valid for the camera it was trained with: the same size, frame rate and field of
// view. Policy files and recordings carry a CameraSpec; running a policy with another camera is an
// error unless the user overrides it explicitly.
#pragma once

#include <cmath>
#include <cstdio>
#include <nlohmann/json_fwd.hpp>
#include <string>

namespace forestpilot {

struct CameraSpec {
  int width = 0;          // (px)
  int height = 0;         // (px)
  double rate_hz = 0.0;   // frame rate (Hz)
  double hfov_deg = 0.0;  // horizontal field of view (deg), all views together
  int views = 1;          // pinhole views side by side (a wide camera, docs/beyond.md)

  // "640x360 at 30 Hz, 93 deg field of view" (", 3 views" for a wide camera)
  std::string str() const {
    char buf[96];
    std::snprintf(buf, sizeof(buf), "%dx%d at %g Hz, %g deg field of view", width, height, rate_hz,
                  hfov_deg);
    std::string s = buf;
    if (views > 1) s += ", " + std::to_string(views) + " views";
    return s;
  }
  bool is_valid() const {
    return width > 0 && height > 0 && rate_hz > 0 && std::isfinite(rate_hz) && hfov_deg > 0 &&
           hfov_deg < 360 && views >= 1 && views <= width;
  }
};

// Same size, and frame rate and field of view within 0.1% (they come from presets or navdata).
inline bool same_camera(const CameraSpec& a, const CameraSpec& b) {
  auto close = [](double x, double y) { return std::abs(x - y) <= 1e-3 * std::abs(y); };
  return a.width == b.width && a.height == b.height && close(a.rate_hz, b.rate_hz) &&
         close(a.hfov_deg, b.hfov_deg) && a.views == b.views;
}

// {"width": 640, "height": 360, "rate_hz": 30, "hfov_deg": 93}, as policy files and recordings
// store it; "views" only for a wide camera (absent = 1). camera_from_json throws forestpilot::Error
// naming `what` on a missing or invalid field.
nlohmann::json camera_to_json(const CameraSpec& c);
CameraSpec camera_from_json(const nlohmann::json& j, const std::string& what);

}  // namespace forestpilot
