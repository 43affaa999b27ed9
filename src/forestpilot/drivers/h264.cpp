#include "forestpilot/drivers/h264.hpp"

extern "C" {
#include <libavcodec/avcodec.h>
#include <libavutil/frame.h>
#include <libavutil/log.h>
#include <libavutil/opt.h>
#include <libswscale/swscale.h>
}

#include <algorithm>
#include <cmath>
#include <cstring>
#include <mutex>
#include <vector>

#include "forestpilot/core/error.hpp"

namespace forestpilot::drivers {

namespace {

// libav reports damaged slices at AV_LOG_ERROR; on a lossy link they are expected and counted.
void quiet_libav() {
  static std::once_flag once;
  std::call_once(once, [] { av_log_set_level(AV_LOG_FATAL); });
}

std::string av_reason(int err) {
  char text[AV_ERROR_MAX_STRING_SIZE] = {};
  av_strerror(err, text, sizeof(text));
  return text;
}

struct CodecContextFree {
  void operator()(AVCodecContext* c) const { avcodec_free_context(&c); }
};
struct FrameFree {
  void operator()(AVFrame* f) const { av_frame_free(&f); }
};
struct PacketFree {
  void operator()(AVPacket* p) const { av_packet_free(&p); }
};
struct ParserFree {
  void operator()(AVCodecParserContext* p) const { av_parser_close(p); }
};
struct SwsFree {
  void operator()(SwsContext* s) const { sws_freeContext(s); }
};

using CodecContextPtr = std::unique_ptr<AVCodecContext, CodecContextFree>;
using FramePtr = std::unique_ptr<AVFrame, FrameFree>;
using PacketPtr = std::unique_ptr<AVPacket, PacketFree>;
using ParserPtr = std::unique_ptr<AVCodecParserContext, ParserFree>;
using SwsPtr = std::unique_ptr<SwsContext, SwsFree>;

}  // namespace

// ---- H264EncoderOptions ----

Validity H264EncoderOptions::is_valid() const {
  const std::string size = std::to_string(width) + "x" + std::to_string(height);
  const auto outside = [](int side) { return side < 16 || side > 4096; };
  if (outside(width) || outside(height))
    return Invalid{outside(width) ? "width" : "height",
                   "of " + size + " is outside 16x16-4096x4096; use e.g. 640x360 or 960x720"};
  if (width % 2 != 0 || height % 2 != 0)
    return Invalid{width % 2 != 0 ? "width" : "height",
                   "of " + size + " is odd; H.264 4:2:0 needs even sizes, e.g. 640x360 or 960x720"};
  if (!(rate_hz >= 1.0 && rate_hz <= 240.0))
    return Invalid{"rate_hz", std::to_string(rate_hz) + " Hz is outside 1-240; the Tello sends 30"};
  if (gop < 1 || gop > 1000)
    return Invalid{"gop", std::to_string(gop) + " is outside 1-1000 frames; use e.g. 30"};
  if (crf < 0 || crf > 51)
    return Invalid{"crf", std::to_string(crf) + " is outside 0-51; x264's default is 23"};
  return {};
}

// ---- H264Encoder ----

struct H264Encoder::Impl {
  H264EncoderOptions options;
  CodecContextPtr ctx;
  FramePtr frame;
  PacketPtr packet;
  SwsPtr to_yuv;
  std::vector<std::uint8_t> out;
  std::int64_t frames = 0;
};

H264Encoder::H264Encoder(const H264EncoderOptions& options) : impl_(std::make_unique<Impl>()) {
  quiet_libav();
  if (const Validity v = options.is_valid(); !v) throw Error("H.264 encoder: " + v.message());
  impl_->options = options;
  const AVCodec* codec = avcodec_find_encoder_by_name("libx264");
  if (!codec)
    throw Error(
        "H.264 encoder: this libavcodec has no libx264 encoder; install a libavcodec built with "
        "libx264 (Debian: apt-get install libavcodec-dev libx264-dev, scripts/setup-debian.sh)");
  impl_->ctx.reset(avcodec_alloc_context3(codec));
  AVCodecContext* c = impl_->ctx.get();
  if (!c) throw Error("H.264 encoder: out of memory");
  // rate in thousandths, so 29.97 Hz stays exact enough
  const int rate_milli = static_cast<int>(std::lround(options.rate_hz * 1000.0));
  c->width = options.width;
  c->height = options.height;
  c->pix_fmt = AV_PIX_FMT_YUV420P;
  c->time_base = AVRational{1000, rate_milli};
  c->framerate = AVRational{rate_milli, 1000};
  c->gop_size = options.gop;
  c->keyint_min = options.gop;
  c->max_b_frames = 0;
  c->thread_count = 1;  // deterministic bytes, and the emulators' cores stay free
  // in-band SPS/PPS (no global header): libx264 then repeats them before every keyframe
  c->flags &= ~AV_CODEC_FLAG_GLOBAL_HEADER;
  av_opt_set(c->priv_data, "preset", "ultrafast", 0);
  av_opt_set(c->priv_data, "tune", "zerolatency", 0);
  av_opt_set_double(c->priv_data, "crf", options.crf, 0);
  av_opt_set(c->priv_data, "x264-params", "scenecut=0:repeat-headers=1:bframes=0", 0);
  if (const int r = avcodec_open2(c, codec, nullptr); r < 0)
    throw Error("H.264 encoder: libx264 refused " + std::to_string(options.width) + "x" +
                std::to_string(options.height) + " at " + std::to_string(options.rate_hz) +
                " Hz (" + av_reason(r) + "); try 640x360 at 30 Hz");

  impl_->frame.reset(av_frame_alloc());
  impl_->packet.reset(av_packet_alloc());
  AVFrame* f = impl_->frame.get();
  if (!f || !impl_->packet) throw Error("H.264 encoder: out of memory");
  f->format = AV_PIX_FMT_YUV420P;
  f->width = options.width;
  f->height = options.height;
  if (av_frame_get_buffer(f, 0) < 0) throw Error("H.264 encoder: out of memory for a frame");
  impl_->to_yuv.reset(sws_getContext(options.width, options.height, AV_PIX_FMT_BGR24, options.width,
                                     options.height, AV_PIX_FMT_YUV420P, SWS_BILINEAR, nullptr,
                                     nullptr, nullptr));
  if (!impl_->to_yuv) throw Error("H.264 encoder: swscale cannot convert BGR24 to YUV420P");
}

H264Encoder::~H264Encoder() = default;
H264Encoder::H264Encoder(H264Encoder&&) noexcept = default;
H264Encoder& H264Encoder::operator=(H264Encoder&&) noexcept = default;

const H264EncoderOptions& H264Encoder::options() const {
  return impl_->options;
}
std::int64_t H264Encoder::frames() const {
  return impl_->frames;
}

std::span<const std::uint8_t> H264Encoder::encode(const cv::Mat& bgr, bool* keyframe) {
  Impl& m = *impl_;
  if (bgr.type() != CV_8UC3 || bgr.cols != m.options.width || bgr.rows != m.options.height)
    throw Error("H.264 encoder: a frame of " + std::to_string(bgr.cols) + "x" +
                std::to_string(bgr.rows) + " with " + std::to_string(bgr.channels()) +
                " channels; this encoder takes 8-bit BGR " + std::to_string(m.options.width) + "x" +
                std::to_string(m.options.height) + " frames (resize first)");
  AVFrame* f = m.frame.get();
  // the encoder may still hold a reference to the last frame's planes
  if (av_frame_make_writable(f) < 0) throw Error("H.264 encoder: out of memory for a frame");
  const std::uint8_t* src[1] = {bgr.data};
  const int src_stride[1] = {static_cast<int>(bgr.step[0])};
  sws_scale(m.to_yuv.get(), src, src_stride, 0, bgr.rows, f->data, f->linesize);
  f->pts = m.frames;
  f->pict_type = AV_PICTURE_TYPE_NONE;

  m.out.clear();
  bool key = false;
  int r = avcodec_send_frame(m.ctx.get(), f);
  if (r < 0)
    throw Error("H.264 encoder: libx264 rejected frame " + std::to_string(m.frames) + " (" +
                av_reason(r) + ")");
  // zerolatency and no B-frames: the access unit of this frame comes out now
  while ((r = avcodec_receive_packet(m.ctx.get(), m.packet.get())) == 0) {
    m.out.insert(m.out.end(), m.packet->data, m.packet->data + m.packet->size);
    key = key || (m.packet->flags & AV_PKT_FLAG_KEY) != 0;
    av_packet_unref(m.packet.get());
  }
  if (r != AVERROR(EAGAIN))
    throw Error("H.264 encoder: libx264 failed on frame " + std::to_string(m.frames) + " (" +
                av_reason(r) + ")");
  ++m.frames;
  if (keyframe) *keyframe = key;
  return m.out;
}

// ---- H264Decoder ----

struct H264Decoder::Impl {
  int out_width = 0, out_height = 0;
  const AVCodec* codec = nullptr;
  CodecContextPtr ctx;
  ParserPtr parser;
  FramePtr frame;
  PacketPtr packet;
  SwsPtr to_bgr;
  std::vector<std::uint8_t> input;  // the fed bytes plus libav's zeroed padding
  cv::Mat latest;
  std::int64_t frames = 0;
  std::int64_t errors = 0;
  int stream_width = 0, stream_height = 0;

