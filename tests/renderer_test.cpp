// renderer/: projection, coverage, lighting and shadows behave as they must,
// and the image is the same bytes for any thread count.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <limits>

#include <fmt/format.h>

#include "renderer/image_output.h"
#include "src/core/error.h"
#include "renderer/renderer.h"
#include "src/face/head_pose.h"
#include "tests/test_support.h"

namespace posetalk {
namespace {

// A UV sphere of radius r around the origin (model space), as a head stand-in.
RenderMesh sphereMesh(int rings, int segments, std::vector<float>& positions, float r) {
  RenderMesh m;
  positions.clear();
  for (int i = 0; i <= rings; ++i) {
    const float th = float(M_PI) * float(i) / float(rings);
    for (int j = 0; j < segments; ++j) {
      const float ph = 2 * float(M_PI) * float(j) / float(segments);
      positions.insert(positions.end(), {r * std::sin(th) * std::cos(ph), r * std::cos(th), r * std::sin(th) * std::sin(ph)});
    }
  }
  for (int i = 0; i < rings; ++i) {
    for (int j = 0; j < segments; ++j) {
      const uint32_t a = uint32_t(i * segments + j), b = uint32_t(i * segments + (j + 1) % segments);
      const uint32_t c = a + uint32_t(segments), d = b + uint32_t(segments);
      m.triangles.insert(m.triangles.end(), {a, c, b, b, c, d});
    }
  }
  m.vertexCount = int(positions.size() / 3);
  m.triangleMaterial.assign(m.triangles.size() / 3, 0);
  m.materials = {SurfaceMaterial{}};
  m.albedo.assign(positions.size(), 0.5f);
  return m;
}

RenderSettings smallSettings(int size) {
  RenderSettings s;
  s.camera = PinholeCamera::fromFieldOfView(size, size, 30);
  s.sh[0] = s.sh[9] = s.sh[18] = 0.8f;  // Deep3DFaceRecon's ambient start
  return s;
}

HeadPose at(float z) {
  HeadPose p;
  p.tz = z;
  return p;
}

TEST(Camera, ProjectsThroughThePrincipalPoint) {
  PinholeCamera c = PinholeCamera::fromFieldOfView(640, 480, 40);
  EXPECT_TRUE(c.project({0, 0, 500}).isApprox(Eigen::Vector2f(320, 240)));
  // Half the field of view up lands on the top edge.
  const float y = -500 * std::tan(20.0f * float(M_PI) / 180);
  EXPECT_NEAR(c.project({0, y, 500}).y(), 0.0f, 1e-3);
  Eigen::Vector3f d = c.direction(100, 50);
  EXPECT_TRUE(c.project(d * 700).isApprox(Eigen::Vector2f(100, 50)));
}

TEST(Renderer, CoverageMatchesTheProjectedSphere) {
  std::vector<float> pos;
  RenderSettings s = smallSettings(96);
  s.samplesPerPixel = 4;
  Renderer r(s, sphereMesh(48, 96, pos, 100), {});
  r.setHead(pos.data(), poseToTransform(at(800)));
  Framebuffer fb;
  r.render(0, fb, kAovDepth);
  double covered = 0;
  for (float a : fb.alpha) covered += a;
  // A sphere of radius R at distance D covers a disc of angular radius asin(R/D).
  const double radiusPx = s.camera.fy * std::tan(std::asin(100.0 / 800.0));
  EXPECT_NEAR(covered, M_PI * radiusPx * radiusPx, 0.03 * M_PI * radiusPx * radiusPx);
  EXPECT_EQ(fb.alpha[0], 0.0f);  // a corner sees the background
  const size_t centre = size_t(48) * 96 + 48;
  EXPECT_EQ(fb.alpha[centre], 1.0f);
  EXPECT_NEAR(fb.depth[centre], 700.0f, 1.0f);  // the front of the sphere
}

TEST(Renderer, KnownPointsLandWhereTheyProject) {
  // A small sphere off-centre: its image centroid is its centre's projection.
  std::vector<float> pos;
  RenderSettings s = smallSettings(128);
  Renderer r(s, sphereMesh(24, 48, pos, 20), {});
  HeadPose p = at(600);
  p.tx = 80;
  p.ty = -50;
  r.setHead(pos.data(), poseToTransform(p));
  Framebuffer fb;
  r.render(0, fb);
  double sx = 0, sy = 0, sum = 0;
  for (int y = 0; y < 128; ++y) {
    for (int x = 0; x < 128; ++x) {
      const float a = fb.alpha[size_t(y) * 128 + size_t(x)];
      sx += a * (x + 0.5), sy += a * (y + 0.5), sum += a;
    }
  }
  const Eigen::Vector2f expected = s.camera.project({80, -50, 600});
  EXPECT_NEAR(sx / sum, expected.x(), 0.5);
  EXPECT_NEAR(sy / sum, expected.y(), 0.5);
}

TEST(Renderer, ShadowsDarkenWhatTheyShouldOnly) {
  // A big sphere and a small one in front of it, lit from the camera's side.
  std::vector<float> pos;
  RenderSettings s = smallSettings(64);
  s.sh = {};
  DirectionalLight key;
  key.direction = Eigen::Vector3f(0, 0, 1);  // from the camera into the scene
  s.lights = {key};
  StaticMesh occluder;
  std::vector<float> small;
  RenderMesh sm = sphereMesh(12, 24, small, 15);
  for (size_t i = 0; i < small.size(); i += 3) occluder.positions.insert(occluder.positions.end(), {small[i], small[i + 1], small[i + 2] + 300});
  occluder.triangles = sm.triangles;
  Renderer lit(s, sphereMesh(32, 64, pos, 100), {});
  Renderer shadowed(s, sphereMesh(32, 64, pos, 100), {occluder});
  lit.setHead(pos.data(), poseToTransform(at(800)));
  shadowed.setHead(pos.data(), poseToTransform(at(800)));
  Framebuffer a, b;
  lit.render(0, a);
  shadowed.render(0, b);
  // A light along the view direction hides the occluder's shadow behind the
  // occluder itself: a pixel beside it is lit exactly as without the occluder.
  const size_t edge = size_t(32) * 64 + 44;
  EXPECT_GT(a.rgb[3 * edge], 0.05f);
  EXPECT_NEAR(a.rgb[3 * edge], b.rgb[3 * edge], 1e-6f);
  // Tilt the light: the shadow moves onto the visible sphere.
  s.lights[0].direction = Eigen::Vector3f(0.5f, 0, 1).normalized();
  Renderer tilted(s, sphereMesh(32, 64, pos, 100), {occluder});
  Renderer tiltedLit(s, sphereMesh(32, 64, pos, 100), {});
  tilted.setHead(pos.data(), poseToTransform(at(800)));
  tiltedLit.setHead(pos.data(), poseToTransform(at(800)));
  tilted.render(0, a);
  tiltedLit.render(0, b);
  double darker = 0;
  for (size_t i = 0; i < a.rgb.size(); ++i) darker += std::max(0.0f, b.rgb[i] - a.rgb[i]);
  EXPECT_GT(darker, 1.0) << "the occluder's shadow should darken the sphere";
}

TEST(Renderer, EachPropKeepsItsOwnColour) {
  // The props share one Embree geometry with the head (after its
  // triangles): a hit must still find its own prop's albedo, and the head
  // its own shading. Two walls side by side behind a sphere, red and blue,
  // lit by the ambient term alone (white), so each pixel is its albedo times
  // the same irradiance.
  std::vector<float> pos;
  RenderSettings s = smallSettings(64);
  auto wall = [](float x0, float x1, const Eigen::Vector3f& albedo) {
    StaticMesh m;
    m.positions = {x0, -200, 1200, x1, -200, 1200, x1, 200, 1200, x0, 200, 1200};
    m.triangles = {0, 1, 2, 0, 2, 3};
    m.albedo = albedo;
    return m;
  };
  Renderer r(s, sphereMesh(16, 32, pos, 60), {wall(-300, 0, {0.8f, 0.1f, 0.1f}), wall(0, 300, {0.1f, 0.1f, 0.8f})});
  r.setHead(pos.data(), poseToTransform(at(800)));
  Framebuffer fb;
  r.render(0, fb);
  auto pixel = [&](int x, int y) { return Eigen::Map<const Eigen::Vector3f>(&fb.rgb[3 * (size_t(y) * 64 + size_t(x))]); };
  const Eigen::Vector3f left = pixel(4, 32), right = pixel(59, 32), centre = pixel(32, 32);
  EXPECT_GT(left.x(), 4 * left.z()) << "the left wall is red";
  EXPECT_GT(right.z(), 4 * right.x()) << "the right wall is blue";
  EXPECT_NEAR(left.x(), right.z(), 1e-6f) << "the same irradiance on both";
  EXPECT_NEAR(centre.x(), centre.z(), 1e-6f) << "the sphere in the middle is grey";
  EXPECT_EQ(fb.alpha[32 * 64 + 4], 1.0f);
}

// A coarse mesh's triangles cut inside the smooth surface its vertex normals
// describe. A shadow ray from the flat triangle can meet the neighbouring
// triangles, so points the shading calls lit came out shadowed in
// stair-stepped bands near the terminator; rays leave from the smooth
// surface instead (Hanika's offset), and shadows on a convex coarse sphere
// are where its own curve puts them: nowhere on the lit side.
TEST(Renderer, ACoarseMeshDoesNotShadowItsOwnLitSide) {
  std::vector<float> pos;
  RenderSettings s = smallSettings(96);
  s.sh = {};
  DirectionalLight key;
  key.direction = Eigen::Vector3f(-1, 0.3f, 0.25f).normalized();  // grazing: the terminator crosses the view
  s.lights = {key};
  Framebuffer f[2];
  for (int shadows = 0; shadows < 2; ++shadows) {
    s.lights[0].shadows = shadows == 1;
    RenderMesh mesh = sphereMesh(7, 10, pos, 100);  // 36 degrees a segment
    mesh.materials[0].specular = 0;
    Renderer r(s, std::move(mesh), {});
    r.setHead(pos.data(), poseToTransform(at(800)));
    r.render(0, f[shadows]);
  }
  float peak = 0;
  for (float v : f[0].rgb) peak = std::max(peak, v);
  // Inside the outline (3 pixels in): at the silhouette a camera ray meets
  // a facet edge-on, where neither start point helps.
  const int n = 96;
  auto inside = [&](int x, int y) {
    for (int dy = -3; dy <= 3; ++dy)
      for (int dx = -3; dx <= 3; ++dx)
        if (x + dx < 0 || y + dy < 0 || x + dx >= n || y + dy >= n || f[0].alpha[size_t((y + dy) * n + x + dx)] < 1) return false;
    return true;
  };
  int lit = 0, selfShadowed = 0;
  for (int y = 0; y < n; ++y) {
    for (int x = 0; x < n; ++x) {
      const size_t p = size_t(y * n + x);
      if (!inside(x, y) || f[0].rgb[3 * p + 1] < 0.05f * peak) continue;
      ++lit;
      selfShadowed += f[1].rgb[3 * p + 1] < 0.9f * f[0].rgb[3 * p + 1];
    }
  }
  ASSERT_GT(lit, 500);
  EXPECT_EQ(selfShadowed, 0) << "of " << lit << " lit pixels";
}

// One sphere at 800 mm lit by one light (no environment), material `m`.
Framebuffer renderLitSphere(const SurfaceMaterial& m, const Eigen::Vector3f& lightDirection, float albedo) {
  std::vector<float> pos;
  RenderSettings s = smallSettings(64);
  s.sh = {};
  DirectionalLight key;
  key.direction = lightDirection.normalized();
  key.shadows = false;
  s.lights = {key};
  RenderMesh mesh = sphereMesh(48, 96, pos, 100);
  mesh.materials = {m};
  mesh.albedo.assign(mesh.albedo.size(), albedo);
  Renderer r(s, std::move(mesh), {});
  r.setHead(pos.data(), poseToTransform(at(800)));
  Framebuffer f;
  r.render(0, f);
  return f;
}

TEST(Renderer, SkinScatterCarriesRedTowardsTheTerminatorOnly) {
  // Lit from the side: n.l runs from 1 to 0 across the sphere.
  const Eigen::Vector3f side(-1, 0, 0.3f);
  SurfaceMaterial lambert;
  lambert.specular = 0;
  SurfaceMaterial skin = lambert;
  skin.scatter = {0.5f, 1, 1};
  const Framebuffer a = renderLitSphere(lambert, side, 0.5f), b = renderLitSphere(skin, side, 0.5f);
  int warmer = 0;
  for (size_t p = 0; p < a.alpha.size(); ++p) {
    EXPECT_EQ(a.rgb[3 * p + 1], b.rgb[3 * p + 1]) << "green is Lambert's at pixel " << p;
    EXPECT_EQ(a.rgb[3 * p + 2], b.rgb[3 * p + 2]) << "blue is Lambert's at pixel " << p;
    EXPECT_GE(b.rgb[3 * p], a.rgb[3 * p]) << p;
    if (a.rgb[3 * p] == 0) {
      EXPECT_EQ(b.rgb[3 * p], 0.0f) << "no light beyond the terminator, pixel " << p;
    }
    // Half-lit: red goes up to twice Lambert's (x / (0.5 + 0.5 x) <= 2x), no more.
    if (a.rgb[3 * p] > 0) {
      EXPECT_LE(b.rgb[3 * p], 2 * a.rgb[3 * p] + 1e-6f) << p;
    }
    warmer += b.rgb[3 * p] > 1.2f * a.rgb[3 * p] && a.rgb[3 * p] > 0;
  }
  EXPECT_GT(warmer, 100) << "the terminator's side should be warmer";
}

TEST(Renderer, TheGlossMapScalesTheHighlight) {
  std::vector<float> pos;
  RenderSettings s = smallSettings(64);
  s.sh = {};
  DirectionalLight key;
  key.direction = Eigen::Vector3f(0.2f, 0.1f, 1).normalized();
  s.lights = {key};
  Framebuffer plain, glossy;
  for (Framebuffer* f : {&plain, &glossy}) {
    RenderMesh mesh = sphereMesh(48, 96, pos, 100);
    mesh.albedo.assign(mesh.albedo.size(), 0.0f);  // black: only the highlight shows
    if (f == &glossy) mesh.gloss.assign(size_t(mesh.vertexCount), 2.0f);
    Renderer r(s, std::move(mesh), {});
    r.setHead(pos.data(), poseToTransform(at(800)));
    r.render(0, *f);
  }
  float peak = 0;
  for (size_t i = 0; i < plain.rgb.size(); ++i) {
    peak = std::max(peak, plain.rgb[i]);
    EXPECT_EQ(glossy.rgb[i], 2 * plain.rgb[i]) << i;
  }
  EXPECT_GT(peak, 0.01f);
}

TEST(Renderer, HairsHighlightIsABandAcrossTheStrands) {
  // Black, lit from the camera: only the highlight shows. The strands run
  // down the sphere's front (the model's -y), so Kajiya-Kay's highlight is a
  // band across them, wide and short; Blinn-Phong's is a round spot.
  // Pixels brighter than half the peak on the peak's row or column.
  auto extent = [](const Framebuffer& f, bool alongRow) {
    size_t peak = 0;
    for (size_t i = 0; i < f.alpha.size(); ++i) peak = f.rgb[3 * i] > f.rgb[3 * peak] ? i : peak;
    int count = 0;
    for (size_t k = 0; k < 64; ++k) {
      const size_t p = alongRow ? peak / 64 * 64 + k : k * 64 + peak % 64;
      count += f.rgb[3 * p] > 0.5f * f.rgb[3 * peak];
    }
    return count;
  };
  SurfaceMaterial blinn;
  blinn.specular = 0.1f;
  blinn.shininess = 100;
  SurfaceMaterial hair = blinn;
  hair.hair = true;
  const Eigen::Vector3f fromCamera(0, 0, 1);
  const Framebuffer spot = renderLitSphere(blinn, fromCamera, 0), band = renderLitSphere(hair, fromCamera, 0);
  EXPECT_NEAR(extent(spot, true), extent(spot, false), 2);
  EXPECT_GT(extent(band, true), 3 * extent(band, false)) << "across the strands " << extent(band, true) << ", along them "
                                                         << extent(band, false);
}

TEST(Renderer, TilesAreSkippedOnlyWhereNothingCanBeHit) {
  // The renderer does not trace tiles that no projected triangle reaches.
  // A floor that runs from behind the camera to 2 m in front projects
  // nowhere in particular (its corners behind the camera have no image
  // position), and a small sphere leaves most tiles empty: every pixel whose
  // ray meets the floor, and the sphere's whole disc, must still be seen.
  std::vector<float> pos;
  RenderSettings s = smallSettings(96);
  StaticMesh floor;
  floor.positions = {-5000, 100, -500, 5000, 100, -500, 5000, 100, 2000, -5000, 100, 2000};
  floor.triangles = {0, 1, 2, 0, 2, 3};
  for (bool withFloor : {false, true}) {
    Renderer r(s, sphereMesh(24, 48, pos, 20), withFloor ? std::vector<StaticMesh>{floor} : std::vector<StaticMesh>{});
    HeadPose p = at(800);
    p.tx = -150, p.ty = -120;  // up and to the left: a corner of the image
    r.setHead(pos.data(), poseToTransform(p));
    Framebuffer fb;
    r.render(0, fb);
    const int W = s.camera.width;
    const Eigen::Vector2f c = s.camera.project(Eigen::Vector3f(-150, -120, 800));
    const float radius = s.camera.fy * 20.0f / 800.0f;
    int floorPixels = 0;
    for (int y = 0; y < s.camera.height; ++y) {
      for (int x = 0; x < W; ++x) {
        const float a = fb.alpha[size_t(y) * size_t(W) + size_t(x)];
        const Eigen::Vector2f q(float(x) + 0.5f, float(y) + 0.5f);
        const float dy = (q.y() - s.camera.cy) / s.camera.fy;
        const bool onFloor = withFloor && dy > 100.0f / 2000.0f * 1.05f;
        if ((q - c).norm() < radius - 1.5f || onFloor) {
          ASSERT_EQ(a, 1.0f) << "pixel " << x << "," << y << (onFloor ? " should see the floor" : " should see the sphere");
        } else if ((q - c).norm() > radius + 1.5f && !withFloor) {
          ASSERT_EQ(a, 0.0f) << "pixel " << x << "," << y << " should see the background";
        }
        floorPixels += onFloor;
      }
    }
    if (withFloor) {
      EXPECT_GT(floorPixels, 96 * 30);
    }
  }
}

TEST(Renderer, SameBytesForAnyThreadCount) {
  std::vector<float> pos;
  RenderSettings s = smallSettings(80);
  s.samplesPerPixel = 4;
  s.aoSamples = 2;
  DirectionalLight key;
  key.direction = Eigen::Vector3f(0.4f, 0.5f, 1).normalized();
  key.angularRadiusDegrees = 5;
  s.lights = {key};
  Framebuffer one, two;
  s.threads = 1;
  Renderer r1(s, sphereMesh(24, 48, pos, 100), {});
  s.threads = 2;
  Renderer r2(s, sphereMesh(24, 48, pos, 100), {});
  HeadPose p = at(700);
  p.yaw = 0.3f;
  r1.setHead(pos.data(), poseToTransform(p));
  r2.setHead(pos.data(), poseToTransform(p));
  r1.render(7, one, kAovDepth | kAovNormal);
  r2.render(7, two, kAovDepth | kAovNormal);
  EXPECT_TRUE(one.rgb == two.rgb);
  EXPECT_TRUE(one.depth == two.depth);
  EXPECT_TRUE(one.normal == two.normal);
  // A different frame number or seed changes the noise, not the picture.
  Framebuffer other;
  r2.render(8, other);
  EXPECT_FALSE(other.rgb == two.rgb);
  // Without an animated seed the noise stays put: a still head gives the same frame.
  s.animatedSeed = false;
  Renderer still(s, sphereMesh(24, 48, pos, 100), {});
  still.setHead(pos.data(), poseToTransform(p));
  Framebuffer first, later;
  still.render(7, first);
  still.render(8, later);
  EXPECT_TRUE(first.rgb == later.rgb);
  Framebuffer zero;
  r2.render(0, zero);
  EXPECT_TRUE(first.rgb == zero.rgb) << "every frame takes frame 0's sample pattern";
}

// 96x96, a soft-shadowed key light and a dark background: the scene of the
// adaptive-sampling tests (a sphere in it has a silhouette, a shadow edge and
// smooth shading).
RenderSettings softKeyLightSettings() {
  RenderSettings s = smallSettings(96);
  DirectionalLight key;
  key.direction = Eigen::Vector3f(0.4f, 0.5f, 1).normalized();
  key.angularRadiusDegrees = 3;
  s.lights = {key};
  s.background = Eigen::Vector3f(0.05f, 0.06f, 0.08f);
  return s;
}

// Adaptive anti-aliasing: the pixels it refines are the uniform render's,
// bit for bit; the others keep their one sample; it needs far fewer rays for
// an image about as close to a converged one, and is the same bytes for any
// thread count.
TEST(Renderer, AdaptiveSamplingRefinesTheEdgesOnly) {
  std::vector<float> pos;
  RenderSettings s = softKeyLightSettings();
  HeadPose p = at(700);
  p.yaw = 0.3f;
  auto render = [&](int spp, float contrast, int threads, uint64_t* rays = nullptr) {
    RenderSettings t = s;
    t.samplesPerPixel = spp, t.adaptiveContrast = contrast, t.threads = threads;
    Renderer r(t, sphereMesh(24, 48, pos, 100), {});
    r.setHead(pos.data(), poseToTransform(p));
    Framebuffer fb;
    r.render(3, fb);
    if (rays) *rays = r.lastRayCount();
    return fb;
  };
  uint64_t uniformRays = 0, adaptiveRays = 0;
  const Framebuffer uniform = render(9, 0, 2, &uniformRays);
  const Framebuffer adaptive = render(9, 0.2f, 2, &adaptiveRays);
  const Framebuffer reference = render(256, 0, 2);
  EXPECT_TRUE(adaptive.rgb == render(9, 0.2f, 1).rgb) << "thread count changed the image";
  size_t same = 0, edge = 0, refinedEdge = 0;
  const int w = 96;
  for (int y = 1; y + 1 < w; ++y) {
    for (int x = 1; x + 1 < w; ++x) {
      const size_t q = size_t(y * w + x);
      const bool equal = adaptive.rgb[3 * q] == uniform.rgb[3 * q] && adaptive.rgb[3 * q + 1] == uniform.rgb[3 * q + 1] &&
                         adaptive.rgb[3 * q + 2] == uniform.rgb[3 * q + 2];
      same += equal;
      // The silhouette: partly covered in the uniform render.
      if (uniform.alpha[q] > 0 && uniform.alpha[q] < 1) ++edge, refinedEdge += equal;
    }
  }
  const size_t inner = size_t((w - 2) * (w - 2));
  EXPECT_GT(edge, 20u);
  EXPECT_EQ(refinedEdge, edge) << "every silhouette pixel gets all the samples";
  EXPECT_LT(same, inner / 2) << "most of the sphere is smooth and needs one sample";
  EXPECT_LT(double(adaptiveRays), 0.5 * double(uniformRays));
  auto mse = [&](const Framebuffer& f) {
    double e = 0;
    for (size_t i = 0; i < f.rgb.size(); ++i) e += double(f.rgb[i] - reference.rgb[i]) * (f.rgb[i] - reference.rgb[i]);
    return e / double(f.rgb.size());
  };
  const Framebuffer one = render(1, 0, 2);
  EXPECT_LT(mse(adaptive), 0.5 * mse(one)) << "no better than one sample per pixel";
  EXPECT_LT(mse(adaptive), 2.0 * mse(uniform));
}

// The adaptive first pass filled between traced pixels, a checkerboard of
// them (1 level) or a quarter (2 levels: the centres of their 2x2 squares
// filled from the four diagonal neighbours, then the pixels between from
// the four beside them): away from the silhouette (which is always
// refined), each pixel is the every-pixel render's (traced) or the mean of
// four neighbours (filled); far fewer rays, about as close to a converged
// image, the same bytes for any thread count, and the picture does not
// change when AOVs are asked for.
TEST(Renderer, TheFirstPassFillsBetweenTracedPixels) {
  std::vector<float> pos;
  RenderSettings s = softKeyLightSettings();
  s.samplesPerPixel = 9;
  HeadPose p = at(700);
  p.yaw = 0.3f;
  int levels = 1;
  auto render = [&](float adaptive, float interpolate, int threads, uint32_t aovs = kAovNone, uint64_t* rays = nullptr) {
    RenderSettings t = s;
    t.adaptiveContrast = adaptive, t.interpolateContrast = interpolate, t.interpolateLevels = levels, t.threads = threads;
    Renderer r(t, sphereMesh(24, 48, pos, 100), {});
    r.setHead(pos.data(), poseToTransform(p));
    Framebuffer fb;
    r.render(3, fb, aovs);
    if (rays) *rays = r.lastRayCount();
    return fb;
  };
  const Framebuffer reference = [&] {
    RenderSettings t = s;
    t.samplesPerPixel = 256, t.threads = 2;
    Renderer r(t, sphereMesh(24, 48, pos, 100), {});
    r.setHead(pos.data(), poseToTransform(p));
    Framebuffer fb;
    r.render(3, fb);
    return fb;
  }();
  auto mse = [&](const Framebuffer& f) {
    double e = 0;
    for (size_t i = 0; i < f.rgb.size(); ++i) e += double(f.rgb[i] - reference.rgb[i]) * (f.rgb[i] - reference.rgb[i]);
    return e / double(f.rgb.size());
  };
  const int w = 96;
  uint64_t checkerboardRays = 0;
  for (levels = 1; levels <= 2; ++levels) {
    SCOPED_TRACE(fmt::format("interpolate_levels {}", levels));
    {
      // Contrast 1: only the silhouette is refined, so a pixel two or more
      // pixels inside it keeps its first-pass value, as do its neighbours.
      const Framebuffer all = render(1, 0, 2), filled = render(1, 0.1f, 2);
      size_t inside = 0, means = 0;
      for (int y = 2; y + 2 < w; ++y) {
        for (int x = 2; x + 2 < w; ++x) {
          bool interior = true;
          for (int dy = -2; dy <= 2; ++dy) {
            for (int dx = -2; dx <= 2; ++dx) interior = interior && all.alpha[size_t((y + dy) * w + x + dx)] == 1;
          }
          if (!interior) continue;
          ++inside;
          const size_t q = size_t(y * w + x);
          const bool diagonal = levels == 2 && (x & y & 1);  // a 2x2 square's centre
          const size_t n[4] = {diagonal ? q - w - 1 : q - 1, diagonal ? q - w + 1 : q + 1, diagonal ? q + w - 1 : q - w,
                               diagonal ? q + w + 1 : q + w};
          bool traced = true, mean = true;
          for (size_t c = 0; c < 3; ++c) {
            auto at = [&](size_t k) { return filled.rgb[3 * k + c]; };
            traced = traced && at(q) == all.rgb[3 * q + c];
            mean = mean && at(q) == ((at(n[0]) + at(n[1])) + (at(n[2]) + at(n[3]))) * 0.25f;
          }
          means += !traced && mean;
          EXPECT_TRUE(traced || mean) << "pixel " << x << "," << y << " is neither traced nor filled";
        }
      }
      EXPECT_GT(inside, 1000u);
      EXPECT_GT(means, levels == 1 ? inside / 4 : inside / 2) << "the smooth sphere is mostly filled";
    }
    uint64_t allRays = 0, filledRays = 0;
    const Framebuffer all = render(0.3f, 0, 2, kAovNone, &allRays);
    const Framebuffer filled = render(0.3f, 0.1f, 2, kAovNone, &filledRays);
    EXPECT_LT(double(filledRays), 0.8 * double(allRays));
    if (levels == 1) checkerboardRays = filledRays;
    else EXPECT_LT(double(filledRays), 0.9 * double(checkerboardRays)) << "a quarter traces fewer than a checkerboard";
    EXPECT_TRUE(filled.rgb == render(0.3f, 0.1f, 1).rgb) << "thread count changed the image";
    uint64_t aovRays = 0;
    const Framebuffer withAovs = render(0.3f, 0.1f, 2, kAovDepth | kAovNormal, &aovRays);
    EXPECT_TRUE(filled.rgb == withAovs.rgb) << "asking for AOVs changed the picture";
    // Without AOVs the refining pass adds the first pass's sample (the
    // middle one of 9) where it traced one, instead of tracing it again;
    // with them it traces all 9, for the same picture.
    EXPECT_LT(double(filledRays), 0.97 * double(aovRays)) << "the refining pass traced the first pass's samples again";
    for (size_t q = 0; q < filled.alpha.size(); ++q) {
      if (filled.alpha[q] == 1 && (withAovs.depth[q] <= 0 || std::abs(Eigen::Map<const Eigen::Vector3f>(&withAovs.normal[3 * q]).norm() - 1) > 1e-4f)) {
        ADD_FAILURE() << "pixel " << q % w << "," << q / w << ": covered, without a depth or a unit normal";
        break;
      }
    }
    EXPECT_LT(mse(filled), 1.25 * mse(all)) << "filling costs more than a quarter more error (1 dB) against 256 samples";
  }
  // An odd size, not a multiple of the tile, the sphere over the frame's
  // edges: the fills' borders and partial tiles, at any thread count.
  for (levels = 1; levels <= 2; ++levels) {
    SCOPED_TRACE(fmt::format("37x45, interpolate_levels {}", levels));
    auto odd = [&](float interpolate, int threads) {
      RenderSettings t = s;
      t.camera = PinholeCamera::fromFieldOfView(37, 45, 30);
      t.adaptiveContrast = 0.3f, t.interpolateContrast = interpolate, t.interpolateLevels = levels, t.threads = threads;
      Renderer r(t, sphereMesh(24, 48, pos, 100), {});
      r.setHead(pos.data(), poseToTransform(at(330)));
      Framebuffer fb;
      r.render(3, fb);
      return fb;
    };
    const Framebuffer all = odd(0, 2), filled = odd(0.1f, 2);
    EXPECT_TRUE(filled.rgb == odd(0.1f, 1).rgb) << "thread count changed the image";
    size_t covered = 0;
    double se = 0;
    for (size_t i = 0; i < filled.rgb.size(); ++i) {
      ASSERT_TRUE(std::isfinite(filled.rgb[i])) << "value " << i;
      se += double(filled.rgb[i] - all.rgb[i]) * (filled.rgb[i] - all.rgb[i]);
    }
    for (float a : filled.alpha) covered += a > 0;
    EXPECT_GT(covered, filled.alpha.size() / 2) << "the sphere should fill most of the frame";
    EXPECT_LT(se / double(filled.rgb.size()), 1e-3) << "the fill strays from tracing every pixel";
    EXPECT_TRUE(filled.alpha == all.alpha) << "the fill changed the coverage (the silhouette is always refined)";
  }
}

// toSrgb8's table gives the bytes of sRGB's formula, for every kind of value.
TEST(ImageOutput, SrgbTableMatchesTheFormula) {
  auto formula = [](float linear) {
    float v = linear > 0.0f ? linear : 0.0f;
    v = v >= 1.0f ? 1.0f : (v <= 0.0031308f ? 12.92f * v : 1.055f * std::pow(v, 1.0f / 2.4f) - 0.055f);
    return uint8_t(std::lround(v * 255.0f));
  };
  Framebuffer fb;
  std::vector<float> values = {-1.0f, -0.0f, 0.0f, 1e-30f, 0.0031308f, 0.5f, 1.0f, 2.0f, 1e30f,
                               std::numeric_limits<float>::infinity(), std::numeric_limits<float>::quiet_NaN()};
  // Every 257th float from 0 to 1 (about 4 million), by bit pattern.
  uint32_t one;
  const float f1 = 1.0f;
  std::memcpy(&one, &f1, 4);
  for (uint32_t u = 0; u <= one; u += 257) {
    float f;
    std::memcpy(&f, &u, 4);
    values.push_back(f);
  }
  while (values.size() % 3) values.push_back(0.25f);
  fb.rgb = values;
  std::vector<uint8_t> bytes;
  toSrgb8(fb, bytes);
  ASSERT_EQ(bytes.size(), values.size());
  size_t wrong = 0;
  for (size_t i = 0; i < values.size(); ++i) wrong += bytes[i] != formula(values[i]);
  EXPECT_EQ(wrong, 0u);
}

TEST(ImageOutput, WritesPngAndLayeredExr) {
  test::ScratchDir dir;
  std::vector<float> pos;
  RenderSettings s = smallSettings(32);
  Renderer r(s, sphereMesh(12, 24, pos, 100), {});
  r.setHead(pos.data(), poseToTransform(at(500)));
  Framebuffer fb;
  r.render(0, fb, kAovDepth | kAovNormal | kAovAlbedo | kAovMask | kAovUv);
  writeFrame(dir / "f.png", fb);
  writeFrame(dir / "f.exr", fb);
  test::CommandResult info = test::run("oiiotool --info -v " + test::quote(dir / "f.exr"));
  EXPECT_NE(info.out.find("N.X"), std::string::npos) << info.out;
  EXPECT_NE(info.out.find("albedo.R"), std::string::npos);
  EXPECT_NE(info.out.find("Z"), std::string::npos);
  EXPECT_THROW(writeFrame(dir / "f.tga", fb), Error);
  EXPECT_EQ(dir.list().size(), 2u);
}

}  // namespace
}  // namespace posetalk

