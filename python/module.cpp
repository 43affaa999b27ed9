// forestpilot's Python module (pybind11): `import forestpilot` (docs/python.md).
//
// The same library as the command line, so the same inputs give the same numbers:
//   FeatureExtractor   camera frames (numpy, HxWx3 uint8 BGR, not copied) -> visual features
//   load_policy        a policy file -> predict(features)
//   train              grouped ridge regression on recordings -> a policy file
//   SimEnv             the simulator, one control step per step(action), in the Gymnasium shape
//   Recording          a recording's frames as numpy arrays, one segment at a time
// The GIL is released while frames are rendered, features extracted, models trained and
// recordings read; each object then holds its own mutex (taken after the GIL is released, so the
// two never wait on each other), so Python threads may share an object. Errors a user can cause
// raise ValueError (wrong shapes and types, NaN actions) or RuntimeError (forestpilot::Error:
// missing files, wrong layouts), naming the fix.
//
// Layer: a front end like apps/ (it links every layer, and nothing links it).
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <cmath>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

#include "forestpilot/control/controller.hpp"
#include "forestpilot/core/error.hpp"
#include "forestpilot/core/version.hpp"
#include "forestpilot/dagger/dagger.hpp"
#include "forestpilot/dagger/rollout.hpp"
#include "forestpilot/data/datasets.hpp"
#include "forestpilot/data/recording.hpp"
#include "forestpilot/deep/cnn.hpp"
#include "forestpilot/experts/expert_pilot.hpp"
#include "forestpilot/experts/expert_teacher.hpp"
#include "forestpilot/learning/policy.hpp"
#include "forestpilot/sim/sim_vehicle.hpp"
#include "forestpilot/sim/world.hpp"
#include "forestpilot/vision/feature_extractor.hpp"

namespace py = pybind11;
using namespace py::literals;

namespace forestpilot::python {
namespace {

// ------------------------------------------------------------------------------ numpy helpers

// A BGR frame as a cv::Mat over the numpy array's own memory (no copy). The caller keeps `array`
// alive while the Mat is used.
cv::Mat frame_view(const py::array& array, const char* what) {
  if (!py::isinstance<py::array_t<std::uint8_t>>(array) || array.ndim() != 3 || array.shape(2) != 3)
    throw py::value_error(std::string(what) +
                          " must be an HxWx3 uint8 array (BGR, as OpenCV gives); got dtype " +
                          py::str(array.dtype()).cast<std::string>() + " and " +
                          std::to_string(array.ndim()) + " dimensions");
  if (!(array.flags() & py::array::c_style))
    throw py::value_error(std::string(what) +
                          " must be C-contiguous (a crop or a view with strides is not): pass "
                          "numpy.ascontiguousarray(frame)");
  return cv::Mat(static_cast<int>(array.shape(0)), static_cast<int>(array.shape(1)), CV_8UC3,
                 const_cast<void*>(array.data()));
}

template <typename T>
py::array_t<T> to_numpy(const std::vector<T>& values) {
  py::array_t<T> out(static_cast<py::ssize_t>(values.size()));
  std::copy(values.begin(), values.end(), out.mutable_data());
  return out;
}

// A copy of a frame as an HxWxC uint8 array; None for an empty frame.
py::object frame_to_numpy(const cv::Mat& frame) {
  if (frame.empty()) return py::none();
  cv::Mat bgr = frame.isContinuous() ? frame : frame.clone();
  py::array_t<std::uint8_t> out({bgr.rows, bgr.cols, bgr.channels()});
  std::memcpy(out.mutable_data(), bgr.data, bgr.total() * bgr.elemSize());
  return out;
}

// A feature vector given from Python: float32 (float64 converted), 1-D, of `dim` values.
py::array_t<float, py::array::c_style | py::array::forcecast> feature_vector(const py::array& a,
                                                                             int dim,
                                                                             const char* what) {
  auto v = py::array_t<float, py::array::c_style | py::array::forcecast>::ensure(a);
  if (!v || v.ndim() != 1 || v.shape(0) != dim)
    throw py::value_error(std::string(what) + " must be a 1-D array of " + std::to_string(dim) +
                          " values (the policy's layout); got shape " +
                          py::str(a.attr("shape")).cast<std::string>());
  return v;
}

py::dict camera_dict(const CameraSpec& c) {
  return py::dict("width"_a = c.width, "height"_a = c.height, "rate_hz"_a = c.rate_hz,
                  "hfov_deg"_a = c.hfov_deg);
}

// ------------------------------------------------------------------------------ features

// The features of a window grid (nx, ny) and an optical flow method ("dis", "farneback", "tvl1").
FeatureOptions feature_options(std::pair<int, int> grid, const std::string& flow) {
  FeatureOptions o;
  o.grid_x = grid.first;
  o.grid_y = grid.second;
  o.flow_method = parse_flow_method(flow, "flow");
  if (const Validity v = o.is_valid(); !v) throw Error("grid: " + v.message());
  return o;
}

class PyFeatureExtractor {
 public:
  PyFeatureExtractor(std::pair<int, int> grid, const std::string& flow)
      : extractor_(std::make_unique<FeatureExtractor>(feature_options(grid, flow))) {}
  const FeatureLayout& layout() const { return extractor_->layout(); }
  py::array_t<float> compute(const py::array& frame) {
    const cv::Mat bgr = frame_view(frame, "frame");
    py::array_t<float> out(layout().visual_dim());
    const std::span<float> values(out.mutable_data(), static_cast<std::size_t>(out.size()));
    {
      py::gil_scoped_release release;
      std::lock_guard<std::mutex> lock(mutex_);
      extractor_->compute(bgr, values);
    }
    return out;
  }
  void reset() {
    py::gil_scoped_release release;
    std::lock_guard<std::mutex> lock(mutex_);
    extractor_->reset();
  }

