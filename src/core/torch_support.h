// What every LibTorch translation unit of posetalk shares (header-only: only
// the few files that include torch use it, and they link torch themselves):
// model files (a magic line, a JSON configuration, the weights), training
// checkpoints that resume a killed run, seeded epoch orders, thread count.
#pragma once

#include <torch/torch.h>

#include <filesystem>
#include <fstream>
#include <limits>
#include <sstream>
#include <string>
#include <thread>
#include <utility>
#include <vector>

#include "src/core/atomic_output.h"
#include "src/core/error.h"
#include "src/core/json_reader.h"
#include "src/core/model_header.h"
#include "src/core/random.h"

namespace posetalk::torchutil {

inline torch::Tensor lrelu(const torch::Tensor& x) {
  return torch::nn::functional::leaky_relu(x, torch::nn::functional::LeakyReLUFuncOptions().negative_slope(0.2));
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
  ModelHeader h = readModelHeader(path, magic, what);
  std::ifstream f(path, std::ios::binary);
  f.seekg(std::streamoff(h.weightsOffset));
  std::stringstream rest;
  rest << f.rdbuf();
  return {std::move(h.config), rest.str()};
}

inline void loadWeights(torch::nn::Module& module, const std::string& bytes, const std::string& path, const char* what) {
  try {
    std::istringstream in(bytes);
    torch::serialize::InputArchive archive;
    archive.load_from(in);
    module.load(archive);
  } catch (const std::exception&) {  // c10::Error, and std::out_of_range from a damaged archive's maps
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
    } catch (const std::exception&) {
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

// The version check every model file starts with.
inline void checkVersion(JsonReader& r, const std::string& file, const char* what, int supported) {
  const int version = r.integer("version", 1, 1 << 20);
  if (version > supported) fail("{}: {} version {} is newer than this posetalk reads ({})", file, what, version, supported);
  r.string("kind");
}

// at::set_num_threads costs even when the count does not change (it resets
// the intra-op pools), and inference asks for it on every call: only a change
// is passed on.
inline void setThreads(int threads) {
  const int n = threads > 0 ? threads : int(std::max(1u, std::thread::hardware_concurrency()));
  if (at::get_num_threads() != n) at::set_num_threads(n);
}

}  // namespace posetalk::torchutil
