// What the LibTorch translation units of src/motion share beyond
// src/core/torch_support.h (private: only posegan.cpp and pgface.cpp include
// it, so torch stays out of the public headers): 1D layers, normalization,
// the training record and speaker statistics every motion model file holds.
#pragma once

#include <torch/torch.h>

#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include "src/core/npy.h"
#include "src/core/torch_support.h"
#include "src/motion/posegan.h"

namespace posetalk::torchutil {

// k-wide 1D convolution keeping the length (stride 1) or halving it (stride 2).
inline torch::nn::Conv1d conv(int in, int out, int k, int stride = 1) {
  return torch::nn::Conv1d(torch::nn::Conv1dOptions(in, out, k).stride(stride).padding(stride == 2 ? (k - 2) / 2 : k / 2));
}

// Rows [T, D] of an NPY, normalized per column, as a [D, T] tensor.
inline torch::Tensor normalizedColumns(const NpyArray& a, const std::vector<float>& mean, const std::vector<float>& sd) {
  const auto t = int64_t(a.rows()), d = int64_t(a.cols());
  torch::Tensor x = torch::from_blob(const_cast<float*>(a.data.data()), {t, d}, torch::kFloat32).clone();
  x = (x - torch::tensor(mean).unsqueeze(0)) / torch::tensor(sd).unsqueeze(0);
  return x.t().contiguous();
}

inline torch::Tensor normalizedPoses(const NpyArray& poses, const PoseNormalization& n) {
  return normalizedColumns(poses, std::vector<float>(n.mean.begin(), n.mean.end()), std::vector<float>(n.std.begin(), n.std.end()));
}

// The parts of a model file's configuration every learned model has.
inline void writeCommon(json& j, const TrainedModelInfo& m) {
  j["features"] = {{"type", m.featureType}, {"mean", m.featureMean}, {"std", m.featureStd}};
  j["fps"] = {m.fpsNum, m.fpsDen};
  j["training"] = {{"epochs", m.epochs}, {"best_epoch", m.bestEpoch}, {"validation_loss", m.validationLoss},
                   {"dataset", m.dataset}};
  j["created_by"] = m.createdBy;
}

inline void readCommon(JsonReader& r, size_t featureDims, TrainedModelInfo& m) {
  JsonReader f = r.object("features");
  m.featureType = f.string("type");
  m.featureMean = f.numbers("mean", featureDims);
  m.featureStd = f.numbers("std", featureDims);
  const auto fps = r.numbers("fps", 2);
  m.fpsNum = int(fps[0]), m.fpsDen = int(fps[1]);
  JsonReader t = r.object("training");
  m.epochs = t.integer("epochs", 0, 1 << 20);
  m.bestEpoch = t.integer("best_epoch", 0, 1 << 20);
  m.validationLoss = t.number("validation_loss", 0, 1e30);
  m.dataset = t.string("dataset");
  m.createdBy = r.string("created_by");
}

inline json speakerPosesJson(const std::string& name, const PoseNormalization& poses) {
  return {{"name", name}, {"pose_mean", poses.mean}, {"pose_std", poses.std}};
}

inline void readSpeakerPoses(JsonReader& s, std::string& name, PoseNormalization& poses) {
  name = s.string("name");
  const auto mean = s.numbers("pose_mean", 6), sd = s.numbers("pose_std", 6);
  for (size_t k = 0; k < 6; ++k) poses.mean[k] = mean[k], poses.std[k] = sd[k];
}

}  // namespace posetalk::torchutil
