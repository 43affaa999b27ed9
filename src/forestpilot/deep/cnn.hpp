// A learner on pixels: a small residual convolutional network on the camera frame, with the flight
// features beside it, trained by imitation inside DAgger (LibTorch, Debian's libtorch-dev, CPU).
// This layer is the only place that includes torch's headers; the rest of the tree sees a Learner
// and a Policy like any other (learning/learner.hpp, learning/policy.hpp).
//
//     register_deep_learning();  // once: the learner "cnn" and the policy format "forestpilot-cnn"
//     auto cnn = make_learner("cnn", {{"epochs", 10}, {"width", 96}, {"height", 54}});
//     FitSummary s = cnn->fit(recordings, "runs/cnn/policy-3.pt", progress);
//     auto policy = load_policy(s.policy_path);          // a CnnPolicy
//     double u = policy->predict({.frame = bgr, .features = x});
//
// The network (architecture "resnet8", after DroNet): a 5x5 stem of stride 2 and a 3x3 max pool,
// three residual blocks of stride 2 (widths c, 2c, 4c; each relu-conv-relu-conv beside a 1x1
// shortcut), flattened, the flight features joined, a hidden layer of 64 and the command. No batch
// normalization: training and flight compute the same function. The frame is resized (area) to the
// input size, grey or colour; pixels and flight features are normalized inside the network by the
// training data's mean and deviation, so the file takes raw pixels.
//
// Training: the labelled frames are decoded and resized once and held in memory; Adam on the mean
// squared error over the training flights of the shared HeldoutSplit, in shuffled batches, each
// sample augmented (the mirrored frame with the negated label and flight features, brightness,
// contrast, blur, a JPEG round trip); after every epoch the held-out flights' error, and the
// parameters of the best epoch are kept once `patience` epochs in a row did not improve it.
// With `members` > 1 that many networks are trained so, one after another, each with its own draws;
// the file averages their commands (an ensemble: each alone overfits its flights in its own way).
// With `mirror_average` each network also reads the mirrored frame with negated flight features,
// and its negated command counts as much as its command: the policy steers a mirrored world the
// mirrored way, exactly.
// Deterministic: every draw (initial weights, order, augmentation) comes from `seed`, and torch
// runs on `threads` threads, so the same data, options and thread count give the same file byte for
// byte. Under MPI rank 0 trains and broadcasts the summary.
//
// The file (format "forestpilot-cnn", version 1) is a TorchScript archive: Python's torch.jit.load
// reads it, and its forward(image, flight) takes image N x C x H x W float32 pixels (0-255, BGR
// order in colour) and flight N x F float32, and returns the N unclipped commands; a network with
// continuity flies steer(image, flight, previous) instead, previous the N commands just flown.
// forestpilot's header is the archive's extra file "forestpilot.json" (docs/model-file.md).
#pragma once

#include <cstdint>
#include <memory>
#include <nlohmann/json.hpp>
#include <opencv2/core/mat.hpp>
#include <string>
#include <vector>

#include "forestpilot/learning/learner.hpp"
#include "forestpilot/learning/policy.hpp"
#include "forestpilot/learning/trainer.hpp"

