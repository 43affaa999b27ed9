#include <ATen/Parallel.h>
#include <caffe2/serialize/inline_container.h>
#include <torch/csrc/autograd/autograd.h>
#include <torch/script.h>

#include <cstring>
#include <mutex>
#include <opencv2/imgproc.hpp>

#include "forestpilot/core/error.hpp"
#include "forestpilot/core/types.hpp"
#include "forestpilot/deep/cnn.hpp"
#include "forestpilot/deep/network.hpp"

namespace forestpilot {

struct CnnPolicy::Network {
  deep::NetworkSpec spec;
  mutable torch::jit::Module module;  // forward() is safe from several threads at once
};

namespace {

// The first line of a torch error: its messages run to a stack trace.
std::string first_line(const std::exception& e) {
  std::string s = e.what();
  if (const auto nl = s.find('\n'); nl != std::string::npos) s.resize(nl);
  return s;
}

// "1x72x128 + 9": channels, height, width and flight inputs
std::string shape_text(const std::vector<std::int64_t>& s) {
  if (s.size() != 4) return "none";
  return std::to_string(s[0]) + "x" + std::to_string(s[1]) + "x" + std::to_string(s[2]) + " + " +
         std::to_string(s[3]);
}

// Torch under this thread runs single-threaded (once per thread).
void one_torch_thread() {
  thread_local const bool set = [] {
    if (at::get_num_threads() != 1) at::set_num_threads(1);
    return true;
  }();
  (void)set;
}

// forestpilot's header of a forestpilot-cnn archive: its extra file, read without loading the
// network.
nlohmann::json read_header(const std::string& path) {
  std::string text;
  try {
    caffe2::serialize::PyTorchStreamReader reader(path);
    const std::string record = std::string("extra/") + kCnnHeaderFile;
    if (!reader.hasRecord(record))
      throw Error(path + ": a TorchScript archive without forestpilot's header (" + kCnnHeaderFile +
                  "); pass a policy written by 'forestpilot train --learner cnn'");
    auto [data, size] = reader.getRecord(record);
    text.assign(static_cast<const char*>(data.get()), size);
  } catch (const c10::Error& e) {
    throw Error(path + ": not a readable TorchScript archive (" + first_line(e) +
                "); the file is truncated or corrupt, train the policy again");
  }
  try {
    return nlohmann::json::parse(text);
  } catch (const nlohmann::json::exception& e) {
    throw Error(path + ": forestpilot's header in the archive is not valid JSON (" + e.what() +
                "); train the policy again");
  }
}

// What the header says of the policy: format, version, layout, camera.
PolicyInfo info_of(const nlohmann::json& header, const std::string& path) {
  try {
    if (header.value("format", std::string()) != kCnnFormat)
      throw Error(path + ": not a forestpilot-cnn policy");
    const int version = header.at("version").get<int>();
    if (version != kCnnVersion)
      throw Error(path + ": forestpilot-cnn version " + std::to_string(version) +
                  " is not supported (this forestpilot reads version " +
                  std::to_string(kCnnVersion) + "); train the policy again with this version");
    std::optional<CameraSpec> camera;
    if (!header.at("camera").is_null())
      camera = camera_from_json(header.at("camera"), path + ": camera");
    return {kCnnFormat, version, FeatureLayout::from_json(header.at("layout"), path + ": layout"),
            camera, path};
  } catch (const nlohmann::json::exception& e) {
    throw Error(path + ": malformed forestpilot-cnn header (" + e.what() +
                "); train the policy again");
  }
}

}  // namespace

CnnPolicy::CnnPolicy(const nlohmann::json& header, const std::string& path)
    : info_(info_of(header, path)), header_(header), net_(std::make_unique<Network>()) {
  net_->spec = deep::NetworkSpec::from_header(header, info_.layout, path);
  const deep::NetworkSpec& s = net_->spec;
  one_torch_thread();
  try {
    net_->module = torch::jit::load(path);
    net_->module.eval();
    const std::vector<std::int64_t> shape{s.input_channels(), s.height, s.width, s.flight_inputs()};
    if (deep::input_shape_of(net_->module) != shape)
      throw Error(path + ": the header states an input the network was not built for (" +
                  shape_text(shape) + " against the network's " +
                  shape_text(deep::input_shape_of(net_->module)) +
                  "); the file is mismatched, train the policy again");
    if (deep::digest_of(net_->module) != header.value("digest", std::string()))
      throw Error(path +
                  ": the network's weights do not match the header's digest; the file is "
                  "corrupt, train the policy again");
    // the network must take the header's input and give one command per frame
    c10::InferenceMode guard;
    // (with continuity, by steer(): a header that adds continuity to a network without it fails)
    const torch::Tensor out =
        deep::run_command(net_->module, s, torch::zeros({1, s.input_channels(), s.height, s.width}),
                          torch::zeros({1, static_cast<std::int64_t>(s.flight_inputs())}), 0.0f);
    if (out.dim() != 1 || out.size(0) != 1)
      throw Error(path + ": the network gives " + std::to_string(out.numel()) +
                  " values for one frame instead of one command; train the policy again");
  } catch (const c10::Error& e) {
    throw Error(path + ": the network does not load or does not take the header's input (" +
                first_line(e) + "); the file is corrupt or mismatched, train the policy again");
  }
}

CnnPolicy::~CnnPolicy() = default;

bool CnnPolicy::sees_previous_frame() const {
  return net_->spec.frames > 1;
}

CnnInput CnnPolicy::network_input(const PolicyInput& input) const {
  const deep::NetworkSpec& s = net_->spec;
  if (input.frame.empty())
    throw Error(info_.source + ": a policy on pixels needs the camera frame, and none was given");
  if (input.frame.depth() != CV_8U || (input.frame.channels() != 3 && input.frame.channels() != 1))
    throw Error(info_.source + ": the camera frame must be 8-bit BGR or grey");
  if ((!s.flight_offsets.empty() || s.previous_offset >= 0) &&
      input.features.size() != std::size_t(info_.layout.dim()))
    throw Error(info_.source + ": the feature vector has " + std::to_string(input.features.size()) +
                " values, the policy's layout " + std::to_string(info_.layout.dim()));
  if (s.frames > 1 && !input.previous_frame.empty() &&
      (input.previous_frame.size() != input.frame.size() ||
       input.previous_frame.type() != input.frame.type()))
    throw Error(info_.source + ": the previous frame differs from the frame in size or type");
  cv::Mat small;
  deep::network_image(input.frame, input.previous_frame, s, small);
  CnnInput in;
  in.channels = s.input_channels();
  in.height = s.height;
  in.width = s.width;
  in.image.resize(static_cast<std::size_t>(in.channels) * s.height * s.width);
  deep::to_chw(small, in.channels, in.image.data());
  in.flight.resize(static_cast<std::size_t>(s.flight_inputs()));
  deep::flight_inputs(s, input.features, in.flight.data());
  if (s.previous_offset >= 0)
    in.previous_command = input.features[static_cast<std::size_t>(s.previous_offset)];
  return in;
}

double CnnPolicy::predict(const PolicyInput& input) const {
  const CnnInput in = network_input(input);
  one_torch_thread();
  c10::InferenceMode guard;
  const torch::Tensor image =
      torch::from_blob(const_cast<float*>(in.image.data()), {1, in.channels, in.height, in.width});
  const torch::Tensor flight = torch::from_blob(const_cast<float*>(in.flight.data()),
                                                {1, static_cast<std::int64_t>(in.flight.size())});
  return clamp_command(
      deep::run_command(net_->module, net_->spec, image, flight, in.previous_command)
          .item<double>());
}

cv::Mat CnnPolicy::saliency(const PolicyInput& input) const {
  const CnnInput in = network_input(input);
  one_torch_thread();
  const torch::AutoGradMode gradients(true);  // also under a caller's no-grad guard
  torch::Tensor image =
      torch::from_blob(const_cast<float*>(in.image.data()), {1, in.channels, in.height, in.width})
          .clone()
          .requires_grad_(true);
  const torch::Tensor flight = torch::from_blob(const_cast<float*>(in.flight.data()),
                                                {1, static_cast<std::int64_t>(in.flight.size())})
                                   .clone();
  const torch::Tensor out =  // of the command it flies
      deep::run_command(net_->module, net_->spec, image, flight, in.previous_command);
  const torch::Tensor grad = torch::autograd::grad({out.sum()}, {image})[0];
  const torch::Tensor map = std::get<0>(grad.abs().max(1)).squeeze(0).contiguous();  // H x W
  const cv::Mat small(in.height, in.width, CV_32F, map.data_ptr<float>());
  cv::Mat full;
  cv::resize(small, full, input.frame.size(), 0, 0, cv::INTER_LINEAR);
  return full;
}

void deep::register_cnn_format() {
  register_policy_archive("PK\x03\x04", read_header);
  register_policy_format(kCnnFormat, [](const nlohmann::json& header, const std::string& path) {
    return std::make_shared<const CnnPolicy>(header, path);
  });
}

}  // namespace forestpilot
