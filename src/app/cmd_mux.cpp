// posetalk mux: an existing frame sequence + an audio file -> MP4; or
// --concat: chunks of one timeline (synth --frames) joined without re-encoding.
#include <cstdio>
#include <vector>

#include "src/app/commands.h"
#include "src/app/encoding_options.h"
#include "src/core/error.h"
#include "src/core/progress.h"
#include "src/video/frame_sequence.h"

namespace posetalk {

void addMuxCommand(CLI::App& app) {
  struct Options {
    std::string frames, audio, output;
    std::vector<std::string> concat;
    EncodingOptions encoding;
  };
  auto o = std::make_shared<Options>();
  CLI::App* cmd = app.add_subcommand(
      "mux",
      "Mux a frame sequence (PNG/JPEG/EXR) with an audio file into an MP4 (H.264 + AAC).\n"
      "The video lasts as long as the audio: frame i is shown at i/fps; if the frames run\n"
      "out first the last one is held, frames past the audio's end are left out.\n"
      "With --concat: MP4 chunks of one timeline (synth --frames, made with the same encoding\n"
      "settings) joined in order into one, the video copied without re-encoding and the sound\n"
      "encoded once (from --audio, the speech they were made from, if given; else their own).");
  auto* framesOption = cmd->add_option("--frames", o->frames, "A folder of frames, or a pattern like out/frame.####.png");
  cmd->add_option("--audio", o->audio, "Any audio or video file FFmpeg reads");
  cmd->add_option("--concat", o->concat, "MP4 chunks to join, in order (synth --frames 1-900 -o a.mp4, 901- -o b.mp4, ...)")
      ->excludes(framesOption);
  cmd->add_option("-o,--output", o->output, "The MP4 to write")->required();
  addEncodingOptions(*cmd, o->encoding);

  cmd->callback([o] {
    if (!o->concat.empty()) {
      ConcatJob job;
      job.parts = o->concat;
      job.outputPath = o->output;
      job.audioPath = o->audio;
      job.audioBitrateKbps = o->encoding.audioBitrateKbps;
      job.progressLabel = "mux --concat";
      const MuxResult r = concatenateVideos(job);
      if (!ProgressBar::quiet()) {
        std::fprintf(stderr, "wrote %s: %zu parts, %lld frames, %.3f s video, %.3f s audio\n", o->output.c_str(),
                     o->concat.size(), static_cast<long long>(r.frames), r.videoSeconds, r.audioSeconds);
      }
      return;
    }
    if (o->frames.empty()) failUsage("--frames: required (the frames to mux), or give --concat");
    if (o->audio.empty()) failUsage("--audio: required (the sound the video carries)");
    FrameSequence frames(o->frames);
    frames.checkAll();
    FramePrefetcher prefetch(frames);
    MuxJob job;
    job.audioPath = o->audio;
    job.outputPath = o->output;
    job.width = frames.width();
    job.height = frames.height();
    job.encoding = o->encoding;
    job.progressLabel = "mux";
    job.frameAt = [&](int64_t i) { return prefetch.get(size_t(i)).data(); };
    MuxResult r = runMux(job);
    if (!ProgressBar::quiet()) {
      if (r.frames > int64_t(frames.size())) {
        std::fprintf(stderr, "note: %zu frames for %.2f s of audio: held the last frame for %lld more\n",
                     frames.size(), r.audioSeconds, static_cast<long long>(r.frames - int64_t(frames.size())));
      } else if (r.frames < int64_t(frames.size())) {
        std::fprintf(stderr, "note: the audio ends after %lld of %zu frames; the rest are not used\n",
                     static_cast<long long>(r.frames), frames.size());
      }
      std::fprintf(stderr, "wrote %s: %lld frames, %.3f s video, %.3f s audio\n", o->output.c_str(),
                   static_cast<long long>(r.frames), r.videoSeconds, r.audioSeconds);
    }
  });
}

}  // namespace posetalk
