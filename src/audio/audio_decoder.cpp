#include "src/audio/audio_decoder.h"

#include <sys/stat.h>

#include <algorithm>
#include <cmath>
#include <cerrno>
#include <cstring>
#include <fstream>

extern "C" {
#include <libavcodec/avcodec.h>
#include <libavformat/avformat.h>
#include <libavutil/opt.h>
#include <libswresample/swresample.h>
}

#include "src/core/av_error.h"
#include "src/core/error.h"

namespace posetalk {
namespace {

// The checks FFmpeg would answer with a vague message, answered plainly.
void checkReadableFile(const std::string& path) {
  struct stat st {};
  if (stat(path.c_str(), &st) != 0) {
    if (errno == ENOENT) fail("{}: no such file", path);
    fail("{}: {}", path, std::strerror(errno));
  }
  if (S_ISDIR(st.st_mode)) fail("{}: is a folder, expected an audio or video file", path);
  if (S_ISREG(st.st_mode) && st.st_size == 0) fail("{}: is empty (0 bytes)", path);
  std::ifstream probe(path, std::ios::binary);
  if (!probe) fail("{}: cannot be opened for reading: {}", path, std::strerror(errno));
}

uint32_t le32(const unsigned char* p) {
  return uint32_t(p[0]) | (uint32_t(p[1]) << 8) | (uint32_t(p[2]) << 16) | (uint32_t(p[3]) << 24);
}

// FFmpeg decodes a truncated WAV without complaint, silently giving a shorter
// sound track than its header declares. Walk the RIFF chunks and compare the
// data chunk's declared size with what the file holds.
void checkWavNotTruncated(const std::string& path) {
  std::ifstream f(path, std::ios::binary | std::ios::ate);
  const auto fileSize = static_cast<uint64_t>(f.tellg());
  f.seekg(0);
  unsigned char riff[12];
  if (!f.read(reinterpret_cast<char*>(riff), 12) || std::memcmp(riff, "RIFF", 4) != 0) return;
  uint32_t byteRate = 0;
  uint64_t pos = 12;
  unsigned char chunk[8];
  while (pos + 8 <= fileSize) {
    f.seekg(static_cast<std::streamoff>(pos));
    if (!f.read(reinterpret_cast<char*>(chunk), 8)) return;
    const uint32_t size = le32(chunk + 4);
    if (std::memcmp(chunk, "fmt ", 4) == 0 && size >= 16) {
      unsigned char fmtData[16];
      if (!f.read(reinterpret_cast<char*>(fmtData), 16)) return;
      byteRate = le32(fmtData + 8);
    } else if (std::memcmp(chunk, "data", 4) == 0) {
      // 0 and 0xFFFFFFFF mark "unknown length" (streamed writers): nothing promised.
      if (size == 0 || size == 0xFFFFFFFFu) return;
      const uint64_t have = fileSize - (pos + 8);
      if (have >= size) return;
      if (byteRate > 0) {
        fail("{}: truncated WAV: its header promises {:.3f} s of audio but the file holds {:.3f} s",
             path, double(size) / byteRate, double(have) / byteRate);
      }
      fail("{}: truncated WAV: its header promises {} bytes of audio but the file holds {}", path,
           size, have);
    }
    pos += 8 + uint64_t(size) + (size & 1);  // chunks are padded to even sizes
  }
}

}  // namespace

void setFfmpegLogVerbose(bool verbose) { av_log_set_level(verbose ? AV_LOG_WARNING : AV_LOG_QUIET); }

struct AudioDecoder::Impl {
  std::string path;
  AudioInfo info;
  AudioFormat out;
  AVFormatContext* format = nullptr;
  AVCodecContext* codec = nullptr;
  SwrContext* swr = nullptr;
  AVPacket* packet = nullptr;
  AVFrame* frame = nullptr;
  int stream = -1;
  // The swr input the current SwrContext was made for.
  AVChannelLayout swrLayout{};
  int swrRate = 0, swrFormat = -1;

  std::vector<float> pending;  // converted frames not yet returned
  size_t pendingPos = 0;       // in frames
  bool demuxDone = false, decoderDone = false, finished = false;
  int64_t framesRead = 0;
  int64_t frameLimit = -1;  // output frames the container declares, when exact
  int decodeErrors = 0;

