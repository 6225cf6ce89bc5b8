#include "renderer/renderer.h"

#include <embree3/rtcore.h>
#include <tbb/blocked_range.h>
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

// A direction around `axis` in a cone of half-angle acos(cosMax), from two uniforms.
Eigen::Vector3f sampleCone(const Eigen::Vector3f& axis, float cosMax, float u1, float u2) {
  const float cosT = 1.0f - u1 * (1.0f - cosMax);
  const float sinT = std::sqrt(std::max(0.0f, 1.0f - cosT * cosT));
  const float phi = 2.0f * float(M_PI) * u2;
  const Eigen::Vector3f t = std::abs(axis.x()) > 0.9f ? Eigen::Vector3f(0, 1, 0) : Eigen::Vector3f(1, 0, 0);
  const Eigen::Vector3f b1 = axis.cross(t).normalized(), b2 = axis.cross(b1);
  return (b1 * (std::cos(phi) * sinT) + b2 * (std::sin(phi) * sinT) + axis * cosT).normalized();
}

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

struct Renderer::Impl {
  RenderSettings s;
  RenderMesh mesh;
  std::vector<StaticMesh> props;
  RTCDevice device = nullptr;
  RTCScene scene = nullptr;
  RTCGeometry head = nullptr;
  unsigned headId = RTC_INVALID_GEOMETRY_ID;
  std::vector<unsigned> propIds;
  std::vector<float> positions;  // camera space, +1 element of padding for SSE loads
  std::vector<float> normals;    // per vertex
  std::unique_ptr<tbb::task_arena> arena;
  std::atomic<uint64_t> rays{0};
  uint64_t lastRays = 0;
  bool headSet = false;

  ~Impl() {
    if (scene) rtcReleaseScene(scene);
    if (device) rtcReleaseDevice(device);
  }

  void computeNormals() {
    const int n = mesh.vertexCount;
    std::fill(normals.begin(), normals.end(), 0.0f);
    const size_t tris = mesh.triangles.size() / 3;
    for (size_t t = 0; t < tris; ++t) {
      const uint32_t* i = &mesh.triangles[3 * t];
      Eigen::Map<const Eigen::Vector3f> a(&positions[3 * i[0]]), b(&positions[3 * i[1]]), c(&positions[3 * i[2]]);
      const Eigen::Vector3f fn = (b - a).cross(c - a);  // area-weighted
      for (int k = 0; k < 3; ++k) Eigen::Map<Eigen::Vector3f>(&normals[3 * i[k]]) += fn;
    }
    for (int v = 0; v < n; ++v) {
      Eigen::Map<Eigen::Vector3f> nv(&normals[3 * size_t(v)]);
      const float len = nv.norm();
      if (len > 0) nv /= len;
    }
  }

  Eigen::Vector3f textureLookup(float u, float v) const {
    const int w = mesh.textureWidth, h = mesh.textureHeight;
    const float x = std::clamp(u, 0.0f, 1.0f) * float(w) - 0.5f;
    const float y = (1.0f - std::clamp(v, 0.0f, 1.0f)) * float(h) - 0.5f;
    const int x0 = std::clamp(int(std::floor(x)), 0, w - 1), y0 = std::clamp(int(std::floor(y)), 0, h - 1);
    const int x1 = std::min(x0 + 1, w - 1), y1 = std::min(y0 + 1, h - 1);
    const float fx = std::clamp(x - float(x0), 0.0f, 1.0f), fy = std::clamp(y - float(y0), 0.0f, 1.0f);
    auto at = [&](int xi, int yi) {
      return Eigen::Map<const Eigen::Vector3f>(&mesh.texture[(size_t(yi) * size_t(w) + size_t(xi)) * 3]);
    };
    return (at(x0, y0) * (1 - fx) + at(x1, y0) * fx) * (1 - fy) + (at(x0, y1) * (1 - fx) + at(x1, y1) * fx) * fy;
  }