 private:
  std::unique_ptr<FeatureExtractor> extractor_;
  std::mutex mutex_;  // the extractor is not thread-safe
};

// ------------------------------------------------------------------------------ policies

class PyPolicy {
 public:
  explicit PyPolicy(std::shared_ptr<const Policy> p) : policy_(std::move(p)) {}
  const FeatureLayout& layout() const { return policy_->info().layout; }
  // One command from a feature vector (and the frame, for a policy that sees it), or one per row
  // of a batch of feature vectors (policies on the features alone).
  py::object predict(const py::array& features, const std::optional<py::array>& frame,
                     const std::optional<py::array>& previous) const {
    const int dim = layout().dim();
    if (policy_->sees_frame() && !frame)
      throw py::value_error("a policy of format '" + policy_->info().format +
                            "' sees the camera frame: pass frame=HxWx3 uint8 BGR");
    if (features.ndim() == 2) {  // a batch: one command per row
      if (policy_->sees_frame())
        throw py::value_error("a policy that sees the frame takes one frame at a time");
      auto m = py::array_t<float, py::array::c_style | py::array::forcecast>::ensure(features);
      if (!m || m.shape(1) != dim)
        throw py::value_error("features must have " + std::to_string(dim) +
                              " columns (the policy's layout)");
      py::array_t<double> out(m.shape(0));
      const float* x = m.data();
      double* y = out.mutable_data();
      const auto rows = m.shape(0);
      {
        py::gil_scoped_release release;  // predict() is thread-safe (learning/policy.hpp)
        for (py::ssize_t i = 0; i < rows; ++i)
          y[i] = policy_->predict(
              {.features = std::span<const float>(x + i * dim, static_cast<std::size_t>(dim))});
      }
      return out;
    }
    const auto v = feature_vector(features, dim, "features");
    PolicyInput input{.features = std::span<const float>(v.data(), static_cast<std::size_t>(dim))};
    if (frame) input.frame = frame_view(*frame, "frame");
    if (previous) input.previous_frame = frame_view(*previous, "previous");
    return py::float_(policy_->predict(input));
  }
  // (contributions per feature, offset): they sum to the unclipped command.
  py::tuple contributions(const py::array& features) const {
    const FeatureAttribution* a = policy_->attribution();
    if (!a)
      throw py::value_error("a policy of format '" + policy_->info().format +
                            "' has no per-feature contributions");
    const int dim = layout().dim();
    const auto v = feature_vector(features, dim, "features");
    py::array_t<double> out(dim);
    a->contributions(std::span<const float>(v.data(), static_cast<std::size_t>(dim)),
                     std::span<double>(out.mutable_data(), static_cast<std::size_t>(dim)));
    return py::make_tuple(out, a->offset());
  }
  py::object camera() const {
    const auto& c = policy_->info().camera;
    return c ? py::object(camera_dict(*c)) : py::object(py::none());
  }
  const PolicyInfo& info() const { return policy_->info(); }
  const Policy& policy() const { return *policy_; }
  // A CNN policy's network input for one step: (image C x H x W float32, flight float32), what
  // the TorchScript module's forward() takes with a batch dimension added.
  py::tuple network_input(const py::array& features, const py::array& frame,
                          const std::optional<py::array>& previous) const {
    const auto* cnn = dynamic_cast<const CnnPolicy*>(policy_.get());
    if (!cnn)
      throw py::value_error("a policy of format '" + info().format +
                            "' has no network input (forestpilot-cnn policies do)");
    const auto v = feature_vector(features, layout().dim(), "features");
    const CnnInput in = cnn->network_input(
        {.frame = frame_view(frame, "frame"),
         .previous_frame = previous ? frame_view(*previous, "previous") : cv::Mat(),
         .features = std::span<const float>(v.data(), static_cast<std::size_t>(layout().dim()))});
    py::array_t<float> image({in.channels, in.height, in.width});
    std::copy(in.image.begin(), in.image.end(), image.mutable_data());
    py::array_t<float> flight(static_cast<py::ssize_t>(in.flight.size()));
    std::copy(in.flight.begin(), in.flight.end(), flight.mutable_data());
    return py::make_tuple(image, flight);
  }

