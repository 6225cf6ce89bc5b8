// Helpers the suites share: scratch folders, running commands (the real
// posetalk binary and FFmpeg's own ffmpeg to make test inputs), reading media
// back with libavformat, and measuring a tone's frequency.
#pragma once

#include <gtest/gtest.h>

#include <cstdint>
#include <string>
#include <vector>

namespace posetalk::test {

// A fresh folder under the build's temp dir, removed with everything in it.
class ScratchDir {
 public:
  ScratchDir();
  ~ScratchDir();
  const std::string& path() const { return path_; }
  std::string operator/(const std::string& name) const { return path_ + "/" + name; }
  // Files in the folder (names only), to check nothing was left behind.
  std::vector<std::string> list() const;

 private:
  std::string path_;
};

struct CommandResult {
  int exitCode = -1;
  std::string out, err;
  // stderr split into lines (no trailing empty line).
  std::vector<std::string> errLines() const;
};

// Runs `command` through /bin/sh, capturing stdout and stderr.
CommandResult run(const std::string& command);
// Runs the posetalk binary under test with `args` (already shell-quoted).
CommandResult posetalk(const std::string& args);
// Runs ffmpeg quietly to make a test input; fails the test on error.
void ffmpeg(const std::string& args);
std::string quote(const std::string& s);

struct StreamProbe {
  std::string type;   // "video" or "audio"
  std::string codec;  // "h264", "aac", ...
  double durationSeconds = 0;
  double startSeconds = 0;  // the stream's start_time (edit lists applied)
  int width = 0, height = 0;
  std::string pixelFormat;
  int sampleRate = 0, channels = 0;
};
struct MediaProbe {
  std::string format;
  std::vector<StreamProbe> streams;
  const StreamProbe* find(const std::string& type) const;
};
// Reads a media file's streams with libavformat.
MediaProbe probe(const std::string& path);
// The order of the top-level MP4 boxes ("ftyp", "moov", "mdat", ...).
std::vector<std::string> mp4TopLevelBoxes(const std::string& path);

// The frequency of a pure tone, from its rising zero crossings (interpolated).
double measureFrequency(const std::vector<float>& samples, int sampleRate, int channels = 1,
                        int channel = 0);

// Writes an 8-bit RGB PNG filled with one colour.
void writeSolidPng(const std::string& path, int width, int height, uint8_t r, uint8_t g, uint8_t b);

std::string readFile(const std::string& path);

}  // namespace posetalk::test
