// Decoding of any audio FFmpeg can read into float PCM at a chosen rate.
//
// AudioDecoder opens a file (WAV at any depth and rate, FLAC, MP3, Ogg
// Vorbis/Opus, M4A/AAC, or the audio track of a video file), decodes it packet
// by packet and converts with libswresample to interleaved float at the
// requested rate and channel count (mono for analysis; the file's own rate and
// up to two channels for the MP4's sound track). It streams: at any moment it
// holds at most one decoded packet, so an hour of audio costs what a second
// does.
//
// Bad input is an Error naming the file: missing, a folder, empty, not a
// media file, no audio stream, a WAV whose header promises more data than the
// file holds, or no samples at all.
#pragma once

#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "src/core/frame_rate.h"

namespace posetalk {

// The internal analysis rate of DESIGN.md.
constexpr int kAnalysisSampleRate = 16000;

struct AudioFormat {
  int sampleRate = kAnalysisSampleRate;
  int channels = 1;  // 1 (mono downmix) or 2
};

// Asks the decoder for the sound as an MP4 should keep it: chosen by
// mp4FormatFor() from the first decoded frame (see outputFormat()).
constexpr AudioFormat kMp4SoundTrack{0, 0};

// What the file says about itself.
struct AudioInfo {
  std::string container;  // e.g. "wav", "mov,mp4,m4a,3gp,3g2,mj2"
  std::string codec;      // e.g. "pcm_s24le", "aac"
  int sampleRate = 0;
  int channels = 0;
  double durationSeconds = -1;  // the container's estimate; < 0 if unknown
};

class AudioDecoder {
 public:
  explicit AudioDecoder(const std::string& path, AudioFormat output = {});
  ~AudioDecoder();
  AudioDecoder(const AudioDecoder&) = delete;
  AudioDecoder& operator=(const AudioDecoder&) = delete;

  const AudioInfo& info() const;
  const AudioFormat& outputFormat() const;
  const std::string& path() const;

  // Reads up to `maxFrames` frames (a frame is one sample per channel) of
  // interleaved float into `out`; returns how many, 0 only at the end.
  size_t read(float* out, size_t maxFrames);
  // Frames returned by read() so far.
  int64_t framesRead() const;

  // Decodes the whole file (for short files and tests).
  static std::vector<float> decodeAll(const std::string& path, AudioFormat output = {});

  // The output format that keeps the sound of `info` in an MP4: its own rate
  // if AAC supports it (else 48 kHz), and mono or stereo as the file has.
  static AudioFormat mp4FormatFor(const AudioInfo& info);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// The frame rate of a media file's first video stream (its average rate),
// as a fraction; {0, 1} if it has no video stream. Throws Error naming the
// file if it cannot be opened.
FrameRate probeVideoFrameRate(const std::string& path);

// Silences FFmpeg's own logging (default) or lets warnings through (--verbose):
// posetalk reports problems itself, one line each.
void setFfmpegLogVerbose(bool verbose);

}  // namespace posetalk