 private:
  std::shared_ptr<const Policy> policy_;
};

// ------------------------------------------------------------------------------ the simulator

struct EnvOptions {
  std::string world = "park";
  double distance_m = 100.0;
  std::pair<int, int> grid{15, 7};
  std::string flow = "dis";
  bool expert = true;
  double collision_penalty = 10.0;
};

// One simulated flight driven one control step at a time: the flight `forestpilot fly --world W
// --seed S --distance D` flies (its start line, vehicle and expert seeds), with the spine's
// features (SpineFeatures, as fly() computes them) and the expert's command for each observation.
// Everything the flight holds is touched only under mutex_ with the GIL released; what a call
// returns is copied out there (a Snapshot) and turned into Python objects afterwards.
class SimEnv {
 public:
  explicit SimEnv(EnvOptions o) : options_(std::move(o)) {
    rollout_.features = feature_options(options_.grid, options_.flow);
    if (!(options_.distance_m > 0)) throw Error("distance_m must be positive (m)");
    layout_ = rollout_.features.layout();
    load_world(0);  // an unknown world or a bad file is an error here, not at reset()
  }

  py::tuple reset(std::optional<std::uint64_t> seed) {
    Snapshot now;
    {
      py::gil_scoped_release release;
      std::lock_guard<std::mutex> lock(mutex_);
      const std::uint64_t s = seed.value_or(last_seed_);
      end_flight();
      if (s != world_seed_) load_world(s);
      DaggerOptions lines;  // DAgger's first iteration's start line, as `fly` chooses it
      lines.seed = s;
      lines.flights_per_iteration = 1;
      spec_ = iteration_flights(*world_, lines, 1, options_.distance_m).front();
      vehicle_ = std::make_unique<sim::SimVehicle>(
          *world_, rollout_vehicle_options(spec_, rollout_), renderer_);
      extractor_ = std::make_unique<FeatureExtractor>(rollout_.features);
      spine_ = std::make_unique<SpineFeatures>(*extractor_);
      if (options_.expert)
        expert_ = std::make_unique<ExpertPilot>(*vehicle_,
                                                expert_flight_options(ExpertOptions{}, spec_.seed));
      time_limit_s_ = rollout_time_limit_s(*world_, spec_);
      executed_ = 0.0;
      if (!vehicle_->next_observation(obs_)) {
        end_flight();
        throw Error("the flight ended before it began");
      }
      observe();
      ended_ = false;
      last_seed_ = s;
      now = snapshot(false);
    }
    return py::make_tuple(observation(now), info(now));
  }

