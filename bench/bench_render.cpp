// Renderer throughput on the built-in head deforming every frame (the jaw
// opening and closing, as in speech), at 512x512 with the default scene's
// shadowed key light: frames/s at 1 and 4 samples per pixel (uniform) and
// with adaptive anti-aliasing (its first pass tracing every pixel, a
// checkerboard filled between, and as the default scene has it, a quarter
// of the pixels filled between in two levels), each with its
// PSNR against a 256-sample
// render of the same frames, and the
// renderer's rays/s beside Embree's raw rtcIntersect1 throughput on the same
// mesh in the same run (printed as a ratio). Also the morphable model's
// vertices-from-coefficients time.
//
// CPU time a frame (all threads) is printed beside the wall time: it is the
// steadier figure when other jobs share the machine. "bits" is a hash of
// every frame's float pixels: an optimization that should not change the
// image must not change it. Hashing is left out of the times (it is 1 ms a
// frame on one thread, a tenth of a frame at one sample).
//
// --shoulders adds the default scene's static torso, which synth renders
// too (bench_render's figures are of the head alone without it).
// --default-only times the default scene's setting alone: the quick way to
// compare two builds run alternately.
//
//   build/bench/bench_render [--frames 60] [--size 512] [--threads 0] [--contrast C ... [--spp N]] [--no-psnr] [--shoulders] [--default-only]
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

#include <fmt/format.h>

#include "bench/bench_common.h"
#include "renderer/renderer.h"
#include "renderer/scene.h"
#include "src/pipeline/head_rendering.h"
#include "src/face/builtin_head.h"
#include "src/face/head_pose.h"

using namespace posetalk;

using bench::secondsSince;

