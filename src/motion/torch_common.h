// What the LibTorch translation units of src/motion share (private: only
// posegan.cpp and pgface.cpp include it, so torch stays out of the public
// headers): layers, model files, checkpoints, normalization.
#pragma once

#include <torch/torch.h>

#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include "src/core/atomic_output.h"
#include "src/core/error.h"
#include "src/core/json_reader.h"
#include "src/core/npy.h"
#include "src/core/random.h"
#include "src/motion/posegan.h"

namespace posetalk::torchutil {

inline torch::Tensor lrelu(const torch::Tensor& x) {
  return torch::nn::functional::leaky_relu(x, torch::nn::functional::LeakyReLUFuncOptions().negative_slope(0.2));
}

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

// A model file: a magic line, the configuration as one JSON line, then the
// torch archive of the weights. Written atomically.
inline void writeModelFile(const std::string& path, const char* magic, const json& config, torch::nn::Module& module) {
  torch::serialize::OutputArchive archive;
  module.save(archive);
  std::ostringstream weights;
  archive.save_to(weights);
  writeFileAtomically(path, std::string(magic) + "\n" + config.dump() + "\n" + weights.str());
}

// The configuration and the weights' bytes; `what` names the kind in errors.
inline std::pair<json, std::string> readModelFile(const std::string& path, const char* magic, const char* what) {
  if (!std::filesystem::is_regular_file(path)) fail("{}: no such {} file", path, what);
  std::ifstream f(path, std::ios::binary);
  std::string line, header;
  if (!std::getline(f, line) || line != magic) fail("{}: not a posetalk {} (no {} header)", path, what, magic);
  if (!std::getline(f, header)) fail("{}: truncated {} (no configuration)", path, what);
  json j;
  try {
    j = json::parse(header);
  } catch (const json::parse_error&) {
    fail("{}: damaged {} (its configuration is not valid JSON)", path, what);
  }
  std::stringstream rest;
  rest << f.rdbuf();
  return {j, rest.str()};
}

inline void loadWeights(torch::nn::Module& module, const std::string& bytes, const std::string& path, const char* what) {
  try {
    std::istringstream in(bytes);
    torch::serialize::InputArchive archive;
    archive.load_from(in);
    module.load(archive);
  } catch (const c10::Error&) {
    fail("{}: truncated or damaged {} weights", path, what);
  }
}

inline void copyParameters(torch::nn::Module& from, torch::nn::Module& to) {
  torch::NoGradGuard noGrad;
  const auto src = from.parameters();
  auto dst = to.parameters();
  for (size_t k = 0; k < src.size(); ++k) dst[k].copy_(src[k]);
}

// The training state written after every epoch, so that a killed run
// resumes where it was: the networks, their optimizers, the best weights.
struct Checkpoint {
  std::vector<std::pair<std::string, torch::nn::Module*>> modules;
  std::vector<std::pair<std::string, torch::optim::Optimizer*>> optimizers;
  int epoch = 0, bestEpoch = 0;
  double bestLoss = std::numeric_limits<double>::infinity();

  void save(const std::string& path) const {
    torch::serialize::OutputArchive a;
    for (const auto& [name, m] : modules) {
      torch::serialize::OutputArchive sub;
      m->save(sub);
      a.write(name, sub);
    }
    for (const auto& [name, o] : optimizers) {
      torch::serialize::OutputArchive sub;
      o->save(sub);
      a.write(name, sub);
    }
    a.write("epoch", torch::tensor(int64_t(epoch)));
    a.write("best_epoch", torch::tensor(int64_t(bestEpoch)));
    a.write("best_loss", torch::tensor(bestLoss, torch::kFloat64));
    std::ostringstream bytes;
    a.save_to(bytes);
    writeFileAtomically(path, bytes.str());
  }
  // False if there is no checkpoint; throws Error if it is damaged.
  bool load(const std::string& path) {
    if (!std::filesystem::exists(path)) return false;
    try {
      torch::serialize::InputArchive a;
      a.load_from(path);
      for (const auto& [name, m] : modules) {
        torch::serialize::InputArchive sub;
        a.read(name, sub);
        m->load(sub);
      }
      for (const auto& [name, o] : optimizers) {
        torch::serialize::InputArchive sub;
        a.read(name, sub);
        o->load(sub);
      }
      torch::Tensor e, be, bl;
      a.read("epoch", e), a.read("best_epoch", be), a.read("best_loss", bl);
      epoch = int(e.item<int64_t>()), bestEpoch = int(be.item<int64_t>()), bestLoss = bl.item<double>();
    } catch (const c10::Error&) {
      fail("{}: a damaged checkpoint; remove it to start over", path);
    }
    return true;
  }
};

// An epoch's order of `n` items: from (seed, name, epoch) only, so a resumed
// run sees the same batches as an uninterrupted one.
inline std::vector<size_t> epochOrder(size_t n, uint64_t seed, const std::string& name, int epoch) {
  std::vector<size_t> order(n);
  for (size_t i = 0; i < n; ++i) order[i] = i;
  Random random(seed, name + " epoch " + std::to_string(epoch));
  for (size_t i = n; i > 1; --i) std::swap(order[i - 1], order[random.below(i)]);
  return order;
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

// The version check every model file starts with.
inline void checkVersion(JsonReader& r, const std::string& file, const char* what, int supported) {
  const int version = r.integer("version", 1, 1 << 20);
  if (version > supported) fail("{}: {} version {} is newer than this posetalk reads ({})", file, what, version, supported);
  r.string("kind");
}

inline void setThreads(int threads) {
  at::set_num_threads(threads > 0 ? threads : int(std::max(1u, std::thread::hardware_concurrency())));
}

}  // namespace posetalk::torchutil
