#include "forestpilot/vision/feature_extractor.hpp"

#include <opencv2/imgproc.hpp>

#include "forestpilot/core/error.hpp"
#include "forestpilot/core/stopwatch.hpp"
#include "forestpilot/vision/flow.hpp"
#include "forestpilot/vision/laws.hpp"
#include "forestpilot/vision/radon.hpp"
#include "forestpilot/vision/simd.hpp"
#include "forestpilot/vision/structure_tensor.hpp"
#include "forestpilot/vision/windows.hpp"

namespace forestpilot {

FlowMethod parse_flow_method(const std::string& text, const std::string& option) {
  if (text == "dis") return FlowMethod::dis_ultrafast;
  if (text == "farneback") return FlowMethod::farneback;
  if (text == "tvl1") return FlowMethod::tvl1;
  throw Error(option + " '" + text + "': unknown optical flow method; use dis, farneback or tvl1");
}

std::string to_string(FlowMethod method) {
  switch (method) {
    case FlowMethod::dis_ultrafast:
      return "dis";
    case FlowMethod::farneback:
      return "farneback";
    case FlowMethod::tvl1:
      return "tvl1";
  }
  return "?";
}

Validity FeatureOptions::is_valid() const {
  if (grid_x < 1)
    return Invalid{"grid_x", "must be at least 1 (got " + std::to_string(grid_x) + ")"};
  if (grid_y < 1)
    return Invalid{"grid_y", "must be at least 1 (got " + std::to_string(grid_y) + ")"};
  if (memory_s.size() > 8) return Invalid{"memory_s", "must hold at most 8 time constants"};
  for (std::size_t i = 0; i < memory_s.size(); ++i) {
    if (!(memory_s[i] > 0.0 && memory_s[i] <= 60.0))
      return Invalid{"memory_s",
                     "must be in (0, 60] s (got " + std::to_string(memory_s[i]) + " s)"};
    if (i > 0 && !(memory_s[i] > memory_s[i - 1])) return Invalid{"memory_s", "must be increasing"};
  }
  if (!(lookahead_s >= 0.0 && lookahead_s <= 1.0))
    return Invalid{"lookahead_s",
                   "must be in [0, 1] s (got " + std::to_string(lookahead_s) + " s)"};
  return {};
}

FeatureLayout FeatureOptions::layout() const {
  const FeatureLayout paper = FeatureLayout::paper(grid_x, grid_y, groups);
  if (memory_s.empty() && lookahead_s == 0.0) return paper;
  std::vector<FeatureGroup> all = paper.groups();
  for (const double tau : memory_s)
    all.push_back({seconds_group_name(kMemoryPrefix, tau), grid_x * paper.window_stride(), false});
  if (lookahead_s > 0.0) {
    all.push_back(
        {seconds_group_name(kAheadHistoryPrefix, lookahead_s), kCommandHistorySize, false});
    all.push_back({seconds_group_name(kAheadDriftPrefix, lookahead_s), 1, false});
  }
  return FeatureLayout(grid_x, grid_y, std::move(all));
}

struct FeatureExtractor::Impl {
  FeatureOptions options;
  FeatureLayout layout;
  WindowGrid grid;
  bool prepared = false;
  // slots of the visual groups (-1 when off)
  int radon_offset = -1, tensor_offset = -1, laws_offset = -1, flow_offset = -1;

  cv::Mat ycrcb, y, cr, cb;
  RadonFeatures radon;
  StructureTensorFeatures tensor;
  LawsFeatures laws;
  FlowFeatures flow;
  FeatureTimings timings;

  explicit Impl(const FeatureOptions& o) : options(o), layout(o.layout()), flow(o.flow_method) {
    auto offset_of = [&](std::string_view name) {
      const int g = layout.find_group(name);
      return g < 0 ? -1 : layout.offset(g, 0);
    };
    radon_offset = offset_of(kRadon);
    tensor_offset = offset_of(kStructureTensor);
    laws_offset = offset_of(kLaws);
    flow_offset = offset_of(kFlow);
  }

