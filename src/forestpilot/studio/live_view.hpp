// The live view: what the studio's page shows of a flight while it flies, and the person's input
// back from it.
//
// LiveView is a FlightObserver (control/controller.hpp) added to a flight on any vehicle: per
// control step it keeps the latest camera frame, the policy's proposal and the executed command;
// the page fetches them (the JPEG is encoded only when asked for, outside the control loop). The
// person's input from the page goes to a drivers::PersonAtKeys, the flight's safety monitor: a
// held takeover, their command, land and emergency. done() ends a flight the person asked to land
// (or stopped with the emergency button) when the vehicle has no failsafe of its own to do it.
#pragma once

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

#include "forestpilot/control/controller.hpp"
#include "forestpilot/drivers/person_keys.hpp"

namespace forestpilot::studio {

class LiveView : public FlightObserver {
 public:
  // `person` receives the page's input (may be null: a view without takeover).
  explicit LiveView(drivers::PersonAtKeys* person = nullptr);

  // Names the flight now starting ("iteration 2, flight 1") and its pilot; flying until end_flight.
  void begin_flight(const std::string& title, const std::string& pilot);
  void end_flight();

  // ---- FlightObserver ----
  void on_step(const FlightStep& step) override;
  bool done() override;
  bool uses_visual_features() const override { return false; }  // the frame and the commands

  // ---- the page's side ----
  struct Step {
    std::int64_t seq = 0;
    std::string json;                 // the step for the header X-Forestpilot-Step
    std::vector<unsigned char> jpeg;  // its camera frame (empty between flights)
  };
  // The first step newer than `after`, waiting up to `timeout_s` for it; nullopt when none came.
  std::optional<Step> wait_newer(std::int64_t after, double timeout_s);
  // The person's input; returns whether they hold the takeover now.
  bool input(double command, bool takeover, bool emergency, bool land);
  bool has_person() const { return person_ != nullptr; }
  // A flag (SIGINT, SIGTERM) that ends the flight shown, as the land button does; stopped() says
  // whether it is set.
  void set_stop(const std::atomic<bool>* stop) { stop_ = stop; }
  bool stopped() const { return stop_ && stop_->load(); }
  // Waits until the page reports (its input comes every 0.1 s while it is open) or the stop flag
  // is set; true when the page is there.
  bool wait_for_page();

 private:
  std::string step_json_locked() const;
  drivers::PersonAtKeys* person_;
  const std::atomic<bool>* stop_ = nullptr;
  std::mutex mutex_;
  std::condition_variable changed_;
  std::int64_t seq_ = 0;
  std::string title_, pilot_;
  bool flying_ = false;
  double time_s_ = 0.0, policy_ = 0.0, command_ = 0.0;
  bool takeover_ = false;
  std::chrono::steady_clock::time_point last_input_{};
  cv::Mat frame_;                  // copy of the latest frame
  std::int64_t encoded_seq_ = -1;  // jpeg_ is frame_ of this step
  std::vector<unsigned char> jpeg_;
};

}  // namespace forestpilot::studio
