// `posetalk eval`: the paper's tables on a dataset's test split.
//   Table 2: L_pose and L_p-motion (as in training, on poses normalized per
//            speaker) over the test clips' 256-frame windows for Mean,
//            Random, NN, CNN and PoseGAN; the generators start each window
//            from its true initial pose.
//   Table 3: L_shape and L_s-motion (mm^2 on the model's vertices, lower
//            face x10) for the fixed-identity baseline and PGFace, given the
//            true poses.
//   Table 4: a CNN trained on the training clips to name the speaker from
//            256 frames of pose motion gives, for every method's output on
//            the test windows, its confidence in the true speaker ("Real" is
//            the tracked test motion itself).
//   Table 1: the one-class SVM of `dataset check` (29 x 6 speech-pose
//            correlations over 256 frames), fitted per speaker on the
//            training clips, judges every method's test windows: the
//            fraction it accepts as this speaker's head following this
//            speech. "Random" (a real pose window of the speaker, from
//            elsewhere) is the paper's random-pose row. Mean has no row:
//            the correlations of a constant pose are undefined.
//   Table 4 has a second judge beside the paper's: one that sees each
//            window's amplitude (src/eval/speaker_classifier.h says why the
//            paper's barely does).
//   Table 5: motion realism (src/eval/motion_realism.h) on Table 2's
//            windows, per (method, speaker) and over all speakers: the
//            amplitude ratio per rotation axis and of the angular velocity,
//            generated vs real; the Fréchet distance between the real and
//            the method's windows in the amplitude-aware judge's embedding;
//            the diversity of two takes with different seeds (--seed and
//            --seed + 1); Beat Align against the energy onsets of the
//            clip's audio.wav.
//   The audio-visual offset: the lag (frames) at which PGFace's mouth
//   opening correlates best with the speech's energy (0 = in sync).
// Model paths may contain "{speaker}" for per-speaker models.
#pragma once

#include <array>
#include <string>
#include <vector>

#include "src/face/head_pose.h"

namespace posetalk {

struct ModelEvalOptions {
  std::string dataset;
  std::string posegan, cnn;      // .pose files (patterns); empty: row omitted
  std::string pgface, fixedFace; // .face files; empty: row omitted
  std::string model;             // the morphable model ("" = the dataset's)
  size_t window = 256;
  uint64_t seed = 0;
  int classifierEpochs = 15;  // Table 4's judges; 0 skips Table 4 (and Table 5's Fréchet distance)
  bool coupling = true;       // Table 1
  std::vector<std::string> speakers;  // test windows of these only (empty: all); the judges learn from all
  int threads = 0;  // the judges' training threads (0: all cores); their weights depend on it
};

struct PoseScore {
  std::string method;
  double pose = 0, motion = 0;
  size_t windows = 0;
  // L_pose's frame term per pose dimension (pitch, yaw, roll, tx, ty, tz:
  // the mean over the windows' frames of the squared normalized error); their
  // mean is L_pose without the initial-pose term. Which dimensions a model
  // loses on.
  std::array<double, 6> perDimension{};
};
struct FaceScore {
  std::string method;
  double shape = 0, motion = 0;
  size_t frames = 0;
};
struct ConfidenceScore {
  std::string method;
  double confidence = 0;  // mean P(true speaker) from the classifier
  double named = 0;       // fraction of windows where the true speaker is the most probable
  std::string rival;      // the other speaker with the highest mean probability
  double rivalConfidence = 0;
  size_t windows = 0;
};
struct CouplingRow {
  std::string method;
  double accepted = 0;  // fraction of windows the one-class SVM accepts
  double score = 0;     // mean decision value
  size_t windows = 0;
};
// Table 5: one method's motion realism on one speaker's test windows, or on
// every scored speaker's ("all": the sums pooled over their windows).
struct MotionRealismRow {
  std::string method, speaker;
  std::array<double, 3> amplitude{};  // pitch, yaw, roll: RMS within-window deviation, generated / real
  double velocity = 0;                // RMS angular velocity, generated / real
  bool hasFrechet = false;            // needs the classifier
  double frechet = 0;                 // squared Fréchet distance, the amplitude-aware judge's embedding
  bool hasDiversity = false;          // not for Real (it has one take)
  std::array<double, 3> diversity{};          // mean |take 1 - take 2| per axis, degrees
  std::array<double, 3> diversityFraction{};  // the same over the real motion's RMS deviation per axis
  double beatAlign = 0;               // mean over motion beats of exp(-d^2 / (2 sigma^2)), sigma 3 frames
  size_t motionBeats = 0;
  std::array<double, 3> realRmsDegrees{};  // the real motion's RMS within-window deviation, for reference
  double realSpeedDegrees = 0;             // the real motion's RMS angular speed, degrees per frame
  size_t windows = 0;
};
// One method's poses over a speaker's first test window (for figures).
struct PoseTrack {
  std::string speaker, method;
  std::vector<HeadPose> poses;
};
struct ModelEvalReport {
  std::vector<CouplingRow> table1;
  std::vector<PoseScore> table2;
  std::vector<ConfidenceScore> table4;
  double classifierTrainingAccuracy = 0;
  std::vector<ConfidenceScore> table4Amplitude;  // the amplitude-aware judge, the same methods in the same order
  double amplitudeClassifierTrainingAccuracy = 0;
  std::vector<MotionRealismRow> table5;  // by method (Real first), its speakers in dataset order, then "all"
  size_t speechBeats = 0;                // energy onsets in the scored windows
  double scoredSeconds = 0;
  std::vector<FaceScore> table3;
  bool hasOffset = false;
  int avOffset = 0;
  double avCorrelation = 0;
  std::vector<PoseTrack> tracks;
};

ModelEvalReport evaluateModels(const ModelEvalOptions& options);
std::string evalMarkdown(const ModelEvalReport& report);
// eval.md, table1.csv, table2.csv, table3.csv, table4.csv (the amplitude-aware
// judge's columns after the paper's), table5.csv, poses.csv (the tracks, with
// OpenFace's pose column names)
void writeEvalCsv(const ModelEvalReport& report, const std::string& dir);

}  // namespace posetalk
