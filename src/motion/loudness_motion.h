// The motion posetalk uses until the learned models land: the paper's
// "mean pose" baseline (the head stays at its rest pose) with the jaw
// following the speech's loudness, plus blinks at a natural rate.
//
// It streams: frame i needs the 16 kHz analysis signal up to i/fps + 40 ms
// and nothing older than a window, so memory is flat in the audio's length.
#pragma once

#include <cstdint>
#include <deque>
#include <memory>
#include <string>
#include <vector>

#include "src/audio/audio_decoder.h"
#include "src/face/head_pose.h"
#include "src/face/morphable_model.h"

namespace posetalk {

struct FrameMotion {
  HeadPose pose;
  Eigen::VectorXf identity, expression;  // the model's sizes
};

class LoudnessMotion {
 public:
  // `analysis` must decode to 16 kHz mono. The model needs a "jawOpen"
  // expression (and uses "eyeBlink_L"/"eyeBlink_R" and "mouthClose" if present).
  LoudnessMotion(const std::string& audioPath, const MorphableModel& model, HeadPose rest,
                 double fps, uint64_t seed);
  // Frame i; frames are asked for in order (0, 1, 2, ...).
  FrameMotion frame(int64_t i);

 private:
  AudioDecoder audio_;
  HeadPose rest_;
  double fps_;
  uint64_t seed_;
  int jaw_ = -1, blinkL_ = -1, blinkR_ = -1;
  int identityCount_, expressionCount_;
  std::deque<float> window_;  // samples [windowStart_, windowStart_ + size)
  int64_t windowStart_ = 0;
  float jawSmoothed_ = 0;
  double blinkStart_ = 0.8;  // seconds: the current or next blink
  uint32_t blinkIndex_ = 0;
};

}  // namespace posetalk