  py::tuple step(double action) {
    if (!std::isfinite(action))
      throw py::value_error("action must be a finite lateral command in [-1, 1] (+ = left)");
    Snapshot now;
    bool terminated = false, truncated = false;
    double reward = 0.0;
    {
      py::gil_scoped_release release;
      std::lock_guard<std::mutex> lock(mutex_);
      if (!vehicle_ || ended_)
        throw py::value_error(vehicle_ ? "the flight has ended: call reset() to fly another"
                                       : "call reset() before step()");
      const double before = vehicle_->distance_flown_m();
      executed_ = std::clamp(action, -1.0, 1.0);
      vehicle_->send_command(executed_);
      if (!vehicle_->next_observation(obs_)) {
        terminated = true;  // an arena flight reached its goal
      } else {
        observe();
        truncated = rollout_done(spec_, *vehicle_) || obs_.time_s > time_limit_s_;
      }
      const auto collisions = static_cast<double>(vehicle_->collisions_last_step().size());
      reward = vehicle_->distance_flown_m() - before - options_.collision_penalty * collisions;
      ended_ = terminated || truncated;
      now = snapshot(true);
    }
    return py::make_tuple(observation(now), reward, terminated, truncated, info(now));
  }

  const FeatureLayout& layout() const { return layout_; }
  py::dict camera() {
    CameraSpec c;
    {
      py::gil_scoped_release release;
      std::lock_guard<std::mutex> lock(mutex_);
      if (!vehicle_) throw py::value_error("call reset() first");
      c = vehicle_->camera();
    }
    return camera_dict(c);
  }
  double control_period_s() {
    py::gil_scoped_release release;
    std::lock_guard<std::mutex> lock(mutex_);
    if (!vehicle_) throw py::value_error("call reset() first");
    return vehicle_->control_period_s();
  }

 private:
  // What reset() and step() return, copied out of the flight under the lock.
  struct Snapshot {
    cv::Mat frame;
    std::vector<float> features;
    double time_s = 0.0;
    double distance_m = 0.0;
    std::vector<sim::CollisionEvent> collisions;  // of this step
    int collision_count = 0;
    double x_m = 0.0, y_m = 0.0, yaw_rad = 0.0;
    std::int64_t segment = 0, step = 0;
    std::optional<double> expert_action;
  };

  Snapshot snapshot(bool stepped) const {
    Snapshot n;
    n.frame = obs_.frame.clone();
    const auto f = spine_->features();
    n.features.assign(f.begin(), f.end());
    n.time_s = obs_.time_s;
    n.distance_m = vehicle_->distance_flown_m();
    if (stepped) n.collisions = vehicle_->collisions_last_step();
    n.collision_count = vehicle_->collision_count();
    const auto& state = vehicle_->state();
    n.x_m = state.x_m;
    n.y_m = state.y_m;
    n.yaw_rad = state.yaw_rad;
    n.segment = obs_.segment;
    n.step = obs_.frame_index;
    if (expert_) n.expert_action = expert_action_;
    return n;
  }

  // The pilots, features and vehicle of the last flight, gone (each before what it refers to);
  // step() refuses until the next reset().
  void end_flight() {
    ended_ = true;
    expert_.reset();
    spine_.reset();
    extractor_.reset();
    vehicle_.reset();
  }

  void load_world(std::uint64_t seed) {
    world_ = std::make_unique<sim::World>(sim::World::load(options_.world, seed));
    renderer_ = std::make_shared<const sim::Renderer>(*world_);
    world_seed_ = seed;
  }

  // Features of the observation just taken, and the expert's command for it.
  void observe() {
    if (spine_->compute(obs_, executed_)) {
      executed_ = 0.0;
      if (expert_) expert_->reset();  // a new segment: fly() resets its pilots here
    }
    if (expert_) {
      const PilotInput input{obs_, spine_->features(), executed_};
      expert_action_ = clamp_command(expert_->decide(input));
    }
  }

  py::dict observation(const Snapshot& n) const {
    const int yaw = layout_.find_group(kYawDeviation);
    const int drift = layout_.find_group(kDrift);
    const auto& f = n.features;
    return py::dict("frame"_a = frame_to_numpy(n.frame), "features"_a = to_numpy(f),
                    "lateral_velocity_mps"_a = drift >= 0 ? f[layout_.offset(drift)] : 0.0f,
                    "yaw_deviation_rad"_a = yaw >= 0 ? f[layout_.offset(yaw)] : 0.0f,
                    "time_s"_a = n.time_s);
  }

  static py::dict info(const Snapshot& n) {
    py::list collisions;
    for (const auto& c : n.collisions)
      collisions.append(py::dict("obstacle_id"_a = c.obstacle_id,
                                 "kind"_a = std::string(sim::to_string(c.kind)), "x_m"_a = c.x_m,
                                 "y_m"_a = c.y_m));
    py::dict d("distance_m"_a = n.distance_m, "collisions"_a = collisions,
               "collision_count"_a = n.collision_count,
               "pose"_a = py::dict("x_m"_a = n.x_m, "y_m"_a = n.y_m, "yaw_rad"_a = n.yaw_rad),
               "segment"_a = n.segment, "step"_a = n.step);
    if (n.expert_action) d["expert_action"] = *n.expert_action;
    return d;
  }

