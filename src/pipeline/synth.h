// `posetalk synth` as a library call: speech in, an MP4 (and the exports of
// the same take) out. The CLI, the tests and the benchmarks all call this.
//
// The stages, in one direction: the sound track the video will carry is
// encoded first (the models listen to it, see TemporarySoundTrack), the whole
// motion is computed up front (a few hundred bytes a frame), and then frames
// stream: a render thread makes frame i+1 (pose and face -> vertices ->
// ray-traced image -> 8-bit sRGB -> vid2vid if asked) while the caller's
// thread encodes frame i, through a queue of a few frames, so memory does not
// grow with the audio's length. Frames are made in order on one thread and
// the renderer's pixels do not depend on its thread count, so the bytes are
// the same for any `threads`.
#pragma once

#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "src/pipeline/defaults.h"
#include "src/pipeline/head_video.h"
#include "src/pipeline/mux.h"

namespace posetalk {

struct SynthOptions {
  std::string audio;  // any file FFmpeg reads; empty: `text` spoken by espeak-ng
  std::string text;   // empty too: the bundled sample speech
  std::string output;  // the MP4
  std::string speaker = kDefaultSpeaker;
  // posegan (the shipped model of `speaker`), mean, random, nn, cnn, or a .pose file.
  std::string poseModel = "posegan";
  std::string data;  // the dataset random and nn draw on
  // pgface (shipped), loudness (the jaw follows the loudness, any head), or a .face file.
  std::string faceModel = "pgface";
  std::string vid2vid;               // a generator refining every frame, or empty
  std::vector<std::string> exports;  // take.glb, take.csv, obj/frame.####.obj
  HeadVideoOptions video;            // scene, -D overrides, model; threads and seed are set from below
  int width = 0, height = 0;         // 0: the scene's
  bool lipClosures = true, postfilter = true;
  EncodingOptions encoding;
  // A chunk of the video (render farms): frames [first, end) of the whole
  // timeline, 0-based, with their stretch of the sound. Its frames are the
  // whole run's, bit for bit (the motion is computed for all of the speech,
  // and every process builds the renderer's BVH from the same rest shape);
  // `posetalk mux --concat` joins the chunks.
  FrameRange frames;
  int threads = 0;              // 0: all cores
  std::optional<uint64_t> seed;  // PoseGAN's take and the renderer's samples; unset: 0 and the scene's
  std::string progressLabel;    // empty: no progress bar
};

struct SynthResult {
  int64_t frames = 0;
  double videoSeconds = 0;
  std::string poseSource, faceSource;  // what drove the motion, for a message
  std::vector<std::string> exportSummary;
  // Wall time of each stage, in seconds. Rendering runs beside encoding:
  // `rendering` is the render thread's busy time, `waitingForFrames` how
  // long the encoder waited for it, `total` everything from the start.
  double soundTrack = 0, motion = 0, rendering = 0, encoding = 0, waitingForFrames = 0, total = 0;
  double peakMemoryMB = 0;
};

// What several syntheses in one process share (synth --batch): the heads
// (scene, face model and renderer; the built-in head takes about a second to
// make), kept by their options. One per thread: a head renders one frame at
// a time.
class SynthSession {
 public:
  SynthSession();
  ~SynthSession();
  HeadVideo& head(const HeadVideoOptions& options);

 private:
  struct Entry;
  std::vector<std::unique_ptr<Entry>> heads_;
};

// Checks the scene, model, exports and generator before any work; throws
// Error naming the option or file on bad input, leaving nothing at `output`
// or the export paths. With a session, its heads are used and kept.
SynthResult synthesize(const SynthOptions& options, SynthSession* session = nullptr);

}  // namespace posetalk
