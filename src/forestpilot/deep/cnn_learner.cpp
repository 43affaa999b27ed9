#include <torch/optim/adam.h>
#include <torch/script.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <limits>
#include <mutex>
#include <numeric>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "forestpilot/core/error.hpp"
#include "forestpilot/core/stopwatch.hpp"
#include "forestpilot/core/types.hpp"
#include "forestpilot/deep/cnn.hpp"
#include "forestpilot/deep/network.hpp"
#include "forestpilot/learning/linear_model.hpp"

namespace forestpilot {
namespace {

std::string number_text(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.4g", v);
  return buf;
}

// The labelled frames as the network sees them, decoded and resized once.
struct Frames {
  int channels = 1, height = 0, width = 0, flight_inputs = 0;  // channels: of the network's input
  int frames = 1;                     // stacked in the channels: the frame, then the previous one
  std::vector<unsigned char> pixels;  // per sample: height x width x channels
  std::vector<float> flight;          // per sample: flight_inputs values
  std::vector<float> label;
  std::vector<std::int64_t> train, heldout;  // sample indices

  std::size_t image_size() const {
    return static_cast<std::size_t>(channels) * static_cast<std::size_t>(height) *
           static_cast<std::size_t>(width);
  }
  std::int64_t size() const { return static_cast<std::int64_t>(label.size()); }
  cv::Mat image(std::int64_t i) const {  // a view, no copy
    return cv::Mat(height, width, CV_8UC(channels),
                   const_cast<unsigned char*>(pixels.data()) + image_size() * std::size_t(i));
  }
};

Frames read_frames(const Dataset& data, const deep::NetworkSpec& spec, const HeldoutSplit& split,
                   std::int64_t total, const ProgressFn& progress) {
  Frames f;
  f.channels = spec.input_channels();
  f.frames = spec.frames;
  f.height = spec.height;
  f.width = spec.width;
  f.flight_inputs = spec.flight_inputs();
  f.pixels.reserve(f.image_size() * static_cast<std::size_t>(total));
  f.flight.reserve(static_cast<std::size_t>(f.flight_inputs * total));
  f.label.reserve(static_cast<std::size_t>(total));
  const std::optional<CameraSpec> camera = data.camera();
  std::vector<std::int64_t> seen(data.flights().size(), 0);
  cv::Mat small;
  data.for_each_frame(
      [&](int flight, std::span<const float> features, double label, const cv::Mat& frame,
          const cv::Mat& previous) {
        if (camera && (frame.cols != camera->width || frame.rows != camera->height))
          throw Error(data.sources().front() + ": a stored frame is " + std::to_string(frame.cols) +
                      "x" + std::to_string(frame.rows) + ", the recording's camera " +
                      camera->str() + "; record the frames at the camera's size");
        if (!previous.empty() && previous.size() != frame.size())
          throw Error(data.sources().front() +
                      ": a stored frame and the one before it differ in size; record the frames "
                      "at the camera's size");
        deep::network_image(frame, previous, spec, small);
        f.pixels.insert(f.pixels.end(), small.data, small.data + f.image_size());
        const std::size_t at = f.flight.size();
        f.flight.resize(at + static_cast<std::size_t>(f.flight_inputs));
        deep::flight_inputs(spec, features, f.flight.data() + at);
        const std::int64_t index = f.size();
        f.label.push_back(static_cast<float>(label));
        const auto fi = static_cast<std::size_t>(flight);
        (split.heldout(flight, seen[fi]++) ? f.heldout : f.train).push_back(index);
        if (progress && (index + 1) % 5000 == 0)
          progress("decoded " + std::to_string(index + 1) + " of " + std::to_string(total) +
                   " frames");
      },
      spec.frames > 1);
  return f;
}

// Per-channel mean and deviation of the training frames' pixels, and per input of their flight
// features (a constant input gets deviation 1).
struct Normalization {
  std::vector<float> pixel_mean, pixel_scale, flight_mean, flight_scale;
};

Normalization normalization_of(const Frames& f) {
  Normalization n;
  const std::vector<std::int64_t>& rows = f.train.empty() ? f.heldout : f.train;
  std::vector<double> s(static_cast<std::size_t>(f.channels)), ss(s.size());
  const std::size_t pixels = static_cast<std::size_t>(f.height) * f.width;
  for (std::int64_t i : rows) {
    const unsigned char* p = f.pixels.data() + f.image_size() * static_cast<std::size_t>(i);
    for (std::size_t k = 0; k < pixels * s.size(); ++k) {
      const double v = p[k];
      s[k % s.size()] += v;
      ss[k % s.size()] += v * v;
    }
  }
  const double np = static_cast<double>(rows.size() * pixels);
  auto finish = [](double sum, double sum2, double count, std::vector<float>& mean,
                   std::vector<float>& scale) {
    const double m = count > 0 ? sum / count : 0.0;
    const double var = count > 0 ? std::max(0.0, sum2 / count - m * m) : 0.0;
    mean.push_back(static_cast<float>(m));
    scale.push_back(static_cast<float>(var > 1e-12 ? std::sqrt(var) : 1.0));
  };
  for (std::size_t k = 0; k < s.size(); ++k) finish(s[k], ss[k], np, n.pixel_mean, n.pixel_scale);
  for (int j = 0; j < f.flight_inputs; ++j) {
    double fs = 0.0, fss = 0.0;
    for (std::int64_t i : rows) {
      const double v = f.flight[static_cast<std::size_t>(i * f.flight_inputs + j)];
      fs += v;
      fss += v * v;
    }
    finish(fs, fss, static_cast<double>(rows.size()), n.flight_mean, n.flight_scale);
  }
  return n;
}

// Each of the `frames` frames stacked in `image`'s channels through JPEG at `quality`.
void jpeg_round_trip(cv::Mat& image, int frames, int quality) {
  const int per_frame = image.channels() / frames;
  std::vector<cv::Mat> planes, out;
  cv::split(image, planes);
  for (int k = 0; k < frames; ++k) {
    cv::Mat one, back;
    cv::merge(&planes[static_cast<std::size_t>(k * per_frame)], static_cast<std::size_t>(per_frame),
              one);
    std::vector<unsigned char> buf;
    cv::imencode(".jpg", one, buf, {cv::IMWRITE_JPEG_QUALITY, quality});
    back = cv::imdecode(buf, per_frame == 1 ? cv::IMREAD_GRAYSCALE : cv::IMREAD_COLOR);
    out.push_back(back);
  }
  cv::merge(out, image);
}

// One augmented training sample (options' augmentation), written into the batch's slots.
void augment(const Frames& f, std::int64_t i, const CnnOptions& o, Rng& rng, cv::Mat& image,
             float* flight, float& label) {
  f.image(i).copyTo(image);
  std::copy_n(f.flight.data() + i * f.flight_inputs, f.flight_inputs, flight);
  label = f.label[static_cast<std::size_t>(i)];
  if (rng.bernoulli(o.jpeg)) jpeg_round_trip(image, f.frames, 30 + static_cast<int>(rng.below(61)));
  if (rng.bernoulli(o.blur)) cv::GaussianBlur(image, image, cv::Size(0, 0), rng.uniform(0.5, 1.5));
  if (rng.bernoulli(o.mirror)) {
    cv::flip(image, image, 1);
    label = -label;
    for (int j = 0; j < f.flight_inputs; ++j) flight[j] = -flight[j];
  }
  const double gain = rng.uniform(1.0 - o.contrast, 1.0 + o.contrast);
  const double light = rng.uniform(-o.brightness, o.brightness) * 255.0;
  if (gain != 1.0 || light != 0.0) {
    const double mean = cv::mean(image.reshape(1))[0];
    image.convertTo(image, -1, gain, (1.0 - gain) * mean + light);
  }
}

struct Batch {
  torch::Tensor image, flight, label;
};

// Rows [first, last) of `rows`: augmented (training) or as recorded.
Batch make_batch(const Frames& f, const std::vector<std::int64_t>& rows, std::size_t first,
                 std::size_t last, const CnnOptions* augmentation, Rng& rng) {
  const auto n = static_cast<std::int64_t>(last - first);
  std::vector<cv::Mat> images(static_cast<std::size_t>(n));
  Batch b;
  b.flight = torch::empty({n, f.flight_inputs}, torch::kFloat32);
  b.label = torch::empty({n}, torch::kFloat32);
  float* flight = b.flight.data_ptr<float>();
  float* label = b.label.data_ptr<float>();
  for (std::int64_t k = 0; k < n; ++k) {
    const std::int64_t i = rows[first + static_cast<std::size_t>(k)];
    const auto slot = static_cast<std::size_t>(k);
    if (augmentation) {
      augment(f, i, *augmentation, rng, images[slot], flight + k * f.flight_inputs, label[k]);
    } else {
      images[slot] = f.image(i);
      std::copy_n(f.flight.data() + i * f.flight_inputs, f.flight_inputs,
                  flight + k * f.flight_inputs);
      label[k] = f.label[static_cast<std::size_t>(i)];
    }
  }
  b.image = deep::image_tensor(images, f.channels);
  return b;
}

// Mean squared error of the clipped commands on `rows`, as recorded; with a strong_weight, each
// weighed as the training loss weighs it.
double mse_on(torch::jit::Module& net, const Frames& f, const std::vector<std::int64_t>& rows,
              double strong_weight = 0.0) {
  if (rows.empty()) return std::numeric_limits<double>::quiet_NaN();
  torch::NoGradGuard no_grad;
  Rng unused(0);
  double sse = 0.0, weights = 0.0;
  for (std::size_t first = 0; first < rows.size(); first += 256) {
    const std::size_t last = std::min(rows.size(), first + 256);
    const Batch b = make_batch(f, rows, first, last, nullptr, unused);
    const torch::Tensor u = deep::run_network(net, b.image, b.flight).clamp(-1.0, 1.0);
    const torch::Tensor w = 1.0 + strong_weight * b.label.abs();
    sse += (w * (u - b.label).pow(2)).sum().item<double>();
    weights += w.sum().item<double>();
  }
  return sse / weights;
}

void shuffle(std::vector<std::int64_t>& rows, Rng& rng) {
  for (std::size_t i = rows.size(); i > 1; --i)
    std::swap(rows[i - 1], rows[static_cast<std::size_t>(rng.below(i))]);
}

// Per sample: the cross-entropy of the logits against the label's two nearest of `bins` commands
// evenly spaced in [-1, 1], each weighed by its nearness (a label between two bins is a mix of
// both, so the bins keep their order and the decoded command can fall between them).
torch::Tensor bin_cross_entropy(const torch::Tensor& logits, const torch::Tensor& label, int bins) {
  const torch::Tensor at = (label.clamp(-1.0, 1.0) + 1.0) * (0.5 * (bins - 1));
  const torch::Tensor below = at.floor().clamp_max(bins - 2);
  const torch::Tensor share_above = (at - below).unsqueeze(1);
  const torch::Tensor log_p = torch::log_softmax(logits, 1);
  const torch::Tensor lo = below.to(torch::kLong).unsqueeze(1);
  const torch::Tensor nll =
      -((1.0 - share_above) * log_p.gather(1, lo) + share_above * log_p.gather(1, lo + 1));
  return nll.squeeze(1);
}

// The training loss of a batch: the squared error of the command (regression) or the bins'
// cross-entropy, each sample weighed 1 + strong_weight |label| (the plain mean at 0), so that the
// strong commands before a trunk can count more than the calm ones between trunks.
torch::Tensor training_loss(torch::jit::Module& net, const Batch& b, int bins,
                            double strong_weight) {
  const torch::Tensor per_sample =
      bins > 0 ? bin_cross_entropy(deep::run_logits(net, b.image, b.flight), b.label, bins)
               : (deep::run_network(net, b.image, b.flight) - b.label).pow(2);
  if (strong_weight == 0.0) return per_sample.mean();
  const torch::Tensor weight = 1.0 + strong_weight * b.label.abs();
  return (weight * per_sample).sum() / weight.sum();
}

// One trained member of the policy's network.
struct Trained {
  torch::jit::Module net;
  int epochs_run = 0, best_epoch = 0;
  double heldout_mse = std::numeric_limits<double>::quiet_NaN();
  nlohmann::json curve = nlohmann::json::array();  // per epoch: [epoch, loss, held-out MSE]

