#include "forestpilot/drivers/camera_source.hpp"

#include <spdlog/spdlog.h>

#include <chrono>
#include <cmath>
#include <filesystem>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>
#include <optional>
#include <thread>
#include <vector>

#include "forestpilot/core/error.hpp"
#include "forestpilot/drivers/h264.hpp"
#include "forestpilot/drivers/net.hpp"
#include "forestpilot/drivers/rtp_h264.hpp"
#include "forestpilot/drivers/url_query.hpp"

namespace forestpilot::drivers {

namespace {

const char* const kForms =
    "; use udp://:5600 (H.264 over RTP), v4l2:///dev/video0, rtsp://HOST:PORT/PATH or a video "
    "file (file:///path/line.mp4 or /path/line.mp4), with ?hfov=DEG&rate=HZ if need be";

// One of our query keys into `u`; false for a key that is not ours (an RTSP server's own).
bool parse_camera_key(std::string_view key, std::string_view value, const std::string& context,
                      CameraUrl& u) {
  if (key == "hfov")
    u.hfov_deg = parse_url_number(value, key, 0, 360, false, "an angle in (0, 360) deg", context);
  else if (key == "rate")
    u.rate_hz =
        parse_url_number(value, key, 0, 1000, true, "a frame rate in (0, 1000] Hz", context);
  else if (key == "width")
    u.width = parse_url_int(value, key, 1, 8192, "a width in pixels", context);
  else if (key == "height")
    u.height = parse_url_int(value, key, 1, 8192, "a height in pixels", context);
  else
    return false;
  return true;
}

// udp://[HOST]:PORT
void parse_rtp_address(std::string_view rest, const std::string& context, CameraUrl& u) {
  const auto colon = rest.rfind(':');
  if (colon == std::string_view::npos)
    throw Error(context + ": no port; e.g. udp://:5600 (every interface) or udp://127.0.0.1:5600");
  u.port = parse_url_port(rest.substr(colon + 1), "port", context, kForms);
  if (colon > 0) u.host = std::string(rest.substr(0, colon));
}

// --------------------------------------------------------------------------------------------
// H.264 over RTP on UDP

class RtpCamera : public CameraSource {
 public:
  explicit RtpCamera(const CameraUrl& url) : url_(url) {}
  ~RtpCamera() override {
    quit_ = true;
    if (thread_.joinable()) thread_.join();
  }
  void start(const LinkClock& clock, LatestFrame& frames) override {
    socket_ = UdpSocket::bind(url_.host, url_.port);
    thread_ = std::thread([this, &clock, &frames] { receive(clock, frames); });
  }
  std::string describe() const override {
    return "H.264 over RTP on UDP port " + std::to_string(url_.port);
  }
  std::int64_t frames() const override { return frames_; }

 private:
  void receive(const LinkClock& clock, LatestFrame& frames) {
    H264Decoder decoder;
    rtp::H264Depacketizer rtp;
    std::vector<std::uint8_t> buf(65536);
    while (!quit_) {
      const auto n = socket_.receive(buf, 0.1);
      if (!n || rtp.feed({buf.data(), *n}) == 0) continue;
      for (const auto& au : rtp.access_units())
        if (decoder.decode_access_unit(au.bytes)) {
          frames.put(decoder.latest(), decoder.frames() - 1, clock.now_s());
          frames_ = decoder.frames();
        }
    }
  }

  CameraUrl url_;
  UdpSocket socket_;
  std::thread thread_;
  std::atomic<bool> quit_{false};
  std::atomic<std::int64_t> frames_{0};
};

// --------------------------------------------------------------------------------------------
// OpenCV's VideoCapture: a V4L2 device, an RTSP stream, a video file

// A captured frame as the vehicle wants it: 8-bit BGR (from a grey, BGRA or 16-bit camera).
void to_bgr(cv::Mat& frame) {
  if (frame.depth() == CV_16U) frame.convertTo(frame, CV_8U, 1.0 / 256.0);
  if (frame.channels() == 1) cv::cvtColor(frame, frame, cv::COLOR_GRAY2BGR);
  if (frame.channels() == 4) cv::cvtColor(frame, frame, cv::COLOR_BGRA2BGR);
}

class CaptureCamera : public CameraSource {
 public:
  explicit CaptureCamera(const CameraUrl& url) : url_(url) {}
  ~CaptureCamera() override {
    quit_ = true;
    if (thread_.joinable()) thread_.join();
  }
  void start(const LinkClock& clock, LatestFrame& frames) override {
    open();
    thread_ = std::thread([this, &clock, &frames] { receive(clock, frames); });
  }
  std::string describe() const override {
    switch (url_.source) {
      case CameraUrl::Source::v4l2:
        return url_.where + " (V4L2)";
      case CameraUrl::Source::rtsp:
        return url_.where + " (RTSP)";
      default:
        return "the video file " + url_.where;
    }
  }
  std::int64_t frames() const override { return frames_; }

 private:
  bool is_file() const { return url_.source == CameraUrl::Source::file; }

