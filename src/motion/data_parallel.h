// Data-parallel training across processes (issue 18 item 4): each process
// takes its share of every batch, and the gradients are summed over the
// processes (LibTorch's c10d ProcessGroupGloo, an allreduce over TCP) before
// each optimizer step, so N processes make the model one process makes with
// the same global batch, to within float rounding.
//
// Configured as torchrun does it: RANK, WORLD_SIZE, MASTER_ADDR, MASTER_PORT
// in the environment (or Slurm's SLURM_PROCID and SLURM_NTASKS under srun),
// or the train commands' --rank, --world-size, --master-addr, --master-port.
// Rank 0 listens on MASTER_ADDR:MASTER_PORT (a TCPStore) for the others to
// meet; it alone writes checkpoints and the model.
#pragma once

#include <cstddef>
#include <memory>
#include <string>
#include <utility>

namespace torch::nn {
class Module;
}

namespace posetalk {

struct DataParallelConfig {
  int rank = 0, world = 1;
  std::string masterAddr = "127.0.0.1";
  int masterPort = 29500;
  int timeoutSeconds = 300;  // to wait for the others to meet
};

// From the environment, as above; world 1 when nothing is set. Throws Error
// naming the variable if one is malformed.
DataParallelConfig dataParallelFromEnvironment();

class DataParallel {
 public:
  // World 1: no communication at all. Otherwise meets the others (throws
  // Error naming the address if they do not come within the timeout).
  explicit DataParallel(const DataParallelConfig& config);
  ~DataParallel();
  DataParallel(const DataParallel&) = delete;
  DataParallel& operator=(const DataParallel&) = delete;

  int rank() const { return config_.rank; }
  int world() const { return config_.world; }
  bool leader() const { return config_.rank == 0; }
  // The rows [first, end) of a batch of `count` that this process takes:
  // contiguous, in rank order, sizes differing by at most one.
  std::pair<size_t, size_t> share(size_t count) const;
  // Every process gets rank 0's parameters (and buffers).
  void broadcastParameters(torch::nn::Module& module);
  // Sums the parameters' gradients over the processes (a parameter without
  // a gradient counts as zero).
  void sumGradients(torch::nn::Module& module);
  // Sums `values` over the processes.
  void sum(double* values, size_t n);
  // Wall time spent in the calls above so far (communication, and waiting
  // for the slowest process).
  double communicationSeconds() const { return seconds_; }

 private:
  DataParallelConfig config_;
  double seconds_ = 0;
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace posetalk