  void open_parser() {
    parser.reset(av_parser_init(AV_CODEC_ID_H264));
    if (!parser) throw Error("H.264 decoder: this libavcodec has no H.264 parser");
  }

  // Copies `bytes` into the padded input buffer (libav reads up to 64 bytes past the end).
  void stage(std::span<const std::uint8_t> bytes) {
    input.resize(bytes.size() + AV_INPUT_BUFFER_PADDING_SIZE);
    if (!bytes.empty()) std::memcpy(input.data(), bytes.data(), bytes.size());
    std::memset(input.data() + bytes.size(), 0, AV_INPUT_BUFFER_PADDING_SIZE);
  }

  // Sends one access unit (padded) and converts every frame that comes out; returns their count.
  int decode(const std::uint8_t* data, int size) {
    if (size <= 0) return 0;
    AVPacket* p = packet.get();
    p->data = const_cast<std::uint8_t*>(data);
    p->size = size;
    int r = avcodec_send_packet(ctx.get(), p);
    int got = 0;
    if (r == AVERROR(EAGAIN)) {  // not expected with low delay; drain, then resend
      got += drain();
      r = avcodec_send_packet(ctx.get(), p);
    }
    p->data = nullptr;
    p->size = 0;
    if (r < 0) ++errors;
    return got + drain();
  }