int main(int argc, char** argv) {
  int frames = 60, size = 512, threads = 0;
  std::vector<double> contrasts;  // more adaptive settings at --spp (4)
  int extraSpp = 4;
  bool quality = true;     // --no-psnr: skip the 256-sample reference (quick timing runs)
  bool shoulders = false;  // --shoulders: the default scene's static torso too, as synth renders it
  bool defaultOnly = false;  // --default-only: the default scene's setting alone (A/B timing runs)
  for (int i = 1; i < argc; i += 2) {
    const std::string a = argv[i];
    if (a == "--no-psnr" || a == "--shoulders" || a == "--default-only") {  // flags without a value
      if (a == "--no-psnr") quality = false;
      else if (a == "--shoulders") shoulders = true;
      else defaultOnly = true;
      --i;
      continue;
    }
    if (i + 1 >= argc) {
      std::fprintf(stderr, "bench_render: %s needs a value\n", argv[i]);
      return 2;
    }
    if (a == "--frames") frames = std::atoi(argv[i + 1]);
    else if (a == "--size") size = std::atoi(argv[i + 1]);
    else if (a == "--threads") threads = std::atoi(argv[i + 1]);
    else if (a == "--contrast") contrasts.push_back(std::atof(argv[i + 1]));
    else if (a == "--spp") extraSpp = std::atoi(argv[i + 1]);
    else {
      std::fprintf(stderr, "bench_render: unknown option %s\n", argv[i]);
      return 2;
    }
  }
  // The built-in head, made as every start-up makes it; "bits" hashes all of
  // it (shape, modes, texture): it must not change with the thread count.
  const auto made = std::chrono::steady_clock::now();
  const MorphableModel model = makeBuiltinHead();
  {
    const double seconds = secondsSince(made);
    uint64_t bits = 0xcbf29ce484222325ull;  // FNV-1a
    auto add = [&](const void* data, size_t bytes) {
      for (size_t i = 0; i < bytes; ++i) bits = (bits ^ static_cast<const uint8_t*>(data)[i]) * 0x100000001b3ull;
    };
    add(model.mean.data(), size_t(model.mean.size()) * sizeof(float));
    add(model.identityBasis.data(), size_t(model.identityBasis.size()) * sizeof(float));
    add(model.expressionBasis.data(), size_t(model.expressionBasis.size()) * sizeof(float));
    add(model.texture.data(), model.texture.size());
    std::printf("built-in head made in %.2f s (bits %016llx)\n", seconds, static_cast<unsigned long long>(bits));
  }
  int jaw = 0;
  for (int k = 0; k < model.expressionCount(); ++k) {
    if (model.expressionNames[size_t(k)] == "jawOpen") jaw = k;
  }
  Eigen::VectorXf id = Eigen::VectorXf::Zero(model.identityCount()), ex = Eigen::VectorXf::Zero(model.expressionCount());
  Eigen::VectorXf vertices(model.mean.size()), neutral(model.mean.size());
  model.evaluateIdentity(id.data(), neutral.data());

  // Vertices from coefficients: identity and expression, every frame.
  {
    Eigen::VectorXf idr = Eigen::VectorXf::Random(model.identityCount()), exr = Eigen::VectorXf::Random(model.expressionCount());
    const int reps = 200;
    const auto t0 = std::chrono::steady_clock::now();
    for (int r = 0; r < reps; ++r) model.evaluate(idr.data(), exr.data(), vertices.data());
    const double all = 1000 * secondsSince(t0) / reps;
    const auto t1 = std::chrono::steady_clock::now();
    for (int r = 0; r < reps; ++r) model.evaluateExpression(neutral.data(), exr.data(), vertices.data());
    const double spans = 1000 * secondsSince(t1) / reps;
    MorphableModel dense = model;
    dense.expressionSpans.clear();
    const auto t2 = std::chrono::steady_clock::now();
    for (int r = 0; r < reps; ++r) dense.evaluateExpression(neutral.data(), exr.data(), vertices.data());
    std::printf("morphable model, %d vertices: all %d modes dense %.3f ms; per frame (identity cached), %d expression "
                "modes: %.3f ms by spans vs %.3f ms dense\n",
                model.vertexCount(), model.identityCount() + model.expressionCount(), all, model.expressionCount(),
                spans, 1000 * secondsSince(t2) / reps);
  }

  std::printf("renderer: %dx%d, built-in head (%d triangles) deforming every frame, default scene lights\n", size, size,
              model.triangleCount());
  // Frame f's motion: the jaw opening and closing, the head turning.
  auto motion = [&](int f, HeadPose& pose) {
    ex[jaw] = 0.3f + 0.3f * std::sin(0.5f * float(f));
    pose.yaw = 0.2f * std::sin(0.1f * float(f));
    model.evaluateExpression(neutral.data(), ex.data(), vertices.data());  // as synth does
  };
  // Quality: PSNR of a few frames against a 256-sample uniform render of
  // the same frames, on sRGB-encoded values in [0, 1] (what the video shows).
  const std::vector<int> qualityFrames = {0, 7, 13};
  auto srgb = [](const Framebuffer& fb) {
    std::vector<float> v(fb.rgb.size());
    for (size_t i = 0; i < v.size(); ++i) {
      const float c = std::clamp(fb.rgb[i], 0.0f, 1.0f);
      v[i] = c <= 0.0031308f ? 12.92f * c : 1.055f * std::pow(c, 1 / 2.4f) - 0.055f;
    }
    return v;
  };
  auto sceneWith = [&](int spp, double contrast, double interpolate, int levels) {
    Scene scene = loadScene("", {"camera.width=" + std::to_string(size), "camera.height=" + std::to_string(size),
                                 "samples=" + std::to_string(spp), "adaptive_contrast=" + std::to_string(contrast),
                                 "interpolate_contrast=" + std::to_string(interpolate),
                                 "interpolate_levels=" + std::to_string(levels)});
    scene.render.threads = threads;
    return scene;
  };
  auto propsOf = [&](const Scene& scene) {
    return shoulders && scene.shoulders ? std::vector<StaticMesh>{*scene.shoulders} : std::vector<StaticMesh>{};
  };
  auto renderFrames = [&](const Scene& scene, const std::vector<int>& which) {
    Renderer renderer(scene.render, renderMeshFor(model), propsOf(scene));
    std::vector<std::vector<float>> out;
    for (int f : which) {
      HeadPose pose;
      pose.tz = scene.headDistance;
      motion(f, pose);
      renderer.setHead(vertices.data(), poseToTransform(pose));
      Framebuffer fb;
      renderer.render(uint32_t(f), fb);
      out.push_back(srgb(fb));
    }
    return out;
  };
  const auto reference = quality ? renderFrames(sceneWith(256, 0, 0, 1), qualityFrames) : std::vector<std::vector<float>>{};
  auto psnr = [&](const std::vector<std::vector<float>>& images) {
    if (!quality) return std::nan("");
    double se = 0, n = 0;
    for (size_t k = 0; k < images.size(); ++k) {
      for (size_t i = 0; i < images[k].size(); ++i) se += double(images[k][i] - reference[k][i]) * (images[k][i] - reference[k][i]), ++n;
    }
    return 10 * std::log10(n / se);
  };

  struct Setting {
    int spp;
    double contrast;     // adaptive_contrast; 0: uniform
    double interpolate;  // interpolate_contrast; 0: the first pass traces every pixel
    int levels;          // interpolate_levels: 1, a checkerboard first; 2, a quarter
  };
  // The default scene's: 9 spp, adaptive 0.3, the first pass tracing a
  // quarter of the pixels and filling between (0.1, 2 levels); before it,
  // the first pass traced a checkerboard (1 level), or every pixel.
  const RenderSettings defaults = loadScene("", {}).render;
  const int spp = defaults.samplesPerPixel;
  const double adaptive = defaults.adaptiveContrast, interpolate = defaults.interpolateContrast;
  std::vector<Setting> settings = {{1, 0, 0, 1}, {4, 0, 0, 1}, {spp, adaptive, 0, 1}, {spp, adaptive, interpolate, 1},
                                   {spp, adaptive, interpolate, defaults.interpolateLevels}};
  for (double c : contrasts) settings.push_back({extraSpp, c, interpolate, defaults.interpolateLevels});
  if (defaultOnly) settings = {{spp, adaptive, interpolate, defaults.interpolateLevels}};
  double raw = 0, uniform4 = 0;
  for (const Setting& setting : settings) {
    const Scene scene = sceneWith(setting.spp, setting.contrast, setting.interpolate, setting.levels);
    Renderer renderer(scene.render, renderMeshFor(model), propsOf(scene));
    HeadPose pose;
    pose.tz = scene.headDistance;
    Framebuffer fb;
    uint64_t rays = 0, bits = 0xcbf29ce484222325ull;  // FNV-1a over the frames' floats
    double renderTime = 0, hashing = 0;
    const auto t0 = std::chrono::steady_clock::now();
    const double cpu0 = bench::processCpuSeconds();
    for (int f = 0; f < frames; ++f) {
      motion(f, pose);
      renderer.setHead(vertices.data(), poseToTransform(pose));
      const auto r0 = std::chrono::steady_clock::now();
      renderer.render(uint32_t(f), fb);
      renderTime += secondsSince(r0);
      rays += renderer.lastRayCount();
      const auto h0 = std::chrono::steady_clock::now();  // the check is not the renderer's time
      for (float v : fb.rgb) {
        uint32_t u;
        std::memcpy(&u, &v, 4);
        bits = (bits ^ u) * 0x100000001b3ull;
      }
      hashing += secondsSince(h0);
    }
    const double total = secondsSince(t0) - hashing;
    const double cpu = bench::processCpuSeconds() - cpu0 - hashing;  // one thread hashes
    const double dB = quality ? psnr(renderFrames(scene, qualityFrames)) : std::nan("");
    if (setting.spp == 1) raw = renderer.rawIntersectRaysPerSecond(20);
    if (setting.spp == 4 && setting.contrast == 0) uniform4 = frames / total;
    const std::string name = setting.contrast <= 0      ? fmt::format("{} spp uniform", setting.spp)
                             : setting.interpolate <= 0 ? fmt::format("{} spp adaptive ({:.3g}), all", setting.spp, setting.contrast)
                                                        : fmt::format("{} spp adaptive ({:.3g}, {:.3g}, {})", setting.spp,
                                                                      setting.contrast, setting.interpolate, setting.levels);
    std::printf("  %-30s %6.1f frames/s (%.1f ms a frame, of which tracing+shading %.1f ms; CPU %.1f ms a frame), "
                "%.1f Mrays/s, PSNR %.2f dB against 256 spp, bits %016llx%s\n",
                name.c_str(), frames / total, 1000 * total / frames, 1000 * renderTime / frames, 1000 * cpu / frames,
                rays / renderTime / 1e6, dB, static_cast<unsigned long long>(bits),
                setting.contrast > 0 && uniform4 > 0 ? fmt::format(", {:.2f}x the frames/s of 4 spp uniform", frames / total / uniform4).c_str() : "");
    if (setting.spp == 1) {
      std::printf("  raw Embree rtcIntersect1, primary rays, same mesh: %.1f Mrays/s\n", raw / 1e6);
      std::printf("  ratio renderer/raw (rays/s, shading included; tiles no geometry reaches are not traced): %.2f\n",
                  rays / renderTime / raw);
    }
  }
  return 0;
}
