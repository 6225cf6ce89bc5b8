#include "src/video/video_reader.h"

extern "C" {
#include <libavcodec/avcodec.h>
#include <libavformat/avformat.h>
#include <libavutil/imgutils.h>
#include <libswscale/swscale.h>
}

#include <filesystem>

#include "src/core/av_error.h"
#include "src/core/error.h"

namespace posetalk {

struct VideoReader::Impl {
  std::string path;
  AVFormatContext* format = nullptr;
  AVCodecContext* codec = nullptr;
  AVFrame* frame = nullptr;
  AVPacket* packet = nullptr;
  SwsContext* sws = nullptr;
  int stream = -1;
  bool flushed = false, finished = false;
  double fps = 0;

  ~Impl() {
    sws_freeContext(sws);
    av_packet_free(&packet);
    av_frame_free(&frame);
    avcodec_free_context(&codec);
    avformat_close_input(&format);
  }

  void convert(std::vector<uint8_t>& rgb) {
    const int w = codec->width, h = codec->height;
    sws = sws_getCachedContext(sws, frame->width, frame->height, AVPixelFormat(frame->format), w, h, AV_PIX_FMT_RGB24,
                               SWS_BICUBIC | SWS_ACCURATE_RND | SWS_FULL_CHR_H_INT, nullptr, nullptr, nullptr);
    if (!sws) fail("{}: cannot convert its frames to RGB", path);
    rgb.resize(size_t(w) * size_t(h) * 3);
    uint8_t* planes[1] = {rgb.data()};
    const int strides[1] = {w * 3};
    sws_scale(sws, frame->data, frame->linesize, 0, frame->height, planes, strides);
  }
};

VideoReader::VideoReader(const std::string& path) : impl_(std::make_unique<Impl>()) {
  Impl& d = *impl_;
  d.path = path;
  if (!std::filesystem::is_regular_file(path)) fail("{}: no such video file", path);
  int rc = avformat_open_input(&d.format, path.c_str(), nullptr, nullptr);
  if (rc < 0) fail("{}: cannot be opened as a video: {}", path, avError(rc));
  if ((rc = avformat_find_stream_info(d.format, nullptr)) < 0) fail("{}: unreadable: {}", path, avError(rc));
  const AVCodec* decoder = nullptr;
  d.stream = av_find_best_stream(d.format, AVMEDIA_TYPE_VIDEO, -1, -1, &decoder, 0);
  if (d.stream < 0 || !decoder) fail("{}: has no video stream", path);
  AVStream* s = d.format->streams[d.stream];
  d.codec = avcodec_alloc_context3(decoder);
  if (!d.codec) fail("{}: out of memory", path);
  avcodec_parameters_to_context(d.codec, s->codecpar);
  d.codec->thread_count = 1;  // frames in order, the same bytes on any machine
  if ((rc = avcodec_open2(d.codec, decoder, nullptr)) < 0) fail("{}: cannot decode its video: {}", path, avError(rc));
  if (d.codec->width <= 0 || d.codec->height <= 0) fail("{}: its video has no frame size", path);
  const AVRational rate = s->avg_frame_rate.num > 0 ? s->avg_frame_rate : s->r_frame_rate;
  d.fps = rate.den > 0 ? av_q2d(rate) : 0;
  d.frame = av_frame_alloc();
  d.packet = av_packet_alloc();
  if (!d.frame || !d.packet) fail("{}: out of memory", path);
}

VideoReader::~VideoReader() = default;

int VideoReader::width() const { return impl_->codec->width; }
int VideoReader::height() const { return impl_->codec->height; }
double VideoReader::fps() const { return impl_->fps; }

bool VideoReader::next(std::vector<uint8_t>& rgb) {
  Impl& d = *impl_;
  while (!d.finished) {
    int rc = avcodec_receive_frame(d.codec, d.frame);
    if (rc == 0) {
      d.convert(rgb);
      av_frame_unref(d.frame);
      return true;
    }
    if (rc == AVERROR_EOF) {
      d.finished = true;
      break;
    }
    if (rc != AVERROR(EAGAIN)) fail("{}: its video cannot be decoded: {}", d.path, avError(rc));
    if (d.flushed) {
      d.finished = true;
      break;
    }
    rc = av_read_frame(d.format, d.packet);
    if (rc == AVERROR_EOF) {
      avcodec_send_packet(d.codec, nullptr);
      d.flushed = true;
      continue;
    }
    if (rc < 0) fail("{}: truncated or damaged: {}", d.path, avError(rc));
    if (d.packet->stream_index == d.stream) {
      rc = avcodec_send_packet(d.codec, d.packet);
      if (rc < 0 && rc != AVERROR(EAGAIN)) fail("{}: damaged video packet: {}", d.path, avError(rc));
    }
    av_packet_unref(d.packet);
  }
  return false;
}

}  // namespace posetalk