#include <fstream>

#include "renderer/scene.h"

namespace posetalk {
namespace {

// A bad scene file names the file, the key and what was expected.
void expectSceneError(const std::string& json, const std::vector<std::string>& overrides,
                      const std::string& words) {
  test::ScratchDir dir;
  const std::string path = dir / "s.json";
  std::ofstream(path) << json;
  try {
    loadScene(path, overrides);
    ADD_FAILURE() << "accepted: " << json;
  } catch (const Error& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find(words), std::string::npos) << m;
    if (words.rfind("-D", 0) != 0) {
      EXPECT_NE(m.find(path), std::string::npos) << m;
    }
  }
}

TEST(Scene, BadFilesNameTheKeyAndWhatWasExpected) {
  const std::string cam = R"("camera": {"width": 64, "height": 64})";
  expectSceneError("{" + cam + ", \"samples\": \"many\"}", {}, "samples: expected an integer from 1 to 4096, got \"many\"");
  expectSceneError(R"({"camera": {"width": -3, "height": 64}})", {}, "camera.width: expected an integer");
  expectSceneError("{" + cam + ", \"lights\": {\"directional\": [{\"direction\": [0, 1]}]}}", {},
                   "lights.directional[0].direction: expected an array of 3 numbers");
  expectSceneError("{" + cam + ", \"camra\": {}}", {}, "unknown key camra");
  expectSceneError("{" + cam + ", \"lights\": {\"sh\": [1, 2]}}", {}, "lights.sh: expected an array of 27 numbers");
  expectSceneError("{ \"camera\": ", {}, "not valid JSON");
  expectSceneError("{" + cam + "}", {"camera.width"}, "-D camera.width: expected key=value");
  expectSceneError("{" + cam + "}", {"lens.zoom=2"}, "has no lens");
  expectSceneError("{" + cam + "}", {"camera.width=wide"}, "camera.width: expected an integer");
  EXPECT_THROW(loadScene("/nonexistent/scene.json"), Error);
}

TEST(Scene, DefaultsAndOverridesApply) {
  Scene def = loadScene("");
  EXPECT_EQ(def.render.camera.width, 512);
  EXPECT_EQ(def.render.samplesPerPixel, 9);
  EXPECT_FLOAT_EQ(def.render.adaptiveContrast, 0.25f);
  EXPECT_FLOAT_EQ(def.render.interpolateContrast, 0.1f);
  EXPECT_EQ(def.render.interpolateLevels, 2);
  EXPECT_EQ(def.model, "builtin");
  EXPECT_TRUE(def.render.animatedSeed);
  Scene s = loadScene("", {"camera.width=200", "samples=9", "lights.directional=[]", "backdrop.enabled=true",
                           "animated_seed=false"});
  EXPECT_FALSE(s.render.animatedSeed);
  EXPECT_EQ(s.render.camera.width, 200);
  EXPECT_EQ(s.render.samplesPerPixel, 9);
  EXPECT_TRUE(s.render.lights.empty());
  EXPECT_TRUE(s.backdrop.has_value());
  // The framing: frame_height_mm is what the view spans at the head's distance.
  const float spanned = 2 * def.headDistance * std::tan(0.5f * 2 * std::atan(0.5f * 512 / def.render.camera.fy));
  EXPECT_NEAR(spanned, 390.0f, 0.5f);
}

TEST(Scene, TheFileInScenesIsTheBuiltInDefault) {
  std::ifstream f(POSETALK_SOURCE_DIR "/scenes/default.json");
  std::string text((std::istreambuf_iterator<char>(f)), {});
  while (!text.empty() && text.back() == '\n') text.pop_back();
  EXPECT_EQ(text, std::string(defaultSceneJson())) << "scenes/default.json and renderer/scene.cpp differ";
}

}  // namespace
}  // namespace posetalk

