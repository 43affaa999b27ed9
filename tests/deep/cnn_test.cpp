// The learner on pixels on frames where the answer is in the image: a dark trunk at a random
// place on a textured background, and the label is the command that steers away from it. Only a
// network that sees where the trunk is (not a mean, not the flight features) fits it.
#include "forestpilot/deep/cnn.hpp"

#include <gtest/gtest.h>
#include <torch/script.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <opencv2/imgproc.hpp>

#include "../support/temp_dir.hpp"
#include "forestpilot/core/error.hpp"
#include "forestpilot/core/rng.hpp"
#include "forestpilot/deep/network.hpp"

namespace forestpilot {
namespace {

using testing::TempDir;

constexpr int kWidth = 96, kHeight = 54;

// Flights of frames with one trunk each at x; label = -0.8 (centre - x) / half width: a trunk left
// of the centre steers right (negative), one to the right steers left. The features are zero.
// Moving: each frame has a previous one whose trunk stood 6 px to the left or to the right, and
// the label says which (0.6 when the trunk moved right): only the two frames together tell it.
class TrunkFrames : public Dataset {
 public:
  TrunkFrames(int flights, int frames_per_flight, std::uint64_t seed, bool moving = false)
      : layout_(FeatureLayout::paper()), flights_(flights), per_flight_(frames_per_flight) {
    Rng rng(seed, "trunk-frames");
    for (int i = 0; i < flights * frames_per_flight; ++i) {
      Sample s;
      const double margin = moving ? 14.0 : 8.0;
      s.trunk_x = rng.uniform(margin, kWidth - margin);
      s.frame = trunk_frame(s.trunk_x, rng);
      s.label = -0.8 * (kWidth / 2.0 - s.trunk_x) / (kWidth / 2.0);
      if (moving) {
        const bool right = rng.bernoulli(0.5);
        s.previous = trunk_frame(s.trunk_x + (right ? -6.0 : 6.0), rng);
        s.label = right ? 0.6 : -0.6;
      }
      samples_.push_back(std::move(s));
    }
  }
  static cv::Mat trunk_frame(double x, Rng& rng) {
    cv::Mat f(kHeight, kWidth, CV_8UC3);
    for (int r = 0; r < kHeight; ++r)
      for (int c = 0; c < kWidth; ++c) {
        const auto v = static_cast<unsigned char>(150 + rng.below(60));
        f.at<cv::Vec3b>(r, c) = {v, static_cast<unsigned char>(v + 10), v};
      }
    const int left = static_cast<int>(x) - 5;
    cv::rectangle(f, cv::Rect(left, 0, 10, kHeight), cv::Scalar(40, 50, 45), cv::FILLED);
    return f;
  }
  const FeatureLayout& layout() const override { return layout_; }
  std::optional<CameraSpec> camera() const override {
    return CameraSpec{kWidth, kHeight, 30.0, 90.0};
  }
  std::vector<FlightInfo> flights() const override {
    std::vector<FlightInfo> out;
    for (int f = 0; f < flights_; ++f) out.push_back({"trunks#" + std::to_string(f), per_flight_});
    return out;
  }
  std::vector<std::string> sources() const override { return {"trunks"}; }
  std::vector<int> iterations() const override { return {1}; }
  void for_each(const Visit& visit) const override {
    for_each_frame([&](int f, std::span<const float> x, double y, const cv::Mat&,
                       const cv::Mat&) { visit(f, x, y); },
                   false);
  }
  void for_each_frame(const FrameVisit& visit, bool previous) const override {
    std::vector<float> x(static_cast<std::size_t>(layout_.dim()), 0.0f);
    const cv::Mat none;
    for (std::size_t i = 0; i < samples_.size(); ++i)
      visit(static_cast<int>(i) / per_flight_, x, samples_[i].label, samples_[i].frame,
            previous ? samples_[i].previous : none);
  }
  struct Sample {
    double trunk_x = 0.0, label = 0.0;
    cv::Mat frame, previous;
  };
  const std::vector<Sample>& samples() const { return samples_; }

