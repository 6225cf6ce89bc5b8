#include "renderer/renderer.h"

#include <embree3/rtcore.h>
#include <tbb/blocked_range.h>
#include <tbb/enumerable_thread_specific.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>
#include <xmmintrin.h>
#include <pmmintrin.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <limits>
#include <thread>

#include "renderer/sampling.h"

namespace posetalk {
namespace {

constexpr int kTile = 16;
constexpr float kRayEpsilon = 0.02f;  // mm: secondary rays start this far off the surface

// Embree reports every error through this one callback (its tutorials' way);
// an error there is a broken invariant of posetalk, not a user mistake.
void embreeError(void*, RTCError code, const char* message) {
  if (code == RTC_ERROR_NONE) return;
  std::fprintf(stderr, "posetalk: internal error: Embree (%d): %s\n", int(code), message ? message : "");
  std::abort();
}

// Denormals make some Embree and shading paths many times slower.
struct FlushDenormals {
  FlushDenormals() {
    _MM_SET_FLUSH_ZERO_MODE(_MM_FLUSH_ZERO_ON);
    _MM_SET_DENORMALS_ZERO_MODE(_MM_DENORMALS_ZERO_ON);
  }
};

// Directions in a cone of half-angle acos(cosMax) around `axis`, from two
// uniforms. The frame around the axis is made once per cone, not per ray.
struct Cone {
  Eigen::Vector3f axis, b1, b2;
  float cosMax;
  Cone(const Eigen::Vector3f& a, float cosMaxAngle) : axis(a), cosMax(cosMaxAngle) {
    const Eigen::Vector3f t = std::abs(axis.x()) > 0.9f ? Eigen::Vector3f(0, 1, 0) : Eigen::Vector3f(1, 0, 0);
    b1 = axis.cross(t).normalized();
    b2 = axis.cross(b1);
  }
  Eigen::Vector3f sample(float u1, float u2) const {
    const float cosT = 1.0f - u1 * (1.0f - cosMax);
    const float sinT = std::sqrt(std::max(0.0f, 1.0f - cosT * cosT));
    const float phi = 2.0f * float(M_PI) * u2;
    return (b1 * (std::cos(phi) * sinT) + b2 * (std::sin(phi) * sinT) + axis * cosT).normalized();
  }
};

// A cosine-weighted direction in the hemisphere around n.
Eigen::Vector3f sampleCosine(const Eigen::Vector3f& n, float u1, float u2) {
  const float r = std::sqrt(u1), phi = 2.0f * float(M_PI) * u2;
  const Eigen::Vector3f t = std::abs(n.x()) > 0.9f ? Eigen::Vector3f(0, 1, 0) : Eigen::Vector3f(1, 0, 0);
  const Eigen::Vector3f b1 = n.cross(t).normalized(), b2 = n.cross(b1);
  return (b1 * (r * std::cos(phi)) + b2 * (r * std::sin(phi)) + n * std::sqrt(std::max(0.0f, 1.0f - u1))).normalized();
}

RTCRay makeRay(const Eigen::Vector3f& org, const Eigen::Vector3f& dir, float tnear, float tfar) {
  RTCRay r{};
  r.org_x = org.x(), r.org_y = org.y(), r.org_z = org.z();
  r.dir_x = dir.x(), r.dir_y = dir.y(), r.dir_z = dir.z();
  r.tnear = tnear;
  r.tfar = tfar;
  r.mask = 0xFFFFFFFFu;
  r.time = 0;
  return r;
}

}  // namespace

// Ray packet width: 16, one tile row, Embree's native width with AVX-512
// (it splits packets itself on narrower CPUs).
constexpr size_t kPacket = 16;
// Samples a tile shades at once (a few sample indices of all its pixels):
// enough for full packets, few enough to stay in the core's cache.
constexpr size_t kBatchSamples = 1024;

struct Renderer::Impl {
  RenderSettings s;
  RenderMesh mesh;
  // Per material: below this n.h the Blinn-Phong lobe is under 1e-6 of its
  // strength, so the (costly) pow is skipped there -- most of a head's pixels.
  std::vector<float> highlightCutoff;
  std::vector<StaticMesh> props;
  RTCDevice device = nullptr;
  RTCScene scene = nullptr;
  // One Embree geometry holds the head's triangles and after them the
  // props' (static vertices after the head's in `positions`): a scene of
  // two geometries costs Embree a two-level build at every commit (0.2 ms a
  // frame with the shoulders) and its rays a second level.
  RTCGeometry head = nullptr;
  std::vector<uint32_t> sceneTriangles;  // the head's, then each prop's, vertex indices into `positions`
  std::vector<uint32_t> propStart;       // the first triangle of each prop, and one past the last
  size_t headTriangles() const { return mesh.triangles.size() / 3; }
  // Tiles a camera ray can hit something in (1) or not (0): those a
  // projected triangle's bounding box touches, the props' marked once and
  // the head's each frame. A tile no geometry reaches is background without
  // tracing -- most of a portrait frame.
  size_t tileCount = 0;
  std::vector<uint8_t> propTiles, occupied;
  std::vector<float> positions;  // camera space, the head's then the props', +4 floats of padding for SSE loads
  std::vector<float> normals;    // per vertex
  Eigen::Vector3f strandDirection{0, -1, 0};  // camera space: hair's, see strandAt
  std::unique_ptr<tbb::task_arena> arena;
  std::atomic<uint64_t> rays{0};
  uint64_t lastRays = 0;
  bool headSet = false;

  ~Impl() {
    if (scene) rtcReleaseScene(scene);
    if (device) rtcReleaseDevice(device);
  }

  // Vertex -> triangles (CSR), so normals can be gathered per vertex in
  // parallel and in a fixed order (the same bytes for any thread count).
  std::vector<uint32_t> vertexTriStart, vertexTris;
  std::vector<Eigen::Vector3f> faceNormals;

  void buildAdjacency() {
    const size_t tris = mesh.triangles.size() / 3;
    vertexTriStart.assign(size_t(mesh.vertexCount) + 1, 0);
    for (uint32_t v : mesh.triangles) ++vertexTriStart[v + 1];
    for (size_t v = 0; v < size_t(mesh.vertexCount); ++v) vertexTriStart[v + 1] += vertexTriStart[v];
    vertexTris.resize(mesh.triangles.size());
    std::vector<uint32_t> fill(vertexTriStart.begin(), vertexTriStart.end() - 1);
    for (size_t t = 0; t < tris; ++t) {
      for (int k = 0; k < 3; ++k) vertexTris[fill[mesh.triangles[3 * t + size_t(k)]]++] = uint32_t(t);
    }
    faceNormals.resize(tris);
  }

  void computeNormals() {
    const size_t tris = mesh.triangles.size() / 3;
    tbb::parallel_for(tbb::blocked_range<size_t>(0, tris, 4096), [&](const tbb::blocked_range<size_t>& r) {
      for (size_t t = r.begin(); t < r.end(); ++t) {
        const uint32_t* i = &mesh.triangles[3 * t];
        Eigen::Map<const Eigen::Vector3f> a(&positions[3 * i[0]]), b(&positions[3 * i[1]]), c(&positions[3 * i[2]]);
        faceNormals[t] = (b - a).cross(c - a);  // area-weighted
      }
    });
    tbb::parallel_for(tbb::blocked_range<size_t>(0, size_t(mesh.vertexCount), 4096), [&](const tbb::blocked_range<size_t>& r) {
      for (size_t v = r.begin(); v < r.end(); ++v) {
        Eigen::Vector3f sum = Eigen::Vector3f::Zero();
        for (uint32_t k = vertexTriStart[v]; k < vertexTriStart[v + 1]; ++k) sum += faceNormals[vertexTris[k]];
        const float len = sum.norm();
        Eigen::Map<Eigen::Vector3f> out(&normals[3 * v]);
        out = len > 0 ? Eigen::Vector3f(sum / len) : sum;
      }
    });
  }

