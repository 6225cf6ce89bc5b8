// Speech from text with espeak-ng: the bundled sample speech of `posetalk
// synth`, and (with phoneme events) the voices of the synthetic speakers.
#pragma once

#include <string>
#include <vector>

namespace posetalk {

struct SpeechVoice {
  std::string name = "en-us";  // an espeak-ng voice
  int wordsPerMinute = 160;    // 80 .. 450
  int pitch = 50;              // 0 .. 100
  int pitchRange = 50;         // 0 .. 100
};

struct Speech {
  std::vector<float> samples;  // mono, in [-1, 1]
  int sampleRate = 0;
};

// Synthesizes `text` (UTF-8). Deterministic: the same text and voice give the
// same samples. Throws Error if espeak-ng or the voice is unavailable.
Speech synthesizeSpeech(const std::string& text, const SpeechVoice& voice = {});

// The sample speech `posetalk synth` speaks when given no audio.
const char* sampleSpeechText();

}  // namespace posetalk