namespace forestpilot {

inline constexpr const char* kCnnFormat = "forestpilot-cnn";
inline constexpr int kCnnVersion = 1;
// The archive's extra file that holds forestpilot's header.
inline constexpr const char* kCnnHeaderFile = "forestpilot.json";

// The flight groups a network may read beside the frame, in this order (all signed lateral
// quantities, so that the mirrored frame negates them).
inline const std::vector<std::string> kCnnFlightGroups = {"command_history", "drift",
                                                          "yaw_deviation"};

struct CnnOptions {
  int width = 128;      // network input (px); the frame is resized to it
  int height = 72;      //
  bool colour = false;  // the three BGR channels instead of grey
  // the previous control step's frame too, stacked after the frame: motion between the two
  bool previous_frame = false;
  int channels = 16;  // of the stem and the first block; 2x and 4x in the next two
  // the flight groups beside the image, out of kCnnFlightGroups ({"flight_features": true}: all,
  // false: none, or a list of their names)
  std::vector<std::string> flight_features = kCnnFlightGroups;
  int epochs = 20;   // most passes over the training flights
  int patience = 4;  // stop after this many epochs without a better held-out error (0: never)
  int batch = 64;
  double learning_rate = 1e-3;  // Adam's
  double weight_decay = 1e-4;   // L2 on every parameter
  // each training sample's squared error weighed 1 + strong_weight |label| (0: the plain mean)
  double strong_weight = 0.0;
  // 0: the command regressed (squared error). >= 3: the network scores this many commands evenly
  // spaced in [-1, 1] (cross-entropy against the label's two nearest) and flies the most probable
  // one, refined by its neighbours: where the expert passes a trunk on either side, the mean of
  // its labels is straight at the trunk, their mode is not
  int bins = 0;
  // on bins, > 0: the probabilities weighed by exp(-continuity (command - previous)^2) before
  // decoding, previous the command the vehicle has just flown (command_history's 0.1 s average),
  // so that of two modes about as probable the policy keeps the side it is on (0: off)
  double continuity = 0.0;
  // networks trained apart (each its own initial weights, order and augmentation from `seed`),
  // their commands averaged in the policy file
  int members = 1;
  bool mirror_average = false;  // each network also reads the mirrored frame (its command negated)
  // augmentation of each training sample
  double mirror = 0.5;      // probability of the mirrored frame, label and flight features
  double brightness = 0.1;  // added light, uniform in +- this share of the range
  double contrast = 0.2;    // gain about the frame's mean, uniform in [1 - c, 1 + c]
  double blur = 0.2;        // probability of a Gaussian blur, sigma 0.5 to 1.5 px of the input
  double jpeg = 0.2;        // probability of a JPEG round trip, quality 30 to 90
  std::uint64_t seed = 0;
  int threads = 2;  // torch's; part of what fixes the file (sums in another order differ)
  double heldout_fraction = TrainerOptions{}.heldout_fraction;
  int single_flight_blocks = TrainerOptions{}.single_flight_blocks;

  // From a learner's JSON options (make_learner("cnn", ...)); every field is optional. Throws
  // forestpilot::Error naming an unknown key or a value out of range.
  static CnnOptions from_json(const nlohmann::json& j);
  nlohmann::json to_json() const;
};

// What the network is shown at one step, as its TorchScript forward() takes it.
struct CnnInput {
  int channels = 1, height = 0, width = 0;
  std::vector<float> image;       // channels x height x width pixels, 0-255
  std::vector<float> flight;      // the flight features the network reads, raw
  float previous_command = 0.0f;  // with continuity: the command just flown (steer()'s previous)
};

class CnnPolicy : public Policy, public FrameSaliency {
 public:
  // Loads a forestpilot-cnn file (its header already read by load_policy()). Errors
  // (forestpilot::Error, one line naming the file): a corrupt or truncated archive, a header
  // whose layout, camera or input does not fit the network, an unsupported version.
  CnnPolicy(const nlohmann::json& header, const std::string& path);
  ~CnnPolicy() override;
  CnnPolicy(const CnnPolicy&) = delete;
  CnnPolicy& operator=(const CnnPolicy&) = delete;

  const PolicyInfo& info() const override { return info_; }
  // clamp(network(frame, flight features)), with continuity clamp(steer(frame, flight features,
  // the previous command)); throws forestpilot::Error on an empty frame. Runs on
  // the calling thread alone: the first command (or load) on a thread sets torch's intra-op threads
  // of that thread to 1, so the command does not depend on how many rollouts fly at once.
  double predict(const PolicyInput& input) const override;
  bool uses_visual_features() const override { return false; }
  bool sees_frame() const override { return true; }
  bool sees_previous_frame() const override;
  const FrameSaliency* frame_saliency() const override { return this; }
  // |d command / d pixel|, the largest over the channels, at the frame's size (CV_32F).
  cv::Mat saliency(const PolicyInput& input) const override;

  // The network's input for `input`: the resized frame and the flight features it reads.
  CnnInput network_input(const PolicyInput& input) const;
  const nlohmann::json& header() const { return header_; }

 private:
  struct Network;
  PolicyInfo info_;
  nlohmann::json header_;
  std::unique_ptr<Network> net_;
};

class CnnLearner : public Learner {
 public:
  explicit CnnLearner(CnnOptions options = {});
  std::string name() const override { return "cnn"; }
  nlohmann::json fingerprint() const override;
  std::string policy_extension() const override { return ".pt"; }  // TorchScript's
  bool reads_frames() const override { return true; }
  using Learner::fit;
  // Errors (forestpilot::Error): no labelled frame, data without stored frames, a frame of
  // another size than the data's camera.
  FitSummary fit(const Dataset& data, const std::string& policy_path, const ProgressFn& progress,
                 const Team& team) const override;
  const CnnOptions& options() const { return options_; }

 private:
  CnnOptions options_;
};

// Registers the learner "cnn" (make_learner) and the policy format "forestpilot-cnn" with its
// archive (load_policy). Idempotent and thread-safe; the command line and the Python module call it
// at start.
void register_deep_learning();

}  // namespace forestpilot
