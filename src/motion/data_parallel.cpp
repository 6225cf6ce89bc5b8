#include "src/motion/data_parallel.h"

#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <vector>

#define USE_C10D_GLOO 1
#include <torch/csrc/distributed/c10d/ProcessGroupGloo.hpp>
#include <torch/csrc/distributed/c10d/TCPStore.hpp>
#include <torch/torch.h>

#include "src/core/error.h"

namespace posetalk {
namespace {

// Adds the time until it goes to `total`.
struct Stopwatch {
  double& total;
  std::chrono::steady_clock::time_point start = std::chrono::steady_clock::now();
  ~Stopwatch() { total += std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count(); }
};

// An integer from the environment, or `fallback` if unset.
int integerFromEnvironment(const char* name, int fallback, int lo, int hi) {
  const char* v = std::getenv(name);
  if (!v || !*v) return fallback;
  char* end = nullptr;
  const long x = std::strtol(v, &end, 10);
  if (*end != '\0' || x < lo || x > hi) fail("${} {}: expected a whole number from {} to {}", name, v, lo, hi);
  return int(x);
}

}  // namespace

DataParallelConfig dataParallelFromEnvironment() {
  DataParallelConfig c;
  // torchrun's variables first; under srun, Slurm's.
  const bool torchrun = std::getenv("WORLD_SIZE") != nullptr;
  c.world = integerFromEnvironment(torchrun ? "WORLD_SIZE" : "SLURM_NTASKS", 1, 1, 4096);
  c.rank = integerFromEnvironment(torchrun ? "RANK" : "SLURM_PROCID", 0, 0, 4095);
  if (c.rank >= c.world) fail("${} {}: must be below the world size {}", torchrun ? "RANK" : "SLURM_PROCID", c.rank, c.world);
  if (const char* a = std::getenv("MASTER_ADDR"); a && *a) c.masterAddr = a;
  c.masterPort = integerFromEnvironment("MASTER_PORT", c.masterPort, 1, 65535);
  return c;
}

struct DataParallel::Impl {
  c10::intrusive_ptr<c10d::ProcessGroupGloo> group;
};

DataParallel::DataParallel(const DataParallelConfig& config) : config_(config), impl_(std::make_unique<Impl>()) {
  if (config.world < 1 || config.rank < 0 || config.rank >= config.world) {
    failUsage("--rank {} of --world-size {}: expected 0 <= rank < world size", config.rank, config.world);
  }
  if (config.world == 1) return;
  try {
    c10d::TCPStoreOptions store;
    store.port = uint16_t(config.masterPort);
    store.isServer = config.rank == 0;
    store.numWorkers = size_t(config.world);
    store.timeout = std::chrono::seconds(config.timeoutSeconds);
    auto tcp = c10::make_intrusive<c10d::TCPStore>(config.masterAddr, store);
    auto options = c10d::ProcessGroupGloo::Options::create(std::chrono::seconds(config.timeoutSeconds));
    // On one machine, the loopback; across machines, the interface this host's name resolves to.
    const bool local = config.masterAddr == "127.0.0.1" || config.masterAddr == "localhost";
    options->devices.push_back(local ? c10d::ProcessGroupGloo::createDeviceForHostname("127.0.0.1")
                                     : c10d::ProcessGroupGloo::createDefaultDevice());
    impl_->group = c10::make_intrusive<c10d::ProcessGroupGloo>(tcp, config.rank, config.world, options);
  } catch (const std::exception& e) {
    std::string what = e.what();
    if (const size_t cut = what.find('\n'); cut != std::string::npos) what.resize(cut);
    fail("data-parallel training: rank {} of {} could not meet the others at {}:{}: {}", config.rank, config.world,
         config.masterAddr, config.masterPort, what);
  }
}

DataParallel::~DataParallel() = default;

std::pair<size_t, size_t> DataParallel::share(size_t count) const {
  const size_t w = size_t(config_.world), r = size_t(config_.rank);
  const size_t base = count / w, extra = count % w;
  const size_t first = r * base + std::min(r, extra);
  return {first, first + base + (r < extra ? 1 : 0)};
}

void DataParallel::broadcastParameters(torch::nn::Module& module) {
  if (!impl_->group) return;
  const Stopwatch watch{seconds_};
  torch::NoGradGuard noGrad;
  std::vector<at::Tensor> tensors;
  for (const at::Tensor& p : module.parameters()) tensors.push_back(p.data());
  for (const at::Tensor& b : module.buffers()) tensors.push_back(b);
  for (at::Tensor& t : tensors) {
    std::vector<at::Tensor> one = {t};
    impl_->group->broadcast(one)->wait();
  }
}

void DataParallel::sumGradients(torch::nn::Module& module) {
  if (!impl_->group) return;
  const Stopwatch watch{seconds_};
  // One flat tensor: a single allreduce per step rather than one per parameter.
  std::vector<at::Tensor> grads;
  for (at::Tensor& p : module.parameters()) {
    if (!p.grad().defined()) p.mutable_grad() = torch::zeros_like(p);
    grads.push_back(p.grad().reshape({-1}));
  }
  std::vector<at::Tensor> flat = {torch::cat(grads)};
  impl_->group->allreduce(flat)->wait();
  int64_t at = 0;
  for (at::Tensor& p : module.parameters()) {
    const int64_t n = p.numel();
    p.mutable_grad().copy_(flat[0].slice(0, at, at + n).view_as(p));
    at += n;
  }
}

void DataParallel::sum(double* values, size_t n) {
  if (!impl_->group || n == 0) return;
  const Stopwatch watch{seconds_};
  std::vector<at::Tensor> t = {torch::from_blob(values, {int64_t(n)}, torch::kFloat64).clone()};
  impl_->group->allreduce(t)->wait();
  std::copy_n(t[0].data_ptr<double>(), n, values);
}

}  // namespace posetalk
