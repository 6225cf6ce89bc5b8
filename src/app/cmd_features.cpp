// posetalk features: per-video-frame speech features of an audio file as NPY,
// or precomputed features (e.g. DeepSpeech at 50 fps) resampled to the video rate.
#include <cstdio>
#include <filesystem>

#include <nlohmann/json.hpp>

#include "src/app/commands.h"
#include "src/app/encoding_options.h"
#include "src/audio/phonetic_features.h"
#include "src/audio/speech_features.h"
#include "src/core/atomic_output.h"
#include "src/core/error.h"
#include "src/core/npy.h"
#include "src/core/progress.h"
#include "src/video/mp4_writer.h"

namespace posetalk {

void addFeaturesCommand(CLI::App& app) {
  struct Options {
    std::string audio, from, output, fps = "30", type = "phonetic";
    double fromFps = 50;
  };
  auto o = std::make_shared<Options>();
  CLI::App* cmd = app.add_subcommand(
      "features",
      "Speech features per video frame as NPY [frames, dims], frame i centred at i/fps:\n"
      "--type phonetic (44: PocketSphinx's phones + relative energy, F0 and voicing; what the\n"
      "shipped models hear; src/audio/phonetic_features.h) or speech29 (29: MFCCs, their change,\n"
      "log energy, F0 and voicing; src/audio/speech_features.h). Or, with\n"
      "--from, precomputed features [T, D] (e.g. DeepSpeech's at 50 fps) resampled to --fps.\n"
      "A JSON beside the NPY records the rate, the column names and the source.");
  auto* audio = cmd->add_option("--audio", o->audio, "Any audio or video file FFmpeg reads");
  cmd->add_option("--from", o->from, "Precomputed features to resample (NPY [T, D])")->excludes(audio);
  cmd->add_option("--from-fps", o->fromFps, "The rate of --from's rows")->check(CLI::Range(1.0, 1000.0))->capture_default_str();
  cmd->add_option("--type", o->type, "phonetic or speech29")
      ->check(CLI::IsMember({"phonetic", "speech29"}))
      ->capture_default_str();
  cmd->add_option("-o,--output", o->output, "The NPY to write")->required();
  cmd->add_option("--fps", o->fps, "Video frame rate of the output rows")->capture_default_str();
  cmd->callback([o] {
    const FrameRate fps = parseFrameRate(o->fps);
    if (o->audio.empty() && o->from.empty()) fail("--audio or --from: give the audio or the features to convert");
    const std::string type = o->type == "phonetic" ? kPhoneticFeatureType : kSpeech29FeatureType;
    NpyArray features = o->audio.empty() ? resampleFeatures(readNpy(o->from), o->fromFps, fps.value())
                                         : featuresOfType(type, o->audio, fps.num, fps.den, globalOptions().threads);
    nlohmann::json meta;
    meta["format"] = "posetalk features";
    meta["version"] = 1;
    meta["fps"] = std::to_string(fps.num) + "/" + std::to_string(fps.den);
    meta["frames"] = features.rows();
    meta["dims"] = features.cols();
    if (o->audio.empty()) {
      meta["source"] = o->from;
      meta["resampled_from_fps"] = o->fromFps;
    } else {
      meta["source"] = o->audio;
      meta["type"] = type;
      meta["extractor"] = o->type == "phonetic" ? "PocketSphinx allphone (en-us, CI phones) + relative prosody"
                                                : "posetalk speech features v1 (16 kHz; 25 ms MFCC, 40 ms YIN)";
      meta["columns"] = featureNamesOfType(type);
    }
    const std::string sidecar = std::filesystem::path(o->output).replace_extension(".json").string();
    writeNpy(o->output, features.data.data(), features.shape);
    // Into a device or FIFO (-o /dev/null) there is no file beside it for
    // the sidecar: /dev/null.json would be a new regular file in /dev.
    std::error_code ec;
    const auto kind = std::filesystem::status(o->output, ec).type();
    if (kind == std::filesystem::file_type::character || kind == std::filesystem::file_type::fifo) return;
    writeFileAtomically(sidecar, meta.dump(2) + "\n");
    if (!ProgressBar::quiet()) {
      std::fprintf(stderr, "wrote %s: %zu frames x %zu features at %s fps (and %s)\n", o->output.c_str(), features.rows(),
                   features.cols(), meta["fps"].get<std::string>().c_str(), sidecar.c_str());
    }
  });
}

}  // namespace posetalk