  // Marks the tiles the camera-space triangles' projections may touch. A
  // triangle reaching the camera's plane (z <= 1 mm) could project anywhere:
  // then every tile is marked. Each vertex is projected once (a vertex is
  // a corner of six triangles) into the range of tiles its box (its
  // projection, +-kMargin) touches, clamped to the frame, and an outcode
  // (which sides of the frame it lies beyond). A triangle's box is the union
  // of its corners' (floor and clamping commute with min and max), and it
  // misses the frame when all three lie beyond one side: a few integer
  // operations per triangle, no floating point.
  struct VertexTiles {
    uint16_t x0, x1, y0, y1;  // tiles, inclusive
    uint8_t flags;            // kLeft.. kBelow: beyond that side; kBehind: at or behind the camera's plane
  };
  static constexpr uint8_t kLeft = 1, kRight = 2, kAbove = 4, kBelow = 8, kBehind = 16, kAnywhere = 32;
  std::vector<VertexTiles> vertexTiles;
  void markTiles(const float* cameraPositions, size_t vertexCount, const uint32_t* triangles, size_t count,
                 std::vector<uint8_t>& tiles) {
    const PinholeCamera& cam = s.camera;
    const int tilesX = (cam.width + kTile - 1) / kTile, tilesY = (cam.height + kTile - 1) / kTile;
    // Embree's hit may fall a rounding error outside the projected box.
    constexpr float kMargin = 0.5f;
    vertexTiles.resize(vertexCount);
    tbb::parallel_for(tbb::blocked_range<size_t>(0, vertexCount, 4096), [&](const tbb::blocked_range<size_t>& r) {
      for (size_t v = r.begin(); v < r.end(); ++v) {
        const float* p = &cameraPositions[3 * v];
        VertexTiles& out = vertexTiles[v];
        if (!(p[2] > 1.0f)) {
          out = {0, 0, 0, 0, kBehind};
          continue;
        }
        const Eigen::Vector2f q = cam.project(Eigen::Vector3f(p[0], p[1], p[2]));
        if (!std::isfinite(q.x()) || !std::isfinite(q.y())) {  // its triangles could be anywhere
          out = {0, 0, 0, 0, kAnywhere};
          continue;
        }
        // floor(c / kTile) clamped to [0, last]: clamped first, the
        // truncation is the floor (and no libm call).
        auto tileOf = [](float c, int last) { return uint16_t(std::clamp(c / kTile, 0.0f, float(last))); };
        out.x0 = tileOf(q.x() - kMargin, tilesX - 1), out.x1 = tileOf(q.x() + kMargin, tilesX - 1);
        out.y0 = tileOf(q.y() - kMargin, tilesY - 1), out.y1 = tileOf(q.y() + kMargin, tilesY - 1);
        out.flags = uint8_t((q.x() < -kMargin ? kLeft : 0) | (q.x() > float(cam.width) + kMargin ? kRight : 0) |
                            (q.y() < -kMargin ? kAbove : 0) | (q.y() > float(cam.height) + kMargin ? kBelow : 0));
      }
    });
    // Each thread marks its own copy (no cache line shared between cores);
    // the copies are OR-ed, which does not depend on who marked what.
    tbb::enumerable_thread_specific<std::vector<uint8_t>> marks(std::vector<uint8_t>(tileCount + 1, 0));
    tbb::parallel_for(tbb::blocked_range<size_t>(0, count, 4096), [&](const tbb::blocked_range<size_t>& r) {
      // Raw pointers: a store through a vector<uint8_t>'s reference could
      // alias the vectors' own pointers, which would be reloaded every time.
      uint8_t* const mine = marks.local().data();
      const VertexTiles* const corners = vertexTiles.data();
      const size_t everywhere = tileCount;
      for (size_t t = r.begin(); t < r.end(); ++t) {
        const VertexTiles &a = corners[triangles[3 * t]], &b = corners[triangles[3 * t + 1]], &c = corners[triangles[3 * t + 2]];
        const uint8_t all = a.flags & b.flags & c.flags, any = a.flags | b.flags | c.flags;
        if (all & kBehind) continue;  // wholly behind the camera
        if (any & (kBehind | kAnywhere)) {
          mine[everywhere] = 1;
          continue;
        }
        if (all) continue;  // all three beyond one side of the frame (kAnywhere is not among them)
        const int tx0 = std::min({a.x0, b.x0, c.x0}), tx1 = std::max({a.x1, b.x1, c.x1});
        const int ty0 = std::min({a.y0, b.y0, c.y0}), ty1 = std::max({a.y1, b.y1, c.y1});
        if (tx1 - tx0 <= 1 && ty1 - ty0 <= 1) {
          // Nearly every triangle: its box's corner tiles are all of it,
          // marked without a branch to mispredict (some twice).
          mine[size_t(ty0) * size_t(tilesX) + size_t(tx0)] = 1, mine[size_t(ty0) * size_t(tilesX) + size_t(tx1)] = 1;
          mine[size_t(ty1) * size_t(tilesX) + size_t(tx0)] = 1, mine[size_t(ty1) * size_t(tilesX) + size_t(tx1)] = 1;
          continue;
        }
        for (int ty = ty0; ty <= ty1; ++ty) {
          for (int tx = tx0; tx <= tx1; ++tx) mine[size_t(ty) * size_t(tilesX) + size_t(tx)] = 1;
        }
      }
    });
    for (const std::vector<uint8_t>& m : marks) {
      for (size_t i = 0; i < tileCount; ++i) tiles[i] |= m[i] | m[tileCount];
    }
  }

  float srgbTable[256];  // srgbToLinear(k / 255)

  Eigen::Vector3f textureLookup(float u, float v) const {
    const int w = mesh.textureWidth, h = mesh.textureHeight;
    const float x = std::clamp(u, 0.0f, 1.0f) * float(w) - 0.5f;
    const float y = (1.0f - std::clamp(v, 0.0f, 1.0f)) * float(h) - 0.5f;
    // x, y >= -0.5: truncation is the floor wherever the clamp keeps it
    // (both give 0 on [-0.5, 0)), without a libm call.
    const int x0 = std::clamp(int(x), 0, w - 1), y0 = std::clamp(int(y), 0, h - 1);
    const int x1 = std::min(x0 + 1, w - 1), y1 = std::min(y0 + 1, h - 1);
    const float fx = std::clamp(x - float(x0), 0.0f, 1.0f), fy = std::clamp(y - float(y0), 0.0f, 1.0f);
    if (!mesh.textureSrgb8.empty()) {
      const uint8_t* t = mesh.textureSrgb8.data();
      auto at = [&](int xi, int yi) {
        const uint8_t* c = &t[(size_t(yi) * size_t(w) + size_t(xi)) * 3];
        return Eigen::Vector3f(srgbTable[c[0]], srgbTable[c[1]], srgbTable[c[2]]);
      };
      return (at(x0, y0) * (1 - fx) + at(x1, y0) * fx) * (1 - fy) + (at(x0, y1) * (1 - fx) + at(x1, y1) * fx) * fy;
    }
    auto at = [&](int xi, int yi) {
      return Eigen::Map<const Eigen::Vector3f>(&mesh.texture[(size_t(yi) * size_t(w) + size_t(xi)) * 3]);
    };
    return (at(x0, y0) * (1 - fx) + at(x1, y0) * fx) * (1 - fy) + (at(x0, y1) * (1 - fx) + at(x1, y1) * fx) * fy;
  }

  // Rays traced by the current run of tiles; added to `rays` once per run,
  // because an atomic increment per ray (or even per tile) makes the cores
  // fight over one cache line.
  static thread_local uint64_t tileRays;

  struct Surface {
    Eigen::Vector3f position, normal, albedo;
    Eigen::Vector3f origin;           // where secondary rays start (see surfaceAt)
    Eigen::Vector3f strand{0, 0, 0};  // hair: the strands' direction, across the normal
    float gloss = 1;                  // the mesh's gloss map here
    Eigen::Vector2f uv{0, 0};
    const SurfaceMaterial* material = nullptr;
  };

  static inline const SurfaceMaterial kPropMaterial{};

  // Hair's strands: combed down and back from the crown, the model's -y
  // and a little -z (models are y up, z forward), made perpendicular to the
  // shading normal: down the sides and the back, front to back over the top.
  // Where the normal is that direction's (a point on the crown a little in
  // front of its top) they fan out from it like a whorl, and at it there is
  // no lobe.
  Eigen::Vector3f strandAt(const Eigen::Vector3f& normal) const {
    const Eigen::Vector3f t = strandDirection - normal * normal.dot(strandDirection);
    const float len = t.norm();
    return len > 1e-3f ? Eigen::Vector3f(t / len) : Eigen::Vector3f::Zero();
  }

