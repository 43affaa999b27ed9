// Tests src/forestpilot/pilots/policy_pilot.cpp and pilot_factory.cpp: a policy of any format as
// a pilot, its layout and camera checked against the flight's, pilots made by factories.
#include "forestpilot/pilots/policy_pilot.hpp"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <vector>

#include "forestpilot/learning/linear_model.hpp"
#include "forestpilot/pilots/pilot_factory.hpp"

namespace forestpilot {
namespace {

const CameraSpec kTrained{320, 240, 15.0, 93.0};
const CameraSpec kDense{640, 360, 30.0, 93.0};

// u = 0.5 x_0 + 0.1 on a 5 x 3 layout.
LinearModel small_model(std::optional<CameraSpec> camera = kTrained) {
  LinearModel m{FeatureLayout::paper(5, 3), {}, {}, 0.0, 0.0, {}, camera};
  m.normalization.mean = Eigen::VectorXd::Zero(m.layout.dim());
  m.normalization.scale = Eigen::VectorXd::Ones(m.layout.dim());
  m.weights = Eigen::VectorXd::Zero(m.layout.dim());
  m.weights[0] = 0.5;
  m.bias = 0.1;
  return m;
}

std::shared_ptr<const Policy> policy_of(const LinearModel& m) {
  return std::make_shared<const LinearPolicy>(m);
}

TEST(PolicyPilot, PredictsThroughThePolicyInterface) {
  PolicyPilot pilot(policy_of(small_model()), FeatureLayout::paper(5, 3), kTrained, false);
  std::vector<float> v(FeatureLayout::paper(5, 3).dim(), 0.0f);
  v[0] = 1.0f;
  Observation obs;
  EXPECT_NEAR(pilot.decide({obs, v, 0.0}), 0.6, 1e-12);
}

// A policy on two frames that answers the previous frame's first pixel (-1 when it has none).
class PreviousPixel : public Policy {
 public:
  PreviousPixel() : info_{"test", 1, FeatureLayout::paper(5, 3), kTrained, "test"} {}
  const PolicyInfo& info() const override { return info_; }
  double predict(const PolicyInput& in) const override {
    return in.previous_frame.empty() ? -1.0 : in.previous_frame.at<cv::Vec3b>(0, 0)[0] / 100.0;
  }
  bool uses_visual_features() const override { return false; }
  bool sees_frame() const override { return true; }
  bool sees_previous_frame() const override { return true; }

