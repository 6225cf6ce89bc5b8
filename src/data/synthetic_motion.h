// The speech-driven head motion of a synthetic speaker (the generative model
// of docs/synthetic-speakers.md). Given the speech (espeak-ng's phoneme,
// word and clause events) and its per-frame features, a SpeakerStyle makes:
//   - nods on stressed syllables (the longest, loudest vowel of a word),
//     taken with the style's probability and no more often than its rate;
//   - the nodding axis following the voice's F0 (semitones from the
//     speaker's median);
//   - a new yaw target at every phrase boundary (clause end, or speech
//     resuming after a pause), approached with a critically damped spring,
//     with roll coupled to yaw;
//   - a speaking posture that fades in with speech and back to the personal
//     rest pose in pauses;
//   - sway that ignores the speech (Ornstein-Uhlenbeck), and the head's
//     translation from rotating about the neck.
#pragma once

#include <vector>

#include "src/core/npy.h"
#include "src/core/random.h"
#include "src/data/speaker_style.h"
#include "src/data/speech_synthesizer.h"
#include "src/face/head_pose.h"

namespace posetalk {

struct SyntheticMotion {
  std::vector<HeadPose> poses;      // per frame, the clean ("true") motion
  std::vector<float> nod;           // per frame, 0..1: how far into a nod (for the brows)
  std::vector<float> blink;         // per frame, 0..1 eyelid closure
  std::vector<double> stressTimes;  // onsets of the stressed syllables, s
  std::vector<double> nodTimes;     // onsets of the nods taken, s
};

// `features` are the speech's [T, 29] features at `fps` (T frames of motion).
SyntheticMotion speechDrivenMotion(const SpeakerStyle& style, const std::vector<SpeechEvent>& events,
                                   const NpyArray& features, double fps, Random& random);

// The tracker's imperfection: white noise of the style's size on every pose.
std::vector<HeadPose> addTrackerJitter(const std::vector<HeadPose>& poses, const SpeakerStyle& style, Random& random);

}  // namespace posetalk
