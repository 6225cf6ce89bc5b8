// Data-parallel PoseGAN training (src/motion/data_parallel.h) on this
// machine: the time a step takes in one process on one thread (the
// reference), in one process on every core, and in two processes on one
// thread each, joined by Gloo over the loopback; the speed-ups over the
// reference and the communication (summing the gradients, waiting for the
// slower process included) per step, as rank 0 reports it. Each setting
// runs `posetalk train posegan` twice, for 1 and for 7 steps of 64 windows
// on a dataset made in the run, and a step's time is the difference over 6,
// so loading, validation and calibration drop out.
//
//   build/bench/bench_data_parallel [--batch 64]
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include "bench/bench_common.h"

#ifndef POSETALK_BIN
#error "POSETALK_BIN must name the posetalk binary"
#endif

namespace fs = std::filesystem;

namespace {

std::string quote(const std::string& s) { return posetalk::bench::shellQuote(s); }

void runOrExit(const std::string& command) {
  const int status = std::system(command.c_str());
  if (!WIFEXITED(status) || WEXITSTATUS(status) != 0) {
    std::fprintf(stderr, "bench_data_parallel: failed: %s\n", command.c_str());
    std::exit(1);
  }
}

std::string readAll(const fs::path& p) {
  std::ifstream in(p);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

}  // namespace

int main(int argc, char** argv) {
  int batch = 64;
  for (int i = 1; i + 1 < argc; i += 2) {
    if (std::string(argv[i]) == "--batch") {
      batch = std::atoi(argv[i + 1]);
    } else {
      std::fprintf(stderr, "bench_data_parallel: unknown option %s\n", argv[i]);
      return 2;
    }
  }
  const fs::path dir = fs::temp_directory_path() / ("posetalk-bench-dp-" + std::to_string(getpid()));
  fs::create_directories(dir);
  const posetalk::bench::RemovedAtExit cleanup{dir.string()};
  const std::string bin = quote(POSETALK_BIN), ds = quote((dir / "ds").string());
  runOrExit(bin + " -q dataset synth -o " + ds + " --speakers 2 --minutes 1.5 --clip-seconds 15");
  const int port = 30000 + int(getpid() % 20000);

  // Wall seconds of one training of `steps` steps; `world` processes, `threads` each.
  auto train = [&](int steps, int world, int threads, std::string* rank0Err) {
    const std::string args = " --threads " + std::to_string(threads) + " train posegan --data " + ds +
                             " --epochs 1 --stride 2 --batch " + std::to_string(batch) + " --max-windows " +
                             std::to_string(steps * batch) + " -o " + quote((dir / "m.pose").string());
    std::string command;
    if (world == 1) {
      command = bin + " -q" + args;
    } else {
      command = "(";
      for (int r = world - 1; r >= 0; --r) {
        command += bin + args + " --world-size " + std::to_string(world) + " --rank " + std::to_string(r) +
                   " --master-port " + std::to_string(port) + " 2> " + quote((dir / ("err" + std::to_string(r))).string()) +
                   " > /dev/null & ";
      }
      command += "wait)";
    }
    const auto start = std::chrono::steady_clock::now();
    runOrExit(command);
    const double seconds = posetalk::bench::secondsSince(start);
    if (rank0Err) *rank0Err = readAll(dir / "err0");
    return seconds;
  };
  struct Setting {
    const char* name;
    int world, threads;
  };
  const Setting settings[] = {{"1 process, 1 thread (reference)", 1, 1},
                              {"1 process, 2 threads", 1, 2},
                              {"2 processes, 1 thread each", 2, 1}};
  std::printf("bench_data_parallel: PoseGAN steps of %d windows (a step's time = (7 steps - 1 step) / 6)\n", batch);
  double reference = 0;
  for (const Setting& s : settings) {
    std::string err;
    const double one = train(1, s.world, s.threads, nullptr);
    const double seven = train(7, s.world, s.threads, s.world > 1 ? &err : nullptr);
    const double step = (seven - one) / 6;
    if (reference == 0) reference = step;
    std::printf("  %-34s %7.1f ms a step, %.2fx the reference", s.name, 1000 * step, reference / step);
    const size_t at = err.find("data parallel:");
    if (at != std::string::npos) {
      const std::string line = err.substr(at, err.find('\n', at) - at);
      std::printf("; rank 0: %s", line.c_str());
    }
    std::printf("\n");
    std::fflush(stdout);
  }
  return 0;
}
