// The report of `forestpilot reproduce`: report.md with tables beside the paper's numbers, and
// figures as PNG (trajectory maps per iteration, camera frames with the policy's and the expert's
// commands, per-window feature contributions as arrows, contribution by command strength,
// distance per failure by iteration, failure types).
#pragma once

#include <functional>
#include <opencv2/core.hpp>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "forestpilot/learning/policy.hpp"

namespace forestpilot {

struct ReproduceResult;

// Each feature's contribution to the command (a policy's FeatureAttribution: for the linear model
// w_i (x_i - m_i) / s_i), summed per (window, group): out[window * groups + group], flight groups
// in window -1 (appended after the windows: out[windows * groups + group]).
std::vector<double> window_contributions(const FeatureAttribution& attribution,
                                         const FeatureLayout& layout, std::span<const float> x);

// A frame with the policy's command as a white vertical line and the expert's as a red one; a
// line at the centre means 0, at the left edge +1 (full left).
cv::Mat draw_command_lines(const cv::Mat& frame, double policy, double expert);

// A policy on pixels' saliency (FrameSaliency: |d command / d pixel|, CV_32F at the frame's size)
// over the frame as heat: dark where the command does not depend on the pixel, bright yellow where
// it depends most (scaled to the map's largest value).
cv::Mat draw_saliency(const cv::Mat& frame, const cv::Mat& saliency);

// Arrows of one group's (or all groups', group = -1) contributions at the window centres.
cv::Mat draw_contributions(const cv::Mat& frame, const FeatureLayout& layout,
                           const std::vector<double>& contributions, int group, double scale_px);

// Writes report.md and the figures into `dir`.
void write_report(const ReproduceResult& result, const std::string& dir,
                  const std::function<void(std::string_view)>& progress = {});

}  // namespace forestpilot