  bool occluded(RTCIntersectContext& ctx, const Eigen::Vector3f& org, const Eigen::Vector3f& dir, float tfar) {
    RTCRay r = makeRay(org, dir, kRayEpsilon, tfar);
    rtcOccluded1(scene, &ctx, &r);
    rays.fetch_add(1, std::memory_order_relaxed);
    return r.tfar < 0;  // Embree sets tfar to -inf on a hit
  }

  struct Surface {
    Eigen::Vector3f position, normal, albedo;
    Eigen::Vector2f uv{0, 0};
    const SurfaceMaterial* material = nullptr;
  };

  Surface surfaceAt(const RTCRayHit& rh, const Eigen::Vector3f& dir) const {
    static const SurfaceMaterial kPropMaterial{};
    Surface sf;
    sf.position = Eigen::Vector3f(rh.ray.org_x, rh.ray.org_y, rh.ray.org_z) + dir * rh.ray.tfar;
    if (rh.hit.geomID == headId) {
      const uint32_t* i = &mesh.triangles[3 * size_t(rh.hit.primID)];
      const float u = rh.hit.u, v = rh.hit.v, w = 1.0f - u - v;
      auto interp3 = [&](const std::vector<float>& a) {
        return (Eigen::Map<const Eigen::Vector3f>(&a[3 * i[0]]) * w + Eigen::Map<const Eigen::Vector3f>(&a[3 * i[1]]) * u +
                Eigen::Map<const Eigen::Vector3f>(&a[3 * i[2]]) * v).eval();
      };
      sf.normal = interp3(normals).normalized();
      if (!mesh.uvs.empty()) {
        auto uvAt = [&](uint32_t k) { return Eigen::Vector2f(mesh.uvs[2 * k], mesh.uvs[2 * k + 1]); };
        sf.uv = uvAt(i[0]) * w + uvAt(i[1]) * u + uvAt(i[2]) * v;
      }
      sf.material = &mesh.materials[mesh.triangleMaterial[size_t(rh.hit.primID)]];
      sf.albedo = mesh.albedo.empty() ? textureLookup(sf.uv.x(), sf.uv.y()) : interp3(mesh.albedo);
      sf.albedo = sf.albedo.cwiseProduct(sf.material->albedoScale);
    } else {
      size_t p = 0;
      while (p < propIds.size() && propIds[p] != rh.hit.geomID) ++p;
      sf.normal = Eigen::Vector3f(rh.hit.Ng_x, rh.hit.Ng_y, rh.hit.Ng_z).normalized();
      sf.albedo = props[p].albedo;
      sf.material = &kPropMaterial;
    }
    if (sf.normal.dot(dir) > 0) sf.normal = -sf.normal;  // seen from behind (mouth walls)
    return sf;
  }

  Eigen::Vector3f shade(RTCIntersectContext& ctx, const Surface& sf, const Eigen::Vector3f& dir, const SampleKey& key) {
    const Eigen::Vector3f view = -dir;
    float ao = 1.0f;
    if (s.aoSamples > 0) {
      int open = 0;
      for (int k = 0; k < s.aoSamples; ++k) {
        const Eigen::Vector3f d = sampleCosine(sf.normal, sample1D(key, 10 + 2 * uint32_t(k)), sample1D(key, 11 + 2 * uint32_t(k)));
        if (!occluded(ctx, sf.position, d, s.aoDistance)) ++open;
      }
      ao = float(open) / float(s.aoSamples);
    }
    Eigen::Vector3f color = sf.albedo.cwiseProduct(shIrradiance(s.sh, sf.normal)) * ao;
    for (size_t l = 0; l < s.lights.size(); ++l) {
      const DirectionalLight& light = s.lights[l];
      Eigen::Vector3f toLight = -light.direction.normalized();
      const float nl = sf.normal.dot(toLight);
      if (nl <= 0) continue;
      if (light.shadows) {
        Eigen::Vector3f d = toLight;
        if (light.angularRadiusDegrees > 0) {
          const float cosMax = std::cos(light.angularRadiusDegrees * float(M_PI) / 180.0f);
          d = sampleCone(toLight, cosMax, sample1D(key, 2 + 2 * uint32_t(l)), sample1D(key, 3 + 2 * uint32_t(l)));
        }
        if (occluded(ctx, sf.position, d, std::numeric_limits<float>::infinity())) continue;
      }
      const Eigen::Vector3f h = (toLight + view).normalized();
      const float spec = sf.material->specular * std::pow(std::max(0.0f, sf.normal.dot(h)), sf.material->shininess) *
                         (sf.material->shininess + 8.0f) / 8.0f;  // energy-normalized Blinn-Phong
      color += (sf.albedo * nl + Eigen::Vector3f::Constant(spec * nl)).cwiseProduct(light.color);
    }
    return color;
  }