  void open() {
    const std::string context = "--camera " + url_.text;
    if (url_.source != CameraUrl::Source::rtsp && !std::filesystem::exists(url_.where))
      throw Error(context + (is_file() ? ": no such file; give a video file's path"
                                       : ": no such device; is the camera plugged in? "
                                         "`v4l2-ctl --list-devices` (v4l-utils) lists them"));
    // an RTSP server that does not answer fails the open within 5 s, a stalled one each read
    // within 2 s, instead of FFmpeg's waiting without end
    const std::vector<int> timeouts = {cv::CAP_PROP_OPEN_TIMEOUT_MSEC, 5000,
                                       cv::CAP_PROP_READ_TIMEOUT_MSEC, 2000};
    if (url_.source == CameraUrl::Source::v4l2)
      capture_.open(url_.where, cv::CAP_V4L2);
    else
      capture_.open(url_.where, cv::CAP_FFMPEG, timeouts);
    if (!capture_.isOpened())
      throw Error(context + ": cannot open " + describe() +
                  (is_file() ? "; is it a video FFmpeg reads (ffprobe shows)?"
                   : url_.source == CameraUrl::Source::v4l2
                       ? "; is another program using it, and may this user read it (the video "
                         "group)?"
                       : "; is the server up and the address right (ffprobe ADDRESS tries it)?"));
    if (url_.width > 0) capture_.set(cv::CAP_PROP_FRAME_WIDTH, url_.width);
    if (url_.height > 0) capture_.set(cv::CAP_PROP_FRAME_HEIGHT, url_.height);
    // a file plays at the address's rate, else its own, as if the camera were live
    const double fps = capture_.get(cv::CAP_PROP_FPS);
    period_s_ = 1.0 / (url_.rate_hz > 0 ? url_.rate_hz : (fps > 0 && fps < 1000 ? fps : 30.0));
  }

  void receive(const LinkClock& clock, LatestFrame& frames) {
    cv::Mat frame;
    const double start_s = clock.now_s();
    while (!quit_) {
      if (!capture_.read(frame) || frame.empty()) {
        if (is_file()) {
          spdlog::info("--camera {}: the end of the file after {} frames", url_.text, frames_);
          return;  // no more frames: the drone's lost-video failsafe takes it from here
        }
        std::this_thread::sleep_for(std::chrono::milliseconds(10));
        continue;
      }
      if (is_file()) pace_until(start_s + static_cast<double>(frames_) * period_s_, clock);
      if (quit_) return;
      to_bgr(frame);
      frames.put(frame, frames_, clock.now_s());
      ++frames_;
    }
  }

  // Sleeps until `t_s` on `clock`, in short steps so that the destructor is not kept waiting.
  void pace_until(double t_s, const LinkClock& clock) const {
    while (!quit_) {
      const double wait = t_s - clock.now_s();
      if (wait <= 0) return;
      std::this_thread::sleep_for(std::chrono::duration<double>(std::min(wait, 0.05)));
    }
  }

  CameraUrl url_;
  cv::VideoCapture capture_;
  double period_s_ = 1.0 / 30.0;
  std::thread thread_;
  std::atomic<bool> quit_{false};
  std::atomic<std::int64_t> frames_{0};
};

}  // namespace

CameraUrl parse_camera_url(const std::string& text) {
  const std::string context = "--camera " + text;
  CameraUrl u;
  u.text = text;
  const auto sep = text.find("://");
  const std::string scheme = sep == std::string::npos ? "" : text.substr(0, sep);
  std::string_view rest(text);
  if (sep != std::string::npos) rest.remove_prefix(sep + 3);
  if (rest.empty()) throw Error(context + ": empty" + kForms);
  std::string_view query;
  if (const auto q = rest.find('?'); q != std::string_view::npos) {
    query = rest.substr(q + 1);
    rest = rest.substr(0, q);
  }
  // our keys are taken out of the query; an RTSP address keeps the server's own
  std::string server_query;
  for (const auto& [key, value] : url_query_items(query, context, kForms))
    if (!parse_camera_key(key, value, context, u)) {
      if (scheme != "rtsp")
        throw Error(context + ": unknown key '" + std::string(key) +
                    "'; the keys are hfov, rate, width and height");
      server_query.append(server_query.empty() ? "?" : "&").append(key).append("=").append(value);
    }
  if (scheme == "udp") {
    u.source = CameraUrl::Source::rtp;
    parse_rtp_address(rest, context, u);
  } else if (scheme == "v4l2") {
    u.source = CameraUrl::Source::v4l2;
    u.where = std::string(rest);
  } else if (scheme == "rtsp" || scheme == "rtsps") {
    u.source = CameraUrl::Source::rtsp;
    u.where = scheme + "://" + std::string(rest) + server_query;
  } else if (scheme == "file" || scheme.empty()) {
    u.source = CameraUrl::Source::file;
    u.where = std::string(rest);
  } else {
    throw Error(context + ": unknown camera '" + scheme + "'" + kForms);
  }
  return u;
}

CameraUrl rtp_camera_url(int port) {
  CameraUrl u;
  u.port = port;
  u.text = "udp://:" + std::to_string(port);
  return u;
}

std::unique_ptr<CameraSource> make_camera_source(const CameraUrl& url) {
  if (url.source == CameraUrl::Source::rtp) return std::make_unique<RtpCamera>(url);
  return std::make_unique<CaptureCamera>(url);
}

CameraSpec camera_spec(const CameraUrl& url, CameraSpec fallback) {
  if (url.width > 0) fallback.width = url.width;
  if (url.height > 0) fallback.height = url.height;
  if (url.hfov_deg > 0) fallback.hfov_deg = url.hfov_deg;
  if (url.rate_hz > 0) fallback.rate_hz = url.rate_hz;
  return fallback;
}

}  // namespace forestpilot::drivers
