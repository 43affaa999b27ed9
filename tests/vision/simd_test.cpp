// Tests src/forestpilot/vision/simd.cpp: choosing the kernels' instruction set, and that the
// baseline and the AVX2 copies of the per-pixel kernels give the same bits.
#include "forestpilot/vision/simd.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <vector>

#include "forestpilot/core/error.hpp"
#include "forestpilot/vision/feature_extractor.hpp"
#include "test_images.hpp"

namespace forestpilot {
namespace {

using simd::Isa;

// Runs the kernels with `isa` while alive, then with what ran before.
class ScopedIsa {
 public:
  explicit ScopedIsa(Isa isa) : before_(simd::active_isa()) { simd::set_isa(isa); }
  ~ScopedIsa() { simd::set_isa(before_); }
  ScopedIsa(const ScopedIsa&) = delete;
  ScopedIsa& operator=(const ScopedIsa&) = delete;

 private:
  Isa before_;
};

// The visual features (all groups) of a test frame after its predecessor, with the kernels of
// `isa`.
std::vector<float> features_with(Isa isa, int width, int height) {
  const ScopedIsa scoped(isa);
  EXPECT_EQ(simd::active_isa(), isa);
  const cv::Mat prev = testing::forest_like_frame(width, height, 3);
  const cv::Mat frame = testing::shifted(prev, 1.5, 0.5);
  FeatureExtractor fx;
  std::vector<float> v(fx.layout().visual_dim(), -1.0f);
  fx.compute(prev, v);
  fx.compute(frame, v);
  return v;
}

// The baseline half runs everywhere; the AVX2 half only where the CPU has AVX2.
void expect_same_bits(const std::vector<float>& baseline, const std::vector<float>& avx2) {
  ASSERT_EQ(baseline.size(), avx2.size());
  for (std::size_t i = 0; i < baseline.size(); ++i)
    ASSERT_EQ(0, std::memcmp(&baseline[i], &avx2[i], sizeof(float)))
        << "feature " << FeatureExtractor().layout().feature_name(static_cast<int>(i))
        << ": baseline " << baseline[i] << ", avx2 " << avx2[i];
  EXPECT_EQ(0, std::memcmp(baseline.data(), avx2.data(), baseline.size() * sizeof(float)));
}

void expect_filled(const std::vector<float>& v) {
  for (std::size_t i = 0; i < v.size(); ++i) ASSERT_TRUE(std::isfinite(v[i]) && v[i] >= 0) << i;
}

TEST(Simd, BaselineAndAvx2KernelsGiveBitIdenticalFeaturesAt320x240) {
  const auto baseline = features_with(Isa::baseline, 320, 240);
  expect_filled(baseline);
  if (!simd::supported(Isa::avx2)) GTEST_SKIP() << "no AVX2 here: only the baseline kernels ran";
  expect_same_bits(baseline, features_with(Isa::avx2, 320, 240));
}

TEST(Simd, BaselineAndAvx2KernelsGiveBitIdenticalFeaturesAt640x360) {
  const auto baseline = features_with(Isa::baseline, 640, 360);
  expect_filled(baseline);
  if (!simd::supported(Isa::avx2)) GTEST_SKIP() << "no AVX2 here: only the baseline kernels ran";
  expect_same_bits(baseline, features_with(Isa::avx2, 640, 360));
}

TEST(Simd, EnvironmentSettingPicksTheKernels) {
  const Isa best = simd::supported(Isa::avx2) ? Isa::avx2 : Isa::baseline;
  EXPECT_EQ(simd::isa_from_environment(nullptr), best);
  EXPECT_EQ(simd::isa_from_environment(""), best);
  EXPECT_EQ(simd::isa_from_environment("auto"), best);
  EXPECT_EQ(simd::isa_from_environment("baseline"), Isa::baseline);
  if (simd::supported(Isa::avx2))
    EXPECT_EQ(simd::isa_from_environment("avx2"), Isa::avx2);
  else
    EXPECT_THROW(simd::isa_from_environment("avx2"), Error);
  try {
    simd::isa_from_environment("avx512");
    FAIL() << "an unknown setting must be an error";
  } catch (const Error& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("FORESTPILOT_SIMD=avx512"), std::string::npos) << what;
    EXPECT_NE(what.find("baseline"), std::string::npos) << what;
  }
}

TEST(Simd, SetIsaSwitchesAndRefusesWhatCannotRun) {
  EXPECT_TRUE(simd::supported(Isa::baseline));
  {
    const ScopedIsa scoped(Isa::baseline);
    EXPECT_EQ(simd::active_isa(), Isa::baseline);
  }
  if (simd::supported(Isa::avx2)) {
    const ScopedIsa scoped(Isa::avx2);
    EXPECT_EQ(simd::active_isa(), Isa::avx2);
  } else {
    EXPECT_THROW(simd::set_isa(Isa::avx2), Error);
  }
  EXPECT_STREQ(simd::to_string(Isa::baseline), "baseline");
  EXPECT_STREQ(simd::to_string(Isa::avx2), "avx2");
}

}  // namespace
}  // namespace forestpilot
