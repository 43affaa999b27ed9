// The H.264 codec of the drones' video, through libavcodec: an Annex-B byte stream (start codes
// 00 00 00 01 / 00 00 01 before every NAL unit), as the Tello sends it over UDP and the
// AR.Drone 2.0 inside PaVE frames.
//
// H264Encoder (the emulators' camera) encodes 8-bit BGR frames with libx264, preset ultrafast, tune
// zerolatency, no B-frames, no scene-cut keyframes: one access unit out per frame in, with no
// delay, an IDR every `gop` frames and the SPS and PPS repeated before every IDR, so a decoder that
// joins late or lost data recovers at the next keyframe.
//
// H264Decoder (the drivers' camera) turns the byte stream back into BGR frames. It runs on the
// calling thread only (libavcodec thread_count 1, low-delay flag), so one core gives its latency
// and the same bytes always give the same pixels. Corrupt or missing data is counted (errors()),
// never thrown: the link is lossy; the H.264 decoder conceals damaged slices and is whole again at
// the next IDR.
//
// Both classes hold the FFmpeg state behind a pointer (no FFmpeg type in this header), are
// move-only and not thread-safe (one object per thread). Constructing either sets libav's global
// log level to fatal-only, once per process, so a lossy link does not flood stderr with the
// decoder's concealment messages.
//
//     H264Encoder enc({.width = 640, .height = 360});
//     H264Decoder dec;
//     bool key = false;
//     const auto au = enc.encode(frame, &key);
//     if (dec.decode_access_unit(au)) show(dec.latest());
#pragma once

#include <cstdint>
#include <memory>
#include <opencv2/core/mat.hpp>
#include <span>
#include <string>

#include "forestpilot/core/validity.hpp"

namespace forestpilot::drivers {

struct H264EncoderOptions {
  int width = 640;      // pixels, even, 16-4096
  int height = 360;     // pixels, even, 16-4096
  double rate_hz = 30;  // frames per second (rate control and stream timing), 1-240
  int gop = 30;         // an IDR every `gop` frames (1: every frame), 1-1000
  int crf = 23;         // x264 constant rate factor: 0 lossless ... 51 worst; 23 is x264's default
  // The offending field and why, when the options cannot work.
  Validity is_valid() const;
};

class H264Encoder {
 public:
  // Throws forestpilot::Error when the options are invalid (naming the field) or libavcodec has no
  // libx264 encoder (naming the package to install).
  explicit H264Encoder(const H264EncoderOptions& options);
  ~H264Encoder();
  H264Encoder(H264Encoder&&) noexcept;
  H264Encoder& operator=(H264Encoder&&) noexcept;

  const H264EncoderOptions& options() const;

  // Encodes one 8-bit BGR frame (CV_8UC3) of the configured size into one access unit and returns
  // its Annex-B bytes, valid until the next call. `keyframe`, when given, tells whether it is an
  // IDR (which then begins with the SPS and PPS). Throws forestpilot::Error for a frame of another
  // type or size. Frame n (from 0) is an IDR when n % gop == 0.
  std::span<const std::uint8_t> encode(const cv::Mat& bgr, bool* keyframe = nullptr);

  // Frames encoded so far.
  std::int64_t frames() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

class H264Decoder {
 public:
  // Output frames are 8-bit BGR of the stream's size or, when out_width and out_height are both
  // > 0, resized to out_width x out_height in the same pass as the YUV -> BGR conversion (one
  // sws_scale: area averaging when shrinking, bilinear when growing). Throws forestpilot::Error
  // when libavcodec has no H.264 decoder or the output size is negative.
  explicit H264Decoder(int out_width = 0, int out_height = 0);
  ~H264Decoder();
  H264Decoder(H264Decoder&&) noexcept;
  H264Decoder& operator=(H264Decoder&&) noexcept;

  // Feeds any chunk of the byte stream (a Tello UDP datagram, a PaVE payload, a file's bytes): an
  // internal parser (av_parser) cuts it into access units and decodes each one it completes.
  // Returns the number of frames decoded by this call. The parser completes an access unit when the
  // next one begins, so without flush() a frame comes out one frame late.
  int feed(std::span<const std::uint8_t> bytes);

  // Ends the access unit being fed (the transport knows it is complete, e.g. the Tello's datagram
  // shorter than 1460 bytes, or the end of a file) and decodes it. Returns the frames decoded.
  int flush();

  // Decodes one complete access unit (PaVE gives whole frames), bypassing the parser (which must
  // hold nothing: do not mix with a partly fed access unit). True when a frame came out.
  bool decode_access_unit(std::span<const std::uint8_t> au);

  // The latest decoded frame (CV_8UC3 BGR; the same buffer is rewritten by each frame, so copy it
  // to keep it); empty before the first frame.
  const cv::Mat& latest() const;
  // Frames decoded so far; grows by one with every frame.
  std::int64_t frames() const;
  // Access units the decoder rejected, plus frames it output with concealed damage (missing
  // slices, missing references). Frames before the first IDR are dropped by the decoder, uncounted.
  std::int64_t errors() const;
  // The stream's size from its last decoded frame; 0 before the first frame.
  int stream_width() const;
  int stream_height() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace forestpilot::drivers