  EnvOptions options_;
  RolloutOptions rollout_;
  FeatureLayout layout_ = FeatureLayout::paper();
  std::mutex mutex_;  // guards everything below: the flight is not thread-safe
  std::unique_ptr<sim::World> world_;
  std::uint64_t world_seed_ = 0;
  std::uint64_t last_seed_ = 0;
  std::shared_ptr<const sim::Renderer> renderer_;
  RolloutSpec spec_;
  std::unique_ptr<sim::SimVehicle> vehicle_;
  std::unique_ptr<FeatureExtractor> extractor_;
  std::unique_ptr<SpineFeatures> spine_;
  std::unique_ptr<ExpertPilot> expert_;
  Observation obs_;
  double executed_ = 0.0;
  double expert_action_ = 0.0;
  double time_limit_s_ = 0.0;
  bool ended_ = true;
};

// ------------------------------------------------------------------------------ recordings

class PyRecording {
 public:
  explicit PyRecording(const std::string& path)
      : reader_(std::make_unique<RecordingReader>(path)) {}

  const FeatureLayout& layout() const { return reader_->layout(); }
  py::dict run() {
    std::lock_guard<std::mutex> lock(mutex_);
    const RunInfo r = reader_->run();
    return py::dict("world"_a = r.world, "seed"_a = r.seed,
                    "camera"_a = r.camera ? py::object(camera_dict(*r.camera)) : py::none());
  }
  py::list segments() {
    std::lock_guard<std::mutex> lock(mutex_);
    py::list out;
    for (const auto& s : reader_->segments())
      out.append(py::dict("segment_id"_a = s.segment_id, "flight_id"_a = s.flight_id,
                          "segment_index"_a = s.segment_index, "iteration"_a = s.iteration,
                          "pilot"_a = s.pilot, "world"_a = s.world, "seed"_a = s.seed,
                          "start_time_s"_a = s.start_time_s, "frames"_a = s.frames));
    return out;
  }
  std::vector<std::string> label_sources() {
    std::lock_guard<std::mutex> lock(mutex_);
    return reader_->label_sources();
  }

  // The frames of one segment as numpy arrays (features n x dim float32; the rest n values; NaN
  // where a frame has no label, no policy command or no ground truth).
  py::dict read_segment(std::int64_t segment_id, const std::string& label_source) {
    SampleFilter filter;
    filter.segments = {segment_id};
    filter.label_source = label_source;
    filter.require_label = false;
    const auto dim = static_cast<std::size_t>(reader_->layout().dim());
    const double nan = std::numeric_limits<double>::quiet_NaN();
    std::vector<float> features;
    std::vector<double> labels, commands, policy, times, poses;
    std::vector<std::int64_t> index, collision;
    std::vector<std::uint8_t> intervention;
    {
      py::gil_scoped_release release;
      std::lock_guard<std::mutex> lock(mutex_);
      reader_->for_each_sample(filter, [&](const Sample& s) {
        features.insert(features.end(), s.features.begin(), s.features.end());
        labels.push_back(s.label);
        commands.push_back(s.command);
        policy.push_back(s.policy_command.value_or(nan));
        times.push_back(s.time_s);
        index.push_back(s.frame_index);
        intervention.push_back(s.intervention ? 1 : 0);
        collision.push_back(s.collision ? s.collision->obstacle_id : -1);
        const auto p = s.state.value_or(VehicleStateRecord{nan, nan, nan, nan, nan});
        poses.insert(poses.end(), {p.x_m, p.y_m, p.yaw_rad});
      });
    }
    const auto n = static_cast<py::ssize_t>(labels.size());
    py::array_t<float> f({n, static_cast<py::ssize_t>(dim)});
    std::copy(features.begin(), features.end(), f.mutable_data());
    py::array_t<double> pose({n, py::ssize_t{3}});
    std::copy(poses.begin(), poses.end(), pose.mutable_data());
    py::array_t<bool> took_over(n);
    for (py::ssize_t i = 0; i < n; ++i) took_over.mutable_data()[i] = intervention[i] != 0;
    return py::dict("features"_a = f, "labels"_a = to_numpy(labels),
                    "commands"_a = to_numpy(commands), "policy_commands"_a = to_numpy(policy),
                    "time_s"_a = to_numpy(times), "frame_index"_a = to_numpy(index),
                    "intervention"_a = took_over, "collision_obstacle"_a = to_numpy(collision),
                    "poses"_a = pose);
  }