  void prepare(int width, int height) {
    grid = make_window_grid(width, height, options.grid_x, options.grid_y);
    if (radon_offset >= 0) radon.prepare(grid);
    if (tensor_offset >= 0) tensor.prepare(grid);
    if (laws_offset >= 0) laws.prepare(grid);
    if (flow_offset >= 0) flow.prepare(grid);
    prepared = true;
  }

  WindowSlots slots(std::span<float> out, int offset) const {
    return {out.data(), layout.window_stride(), offset};
  }
};

FeatureExtractor::FeatureExtractor(const FeatureOptions& options) {
  if (const Validity v = options.is_valid(); !v) throw Error("feature options: " + v.message());
  simd::active_isa();  // a bad FORESTPILOT_SIMD is an error here, not at the first frame
  impl_ = std::make_unique<Impl>(options);
}

FeatureExtractor::~FeatureExtractor() = default;
FeatureExtractor::FeatureExtractor(FeatureExtractor&&) noexcept = default;
FeatureExtractor& FeatureExtractor::operator=(FeatureExtractor&&) noexcept = default;

const FeatureOptions& FeatureExtractor::options() const {
  return impl_->options;
}
const FeatureLayout& FeatureExtractor::layout() const {
  return impl_->layout;
}
const FeatureTimings& FeatureExtractor::last_timings() const {
  return impl_->timings;
}

void FeatureExtractor::reset() {
  impl_->flow.reset();
}

void FeatureExtractor::compute(const cv::Mat& bgr, std::span<float> out) {
  Impl& m = *impl_;
  if (bgr.empty() || bgr.type() != CV_8UC3)
    throw Error("camera frame: expected an 8-bit, 3-channel BGR image, got " +
                (bgr.empty() ? std::string("an empty image")
                             : "type " + std::to_string(bgr.type()) + " with " +
                                   std::to_string(bgr.channels()) + " channels"));
  if (static_cast<int>(out.size()) < m.layout.visual_dim())
    throw Error("feature buffer holds " + std::to_string(out.size()) + " values; the layout (" +
                m.layout.describe() + ") needs " + std::to_string(m.layout.visual_dim()));
  if (!m.prepared || bgr.cols != m.grid.image_width || bgr.rows != m.grid.image_height)
    m.prepare(bgr.cols, bgr.rows);

  Stopwatch total, stage;
  FeatureTimings& t = m.timings;

  // channels: Y, Cr, Cb as 8-bit planes (OpenCV's COLOR_BGR2YCrCb)
  cv::cvtColor(bgr, m.ycrcb, cv::COLOR_BGR2YCrCb);
  cv::Mat planes[3] = {m.y, m.cr, m.cb};  // headers sharing the planes' buffers
  cv::split(m.ycrcb, planes);
  m.y = planes[0];
  m.cr = planes[1];
  m.cb = planes[2];
  t.color_s = stage.lap();

  // the four visual groups, each written into its slots of every window
  t.radon_s = t.structure_tensor_s = t.laws_s = t.flow_s = 0.0;
  if (m.radon_offset >= 0) {
    m.radon.compute(m.y, m.slots(out, m.radon_offset));
    t.radon_s = stage.lap();
  }
  if (m.tensor_offset >= 0) {
    m.tensor.compute(m.y, m.slots(out, m.tensor_offset));
    t.structure_tensor_s = stage.lap();
  }
  if (m.laws_offset >= 0) {
    m.laws.compute(m.y, m.cr, m.cb, m.slots(out, m.laws_offset));
    t.laws_s = stage.lap();
  }
  if (m.flow_offset >= 0) {
    m.flow.compute(m.y, m.slots(out, m.flow_offset));
    t.flow_s = stage.lap();
  }
  t.total_s = total.elapsed();
}

}  // namespace forestpilot
