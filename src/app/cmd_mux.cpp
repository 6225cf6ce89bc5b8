// posetalk mux: an existing frame sequence + an audio file -> MP4.
#include <cstdio>
#include <vector>

#include "src/app/commands.h"
#include "src/app/encoding_options.h"
#include "src/core/progress.h"
#include "src/video/frame_sequence.h"

namespace posetalk {

void addMuxCommand(CLI::App& app) {
  struct Options {
    std::string frames, audio, output;
    EncodingOptions encoding;
  };
  auto o = std::make_shared<Options>();
  CLI::App* cmd = app.add_subcommand(
      "mux",
      "Mux a frame sequence (PNG/JPEG/EXR) with an audio file into an MP4 (H.264 + AAC).\n"
      "The video lasts as long as the audio: frame i is shown at i/fps; if the frames run\n"
      "out first the last one is held, frames past the audio's end are left out.");
  cmd->add_option("--frames", o->frames, "A folder of frames, or a pattern like out/frame.####.png")
      ->required();
  cmd->add_option("--audio", o->audio, "Any audio or video file FFmpeg reads")->required();
  cmd->add_option("-o,--output", o->output, "The MP4 to write")->required();
  addEncodingOptions(*cmd, o->encoding);

  cmd->callback([o] {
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
