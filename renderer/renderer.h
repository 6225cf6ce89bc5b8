// The ray tracer: one deforming head mesh (Embree, refitted every frame) and
// optional static props, lit by a spherical-harmonics environment and
// directional lights with ray-traced (optionally soft) shadows, with optional
// ambient occlusion. Knows nothing of audio or learning: it takes a plain
// mesh, its vertices each frame and a rigid transform.
//
// Shading: smooth normals interpolated from per-frame vertex normals;
// per-vertex albedo or a UV texture; per material (skin, eyes, teeth, mouth
// interior, hair ...) a diffuse lobe, Lambert or with a subsurface-like
// falloff per channel, and a Blinn-Phong highlight scaled by an optional
// per-vertex gloss map, or for hair two Kajiya-Kay lobes along the strands.
//
// Deterministic: pixel samples come from a hash (sampling.h); tiles are
// shaded independently, so the image is the same bytes for any thread count.
//
// Speed: 16x16 tiles that no projected triangle reaches (most of a portrait
// frame) are filled with the background without tracing, with the bits
// tracing would give; the rest are shaded a batch of samples at a time, so
// that even a few edge pixels' refinement fills whole 16-ray packets.
#pragma once

#include <Eigen/Geometry>

#include <array>
#include <cmath>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "renderer/camera.h"
#include "renderer/framebuffer.h"
#include "renderer/sh_lighting.h"

