// A small, portable random number generator for everything posetalk makes
// from a seed (synthetic speakers, splits, initial weights' shuffles).
// std::mt19937 is portable but std::normal_distribution and std::shuffle are
// not (each standard library draws differently), so the same seed would give
// different datasets on different systems: SplitMix64 (Steele et al. 2014)
// with our own uniform and normal draws gives the same bytes everywhere.
#pragma once

#include <cmath>
#include <cstdint>
#include <string>

namespace posetalk {

inline uint64_t mix64(uint64_t z) {
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
  return z ^ (z >> 31);
}

// FNV-1a, to derive seeds from names ("speaker ada", "clip 3").
inline uint64_t hashString(const std::string& s, uint64_t h = 0xcbf29ce484222325ULL) {
  for (unsigned char c : s) h = (h ^ c) * 0x100000001b3ULL;
  return h;
}

class Random {
 public:
  explicit Random(uint64_t seed) : state_(seed) {}
  Random(uint64_t seed, const std::string& stream) : state_(mix64(seed) ^ hashString(stream)) {}
  uint64_t next() { return mix64(state_ += 0x9e3779b97f4a7c15ULL); }
  double uniform() { return double(next() >> 11) * 0x1.0p-53; }  // [0, 1)
  double uniform(double lo, double hi) { return lo + (hi - lo) * uniform(); }
  size_t below(size_t n) { return size_t(uniform() * double(n)) % (n ? n : 1); }
  bool chance(double p) { return uniform() < p; }
  double normal() {  // Box-Muller; one of the pair is dropped to keep the state simple
    const double u = 1.0 - uniform(), v = uniform();
    return std::sqrt(-2.0 * std::log(u)) * std::cos(2.0 * M_PI * v);
  }

 private:
  uint64_t state_;
};

}  // namespace posetalk
