// The camera of a companion computer, apart from the autopilot's link: the `--camera` of fly,
// dagger and evaluate with a drone whose kind takes one (DroneKind::separate_camera: the MAVLink
// autopilots, mavlink_link.hpp).
//
//     udp://:5600                 H.264 over RTP (rtp_h264.hpp) on this computer's UDP port 5600,
//     udp://127.0.0.1:5600        bound to every interface or to one; the default, what PX4's
//                                 simulated camera and `gst-launch-1.0 ... ! rtph264pay !
//                                 udpsink port=5600` send
//     v4l2:///dev/video0          a USB or CSI camera through Video4Linux2 (OpenCV's V4L2 backend)
//     rtsp://HOST:8554/stream     an RTSP server (an IP camera, mediamtx), through FFmpeg
//     file:///home/me/line.mp4    a video file through FFmpeg, played at its frame rate as if it
//     /home/me/line.mp4           were live (a path without a scheme is a file); at its end the
//                                 frames stop, and the drone's lost-video failsafe lands it
//
// Query keys, for every source: `hfov` (degrees) and `rate` (Hz) state the camera's field of view
// and frame rate (the policy's camera check compares them with the policy's); `width` and `height`
// ask a V4L2 camera for that capture size. Frames go to the vehicle as 8-bit BGR at the stream's
// size; the vehicle resizes them to the policy's camera.
#pragma once

#include <atomic>
#include <memory>
#include <string>

#include "forestpilot/core/camera.hpp"
#include "forestpilot/drivers/latest_frame.hpp"
#include "forestpilot/drivers/link_clock.hpp"

namespace forestpilot::drivers {

struct CameraUrl {
  enum class Source { rtp, v4l2, rtsp, file };
  Source source = Source::rtp;
  std::string host = "0.0.0.0";  // rtp: the address bound
  int port = 5600;               // rtp: the UDP port
  std::string where;             // v4l2: the device; rtsp: the whole address; file: the path
  double hfov_deg = 0.0;         // 0: the drone kind's camera
  double rate_hz = 0.0;          // 0: the stream's (a file's own rate, the kind's camera)
  int width = 0, height = 0;     // v4l2: the capture size asked (0: the device's)
  std::string text;              // as given, for messages
};

// Parses a --camera address. Throws forestpilot::Error naming it, what is wrong (an unknown
// scheme, a port outside 1-65535, an unknown query key, a value out of range) and the valid forms.
CameraUrl parse_camera_url(const std::string& text);

// RTP on `port` of every interface: the MAVLink links' camera when no --camera is given.
CameraUrl rtp_camera_url(int port);

// A camera receiving on its own thread into a LatestFrame, from start() until its destructor.
class CameraSource {
 public:
  virtual ~CameraSource() = default;
  // Opens the camera and starts receiving; frames carry `clock`'s receive times. Throws
  // forestpilot::Error naming the camera, the reason and the fix when it cannot be opened (a
  // missing device or file, a port taken, an RTSP server that does not answer within 5 s).
  virtual void start(const LinkClock& clock, LatestFrame& frames) = 0;
  // What is expected where, for the link check: "H.264 over RTP on UDP port 5600".
  virtual std::string describe() const = 0;
  // Frames decoded so far.
  virtual std::int64_t frames() const = 0;
};

std::unique_ptr<CameraSource> make_camera_source(const CameraUrl& url);

// The camera of `url` as the stream will arrive: `fallback` (the drone kind's camera) with the
// address's size, rate and field of view where it gives them.
CameraSpec camera_spec(const CameraUrl& url, CameraSpec fallback);

}  // namespace forestpilot::drivers
