#include "src/pipeline/defaults.h"

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <vector>

#include <fmt/ranges.h>

#include "src/audio/wav_writer.h"
#include "src/core/atomic_output.h"
#include "src/core/error.h"
#include "src/data/speech_synthesizer.h"

namespace posetalk {

std::string installedDataDirectory() {
#ifdef POSETALK_DATA_FROM_BIN
  namespace fs = std::filesystem;
  std::error_code ec;
  const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  if (ec || !exe.is_absolute()) return "";
  const fs::path dir = (exe.parent_path() / POSETALK_DATA_FROM_BIN).lexically_normal();
  if (fs::is_directory(dir, ec)) return dir.string();
#endif
  return "";
}

std::string modelsDirectory() {
  namespace fs = std::filesystem;
  if (const char* env = std::getenv("POSETALK_MODELS"); env && *env) return env;
  if (const std::string installed = installedDataDirectory(); !installed.empty()) {
    std::error_code ec;
    const fs::path models = fs::path(installed) / "models";
    if (fs::is_directory(models, ec)) return models.string();
  }
#ifdef POSETALK_MODELS_DIR
  return POSETALK_MODELS_DIR;
#else
  return "models";
#endif
}

std::string shippedModel(const std::string& file, const char* option) {
  const std::string path = (std::filesystem::path(modelsDirectory()) / file).string();
  if (!std::filesystem::exists(path)) {
    fail("{}: the shipped model {} is missing (make it with scripts/train-default-models.sh, or give a model file)",
         option, path);
  }
  return path;
}

std::string shippedPoseModel(const std::string& speaker, const char* option, const char* instead) {
  namespace fs = std::filesystem;
  const std::string file = "posegan-" + speaker + ".pose";
  if (fs::exists(fs::path(modelsDirectory()) / file)) return shippedModel(file, option);
  std::vector<std::string> shipped;
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(modelsDirectory(), ec)) {
    const std::string name = e.path().filename().string();
    if (name.rfind("posegan-", 0) == 0 && e.path().extension() == ".pose" && name != "posegan-pretrained.pose") {
      shipped.push_back(name.substr(8, name.size() - 8 - 5));
    }
  }
  std::sort(shipped.begin(), shipped.end());
  if (shipped.empty()) return shippedModel(file, option);  // the "missing, make it" error
  fail("{} {}: no shipped PoseGAN for this speaker (the shipped speakers: {}); give {}", option, speaker,
       fmt::join(shipped, ", "), instead);
}

TemporarySpeechFile::TemporarySpeechFile(const std::string& text) {
  const Speech speech = synthesizeSpeech(text);
  writeWav16(file_.path(), speech.samples, speech.sampleRate, 1);
}

std::string audioOrSpeech(const std::string& audio, const std::string& text,
                          std::unique_ptr<TemporarySpeechFile>& holder) {
  if (!audio.empty()) return audio;
  holder = std::make_unique<TemporarySpeechFile>(text.empty() ? sampleSpeechText() : text);
  return holder->path();
}

}  // namespace posetalk
