// PGFace (the paper's Sec. 4.2): the face shape of a frame from the speech
// around it and the head's pose. Input: the 16-frame window of speech
// features (frames t-7 .. t+8, the target the 8th) and the frame's pose,
// normalized per speaker; output: the frame's identity + expression
// coefficients. Loss on the morphable model's vertices, the lower face
// weighted 10x:
//   mu1 L_shape + mu2 L_s-motion   (1, 10)
//   L_shape    = sum_v w_v |S_v(c^) - S_v(c)|^2 / sum_v w_v
//   L_s-motion = the same on the change from frame t-1 to t
// Since S is linear in c (S = mean + B c), both are exact quadratic forms
// (c^ - c)^T G (c^ - c) with G = B^T W B: computed once from the model's
// bases, so a step costs K^2, not the vertex count.
// With `fixedIdentity` it is the paper's fixed-identity baseline (as VOCA,
// which animates a given template): one identity for everyone, the mean over
// all training frames, and only the expression is predicted.
#pragma once

#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "src/core/npy.h"
#include "src/data/pose_preprocessing.h"
#include "src/face/morphable_model.h"
#include "src/motion/posegan.h"

namespace posetalk {

constexpr int kFaceModelVersion = 1;

struct PgFaceConfig {
  int featureDims = 29;
  int context = 16;  // frames of speech around the target
  int width = 64;
  int identityDims = 0, expressionDims = 0;
  bool fixedIdentity = false;
};

struct FaceModelSpeaker {
  std::string name;
  PoseNormalization poses;
  std::vector<float> identity;  // mean identity over the training clips (all speakers' for the baseline)
};

struct FaceModelInfo : TrainedModelInfo {  // validationLoss in mm^2, weighted
  PgFaceConfig config;
  std::string morphableModel;
  std::vector<FaceModelSpeaker> speakers;
  double lowerFaceWeight = 10;
  double closureWeight = 0;  // of the frames whose lips close over an open jaw (trainPgFace)
  const FaceModelSpeaker* speaker(const std::string& name) const;
};

struct FaceTrainOptions {
  std::string dataset;
  std::vector<std::string> speakers;
  std::string output, init;
  std::string model;  // the morphable model: "" = the dataset's ("builtin" or a .ptm)
  PgFaceConfig config;
  int epochs = 50, batch = 64, stride = 1;  // stride: frames between training samples
  double learningRate = 1e-4, mu1 = 1, mu2 = 10, lowerFaceWeight = 10;
  double closureWeight = 4;  // extra weight of frames whose lips close over an open jaw (/p b m/)
  uint64_t seed = 0;
  int threads = 0;
  DataParallelConfig parallel;  // several processes, as train posegan (data_parallel.h)
  size_t maxSamples = 0;
};

// The weighted Gram matrix G = B^T W B of the model's bases (identity then
// expression), normalized by the total weight: (c^ - c)^T G (c^ - c) is the
// weighted mean squared vertex error in mm^2.
// The morphable model a dataset's coefficients drive ("builtin" or a .ptm);
// any other name is an Error asking for --model.
MorphableModel datasetMorphableModel(const std::string& name, const std::string& dataset);

Eigen::MatrixXd shapeLossGram(const MorphableModel& model, double lowerFaceWeight);

FaceModelInfo trainPgFace(const FaceTrainOptions& options, const std::function<void(const TrainProgress&)>& progress);

class FaceGenerator {
 public:
  explicit FaceGenerator(const std::string& modelPath);
  ~FaceGenerator();
  const FaceModelInfo& info() const;
  // Coefficients [T, identity + expression] for raw features [T, D] and the
  // head's poses (one per frame).
  NpyArray generate(const NpyArray& features, const std::vector<HeadPose>& poses, const std::string& speaker) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace posetalk
