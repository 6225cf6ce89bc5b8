// What the benchmark programs share.
#pragma once

#include <chrono>
#include <ctime>
#include <filesystem>
#include <string>
#include <system_error>

namespace posetalk::bench {

inline double secondsSince(std::chrono::steady_clock::time_point since) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - since).count();
}

// CPU time of the whole process (all threads), in seconds: on a machine
// shared with other jobs it counts the work done, not the time waited for a
// core, so it varies far less from run to run than wall time.
inline double processCpuSeconds() {
  timespec t{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t);
  return double(t.tv_sec) + 1e-9 * double(t.tv_nsec);
}

// `s` as one word for /bin/sh (the benchmarks that run the posetalk binary).
inline std::string shellQuote(const std::string& s) {
  std::string q = "'";
  for (char c : s) q += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return q + "'";
}

// A benchmark's scratch folder, removed when the benchmark returns or throws.
struct RemovedAtExit {
  std::string dir;
  ~RemovedAtExit() {
    std::error_code ec;
    std::filesystem::remove_all(dir, ec);
  }
};

}  // namespace posetalk::bench