  ~Impl() {
    swr_free(&swr);
    av_channel_layout_uninit(&swrLayout);
    av_frame_free(&frame);
    av_packet_free(&packet);
    avcodec_free_context(&codec);
    avformat_close_input(&format);
  }

  size_t pendingFrames() const { return out.channels ? pending.size() / size_t(out.channels) - pendingPos : 0; }

  void initResampler(const AVChannelLayout& inLayout, int inRate, int inFormat) {
    if (out.sampleRate == 0) {  // kMp4SoundTrack: keep the file's own sound, as the first frame has it
      AudioInfo first;
      first.sampleRate = inRate;
      first.channels = inLayout.nb_channels;
      out = AudioDecoder::mp4FormatFor(first);
    }
    swr_free(&swr);
    AVChannelLayout outLayout;
    av_channel_layout_default(&outLayout, out.channels);
    AVChannelLayout in{};
    if (inLayout.order == AV_CHANNEL_ORDER_UNSPEC || inLayout.nb_channels <= 0) {
      av_channel_layout_default(&in, std::max(1, inLayout.nb_channels));
    } else {
      av_channel_layout_copy(&in, &inLayout);
    }
    int rc = swr_alloc_set_opts2(&swr, &outLayout, AV_SAMPLE_FMT_FLT, out.sampleRate, &in,
                                 static_cast<AVSampleFormat>(inFormat), inRate, 0, nullptr);
    // A downmix averages the channels rather than summing them, so a
    // full-scale stereo file stays within [-1, 1] in mono.
    if (rc >= 0) av_opt_set_double(swr, "rematrix_maxval", 1.0, 0);
    if (rc >= 0) rc = swr_init(swr);
    av_channel_layout_uninit(&in);
    if (rc < 0) fail("{}: cannot convert its audio ({} Hz, {} channels): {}", path, inRate,
                     inLayout.nb_channels, avError(rc));
    av_channel_layout_uninit(&swrLayout);
    av_channel_layout_copy(&swrLayout, &inLayout);
    swrRate = inRate;
    swrFormat = inFormat;
  }

  // Runs `in` (nullptr to drain) through the resampler into `pending`.
  void convert(const uint8_t** in, int inFrames) {
    int capacity = swr_get_out_samples(swr, inFrames);
    if (capacity <= 0) return;
    if (pendingPos > 0) {  // drop what was already returned before growing
      pending.erase(pending.begin(), pending.begin() + pendingPos * out.channels);
      pendingPos = 0;
    }
    size_t old = pending.size();
    pending.resize(old + size_t(capacity) * out.channels);
    uint8_t* dst = reinterpret_cast<uint8_t*>(pending.data() + old);
    int got = swr_convert(swr, &dst, capacity, in, inFrames);
    if (got < 0) fail("{}: resampling failed: {}", path, avError(got));
    pending.resize(old + size_t(got) * out.channels);
    // A float file may hold NaN or infinity, which would poison the features
    // and make the AAC encoder refuse the sound track: such samples are silence.
    for (size_t i = old; i < pending.size(); ++i) {
      if (!std::isfinite(pending[i])) pending[i] = 0.0f;
    }
  }

  void convertFrame() {
    if (!swr || frame->sample_rate != swrRate || frame->format != swrFormat ||
        av_channel_layout_compare(&frame->ch_layout, &swrLayout) != 0) {
      // The stream changed format mid-way (e.g. concatenated MP3s): drain the
      // old resampler so no sample is lost, then start a new one.
      if (swr) convert(nullptr, 0);
      initResampler(frame->ch_layout, frame->sample_rate, frame->format);
    }
    convert(const_cast<const uint8_t**>(frame->extended_data), frame->nb_samples);
  }

