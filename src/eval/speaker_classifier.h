// The paper's Table 4 judge: a 1D CNN that names the speaker of a 256-frame
// head-pose sequence from its motion alone (frame-to-frame pose changes,
// scaled by the dataset's overall spread, so rest poses do not give it away),
// trained on the training clips of every speaker (LibTorch, in
// speaker_classifier.cpp). Deterministic for a seed.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "src/data/dataset.h"
#include "src/face/head_pose.h"

namespace posetalk {

struct ClassifierOptions {
  size_t window = 256, stride = 16;
  int epochs = 15, batch = 32;
  double learningRate = 1e-3;
  uint64_t seed = 0;
};

class SpeakerClassifier {
 public:
  SpeakerClassifier(const std::string& datasetDir, const DatasetInfo& info, const ClassifierOptions& options = {});
  ~SpeakerClassifier();
  // P(speaker k | poses) for a window of options.window poses, in the dataset's speaker order.
  std::vector<float> probabilities(const std::vector<HeadPose>& poses) const;
  double trainingAccuracy() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace posetalk
