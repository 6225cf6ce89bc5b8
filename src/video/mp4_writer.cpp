#include "src/video/mp4_writer.h"

#include <algorithm>
#include <cstring>
#include <vector>

extern "C" {
#include <libavcodec/avcodec.h>
#include <libavformat/avformat.h>
#include <libavutil/opt.h>
#include <libavutil/parseutils.h>
#include <libswscale/swscale.h>
}

#include "src/core/atomic_output.h"
#include "src/core/av_error.h"
#include "src/core/error.h"

namespace posetalk {
namespace {

constexpr const char* kPresets[] = {"ultrafast", "superfast", "veryfast", "faster", "fast",
                                    "medium",    "slow",      "slower",   "veryslow", "placebo"};

}  // namespace

bool mbtreeIsDeterministic(int width) { return (width + 15) / 16 % 8 == 0; }

FrameRate parseFrameRate(const std::string& text, const std::string& option) {
  AVRational r{0, 1};
  if (av_parse_video_rate(&r, text.c_str()) < 0 || r.num <= 0 || r.den <= 0 ||
      av_q2d(r) > 1000.0 || av_q2d(r) < 1.0) {
    failUsage("{} {}: expected a frame rate such as 30, 29.97 or 30000/1001 (1 to 1000)", option,
         text);
  }
  return {r.num, r.den};
}

void validateEncoderSettings(const Mp4WriterSettings& s) {
  if (s.crf < 0 || s.crf > 51) failUsage("--crf {}: expected 0 (lossless) to 51", s.crf);
  if (std::none_of(std::begin(kPresets), std::end(kPresets),
                   [&](const char* p) { return s.preset == p; })) {
    failUsage("--preset {}: expected one of ultrafast, superfast, veryfast, faster, fast, medium, "
         "slow, slower, veryslow, placebo",
         s.preset);
  }
  if (s.encoderThreads < 1 || s.encoderThreads > 64) {
    failUsage("--encoder-threads {}: expected 1 to 64", s.encoderThreads);
  }
}

struct Mp4Writer::Impl {
  Mp4WriterSettings s;
  AtomicOutput output;
  int paddedWidth = 0, paddedHeight = 0;
  AVFormatContext* format = nullptr;
  AVCodecContext* video = nullptr;
  AVCodecContext* audio = nullptr;
  AVStream* videoStream = nullptr;
  AVStream* audioStream = nullptr;
  SwsContext* sws = nullptr;
  AVFrame* yuv = nullptr;
  AVFrame* audioFrame = nullptr;
  AVPacket* packet = nullptr;
  std::vector<uint8_t> padded;                 // RGB padded to even size
  std::vector<std::vector<float>> audioStage;  // planar samples not yet encoded
  int64_t frames = 0, audioFrames = 0, audioPts = 0;
  bool finished = false;

  // Seekable: the mov muxer seeks back to patch the mdat size, and +faststart
  // then reads the whole file again to move the index (moov) in front of the
  // media. A FIFO cannot seek (FFmpeg: "muxer does not support non seekable
  // output"), and /dev/null pretends to while reading back nothing, so
  // AtomicOutput gives a device or FIFO target (-o /dev/null to time a run) a
  // scratch file in $TMPDIR and copies its bytes in at commit(). Dropping
  // +faststart or writing a fragmented MP4 for such targets would make the
  // bytes depend on where they go; the copy keeps them the same.
  Impl(const std::string& path, const Mp4WriterSettings& settings)
      : s(settings), output(path, "-o", OutputAccess::Seekable) {}

  ~Impl() {
    if (format && format->pb) avio_closep(&format->pb);
    avformat_free_context(format);
    avcodec_free_context(&video);
    avcodec_free_context(&audio);
    sws_freeContext(sws);
    av_frame_free(&yuv);
    av_frame_free(&audioFrame);
    av_packet_free(&packet);
  }

  [[noreturn]] void writeFailed(const char* what, int rc) {
    fail("-o {}: {} failed: {}", output.target(), what, avError(rc));
  }