  int drain() {
    int got = 0;
    AVFrame* f = frame.get();
    while (avcodec_receive_frame(ctx.get(), f) == 0) {
      if (f->decode_error_flags != 0 || (f->flags & AV_FRAME_FLAG_CORRUPT) != 0) ++errors;
      if (convert(f)) {
        ++frames;
        ++got;
      } else {
        ++errors;
      }
      av_frame_unref(f);
    }
    return got;
  }

  bool convert(const AVFrame* f) {
    if (f->width <= 0 || f->height <= 0) return false;
    const int w = out_width > 0 ? out_width : f->width;
    const int h = out_height > 0 ? out_height : f->height;
    const bool shrink = w * h < f->width * f->height;
    const int flags = shrink ? SWS_AREA : SWS_BILINEAR;
    SwsContext* s = sws_getCachedContext(to_bgr.release(), f->width, f->height,
                                         static_cast<AVPixelFormat>(f->format), w, h,
                                         AV_PIX_FMT_BGR24, flags, nullptr, nullptr, nullptr);
    to_bgr.reset(s);
    if (!s) return false;
    latest.create(h, w, CV_8UC3);
    std::uint8_t* dst[1] = {latest.data};
    const int dst_stride[1] = {static_cast<int>(latest.step[0])};
    sws_scale(s, f->data, f->linesize, 0, f->height, dst, dst_stride);
    stream_width = f->width;
    stream_height = f->height;
    return true;
  }
};

H264Decoder::H264Decoder(int out_width, int out_height) : impl_(std::make_unique<Impl>()) {
  quiet_libav();
  if (out_width < 0 || out_height < 0 || out_width > 8192 || out_height > 8192)
    throw Error("H.264 decoder: output size " + std::to_string(out_width) + "x" +
                std::to_string(out_height) +
                " is invalid; use 0x0 for the stream's size or e.g. 640x360");
  Impl& m = *impl_;
  if (out_width == 0 || out_height == 0) out_width = out_height = 0;
  m.out_width = out_width;
  m.out_height = out_height;
  m.codec = avcodec_find_decoder(AV_CODEC_ID_H264);
  if (!m.codec)
    throw Error("H.264 decoder: this libavcodec has no H.264 decoder; install libavcodec");
  m.ctx.reset(avcodec_alloc_context3(m.codec));
  AVCodecContext* c = m.ctx.get();
  if (!c) throw Error("H.264 decoder: out of memory");
  c->thread_count = 1;  // the calling thread only: its latency, and the same pixels every run
  c->thread_type = 0;
  c->flags |= AV_CODEC_FLAG_LOW_DELAY;
  if (const int r = avcodec_open2(c, m.codec, nullptr); r < 0)
    throw Error("H.264 decoder: cannot open libavcodec's H.264 decoder (" + av_reason(r) + ")");
  m.open_parser();
  m.frame.reset(av_frame_alloc());
  m.packet.reset(av_packet_alloc());
  if (!m.frame || !m.packet) throw Error("H.264 decoder: out of memory");
}

H264Decoder::~H264Decoder() = default;
H264Decoder::H264Decoder(H264Decoder&&) noexcept = default;
H264Decoder& H264Decoder::operator=(H264Decoder&&) noexcept = default;

int H264Decoder::feed(std::span<const std::uint8_t> bytes) {
  Impl& m = *impl_;
  if (bytes.empty()) return 0;
  m.stage(bytes);
  const std::uint8_t* data = m.input.data();
  int left = static_cast<int>(bytes.size());
  int got = 0;
  while (left > 0) {
    std::uint8_t* au = nullptr;
    int au_size = 0;
    const int used = av_parser_parse2(m.parser.get(), m.ctx.get(), &au, &au_size, data, left,
                                      AV_NOPTS_VALUE, AV_NOPTS_VALUE, 0);
    if (used < 0) {  // the parser gave up on this chunk
      ++m.errors;
      m.open_parser();
      break;
    }
    data += used;
    left -= used;
    if (au_size > 0) got += m.decode(au, au_size);
    if (used == 0 && au_size == 0) break;  // no progress (never seen; guards the loop)
  }
  return got;
}

int H264Decoder::flush() {
  Impl& m = *impl_;
  std::uint8_t* au = nullptr;
  int au_size = 0;
  av_parser_parse2(m.parser.get(), m.ctx.get(), &au, &au_size, nullptr, 0, AV_NOPTS_VALUE,
                   AV_NOPTS_VALUE, 0);
  int got = 0;
  if (au_size > 0) {
    // the parser's buffer dies with it: decode first, then start a fresh parser
    got = m.decode(au, au_size);
  }
  m.open_parser();
  return got;
}

bool H264Decoder::decode_access_unit(std::span<const std::uint8_t> au) {
  Impl& m = *impl_;
  if (au.empty()) return false;
  m.stage(au);
  return m.decode(m.input.data(), static_cast<int>(au.size())) > 0;
}

const cv::Mat& H264Decoder::latest() const {
  return impl_->latest;
}
std::int64_t H264Decoder::frames() const {
  return impl_->frames;
}
std::int64_t H264Decoder::errors() const {
  return impl_->errors;
}
int H264Decoder::stream_width() const {
  return impl_->stream_width;
}
int H264Decoder::stream_height() const {
  return impl_->stream_height;
}

}  // namespace forestpilot::drivers
