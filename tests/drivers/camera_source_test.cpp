#include "forestpilot/drivers/camera_source.hpp"

#include <gtest/gtest.h>

#include <chrono>
#include <thread>

#include "../support/temp_dir.hpp"
#include "forestpilot/core/error.hpp"
#include "test_video.hpp"

namespace forestpilot::drivers {
namespace {

std::string parse_error(const std::string& text) {
  try {
    parse_camera_url(text);
  } catch (const Error& e) {
    return e.what();
  }
  return "no error";
}

TEST(CameraUrl, EverySourceParsesWithItsCameraKeys) {
  const CameraUrl rtp = parse_camera_url("udp://:5601?hfov=93&rate=15");
  EXPECT_EQ(rtp.source, CameraUrl::Source::rtp);
  EXPECT_EQ(rtp.host, "0.0.0.0");
  EXPECT_EQ(rtp.port, 5601);
  EXPECT_DOUBLE_EQ(rtp.hfov_deg, 93.0);
  EXPECT_DOUBLE_EQ(rtp.rate_hz, 15.0);
  EXPECT_EQ(parse_camera_url("udp://127.0.0.1:5600").host, "127.0.0.1");

  const CameraUrl v4l2 = parse_camera_url("v4l2:///dev/video2?width=640&height=360");
  EXPECT_EQ(v4l2.source, CameraUrl::Source::v4l2);
  EXPECT_EQ(v4l2.where, "/dev/video2");
  EXPECT_EQ(v4l2.width, 640);
  EXPECT_EQ(v4l2.height, 360);
  const CameraSpec spec = camera_spec(v4l2, CameraSpec{640, 480, 30.0, 90.0});
  EXPECT_EQ(spec.height, 360);
  EXPECT_DOUBLE_EQ(spec.hfov_deg, 90.0);

  // the server's own keys stay in an RTSP address; ours are taken out
  const CameraUrl rtsp = parse_camera_url("rtsp://10.0.0.2:8554/cam?hfov=80&tcp=1");
  EXPECT_EQ(rtsp.source, CameraUrl::Source::rtsp);
  EXPECT_EQ(rtsp.where, "rtsp://10.0.0.2:8554/cam?tcp=1");
  EXPECT_DOUBLE_EQ(rtsp.hfov_deg, 80.0);

  EXPECT_EQ(parse_camera_url("file:///tmp/a.mp4").where, "/tmp/a.mp4");
  const CameraUrl path = parse_camera_url("/tmp/line.avi?rate=10");
  EXPECT_EQ(path.source, CameraUrl::Source::file);
  EXPECT_EQ(path.where, "/tmp/line.avi");
  EXPECT_DOUBLE_EQ(path.rate_hz, 10.0);
}

TEST(CameraUrl, BadAddressesNameWhatIsWrong) {
  EXPECT_NE(parse_error("http://x/cam").find("unknown camera 'http'"), std::string::npos);
  EXPECT_NE(parse_error("udp://:0").find("port '0' is not a port in 1-65535"), std::string::npos);
  EXPECT_NE(parse_error("udp://5600").find("no port"), std::string::npos);
  EXPECT_NE(parse_error("v4l2:///dev/video0?fov=90").find("unknown key 'fov'"), std::string::npos);
  EXPECT_NE(parse_error("/tmp/a.mp4?hfov=400").find("hfov '400' is not an angle"),
            std::string::npos);
  EXPECT_NE(parse_error("file://").find("--camera file://: empty"), std::string::npos);
  EXPECT_NE(parse_error("v4l2:///dev/video0?width=640.5").find("width '640.5' is not a width"),
            std::string::npos);
}

std::string start_error(const std::string& text) {
  LinkClock clock;
  LatestFrame frames;
  try {
    make_camera_source(parse_camera_url(text))->start(clock, frames);
  } catch (const Error& e) {
    return e.what();
  }
  return "no error";
}

TEST(CameraSource, AMissingFileOrDeviceIsNamedWithTheFix) {
  EXPECT_NE(start_error("/nonexistent/line.mp4").find("no such file"), std::string::npos);
  EXPECT_NE(start_error("v4l2:///dev/video97").find("no such device; is the camera plugged in?"),
            std::string::npos);
  testing::TempDir dir("camera_bad");
  testing::write_text(dir.path("not_a_video.mp4"), "forestpilot: not a video");
  EXPECT_NE(start_error(dir.path("not_a_video.mp4")).find("cannot open"), std::string::npos);
}

// A video file plays at its frame rate, as a live camera would, every frame in order, and then
// stops (the drone's lost-video failsafe takes over). Polled as the vehicle does: a busy machine
// may see only the latest of several frames, never one before its time.
TEST(CameraSource, AVideoFilePlaysEveryFrameAtItsRateThenStops) {
  testing::TempDir dir("camera_file");
  const std::string path = dir.path("line.avi");
  constexpr int kFrames = 8;
  constexpr double kRateHz = 20.0;
  ASSERT_TRUE(testing::write_test_video(path, kFrames, kRateHz));
  LinkClock clock;
  LatestFrame frames;
  auto camera = make_camera_source(parse_camera_url(path));
  const double start_s = clock.now_s();
  camera->start(clock, frames);
  std::int64_t seen = -1;
  cv::Mat frame;
  const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(5);
  while (seen < kFrames - 1 && std::chrono::steady_clock::now() < until) {
    std::int64_t index = 0;
    double t = 0;
    if (frames.get(seen, frame, index, t)) {
      EXPECT_GT(index, seen);  // in order
      EXPECT_NEAR(frame.at<cv::Vec3b>(60, 80)[0], testing::test_video_colour(int(index))[0], 8);
      EXPECT_GE(t - start_s, index / kRateHz - 0.01) << "frame " << index << " before its time";
      seen = index;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  EXPECT_EQ(seen, kFrames - 1);
  EXPECT_EQ(frame.cols, 160);
  std::this_thread::sleep_for(std::chrono::milliseconds(150));
  EXPECT_EQ(camera->frames(), kFrames);  // every frame, and no more
}

}  // namespace
}  // namespace forestpilot::drivers