  nlohmann::json to_json() const {
    return {
        {"run", epochs_run},
        {"best", best_epoch},
        {"heldout_mse", std::isnan(heldout_mse) ? nlohmann::json() : nlohmann::json(heldout_mse)},
        {"curve", curve}};
  }
};

// Member `member` (0-based) of the network: its initial weights, order and augmentation are the
// draws of `member` under the options' seed (member 0's are the seed's own).
Trained train_network(const Frames& f, const deep::NetworkSpec& spec, const CnnOptions& o,
                      int member, const ProgressFn& progress) {
  const auto index = static_cast<std::uint64_t>(member);
  Rng init(o.seed, "cnn-weights", index);
  const Normalization n = normalization_of(f);
  Trained t;
  t.net =
      deep::make_network(spec, init, n.pixel_mean, n.pixel_scale, n.flight_mean, n.flight_scale);
  t.net.train();
  std::vector<torch::Tensor> params = deep::parameters_of(t.net);
  torch::optim::Adam adam(params,
                          torch::optim::AdamOptions(o.learning_rate).weight_decay(o.weight_decay));
  std::vector<torch::Tensor> best;
  double best_mse = std::numeric_limits<double>::infinity();
  std::vector<std::int64_t> order = f.train.empty() ? f.heldout : f.train;
  Rng rng(o.seed, "cnn-training", index);
  // "member 2/3: " (std::string::append: GCC 12 warns falsely on +)
  const std::string who = o.members > 1 ? std::string("member ")
                                              .append(std::to_string(member + 1))
                                              .append("/")
                                              .append(std::to_string(o.members))
                                              .append(": ")
                                        : std::string();
  for (int epoch = 1; epoch <= o.epochs; ++epoch) {
    const Stopwatch clock;
    shuffle(order, rng);
    double loss_sum = 0.0;
    for (std::size_t first = 0; first < order.size(); first += static_cast<std::size_t>(o.batch)) {
      const std::size_t last = std::min(order.size(), first + static_cast<std::size_t>(o.batch));
      const Batch b = make_batch(f, order, first, last, &o, rng);
      adam.zero_grad();
      const torch::Tensor loss = training_loss(t.net, b, spec.bins, o.strong_weight);
      loss.backward();
      adam.step();
      loss_sum += loss.item<double>() * static_cast<double>(last - first);
    }
    const double loss = loss_sum / static_cast<double>(order.size());
    const double heldout = mse_on(t.net, f, f.heldout, o.strong_weight);
    t.curve.push_back(
        {epoch, loss, std::isnan(heldout) ? nlohmann::json() : nlohmann::json(heldout)});
    t.epochs_run = epoch;
    const bool better = std::isnan(heldout) || heldout < best_mse;
    if (better) {
      best_mse = std::isnan(heldout) ? best_mse : heldout;
      t.best_epoch = epoch;
      torch::NoGradGuard no_grad;
      best.clear();
      for (const auto& p : params) best.push_back(p.detach().clone());
    }
    if (progress)
      progress(who + "epoch " + std::to_string(epoch) + "/" + std::to_string(o.epochs) +
               ": augmented training loss " + number_text(loss) + ", held-out MSE " +
               number_text(heldout) + (better ? " (best)" : "") + ", " +
               number_text(clock.elapsed()) + " s");
    if (!std::isnan(heldout) && o.patience > 0 && epoch - t.best_epoch >= o.patience) break;
  }
  {
    torch::NoGradGuard no_grad;
    for (std::size_t i = 0; i < params.size(); ++i) params[i].copy_(best[i]);
  }
  t.net.eval();
  t.heldout_mse = std::isfinite(best_mse) ? best_mse : std::numeric_limits<double>::quiet_NaN();
  return t;
}

nlohmann::json normalization_json(const torch::jit::Module& net) {
  nlohmann::json j = nlohmann::json::object();
  for (const auto& b : net.named_buffers()) {
    const torch::Tensor t = b.value.contiguous();
    j[b.name] = std::vector<float>(t.data_ptr<float>(), t.data_ptr<float>() + t.numel());
  }
  return j;
}

void save_network(torch::jit::Module& net, const nlohmann::json& header, const std::string& path) {
  // written beside the file, then renamed over it: a failed write leaves the old file
  const std::string partial = path + ".partial";
  try {
    torch::jit::ExtraFilesMap extra{{kCnnHeaderFile, header.dump(2)}};
    net.save(partial, extra);
  } catch (const c10::Error& e) {
    std::string what = e.what();
    what.resize(std::min(what.size(), what.find('\n')));
    throw Error(path + ": cannot write the policy file (" + what +
                "); check the directory exists and has room");
  }
  std::error_code ec;
  std::filesystem::rename(partial, path, ec);
  if (ec) throw Error(path + ": cannot write the policy file (" + ec.message() + ")");
}

}  // namespace

CnnOptions CnnOptions::from_json(const nlohmann::json& j) {
  CnnOptions o;
  const char* known =
      "width, height, colour, previous_frame, channels, flight_features, epochs, patience, batch, "
      "learning_rate, weight_decay, strong_weight, bins, continuity, members, mirror_average, "
      "mirror, brightness, contrast, blur, jpeg, seed, threads, heldout_fraction";
  read_learner_options("cnn", j, known, [&](const LearnerOption& v) {
    const std::string& key = v.key();
    if (key == "width")
      o.width = v.integer(16, 1024);
    else if (key == "height")
      o.height = v.integer(16, 1024);
    else if (key == "colour")
      o.colour = v.boolean();
    else if (key == "previous_frame")
      o.previous_frame = v.boolean();
    else if (key == "channels")
      o.channels = v.integer(1, 256);
    else if (key == "flight_features")
      o.flight_features = v.subset(kCnnFlightGroups);
    else if (key == "epochs")
      o.epochs = v.integer(1, 10000);
    else if (key == "patience")
      o.patience = v.integer(0, 10000);
    else if (key == "batch")
      o.batch = v.integer(1, 65536);
    else if (key == "learning_rate")
      o.learning_rate = v.number(1e-7, 1.0);
    else if (key == "weight_decay")
      o.weight_decay = v.number(0.0, 1.0);
    else if (key == "strong_weight")
      o.strong_weight = v.number(0.0, 100.0);
    else if (key == "bins")
      o.bins = v.integer_or_zero(3, 255);
    else if (key == "continuity")
      o.continuity = v.number(0.0, 100.0);
    else if (key == "members")
      o.members = v.integer(1, 16);
    else if (key == "mirror_average")
      o.mirror_average = v.boolean();
    else if (key == "mirror")
      o.mirror = v.number(0.0, 1.0);
    else if (key == "brightness")
      o.brightness = v.number(0.0, 1.0);
    else if (key == "contrast")
      o.contrast = v.number(0.0, 1.0);
    else if (key == "blur")
      o.blur = v.number(0.0, 1.0);
    else if (key == "jpeg")
      o.jpeg = v.number(0.0, 1.0);
    else if (key == "seed")
      o.seed = static_cast<std::uint64_t>(v.integer(0, 1 << 30));
    else if (key == "threads")
      o.threads = v.integer(1, 256);
    else if (key == "heldout_fraction")
      o.heldout_fraction = v.number(0.01, 0.5);
    else
      return false;
    return true;
  });
  if (o.continuity > 0.0 && o.bins == 0)
    throw Error(
        "cnn option continuity weighs the command bins, and bins is 0; set both, e.g. "
        "{\"bins\": 21, \"continuity\": 1}");
  return o;
}

nlohmann::json CnnOptions::to_json() const {
  return {{"width", width},
          {"height", height},
          {"colour", colour},
          {"previous_frame", previous_frame},
          {"channels", channels},
          {"flight_features", flight_features},
          {"epochs", epochs},
          {"patience", patience},
          {"batch", batch},
          {"learning_rate", learning_rate},
          {"weight_decay", weight_decay},
          {"strong_weight", strong_weight},
          {"bins", bins},
          {"continuity", continuity},
          {"members", members},
          {"mirror_average", mirror_average},
          {"mirror", mirror},
          {"brightness", brightness},
          {"contrast", contrast},
          {"blur", blur},
          {"jpeg", jpeg},
          {"seed", seed},
          {"threads", threads},
          {"heldout_fraction", heldout_fraction}};
}

CnnLearner::CnnLearner(CnnOptions options) : options_(std::move(options)) {
  register_deep_learning();  // so that load_policy() reads the files it writes
}

nlohmann::json CnnLearner::fingerprint() const {
  nlohmann::json j = options_.to_json();
  j["learner"] = name();
  return j;
}

FitSummary CnnLearner::fit(const Dataset& data, const std::string& policy_path,
                           const ProgressFn& progress, const Team& team) const {
  std::optional<FitSummary> leader_summary;
  if (team.leader()) {
    const CnnOptions& o = options_;
    const deep::TorchThreads threads(o.threads);
    const std::vector<FlightInfo> flights = data.flights();
    std::int64_t total = 0;
    for (const auto& f : flights) total += f.frames;
    if (total == 0) throw Error("the data hold no labelled frame; label the frames first");
    if (progress)
      progress(std::to_string(total) + " labelled frames in " + std::to_string(flights.size()) +
               " flight(s)");
    deep::NetworkSpec spec;
    spec.width = o.width;
    spec.height = o.height;
    spec.channels = o.colour ? 3 : 1;
    spec.frames = o.previous_frame ? 2 : 1;
    spec.base = o.channels;
    spec.members = o.members;
    spec.bins = o.bins;
    spec.continuity = o.continuity;
    spec.mirrored = o.mirror_average;
    spec.read_flight_groups(data.layout(), o.flight_features);
    spec.read_previous_command(data.layout());
    const HeldoutSplit split(flights, o.heldout_fraction, o.single_flight_blocks);
    const Frames frames = read_frames(data, spec, split, total, progress);
    if (frames.size() == 0) throw Error("the data hold no labelled frame; label the frames first");
    std::vector<Trained> members;
    std::vector<torch::jit::Module> nets;
    for (int k = 0; k < o.members; ++k) {
      members.push_back(train_network(frames, spec, o, k, progress));
      nets.push_back(members.back().net);
    }
    torch::jit::Module net = deep::make_ensemble(spec, nets);
    const double heldout_mse = mse_on(net, frames, frames.heldout);
    const double train_mse =
        mse_on(net, frames, frames.train.empty() ? frames.heldout : frames.train);
    nlohmann::json epochs = nlohmann::json::array();
    for (const Trained& m : members) epochs.push_back(m.to_json());
    const Trained& first = members.front();

    TrainingProvenance p;
    p.sources = data.sources();
    p.iterations = data.iterations();
    p.samples = frames.size();
    p.heldout_samples = static_cast<std::int64_t>(frames.heldout.size());
    p.flights = static_cast<int>(flights.size());
    p.heldout_flights = split.heldout_units();
    p.split_rule = split.rule();
    p.lambda_rule = "epochs: the best of " + std::to_string(first.epochs_run) +
                    " by held-out error (" + std::to_string(first.best_epoch) + ")" +
                    (o.members > 1 ? " for the first of " + std::to_string(o.members) + " members"
                                   : std::string());
    p.heldout_mse = heldout_mse;
    p.train_mse = train_mse;
    const std::optional<CameraSpec> camera = data.camera();
    const nlohmann::json header = {{"format", kCnnFormat},
                                   {"version", kCnnVersion},
                                   {"layout", data.layout().to_json()},
                                   {"camera", camera ? camera_to_json(*camera) : nlohmann::json()},
                                   {"input", spec.input_json()},
                                   {"architecture", spec.architecture_json()},
                                   {"normalization", normalization_json(first.net)},
                                   {"digest", deep::digest_of(net)},
                                   {"learner", o.to_json()},
                                   {"epochs", epochs},
                                   {"training", provenance_to_json(p)}};
    save_network(net, header, policy_path);

    FitSummary s;
    s.learner = name();
    s.policy_path = policy_path;
    s.samples = frames.size();
    s.heldout_mse = heldout_mse;
    s.train_mse = train_mse;
    s.details = {{"epochs", epochs}, {"split_rule", split.rule()}, {"options", o.to_json()}};
    s.brief = "cnn: " + spec.architecture_json().at("name").get<std::string>() + " on " +
              std::to_string(o.width) + "x" + std::to_string(o.height) +
              (o.colour ? " colour" : " grey") + " frames, " +
              (o.members > 1 ? std::to_string(o.members) + " members, " : std::string()) +
              (o.mirror_average ? "mirror-averaged, " : "") +
              (o.bins > 0 ? std::to_string(o.bins) + " bins, " : std::string()) + "epoch " +
              std::to_string(first.best_epoch) + " of " + std::to_string(first.epochs_run) +
              " on " + std::to_string(frames.size()) + " samples; held-out MSE " +
              number_text(heldout_mse) + ", training MSE " + number_text(train_mse);
    leader_summary = std::move(s);
  }
  return broadcast_fit_summary(team, leader_summary ? &*leader_summary : nullptr);
}

void register_deep_learning() {
  static std::once_flag once;
  std::call_once(once, [] {
    deep::register_cnn_format();
    register_learner("cnn", [](const nlohmann::json& options) -> std::unique_ptr<Learner> {
      return std::make_unique<CnnLearner>(CnnOptions::from_json(options));
    });
  });
}

}  // namespace forestpilot