  // The surface a camera ray (lane `l` of a packet, from the origin) hit,
  // written in place (every field: `sf` holds the last packet's).
  void surfaceAt(const RTCRayHit16& rh, int l, const Eigen::Vector3f& dir, Surface& sf) const {
    sf.strand.setZero();
    sf.gloss = 1;
    sf.uv.setZero();
    sf.position = Eigen::Vector3f(0, 0, 0) + dir * rh.ray.tfar[l];
    const unsigned primID = rh.hit.primID[l];
    const bool onHead = primID < headTriangles();
    if (onHead) {
      const uint32_t* i = &mesh.triangles[3 * size_t(primID)];
      const float u = rh.hit.u[l], v = rh.hit.v[l], w = 1.0f - u - v;
      auto interp3 = [&](const std::vector<float>& a) {
        return (Eigen::Map<const Eigen::Vector3f>(&a[3 * i[0]]) * w + Eigen::Map<const Eigen::Vector3f>(&a[3 * i[1]]) * u +
                Eigen::Map<const Eigen::Vector3f>(&a[3 * i[2]]) * v).eval();
      };
      sf.normal = interp3(normals).normalized();
      if (!mesh.uvs.empty()) {
        auto uvAt = [&](uint32_t k) { return Eigen::Vector2f(mesh.uvs[2 * k], mesh.uvs[2 * k + 1]); };
        sf.uv = uvAt(i[0]) * w + uvAt(i[1]) * u + uvAt(i[2]) * v;
      }
      sf.material = &mesh.materials[mesh.triangleMaterial[size_t(primID)]];
      if (!mesh.gloss.empty()) {
        // Where the map is constant, exactly that (w + u + v is not exactly 1).
        const float g0 = mesh.gloss[i[0]], g1 = mesh.gloss[i[1]], g2 = mesh.gloss[i[2]];
        sf.gloss = g0 == g1 && g1 == g2 ? g0 : g0 * w + g1 * u + g2 * v;
      }
      if (sf.material->hair) sf.strand = strandAt(sf.normal);
      sf.albedo = mesh.albedo.empty() ? textureLookup(sf.uv.x(), sf.uv.y()) : interp3(mesh.albedo);
      sf.albedo = sf.albedo.cwiseProduct(sf.material->albedoScale);
    } else {
      size_t p = 0;
      while (p + 2 < propStart.size() && propStart[p + 1] <= primID) ++p;
      sf.normal = Eigen::Vector3f(rh.hit.Ng_x[l], rh.hit.Ng_y[l], rh.hit.Ng_z[l]).normalized();
      sf.albedo = props[p].albedo;
      sf.material = &kPropMaterial;
    }
    const bool behind = sf.normal.dot(dir) > 0;
    if (behind) sf.normal = -sf.normal;  // seen from behind (mouth walls)
    sf.origin = sf.position;
    if (onHead) {
      // Secondary rays start on the smooth surface the vertex normals
      // describe, not on the flat triangle (Hanika, "Hacking the shadow
      // terminator", Ray Tracing Gems II ch. 4): from the flat one, a point
      // lit by its shading normal can be shadowed by its own neighbours,
      // and a curved part of a coarse mesh gets stair-stepped dark lines.
      const uint32_t* i = &mesh.triangles[3 * size_t(primID)];
      const float u = rh.hit.u[l], v = rh.hit.v[l], weight[3] = {1.0f - u - v, u, v};
      Eigen::Vector3f lift = Eigen::Vector3f::Zero();
      for (int k = 0; k < 3; ++k) {
        const Eigen::Vector3f n = Eigen::Map<const Eigen::Vector3f>(&normals[3 * i[k]]) * (behind ? -1.0f : 1.0f);
        const float below = (sf.position - Eigen::Map<const Eigen::Vector3f>(&positions[3 * i[k]])).dot(n);
        if (below < 0) lift -= n * (below * weight[k]);
      }
      sf.origin += lift;
    }
  }

  // Hair's highlights (Scheuermann's two shifted Kajiya-Kay lobes): the
  // primary, white, tilted towards the roots; the secondary, wider and
  // tilted the other way, tinted: `tint` multiplies the albedo, scaled so
  // that its brightest channel is 1 (a dark brown's tint is still brown).
  static void hairLobes(const SurfaceMaterial& mat, const Surface& sf, const Eigen::Vector3f& toLight,
                        const Eigen::Vector3f& dir, float& spec, float& tint) {
    if (sf.strand.squaredNorm() == 0) return;
    const Eigen::Vector3f h = (toLight - dir).normalized();
    auto lobe = [&](float shift, float exponent) {
      const float th = (sf.strand + sf.normal * shift).normalized().dot(h);
      return std::pow(std::max(0.0f, 1 - th * th), 0.5f * exponent) * (exponent + 8.0f) / 8.0f;
    };
    spec = mat.specular * lobe(-mat.hairShift, mat.shininess);
    const float brightest = std::max({sf.albedo.x(), sf.albedo.y(), sf.albedo.z(), 1e-6f});
    tint = mat.specular * 0.6f * lobe(1.5f * mat.hairShift, 0.25f * mat.shininess) / brightest;
  }

  Eigen::Vector3f backgroundAt(int x, int y) const {
    if (s.backgroundImage.empty()) return s.background;
    const int bx = std::min(s.backgroundWidth - 1, x * s.backgroundWidth / s.camera.width);
    const int by = std::min(s.backgroundHeight - 1, y * s.backgroundHeight / s.camera.height);
    return Eigen::Map<const Eigen::Vector3f>(&s.backgroundImage[(size_t(by) * size_t(s.backgroundWidth) + size_t(bx)) * 3]);
  }

  // Occlusion tests, one packet: rays from the surfaces of the lanes `active`
  // marks along `dir`. Rays from neighbouring pixels towards one light (or
  // hemisphere) are coherent, which packets use.
  void occludedPacket(RTCIntersectContext& ctx, const bool* active, int lanes, const Surface* surf,
                      const Eigen::Vector3f* dir, float tfar, uint8_t* blocked) {
    alignas(64) RTCRay16 r;
    alignas(64) int valid[kPacket];
    int first = 0;
    while (first < lanes && !active[first]) ++first;
    uint64_t count = 0;
    for (int l = 0; l < int(kPacket); ++l) {
      const bool on = l < lanes && active[l];
      count += on;
      valid[l] = on ? -1 : 0;
      const int src = on ? l : first;  // an inactive lane: valid data Embree does not use
      const Eigen::Vector3f& o = surf[src].origin;
      const Eigen::Vector3f& d = dir[src];
      r.org_x[l] = o.x(), r.org_y[l] = o.y(), r.org_z[l] = o.z();
      r.dir_x[l] = d.x(), r.dir_y[l] = d.y(), r.dir_z[l] = d.z();
      r.tnear[l] = kRayEpsilon;
      r.tfar[l] = tfar;
      r.time[l] = 0;
      r.mask[l] = 0xFFFFFFFFu;
      r.id[l] = 0;
      r.flags[l] = 0;
    }
    rtcOccluded16(valid, scene, &ctx, &r);
    for (int l = 0; l < lanes; ++l) blocked[l] = active[l] && r.tfar[l] < 0;
    tileRays += count;
  }