namespace posetalk {

// sRGB's decoding curve (IEC 61966-2-1), for c in [0, 1].
inline float srgbToLinear(float c) { return c <= 0.04045f ? c / 12.92f : std::pow((c + 0.055f) / 1.055f, 2.4f); }

struct SurfaceMaterial {
  Eigen::Vector3f albedoScale = Eigen::Vector3f::Ones();  // multiplies the mesh's albedo
  float specular = 0.04f;    // strength of the highlight
  float shininess = 24.0f;   // Blinn-Phong exponent (hair: the primary lobe's)
  // The diffuse falloff in each channel: x / (s + (1 - s) x) for n.l = x.
  // 1 is Lambert; below 1 the light reaches further round towards the
  // shadow's edge in that channel, as light scattered under skin does (red
  // furthest, so the terminator is warm, not grey). A cheap stand-in for
  // subsurface scattering (in the spirit of wrap lighting) that keeps the
  // terminator at n.l = 0, where the ray-traced shadows put it.
  Eigen::Vector3f scatter = Eigen::Vector3f::Ones();
  // Hair: instead of Blinn-Phong, two Kajiya-Kay lobes about the strands
  // (combed down and back from the crown), shifted along the normal as the
  // cuticle's scales tilt them (Scheuermann, "Hair rendering and shading",
  // GDC 2004, after Marschner et al. 2003): a primary highlight the light's
  // colour (reflection), tilted towards the roots, and a wider secondary one
  // tinted by the hair's own colour (light that went through the strand and
  // back), towards the tips.
  bool hair = false;
  float hairShift = 0.1f;  // the lobes' tilt, as a fraction of the normal added to the strand
};

struct DirectionalLight {
  Eigen::Vector3f direction{0, 0, 1};  // camera space, the way the light travels
  Eigen::Vector3f color{1, 1, 1};      // radiance scale (linear)
  bool shadows = true;
  float angularRadiusDegrees = 0;  // > 0: soft shadows (an area light far away)
};

struct RenderSettings {
  PinholeCamera camera;
  // One sample per pixel (alone, or adaptive sampling's first pass) sits at
  // the pixel's centre and sees a soft light's shadow along the light's
  // axis, the penumbra's middle: no noise (37.2 -> 40.2 dB against 256
  // samples at 1 sample), coherent shadow rays. More samples are jittered
  // in a grid over the pixel and sample each soft light's cone, but for
  // the middle of an odd grid (sample 4 of 9), which is that one sample:
  // adaptive sampling's refining pass adds the first pass's instead of
  // tracing it again, where that pass traced the pixel.
  int samplesPerPixel = 1;
  // Adaptive anti-aliasing (> 0): a first pass of one sample per pixel, then
  // samplesPerPixel only where that image has an edge: the silhouette, or a
  // pixel and its four neighbours spanning more than this in display-referred
  // luminance (0..1). A pixel it refines is exactly the uniform render's. 0: every
  // pixel gets samplesPerPixel.
  float adaptiveContrast = 0;
  // With adaptive anti-aliasing (> 0): its first pass traces a checkerboard
  // of the pixels and fills each other pixel with the mean of its four
  // neighbours where they agree (all covered or none, each channel's
  // display-referred span at most this), tracing it where they do not.
  // About a third fewer rays for a picture within 0.1 dB. 0: every pixel.
  float interpolateContrast = 0;
  // 2: the first pass traces one pixel of each 2x2 square instead, fills
  // the squares' centres from their four diagonal neighbours, then the
  // checkerboard's other half as above (a quincunx hierarchy). A fifth
  // fewer rays again, for 0.5 dB (bench_render).
  int interpolateLevels = 1;
  Eigen::Vector3f background{0.0f, 0.0f, 0.0f};  // linear
  // An optional background image (linear RGB, rows top first), stretched to
  // the frame; where it is set it replaces the background colour.
  int backgroundWidth = 0, backgroundHeight = 0;
  std::vector<float> backgroundImage;
  ShCoefficients sh{};                           // all zero: no environment light
  std::vector<DirectionalLight> lights;
  int aoSamples = 0;          // ambient-occlusion rays per sample; 0 = off
  float aoDistance = 60.0f;   // mm
  uint64_t seed = 0;
  // The sample pattern changes with the frame (true: noise averages out over
  // frames, like Cycles' "animated seed") or stays put in the image (false:
  // a still background stays still, which a video generator learning from
  // these frames needs -- it cannot predict independent noise, only copy it).
  bool animatedSeed = true;
  int threads = 0;            // 0: all cores
};

// The head's topology and appearance; positions are given per frame.
struct RenderMesh {
  std::vector<uint32_t> triangles;         // 3 per triangle
  std::vector<uint16_t> triangleMaterial;  // index into `materials`, per triangle
  std::vector<SurfaceMaterial> materials;
  std::vector<float> albedo;  // 3 per vertex, linear; empty to use the texture
  std::vector<float> gloss;   // 1 per vertex, scales the highlight (Blinn-Phong's); empty: 1
  std::vector<float> uvs;     // 2 per vertex, v up
  int textureWidth = 0, textureHeight = 0;
  std::vector<float> texture;  // linear RGB, row 0 at v = 1
  // Or, instead of `texture`: 8-bit sRGB, 3 per texel (as model files hold
  // it), decoded per texel through a 256-entry table of srgbToLinear: the
  // same values as decoding it up front, in a quarter of the memory a
  // lookup reads (a 1024x1024 texture no longer spills out of the caches).
  std::vector<uint8_t> textureSrgb8;
  int vertexCount = 0;
};

// A static prop (backdrop, shoulders) in camera space, one material.
struct StaticMesh {
  std::vector<float> positions;  // 3 per vertex, camera space mm
  std::vector<uint32_t> triangles;
  Eigen::Vector3f albedo{0.5f, 0.5f, 0.5f};
};

class Renderer {
 public:
  Renderer(const RenderSettings& settings, RenderMesh head, std::vector<StaticMesh> props = {});
  ~Renderer();
  Renderer(const Renderer&) = delete;
  Renderer& operator=(const Renderer&) = delete;

  // New head vertices (3 per vertex, model space) placed by `modelToCamera`;
  // recomputes normals and refits the BVH. The first call builds the BVH:
  // its hierarchy, and so which of two triangles a ray exactly between them
  // hits, follows that first shape, so callers that must agree bit for bit
  // across processes make the same first call.
  void setHead(const float* modelPositions, const Eigen::Affine3f& modelToCamera);
  // Renders frame `frame` (part of the sample hash) into `out`.
  void render(uint32_t frame, Framebuffer& out, uint32_t aovs = kAovNone);

  const RenderSettings& settings() const;
  // Raw Embree throughput reference: primary rays through the same scene
  // with rtcIntersect1 and no shading (rays per second), for the benchmark.
  double rawIntersectRaysPerSecond(int repeats);
  // Rays traced by the last render() (camera, shadow and AO rays).
  uint64_t lastRayCount() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace posetalk