  void drain(AVCodecContext* codec, AVStream* stream) {
    for (;;) {
      int rc = avcodec_receive_packet(codec, packet);
      if (rc == AVERROR(EAGAIN) || rc == AVERROR_EOF) return;
      if (rc < 0) writeFailed("encoding", rc);
      av_packet_rescale_ts(packet, codec->time_base, stream->time_base);
      packet->stream_index = stream->index;
      rc = av_interleaved_write_frame(format, packet);
      if (rc < 0) writeFailed("writing", rc);
    }
  }

  void encode(AVCodecContext* codec, AVStream* stream, AVFrame* frame) {
    int rc = avcodec_send_frame(codec, frame);
    if (rc < 0) writeFailed("encoding", rc);
    drain(codec, stream);
  }

  void openVideo() {
    const AVCodec* x264 = avcodec_find_encoder_by_name("libx264");
    if (!x264) fail("this FFmpeg has no libx264 encoder; install Debian's libavcodec59");
    video = avcodec_alloc_context3(x264);
    video->width = paddedWidth;
    video->height = paddedHeight;
    video->pix_fmt = AV_PIX_FMT_YUV420P;
    video->time_base = AVRational{s.fps.den, s.fps.num};
    video->framerate = AVRational{s.fps.num, s.fps.den};
    video->sample_aspect_ratio = AVRational{1, 1};
    video->thread_count = s.encoderThreads;
    video->color_range = AVCOL_RANGE_MPEG;
    video->colorspace = AVCOL_SPC_BT709;
    video->color_primaries = AVCOL_PRI_BT709;
    video->color_trc = AVCOL_TRC_BT709;
    if (format->oformat->flags & AVFMT_GLOBALHEADER) video->flags |= AV_CODEC_FLAG_GLOBAL_HEADER;
    av_opt_set(video->priv_data, "preset", s.preset.c_str(), 0);
    av_opt_set(video->priv_data, "crf", std::to_string(s.crf).c_str(), 0);
    // x264 0.164 (Debian 12) reads uninitialised memory in MB-tree's
    // look-ahead when the frame is not a whole number of 8-macroblock
    // (128-pixel) columns wide, and its output then changes from run to run
    // (found with MALLOC_PERTURB_; widths 32-112, 130, 200, 360, 720, 854
    // all differ, multiples of 128 never). Same bytes matter more than the
    // bits MB-tree saves, so such widths encode without it.
    if (!mbtreeIsDeterministic(paddedWidth)) av_opt_set(video->priv_data, "x264-params", "mbtree=0", 0);
    int rc = avcodec_open2(video, x264, nullptr);
    if (rc < 0) writeFailed("opening the H.264 encoder", rc);
    videoStream = avformat_new_stream(format, nullptr);
    avcodec_parameters_from_context(videoStream->codecpar, video);
    videoStream->time_base = video->time_base;
    videoStream->avg_frame_rate = video->framerate;

    yuv = av_frame_alloc();
    yuv->format = AV_PIX_FMT_YUV420P;
    yuv->width = paddedWidth;
    yuv->height = paddedHeight;
    rc = av_frame_get_buffer(yuv, 0);
    if (rc < 0) writeFailed("allocating a frame", rc);
    // Full-range sRGB in, limited-range BT.709 out, as players expect of H.264.
    sws = sws_getContext(paddedWidth, paddedHeight, AV_PIX_FMT_RGB24, paddedWidth, paddedHeight,
                         AV_PIX_FMT_YUV420P, SWS_BICUBIC,
                         nullptr, nullptr, nullptr);
    POSETALK_CHECK(sws != nullptr);
    const int* bt709 = sws_getCoefficients(SWS_CS_ITU709);
    sws_setColorspaceDetails(sws, bt709, 1, bt709, 0, 0, 1 << 16, 1 << 16);
  }

  // The video stream of `from`, copied: its codec parameters (and so its
  // SPS/PPS), its size and rate.
  void openCopiedVideo(const EncodedVideoReader& from);