 private:
  PolicyInfo info_;
};

TEST(PolicyPilot, APolicyOnTwoFramesGetsTheSegmentsPreviousFrameEvenWhenTheVehicleReusesIt) {
  PolicyPilot pilot(std::make_shared<PreviousPixel>(), FeatureLayout::paper(5, 3), kTrained, false);
  std::vector<float> v(FeatureLayout::paper(5, 3).dim(), 0.0f);
  Observation obs;
  obs.frame = cv::Mat(4, 4, CV_8UC3, cv::Scalar::all(10));
  EXPECT_EQ(pilot.decide({obs, v, 0.0}), -1.0);  // the first step has none
  obs.frame.setTo(cv::Scalar::all(20));          // the vehicle draws the next frame in place
  EXPECT_EQ(pilot.decide({obs, v, 0.0}), 0.1);
  obs.frame.setTo(cv::Scalar::all(30));
  EXPECT_EQ(pilot.decide({obs, v, 0.0}), 0.2);
  pilot.reset();  // a new segment: nothing before it
  EXPECT_EQ(pilot.decide({obs, v, 0.0}), -1.0);
}

TEST(PolicyPilot, RejectsAPolicyForAnotherLayout) {
  EXPECT_THROW(PolicyPilot(policy_of(small_model()), FeatureLayout::paper(), kTrained, false),
               Error);
}

TEST(PolicyPilot, AnotherCameraIsAnErrorNamingBothCameras) {
  try {
    PolicyPilot(policy_of(small_model()), FeatureLayout::paper(5, 3), kDense, false);
    FAIL() << "no error";
  } catch (const CameraMismatch& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("320x240 at 15 Hz"), std::string::npos) << m;
    EXPECT_NE(m.find("640x360 at 30 Hz"), std::string::npos) << m;
    EXPECT_NE(m.find("--allow-camera-mismatch"), std::string::npos) << m;
  }
  // another field of view or frame rate is another camera too
  EXPECT_THROW(check_policy(*policy_of(small_model()), FeatureLayout::paper(5, 3),
                            {320, 240, 15.0, 60.0}, false, "p"),
               CameraMismatch);
  EXPECT_THROW(check_policy(*policy_of(small_model()), FeatureLayout::paper(5, 3),
                            {320, 240, 30.0, 93.0}, false, "p"),
               CameraMismatch);
}

TEST(PolicyPilot, TheOverrideFliesAndSaysWhatDiffers) {
  const std::string note =
      check_policy(*policy_of(small_model()), FeatureLayout::paper(5, 3), kDense, true, "p");
  EXPECT_NE(note.find("640x360"), std::string::npos) << note;
  EXPECT_NE(note.find("flown anyway"), std::string::npos) << note;
  EXPECT_NO_THROW(PolicyPilot(policy_of(small_model()), FeatureLayout::paper(5, 3), kDense, true));
  EXPECT_EQ(
      check_policy(*policy_of(small_model()), FeatureLayout::paper(5, 3), kTrained, false, "p"),
      "");
}

TEST(PolicyPilot, AnUnknownCameraIsNotCheckedButSaidSo) {
  const std::string note = check_policy(*policy_of(small_model(std::nullopt)),
                                        FeatureLayout::paper(5, 3), kDense, false, "old.json");
  EXPECT_NE(note.find("does not say which camera"), std::string::npos) << note;
}

TEST(PilotFactory, MakesAFreshPilotPerFlight) {
  const FeatureLayout layout = FeatureLayout::paper(5, 3);
  const PilotFactory make = policy_pilot_factory(policy_of(small_model()), false, "policy-1");
  auto a = make({layout, kTrained});
  auto b = make({layout, kTrained});
  EXPECT_NE(a.get(), b.get());
  EXPECT_EQ(a->name(), "policy-1");
  EXPECT_THROW(make({layout, kDense}), CameraMismatch);
  EXPECT_EQ(baseline_pilot_factory("straight")({layout, kTrained})->name(), "straight");
  EXPECT_EQ(baseline_pilot_factory("flow-balance")({layout, kTrained})->name(), "flow-balance");
  EXPECT_THROW(baseline_pilot_factory("kamikaze"), Error);
}

TEST(PolicyRegistry, LoadsByFormatAndNamesTheKnownFormats) {
  const auto dir = std::filesystem::temp_directory_path() / "forestpilot-registry-test";
  std::filesystem::create_directories(dir);
  const std::string linear = (dir / "linear.json").string();
  small_model().save(linear);
  const auto p = load_policy(linear);
  EXPECT_EQ(p->info().format, "forestpilot-linear-model");
  EXPECT_EQ(p->info().version, 2);
  ASSERT_TRUE(p->info().camera.has_value());
  EXPECT_TRUE(same_camera(*p->info().camera, kTrained));
  ASSERT_NE(p->attribution(), nullptr);  // the linear model offers contributions

  // an unknown format is an error naming it and the known ones
  const std::string other = (dir / "other.json").string();
  std::ofstream(other) << R"({"format": "forest-tree-ensemble", "version": 1})";
  try {
    load_policy(other);
    FAIL() << "no error";
  } catch (const Error& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("forest-tree-ensemble"), std::string::npos) << m;
    EXPECT_NE(m.find("forestpilot-linear-model"), std::string::npos) << m;
  }
  // a second format registers without touching anything else
  struct Constant : Policy {
    PolicyInfo info_{"forest-tree-ensemble", 1, FeatureLayout::paper(5, 3), kTrained, ""};
    const PolicyInfo& info() const override { return info_; }
    double predict(const PolicyInput&) const override { return -0.25; }
  };
  register_policy_format("forest-tree-ensemble", [](const nlohmann::json&, const std::string&) {
    return std::make_shared<const Constant>();
  });
  const auto q = load_policy(other);
  EXPECT_EQ(q->attribution(), nullptr);
  PolicyPilot pilot(q, FeatureLayout::paper(5, 3), kTrained, false);
  std::vector<float> v(FeatureLayout::paper(5, 3).dim(), 0.0f);
  Observation obs;
  EXPECT_EQ(pilot.decide({obs, v, 0.0}), -0.25);
  std::filesystem::remove_all(dir);
}

TEST(PolicyRegistry, Version1FilesLoadWithAnUnknownCamera) {
  const auto dir = std::filesystem::temp_directory_path() / "forestpilot-registry-v1";
  std::filesystem::create_directories(dir);
  nlohmann::json j = small_model().to_json();
  j["version"] = 1;
  j.erase("camera");
  const std::string path = (dir / "v1.json").string();
  std::ofstream(path) << j.dump();
  const auto p = load_policy(path);
  EXPECT_FALSE(p->info().camera.has_value());
  EXPECT_EQ(p->info().version, 1);  // the file's version
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace forestpilot
