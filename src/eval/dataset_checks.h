// The two checks a synthetic (or real) speaker must pass to be worth
// learning from (issue 4; the paper's Table 1 and its speaker-separability
// premise):
//
//  - Audio-pose coupling (Table 1): over 256-frame windows, the 29 x 6
//    Pearson correlations between speech features and head pose describe
//    how a person's head follows their speech. A one-class SVM (libsvm,
//    RBF) fitted on the true (audio, pose) windows of the training clips
//    must score the test clips' true pairs above pairs whose pose window is
//    taken from elsewhere in the same speaker's test clips.
//  - Separability: a multi-class SVM on pose-motion statistics of 256-frame
//    windows (velocity and acceleration spread, spectral bands, couplings
//    between axes; the window's mean pose removed) trained on the training
//    clips must name the speaker of test windows far above chance.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "src/data/dataset.h"

namespace posetalk {

// Pearson correlation of every feature column with every pose column over
// `frames` rows (29 x 6 = 174 values, feature-major); a constant column
// correlates 0. The two windows may start at different rows (a shuffled pair).
std::vector<float> featurePoseCorrelations(const NpyArray& features, size_t featureBegin, const NpyArray& poses,
                                           size_t poseBegin, size_t frames);

struct CouplingScore {
  std::string speaker;
  size_t trainWindows = 0, testWindows = 0;
  double trueAccepted = 0, shuffledAccepted = 0;  // fraction the SVM calls inliers
  double trueScore = 0, shuffledScore = 0;        // mean decision value
  double auc = 0;  // P(a true pair scores above a shuffled pair)
  bool passed() const { return trueScore > shuffledScore && auc > 0.6; }
};

struct SeparabilityScore {
  std::vector<std::string> speakers;
  std::vector<std::vector<int>> confusion;  // [true][predicted], test windows
  double accuracy = 0, chance = 0;
  bool passed() const { return accuracy > std::max(0.5, 2 * chance); }
};

struct CheckOptions {
  size_t window = 256;
  size_t stride = 32;
  uint64_t seed = 0;
};

// The one-class SVM of Table 1 for one speaker, fitted on the true
// (speech, pose) windows of its training clips. Eval also asks it about
// generated poses: a model whose head follows the speech the way this
// speaker's does is accepted as often as the real motion.
class CouplingModel {
 public:
  CouplingModel(const std::string& datasetDir, const DatasetInfo& info, const DatasetSpeaker& speaker,
                const CheckOptions& options = {});
  ~CouplingModel();
  CouplingModel(const CouplingModel&) = delete;
  CouplingModel& operator=(const CouplingModel&) = delete;
  // The SVM's decision value for `window` frames of speech from featureBegin
  // and pose from poseBegin (>= 0: an inlier). Pearson correlations ignore
  // scale, so features and poses may be raw or normalized.
  double decision(const NpyArray& features, size_t featureBegin, const NpyArray& poses, size_t poseBegin) const;
  size_t trainingWindows() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// How much and how fast a speaker's head moves while speaking, in the
// measures published for real heads (docs/synthetic-speakers.md), so that a
// dataset can be set beside them: Busso et al. 2007 (spread and range of
// each rotation within a sentence), Graf et al. 2002 (pitch the strongest
// axis), Hadar et al. 1983 (speed). Speech is where the clip's sound is
// more than 15 dB over its quietest tenth; a phrase is speech between
// silences of 0.15 s or more, kept if it lasts 1 s or more. The poses are
// the true ones where the dataset has them (synthetic speakers), else the
// tracked and filtered ones.
struct HeadMotionStatistics {
  std::string speaker;
  size_t phrases = 0;
  double speechMinutes = 0;
  double phraseStd[3] = {0, 0, 0};    // pitch, yaw, roll: mean over phrases of the std about the phrase's mean, deg
  double phraseRange[3] = {0, 0, 0};  // mean over phrases of largest - smallest, deg
  double speedMean = 0, speed95 = 0;  // angular speed in speech (the frame-to-frame rotation's angle x fps), deg/s
  double nodsPerMinute = 0;  // turns of pitch (either way) 2 deg or more above the lowest pitch within 0.5 s on both sides
};
std::vector<HeadMotionStatistics> headMotionStatistics(const std::string& datasetDir, const DatasetInfo& info);

std::vector<CouplingScore> checkAudioPoseCoupling(const std::string& datasetDir, const DatasetInfo& info,
                                                  const CheckOptions& options = {});
SeparabilityScore checkSpeakerSeparability(const std::string& datasetDir, const DatasetInfo& info,
                                           const CheckOptions& options = {});

}  // namespace posetalk