  void openAudio() {
    const AVCodec* aac = avcodec_find_encoder(AV_CODEC_ID_AAC);
    if (!aac) fail("this FFmpeg has no AAC encoder");
    audio = avcodec_alloc_context3(aac);
    audio->sample_fmt = AV_SAMPLE_FMT_FLTP;
    audio->sample_rate = s.audioSampleRate;
    av_channel_layout_default(&audio->ch_layout, s.audioChannels);
    audio->bit_rate = s.audioBitrate;
    audio->time_base = AVRational{1, s.audioSampleRate};
    audio->flags |= AV_CODEC_FLAG_BITEXACT;
    if (format->oformat->flags & AVFMT_GLOBALHEADER) audio->flags |= AV_CODEC_FLAG_GLOBAL_HEADER;
    int rc = avcodec_open2(audio, aac, nullptr);
    if (rc < 0) writeFailed("opening the AAC encoder", rc);
    audioStream = avformat_new_stream(format, nullptr);
    avcodec_parameters_from_context(audioStream->codecpar, audio);
    audioStream->time_base = audio->time_base;
    audioStage.assign(size_t(s.audioChannels), {});
    audioFrame = av_frame_alloc();
  }

  // Encodes staged audio in whole encoder frames (all of it when `last`).
  void encodeStagedAudio(bool last) {
    const size_t frameSize = size_t(audio->frame_size > 0 ? audio->frame_size : 1024);
    const bool smallLastFrame = (audio->codec->capabilities & AV_CODEC_CAP_SMALL_LAST_FRAME) != 0;
    size_t offset = 0;
    size_t staged = audioStage[0].size();
    while (staged - offset >= frameSize || (last && staged > offset)) {
      size_t n = std::min(frameSize, staged - offset);
      av_frame_unref(audioFrame);
      audioFrame->format = AV_SAMPLE_FMT_FLTP;
      audioFrame->sample_rate = audio->sample_rate;
      av_channel_layout_copy(&audioFrame->ch_layout, &audio->ch_layout);
      // Without small-last-frame support the tail is zero-padded to a whole frame.
      audioFrame->nb_samples = int(n < frameSize && !smallLastFrame ? frameSize : n);
      int rc = av_frame_get_buffer(audioFrame, 0);
      if (rc < 0) writeFailed("allocating audio", rc);
      for (int c = 0; c < s.audioChannels; ++c) {
        auto* dst = reinterpret_cast<float*>(audioFrame->extended_data[c]);
        std::fill(dst, dst + audioFrame->nb_samples, 0.0f);
        std::copy_n(audioStage[size_t(c)].begin() + std::ptrdiff_t(offset), n, dst);
      }
      audioFrame->pts = audioPts;
      audioPts += int64_t(n);
      encode(audio, audioStream, audioFrame);
      offset += n;
    }
    for (auto& ch : audioStage) ch.erase(ch.begin(), ch.begin() + std::ptrdiff_t(offset));
  }
};

struct EncodedVideoReader::Impl {
  std::string path, parameterSets;
  AVFormatContext* format = nullptr;
  AVPacket* packet = nullptr;
  int stream = -1;
  bool current = false;
  ~Impl() {
    av_packet_free(&packet);
    avformat_close_input(&format);
  }
};

EncodedVideoReader::EncodedVideoReader(const std::string& path) : impl_(std::make_unique<Impl>()) {
  Impl& d = *impl_;
  d.path = path;
  int rc = avformat_open_input(&d.format, path.c_str(), nullptr, nullptr);
  if (rc < 0) fail("{}: cannot open: {}", path, avError(rc));
  rc = avformat_find_stream_info(d.format, nullptr);
  if (rc < 0) fail("{}: cannot read its streams: {}", path, avError(rc));
  for (unsigned i = 0; i < d.format->nb_streams; ++i) {
    if (d.format->streams[i]->codecpar->codec_type == AVMEDIA_TYPE_VIDEO) {
      d.stream = int(i);
      break;
    }
  }
  if (d.stream < 0) fail("{}: has no video stream", path);
  const AVCodecParameters* p = d.format->streams[d.stream]->codecpar;
  if (p->codec_id != AV_CODEC_ID_H264) fail("{}: its video is {}, not H.264", path, avcodec_get_name(p->codec_id));
  if (p->extradata_size <= 0) fail("{}: its H.264 stream has no parameter sets in the header (not an MP4 posetalk wrote?)", path);
  d.parameterSets.assign(reinterpret_cast<const char*>(p->extradata), size_t(p->extradata_size));
  d.packet = av_packet_alloc();
}

EncodedVideoReader::~EncodedVideoReader() = default;

const std::string& EncodedVideoReader::path() const { return impl_->path; }
int EncodedVideoReader::width() const { return impl_->format->streams[impl_->stream]->codecpar->width; }
int EncodedVideoReader::height() const { return impl_->format->streams[impl_->stream]->codecpar->height; }
FrameRate EncodedVideoReader::fps() const {
  const AVRational r = impl_->format->streams[impl_->stream]->avg_frame_rate;
  return r.num > 0 && r.den > 0 ? FrameRate{r.num, r.den} : FrameRate{};
}
const std::string& EncodedVideoReader::parameterSets() const { return impl_->parameterSets; }

bool EncodedVideoReader::next() {
  Impl& d = *impl_;
  for (;;) {
    av_packet_unref(d.packet);
    const int rc = av_read_frame(d.format, d.packet);
    if (rc == AVERROR_EOF) return d.current = false;
    if (rc < 0) fail("{}: cannot read: {}", d.path, avError(rc));
    if (d.packet->stream_index == d.stream) return d.current = true;
  }
}

bool EncodedVideoReader::keyframe() const { return impl_->current && (impl_->packet->flags & AV_PKT_FLAG_KEY); }

void Mp4Writer::Impl::openCopiedVideo(const EncodedVideoReader& from) {
  const AVStream* in = from.impl_->format->streams[from.impl_->stream];
  videoStream = avformat_new_stream(format, nullptr);
  int rc = avcodec_parameters_copy(videoStream->codecpar, in->codecpar);
  if (rc < 0) writeFailed("copying the video stream's parameters", rc);
  videoStream->codecpar->codec_tag = 0;  // the muxer picks its own (avc1)
  videoStream->time_base = AVRational{s.fps.den, s.fps.num};
  videoStream->avg_frame_rate = AVRational{s.fps.num, s.fps.den};
  videoStream->sample_aspect_ratio = in->sample_aspect_ratio;
}

Mp4Writer::Mp4Writer(const std::string& path, const Mp4WriterSettings& given) {
  Mp4WriterSettings settings = given;
  if (settings.copyVideoFrom) {
    settings.width = settings.copyVideoFrom->width();
    settings.height = settings.copyVideoFrom->height();
    settings.fps = settings.copyVideoFrom->fps();
  }
  validateEncoderSettings(settings);
  POSETALK_CHECK(settings.width > 0 && settings.height > 0);
  POSETALK_CHECK(settings.audioChannels >= 0 && settings.audioChannels <= 2);
  impl_ = std::make_unique<Impl>(path, settings);
  Impl& d = *impl_;
  // yuv420p halves the chroma resolution, so H.264 needs even sizes.
  d.paddedWidth = settings.width + (settings.width & 1);
  d.paddedHeight = settings.height + (settings.height & 1);

  int rc = avformat_alloc_output_context2(&d.format, nullptr, "mp4", d.output.temp().c_str());
  if (rc < 0) d.writeFailed("creating the MP4", rc);
  d.format->flags |= AVFMT_FLAG_BITEXACT;  // no library version strings in the file
  if (settings.copyVideoFrom) {
    d.openCopiedVideo(*settings.copyVideoFrom);
  } else {
    d.openVideo();
  }
  if (settings.audioChannels > 0) d.openAudio();
  d.packet = av_packet_alloc();

  rc = avio_open(&d.format->pb, d.output.temp().c_str(), AVIO_FLAG_WRITE);
  if (rc < 0) d.writeFailed("opening the file", rc);
  AVDictionary* options = nullptr;
  av_dict_set(&options, "movflags", "+faststart", 0);
  rc = avformat_write_header(d.format, &options);
  av_dict_free(&options);
  if (rc < 0) d.writeFailed("writing the MP4 header", rc);
}

Mp4Writer::~Mp4Writer() = default;

void Mp4Writer::writeFrame(const uint8_t* rgb, ptrdiff_t stride) {
  Impl& d = *impl_;
  POSETALK_CHECK(!d.finished && d.video);
  const int w = d.s.width, h = d.s.height;
  if (w != d.paddedWidth || h != d.paddedHeight) {
    // Pad by repeating the last column/row, so the encoder sees no hard edge.
    const size_t pw = size_t(d.paddedWidth), ph = size_t(d.paddedHeight);
    d.padded.resize(pw * ph * 3);
    for (size_t y = 0; y < ph; ++y) {
      const uint8_t* src = rgb + std::min<ptrdiff_t>(ptrdiff_t(y), h - 1) * stride;
      uint8_t* dst = d.padded.data() + y * pw * 3;
      std::memcpy(dst, src, size_t(w) * 3);
      if (pw > size_t(w)) std::memcpy(dst + size_t(w) * 3, src + size_t(w - 1) * 3, 3);
    }
    rgb = d.padded.data();
    stride = ptrdiff_t(pw * 3);
  }
  int rc = av_frame_make_writable(d.yuv);
  if (rc < 0) d.writeFailed("allocating a frame", rc);
  const uint8_t* src[1] = {rgb};
  const int srcStride[1] = {int(stride)};
  sws_scale(d.sws, src, srcStride, 0, d.paddedHeight, d.yuv->data, d.yuv->linesize);
  d.yuv->pts = d.frames++;
  d.encode(d.video, d.videoStream, d.yuv);
}

void Mp4Writer::writeVideoPacket(const EncodedVideoReader& reader, int64_t frameOffset) {
  Impl& d = *impl_;
  POSETALK_CHECK(!d.finished && !d.video && reader.impl_->current);
  const AVRational in = reader.impl_->format->streams[reader.impl_->stream]->time_base;
  const AVRational frame{d.s.fps.den, d.s.fps.num};
  av_packet_unref(d.packet);
  int rc = av_packet_ref(d.packet, reader.impl_->packet);
  if (rc < 0) d.writeFailed("copying a packet", rc);
  // In frames of this video, shifted to where the part starts in it.
  auto shift = [&](int64_t t) {
    return t == AV_NOPTS_VALUE ? t : av_rescale_q(av_rescale_q(t, in, frame) + frameOffset, frame, d.videoStream->time_base);
  };
  d.packet->pts = shift(d.packet->pts);
  d.packet->dts = shift(d.packet->dts);
  d.packet->duration = av_rescale_q(1, frame, d.videoStream->time_base);
  d.packet->pos = -1;
  d.packet->stream_index = d.videoStream->index;
  rc = av_interleaved_write_frame(d.format, d.packet);
  if (rc < 0) d.writeFailed("writing", rc);
  ++d.frames;
}

void Mp4Writer::writeAudio(const float* interleaved, size_t frames) {
  Impl& d = *impl_;
  POSETALK_CHECK(!d.finished);
  if (!d.audio || frames == 0) return;
  const auto ch = size_t(d.s.audioChannels);
  for (size_t c = 0; c < ch; ++c) {
    auto& dst = d.audioStage[c];
    for (size_t i = 0; i < frames; ++i) dst.push_back(interleaved[i * ch + c]);
  }
  d.audioFrames += int64_t(frames);
  d.encodeStagedAudio(false);
}

void Mp4Writer::finish() {
  Impl& d = *impl_;
  POSETALK_CHECK(!d.finished);
  if (d.frames == 0) fail("-o {}: no video frames to write", d.output.target());
  if (d.audio) {
    d.encodeStagedAudio(true);
    d.encode(d.audio, d.audioStream, nullptr);
  }
  if (d.video) d.encode(d.video, d.videoStream, nullptr);
  int rc = av_write_trailer(d.format);  // with +faststart, moves the index to the front
  if (rc < 0) d.writeFailed("finishing the MP4", rc);
  rc = avio_closep(&d.format->pb);
  if (rc < 0) d.writeFailed("closing the file", rc);
  d.output.commit();
  d.finished = true;
}

int64_t Mp4Writer::framesWritten() const { return impl_->frames; }
int64_t Mp4Writer::audioFramesWritten() const { return impl_->audioFrames; }
const Mp4WriterSettings& Mp4Writer::settings() const { return impl_->s; }

}  // namespace posetalk