  py::object frame_image(std::int64_t segment_id, std::int64_t frame_index) {
    cv::Mat image;
    {
      py::gil_scoped_release release;
      std::lock_guard<std::mutex> lock(mutex_);
      image = reader_->frame_image(segment_id, frame_index);
    }
    return frame_to_numpy(image);
  }

 private:
  std::unique_ptr<RecordingReader> reader_;
  std::mutex mutex_;  // one SQLite connection
};

// ------------------------------------------------------------------------------ training

py::dict summary_dict(const std::string& out, const TrainingSummary& s) {
  return py::dict("path"_a = out, "samples"_a = s.samples, "flights"_a = s.flights,
                  "lambda"_a = s.lambda, "heldout_mse"_a = s.heldout_mse,
                  "train_mse"_a = s.train_mse, "summary"_a = s.brief());
}

py::dict train(const std::vector<std::string>& recordings, const std::string& out,
               std::optional<double> lambda, const std::string& label_source,
               const std::vector<int>& iterations, const std::string& learner,
               const py::object& learner_options) {
  if (learner != "ridge") {  // any other learner through its registry, as `forestpilot train`
    if (lambda) throw py::value_error("lambda_ is ridge's; pass learner_options for " + learner);
    const nlohmann::json options = nlohmann::json::parse(
        py::module_::import("json").attr("dumps")(learner_options).cast<std::string>());
    const std::unique_ptr<Learner> l = make_learner(learner, options);
    SampleFilter filter;
    filter.iterations = iterations;
    filter.label_source = label_source;
    FitSummary s;
    {
      py::gil_scoped_release release;
      s = l->fit(RecordingDataset(recordings, filter), out);
    }
    return py::dict("path"_a = out, "samples"_a = s.samples, "learner"_a = s.learner,
                    "heldout_mse"_a = s.heldout_mse, "train_mse"_a = s.train_mse,
                    "summary"_a = s.brief);
  }
  TrainerOptions options;
  options.lambda = lambda;
  if (const Validity v = options.is_valid(); !v) throw Error("train: " + v.message());
  SampleFilter filter;
  filter.iterations = iterations;
  filter.label_source = label_source;
  std::optional<TrainingResult> trained;
  {
    py::gil_scoped_release release;
    trained.emplace(train_on_recordings(recordings, filter, options));
    trained->model.save(out);
  }
  return summary_dict(out, trained->summary);
}

// The same regression on samples held in numpy arrays: rows of `features`, their `labels`, and
// the flight of each row (held-out flights are whole flights, in order of first appearance).
py::dict fit(const py::array& features, const py::array& labels, const py::array& flights,
             const std::string& out, const FeatureLayout& layout, std::optional<double> lambda,
             std::optional<py::dict> camera) {
  auto x = py::array_t<float, py::array::c_style | py::array::forcecast>::ensure(features);
  auto y = py::array_t<double, py::array::c_style | py::array::forcecast>::ensure(labels);
  auto f = py::array_t<std::int64_t, py::array::c_style | py::array::forcecast>::ensure(flights);
  const int dim = layout.dim();
  if (!x || x.ndim() != 2 || x.shape(1) != dim)
    throw py::value_error("features must be an n x " + std::to_string(dim) +
                          " array (one row per frame, in the layout's order)");
  const auto n = x.shape(0);
  if (!y || y.ndim() != 1 || y.shape(0) != n || !f || f.ndim() != 1 || f.shape(0) != n)
    throw py::value_error("labels and flights must be 1-D arrays of " + std::to_string(n) +
                          " values, one per row of features");
  TrainerOptions options;
  options.lambda = lambda;
  if (const Validity v = options.is_valid(); !v) throw Error("fit: " + v.message());
  std::vector<int> flight_of(static_cast<std::size_t>(n));
  std::vector<FlightInfo> infos;
  std::map<std::int64_t, int> index;
  for (py::ssize_t i = 0; i < n; ++i) {
    const auto [it, added] = index.emplace(f.at(i), static_cast<int>(infos.size()));
    if (added) infos.push_back({"flight " + std::to_string(f.at(i)), 0});
    ++infos[static_cast<std::size_t>(it->second)].frames;
    flight_of[static_cast<std::size_t>(i)] = it->second;
  }
  std::optional<CameraSpec> spec;
  if (camera)
    spec = CameraSpec{(*camera)["width"].cast<int>(), (*camera)["height"].cast<int>(),
                      (*camera)["rate_hz"].cast<double>(), (*camera)["hfov_deg"].cast<double>()};
  std::optional<TrainingResult> trained;
  {
    py::gil_scoped_release release;
    // flight by flight (the trainer takes each flight's rows together), rows in their order
    std::vector<std::vector<py::ssize_t>> rows(infos.size());
    for (py::ssize_t i = 0; i < n; ++i) rows[flight_of[static_cast<std::size_t>(i)]].push_back(i);
    RidgeTrainer trainer(layout, infos, options);
    for (std::size_t flight = 0; flight < rows.size(); ++flight)
      for (const py::ssize_t i : rows[flight])
        trainer.add(static_cast<int>(flight),
                    std::span<const float>(x.data() + i * dim, static_cast<std::size_t>(dim)),
                    y.data()[i]);
    trained.emplace(trainer.finish());
    trained->model.camera = spec;
    trained->model.save(out);
  }
  return summary_dict(out, trained->summary);
}

}  // namespace
}  // namespace forestpilot::python

