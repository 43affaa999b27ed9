#include "forestpilot/drivers/failsafe.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "forestpilot/core/error.hpp"

namespace forestpilot::drivers {

const char* to_string(FailsafeAction a) {
  switch (a) {
    case FailsafeAction::fly:
      return "fly";
    case FailsafeAction::hover:
      return "hover";
    case FailsafeAction::land:
      return "land";
    case FailsafeAction::emergency:
      return "emergency";
  }
  return "?";
}

Validity FailsafeOptions::is_valid() const {
  if (!(command_stall_s > 0)) return Invalid{"command_stall_s", "must be positive"};
  if (!(command_land_s > command_stall_s))
    return Invalid{"command_land_s", "must be longer than command_stall_s"};
  if (!(link_hover_s > 0)) return Invalid{"link_hover_s", "must be positive"};
  if (!(link_land_s > link_hover_s))
    return Invalid{"link_land_s", "must be longer than link_hover_s"};
  if (!(battery_land_percent >= 0 && battery_land_percent < 100))
    return Invalid{"battery_land_percent", "must be in [0, 100)"};
  return {};
}

Failsafe::Failsafe(const FailsafeOptions& options) : options_(options) {
  if (const Validity v = options_.is_valid(); !v) throw Error("failsafe options: " + v.message());
}

void Failsafe::arm(double now) {
  armed_s_ = now;
  state_ = FailsafeAction::fly;
  reason_.clear();
}

FailsafeAction Failsafe::update(double now, const FailsafeInputs& in) {
  // silence since the last event, or since arming when there was none after it
  auto silent = [&](double last) { return now - std::max(last, armed_s_); };
  char buf[160];

  // latched actions: emergency beats land
  if (in.emergency && state_ != FailsafeAction::emergency) {
    state_ = FailsafeAction::emergency;
    reason_ = "the emergency key: motors cut";
  }
  if (state_ == FailsafeAction::fly || state_ == FailsafeAction::hover) {
    const double video = silent(in.last_video_s), telemetry = silent(in.last_telemetry_s);
    if (in.stop_requested) {
      state_ = FailsafeAction::land;
      reason_ = "stop requested: landing";
    } else if (silent(in.last_command_s) >= options_.command_land_s) {
      state_ = FailsafeAction::land;
      std::snprintf(buf, sizeof(buf), "control loop silent for %.2f s (limit %.2f s): landing",
                    silent(in.last_command_s), options_.command_land_s);
      reason_ = buf;
    } else if (std::max(video, telemetry) >= options_.link_land_s) {
      state_ = FailsafeAction::land;
      std::snprintf(buf, sizeof(buf), "no %s for %.2f s (limit %.2f s): landing",
                    video >= telemetry ? "video" : "telemetry", std::max(video, telemetry),
                    options_.link_land_s);
      reason_ = buf;
    } else if (options_.battery_land_percent > 0 && in.battery_percent &&
               *in.battery_percent < options_.battery_land_percent) {
      state_ = FailsafeAction::land;
      std::snprintf(buf, sizeof(buf), "battery %.0f%% below %.0f%%: landing", *in.battery_percent,
                    options_.battery_land_percent);
      reason_ = buf;
    }
  }
  if (state_ == FailsafeAction::land || state_ == FailsafeAction::emergency) return state_;

  // hover: clears with its cause
  const double video = silent(in.last_video_s), telemetry = silent(in.last_telemetry_s);
  const double loop = silent(in.last_command_s);
  if (std::max(video, telemetry) >= options_.link_hover_s) {
    std::snprintf(buf, sizeof(buf), "no %s for %.2f s (limit %.2f s): hovering",
                  video >= telemetry ? "video" : "telemetry", std::max(video, telemetry),
                  options_.link_hover_s);
    reason_ = buf;
    state_ = FailsafeAction::hover;
    return state_;
  }
  if (loop >= options_.command_stall_s) {
    std::snprintf(buf, sizeof(buf), "control loop silent for %.2f s (limit %.2f s): hovering", loop,
                  options_.command_stall_s);
    reason_ = buf;
    state_ = FailsafeAction::hover;
    return state_;
  }
  state_ = FailsafeAction::fly;
  reason_.clear();
  return state_;
}

}  // namespace forestpilot::drivers
