#include "reference_features.hpp"

#include <algorithm>
#include <cmath>
#include <opencv2/imgproc.hpp>
#include <opencv2/video/tracking.hpp>

#include "forestpilot/vision/windows.hpp"

namespace forestpilot::testing {
namespace {

cv::Mat plane(const cv::Mat& ycrcb, int channel) {
  cv::Mat p;
  cv::extractChannel(ycrcb, p, channel);
  p.convertTo(p, CV_64F, 1.0 / 255.0);
  return p;
}

}  // namespace

std::vector<double> reference_visual_features(const cv::Mat& bgr, const cv::Mat& previous,
                                              const FeatureOptions& options) {
  const FeatureLayout layout = options.layout();
  const WindowGrid g = make_window_grid(bgr.cols, bgr.rows, options.grid_x, options.grid_y);
  std::vector<double> out(layout.visual_dim(), 0.0);
  cv::Mat ycrcb;
  cv::cvtColor(bgr, ycrcb, cv::COLOR_BGR2YCrCb);
  const cv::Mat Y = plane(ycrcb, 0), Cr = plane(ycrcb, 1), Cb = plane(ycrcb, 2);
  const double npix = double(g.width) * g.height;

  // structure tensor per pixel (float, as the spec's OpenCV calls)
  cv::Mat yf, ix, iy;
  Y.convertTo(yf, CV_32F);
  cv::Sobel(yf, ix, CV_32F, 1, 0, 3, 1.0 / 8, 0, cv::BORDER_REFLECT_101);
  cv::Sobel(yf, iy, CV_32F, 0, 1, 3, 1.0 / 8, 0, cv::BORDER_REFLECT_101);
  cv::Mat jxx = ix.mul(ix), jxy = ix.mul(iy), jyy = iy.mul(iy);
  for (cv::Mat* m : {&jxx, &jxy, &jyy}) cv::GaussianBlur(*m, *m, cv::Size(0, 0), 1.0);

  // Laws responses
  const cv::Mat L = (cv::Mat_<double>(1, 3) << 1, 2, 1), E = (cv::Mat_<double>(1, 3) << -1, 0, 1),
                S = (cv::Mat_<double>(1, 3) << -1, 2, -1);
  auto response = [&](const cv::Mat& img, const cv::Mat& a, const cv::Mat& b) {
    cv::Mat k = a.t() * b, r;
    cv::filter2D(img, r, CV_64F, k, cv::Point(-1, -1), 0, cv::BORDER_REFLECT_101);
    return cv::Mat(cv::abs(r));
  };
  std::vector<cv::Mat> laws = {response(Y, L, L) / 16,
                               response(Cr, L, L) / 16,
                               response(Cb, L, L) / 16,
                               (response(Y, L, E) + response(Y, E, L)) / 2,
                               (response(Y, L, S) + response(Y, S, L)) / 2,
                               response(Y, E, E),
                               (response(Y, E, S) + response(Y, S, E)) / 2,
                               response(Y, S, S)};

  cv::Mat flow;
  if (!previous.empty() && previous.size() == bgr.size()) {
    cv::Mat py, cy;
    cv::cvtColor(previous, py, cv::COLOR_BGR2YCrCb);
    cv::extractChannel(py, py, 0);
    cv::extractChannel(ycrcb, cy, 0);
    cv::DISOpticalFlow::create(cv::DISOpticalFlow::PRESET_ULTRAFAST)->calc(py, cy, flow);
  }

  const double R = std::sqrt(double(g.width) * g.width + double(g.height) * g.height) / 2;
  const double cxw = (g.width - 1) / 2.0, cyw = (g.height - 1) / 2.0;
  for (int wy = 0; wy < g.ny; ++wy)
    for (int wx = 0; wx < g.nx; ++wx) {
      const int win = wy * g.nx + wx, x0 = g.x0(wx), y0 = g.y0(wy);
      auto slot = [&](std::string_view name) {
        const int gi = layout.find_group(name);
        return gi < 0 ? -1 : layout.offset(gi, win);
      };
      if (const int o = slot(kRadon); o >= 0)
        for (int k = 0; k < 15; ++k) {
          const double th = k * 12.0 * M_PI / 180.0;
          std::vector<double> bins(15, 0.0);
          for (int y = 0; y < g.height; ++y)
            for (int x = 0; x < g.width; ++x) {
              const double s = (x - cxw) * std::cos(th) + (y - cyw) * std::sin(th);
              const int b = std::clamp(int(std::floor((s + R) / (2 * R / 15))), 0, 14);
              bins[b] += Y.at<double>(y0 + y, x0 + x);
            }
          std::sort(bins.begin(), bins.end(), std::greater<>());
          out[o + 2 * k] = bins[0] / npix;
          out[o + 2 * k + 1] = bins[1] / npix;
        }
      if (const int o = slot(kStructureTensor); o >= 0)
        for (int y = y0; y < y0 + g.height; ++y)
          for (int x = x0; x < x0 + g.width; ++x) {
            const double a = jxx.at<float>(y, x), b = jxy.at<float>(y, x), c = jyy.at<float>(y, x);
            const double l1 = (a + c) / 2 + std::sqrt((a - c) * (a - c) / 4 + b * b);
            double phi = std::atan2(2 * b, a - c) / 2;
            if (phi < 0) phi += M_PI;
            const int bin = std::min(14, int(std::floor(15 * phi / M_PI)));
            out[o + bin] += l1 / npix;
          }
      if (const int o = slot(kLaws); o >= 0)
        for (int k = 0; k < 8; ++k)
          out[o + k] = cv::mean(laws[k](cv::Rect(x0, y0, g.width, g.height)))[0];
      if (const int o = slot(kFlow); o >= 0 && !flow.empty()) {
        double mn = 1e300, mx = 0, sm = 0, sx = 0, sx2 = 0, sy = 0, sy2 = 0;
        for (int y = y0; y < y0 + g.height; ++y)
          for (int x = x0; x < x0 + g.width; ++x) {
            const cv::Vec2f f = flow.at<cv::Vec2f>(y, x);
            const double m = std::hypot(f[0], f[1]);
            mn = std::min(mn, m);
            mx = std::max(mx, m);
            sm += m;
            sx += f[0];
            sx2 += double(f[0]) * f[0];
            sy += f[1];
            sy2 += double(f[1]) * f[1];
          }
        out[o] = mn;
        out[o + 1] = mx;
        out[o + 2] = sm / npix;
        out[o + 3] = std::sqrt(std::max(0.0, sx2 / npix - (sx / npix) * (sx / npix)));
        out[o + 4] = std::sqrt(std::max(0.0, sy2 / npix - (sy / npix) * (sy / npix)));
      }
    }
  return out;
}

}  // namespace forestpilot::testing
