#include "src/data/speech_synthesizer.h"

#include <espeak-ng/speak_lib.h>

#include <mutex>

#include "src/core/error.h"

namespace posetalk {
namespace {

int collect(short* wav, int count, espeak_EVENT* events) {
  if (wav && count > 0 && events && events->user_data) {
    auto* out = static_cast<std::vector<float>*>(events->user_data);
    for (int i = 0; i < count; ++i) out->push_back(float(wav[i]) / 32768.0f);
  }
  return 0;  // continue
}

}  // namespace

const char* sampleSpeechText() {
  return "Hello! I am a talking head, made by posetalk from nothing but this sentence. "
         "My lips follow the words, and my head moves the way one particular person "
         "moves when they talk: a nod on the stressed syllables, a turn at the end of a phrase, "
         "and back to rest in the pauses.";
}

Speech synthesizeSpeech(const std::string& text, const SpeechVoice& voice) {
  // espeak-ng keeps global state: one synthesis at a time.
  static std::mutex mutex;
  std::lock_guard<std::mutex> lock(mutex);
  static int rate = 0;
  if (rate <= 0) {
    rate = espeak_Initialize(AUDIO_OUTPUT_SYNCHRONOUS, 0, nullptr, espeakINITIALIZE_DONT_EXIT);
    if (rate <= 0) fail("espeak-ng: cannot initialise (is espeak-ng-data installed?)");
    espeak_SetSynthCallback(collect);
  }
  if (espeak_SetVoiceByName(voice.name.c_str()) != EE_OK) {
    fail("espeak-ng voice {}: not found", voice.name);
  }
  espeak_SetParameter(espeakRATE, voice.wordsPerMinute, 0);
  espeak_SetParameter(espeakPITCH, voice.pitch, 0);
  espeak_SetParameter(espeakRANGE, voice.pitchRange, 0);

  Speech speech;
  speech.sampleRate = rate;
  espeak_ERROR rc = espeak_Synth(text.c_str(), text.size() + 1, 0, POS_CHARACTER, 0,
                                 espeakCHARS_UTF8, nullptr, &speech.samples);
  if (rc != EE_OK) fail("espeak-ng: synthesis failed (error {})", int(rc));
  espeak_Synchronize();
  if (speech.samples.empty()) fail("espeak-ng: produced no audio for the text");
  return speech;
}

}  // namespace posetalk