  void renderTile(int tile, uint32_t frame, Framebuffer& fb, uint32_t aovs) {
    static thread_local FlushDenormals ftz;
    (void)ftz;
    const PinholeCamera& cam = s.camera;
    const int tilesX = (cam.width + kTile - 1) / kTile;
    const int x0 = (tile % tilesX) * kTile, y0 = (tile / tilesX) * kTile;
    const int x1 = std::min(x0 + kTile, cam.width), y1 = std::min(y0 + kTile, cam.height);
    RTCIntersectContext ctx;
    rtcInitIntersectContext(&ctx);
    const uint32_t spp = uint32_t(std::max(1, s.samplesPerPixel));
    for (int y = y0; y < y1; ++y) {
      for (int x = x0; x < x1; ++x) {
        Eigen::Vector3f rgb = Eigen::Vector3f::Zero(), nrm = Eigen::Vector3f::Zero(), alb = Eigen::Vector3f::Zero();
        Eigen::Vector2f uv = Eigen::Vector2f::Zero();
        float z = 0;
        uint32_t hits = 0;
        for (uint32_t si = 0; si < spp; ++si) {
          SampleKey key{uint32_t(x), uint32_t(y), si, frame, s.seed};
          float dx, dy;
          pixelOffset(key, spp, dx, dy);
          const Eigen::Vector3f dir = cam.direction(float(x) + dx, float(y) + dy).normalized();
          RTCRayHit rh{};
          rh.ray = makeRay(Eigen::Vector3f::Zero(), dir, 0.0f, std::numeric_limits<float>::infinity());
          rh.hit.geomID = RTC_INVALID_GEOMETRY_ID;
          rtcIntersect1(scene, &ctx, &rh);
          rays.fetch_add(1, std::memory_order_relaxed);
          if (rh.hit.geomID == RTC_INVALID_GEOMETRY_ID) {
            rgb += s.background;
            continue;
          }
          const Surface sf = surfaceAt(rh, dir);
          rgb += shade(ctx, sf, dir, key);
          ++hits;
          z += sf.position.z();
          nrm += sf.normal;
          alb += sf.albedo;
          uv += sf.uv;
        }
        const size_t p = size_t(y) * size_t(cam.width) + size_t(x);
        Eigen::Map<Eigen::Vector3f>(&fb.rgb[3 * p]) = rgb / float(spp);
        fb.alpha[p] = float(hits) / float(spp);
        if (hits == 0) continue;
        const float inv = 1.0f / float(hits);
        if (aovs & kAovDepth) fb.depth[p] = z * inv;
        if (aovs & kAovNormal) Eigen::Map<Eigen::Vector3f>(&fb.normal[3 * p]) = nrm.normalized();
        if (aovs & kAovAlbedo) Eigen::Map<Eigen::Vector3f>(&fb.albedo[3 * p]) = alb * inv;
        if (aovs & kAovUv) Eigen::Map<Eigen::Vector2f>(&fb.uv[2 * p]) = uv * inv;
      }
    }
  }
};

