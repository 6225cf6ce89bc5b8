// The encoding settings `mux` and `synth` share, and the step both end with:
// the audio file decoded at its own rate and written with the frames, in lockstep.
#pragma once

#include <functional>
#include <vector>
#include <string>

#include "src/core/atomic_output.h"
#include "src/video/av_sync.h"
#include "src/video/mp4_writer.h"

namespace posetalk {

struct EncodingOptions {
  std::string fps = "30";
  int crf = 18;
  std::string preset = "medium";
  int encoderThreads = 1;
  int audioBitrateKbps = 160;
};

struct MuxJob {
  std::string audioPath;
  std::string outputPath;
  int width = 0, height = 0;
  EncodingOptions encoding;
  std::string progressLabel;  // empty: no progress bar
  FrameRange frames;          // a chunk of the timeline (synth --frames); default: all of it
  // Frame i as width*height*3 RGB bytes; `audio` is the sound of the frame's
  // last 1/fps seconds and before (for frames drawn from the audio).
  std::function<const uint8_t*(int64_t i)> frameAt;
  // Called once every frame is encoded and before the MP4 is put in place
  // (synth --export writes its files here: a failure leaves no MP4 either).
  std::function<void()> beforeFinish;
};

struct MuxResult {
  int64_t frames = 0;
  double audioSeconds = 0, videoSeconds = 0;
};

// Opens the audio (failing early on bad input), the output (failing early on
// an unwritable folder), writes everything and renames the MP4 into place.
MuxResult runMux(const MuxJob& job);

// `posetalk mux --concat`: MP4s that are chunks of one timeline (synth
// --frames of one run, or any MP4s encoded with the same settings) joined in
// order into one, the video packets copied as they are (no re-encoding: each
// part starts with a keyframe) and the sound encoded once: from `audioPath`
// if given (the speech the chunks were made from, so the sound is the whole
// run's, bit for bit), else each part's own sound decoded, exactly its
// frames' share of the timeline's samples.
struct ConcatJob {
  std::vector<std::string> parts;
  std::string outputPath;
  std::string audioPath;  // empty: the parts' own sound
  int audioBitrateKbps = 160;
  std::string progressLabel;
};

// Throws Error naming the part that is missing, unreadable, not H.264,
// encoded unlike the first (other parameter sets or rate), or without a
// keyframe first; nothing is written then.
MuxResult concatenateVideos(const ConcatJob& job);

// The sound track runMux writes for `audioPath` with `encoding` (the same
// AAC, bit for bit), alone in a temporary MP4 with a 16x16 picture, removed
// when this goes. synth's models listen to it rather than to the input:
// PocketSphinx's phones, and so where the lips close, are then those of the
// sound the video carries, which anyone checking the video hears
// (allphone decoding changes at about one bilabial in six between a WAV
// and its AAC, most at 8 kHz).
class TemporarySoundTrack {
 public:
  TemporarySoundTrack(const std::string& audioPath, const EncodingOptions& encoding);
  const std::string& path() const { return file_.path(); }

 private:
  TemporaryFile file_{"posetalk-soundtrack", ".mp4"};
};

}  // namespace posetalk
