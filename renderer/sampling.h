// Deterministic sampling: every random number is a hash of (pixel, sample,
// dimension, frame, seed), never a stream shared between pixels, so the
// image is bit-identical for any thread count and tile order.
#pragma once

#include <cmath>
#include <cstdint>

namespace posetalk {

inline uint32_t mix32(uint32_t h) {  // murmur3's finalizer
  h ^= h >> 16;
  h *= 0x85ebca6bu;
  h ^= h >> 13;
  h *= 0xc2b2ae35u;
  h ^= h >> 16;
  return h;
}

struct SampleKey {
  uint32_t x, y, sample, frame;
  uint64_t seed;
};

// A uniform number in [0, 1) for dimension `dim` of this sample.
inline float sample1D(const SampleKey& k, uint32_t dim) {
  uint32_t h = mix32(uint32_t(k.seed) ^ 0x9e3779b9u);
  h = mix32(h ^ uint32_t(k.seed >> 32));
  h = mix32(h ^ k.frame);
  h = mix32(h ^ k.x);
  h = mix32(h ^ (k.y * 0x632be5abu));
  h = mix32(h ^ k.sample);
  h = mix32(h ^ (dim * 0x27d4eb2du));
  return float(h >> 8) * (1.0f / 16777216.0f);
}

// The sub-pixel position of sample s of n: stratified on a k x k grid
// (k = ceil(sqrt(n))), jittered within its cell.
inline void pixelOffset(const SampleKey& k, uint32_t n, float& dx, float& dy) {
  if (n <= 1) {
    dx = sample1D(k, 0);
    dy = sample1D(k, 1);
    return;
  }
  const auto grid = uint32_t(std::ceil(std::sqrt(float(n))));
  const uint32_t cell = k.sample % (grid * grid);
  dx = (float(cell % grid) + sample1D(k, 0)) / float(grid);
  dy = (float(cell / grid) + sample1D(k, 1)) / float(grid);
}

}  // namespace posetalk