Renderer::Renderer(const RenderSettings& settings, RenderMesh head, std::vector<StaticMesh> props)
    : impl_(std::make_unique<Impl>()) {
  Impl& d = *impl_;
  d.s = settings;
  d.mesh = std::move(head);
  d.props = std::move(props);
  const int threads = settings.threads > 0 ? settings.threads : int(std::max(1u, std::thread::hardware_concurrency()));
  d.arena = std::make_unique<tbb::task_arena>(threads);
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
  d.positions.assign(nv * 3 + 4, 0.0f);  // +padding: Embree reads vertices with 16-byte loads
  d.normals.assign(nv * 3, 0.0f);
  d.head = rtcNewGeometry(d.device, RTC_GEOMETRY_TYPE_TRIANGLE);
  rtcSetSharedGeometryBuffer(d.head, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3, d.positions.data(), 0,
                             3 * sizeof(float), nv);
  rtcSetSharedGeometryBuffer(d.head, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3, d.mesh.triangles.data(), 0,
                             3 * sizeof(uint32_t), d.mesh.triangles.size() / 3);
  // The topology never changes, only the vertices: refit the BVH each frame.
  rtcSetGeometryBuildQuality(d.head, RTC_BUILD_QUALITY_REFIT);
  rtcCommitGeometry(d.head);
  d.headId = rtcAttachGeometry(d.scene, d.head);
  rtcReleaseGeometry(d.head);
  for (StaticMesh& p : d.props) {
    RTCGeometry g = rtcNewGeometry(d.device, RTC_GEOMETRY_TYPE_TRIANGLE);
    p.positions.resize(p.positions.size() + 4, 0.0f);  // padding, as above
    rtcSetSharedGeometryBuffer(g, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3, p.positions.data(), 0,
                               3 * sizeof(float), (p.positions.size() - 4) / 3);
    rtcSetSharedGeometryBuffer(g, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3, p.triangles.data(), 0,
                               3 * sizeof(uint32_t), p.triangles.size() / 3);
    rtcCommitGeometry(g);
    d.propIds.push_back(rtcAttachGeometry(d.scene, g));
    rtcReleaseGeometry(g);
  }
}

Renderer::~Renderer() = default;

const RenderSettings& Renderer::settings() const { return impl_->s; }
uint64_t Renderer::lastRayCount() const { return impl_->lastRays; }

void Renderer::setHead(const float* modelPositions, const Eigen::Affine3f& modelToCamera) {
  Impl& d = *impl_;
  const int n = d.mesh.vertexCount;
  for (int v = 0; v < n; ++v) {
    Eigen::Map<Eigen::Vector3f>(&d.positions[3 * size_t(v)]) =
        modelToCamera * Eigen::Map<const Eigen::Vector3f>(&modelPositions[3 * size_t(v)]);
  }
  d.computeNormals();
  rtcUpdateGeometryBuffer(d.head, RTC_BUFFER_TYPE_VERTEX, 0);
  rtcCommitGeometry(d.head);
  d.arena->execute([&] { rtcCommitScene(d.scene); });
  d.headSet = true;
}

void Renderer::render(uint32_t frame, Framebuffer& out, uint32_t aovs) {
  Impl& d = *impl_;
  if (!d.headSet) {
    std::fprintf(stderr, "posetalk: internal error: Renderer::render before setHead\n");
    std::abort();
  }
  const PinholeCamera& cam = d.s.camera;
  out.resize(cam.width, cam.height, aovs);
  const int tiles = ((cam.width + kTile - 1) / kTile) * ((cam.height + kTile - 1) / kTile);
  d.rays = 0;
  d.arena->execute([&] {
    tbb::parallel_for(tbb::blocked_range<int>(0, tiles, 1), [&](const tbb::blocked_range<int>& r) {
      for (int t = r.begin(); t < r.end(); ++t) d.renderTile(t, frame, out, aovs);
    });
  });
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
