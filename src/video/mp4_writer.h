// The MP4 at the end of the pipeline: H.264 (libx264, yuv420p) video plus the
// original speech as AAC, with the index at the front (+faststart) so players
// can start before the download ends.
//
// Timestamps come from integer counters: frame i has pts i in a 1/fps time
// base, audio sample n has pts n in a 1/rate time base, so the two streams
// cannot drift apart however long the video is. The file is written under a
// temporary name beside the target and renamed by finish(); a writer
// destroyed without finish() (an error, a kill) leaves nothing at the target.
#pragma once

#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>

#include "src/core/frame_rate.h"

namespace posetalk {

// "30", "29.97", "30000/1001", "ntsc", ...; throws Error naming `option` if
// it is not a positive rate of at most 1000 fps.
FrameRate parseFrameRate(const std::string& text, const std::string& option = "--fps");

class EncodedVideoReader;

struct Mp4WriterSettings {
  int width = 0, height = 0;  // of the RGB frames given; odd sizes are padded to even
  FrameRate fps;
  int crf = 18;                  // x264 constant rate factor, 0 (lossless) to 51
  std::string preset = "medium"; // x264 preset, ultrafast ... placebo
  // x264's thread count changes its output bytes, so it is an encoding
  // setting of its own, not --threads: the same settings give the same file.
  // One: x264 medium keeps up with the renderer on one thread (about 5 ms a
  // 512x512 frame), and its frame threads would take cores from it (synth
  // is 5% faster on two cores with one than with four).
  int encoderThreads = 1;
  int audioSampleRate = 48000;
  int audioChannels = 1;  // 1 or 2; 0 writes a video without sound
  int audioBitrate = 160000;
  // Copy this MP4's H.264 stream (its parameters; packets by
  // writeVideoPacket) instead of encoding frames: width, height, fps, crf,
  // preset and threads are then its own.
  const EncodedVideoReader* copyVideoFrom = nullptr;
};

// The H.264 packets of an MP4's video stream, in decoding order, read
// without decoding (mux --concat copies them into another MP4).
class EncodedVideoReader {
 public:
  // Throws Error naming `path` if it cannot be opened or has no H.264 stream.
  explicit EncodedVideoReader(const std::string& path);
  ~EncodedVideoReader();
  EncodedVideoReader(const EncodedVideoReader&) = delete;
  EncodedVideoReader& operator=(const EncodedVideoReader&) = delete;

  const std::string& path() const;
  int width() const;
  int height() const;
  FrameRate fps() const;
  // The stream's parameter sets (the avcC box: SPS and PPS). Streams with
  // equal ones were encoded alike, and one's packets decode with the other's.
  const std::string& parameterSets() const;
  // Moves to the next packet; false at the end.
  bool next();
  // Whether the current packet is a keyframe.
  bool keyframe() const;

 private:
  friend class Mp4Writer;
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// Checks crf and preset; throws Error naming the option.
void validateEncoderSettings(const Mp4WriterSettings& settings);

// Whether x264's MB-tree gives the same bytes every run at this (even) frame
// width: only for whole 128-pixel columns of macroblocks (see openVideo).
bool mbtreeIsDeterministic(int width);

class Mp4Writer {
 public:
  Mp4Writer(const std::string& path, const Mp4WriterSettings& settings);
  ~Mp4Writer();
  Mp4Writer(const Mp4Writer&) = delete;
  Mp4Writer& operator=(const Mp4Writer&) = delete;

  // One frame of width x height RGB24 pixels, rows `stride` bytes apart.
  void writeFrame(const uint8_t* rgb, ptrdiff_t stride);
  // With copyVideoFrom: `reader`'s current packet, as frame `frameOffset`
  // on of this video (its timestamps shifted by that many frames).
  void writeVideoPacket(const EncodedVideoReader& reader, int64_t frameOffset);
  // `frames` frames of interleaved float audio at the settings' rate.
  void writeAudio(const float* interleaved, size_t frames);
  // Flushes the encoders, writes the index, and renames the file into place.
  void finish();

  int64_t framesWritten() const;
  int64_t audioFramesWritten() const;
  const Mp4WriterSettings& settings() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace posetalk
