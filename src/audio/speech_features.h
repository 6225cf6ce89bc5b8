// Per-video-frame speech features, the x of the paper (29 values per frame;
// 16-frame windows of them feed PGFace, sequences feed PoseGAN).
//
// Frame i describes the audio around time i/fps exactly, for any fps and
// any length: its windows are centred on sample round(i * 16000 / fps).
// The 29 values:
//   0-12   MFCCs c0..c12 (25 ms Hann window, 40 mel bands 20-8000 Hz, DCT-II)
//   13-25  their change over 40 ms (MFCC at t+20 ms minus at t-20 ms)
//   26     log energy of the 25 ms window, dB
//   27     F0 in semitones above 100 Hz (YIN over 40 ms, 50-500 Hz), 0 unvoiced
//   28     voicing, 0..1 (1 - YIN's aperiodicity)
// Raw values; the dataset or model that uses them stores the normalization.
#pragma once

#include <array>
#include <cstdint>
#include <deque>
#include <memory>
#include <string>
#include <vector>

#include "src/core/npy.h"

namespace posetalk {

constexpr int kSpeechFeatureDims = 29;
using SpeechFeatureFrame = std::array<float, kSpeechFeatureDims>;
extern const char* const kSpeechFeatureNames[kSpeechFeatureDims];

// Streaming: push 16 kHz mono samples, pull frames as their windows fill.
class SpeechFeatureExtractor {
 public:
  SpeechFeatureExtractor(int fpsNum, int fpsDen);
  ~SpeechFeatureExtractor();
  void push(const float* samples, size_t n);
  // No more audio: the windows of the last frames are zero-padded.
  void finish();
  // The next frame if its audio is there (after finish(), until ceil(T*fps)).
  bool next(SpeechFeatureFrame& out);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// The features of a whole audio file (any format FFmpeg reads) as [T, 29].
NpyArray speechFeatures(const std::string& audioPath, int fpsNum, int fpsDen);
// The same for 16 kHz mono samples in memory.
NpyArray speechFeatures(const std::vector<float>& samples16k, int fpsNum, int fpsDen);

// Precomputed features [T, D] at `fromFps` (e.g. DeepSpeech's 50 fps) at
// another rate, linearly interpolated at i / toFps; T' = ceil(T * toFps / fromFps).
NpyArray resampleFeatures(const NpyArray& features, double fromFps, double toFps);

}  // namespace posetalk
