#include "src/app/encoding_options.h"

#include <regex>

#include "src/app/commands.h"
#include "src/core/progress.h"
#include "src/audio/audio_decoder.h"
#include "src/core/error.h"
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
  cmd.add_option("--model", o.model, "A face model (.ptm, or a glTF 2.0 avatar .glb/.gltf) instead of the scene's; 'builtin' for the built-in head");
}

HeadVideoOptions withGlobalOptions(HeadVideoOptions options) {
  const GlobalOptions& g = globalOptions();
  options.threads = g.threads;
  if (g.seedGiven) options.seed = g.seed;
  return options;
}

FrameRange parseFrameRange(const std::string& text, const std::string& option) {
  std::smatch m;
  if (!std::regex_match(text, m, std::regex(R"((\d{1,15})(-(\d{0,15}))?)"))) {
    failUsage("{} {}: expected a frame range such as 1-300, 301- (to the end) or 12", option, text);
  }
  FrameRange r;
  const int64_t first = std::stoll(m[1].str());
  const int64_t last = !m[2].matched ? first : m[3].length() ? std::stoll(m[3].str()) : INT64_MAX;
  if (first < 1 || last < first) failUsage("{} {}: frames are numbered from 1, and the range must not run backwards", option, text);
  r.first = first - 1;
  r.end = last;  // frames first..last (1-based) are [first - 1, last) 0-based
  return r;
}

void applyGlobalOptions() {
  const GlobalOptions& g = globalOptions();
  ProgressBar::setQuiet(g.quiet);
  setFfmpegLogVerbose(g.verbose);
}

}  // namespace posetalk
