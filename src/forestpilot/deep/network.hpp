// Inside the deep layer only (it includes torch): the network as a TorchScript module, what it
// reads from a step, and the architecture's description in the policy file's header.
#pragma once

#include <torch/script.h>

#include <nlohmann/json.hpp>
#include <opencv2/core/mat.hpp>
#include <span>
#include <string>
#include <vector>

#include "forestpilot/core/rng.hpp"
#include "forestpilot/vision/layout.hpp"

namespace forestpilot::deep {

// What the network reads and how it is built; the header's "input" and "architecture".
struct NetworkSpec {
  int width = 128, height = 72;  // input (px)
  int channels = 1;              // of one frame; 1: grey, 3: BGR
  int frames = 1;   // 1: the frame; 2: the frame and the previous step's, stacked as channels
  int base = 16;    // the stem's and first block's width
  int hidden = 64;  // the layer before the command
  int bins = 0;     // 0: the command regressed; else logits over this many commands in [-1, 1]
  // on bins: the probabilities weighed by exp(-continuity (command - previous)^2) before decoding,
  // previous being the command the vehicle has just flown (0: the frame's mode alone)
  double continuity = 0.0;
  int members = 1;        // networks trained apart whose commands are averaged (an ensemble)
  bool mirrored = false;  // each member also reads the mirrored frame: (m(x) - m(mirror x)) / 2
  std::vector<std::string> flight_groups;  // of the layout, in kCnnFlightGroups' order
  std::vector<int> flight_offsets;         // feature index of each value read (layout order)
  int previous_offset = -1;  // with continuity: the feature index of the previous command

  int flight_inputs() const { return static_cast<int>(flight_offsets.size()); }
  int input_channels() const { return channels * frames; }
  // The offsets of `groups` in `layout`; throws forestpilot::Error naming a group it lacks.
  void read_flight_groups(const FeatureLayout& layout, const std::vector<std::string>& groups);
  // With continuity > 0, previous_offset from `layout`: the first value of "command_history" (the
  // executed command's average over 0.1 s). Throws forestpilot::Error when the layout lacks it.
  void read_previous_command(const FeatureLayout& layout);
  nlohmann::json input_json() const;
  nlohmann::json architecture_json() const;
  // From a header; `path` names the file in errors (forestpilot::Error).
  static NetworkSpec from_header(const nlohmann::json& header, const FeatureLayout& layout,
                                 const std::string& path);
};

// The network's image of one step, 8-bit with spec.input_channels() channels: the frame resized
// (area) to the input size, grey or BGR, and with spec.frames 2 the previous frame after it (the
// frame again when `previous` is empty: a segment's first step).
void network_image(const cv::Mat& frame, const cv::Mat& previous, const NetworkSpec& spec,
                   cv::Mat& out);
// The flight features the network reads, from a feature vector.
void flight_inputs(const NetworkSpec& spec, std::span<const float> features, float* out);

// The input the network was built for, [channels, height, width, flight inputs] (its attribute
// "input_shape"); empty when it has none.
std::vector<std::int64_t> input_shape_of(const torch::jit::Module& module);

// A new network, its weights drawn from `rng` (He-normal, the residual branches' last convolution
// and the output scaled down so that a fresh network is near the identity and near zero), its
// normalization constants given (per channel; per flight input).
torch::jit::Module make_network(const NetworkSpec& spec, Rng& rng,
                                const std::vector<float>& pixel_mean,
                                const std::vector<float>& pixel_scale,
                                const std::vector<float>& flight_mean,
                                const std::vector<float>& flight_scale);

// The policy's network from its trained members (spec.members of them, each from make_network):
// the member itself when it is one and spec.mirrored is false, else a module "ForestpilotEnsemble"
// whose forward() averages the members' commands, each member's also on the mirrored frame with
// negated flight features and negated command when spec.mirrored (on bins: their probabilities,
// the mirrored ones reversed along the bins, averaged and decoded by the first member's decode()).
torch::jit::Module make_ensemble(const NetworkSpec& spec, std::vector<torch::jit::Module> members);

// The module's parameters (weights and biases), in registration order.
std::vector<torch::Tensor> parameters_of(const torch::jit::Module& module);

// A digest (64-bit FNV-1a, hex) of every parameter's and constant's values in order: the header
// records it, and a loaded network must match it (torch reads an archive's records without
// checking their CRC, so a flipped byte in the weights would load silently).
std::string digest_of(const torch::jit::Module& module);

// image: N x C x H x W float (0-255), flight: N x F float -> N commands, unclipped.
torch::Tensor run_network(torch::jit::Module& module, const torch::Tensor& image,
                          const torch::Tensor& flight);
// The same -> N x spec.bins logits, of a network on bins (one from make_network).
torch::Tensor run_logits(torch::jit::Module& module, const torch::Tensor& image,
                         const torch::Tensor& flight);
// The command the policy flies, N unclipped: forward(image, flight), or with spec.continuity
// steer(image, flight, previous), previous the command just flown (the same for the N frames).
torch::Tensor run_command(torch::jit::Module& module, const NetworkSpec& spec,
                          const torch::Tensor& image, const torch::Tensor& flight, float previous);

// One 8-bit H x W x C image as the network's C x H x W floats (0-255), into `out`.
void to_chw(const cv::Mat& image, int channels, float* out);

// A batch's image tensor from 8-bit H x W x C images (to_chw each).
torch::Tensor image_tensor(const std::vector<cv::Mat>& images, int channels);

// Registers the policy format "forestpilot-cnn" and its archive with load_policy()
// (register_deep_learning() calls it).
void register_cnn_format();

// Runs torch on this thread with `threads` intra-op threads until destroyed, then restores the
// previous count (torch's setting is per thread under OpenMP).
class TorchThreads {
 public:
  explicit TorchThreads(int threads);
  ~TorchThreads();
  TorchThreads(const TorchThreads&) = delete;
  TorchThreads& operator=(const TorchThreads&) = delete;

 private:
  int previous_;
};

}  // namespace forestpilot::deep