PYBIND11_MODULE(_forestpilot, m) {
  using namespace forestpilot;
  using namespace forestpilot::python;
  m.doc() = "forestpilot: monocular reactive flight for small drones (Ross et al., ICRA 2013)";
  m.attr("__version__") = std::string(kVersion);
  py::register_exception<Error>(m, "Error", PyExc_RuntimeError);
  register_deep_learning();  // the learner "cnn" and forestpilot-cnn policy files

  py::class_<FeatureLayout>(m, "FeatureLayout",
                            "Where each value of a feature vector comes from (spec/features.md)")
      .def_property_readonly("dim", &FeatureLayout::dim)
      .def_property_readonly("visual_dim", &FeatureLayout::visual_dim)
      .def_property_readonly(
          "grid", [](const FeatureLayout& l) { return std::make_pair(l.grid_x(), l.grid_y()); })
      .def_property_readonly("window_count", &FeatureLayout::window_count)
      .def_property_readonly("groups",
                             [](const FeatureLayout& l) {
                               std::vector<std::string> names;
                               for (const auto& g : l.groups()) names.push_back(g.name);
                               return names;
                             })
      .def("group_size",
           [](const FeatureLayout& l, const std::string& name) {
             const int g = l.find_group(name);
             if (g < 0) throw py::key_error("no group '" + name + "' in this layout");
             return l.group_total(g);
           })
      .def(
          "offset",
          [](const FeatureLayout& l, const std::string& name, int window) {
            const int g = l.find_group(name);
            if (g < 0) throw py::key_error("no group '" + name + "' in this layout");
            return l.offset(g, window);
          },
          "group"_a, "window"_a = 0)
      .def("feature_names",
           [](const FeatureLayout& l) {
             std::vector<std::string> names;
             for (int i = 0; i < l.dim(); ++i) names.push_back(l.feature_name(i));
             return names;
           })
      .def("group_of_features",
           [](const FeatureLayout& l) { return to_numpy(l.group_of_features()); })
      .def("window_of_features",
           [](const FeatureLayout& l) { return to_numpy(l.window_of_features()); })
      .def("to_json", [](const FeatureLayout& l) { return l.to_json().dump(); })
      .def("__eq__", [](const FeatureLayout& a, const FeatureLayout& b) { return a == b; })
      .def("__repr__",
           [](const FeatureLayout& l) { return "<FeatureLayout " + l.describe() + ">"; });
  m.def(
      "paper_layout", [](int nx, int ny) { return FeatureLayout::paper(nx, ny); }, "nx"_a = 15,
      "ny"_a = 7, "The paper's layout on an nx x ny grid (6099 values at 15 x 7)");

  py::class_<PyFeatureExtractor>(m, "FeatureExtractor",
                                 "Camera frame -> the visual features (the flight features follow "
                                 "them in the full vector; SimEnv gives the full vector)")
      .def(py::init<std::pair<int, int>, const std::string&>(), "grid"_a = std::make_pair(15, 7),
           "flow"_a = "dis")
      .def_property_readonly("layout", &PyFeatureExtractor::layout)
      .def("compute", &PyFeatureExtractor::compute, "frame"_a,
           "Visual features (float32, layout.visual_dim) of an HxWx3 uint8 BGR frame, read in "
           "place; flow is measured from the previous frame given")
      .def("reset", &PyFeatureExtractor::reset, "A new flight: the next frame has zero flow");

  py::class_<PyPolicy>(m, "Policy", "A policy file loaded by its format's loader")
      .def_property_readonly("layout", &PyPolicy::layout)
      .def_property_readonly("camera", &PyPolicy::camera)
      .def_property_readonly("format", [](const PyPolicy& p) { return p.info().format; })
      .def_property_readonly("path", [](const PyPolicy& p) { return p.info().source; })
      .def("predict", &PyPolicy::predict, "features"_a, "frame"_a = py::none(),
           "previous"_a = py::none(),
           "Lateral command in [-1, 1] (+ = left) of one feature vector, or one per row; a "
           "policy that sees the camera frame (sees_frame) also takes frame=HxWx3 uint8 BGR, "
           "and one that sees the previous frame (sees_previous_frame) previous=, the frame "
           "of the step before in the same flight (none at a flight's first step)")
      .def_property_readonly("sees_frame",
                             [](const PyPolicy& p) { return p.policy().sees_frame(); })
      .def_property_readonly("sees_previous_frame",
                             [](const PyPolicy& p) { return p.policy().sees_previous_frame(); })
      .def("network_input", &PyPolicy::network_input, "features"_a, "frame"_a,
           "previous"_a = py::none(),
           "forestpilot-cnn: (image CxHxW float32 0-255, flight float32), as the TorchScript "
           "module's forward(image[None], flight[None]) takes them")
      .def("contributions", &PyPolicy::contributions, "features"_a,
           "(per-feature shares, offset) of the unclipped command");
  m.def(
      "load_policy", [](const std::string& path) { return PyPolicy(load_policy(path)); }, "path"_a);

  m.def("train", &train, "recordings"_a, "out"_a, "lambda_"_a = py::none(),
        "label_source"_a = "expert", "iterations"_a = std::vector<int>{}, "learner"_a = "ridge",
        "learner_options"_a = py::dict(),
        "Trains on the labelled frames of recordings (as `forestpilot train`) and writes the "
        "policy file `out`: grouped ridge regression (lambda_=None chooses it on held-out "
        "flights), or learner='boosted' or 'cnn' with learner_options as a dict");

  m.def("fit", &fit, "features"_a, "labels"_a, "flights"_a, "out"_a,
        "layout"_a = FeatureLayout::paper(), "lambda_"_a = py::none(), "camera"_a = py::none(),
        "The same regression on numpy arrays (rows of features, their labels, the flight of each "
        "row); writes the policy file `out`. camera: the frames' camera (SimEnv.camera)");

  py::class_<SimEnv>(m, "_SimEnv")
      .def(py::init([](const std::string& world, double distance_m, std::pair<int, int> grid,
                       const std::string& flow, bool expert, double collision_penalty) {
             return std::make_unique<SimEnv>(
                 EnvOptions{world, distance_m, grid, flow, expert, collision_penalty});
           }),
           "world"_a = "park", "distance_m"_a = 100.0, "grid"_a = std::make_pair(15, 7),
           "flow"_a = "dis", "expert"_a = true, "collision_penalty"_a = 10.0)
      .def("reset", &SimEnv::reset, "seed"_a = py::none())
      .def("step", &SimEnv::step, "action"_a)
      .def_property_readonly("layout", &SimEnv::layout)
      .def_property_readonly("camera", &SimEnv::camera)
      .def_property_readonly("control_period_s", &SimEnv::control_period_s);

  py::class_<PyRecording>(m, "_Recording")
      .def(py::init<const std::string&>(), "path"_a)
      .def_property_readonly("layout", &PyRecording::layout)
      .def("run", &PyRecording::run)
      .def("segments", &PyRecording::segments)
      .def("label_sources", &PyRecording::label_sources)
      .def("read_segment", &PyRecording::read_segment, "segment_id"_a, "label_source"_a)
      .def("frame_image", &PyRecording::frame_image, "segment_id"_a, "frame_index"_a);
}
