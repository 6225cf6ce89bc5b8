// Speaker- and channel-independent speech features per video frame, in the
// spirit of the paper's DeepSpeech features: what a recognizer trained on
// real speech hears (PocketSphinx's phones, src/audio/phone_recognizer.h),
// plus prosody measured relative to the speech around it, so the voice,
// the microphone, the gain and the sampling rate do not reach the models.
//
// Feature type "posetalk-phonetic-v1", 44 values per frame i (time i/fps):
//   0-39  the phones (kPhoneNames' order, SIL last) under a triangular
//         window of half-width 1/fps centred on i/fps: the fraction of the
//         window each phone occupies (they sum to 1)
//   40    log energy (dB) relative to the 95th percentile of the energy
//         within 4 s either side, clamped to [-40, 6]: loudness as a
//         fraction of how loud this speaker is here, not of full scale
//   41    its change across the frame (frame i+1 minus frame i-1), dB
//   42    F0 in semitones relative to the median voiced F0 within 4 s either
//         side, clamped to +-12; 0 where unvoiced
//   43    voicing, 0..1
// The energy, F0 and voicing are those of the 29 speech features
// (src/audio/speech_features.h) before the relative measures.
#pragma once

#include <string>
#include <vector>

#include "src/audio/phone_recognizer.h"
#include "src/core/npy.h"

namespace posetalk {

constexpr int kPhoneticFeatureDims = 44;
extern const char* const kPhoneticFeatureType;  // "posetalk-phonetic-v1"
extern const char* const kSpeech29FeatureType;  // "posetalk-speech-29": MFCCs, their change, energy, F0, voicing

// Phonetic features from phones and the 29 speech features of the same audio.
NpyArray phoneticFeatures(const std::vector<PhoneSegment>& phones, const NpyArray& speech29, double fps);

// The features of `type` (either type above) for 16 kHz mono samples in
// memory, or for any audio file FFmpeg reads (streamed; memory bounded).
// An unknown type is an Error naming it. `threads` <= 0: all cores.
// `phones`, if given, receives the recognizer's phones (none for speech29).
NpyArray featuresOfType(const std::string& type, const std::vector<float>& samples16k, int fpsNum, int fpsDen,
                        int threads = 0, std::vector<PhoneSegment>* phones = nullptr);
NpyArray featuresOfType(const std::string& type, const std::string& audioPath, int fpsNum, int fpsDen,
                        int threads = 0, std::vector<PhoneSegment>* phones = nullptr);
int featureDimsOfType(const std::string& type);
std::vector<std::string> featureNamesOfType(const std::string& type);

}  // namespace posetalk
