// replay_policy POLICY RECORDING: flies a policy over the camera frames of a recorded flight.
//
// How a program of your own (a ROS node, a drone's onboard loop) uses forestpilot's library: it
// implements the Vehicle interface over its own camera and navdata, and hands it to fly(), the
// one control loop of forestpilot, with a feature extractor and a pilot made from a policy file:
//
//     vehicle --frame, imu--> feature extractor --feature vector--> pilot --lateral command-->
//
// The vehicle here plays a recording (forestpilot fly ... --frames png --out flight.db): its
// frames, the times of its steps, and the drone's navdata (drift, yaw deviation) as the
// recording's feature vectors hold them. Flown by the policy that flew the recording, the
// commands are the recorded ones; the program prints both and their largest difference.
#include <cmath>
#include <cstdio>
#include <exception>
#include <forestpilot/control/controller.hpp>
#include <forestpilot/core/error.hpp>
#include <forestpilot/core/version.hpp>
#include <forestpilot/data/recording.hpp>
#include <forestpilot/learning/policy.hpp>
#include <forestpilot/pilots/policy_pilot.hpp>
#include <memory>
#include <string>
#include <vector>

namespace fp = forestpilot;

// A recorded flight as a vehicle: one step per recorded frame; commands sent are ignored.
class RecordingVehicle : public fp::Vehicle {
 public:
  explicit RecordingVehicle(const std::string& path) : reader_(path) {
    const fp::RunInfo run = reader_.run();
    if (!run.camera) throw fp::Error(path + " does not say which camera it was recorded with");
    camera_ = *run.camera;
    const fp::FeatureLayout& layout = reader_.layout();
    drift_ = layout.offset(layout.find_group("drift"));
    yaw_ = layout.offset(layout.find_group("yaw_deviation"));
    views_ = reader_.frame_views("expert");
    // the navdata of each frame, as the recording's feature vectors hold it
    fp::SampleFilter all;
    all.require_label = false;
    reader_.for_each_sample(all, [&](const fp::Sample& s) {
      navdata_.push_back({s.features[drift_], s.features[yaw_]});
    });
  }

  bool next_observation(fp::Observation& obs) override {
    if (next_ >= views_.size()) return false;
    const fp::FrameView& view = views_[next_];
    if (next_ > 0 && views_[next_ - 1].key.segment_id != view.key.segment_id) ++segment_;
    obs.time_s = obs.frame_time_s = view.time_s;
    obs.frame_index = static_cast<std::int64_t>(next_);
    obs.frame = reader_.frame_image(view.key.segment_id, view.key.frame_index);
    if (obs.frame.empty())
      throw fp::Error(reader_.path() + " holds no camera frames: record with --frames png");
    obs.imu.lateral_velocity_mps = navdata_[next_].first;
    obs.imu.yaw_rad = navdata_[next_].second;  // the deviation itself: the reference is 0
    obs.reference_yaw_rad = 0.0;
    obs.segment = segment_;
    now_s_ = view.time_s;
    ++next_;
    return true;
  }
  void send_command(double) override {}
  double control_period_s() const override { return 1.0 / camera_.rate_hz; }
  fp::CameraSpec camera() const override { return camera_; }
  double now_s() const override { return now_s_; }

  const fp::FeatureLayout& layout() const { return reader_.layout(); }
  const std::vector<fp::FrameView>& frames() const { return views_; }

 private:
  fp::RecordingReader reader_;
  fp::CameraSpec camera_;
  int drift_ = 0;
  int yaw_ = 0;
  std::vector<fp::FrameView> views_;
  std::vector<std::pair<double, double>> navdata_;
  std::size_t next_ = 0;
  std::int64_t segment_ = 0;
  double now_s_ = 0.0;
};

// Prints each step's command beside the recorded one.
class CompareCommands : public fp::FlightObserver {
 public:
  explicit CompareCommands(const std::vector<fp::FrameView>& recorded) : recorded_(recorded) {}
  void on_step(const fp::FlightStep& step) override {
    const auto& was = recorded_[static_cast<std::size_t>(step.observation.frame_index)];
    const double recorded = was.policy_command.value_or(was.command);
    max_difference_ = std::max(max_difference_, std::abs(step.command - recorded));
    std::printf("%lld %.6f %.6f\n", static_cast<long long>(step.observation.frame_index),
                step.command, recorded);
  }
  double max_difference() const { return max_difference_; }

 private:
  const std::vector<fp::FrameView>& recorded_;
  double max_difference_ = 0.0;
};

int main(int argc, char** argv) {
  if (argc != 3) {
    std::fprintf(stderr, "usage: %s POLICY RECORDING\n", argv[0]);
    return 2;
  }
  try {
    RecordingVehicle vehicle(argv[2]);
    fp::FeatureOptions features;
    features.grid_x = vehicle.layout().grid_x();
    features.grid_y = vehicle.layout().grid_y();
    fp::FeatureExtractor extractor(features);
    // refuses a policy of another feature layout or camera, naming both
    fp::PolicyPilot pilot(fp::load_policy(argv[1]), extractor.layout(), vehicle.camera(), false);

    CompareCommands compare(vehicle.frames());
    fp::FlightOptions options;
    options.max_time_s = 1e9;  // until the recording ends
    const fp::FlightSummary flight =
        fp::fly(vehicle, extractor, pilot, nullptr, nullptr, &compare, options);
    std::printf("# forestpilot %s: %lld steps, largest difference from the recording %.3g\n",
                std::string(fp::kVersion).c_str(), static_cast<long long>(flight.steps),
                compare.max_difference());
  } catch (const std::exception& e) {
    std::fprintf(stderr, "error: %s\n", e.what());
    return 1;
  }
  return 0;
}