  // Which pixels of a one-sample image need all the samples: those on the
  // silhouette (coverage differs from one of the four beside it) and those
  // whose four neighbours and itself span more than adaptiveContrast in
  // display-referred luminance (sqrt of linear, near sRGB's curve), where
  // edges, texture detail and shadow boundaries alias. Four neighbours, not
  // eight: the diagonal ones add a fifth more pixels to refine where an edge
  // crosses few of them, and the threshold buys more where it matters
  // (bench_render: 0.25 over four is closer to 256 samples than 0.3 over
  // eight, for fewer rays). The mask depends on the whole first-pass image,
  // so it is made between the passes, never per tile.
  //
  // Only tiles next to an occupied one are looked at: every neighbour of
  // the others' pixels is the plain background (no coverage, one colour),
  // so none of them can be refined -- unless a background image gives the
  // background contrast of its own, when every tile is.
  std::vector<uint8_t> refine, nearGeometry;
  std::vector<float> display;
  void refineMask(const Framebuffer& fb) {
    const int W = s.camera.width, H = s.camera.height;
    const size_t N = size_t(W) * size_t(H);
    display.resize(N);
    refine.resize(N);
    const int tilesX = (W + kTile - 1) / kTile, tilesY = (H + kTile - 1) / kTile;
    nearGeometry.assign(tileCount, 0);
    for (int ty = 0; ty < tilesY; ++ty) {
      for (int tx = 0; tx < tilesX; ++tx) {
        bool nearby = !s.backgroundImage.empty();
        for (int y = std::max(0, ty - 1); y <= std::min(tilesY - 1, ty + 1) && !nearby; ++y) {
          for (int x = std::max(0, tx - 1); x <= std::min(tilesX - 1, tx + 1); ++x) nearby |= occupied[size_t(y * tilesX + x)] != 0;
        }
        nearGeometry[size_t(ty * tilesX + tx)] = nearby;
      }
    }
    auto luminance = [](const float* rgb) {
      return std::sqrt(std::max(0.0f, 0.2126f * rgb[0] + 0.7152f * rgb[1] + 0.0722f * rgb[2]));
    };
    // A tile nothing reaches holds the background colour itself (its one sample).
    const float plain = luminance(s.background.data());
    const float threshold = s.adaptiveContrast;
    auto overTiles = [&](auto&& body) {
      tbb::parallel_for(tbb::blocked_range<int>(0, tilesY, 1), [&](const tbb::blocked_range<int>& r) {
        for (int ty = r.begin(); ty < r.end(); ++ty) {
          for (int tx = 0; tx < tilesX; ++tx) {
            body(size_t(ty * tilesX + tx), tx * kTile, ty * kTile, std::min(tx * kTile + kTile, W), std::min(ty * kTile + kTile, H));
          }
        }
      });
    };
    arena->execute([&] {
      overTiles([&](size_t tile, int x0, int y0, int x1, int y1) {
        // Only a tile near geometry is looked at, and of the others only
        // the pixels beside one (their borders). A tile nothing reaches
        // holds the plain background, unless there is an image.
        const bool near = nearGeometry[tile] != 0;
        const bool traced = occupied[tile] || !s.backgroundImage.empty();
        for (int y = y0; y < y1; ++y) {
          const size_t row = size_t(y) * size_t(W);
          if (!near && y != y0 && y != y1 - 1) {
            display[row + size_t(x0)] = display[row + size_t(x1 - 1)] = plain;
            continue;
          }
          float* const out = &display[row + size_t(x0)];
          if (!traced) {
            std::fill_n(out, x1 - x0, plain);
            continue;
          }
          const float* const rgb = &fb.rgb[3 * (row + size_t(x0))];
          for (int k = 0; k < x1 - x0; ++k) out[k] = luminance(rgb + 3 * k);
        }
      });
      overTiles([&](size_t tile, int x0, int y0, int x1, int y1) {
        if (!nearGeometry[tile]) {
          for (int y = y0; y < y1; ++y) std::fill_n(&refine[size_t(y) * size_t(W) + size_t(x0)], x1 - x0, uint8_t(0));
          return;
        }
        const float* const d = display.data();
        const float* const alpha = fb.alpha.data();
        uint8_t* const out = refine.data();
        const size_t w = size_t(W);
        for (int y = y0; y < y1; ++y) {
          const size_t row = size_t(y) * w;
          // One pixel, with as many of its four neighbours as it has (fewer
          // on the frame's border).
          auto one = [&](int x) {
            const size_t p = row + size_t(x);
            const float a = alpha[p];
            float lo = d[p], hi = lo;
            bool edge = false;
            auto beside = [&](size_t q) {
              edge = edge || alpha[q] != a;
              lo = std::min(lo, d[q]), hi = std::max(hi, d[q]);
            };
            if (x > 0) beside(p - 1);
            if (x + 1 < W) beside(p + 1);
            if (y > 0) beside(p - w);
            if (y + 1 < H) beside(p + w);
            out[p] = edge || hi - lo > threshold;
          };
          if (y == 0 || y == H - 1) {
            for (int x = x0; x < x1; ++x) one(x);
            continue;
          }
          const int xa = std::max(x0, 1), xb = std::min(x1, W - 1);
          if (x0 < xa) one(x0);
          // The interior four at a time (min and max are exact, and the
          // values neither NaN nor -0: the order they are taken in does not
          // matter), the rest of the row one at a time.
          const __m128 limit = _mm_set1_ps(threshold);
          int x = xa;
          for (; x + 4 <= xb; x += 4) {
            const size_t p = row + size_t(x);
            const __m128 c = _mm_loadu_ps(d + p), l = _mm_loadu_ps(d + p - 1), r = _mm_loadu_ps(d + p + 1);
            const __m128 u = _mm_loadu_ps(d + p - w), b = _mm_loadu_ps(d + p + w);
            const __m128 lo = _mm_min_ps(_mm_min_ps(_mm_min_ps(c, l), _mm_min_ps(r, u)), b);
            const __m128 hi = _mm_max_ps(_mm_max_ps(_mm_max_ps(c, l), _mm_max_ps(r, u)), b);
            const __m128 a = _mm_loadu_ps(alpha + p);
            const __m128 edge = _mm_or_ps(_mm_or_ps(_mm_cmpneq_ps(_mm_loadu_ps(alpha + p - 1), a), _mm_cmpneq_ps(_mm_loadu_ps(alpha + p + 1), a)),
                                          _mm_or_ps(_mm_cmpneq_ps(_mm_loadu_ps(alpha + p - w), a), _mm_cmpneq_ps(_mm_loadu_ps(alpha + p + w), a)));
            const int bits = _mm_movemask_ps(_mm_or_ps(edge, _mm_cmpgt_ps(_mm_sub_ps(hi, lo), limit)));
            for (int k = 0; k < 4; ++k) out[p + size_t(k)] = uint8_t((bits >> k) & 1);
          }
          for (; x < x1; ++x) one(x);
        }
      });
    });
  }

  // Adaptive sampling's first pass can trace half the pixels of the tiles
  // geometry reaches, a checkerboard (`traceFirst`), and fill each other
  // pixel with the mean of its four traced neighbours where they agree: all
  // covered or none, and every channel's display-referred span within
  // interpolateContrast. fillBetween fills those and marks the rest
  // (`traceSecond`) to be traced. Smooth skin and cloth then cost half the
  // camera and shadow rays; what changes across two pixels is traced as
  // before. With two levels (interpolateLevels 2) it traces a quarter, one
  // pixel of each 2x2 square, fills the squares' centres from their four
  // diagonal neighbours (tracing those that disagree), then the checkerboard's
  // other half as above. A fill reads only pixels final before it (traced,
  // or filled at the level before), never the ones it writes, so the result
  // does not depend on the order or the threads.
  // `sampled`: the pixels traced so far (the others were filled between).
  std::vector<uint8_t> traceFirst, traceSecond, sampled;
  void firstPassMask() {
    const int W = s.camera.width, H = s.camera.height;
    const int tilesX = (W + kTile - 1) / kTile;
    const bool quarter = s.interpolateLevels >= 2;  // one pixel of each 2x2 square, else a checkerboard
    traceFirst.resize(size_t(W) * size_t(H));
    arena->execute([&] {
      tbb::parallel_for(tbb::blocked_range<int>(0, H, 16), [&](const tbb::blocked_range<int>& r) {
        for (int y = r.begin(); y < r.end(); ++y) {
          uint8_t* row = &traceFirst[size_t(y) * size_t(W)];
          for (int x0 = 0; x0 < W; x0 += kTile) {
            const int x1 = std::min(W, x0 + kTile);
            if (!occupied[size_t((y / kTile) * tilesX + x0 / kTile)]) {
              std::fill(row + x0, row + x1, uint8_t(1));  // background tiles: all of it, untraced
              continue;
            }
            for (int x = x0; x < x1; ++x) row[x] = quarter ? ((x | y) & 1) == 0 : ((x + y) & 1) == 0;
          }
        }
      });
    });
  }
  // diagonal: fill the pixels at odd (x, y) from their four diagonal
  // neighbours (the quarter grid's); else those at odd x + y from the four
  // beside them.
  void fillBetween(Framebuffer& fb, uint32_t aovs, bool diagonal) {
    const int W = s.camera.width, H = s.camera.height;
    const int tilesX = (W + kTile - 1) / kTile;
    traceSecond.resize(size_t(W) * size_t(H));  // cleared row by row below
    const float threshold = s.interpolateContrast;
    auto mean = [](std::vector<float>& v, size_t p, const size_t (&q)[4], int channels) {
      for (int c = 0; c < channels; ++c) {
        auto at = [&](size_t n) { return v[size_t(channels) * n + size_t(c)]; };
        v[size_t(channels) * p + size_t(c)] = ((at(q[0]) + at(q[1])) + (at(q[2]) + at(q[3]))) * 0.25f;
      }
    };
    // Raw pointers: the mask stores (bytes) could alias a vector's own
    // pointers, which the compiler would then reload at every access.
    const float* const alpha = fb.alpha.data();
    float* const rgb = fb.rgb.data();
    uint8_t* const second = traceSecond.data();
    uint8_t* const traced = sampled.data();
    const __m128 zero = _mm_setzero_ps(), limit = _mm_set1_ps(threshold), quarter = _mm_set1_ps(0.25f);
    arena->execute([&] {
      tbb::parallel_for(tbb::blocked_range<int>(0, H, 4), [&](const tbb::blocked_range<int>& r) {
        for (int y = r.begin(); y < r.end(); ++y) {
          std::fill_n(second + size_t(y) * size_t(W), W, uint8_t(0));
          if (diagonal && (y & 1) == 0) continue;
          // The pixels to fill: at odd x (diagonal), or where x + y is odd, of the tiles geometry reaches.
          for (int x = diagonal ? 1 : 1 - (y & 1); x < W; x += 2) {
            if (!occupied[size_t((y / kTile) * tilesX + x / kTile)]) {
              x = (x / kTile + 1) * kTile + (x & 1) - 2;  // to the next tile, the same parity
              continue;
            }
            const size_t p = size_t(y) * size_t(W) + size_t(x);
            if (x == 0 || y == 0 || x == W - 1 || y == H - 1) {  // fewer than four neighbours
              second[p] = traced[p] = 1;
              continue;
            }
            const size_t corners[4] = {p - size_t(W) - 1, p - size_t(W) + 1, p + size_t(W) - 1, p + size_t(W) + 1};
            const size_t beside[4] = {p - 1, p + 1, p - size_t(W), p + size_t(W)};
            const size_t(&q)[4] = diagonal ? corners : beside;
            const float a = alpha[q[0]];
            if (!((a == 0 || a == 1) && a == alpha[q[1]] && a == alpha[q[2]] && a == alpha[q[3]])) {
              second[p] = traced[p] = 1;
              continue;
            }
            // The three channels at once (a fourth lane of 0, unused): each
            // channel's span of display-referred values, the square roots of
            // the extremes (sqrt is monotonic), within the threshold; then
            // the mean, summed as (q0 + q1) + (q2 + q3). The same operations
            // as one channel at a time, so the same bits. A neighbour's
            // colour is loaded as two floats and one, never a four-float
            // load: its fourth float is the next pixel's, which another
            // thread may be filling in this pass.
            auto colour = [&](size_t n) {
              const __m128 rg = _mm_loadl_pi(zero, reinterpret_cast<const __m64*>(rgb + 3 * n));
              return _mm_movelh_ps(rg, _mm_load_ss(rgb + 3 * n + 2));
            };
            const __m128 c0 = colour(q[0]), c1 = colour(q[1]), c2 = colour(q[2]), c3 = colour(q[3]);
            const __m128 lo = _mm_min_ps(_mm_min_ps(c0, c1), _mm_min_ps(c2, c3));
            const __m128 hi = _mm_max_ps(_mm_max_ps(c0, c1), _mm_max_ps(c2, c3));
            const __m128 span = _mm_sub_ps(_mm_sqrt_ps(_mm_max_ps(hi, zero)), _mm_sqrt_ps(_mm_max_ps(lo, zero)));
            if ((_mm_movemask_ps(_mm_cmple_ps(span, limit)) & 7) != 7) {
              second[p] = traced[p] = 1;
              continue;
            }
            const __m128 m = _mm_mul_ps(_mm_add_ps(_mm_add_ps(c0, c1), _mm_add_ps(c2, c3)), quarter);
            alignas(16) float out[4];
            _mm_store_ps(out, m);
            rgb[3 * p] = out[0], rgb[3 * p + 1] = out[1], rgb[3 * p + 2] = out[2];
            fb.alpha[p] = a;
            if (a == 0) continue;  // AOVs hold only hits
            if (aovs & kAovDepth) mean(fb.depth, p, q, 1);
            if (aovs & kAovAlbedo) mean(fb.albedo, p, q, 3);
            if (aovs & kAovUv) mean(fb.uv, p, q, 2);
            if (aovs & kAovNormal) {
              mean(fb.normal, p, q, 3);
              Eigen::Map<Eigen::Vector3f> n(&fb.normal[3 * p]);
              n.normalize();
            }
          }
        }
      });
    });
  }

