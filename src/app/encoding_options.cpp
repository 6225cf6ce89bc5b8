#include "src/app/encoding_options.h"

#include "src/app/commands.h"
#include "src/core/progress.h"
#include "src/audio/audio_decoder.h"
#include "src/video/mp4_writer.h"

namespace posetalk {

void addEncodingOptions(CLI::App& cmd, EncodingOptions& o) {
  cmd.add_option("--fps", o.fps, "Video frame rate: 30, 25, 29.97, 30000/1001, ...")
      ->capture_default_str();
  cmd.add_option("--crf", o.crf, "H.264 quality: 0 lossless .. 51 worst; 18 looks lossless")
      ->capture_default_str();
  cmd.add_option("--preset", o.preset, "x264 speed/size trade-off: ultrafast .. veryslow")
      ->capture_default_str();
  cmd.add_option("--encoder-threads", o.encoderThreads,
                 "x264 threads; part of the encoding settings because x264's bytes depend on it")
      ->capture_default_str();
  cmd.add_option("--audio-bitrate", o.audioBitrateKbps, "AAC bit rate in kbit/s")
      ->check(CLI::Range(16, 512))
      ->capture_default_str();
}

void addSceneOptions(CLI::App& cmd, HeadVideoOptions& o) {
  cmd.add_option("--scene", o.scene, "A scene file (scenes/*.json); default: the built-in scene");
  cmd.add_option("-D", o.overrides, "Override a scene key: -D camera.width=256 -D samples=8");
  cmd.add_option("--model", o.model, "A face model (.ptm) instead of the scene's; 'builtin' for the built-in head");
}

HeadVideoOptions withGlobalOptions(HeadVideoOptions options) {
  const GlobalOptions& g = globalOptions();
  options.threads = g.threads;
  if (g.seedGiven) options.seed = g.seed;
  return options;
}

void applyGlobalOptions() {
  const GlobalOptions& g = globalOptions();
  ProgressBar::setQuiet(g.quiet);
  setFfmpegLogVerbose(g.verbose);
}

}  // namespace posetalk
