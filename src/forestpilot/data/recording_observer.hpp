// Records any flight through the spine: a FlightObserver (control/controller.hpp) that turns
// fly()'s steps into a recording, whatever the vehicle.
//
// Per step it keeps the feature vector, the executed and proposed commands, the label (of the
// segment's label source), the intervention flag, the camera frame (encoded as the recorder's
// options say) and, when the vehicle has ground truth (the simulator; a real drone has none), the
// pose and the collision. A segment (the frames between two respawns) is written whole, as one
// transaction under the shared lock, when the next one starts and at flush().
//
//     RecordingObserver rec({&recorder, &mutex}, {.flight_id = 7, .iteration = 2, ...}, layout);
//     fly(vehicle, extractor, pilot, &expert, nullptr, &rec, options);
//     rec.flush();
#pragma once

#include <cstdint>
#include <mutex>
#include <string>
#include <vector>

#include "forestpilot/control/controller.hpp"
#include "forestpilot/data/recording.hpp"

namespace forestpilot {

// A Recorder shared by flights in several threads: each segment is written under the lock.
struct SharedRecorder {
  Recorder* recorder = nullptr;
  std::mutex* mutex = nullptr;
};

// What the recording says about the flight.
struct FlightTag {
  std::int64_t flight_id = 1;
  int iteration = 1;
  std::string pilot;  // pilot in control
  std::string world;  // world or site
  std::uint64_t seed = 0;
  std::string label_source = "expert";  // who labels the flight's frames
  std::string labeller;                 // e.g. the person's name
};

class RecordingObserver : public FlightObserver {
 public:
  RecordingObserver(SharedRecorder recorder, FlightTag tag, const FeatureLayout& layout);
  void on_step(const FlightStep& step) override;
  // A recording stores the feature vectors; without a recorder nothing is read.
  bool uses_visual_features() const override { return recorder_.recorder != nullptr; }
  // Writes the segment being buffered (the last one of the flight: call it when fly() returns).
  void flush();

 private:
  SharedRecorder recorder_;
  FlightTag tag_;
  std::size_t dim_;
  bool store_images_;
  std::int64_t segment_ = -1;
  double segment_start_s_ = 0.0;
  std::vector<FrameRecord> frames_;
  std::vector<float> features_;                     // frames_.size() x dim_
  std::vector<std::vector<unsigned char>> images_;  // encoded frames, one per frame when stored
};

}  // namespace forestpilot