  // Shades one tile a packet of kPacket samples at a time: their camera
  // rays, then each light's shadow rays and the AO rays as packets, then the
  // sums. Each pixel's result depends only on its own samples, so tiles can
  // run in any order on any thread.
  // `spp` samples for each pixel of the tile, or only for those `only` (a
  // mask over the whole frame) marks; their results replace what fb held.
  // `centre`: the one-sample pass, at pixel centres and lights' axes: the
  // sample middleSample() of the refining pass's grid, where it has one.
  // `reuse` (a mask over the frame, or null): pixels whose `fb` holds that
  // sample (traced by the one-sample pass), which this pass then adds in
  // its place instead of tracing it again.
  void renderTile(int tile, uint32_t frame, Framebuffer& fb, uint32_t aovs, uint32_t spp, const uint8_t* only,
                  bool centre = false, const uint8_t* reuse = nullptr) {
    static thread_local FlushDenormals ftz;
    (void)ftz;
    const PinholeCamera& cam = s.camera;
    const int tilesX = (cam.width + kTile - 1) / kTile;
    const int x0 = (tile % tilesX) * kTile, y0 = (tile / tilesX) * kTile;
    const int x1 = std::min(x0 + kTile, cam.width), y1 = std::min(y0 + kTile, cam.height);
    const int w = x1 - x0;
    RTCIntersectContext ctx;
    rtcInitIntersectContext(&ctx);
    ctx.flags = RTC_INTERSECT_CONTEXT_FLAG_COHERENT;

    // Per-thread scratch, reused from tile to tile (no allocation per tile).
    struct Scratch {
      std::vector<Eigen::Vector3f> rgb, nrm, alb;
      std::vector<Eigen::Vector2f> uvs;
      std::vector<float> depth;
      std::vector<uint32_t> hits, pixelH;
      std::vector<int> pix, pixelX, pixelY;
      std::vector<Cone> cones;  // per light: the direction to it and its cone
    };
    static thread_local Scratch t;
    if (!occupied[size_t(tile)]) {
      // Nothing can be hit here: every sample sees the background, which is
      // what tracing them would give, summed as the samples would be (the
      // same bits). Without a background image every pixel's is the same,
      // worked out once.
      auto background = [&](int x, int y) {
        Eigen::Vector3f sum = Eigen::Vector3f::Zero();
        for (uint32_t k = 0; k < spp; ++k) sum += backgroundAt(x, y);
        return Eigen::Vector3f(sum / float(spp));
      };
      const bool plain = s.backgroundImage.empty();
      const Eigen::Vector3f colour = background(x0, y0);
      float* const rgb = fb.rgb.data();
      float* const alpha = fb.alpha.data();
      for (int y = y0; y < y1; ++y) {
        const size_t row = size_t(y) * size_t(cam.width);
        for (int x = x0; x < x1; ++x) {
          const size_t p = row + size_t(x);
          if (only && !only[p]) continue;
          const Eigen::Vector3f c = plain ? colour : background(x, y);
          rgb[3 * p] = c.x(), rgb[3 * p + 1] = c.y(), rgb[3 * p + 2] = c.z();
          alpha[p] = 0;
        }
      }
      return;
    }
    // The pixels to shade (tile-local indices).
    // In 4x4 blocks (8x8 under a mask, which leaves a quarter or half of
    // them): a packet of 16 camera rays is then a small square of the image
    // (a narrow frustum Embree traverses together) rather than a row 16
    // pixels wide, and their shadow rays start close together too.
    auto& pix = t.pix;
    pix.clear();
    const int th = y1 - y0;
    const int block = only ? 8 : 4;
    for (int by = 0; by < th; by += block) {
      for (int bx = 0; bx < w; bx += block) {
        for (int yy = by; yy < std::min(by + block, th); ++yy) {
          for (int xx = bx; xx < std::min(bx + block, w); ++xx) {
            if (!only || only[size_t(y0 + yy) * size_t(cam.width) + size_t(x0 + xx)]) pix.push_back(yy * w + xx);
          }
        }
      }
    }
    const int n = int(pix.size());
    if (n == 0) return;
    const size_t un = size_t(n);
    // Samples are shaded in batches of several sample indices of all the
    // tile's pixels (sample j of a batch of `count` indices is index
    // first + j % count of pixel j / count), so that a pass over a few
    // refined pixels still fills whole ray packets. A packet holds one
    // pixel's samples together (its rays are nearly the same ray, and the
    // refining pass's pixels lie scattered along edges: a packet of one
    // sample each of 16 of them traverses the BVH as 16 rays). Each packet
    // of kPacket samples is traced, shaded
    // (its shadow and AO rays traced as packets too) and summed before the
    // next: everything a sample needs stays in registers and L1. Samples are
    // summed in j order, so each pixel sums its samples in index order.
    const uint32_t perBatch = std::clamp(uint32_t(kBatchSamples / un), 1u, spp);
    t.rgb.assign(un, Eigen::Vector3f::Zero());
    t.hits.assign(un, 0);
    if (aovs != kAovNone) {  // (only summed when asked for)
      t.nrm.assign(un, Eigen::Vector3f::Zero());
      t.alb.assign(un, Eigen::Vector3f::Zero());
      t.uvs.assign(un, Eigen::Vector2f::Zero());
      t.depth.assign(un, 0.0f);
    }
    auto& rgb = t.rgb;
    auto& nrm = t.nrm;
    auto& alb = t.alb;
    auto& uvs = t.uvs;
    auto& depth = t.depth;
    auto& hits = t.hits;

    const uint32_t frameH = frameHash(s.seed, s.animatedSeed ? frame : 0u);
    auto& pixelH = t.pixelH;
    pixelH.resize(un);
    auto& pixelX = t.pixelX;
    auto& pixelY = t.pixelY;
    pixelX.resize(un);
    pixelY.resize(un);
    for (int i = 0; i < n; ++i) {
      pixelX[size_t(i)] = x0 + pix[size_t(i)] % w, pixelY[size_t(i)] = y0 + pix[size_t(i)] / w;
      pixelH[size_t(i)] = pixelHash(frameH, uint32_t(pixelX[size_t(i)]), uint32_t(pixelY[size_t(i)]));
    }
    const size_t lightCount = s.lights.size();
    auto& cones = t.cones;
    cones.clear();
    for (const DirectionalLight& light : s.lights) {
      cones.emplace_back(-light.direction.normalized(), std::cos(light.angularRadiusDegrees * float(M_PI) / 180.0f));
    }
    constexpr int P = int(kPacket);
    const uint32_t grid = pixelGrid(spp);
    // The sample at the pixel's centre: the one-sample pass's, whose index
    // is that of the middle of the refining pass's grid.
    const uint32_t mid = middleSample(centre ? uint32_t(std::max(1, s.samplesPerPixel)) : spp);
    const uint32_t base = centre && mid != kNoSample ? mid : 0;  // the one-sample pass's index
    auto framePixel = [&](int i) { return size_t(pixelY[size_t(i)]) * size_t(cam.width) + size_t(pixelX[size_t(i)]); };
    // A sample the one-sample pass traced: its colour is fb's (one sample, over 1).
    auto addReused = [&](int i) {
      const size_t p = framePixel(i);
      rgb[size_t(i)] += Eigen::Map<const Eigen::Vector3f>(&fb.rgb[3 * p]);
      hits[size_t(i)] += fb.alpha[p] > 0;
    };
    for (uint32_t first = 0; first < spp; first += perBatch) {
      const uint32_t count = std::min(perBatch, spp - first);  // sample indices in this batch
      const int m = int(un * count);                             // samples in this batch
      int nextPixel = 0;                                         // j / count and first + j % count, counted up
      uint32_t nextSample = first;
      for (int j = 0; j < m;) {
        int pixel[kPacket];
        bool axis[kPacket];  // the pixel's centre and the lights' axes (the one-sample pass's sample)
        SampleKey key[kPacket];
        Eigen::Vector3f dir[kPacket];
        alignas(64) RTCRayHit16 rh;
        alignas(64) int valid[kPacket];
        // Samples reused from the one-sample pass, in the order they come
        // among the lanes: reused[r] is added before lane reusedLane[r].
        int reused[kPacket], reusedLane[kPacket], reusedCount = 0;
        // Each lane's position in its pixel (pixelStratum's numerator and
        // divisor), then its direction, normalized, in arrays: the
        // divisions run four lanes at a time, each the same operations in
        // the same order as PinholeCamera::direction and Eigen's
        // normalized() (a sum of three as x + (y + z)).
        float jx[kPacket], jy[kPacket], cell[kPacket], bx[kPacket], by[kPacket];
        int lanes = 0;
        while (lanes < P && j < m && reusedCount < P) {
          const int i = nextPixel;
          const uint32_t si = base + nextSample;
          if (++nextSample == first + count) nextSample = first, ++nextPixel;
          ++j;
          if (si == mid && reuse && reuse[framePixel(i)]) {
            if (lanes == 0) {
              addReused(i);  // every sample before it is summed already
            } else {
              reused[reusedCount] = i, reusedLane[reusedCount++] = lanes;
            }
            continue;
          }
          const int l = lanes++;
          pixel[l] = i;
          axis[l] = centre || si == mid;
          key[l] = sampleKey(pixelH[size_t(i)], si);
          bx[l] = float(pixelX[size_t(i)]), by[l] = float(pixelY[size_t(i)]);
          if (axis[l]) {
            jx[l] = jy[l] = 0.5f, cell[l] = 1.0f;  // the pixel's centre
          } else {
            pixelStratum(key[l], si, grid, jx[l], jy[l], cell[l]);
          }
        }
        if (lanes == 0) continue;  // all of them reused
        for (int l = lanes; l < P; ++l) {  // inactive lanes: lane 0's ray, valid data Embree does not use
          jx[l] = jx[0], jy[l] = jy[0], cell[l] = cell[0], bx[l] = bx[0], by[l] = by[0];
        }
        float dxs[kPacket], dys[kPacket], dzs[kPacket];
        for (int l = 0; l < P; ++l) {
          const float x = (bx[l] + jx[l] / cell[l] - cam.cx) / cam.fx, y = (by[l] + jy[l] / cell[l] - cam.cy) / cam.fy;
          const float len = std::sqrt(x * x + (y * y + 1.0f * 1.0f));
          dxs[l] = x / len, dys[l] = y / len, dzs[l] = 1.0f / len;
        }
        for (int l = 0; l < P; ++l) {
          dir[l] = Eigen::Vector3f(dxs[l], dys[l], dzs[l]);
          valid[l] = l < lanes ? -1 : 0;
          rh.ray.org_x[l] = rh.ray.org_y[l] = rh.ray.org_z[l] = 0;
          rh.ray.dir_x[l] = dxs[l], rh.ray.dir_y[l] = dys[l], rh.ray.dir_z[l] = dzs[l];
          rh.ray.tnear[l] = 0;
          rh.ray.tfar[l] = std::numeric_limits<float>::infinity();
          rh.ray.time[l] = 0;
          rh.ray.mask[l] = 0xFFFFFFFFu;
          rh.ray.id[l] = 0;
          rh.ray.flags[l] = 0;
          rh.hit.geomID[l] = RTC_INVALID_GEOMETRY_ID;
        }
        rtcIntersect16(valid, scene, &ctx, &rh);
        tileRays += uint64_t(lanes);

        Surface surf[kPacket];
        Eigen::Vector3f color[kPacket];
        bool hit[kPacket];
        int hitCount = 0;
        for (int l = 0; l < lanes; ++l) {
          hit[l] = rh.hit.geomID[l] != RTC_INVALID_GEOMETRY_ID;
          if (!hit[l]) continue;
          ++hitCount;
          surfaceAt(rh, l, dir[l], surf[l]);
        }
        if (hitCount > 0) {
          // Ambient: the SH environment, darkened by ambient occlusion.
          Eigen::Vector3f ambient[kPacket];
          for (int l = 0; l < lanes; ++l) {
            if (hit[l]) ambient[l] = shIrradiance(s.sh, surf[l].normal);
          }
          if (s.aoSamples > 0) {
            int open[kPacket] = {};
            for (int a = 0; a < s.aoSamples; ++a) {
              Eigen::Vector3f d[kPacket];
              for (int l = 0; l < lanes; ++l) {
                if (hit[l]) {
                  d[l] = sampleCosine(surf[l].normal, sample1D(key[l], 10 + 2 * uint32_t(a)), sample1D(key[l], 11 + 2 * uint32_t(a)));
                }
              }
              uint8_t blocked[kPacket];
              occludedPacket(ctx, hit, lanes, surf, d, s.aoDistance, blocked);
              for (int l = 0; l < lanes; ++l) open[l] += hit[l] && !blocked[l];
            }
            for (int l = 0; l < lanes; ++l) {
              if (hit[l]) ambient[l] *= float(open[l]) / float(s.aoSamples);
            }
          }
          for (int l = 0; l < lanes; ++l) {
            if (hit[l]) color[l] = surf[l].albedo.cwiseProduct(ambient[l]);
          }
          // Direct light, with each light's shadow rays traced together. The
          // arithmetic runs over the packet's lanes in arrays (SIMD), each
          // lane the same operations in the same order as Eigen's scalar
          // dot() and normalized(), so the image is the same bits.
          float nx[kPacket], ny[kPacket], nz[kPacket], vx[kPacket], vy[kPacket], vz[kPacket];
          float ar[kPacket], ag[kPacket], ab[kPacket], cr[kPacket], cg[kPacket], cb[kPacket];
          // Per lane: the material's diffuse falloff (1: Lambert) and the n.h
          // below which its highlight is negligible (props: any n.h > 0).
          float sr[kPacket], sg[kPacket], sb[kPacket], cutoff[kPacket];
          const Eigen::Vector3f unused = Eigen::Vector3f::Zero();  // lanes without a hit: finite, never used
          for (int l = 0; l < P && lightCount > 0; ++l) {
            const bool on = l < lanes && hit[l];
            const Eigen::Vector3f& nn = on ? surf[l].normal : unused;
            const Eigen::Vector3f& aa = on ? surf[l].albedo : unused;
            const Eigen::Vector3f& cc = on ? color[l] : unused;
            nx[l] = nn.x(), ny[l] = nn.y(), nz[l] = nn.z();
            vx[l] = dir[l].x(), vy[l] = dir[l].y(), vz[l] = dir[l].z();
            ar[l] = aa.x(), ag[l] = aa.y(), ab[l] = aa.z();
            cr[l] = cc.x(), cg[l] = cc.y(), cb[l] = cc.z();
            const SurfaceMaterial* mat = on ? surf[l].material : &kPropMaterial;
            const Eigen::Vector3f& sc = mat->scatter;
            sr[l] = sc.x(), sg[l] = sc.y(), sb[l] = sc.z();
            cutoff[l] = mat == &kPropMaterial ? 0.0f : highlightCutoff[size_t(mat - mesh.materials.data())];
          }
          for (size_t li = 0; li < lightCount; ++li) {
            const DirectionalLight& light = s.lights[li];
            const Cone& cone = cones[li];
            const Eigen::Vector3f& toLight = cone.axis;
            const float lx = toLight.x(), ly = toLight.y(), lz = toLight.z();
            float nl[kPacket];
            for (int l = 0; l < P; ++l) nl[l] = nx[l] * lx + (ny[l] * ly + nz[l] * lz);  // Eigen sums a 3-vector as x + (y + z)
            bool facing[kPacket];
            Eigen::Vector3f d[kPacket];
            int facingCount = 0;
            for (int l = 0; l < lanes; ++l) {
              facing[l] = hit[l] && nl[l] > 0;
              if (!facing[l]) continue;
              ++facingCount;
              d[l] = toLight;
              // The first pass's shadow ray goes along the light's axis (the
              // penumbra's middle, not one noisy point of it); the refining
              // samples, where an edge shows, sample the cone.
              if (light.shadows && light.angularRadiusDegrees > 0 && !axis[l]) {
                d[l] = cone.sample(sample1D(key[l], 2 + 2 * uint32_t(li)), sample1D(key[l], 3 + 2 * uint32_t(li)));
              }
            }
            if (facingCount == 0) continue;
            uint8_t blocked[kPacket] = {};
            if (light.shadows) occludedPacket(ctx, facing, lanes, surf, d, std::numeric_limits<float>::infinity(), blocked);
            // The half vector (toLight - dir).normalized() and n.h.
            float nh[kPacket];
            for (int l = 0; l < P; ++l) {
              float hx = lx - vx[l], hy = ly - vy[l], hz = lz - vz[l];
              const float h2 = hx * hx + (hy * hy + hz * hz);
              const float len = std::sqrt(h2);
              hx = h2 > 0 ? hx / len : hx, hy = h2 > 0 ? hy / len : hy, hz = h2 > 0 ? hz / len : hz;
              nh[l] = nx[l] * hx + (ny[l] * hy + nz[l] * hz);
            }
            // The diffuse falloff per channel (n.l itself for Lambert: with
            // scatter 1, x / (1 + 0 x) is exactly x), the highlight (the
            // light's colour) and hair's lobe tinted by its albedo: an
            // energy-normalized Blinn-Phong lobe (pow only where it is not
            // negligible) or hair's two Kajiya-Kay lobes.
            float spec[kPacket], tint[kPacket], difR[kPacket], difG[kPacket], difB[kPacket];
            int lit[kPacket];
            for (int l = 0; l < P; ++l) {
              lit[l] = l < lanes && facing[l] && !blocked[l];
              spec[l] = tint[l] = 0.0f;
              const float x = nl[l];
              difR[l] = x / (sr[l] + (1 - sr[l]) * x), difG[l] = x / (sg[l] + (1 - sg[l]) * x), difB[l] = x / (sb[l] + (1 - sb[l]) * x);
            }
            for (int l = 0; l < lanes; ++l) {
              if (!lit[l] || !(nh[l] > cutoff[l] || surf[l].material->hair)) continue;
              const SurfaceMaterial* mat = surf[l].material;
              if (mat->hair) {
                hairLobes(*mat, surf[l], toLight, dir[l], spec[l], tint[l]);
                continue;
              }
              spec[l] = surf[l].gloss * mat->specular * std::pow(nh[l], mat->shininess) * (mat->shininess + 8.0f) / 8.0f;
            }
            const float lr = light.color.x(), lg = light.color.y(), lb = light.color.z();
            for (int l = 0; l < P; ++l) {
              const float sn = spec[l] * nl[l], tn = tint[l] * nl[l];
              const float tr = (ar[l] * difR[l] + (sn + tn * ar[l])) * lr, tg = (ag[l] * difG[l] + (sn + tn * ag[l])) * lg,
                          tb = (ab[l] * difB[l] + (sn + tn * ab[l])) * lb;
              cr[l] = lit[l] ? cr[l] + tr : cr[l];
              cg[l] = lit[l] ? cg[l] + tg : cg[l];
              cb[l] = lit[l] ? cb[l] + tb : cb[l];
            }
          }
          for (int l = 0; l < lanes && lightCount > 0; ++l) {
            if (hit[l]) color[l] = Eigen::Vector3f(cr[l], cg[l], cb[l]);
          }
        }
        int r = 0;
        for (int l = 0; l < lanes; ++l) {  // in sample order
          while (r < reusedCount && reusedLane[r] == l) addReused(reused[r++]);
          const size_t u = size_t(pixel[l]);
          if (!hit[l]) {
            rgb[u] += backgroundAt(pixelX[u], pixelY[u]);
            continue;
          }
          rgb[u] += color[l];
          ++hits[u];
          if (aovs == kAovNone) continue;
          depth[u] += surf[l].position.z();
          nrm[u] += surf[l].normal;
          alb[u] += surf[l].albedo;
          uvs[u] += surf[l].uv;
        }
        while (r < reusedCount) addReused(reused[r++]);
      }
    }
    for (int i = 0; i < n; ++i) {
      const size_t u = size_t(i);
      const size_t p = size_t(y0 + pix[u] / w) * size_t(cam.width) + size_t(x0 + pix[u] % w);
      Eigen::Map<Eigen::Vector3f>(&fb.rgb[3 * p]) = rgb[u] / float(spp);
      fb.alpha[p] = float(hits[u]) / float(spp);
      if (hits[u] == 0) continue;
      const float inv = 1.0f / float(hits[u]);
      if (aovs & kAovDepth) fb.depth[p] = depth[u] * inv;
      if (aovs & kAovNormal) Eigen::Map<Eigen::Vector3f>(&fb.normal[3 * p]) = nrm[u].normalized();
      if (aovs & kAovAlbedo) Eigen::Map<Eigen::Vector3f>(&fb.albedo[3 * p]) = alb[u] * inv;
      if (aovs & kAovUv) Eigen::Map<Eigen::Vector2f>(&fb.uv[2 * p]) = uvs[u] * inv;
    }
  }
};

thread_local uint64_t Renderer::Impl::tileRays = 0;

Renderer::Renderer(const RenderSettings& settings, RenderMesh head, std::vector<StaticMesh> props)
    : impl_(std::make_unique<Impl>()) {
  Impl& d = *impl_;
  d.s = settings;
  d.mesh = std::move(head);
  d.props = std::move(props);
  if (!d.mesh.gloss.empty() && d.mesh.gloss.size() != size_t(d.mesh.vertexCount)) {
    std::fprintf(stderr, "posetalk: internal error: %zu gloss values for %d vertices\n", d.mesh.gloss.size(), d.mesh.vertexCount);
    std::abort();
  }
  for (int k = 0; k < 256; ++k) d.srgbTable[k] = srgbToLinear(float(k) / 255.0f);
  for (const SurfaceMaterial& m : d.mesh.materials) {
    d.highlightCutoff.push_back(std::pow(1e-6f * 8.0f / (m.shininess + 8.0f), 1.0f / std::max(1.0f, m.shininess)));
  }
  const int threads = settings.threads > 0 ? settings.threads : int(std::max(1u, std::thread::hardware_concurrency()));
  // No more workers than cores: TBB would not give them (it keeps to one
  // worker fewer than the cores) and would say so on stderr at --threads 3 on
  // two cores. The image does not depend on the count either way.
  const unsigned cores = std::max(1u, std::thread::hardware_concurrency());
  d.arena = std::make_unique<tbb::task_arena>(int(std::min(unsigned(threads), cores)));
  const std::string config = "threads=" + std::to_string(threads);
  d.device = rtcNewDevice(config.c_str());
  if (!d.device) {
    std::fprintf(stderr, "posetalk: internal error: Embree device creation failed\n");
    std::abort();
  }
  rtcSetDeviceErrorFunction(d.device, embreeError, nullptr);
  d.scene = rtcNewScene(d.device);
  rtcSetSceneFlags(d.scene, RTC_SCENE_FLAG_DYNAMIC);
  rtcSetSceneBuildQuality(d.scene, RTC_BUILD_QUALITY_LOW);

  const size_t nv = size_t(d.mesh.vertexCount);
  size_t vertices = nv;
  d.sceneTriangles = d.mesh.triangles;
  d.propStart.push_back(uint32_t(d.headTriangles()));
  for (const StaticMesh& p : d.props) {
    for (uint32_t i : p.triangles) d.sceneTriangles.push_back(uint32_t(vertices) + i);
    vertices += p.positions.size() / 3;
    d.propStart.push_back(uint32_t(d.sceneTriangles.size() / 3));
  }
  d.positions.assign(vertices * 3 + 4, 0.0f);  // +padding: Embree reads vertices with 16-byte loads
  float* prop = d.positions.data() + nv * 3;
  for (const StaticMesh& p : d.props) prop = std::copy(p.positions.begin(), p.positions.end(), prop);
  d.normals.assign(nv * 3, 0.0f);
  d.buildAdjacency();
  d.head = rtcNewGeometry(d.device, RTC_GEOMETRY_TYPE_TRIANGLE);
  rtcSetSharedGeometryBuffer(d.head, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3, d.positions.data(), 0,
                             3 * sizeof(float), vertices);
  rtcSetSharedGeometryBuffer(d.head, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3, d.sceneTriangles.data(), 0,
                             3 * sizeof(uint32_t), d.sceneTriangles.size() / 3);
  // The topology never changes, only the vertices: refit the BVH each frame.
  rtcSetGeometryBuildQuality(d.head, RTC_BUILD_QUALITY_REFIT);
  rtcCommitGeometry(d.head);
  rtcAttachGeometry(d.scene, d.head);
  rtcReleaseGeometry(d.head);
  const PinholeCamera& cam = d.s.camera;
  d.tileCount = size_t((cam.width + kTile - 1) / kTile) * size_t((cam.height + kTile - 1) / kTile);
  d.propTiles.assign(d.tileCount, 0);
  d.arena->execute([&] {
    for (const StaticMesh& p : d.props) d.markTiles(p.positions.data(), p.positions.size() / 3, p.triangles.data(), p.triangles.size() / 3, d.propTiles);
  });
}

Renderer::~Renderer() = default;

const RenderSettings& Renderer::settings() const { return impl_->s; }
uint64_t Renderer::lastRayCount() const { return impl_->lastRays; }

void Renderer::setHead(const float* modelPositions, const Eigen::Affine3f& modelToCamera) {
  Impl& d = *impl_;
  const size_t n = size_t(d.mesh.vertexCount);
  d.arena->execute([&] {
    tbb::parallel_for(tbb::blocked_range<size_t>(0, n, 4096), [&](const tbb::blocked_range<size_t>& r) {
      for (size_t v = r.begin(); v < r.end(); ++v) {
        Eigen::Map<Eigen::Vector3f>(&d.positions[3 * v]) = modelToCamera * Eigen::Map<const Eigen::Vector3f>(&modelPositions[3 * v]);
      }
    });
    d.computeNormals();
    d.strandDirection = (modelToCamera.linear() * Eigen::Vector3f(0, -1, -0.3f)).normalized();
    rtcUpdateGeometryBuffer(d.head, RTC_BUFFER_TYPE_VERTEX, 0);
    rtcCommitGeometry(d.head);
    rtcCommitScene(d.scene);
    d.occupied = d.propTiles;
    d.markTiles(d.positions.data(), n, d.mesh.triangles.data(), d.mesh.triangles.size() / 3, d.occupied);
  });
  d.headSet = true;
}

void Renderer::render(uint32_t frame, Framebuffer& out, uint32_t aovs) {
  Impl& d = *impl_;
  if (!d.headSet) {
    std::fprintf(stderr, "posetalk: internal error: Renderer::render before setHead\n");
    std::abort();
  }
  const PinholeCamera& cam = d.s.camera;
  // The first pass writes every pixel's colour and alpha, so a frame of the
  // same size only clears its AOVs (which only hit pixels set).
  const size_t pixels = size_t(cam.width) * size_t(cam.height);
  if (out.width != cam.width || out.height != cam.height || out.aovs != aovs || out.rgb.size() != 3 * pixels ||
      out.alpha.size() != pixels) {
    out.resize(cam.width, cam.height, aovs);
  } else {
    for (std::vector<float>* v : {&out.depth, &out.normal, &out.albedo, &out.uv}) std::fill(v->begin(), v->end(), 0.0f);
  }
  const int tiles = ((cam.width + kTile - 1) / kTile) * ((cam.height + kTile - 1) / kTile);
  d.rays = 0;
  const uint32_t spp = uint32_t(std::max(1, d.s.samplesPerPixel));
  const bool adaptive = d.s.adaptiveContrast > 0 && spp > 1;
  // `work` (per tile, or null: all of them): the only tiles `only` can mark.
  auto pass = [&](uint32_t samples, const uint8_t* only, bool centre, const uint8_t* reuse = nullptr,
                  const uint8_t* work = nullptr) {
    d.arena->execute([&] {
      // Runs of four tiles, split no further: the passes after the first
      // leave most tiles with little or nothing to do, and the auto
      // partitioner's chunks then balance worse (bench_render: 1% slower).
      tbb::parallel_for(tbb::blocked_range<int>(0, tiles, 4), [&](const tbb::blocked_range<int>& r) {
        Impl::tileRays = 0;
        for (int t = r.begin(); t < r.end(); ++t) {
          if (!work || work[t]) d.renderTile(t, frame, out, aovs, samples, only, centre, reuse);
        }
        if (Impl::tileRays) d.rays.fetch_add(Impl::tileRays, std::memory_order_relaxed);
      }, tbb::simple_partitioner());
    });
  };
  if (!adaptive) {
    pass(spp, nullptr, spp == 1);  // one sample: the first pass's, alone
  } else {
    // Adaptive anti-aliasing: one sample everywhere, then all `spp` (the
    // same samples a uniform render takes) where that image has an edge.
    auto& sampled = d.sampled;
    if (d.s.interpolateContrast > 0) {
      d.firstPassMask();
      pass(1, d.traceFirst.data(), true);
      sampled = d.traceFirst;  // and fillBetween marks those it leaves to be traced
      if (d.s.interpolateLevels >= 2) {
        d.fillBetween(out, aovs, true);
        pass(1, d.traceSecond.data(), true, nullptr, d.occupied.data());  // fills stay in tiles geometry reaches
      }
      d.fillBetween(out, aovs, false);
      pass(1, d.traceSecond.data(), true, nullptr, d.occupied.data());
    } else {
      pass(1, nullptr, true);
      sampled.assign(pixels, 1);
    }
    d.refineMask(out);
    // The refining pass adds the first pass's sample where it traced one,
    // instead of tracing it again. Not with AOVs: the frame holds their
    // mean, normalized, not the sample's own values.
    const bool reuse = aovs == kAovNone && middleSample(spp) != kNoSample;
    pass(spp, d.refine.data(), false, reuse ? sampled.data() : nullptr, d.nearGeometry.data());
  }
  d.lastRays = d.rays.load();
}

double Renderer::rawIntersectRaysPerSecond(int repeats) {
  Impl& d = *impl_;
  const PinholeCamera& cam = d.s.camera;
  const int rows = cam.height;
  uint64_t count = 0;
  const auto start = std::chrono::steady_clock::now();
  for (int r = 0; r < repeats; ++r) {
    d.arena->execute([&] {
      tbb::parallel_for(tbb::blocked_range<int>(0, rows, 1), [&](const tbb::blocked_range<int>& range) {
        static thread_local FlushDenormals ftz;
        (void)ftz;
        RTCIntersectContext ctx;
        rtcInitIntersectContext(&ctx);
        for (int y = range.begin(); y < range.end(); ++y) {
          for (int x = 0; x < cam.width; ++x) {
            RTCRayHit rh{};
            rh.ray = makeRay(Eigen::Vector3f::Zero(), cam.direction(float(x) + 0.5f, float(y) + 0.5f).normalized(), 0.0f,
                             std::numeric_limits<float>::infinity());
            rh.hit.geomID = RTC_INVALID_GEOMETRY_ID;
            rtcIntersect1(d.scene, &ctx, &rh);
          }
        }
      });
    });
    count += uint64_t(cam.width) * uint64_t(cam.height);
  }
  const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return double(count) / s;
}

}  // namespace posetalk
