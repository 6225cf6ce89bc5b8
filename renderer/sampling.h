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

// A sample's place in the hash chain: seed, frame, pixel and sample index
// hashed in that order, so each stage is computed once for all that share
// it (the frame's prefix once per frame, a pixel's once per pixel) and a
// random number costs one more step, not seven in series.
struct SampleKey {
  uint32_t h;
};

inline uint32_t frameHash(uint64_t seed, uint32_t frame) {
  uint32_t h = mix32(uint32_t(seed) ^ 0x9e3779b9u);
  h = mix32(h ^ uint32_t(seed >> 32));
  return mix32(h ^ frame);
}
inline uint32_t pixelHash(uint32_t frameH, uint32_t x, uint32_t y) {
  return mix32(mix32(frameH ^ x) ^ (y * 0x632be5abu));
}
inline SampleKey sampleKey(uint32_t pixelH, uint32_t sample) { return SampleKey{mix32(pixelH ^ sample)}; }
inline SampleKey sampleKey(uint32_t x, uint32_t y, uint32_t sample, uint32_t frame, uint64_t seed) {
  return sampleKey(pixelHash(frameHash(seed, frame), x, y), sample);
}

// A uniform number in [0, 1) for dimension `dim` of this sample.
inline float sample1D(const SampleKey& k, uint32_t dim) {
  return float(mix32(k.h ^ (dim * 0x27d4eb2du)) >> 8) * (1.0f / 16777216.0f);
}

// The side of the grid n samples are stratified on: ceil(sqrt(n)), 0 for
// one sample (anywhere in the pixel).
inline uint32_t pixelGrid(uint32_t n) { return n <= 1 ? 0 : uint32_t(std::ceil(std::sqrt(float(n)))); }

// The sub-pixel position of a sample, stratified on a grid x grid grid
// (pixelGrid of the pixel's sample count) and jittered within its cell, as
// a numerator and the divisor it is over (dx = jx / cell): the renderer
// divides for a packet's lanes at once. With no grid, anywhere in the pixel.
inline void pixelStratum(const SampleKey& k, uint32_t sample, uint32_t grid, float& jx, float& jy, float& cell) {
  if (grid == 0) {
    jx = sample1D(k, 0), jy = sample1D(k, 1), cell = 1.0f;
    return;
  }
  const uint32_t c = sample % (grid * grid);
  jx = float(c % grid) + sample1D(k, 0), jy = float(c / grid) + sample1D(k, 1), cell = float(grid);
}

// The sample of n at the middle of its pixel's grid (an odd grid's middle
// stratum: 4 of 9), or kNoSample. The renderer takes it at the pixel's
// centre along the lights' axes, as a one-sample render's, so adaptive
// sampling's refining pass can reuse the first pass's.
constexpr uint32_t kNoSample = ~0u;
inline uint32_t middleSample(uint32_t n) {
  const uint32_t grid = pixelGrid(n);
  const uint32_t middle = (grid * grid - 1) / 2;
  return grid >= 3 && grid % 2 == 1 && middle < n ? middle : kNoSample;
}

}  // namespace posetalk
