#include "forestpilot/data/recording_observer.hpp"

namespace forestpilot {

RecordingObserver::RecordingObserver(SharedRecorder recorder, FlightTag tag,
                                     const FeatureLayout& layout)
    : recorder_(recorder),
      tag_(std::move(tag)),
      dim_(static_cast<std::size_t>(layout.dim())),
      store_images_(recorder.recorder &&
                    recorder.recorder->options().frames != FrameEncoding::none) {}

void RecordingObserver::on_step(const FlightStep& step) {
  if (!recorder_.recorder) return;
  if (step.observation.segment != segment_) {
    flush();
    segment_ = step.observation.segment;
    segment_start_s_ = step.observation.time_s;
  }
  FrameRecord f;  // features and image are placed at flush, once the buffers no longer move
  f.frame_index = step.observation.frame_index;
  f.time_s = step.observation.time_s;
  f.command = step.command;
  f.label = step.label;
  if (!step.self_labelled) f.policy_command = step.pilot_command;
  f.intervention = step.intervention;
  if (step.truth) {
    f.state = step.truth->pose();
    const auto contacts = step.truth->contacts_last_step();
    if (!contacts.empty())
      f.collision =
          CollisionRecord{contacts.front().obstacle_id, std::string(contacts.front().kind)};
  }
  if (store_images_) {
    images_.emplace_back();
    encode_frame(step.observation.frame, recorder_.recorder->options(), images_.back());
  }
  features_.insert(features_.end(), step.features.begin(), step.features.end());
  frames_.push_back(std::move(f));
}

void RecordingObserver::flush() {
  if (!recorder_.recorder || frames_.empty()) return;
  std::lock_guard<std::mutex> lock(*recorder_.mutex);
  SegmentInfo info;
  info.flight_id = tag_.flight_id;
  info.iteration = tag_.iteration;
  info.pilot = tag_.pilot;
  info.world = tag_.world;
  info.seed = tag_.seed;
  info.start_time_s = segment_start_s_;
  info.label_source = tag_.label_source;
  info.labeller = tag_.labeller;
  Recorder& rec = *recorder_.recorder;
  rec.begin_segment(info);
  try {
    for (std::size_t i = 0; i < frames_.size(); ++i) {
      frames_[i].features = std::span<const float>(features_.data() + i * dim_, dim_);
      if (store_images_) frames_[i].image = images_[i];
      rec.add_frame(frames_[i]);
    }
    rec.commit_segment();
  } catch (...) {
    rec.rollback_segment();  // the recorder stays usable for the other flights
    throw;
  }
  frames_.clear();
  features_.clear();
  images_.clear();
}

}  // namespace forestpilot