  // Decodes until `pending` holds something or the stream has ended.
  void fill() {
    while (pendingFrames() == 0 && !finished) {
      int rc = avcodec_receive_frame(codec, frame);
      if (rc >= 0) {
        convertFrame();
        av_frame_unref(frame);
        continue;
      }
      if (rc == AVERROR_EOF) {
        if (swr) convert(nullptr, 0);
        finished = true;
        break;
      }
      if (rc != AVERROR(EAGAIN)) {
        // A corrupt frame: skip it, as players do, unless nothing decodes.
        if (++decodeErrors > 1000) fail("{}: its audio cannot be decoded ({})", path, avError(rc));
        continue;
      }
      if (demuxDone) {
        // The decoder wants more input but there is none: it must be drained.
        if (!decoderDone) {
          avcodec_send_packet(codec, nullptr);
          decoderDone = true;
          continue;
        }
        if (swr) convert(nullptr, 0);
        finished = true;
        break;
      }
      rc = av_read_frame(format, packet);
      if (rc < 0) {
        // End of file, or a read error in a damaged file: decode what was read.
        demuxDone = true;
        avcodec_send_packet(codec, nullptr);
        decoderDone = true;
        continue;
      }
      if (packet->stream_index == stream) {
        rc = avcodec_send_packet(codec, packet);
        if (rc < 0 && rc != AVERROR(EAGAIN) && ++decodeErrors > 1000) {
          fail("{}: its audio cannot be decoded ({})", path, avError(rc));
        }
      }
      av_packet_unref(packet);
    }
  }
};

AudioDecoder::AudioDecoder(const std::string& path, AudioFormat output)
    : impl_(std::make_unique<Impl>()) {
  Impl& d = *impl_;
  d.path = path;
  d.out = output;
  const bool forMp4 = output.sampleRate == 0 && output.channels == 0;
  POSETALK_CHECK(forMp4 || ((output.channels == 1 || output.channels == 2) && output.sampleRate > 0));
  checkReadableFile(path);

  int rc = avformat_open_input(&d.format, path.c_str(), nullptr, nullptr);
  if (rc < 0) fail("{}: not an audio or video file FFmpeg can read ({})", path, avError(rc));
  rc = avformat_find_stream_info(d.format, nullptr);
  if (rc < 0) fail("{}: cannot read its streams ({})", path, avError(rc));
  d.info.container = d.format->iformat->name;

  d.stream = av_find_best_stream(d.format, AVMEDIA_TYPE_AUDIO, -1, -1, nullptr, 0);
  if (d.stream < 0) {
    bool hasVideo = av_find_best_stream(d.format, AVMEDIA_TYPE_VIDEO, -1, -1, nullptr, 0) >= 0;
    // FFmpeg's text-art demuxer ("tty") accepts any text file as a "video".
    if (d.info.container == "tty") fail("{}: is a text file, not an audio or video file", path);
    if (hasVideo) fail("{}: has a video stream but no audio stream", path);
    fail("{}: has no audio stream", path);
  }
  if (d.info.container == "wav") checkWavNotTruncated(path);

  AVStream* st = d.format->streams[d.stream];
  const AVCodec* dec = avcodec_find_decoder(st->codecpar->codec_id);
  if (!dec) {
    fail("{}: its audio codec ({}) is not supported by this FFmpeg", path,
         avcodec_get_name(st->codecpar->codec_id));
  }
  d.codec = avcodec_alloc_context3(dec);
  avcodec_parameters_to_context(d.codec, st->codecpar);
  d.codec->pkt_timebase = st->time_base;
  rc = avcodec_open2(d.codec, dec, nullptr);
  if (rc < 0) fail("{}: cannot open its {} decoder ({})", path, dec->name, avError(rc));

  d.info.codec = dec->name;
  d.info.sampleRate = d.codec->sample_rate;
  d.info.channels = d.codec->ch_layout.nb_channels;
  if (st->duration != AV_NOPTS_VALUE && st->duration > 0) {
    d.info.durationSeconds = double(st->duration) * av_q2d(st->time_base);
  } else if (d.format->duration != AV_NOPTS_VALUE && d.format->duration > 0) {
    d.info.durationSeconds = double(d.format->duration) / AV_TIME_BASE;
  }
  if (d.info.sampleRate <= 0) fail("{}: its audio stream has no sample rate", path);

  d.packet = av_packet_alloc();
  d.frame = av_frame_alloc();
  POSETALK_CHECK(d.packet && d.frame);

  // Decode the first samples now, so an audio stream that holds nothing is
  // reported before any output is started.
  d.fill();
  if (d.pendingFrames() == 0) {
    if (d.decodeErrors > 0) fail("{}: its audio cannot be decoded (every packet is damaged)", path);
    fail("{}: contains no audio samples (zero length)", path);
  }
  // HE-AAC and parametric stereo report half the rate or one channel until
  // the first frame is decoded: take the rate and channels the resampler saw.
  if (d.swrRate > 0) d.info.sampleRate = d.swrRate;
  if (d.swrLayout.nb_channels > 0) d.info.channels = d.swrLayout.nb_channels;
  // (after priming: the output rate may come from the first frame)
  // MP4/MOV store the exact length in the edit list, but FFmpeg only trims the
  // encoder's priming at the start, not its padding at the end (up to 1023
  // samples of AAC): end the sound where the file says it ends.
  if (d.info.container.rfind("mov,mp4", 0) == 0 && st->duration != AV_NOPTS_VALUE &&
      st->duration > 0) {
    d.frameLimit = av_rescale_q(st->duration, st->time_base, AVRational{1, d.out.sampleRate});
  }
}

AudioDecoder::~AudioDecoder() = default;

const AudioInfo& AudioDecoder::info() const { return impl_->info; }
const AudioFormat& AudioDecoder::outputFormat() const { return impl_->out; }
const std::string& AudioDecoder::path() const { return impl_->path; }
int64_t AudioDecoder::framesRead() const { return impl_->framesRead; }

size_t AudioDecoder::read(float* out, size_t maxFrames) {
  Impl& d = *impl_;
  size_t done = 0;
  if (d.frameLimit >= 0) {
    maxFrames = size_t(std::max<int64_t>(0, std::min<int64_t>(int64_t(maxFrames),
                                                              d.frameLimit - d.framesRead)));
  }
  while (done < maxFrames) {
    d.fill();
    size_t n = std::min(maxFrames - done, d.pendingFrames());
    if (n == 0) break;
    const float* src = d.pending.data() + d.pendingPos * d.out.channels;
    std::copy(src, src + n * d.out.channels, out + done * d.out.channels);
    d.pendingPos += n;
    done += n;
  }
  d.framesRead += static_cast<int64_t>(done);
  return done;
}

std::vector<float> AudioDecoder::decodeAll(const std::string& path, AudioFormat output) {
  AudioDecoder decoder(path, output);
  std::vector<float> all;
  std::vector<float> chunk(4096 * size_t(output.channels));
  while (size_t n = decoder.read(chunk.data(), 4096)) {
    all.insert(all.end(), chunk.begin(), chunk.begin() + n * output.channels);
  }
  return all;
}

AudioFormat AudioDecoder::mp4FormatFor(const AudioInfo& info) {
  static constexpr int kAacRates[] = {8000,  11025, 12000, 16000, 22050, 24000,
                                      32000, 44100, 48000, 64000, 88200, 96000};
  AudioFormat f;
  f.sampleRate = 48000;
  for (int r : kAacRates) {
    if (r == info.sampleRate) f.sampleRate = r;
  }
  f.channels = info.channels >= 2 ? 2 : 1;
  return f;
}

FrameRate probeVideoFrameRate(const std::string& path) {
  AVFormatContext* fmt = nullptr;
  int rc = avformat_open_input(&fmt, path.c_str(), nullptr, nullptr);
  if (rc < 0) fail("{}: cannot open ({})", path, avError(rc));
  rc = avformat_find_stream_info(fmt, nullptr);
  FrameRate out{0, 1};
  for (unsigned i = 0; rc >= 0 && i < fmt->nb_streams; ++i) {
    const AVStream* st = fmt->streams[i];
    if (st->codecpar->codec_type != AVMEDIA_TYPE_VIDEO || (st->disposition & AV_DISPOSITION_ATTACHED_PIC)) continue;
    AVRational r = st->avg_frame_rate.num > 0 ? st->avg_frame_rate : st->r_frame_rate;
    if (r.num > 0 && r.den > 0) out = {r.num, r.den};
    break;
  }
  avformat_close_input(&fmt);
  if (rc < 0) fail("{}: cannot read its streams ({})", path, avError(rc));
  return out;
}

}  // namespace posetalk