namespace posetalk {
namespace {

TEST(Scene, TheCameraOrbitTurnsTheHeadAndShouldersNotTheWall) {
  // scenes/three-quarter.json is the default scene with the camera 35 degrees round.
  const Scene def = loadScene(""), tq = loadScene(POSETALK_SOURCE_DIR "/scenes/three-quarter.json"),
              same = loadScene("", {"camera.orbit_deg=[35, 0]"});
  EXPECT_TRUE(def.view.matrix().isIdentity(0));
  EXPECT_TRUE(tq.view.isApprox(same.view));
  EXPECT_EQ(tq.shoulders->positions, same.shoulders->positions);
  EXPECT_EQ(tq.render.samplesPerPixel, def.render.samplesPerPixel);
  // About the head's rest position: it stays where it is, a point in front of
  // it moves sideways by sin(35 degrees), and the view is a rotation as a
  // head pose's yaw is (R = Ry(yaw): +z turns towards +x).
  const Eigen::Vector3f head(0, 0, def.headDistance);
  EXPECT_LT((tq.view * head - head).norm(), 1e-3f);
  const Eigen::Vector3f nose = tq.view * (head - Eigen::Vector3f(0, 0, 100)) - head;
  EXPECT_NEAR(nose.x(), -100 * std::sin(35 * M_PI / 180), 1e-3);
  EXPECT_NEAR(nose.z(), -100 * std::cos(35 * M_PI / 180), 1e-3);
  // The shoulders turn with the head; the default scene has no backdrop to keep.
  EXPECT_NE(tq.shoulders->positions, def.shoulders->positions);
  const Scene wall = loadScene("", {"camera.orbit_deg=[35, 10]", "backdrop={\"enabled\": true}"}),
              flat = loadScene("", {"backdrop={\"enabled\": true}"});
  EXPECT_EQ(wall.backdrop->positions, flat.backdrop->positions);
  // Out of range, or not two numbers: one line naming the key.
  for (const char* bad : {"camera.orbit_deg=[100, 0]", "camera.orbit_deg=[0, -70]", "camera.orbit_deg=[35]",
                          "camera.orbit_deg=35"}) {
    try {
      loadScene("", {bad});
      ADD_FAILURE() << bad << " was accepted";
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find("camera.orbit_deg"), std::string::npos) << e.what();
    }
  }
}

TEST(Scene, FocalLengthBackgroundImageTextureAndShoulders) {
  test::ScratchDir dir;
  test::writeSolidPng(dir / "bg.png", 8, 8, 255, 0, 0);
  std::ofstream(dir / "s.json") << R"({"camera": {"width": 64, "height": 48, "focal_px": 100},
    "background": "bg.png", "material": {"texture": "bg.png"}, "shoulders": {"enabled": true}})";
  Scene s = loadScene(dir / "s.json");
  EXPECT_FLOAT_EQ(s.render.camera.fy, 100.0f);
  EXPECT_EQ(s.render.backgroundWidth, 8);
  EXPECT_NEAR(s.render.backgroundImage[0], 1.0f, 1e-6);  // sRGB 255 red, linear 1
  EXPECT_EQ(s.textureWidth, 8);
  EXPECT_TRUE(s.shoulders.has_value());
  std::ofstream(dir / "t.json") << R"({"camera": {"width": 64, "height": 48}, "background": "missing.png"})";
  EXPECT_THROW(loadScene(dir / "t.json"), Error);
}

}  // namespace
}  // namespace posetalk
