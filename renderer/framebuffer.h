// The rendered image and its AOV passes, all linear float.
#pragma once

#include <cstdint>
#include <vector>

namespace posetalk {

enum AovFlags : uint32_t {
  kAovNone = 0,
  kAovDepth = 1,   // Z: camera-space depth in mm (0 where nothing is hit)
  kAovNormal = 2,  // N.xyz: camera-space shading normal
  kAovAlbedo = 4,  // albedo.rgb
  kAovMask = 8,    // A: the fraction of samples that hit the head or props
  kAovUv = 16,     // uv.uv: texture coordinates
};

struct Framebuffer {
  int width = 0, height = 0;
  uint32_t aovs = kAovNone;
  std::vector<float> rgb;  // 3 per pixel, linear
  std::vector<float> alpha, depth, normal, albedo, uv;

  void resize(int w, int h, uint32_t aovFlags) {
    width = w;
    height = h;
    aovs = aovFlags;
    const size_t n = size_t(w) * size_t(h);
    rgb.assign(n * 3, 0.0f);
    alpha.assign(n, 0.0f);  // always kept: PNG alpha and compositing need it
    depth.assign(aovs & kAovDepth ? n : 0, 0.0f);
    normal.assign(aovs & kAovNormal ? n * 3 : 0, 0.0f);
    albedo.assign(aovs & kAovAlbedo ? n * 3 : 0, 0.0f);
    uv.assign(aovs & kAovUv ? n * 2 : 0, 0.0f);
  }
};

}  // namespace posetalk
