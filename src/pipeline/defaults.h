// What commands fall back to when an option is not given, shared so that
// synth, predict, eval and finetune default the same way: the shipped models
// (models/, made by scripts/train-default-models.sh), the default speaker,
// and the bundled sample speech.
#pragma once

#include <memory>
#include <string>

#include "src/core/atomic_output.h"

namespace posetalk {

// The speaker every command defaults to (one of the shipped models').
inline constexpr const char* kDefaultSpeaker = "ada";

// posetalk's installed data folder, <the binary's folder>/../share/posetalk,
// where `cmake --install` and the .deb put models/, scenes/ and data/; "" when
// there is none (posetalk run from its build folder, build/posetalk).
std::string installedDataDirectory();

// Where the shipped models are, the first of: $POSETALK_MODELS; the installed
// data folder's models/ (an installed posetalk); the source tree's models/
// (posetalk run from its build folder).
std::string modelsDirectory();

// The path of a shipped model file (e.g. "pgface.face"); throws Error naming
// `option` if it is missing.
std::string shippedModel(const std::string& file, const char* option);

// The shipped PoseGAN of `speaker` (models/posegan-<speaker>.pose); a speaker
// without one is an Error naming `option`, the speakers that have one, and
// what to give `instead` (e.g. "--pose-model FILE").
std::string shippedPoseModel(const std::string& speaker, const char* option, const char* instead);

// A temporary WAV of speech synthesized from text (espeak-ng), removed when
// destroyed.
class TemporarySpeechFile {
 public:
  explicit TemporarySpeechFile(const std::string& text);
  const std::string& path() const { return file_.path(); }

 private:
  TemporaryFile file_{"posetalk-speech", ".wav"};
};

// `audio` if given, else a temporary file of `text` spoken (or, with no text
// either, of the bundled sample speech) kept alive by `holder`.
std::string audioOrSpeech(const std::string& audio, const std::string& text,
                          std::unique_ptr<TemporarySpeechFile>& holder);

}  // namespace posetalk
