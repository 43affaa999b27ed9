#include "forestpilot/deep/network.hpp"

#include <ATen/Parallel.h>
#include <torch/csrc/jit/runtime/graph_executor.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <opencv2/imgproc.hpp>
#include <sstream>

#include "forestpilot/core/error.hpp"

namespace forestpilot::deep {
namespace {

constexpr const char* kArchitecture = "resnet8";

// The size after a convolution or pool of stride 2 that keeps "same" padding.
int halved(int n) {
  return (n - 1) / 2 + 1;
}

// decode(p): the command of N x bins probabilities over commands evenly spaced in [-1, 1], the
// most probable bin refined by the mean of it and its two neighbours weighed by their probability
// (the mode, not the mean: where the expert goes left or right of a trunk, not straight at it).
std::string decode_source(int bins) {
  std::ostringstream s;
  s << "def decode(self, p: Tensor) -> Tensor:\n"
    << "    centres = torch.linspace(-1.0, 1.0, " << bins << ").unsqueeze(0)\n"
    << "    best = torch.argmax(p, 1, keepdim=True)\n"
    << "    bins = torch.arange(" << bins << ").unsqueeze(0)\n"
    << "    w = p * ((bins - best).abs() <= 1).to(p.dtype)\n"
    << "    return (w * centres).sum(1) / w.sum(1)\n";
  return s.str();
}

// steer(image, flight, previous): the command decoded (by `decode`, a method's name) from the
// probabilities weighed by exp(-continuity (command - previous)^2): of a left and a right mode
// about as probable, the one on the side the vehicle is already flying, so that it does not switch
// sides from frame to frame; a mode far more probable still wins.
std::string steer_source(const NetworkSpec& spec, const std::string& decode) {
  std::ostringstream s;
  s.precision(17);
  s << "def steer(self, image: Tensor, flight: Tensor, previous: Tensor) -> Tensor:\n"
    << "    centres = torch.linspace(-1.0, 1.0, " << spec.bins << ").unsqueeze(0)\n"
    << "    near = torch.exp(-" << spec.continuity << " * (centres - previous.unsqueeze(1)) ** 2)\n"
    << "    return " << decode << "(self.probabilities(image, flight) * near)\n";
  return s.str();
}

// The network in TorchScript: the stem, three residual blocks, the head. A regression network's
// forward() is the command; a network on bins has logits() (N x bins), probabilities() (their
// softmax), decode() and forward(), their decoded command, and with continuity steer().
std::string forward_source(const NetworkSpec& spec) {
  std::ostringstream s;
  s << "def " << (spec.bins > 0 ? "logits" : "forward")
    << "(self, image: Tensor, flight: Tensor) -> Tensor:\n"
       "    x = (image - self.pixel_mean) / self.pixel_scale\n"
       "    x = torch.conv2d(x, self.stem_w, self.stem_b, [2, 2], [2, 2])\n"
       "    x = torch.max_pool2d(x, [3, 3], [2, 2], [1, 1])\n";
  for (int b = 1; b <= 3; ++b) {
    const std::string p = "self.b" + std::to_string(b) + "_";
    s << "    y = torch.conv2d(torch.relu(x), " << p << "w1, " << p << "b1, [2, 2], [1, 1])\n"
      << "    y = torch.conv2d(torch.relu(y), " << p << "w2, " << p << "b2, [1, 1], [1, 1])\n"
      << "    x = torch.conv2d(x, " << p << "ws, " << p << "bs, [2, 2], [0, 0]) + y\n";
  }
  s << "    x = torch.flatten(torch.relu(x), 1)\n"
       "    f = (flight - self.flight_mean) / self.flight_scale\n"
       "    h = torch.relu(torch.matmul(torch.cat([x, f], 1), self.fc1_w.t()) + self.fc1_b)\n";
  if (spec.bins == 0) {
    s << "    return (torch.matmul(h, self.fc2_w.t()) + self.fc2_b).squeeze(1)\n";
    return s.str();
  }
  s << "    return torch.matmul(h, self.fc2_w.t()) + self.fc2_b\n\n"
    << "def probabilities(self, image: Tensor, flight: Tensor) -> Tensor:\n"
    << "    return torch.softmax(self.logits(image, flight), 1)\n\n"
    << "def forward(self, image: Tensor, flight: Tensor) -> Tensor:\n"
    << "    return self.decode(self.probabilities(image, flight))\n\n"
    << decode_source(spec.bins);
  if (spec.continuity > 0.0) s << "\n" << steer_source(spec, "self.decode");
  return s.str();
}

torch::Tensor tensor_of(const std::vector<float>& values, std::vector<std::int64_t> shape) {
  return torch::from_blob(const_cast<float*>(values.data()), shape, torch::kFloat32).clone();
}

// He-normal weights of `shape` (fan-in = all but the first dimension), times `gain`.
torch::Tensor weights(Rng& rng, std::vector<std::int64_t> shape, double gain) {
  std::int64_t n = 1, fan_in = 1;
  for (std::size_t i = 0; i < shape.size(); ++i) {
    n *= shape[i];
    if (i > 0) fan_in *= shape[i];
  }
  const double sd = gain * std::sqrt(2.0 / static_cast<double>(fan_in));
  std::vector<float> v(static_cast<std::size_t>(n));
  for (float& x : v) x = static_cast<float>(rng.normal(0.0, sd));
  return tensor_of(v, std::move(shape));
}

void add_parameter(torch::jit::Module& m, const std::string& name, torch::Tensor t) {
  m.register_parameter(name, t.requires_grad_(true), false);
}

void add_constant(torch::jit::Module& m, const std::string& name, const std::vector<float>& v,
                  std::vector<std::int64_t> shape) {
  m.register_buffer(name, tensor_of(v, std::move(shape)));
}

int positive_int(const nlohmann::json& j, const char* key, const std::string& path) {
  if (!j.contains(key) || !j.at(key).is_number_integer() || j.at(key).get<int>() <= 0)
    throw Error(path + ": the header's \"" + key +
                "\" is missing or not a positive integer; the file is not a forestpilot-cnn "
                "policy of this version, train it again");
  return j.at(key).get<int>();
}

// The spec a header states (NetworkSpec::from_header without its catch of JSON errors).
NetworkSpec spec_of_header(const nlohmann::json& header, const FeatureLayout& layout,
                           const std::string& path) {
  if (!header.contains("input") || !header.at("input").is_object() ||
      !header.contains("architecture") || !header.at("architecture").is_object())
    throw Error(path + ": the header lacks \"input\" or \"architecture\"; train it again");
  const nlohmann::json& in = header.at("input");
  const nlohmann::json& arch = header.at("architecture");
  if (arch.value("name", std::string()) != kArchitecture)
    throw Error(path + ": architecture '" + arch.value("name", std::string()) +
                "' is not one this forestpilot builds (" + kArchitecture + ")");
  NetworkSpec s;
  s.width = positive_int(in, "width", path);
  s.height = positive_int(in, "height", path);
  s.channels = positive_int(in, "channels", path);
  if (s.channels != 1 && s.channels != 3)
    throw Error(path + ": the input has " + std::to_string(s.channels) +
                " channels; a forestpilot-cnn policy takes 1 (grey) or 3 (BGR)");
  s.frames = in.contains("frames") ? positive_int(in, "frames", path) : 1;
  if (s.frames > 2)
    throw Error(
        path + ": the input stacks " + std::to_string(s.frames) +
        " frames; a forestpilot-cnn policy reads 1 (the frame) or 2 (and the previous one)");
  s.base = positive_int(arch, "base", path);
  s.hidden = positive_int(arch, "hidden", path);
  s.members = arch.contains("members") ? positive_int(arch, "members", path) : 1;
  s.bins = arch.contains("bins") && arch.at("bins") != 0 ? positive_int(arch, "bins", path) : 0;
  if (s.bins == 1 || s.bins == 2)
    throw Error(path + ": the architecture's " + std::to_string(s.bins) +
                " bins cannot hold a command; a forestpilot-cnn policy has 0 (regression) or at "
                "least 3");
  if (arch.contains("continuity")) {
    const nlohmann::json& c = arch.at("continuity");
    if (!c.is_number() || !(c.get<double>() >= 0.0) || !std::isfinite(c.get<double>()))
      throw Error(path +
                  ": the architecture's \"continuity\" is not a number >= 0; train it again");
    s.continuity = c.get<double>();
    if (s.continuity > 0.0 && s.bins == 0)
      throw Error(path +
                  ": the architecture has continuity without bins; a regressed command has "
                  "no probabilities to weigh, train it again");
  }
  if (arch.contains("mirrored")) {
    if (!arch.at("mirrored").is_boolean())
      throw Error(path + ": the architecture's \"mirrored\" is not true or false; train it again");
    s.mirrored = arch.at("mirrored").get<bool>();
  }
  std::vector<std::string> groups;
  if (in.contains("flight_groups")) {
    if (!in.at("flight_groups").is_array())
      throw Error(path + ": the input's \"flight_groups\" is not a list of group names");
    for (const auto& g : in.at("flight_groups")) {
      if (!g.is_string()) throw Error(path + ": a flight group is not a name");
      groups.push_back(g.get<std::string>());
    }
  }
  try {
    s.read_flight_groups(layout, groups);
    s.read_previous_command(layout);
  } catch (const Error& e) {
    throw Error(path + ": " + e.what());
  }
  return s;
}

}  // namespace

void NetworkSpec::read_flight_groups(const FeatureLayout& layout,
                                     const std::vector<std::string>& groups) {
  flight_groups = groups;
  flight_offsets.clear();
  for (const auto& name : groups) {
    const int g = layout.find_group(name);
    if (g < 0 || layout.groups()[static_cast<std::size_t>(g)].per_window)
      throw Error("the network reads the flight group '" + name + "', which the feature layout '" +
                  layout.describe() +
                  "' lacks; train with it or with {\"flight_features\": false}");
    const int at = layout.offset(g), size = layout.group_total(g);
    for (int i = 0; i < size; ++i) flight_offsets.push_back(at + i);
  }
}

void NetworkSpec::read_previous_command(const FeatureLayout& layout) {
  previous_offset = -1;
  if (continuity <= 0.0) return;
  const int g = layout.find_group("command_history");
  if (g < 0 || layout.groups()[static_cast<std::size_t>(g)].per_window)
    throw Error(
        "continuity weighs the commands by the previous one, the flight group "
        "'command_history', which the feature layout '" +
        layout.describe() + "' lacks; train without continuity");
  previous_offset = layout.offset(g);
}

nlohmann::json NetworkSpec::input_json() const {
  return {{"width", width},
          {"height", height},
          {"channels", channels},
          {"frames", frames},
          {"resize", "area"},
          {"pixels", channels == 1 ? "grey 0-255" : "BGR 0-255"},
          {"flight_groups", flight_groups}};
}

nlohmann::json NetworkSpec::architecture_json() const {
  return {{"name", kArchitecture}, {"base", base}, {"hidden", hidden},        {"members", members},
          {"mirrored", mirrored},  {"bins", bins}, {"continuity", continuity}};
}

NetworkSpec NetworkSpec::from_header(const nlohmann::json& header, const FeatureLayout& layout,
                                     const std::string& path) {
  try {
    return spec_of_header(header, layout, path);
  } catch (const nlohmann::json::exception& e) {
    throw Error(path + ": malformed input or architecture in the header (" + e.what() +
                "); train the policy again");
  }
}

namespace {

void resize_for_network(const cv::Mat& bgr, const NetworkSpec& spec, cv::Mat& out) {
  cv::Mat colour;
  if (spec.channels == 1 && bgr.channels() == 3)
    cv::cvtColor(bgr, colour, cv::COLOR_BGR2GRAY);
  else if (spec.channels == 3 && bgr.channels() == 1)
    cv::cvtColor(bgr, colour, cv::COLOR_GRAY2BGR);
  else
    colour = bgr;
  cv::resize(colour, out, cv::Size(spec.width, spec.height), 0, 0, cv::INTER_AREA);
}

}  // namespace

void network_image(const cv::Mat& frame, const cv::Mat& previous, const NetworkSpec& spec,
                   cv::Mat& out) {
  if (spec.frames == 1) {
    resize_for_network(frame, spec, out);
    return;
  }
  cv::Mat both[2];
  resize_for_network(frame, spec, both[0]);
  resize_for_network(previous.empty() ? frame : previous, spec, both[1]);
  cv::merge(both, 2, out);
}

void flight_inputs(const NetworkSpec& spec, std::span<const float> features, float* out) {
  for (std::size_t i = 0; i < spec.flight_offsets.size(); ++i) {
    const auto at = static_cast<std::size_t>(spec.flight_offsets[i]);
    out[i] = at < features.size() ? features[at] : 0.0f;
  }
}

torch::jit::Module make_network(const NetworkSpec& spec, Rng& rng,
                                const std::vector<float>& pixel_mean,
                                const std::vector<float>& pixel_scale,
                                const std::vector<float>& flight_mean,
                                const std::vector<float>& flight_scale) {
  torch::jit::Module m("ForestpilotCnn");
  const std::int64_t c = spec.input_channels(), f = spec.flight_inputs();
  // what it takes, in the module itself: a loader checks the header against it
  m.register_attribute("input_shape", c10::ListType::ofInts(),
                       std::vector<std::int64_t>{c, spec.height, spec.width, f});
  add_constant(m, "pixel_mean", pixel_mean, {1, c, 1, 1});
  add_constant(m, "pixel_scale", pixel_scale, {1, c, 1, 1});
  add_constant(m, "flight_mean", flight_mean, {1, f});
  add_constant(m, "flight_scale", flight_scale, {1, f});
  const std::int64_t w = spec.base;
  add_parameter(m, "stem_w", weights(rng, {w, c, 5, 5}, 1.0));
  add_parameter(m, "stem_b", torch::zeros({w}));
  const std::int64_t widths[4] = {w, w, 2 * w, 4 * w};
  for (int b = 1; b <= 3; ++b) {
    // "b1_w1": block 1's first convolution (std::string::append: GCC 12 warns falsely on +)
    auto name = [b](const char* what) {
      return std::string("b").append(std::to_string(b)).append("_").append(what);
    };
    const std::int64_t in = widths[b - 1], out = widths[b];
    add_parameter(m, name("w1"), weights(rng, {out, in, 3, 3}, 1.0));
    add_parameter(m, name("b1"), torch::zeros({out}));
    add_parameter(m, name("w2"), weights(rng, {out, out, 3, 3}, 0.1));
    add_parameter(m, name("b2"), torch::zeros({out}));
    add_parameter(m, name("ws"), weights(rng, {out, in, 1, 1}, 1.0));
    add_parameter(m, name("bs"), torch::zeros({out}));
  }
  int h = spec.height, wd = spec.width;
  for (int i = 0; i < 5; ++i) {
    h = halved(h);
    wd = halved(wd);
  }
  const std::int64_t flat = widths[3] * h * wd;
  add_parameter(m, "fc1_w", weights(rng, {spec.hidden, flat + f}, 1.0));
  add_parameter(m, "fc1_b", torch::zeros({spec.hidden}));
  const std::int64_t outputs = spec.bins > 0 ? spec.bins : 1;
  add_parameter(m, "fc2_w", weights(rng, {outputs, spec.hidden}, 0.05));
  add_parameter(m, "fc2_b", torch::zeros({outputs}));
  m.define(forward_source(spec));
  return m;
}

torch::jit::Module make_ensemble(const NetworkSpec& spec, std::vector<torch::jit::Module> members) {
  if (members.empty()) throw Error("an ensemble needs at least one trained network");
  if (members.size() == 1 && !spec.mirrored) return members.front();
  torch::jit::Module m("ForestpilotEnsemble");
  m.register_attribute("input_shape", c10::ListType::ofInts(), input_shape_of(members.front()));
  // the mirrored frames ride in the same batch, after the frames. A regression network averages
  // the members' commands (the mirrored ones negated); a network on bins averages their
  // probabilities (the mirrored ones reversed along the bins) and decodes the mean, so that the
  // mean of a left and a right mode is not straight ahead
  const bool bins = spec.bins > 0;
  std::ostringstream s;
  s << "def " << (bins ? "probabilities" : "forward")
    << "(self, image: Tensor, flight: Tensor) -> Tensor:\n";
  if (spec.mirrored)
    s << "    n = image.size(0)\n"
         "    image = torch.cat([image, torch.flip(image, [3])], 0)\n"
         "    flight = torch.cat([flight, -flight], 0)\n";
  for (std::size_t k = 0; k < members.size(); ++k) {
    const std::string name = std::string("m").append(std::to_string(k));
    m.register_module(name, members[k]);
    s << (k == 0 ? "    u = " : "    u = u + ") << "self." << name
      << (bins ? ".probabilities(image, flight)\n" : ".forward(image, flight)\n");
  }
  if (spec.mirrored)
    s << (bins ? "    u = u[:n] + torch.flip(u[n:], [1])\n" : "    u = u[:n] - u[n:]\n");
  const std::size_t count = members.size() * (spec.mirrored ? 2 : 1);
  s << "    return u / " << count << ".0\n";
  if (bins) {  // the members decode alike
    s << "\ndef forward(self, image: Tensor, flight: Tensor) -> Tensor:\n"
         "    return self.m0.decode(self.probabilities(image, flight))\n";
    if (spec.continuity > 0.0) s << "\n" << steer_source(spec, "self.m0.decode");
  }
  m.define(s.str());
  return m;
}

std::vector<std::int64_t> input_shape_of(const torch::jit::Module& module) {
  if (!module.hasattr("input_shape")) return {};
  return module.attr("input_shape").toIntVector();
}

std::vector<torch::Tensor> parameters_of(const torch::jit::Module& module) {
  std::vector<torch::Tensor> out;
  for (const auto& p : module.parameters()) out.push_back(p);
  return out;
}

std::string digest_of(const torch::jit::Module& module) {
  std::uint64_t h = 1469598103934665603ull;
  auto add = [&h](const torch::Tensor& t) {
    const torch::Tensor c = t.detach().contiguous();
    const auto* bytes = static_cast<const unsigned char*>(c.data_ptr());
    for (std::size_t i = 0; i < c.nbytes(); ++i) h = (h ^ bytes[i]) * 1099511628211ull;
  };
  for (const auto& p : module.parameters()) add(p);
  for (const auto& b : module.buffers()) add(b);
  char hex[17];
  std::snprintf(hex, sizeof hex, "%016llx", static_cast<unsigned long long>(h));
  return hex;
}

torch::Tensor run_network(torch::jit::Module& module, const torch::Tensor& image,
                          const torch::Tensor& flight) {
  // TorchScript's graph optimizer off on this thread for this call (the setting is per thread):
  // the same arithmetic on every call and every thread, and the caller's own setting untouched
  const torch::jit::GraphOptimizerEnabledGuard plain(false);
  return module.forward({image, flight}).toTensor();
}

torch::Tensor run_logits(torch::jit::Module& module, const torch::Tensor& image,
                         const torch::Tensor& flight) {
  const torch::jit::GraphOptimizerEnabledGuard plain(false);  // as run_network
  return module.get_method("logits")({image, flight}).toTensor();
}

torch::Tensor run_command(torch::jit::Module& module, const NetworkSpec& spec,
                          const torch::Tensor& image, const torch::Tensor& flight, float previous) {
  if (spec.continuity <= 0.0) return run_network(module, image, flight);
  const torch::jit::GraphOptimizerEnabledGuard plain(false);  // as run_network
  const torch::Tensor previous_commands = torch::full({image.size(0)}, previous, torch::kFloat32);
  return module.get_method("steer")({image, flight, previous_commands}).toTensor();
}

torch::Tensor image_tensor(const std::vector<cv::Mat>& images, int channels) {
  const int n = static_cast<int>(images.size());
  const int h = images.front().rows, w = images.front().cols;
  torch::Tensor t = torch::empty({n, channels, h, w}, torch::kFloat32);
  const std::size_t size = static_cast<std::size_t>(h) * static_cast<std::size_t>(w) *
                           static_cast<std::size_t>(channels);
  for (int i = 0; i < n; ++i)
    to_chw(images[static_cast<std::size_t>(i)], channels,
           t.data_ptr<float>() + static_cast<std::size_t>(i) * size);
  return t;
}

void to_chw(const cv::Mat& image, int channels, float* out) {
  const int h = image.rows, w = image.cols;
  const std::size_t plane = static_cast<std::size_t>(h) * static_cast<std::size_t>(w);
  for (int y = 0; y < h; ++y) {
    const unsigned char* row = image.ptr<unsigned char>(y);
    for (int x = 0; x < w; ++x)
      for (int k = 0; k < channels; ++k)
        out[static_cast<std::size_t>(k) * plane + static_cast<std::size_t>(y * w + x)] =
            static_cast<float>(row[x * channels + k]);
  }
}

TorchThreads::TorchThreads(int threads) : previous_(at::get_num_threads()) {
  if (threads != previous_) at::set_num_threads(threads);
}

TorchThreads::~TorchThreads() {
  if (at::get_num_threads() != previous_) at::set_num_threads(previous_);
}

}  // namespace forestpilot::deep
