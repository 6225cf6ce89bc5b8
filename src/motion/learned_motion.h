// The learned motion of `posetalk synth`: PoseGAN's head poses and PGFace's
// face coefficients for a whole audio file, computed up front at the models'
// frame rate (a few hundred bytes a frame, so an hour is tens of MB, not
// frames) and served frame by frame at the video's rate (linearly
// resampled when the rates differ). The identity is PGFace's mean over the
// whole audio: one person, one face shape for the video. A head other than
// the one PGFace was trained on (an ICT-FaceKit head, a glTF avatar) keeps
// its own identity, and its expression modes take PGFace's through the names
// they share (ARKit's; src/face/arkit_blendshapes.h).
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "src/audio/phone_recognizer.h"
#include "src/core/npy.h"
#include "src/motion/loudness_motion.h"

namespace posetalk {

struct LearnedMotionOptions {
  std::string audio;
  std::string poseModel;  // a PoseGAN (or CNN) .pose file
  // Instead of the pose model, one of the paper's baselines: "mean" (the
  // speaker's mean pose throughout, from poseModel's statistics), "random"
  // or "nn" (real poses from the speaker's training clips in `dataset`).
  std::string poseBaseline;
  std::string dataset;
  std::string faceModel;  // a PGFace .face file; empty: the neutral face (another source drives it)
  std::string speaker;
  double fps = 30;        // the video's
  int threads = 0;        // for the speech features (0: all cores)
  uint64_t seed = 0;      // PoseGAN's take: another seed, another equally plausible motion
  // The lips close at the recognizer's /p b m/ and the mouth rests in its
  // pauses (src/motion/lip_closure.h); only with a face model that hears phones.
  bool lipClosures = true;
  bool postfilter = true;  // PoseGAN's calibrated motion postfilter (src/motion/pose_postfilter.h)
};

class FaceGenerator;

class LearnedMotion {
 public:
  LearnedMotion(const LearnedMotionOptions& options, const MorphableModel& model);
  // In two steps, so that the audio is heard while the head is made: the
  // speech features and the models' poses and coefficients (no head needed),
  // then fitTo the head (its modes, the video's rate) before any frame().
  explicit LearnedMotion(const LearnedMotionOptions& options);
  void fitTo(const MorphableModel& model);
  ~LearnedMotion();
  FrameMotion frame(int64_t i) const;  // any order
  size_t frames() const { return poses_.size(); }

 private:
  LearnedMotionOptions options_;
  std::unique_ptr<FaceGenerator> face_;
  // What the models made of the audio, at their own rate.
  double modelFps_ = 30;
  std::vector<PhoneSegment> phones_;
  std::vector<HeadPose> heardPoses_;
  NpyArray heardCoefficients_;
  // Fitted to the head, at the video's rate.
  std::vector<HeadPose> poses_;
  NpyArray expression_;  // [T, expression dims]
  Eigen::VectorXf identity_;
};

}  // namespace posetalk
