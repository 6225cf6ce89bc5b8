// What the benchmark programs share.
#pragma once

#include <chrono>

namespace posetalk::bench {

inline double secondsSince(std::chrono::steady_clock::time_point since) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - since).count();
}

}  // namespace posetalk::bench