 private:
  FeatureLayout layout_;
  int flights_, per_flight_;
  std::vector<Sample> samples_;
};

// Small and quick: a 48 x 27 grey input, a narrow network, few epochs.
CnnOptions quick() {
  CnnOptions o;
  o.width = 48;
  o.height = 27;
  o.channels = 8;
  o.epochs = 12;
  o.patience = 0;
  o.batch = 32;
  o.learning_rate = 3e-3;
  o.threads = 1;
  return o;
}

class Cnn : public ::testing::Test {
 protected:
  static void SetUpTestSuite() { register_deep_learning(); }
};

double label_variance(const TrunkFrames& d) {
  double s = 0.0, ss = 0.0;
  for (const auto& x : d.samples()) {
    s += x.label;
    ss += x.label * x.label;
  }
  const double n = static_cast<double>(d.samples().size());
  return ss / n - (s / n) * (s / n);
}

TEST_F(Cnn, LearnsWhereTheTrunkIsFromThePixelsAndFliesFromTheFileAsTrained) {
  TempDir dir("cnn_learns");
  const TrunkFrames data(10, 40, 1);
  const std::string path = dir.path("policy.pt");
  const FitSummary s = CnnLearner(quick()).fit(data, path);
  EXPECT_EQ(s.learner, "cnn");
  EXPECT_EQ(s.samples, 400);
  // the held-out flights' error is a small part of the labels' variance
  ASSERT_TRUE(std::isfinite(s.heldout_mse));
  EXPECT_LT(s.heldout_mse, 0.25 * label_variance(data)) << s.brief;

  const auto policy = load_policy(path);
  EXPECT_EQ(policy->info().format, kCnnFormat);
  EXPECT_TRUE(policy->sees_frame());
  EXPECT_FALSE(policy->uses_visual_features());
  ASSERT_TRUE(policy->info().camera.has_value());
  EXPECT_EQ(policy->info().camera->width, kWidth);
  // the file predicts what the trainer measured: its error over all frames is the average of the
  // training and held-out flights' errors
  std::vector<float> x(static_cast<std::size_t>(FeatureLayout::paper().dim()), 0.0f);
  double sse = 0.0;
  for (const auto& f : data.samples()) {
    const double u = policy->predict({.frame = f.frame, .features = x});
    sse += (u - f.label) * (u - f.label);
  }
  const double mse = sse / static_cast<double>(data.samples().size());
  EXPECT_GE(mse, std::min(s.train_mse, s.heldout_mse) - 1e-6);
  EXPECT_LE(mse, std::max(s.train_mse, s.heldout_mse) + 1e-6);
  // new frames it never saw: it steers away from the trunk
  const TrunkFrames unseen(1, 40, 99);
  int right_side = 0;
  for (const auto& f : unseen.samples()) {
    const double u = policy->predict({.frame = f.frame, .features = x});
    EXPECT_GE(u, -1.0);
    EXPECT_LE(u, 1.0);
    if (std::abs(f.label) > 0.2 && (u > 0) == (f.label > 0)) ++right_side;
    if (std::abs(f.label) <= 0.2) ++right_side;
  }
  EXPECT_GE(right_side, 36) << "of 40";
}

TEST_F(Cnn, WithThePreviousFrameItLearnsHowTheTrunkMovedWhichOneFrameCannotTell) {
  TempDir dir("cnn_previous");
  const TrunkFrames data(10, 40, 3, true);
  CnnOptions one = quick(), two = quick();
  two.previous_frame = true;
  const FitSummary alone = CnnLearner(one).fit(data, dir.path("one.pt"));
  const FitSummary s = CnnLearner(two).fit(data, dir.path("two.pt"));
  // the label is in the motion alone: one frame leaves about its variance, two nearly none
  const double variance = label_variance(data);
  EXPECT_GT(alone.heldout_mse, 0.6 * variance) << alone.brief;
  EXPECT_LT(s.heldout_mse, 0.25 * variance) << s.brief;

  const auto policy = load_policy(dir.path("two.pt"));
  EXPECT_TRUE(policy->sees_previous_frame());
  EXPECT_FALSE(load_policy(dir.path("one.pt"))->sees_previous_frame());
  // the file flies as trained: new frames, the motion told by the previous one
  std::vector<float> x(static_cast<std::size_t>(FeatureLayout::paper().dim()), 0.0f);
  const TrunkFrames unseen(1, 40, 98, true);
  int right_side = 0;
  for (const auto& f : unseen.samples())
    if (const double u =
            policy->predict({.frame = f.frame, .previous_frame = f.previous, .features = x});
        (u > 0) == (f.label > 0))
      ++right_side;
  EXPECT_GE(right_side, 36) << "of 40";
  // a segment's first step (no previous frame) is the frame read twice: no motion
  const auto& f = unseen.samples().front();
  EXPECT_EQ(policy->predict({.frame = f.frame, .features = x}),
            policy->predict({.frame = f.frame, .previous_frame = f.frame, .features = x}));
  EXPECT_THROW(policy->predict({.frame = f.frame,
                                .previous_frame = cv::Mat(8, 8, CV_8UC3, cv::Scalar::all(0)),
                                .features = x}),
               Error);
}

TEST_F(Cnn, TheSameSeedAndThreadsWriteTheSameFileByteForByte) {
  TempDir a("cnn_same_a"), b("cnn_same_b");
  const TrunkFrames data(4, 20, 2);
  CnnOptions o = quick();
  o.epochs = 2;
  o.threads = 2;
  CnnLearner(o).fit(data, a.path("policy.pt"));
  CnnLearner(o).fit(data, b.path("policy.pt"));
  const std::string first = testing::read_bytes(a.path("policy.pt"));
  ASSERT_GT(first.size(), 1000u);
  EXPECT_TRUE(first == testing::read_bytes(b.path("policy.pt")));
  o.seed = 1;
  CnnLearner(o).fit(data, b.path("policy.pt"));
  EXPECT_FALSE(first == testing::read_bytes(b.path("policy.pt")));
}

// An ensemble file of two members: its network, the members, and three random inputs with their
// mirror images.
struct TwoMembers {
  TwoMembers(const std::string& path, const CnnOptions& o)
      : net(torch::jit::load(path)),
        m0(net.attr("m0").toModule()),
        m1(net.attr("m1").toModule()),
        image(torch::rand({3, 1, o.height, o.width}) * 255.0),
        flight(torch::randn({3, 9})),
        image_m(torch::flip(image, {3})) {}
  torch::jit::Module net, m0, m1;
  torch::Tensor image, flight, image_m;
};

TEST_F(Cnn, AnEnsembleAveragesItsMembersEachAlsoOnTheMirroredFrame) {
  TempDir dir("cnn_ensemble");
  const TrunkFrames data(4, 20, 3);
  CnnOptions o = quick();
  o.epochs = 2;
  CnnLearner(o).fit(data, dir.path("single.pt"));
  o.members = 2;
  o.mirror_average = true;
  const FitSummary s = CnnLearner(o).fit(data, dir.path("ensemble.pt"));
  EXPECT_EQ(s.details.at("epochs").size(), 2u);

  torch::jit::Module single = torch::jit::load(dir.path("single.pt"));
  TwoMembers e(dir.path("ensemble.pt"), o);
  auto& [ensemble, m0, m1, image, flight, image_m] = e;
  torch::NoGradGuard no_grad;
  auto run = [](torch::jit::Module& m, const torch::Tensor& i, const torch::Tensor& f) {
    return m.forward({i, f}).toTensor();
  };
  // the first member is the single network of the same seed; the second is another
  EXPECT_TRUE(torch::allclose(run(m0, image, flight), run(single, image, flight)));
  EXPECT_FALSE(torch::allclose(run(m1, image, flight), run(m0, image, flight), 1e-3, 1e-3));
  const torch::Tensor mean = (run(m0, image, flight) - run(m0, image_m, -flight) +
                              run(m1, image, flight) - run(m1, image_m, -flight)) /
                             4.0;
  EXPECT_TRUE(torch::allclose(run(ensemble, image, flight), mean, 1e-5, 1e-6));

  // the policy it loads as steers the mirrored frame the other way, by as much
  const auto policy = load_policy(dir.path("ensemble.pt"));
  std::vector<float> x(static_cast<std::size_t>(FeatureLayout::paper().dim()), 0.0f);
  const TrunkFrames unseen(1, 5, 98);
  for (const auto& f : unseen.samples()) {
    cv::Mat mirrored;
    cv::flip(f.frame, mirrored, 1);
    EXPECT_NEAR(policy->predict({.frame = mirrored, .features = x}),
                -policy->predict({.frame = f.frame, .features = x}), 1e-5);
  }
}

// On bins the members' probabilities are averaged, the mirrored ones reversed along the bins, and
// the mean decoded: a left and a right mode do not average to straight ahead. With continuity the
// mean is weighed by the previous command before decoding, and the mirrored world still steers the
// mirrored way.
TEST_F(Cnn, AnEnsembleOnBinsAveragesItsMembersProbabilities) {
  TempDir dir("cnn_ensemble_bins");
  const TrunkFrames data(4, 20, 3);
  CnnOptions o = quick();
  o.epochs = 2;
  o.bins = 11;
  o.continuity = 2.0;
  o.members = 2;
  o.mirror_average = true;
  CnnLearner(o).fit(data, dir.path("ensemble.pt"));
  TwoMembers e(dir.path("ensemble.pt"), o);
  auto& [ensemble, m0, m1, image, flight, image_m] = e;
  torch::NoGradGuard no_grad;
  auto p = [](torch::jit::Module& m, const torch::Tensor& i, const torch::Tensor& f) {
    return m.get_method("probabilities")({i, f}).toTensor();
  };
  const torch::Tensor mean = (p(m0, image, flight) + torch::flip(p(m0, image_m, -flight), {1}) +
                              p(m1, image, flight) + torch::flip(p(m1, image_m, -flight), {1})) /
                             4.0;
  const torch::Tensor decoded = m0.get_method("decode")({mean}).toTensor();
  EXPECT_TRUE(torch::allclose(ensemble.forward({image, flight}).toTensor(), decoded, 1e-5, 1e-6));
  EXPECT_TRUE(
      torch::allclose(ensemble.forward({image_m, -flight}).toTensor(), -decoded, 1e-5, 1e-6));
  const torch::Tensor previous = torch::tensor({-0.6f, 0.1f, 0.9f});
  const torch::Tensor near = torch::exp(
      -2.0 * (torch::linspace(-1.0, 1.0, 11).unsqueeze(0) - previous.unsqueeze(1)).pow(2));
  const torch::Tensor steered = m0.get_method("decode")({mean * near}).toTensor();
  auto steer = [&](const torch::Tensor& i, const torch::Tensor& f, const torch::Tensor& u) {
    return ensemble.get_method("steer")({i, f, u}).toTensor();
  };
  EXPECT_TRUE(torch::allclose(steer(image, flight, previous), steered, 1e-5, 1e-6));
  EXPECT_TRUE(torch::allclose(steer(image_m, -flight, -previous), -steered, 1e-5, 1e-6));
}

TEST_F(Cnn, SaliencyIsStrongestAroundTheTrunk) {
  TempDir dir("cnn_saliency");
  const TrunkFrames data(10, 40, 3);
  CnnLearner(quick()).fit(data, dir.path("policy.pt"));
  const auto policy = load_policy(dir.path("policy.pt"));
  const FrameSaliency* saliency = policy->frame_saliency();
  ASSERT_NE(saliency, nullptr);
  Rng rng(5);
  std::vector<float> x(static_cast<std::size_t>(FeatureLayout::paper().dim()), 0.0f);
  int near = 0;
  for (const double trunk : {20.0, 48.0, 76.0}) {
    const cv::Mat frame = TrunkFrames::trunk_frame(trunk, rng);
    const cv::Mat map = saliency->saliency({.frame = frame, .features = x});
    ASSERT_EQ(map.size(), frame.size());
    ASSERT_EQ(map.type(), CV_32F);
    cv::Mat columns;
    cv::reduce(map, columns, 0, cv::REDUCE_SUM);
    // the share of the saliency within 16 px of the trunk's centre (a third of the frame)
    const double all = cv::sum(columns)[0];
    const double around =
        cv::sum(columns.colRange(static_cast<int>(trunk) - 16, static_cast<int>(trunk) + 16))[0];
    if (around > 0.45 * all) ++near;
  }
  EXPECT_GE(near, 2);
}

TEST_F(Cnn, CorruptTruncatedOrForeignFilesAreOneLineErrorsNamingTheFile) {
  TempDir dir("cnn_corrupt");
  const TrunkFrames data(3, 10, 4);
  CnnOptions o = quick();
  o.epochs = 1;
  const std::string good = dir.path("policy.pt");
  CnnLearner(o).fit(data, good);
  const std::string bytes = testing::read_bytes(good);
  auto expect_error = [](const std::string& path, const std::string& part) {
    try {
      load_policy(path);
      ADD_FAILURE() << path << " loaded";
    } catch (const Error& e) {
      const std::string what = e.what();
      EXPECT_NE(what.find(path), std::string::npos) << what;
      EXPECT_NE(what.find(part), std::string::npos) << what;
      EXPECT_EQ(what.find('\n'), std::string::npos) << what;
    }
  };
  const std::string truncated = dir.path("truncated.pt");
  testing::write_text(truncated, bytes.substr(0, bytes.size() / 2));
  expect_error(truncated, "truncated or corrupt");
  std::string flipped = bytes;
  for (std::size_t i = bytes.size() / 3; i < bytes.size() / 3 + 64; ++i) flipped[i] ^= 0x5a;
  const std::string corrupt = dir.path("corrupt.pt");
  testing::write_text(corrupt, flipped);
  expect_error(corrupt, "train the policy again");
  const std::string empty = dir.path("empty.pt");
  testing::write_text(empty, "PK\x03\x04");
  expect_error(empty, "truncated or corrupt");
}

TEST_F(Cnn, OptionsAreCheckedByName) {
  EXPECT_EQ(make_learner("cnn")->name(), "cnn");
  const auto fp = make_learner("cnn", {{"width", 64}, {"height", 36}})->fingerprint();
  EXPECT_EQ(fp.at("width"), 64);
  EXPECT_EQ(fp.at("learner"), "cnn");
  auto message = [](const nlohmann::json& o) {
    try {
      make_learner("cnn", o);
    } catch (const Error& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  EXPECT_NE(message({{"widht", 64}}).find("unknown option 'widht'"), std::string::npos);
  EXPECT_NE(message({{"epochs", 0}}).find("epochs must be a number in [1"), std::string::npos);
  EXPECT_NE(message({{"colour", 1}}).find("colour must be true or false"), std::string::npos);
  EXPECT_NE(message({{"batch", 2.5}}).find("batch must be an integer"), std::string::npos);
  EXPECT_NE(message({{"members", 17}}).find("members must be"), std::string::npos);
  for (const nlohmann::json& bad : {nlohmann::json(2), nlohmann::json(256), nlohmann::json(4.5)})
    EXPECT_NE(message({{"bins", bad}}).find("bins must be 0 or an integer in [3, 255]"),
              std::string::npos)
        << bad;
  EXPECT_NE(message({{"strong_weight", -1}}).find("strong_weight must be a number in [0, 100]"),
            std::string::npos);
  EXPECT_NE(message({{"continuity", 1}}).find("continuity weighs the command bins, and bins is 0"),
            std::string::npos);
  EXPECT_NE(message({{"bins", 21}, {"continuity", -1}}).find("continuity must be a number in [0"),
            std::string::npos);
  EXPECT_NE(message({{"mirror_average", "yes"}}).find("mirror_average must be true or false"),
            std::string::npos);
  // the flight groups: all, none, or some by name, kept in the layout's order
  using Groups = std::vector<std::string>;
  EXPECT_EQ(make_learner("cnn", {{"flight_features", false}})->fingerprint().at("flight_features"),
            nlohmann::json::array());
  EXPECT_EQ(make_learner("cnn", {{"flight_features", {"yaw_deviation", "drift"}}})
                ->fingerprint()
                .at("flight_features"),
            (Groups{"drift", "yaw_deviation"}));
  EXPECT_EQ(make_learner("cnn")->fingerprint().at("flight_features"), kCnnFlightGroups);
  for (const nlohmann::json& bad :
       {nlohmann::json{"drift", "drift"}, nlohmann::json{"laws"}, nlohmann::json("drift")})
    EXPECT_NE(message({{"flight_features", bad}})
                  .find("flight_features must be true, false or a list of distinct names out of "
                        "command_history, drift, yaw_deviation"),
              std::string::npos)
        << bad;
}

// One frame shown again and again, labelled `first` one time in `every` and `other` otherwise: the
// best constant command is the labels' mean, or their weighted mean when strong labels weigh more.
class OneFrameTwoLabels : public TrunkFrames {
 public:
  OneFrameTwoLabels(int flights, int frames_per_flight, std::uint64_t seed, int every = 5,
                    double first = 1.0, double other = 0.0)
      : TrunkFrames(flights, frames_per_flight, seed),
        every_(every),
        first_(first),
        other_(other) {}
  void for_each_frame(const FrameVisit& visit, bool) const override {
    std::vector<float> x(static_cast<std::size_t>(layout().dim()), 0.0f);
    const cv::Mat none;
    const int n = static_cast<int>(samples().size());
    for (int i = 0; i < n; ++i)
      visit(i * static_cast<int>(flights().size()) / n, x, i % every_ == 0 ? first_ : other_,
            samples().front().frame, none);
  }
  // The command of a policy trained on it with `o` (written to `path`).
  double command(const CnnOptions& o, const std::string& path) const {
    CnnLearner(o).fit(*this, path);
    std::vector<float> x(static_cast<std::size_t>(FeatureLayout::paper().dim()), 0.0f);
    return load_policy(path)->predict({.frame = samples().front().frame, .features = x});
  }

 private:
  int every_;
  double first_, other_;
};

TEST_F(Cnn, AStrongWeightPullsTheCommandTowardTheStrongLabels) {
  TempDir dir("cnn_strong");
  const OneFrameTwoLabels data(5, 40, 4);
  CnnOptions o = quick();
  o.mirror = 0.0;  // the mirrored frame would negate half the labels
  // plain: the mean 0.2; weighed 1 + 4 |label|: (0.2 x 5) / (0.8 + 0.2 x 5) = 0.56
  EXPECT_NEAR(data.command(o, dir.path("plain.pt")), 0.2, 0.08);
  o.strong_weight = 4.0;
  EXPECT_NEAR(data.command(o, dir.path("strong.pt")), 0.56, 0.08);
}

// The expert passes the same trunk on the left half the time and on the right otherwise: the
// regressed command is their mean, straight at it; the network on bins flies one of the two ways.
TEST_F(Cnn, OnBinsItFliesTheLabelsModeWhereRegressionFliesTheirMean) {
  TempDir dir("cnn_bins");
  const OneFrameTwoLabels data(5, 40, 4, 2, -0.8, 0.8);
  CnnOptions o = quick();
  o.mirror = 0.0;
  EXPECT_NEAR(data.command(o, dir.path("regressed.pt")), 0.0, 0.08);
  o.bins = 21;
  EXPECT_NEAR(std::abs(data.command(o, dir.path("bins.pt"))), 0.8, 0.06);
  const auto policy = load_policy(dir.path("bins.pt"));
  nlohmann::json header = dynamic_cast<const CnnPolicy&>(*policy).header();
  EXPECT_EQ(header.at("architecture").at("bins"), 21);
  // a header that gives the network a continuity it was not built with is an error naming the file
  nlohmann::json steered = header;
  steered["architecture"]["continuity"] = 1.0;
  torch::jit::load(dir.path("bins.pt"))
      .save(dir.path("steered.pt"), {{kCnnHeaderFile, steered.dump()}});
  try {
    load_policy(dir.path("steered.pt"));
    ADD_FAILURE() << "a network without steer() read with continuity";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("steered.pt: the network does not load or does not take"),
              std::string::npos)
        << e.what();
  }
  // a header with bins that cannot hold a command is an error naming the file
  header["architecture"]["bins"] = 2;
  try {
    deep::NetworkSpec::from_header(header, FeatureLayout::paper(), "edited.pt");
    ADD_FAILURE() << "2 bins read";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("edited.pt: the architecture's 2 bins"), std::string::npos)
        << e.what();
  }
}

// With continuity the network keeps the side the vehicle is flying: of the two modes of the same
// frame (-0.8 and 0.8, as probable), the one nearer the previous command (command_history's first
// value); torch's steer() is that command, its forward() one of the two modes whatever was flown.
TEST_F(Cnn, WithContinuityOfTwoModesItKeepsTheSideItIsFlying) {
  TempDir dir("cnn_continuity");
  const OneFrameTwoLabels data(5, 40, 4, 2, -0.8, 0.8);
  CnnOptions o = quick();
  o.mirror = 0.0;
  o.bins = 21;
  o.continuity = 1.0;
  o.flight_features = {"drift", "yaw_deviation"};
  CnnLearner(o).fit(data, dir.path("steer.pt"));
  const auto policy = load_policy(dir.path("steer.pt"));
  const FeatureLayout layout = FeatureLayout::paper();
  std::vector<float> x(static_cast<std::size_t>(layout.dim()), 0.0f);
  const cv::Mat& frame = data.samples().front().frame;
  auto flying = [&](float previous) {
    x[static_cast<std::size_t>(layout.offset(layout.find_group("command_history")))] = previous;
    return policy->predict({.frame = frame, .features = x});
  };
  EXPECT_NEAR(flying(0.5f), 0.8, 0.06);
  EXPECT_NEAR(flying(-0.5f), -0.8, 0.06);
  torch::jit::Module net = torch::jit::load(dir.path("steer.pt"));
  const CnnInput in =
      dynamic_cast<const CnnPolicy&>(*policy).network_input({.frame = frame, .features = x});
  const torch::Tensor image =
      torch::from_blob(const_cast<float*>(in.image.data()), {1, in.channels, in.height, in.width});
  const torch::Tensor flight = torch::from_blob(const_cast<float*>(in.flight.data()),
                                                {1, static_cast<std::int64_t>(in.flight.size())});
  torch::NoGradGuard no_grad;
  EXPECT_NEAR(
      net.get_method("steer")({image, flight, torch::full({1}, -0.5f)}).toTensor().item<double>(),
      flying(-0.5f), 1e-6);
  EXPECT_NEAR(std::abs(net.forward({image, flight}).toTensor().item<double>()), 0.8, 0.06);
  // its saliency is that of the command it flies, over the whole frame
  const cv::Mat map = policy->frame_saliency()->saliency({.frame = frame, .features = x});
  EXPECT_EQ(map.size(), frame.size());
  EXPECT_TRUE(cv::checkRange(map));
  EXPECT_GT(cv::sum(map)[0], 0.0);
  nlohmann::json header = dynamic_cast<const CnnPolicy&>(*policy).header();
  EXPECT_EQ(header.at("architecture").at("continuity"), 1.0);
  // a header with continuity on a regressed command is an error naming the file
  header["architecture"]["bins"] = 0;
  try {
    deep::NetworkSpec::from_header(header, layout, "edited.pt");
    ADD_FAILURE() << "continuity without bins read";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("edited.pt: the architecture has continuity without bins"),
              std::string::npos)
        << e.what();
  }
}

// A source without stored frames (a CSV, a recording flown with --frames none) says so.
class FeaturesOnly : public TrunkFrames {
 public:
  using TrunkFrames::TrunkFrames;
  void for_each_frame(const FrameVisit& visit, bool previous) const override {
    Dataset::for_each_frame(visit, previous);
  }
};

TEST_F(Cnn, DataWithoutStoredFramesIsAnErrorThatSaysHowToRecordThem) {
  TempDir dir("cnn_no_frames");
  const FeaturesOnly data(2, 5, 1);
  try {
    CnnLearner(quick()).fit(data, dir.path("policy.pt"));
    FAIL() << "trained without frames";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("--frames jpeg"), std::string::npos) << e.what();
  }
  EXPECT_FALSE(std::filesystem::exists(dir.path("policy.pt")));
}

}  // namespace
}  // namespace forestpilot
