#include "forestpilot/studio/live_view.hpp"

#include <chrono>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <thread>

namespace forestpilot::studio {

LiveView::LiveView(drivers::PersonAtKeys* person) : person_(person) {}

void LiveView::begin_flight(const std::string& title, const std::string& pilot) {
  std::lock_guard lock(mutex_);
  title_ = title;
  pilot_ = pilot;
  flying_ = true;
  ++seq_;
  changed_.notify_all();
}

void LiveView::end_flight() {
  std::lock_guard lock(mutex_);
  flying_ = false;
  ++seq_;
  changed_.notify_all();
}

void LiveView::on_step(const FlightStep& step) {
  std::lock_guard lock(mutex_);
  step.observation.frame.copyTo(frame_);  // the vehicle reuses its buffer
  time_s_ = step.observation.time_s;
  policy_ = step.pilot_command;
  command_ = step.command;
  takeover_ = step.intervention;
  ++seq_;
  changed_.notify_all();
}

bool LiveView::done() {
  if (stopped()) return true;
  return person_ && (person_->land_requested() || person_->emergency_requested());
}

std::string LiveView::step_json_locked() const {
  return nlohmann::json{{"seq", seq_},           {"t", time_s_},      {"flight", title_},
                        {"pilot", pilot_},       {"policy", policy_}, {"command", command_},
                        {"takeover", takeover_}, {"flying", flying_}}
      .dump();
}

std::optional<LiveView::Step> LiveView::wait_newer(std::int64_t after, double timeout_s) {
  std::unique_lock lock(mutex_);
  const bool fresh = changed_.wait_for(lock, std::chrono::duration<double>(timeout_s),
                                       [&] { return seq_ > after; });
  if (!fresh) return std::nullopt;
  if (encoded_seq_ != seq_) {
    // encode outside the lock: the control loop's on_step never waits for an encoder
    const std::int64_t seq = seq_;
    const cv::Mat frame = flying_ ? frame_.clone() : cv::Mat();
    lock.unlock();
    std::vector<unsigned char> jpeg;
    if (!frame.empty()) cv::imencode(".jpg", frame, jpeg, {cv::IMWRITE_JPEG_QUALITY, 85});
    lock.lock();
    if (seq > encoded_seq_) {
      jpeg_ = std::move(jpeg);
      encoded_seq_ = seq;
    }
  }
  return Step{seq_, step_json_locked(), jpeg_};
}

bool LiveView::wait_for_page() {
  for (;;) {
    {
      std::lock_guard lock(mutex_);
      if (std::chrono::steady_clock::now() - last_input_ < std::chrono::milliseconds(500))
        return true;
    }
    if (stopped()) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
}

bool LiveView::input(double command, bool takeover, bool emergency, bool land) {
  {
    std::lock_guard lock(mutex_);
    last_input_ = std::chrono::steady_clock::now();
  }
  if (!person_) return false;
  if (emergency) person_->request_emergency();
  if (land) person_->request_land();
  person_->hold(command, takeover);
  return person_->taken_over();
}

}  // namespace forestpilot::studio
