// The mouth of a synthetic speaker from espeak-ng's phoneme events: each
// phoneme is a viseme (a target mouth shape over ARKit-named expression
// coefficients: jaw opening for open vowels, rounding for o/u/w, lip
// closure for b/m/p, ...) and neighbouring visemes blend by Cohen & Massaro's
// dominance model (1993): a segment dominates inside itself and its
// influence decays exponentially outside, so a /u/ rounds the lips of the
// consonants before it (anticipation) and a bilabial still closes the lips
// between open vowels (its dominance is high).
#pragma once

#include <string>
#include <vector>

#include "src/data/speech_synthesizer.h"

namespace posetalk {

// Expression coefficients [frames, expressionNames.size()] (row-major), frame
// i sampled at i / fps. Names the model lacks are simply not driven (the
// built-in head and ICT-FaceKit use ARKit names). `end` is when the audio
// ends (the last phoneme lasts until then); `articulation` scales the shapes.
std::vector<float> visemeCoefficients(const std::vector<SpeechEvent>& events, double end,
                                      const std::vector<std::string>& expressionNames, double fps, size_t frames,
                                      double articulation = 1.0);

// Whether an espeak-ng phoneme mnemonic is a vowel (the syllable nuclei).
bool isVowelPhoneme(const std::string& mnemonic);
// When phoneme event i ends: at the next phoneme or clause end, else `otherwise`.
double phonemeEnd(const std::vector<SpeechEvent>& events, size_t i, double otherwise);
bool isPausePhoneme(const std::string& mnemonic);

}  // namespace posetalk
