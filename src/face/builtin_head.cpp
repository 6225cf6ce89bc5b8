#include "src/face/builtin_head.h"

#include <tbb/parallel_for.h>

#include <Eigen/Geometry>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <functional>
#include <vector>

#include "src/core/error.h"

namespace posetalk {
namespace {

using V3 = Eigen::Vector3f;

// ---- The shape: a signed distance (mm) to the skin, negative inside. ----

float smin(float a, float b, float k) {  // a smooth union of blend width k
  const float h = std::max(k - std::abs(a - b), 0.0f) / k;
  return std::min(a, b) - h * h * k * 0.25f;
}
float smax(float a, float b, float k) { return -smin(-a, -b, k); }

float ellipsoid(const V3& p, const V3& c, const V3& r) {  // a bound-preserving approximation
  const V3 q = (p - c).cwiseQuotient(r);
  const float k0 = q.norm(), k1 = (p - c).cwiseQuotient(r.cwiseProduct(r)).norm();
  return k1 > 0 ? k0 * (k0 - 1.0f) / k1 : -r.minCoeff();
}

float capsule(const V3& p, const V3& a, const V3& b, float ra, float rb) {
  const V3 ab = b - a;
  const float h = std::clamp((p - a).dot(ab) / ab.squaredNorm(), 0.0f, 1.0f);
  return (p - a - ab * h).norm() - (ra + (rb - ra) * h);
}

V3 mirrorX(V3 p) { return {std::abs(p.x()), p.y(), p.z()}; }

float smoothstep(float a, float b, float x) {
  const float t = std::clamp((x - a) / (b - a), 0.0f, 1.0f);
  return t * t * (3 - 2 * t);
}
float gauss(const V3& p, const V3& c, const V3& sigma) {
  const V3 q = (p - c).cwiseQuotient(sigma);
  return std::exp(-0.5f * q.squaredNorm());
}

// Where the hair grows: its line about 65 mm above the nasion at the front
// (an adult's forehead), lower at the temples, down to the sideburns in
// front of the ears; the back down to the nape; not the ears.
const V3 kEarCentre(74, 0, -8);
float hairlineAt(const V3& p) {
  const float around = std::atan2(std::abs(p.x()), p.z()) * 180 / float(M_PI);  // 0 ahead, 90 at the ears
  return 86 - 30 * smoothstep(25, 70, around) - 30 * smoothstep(70, 95, around);
}
// 0 where the skin is bare .. 1 in the hair, ramping over `ramp` mm above the
// hairline; `inset` mm moves every edge further into the hair.
float hairCover(const V3& p, float hairline, float ramp, float inset = 0) {
  float hair = smoothstep(hairline - 4 + inset, hairline + ramp + inset, p.y());
  // The back, down to the nape; its edge behind the ears slants back as it goes down.
  const float back = -28 - 0.6f * std::max(0.0f, -5 - p.y()) - inset;
  hair = std::max(hair, smoothstep(back, back - 16, p.z()) * smoothstep(-55 + inset, -55 + ramp + 8 + inset, p.y()));
  return hair * (1 - smoothstep(0.3f, 0.6f, gauss(mirrorX(p), kEarCentre, {12, 32, 20})));
}

// The ears are meshes of their own: a height field over the ear's plane
// (the skin's grid, one ray per point from the head's centre, cannot show a
// rim that stands out of the head). The left ear's frame (x > 0): its plane
// faces out and a little forward (the back edge stands 6 mm out, the front
// is tucked into the head), y up, z forward along it; w is the height out of
// it. About 62 mm long and 32 wide (Farkas's ear length, 62 / 59 mm), from
// the brows' height to the nose's base.
constexpr float kEarHalfLength = 31, kEarHalfWidth = 16;
constexpr float kEarFlare = 0.35f;  // radians
const V3 kEarOrigin(69, 1, -10);
V3 earPoint(float y, float z, float w) {  // the left ear's frame -> model space
  const float c = std::cos(kEarFlare), sn = std::sin(kEarFlare);
  return kEarOrigin + V3(c, 0, sn) * w + V3(0, 1, 0) * y + V3(-sn, 0, c) * z;
}
// The lateral surface's height: a plate thinning to its edge, the helix's
// rolled rim round the top and the back, the antihelix inside it, the
// concha's bowl in front, the lobe below; past the outline it drops into the
// head, so the mesh's border is hidden.
float earHeight(float y, float z) {
  const float r = std::hypot(y / kEarHalfLength, (z + 1) / kEarHalfWidth);
  const float topAndBack = std::max(smoothstep(-8, 6, y), smoothstep(5, -3, z));
  float w = 3.0f + 2.0f * (1 - std::min(r, 1.0f));
  w += 3.5f * std::exp(-((r - 0.86f) / 0.08f) * ((r - 0.86f) / 0.08f)) * topAndBack;          // helix
  w += 1.5f * std::exp(-((r - 0.58f) / 0.09f) * ((r - 0.58f) / 0.09f)) * smoothstep(-14, -4, y) * smoothstep(6, -2, z);  // antihelix
  w -= 3.5f * std::exp(-0.5f * (((y + 4) / 8) * ((y + 4) / 8) + ((z - 2) / 5.5f) * ((z - 2) / 5.5f)));          // concha
  w += 1.5f * std::exp(-0.5f * (((y + 24) / 5) * ((y + 24) / 5) + (z / 6) * (z / 6)));       // lobe
  return w - 35.0f * smoothstep(0.97f, 1.15f, r);
}

// The shape's numbers below with two decimals were fitted (2026-12-24):
// Gauss-Newton steps on where dlib's 68 landmarks fall in a frontal render,
// towards the ICT-FaceKit neutral's rendered alike, with the adult norms'
// bands (docs/look-development.md) as constraints; the round ones are as
// first modelled. docs/look-development.md says how and what it reached.
constexpr float kEyeRadius = 12.0f;
// The lips meet along this height at the front; the mouth is this wide.
constexpr float kMouthY = -51.58f;
constexpr float kMouthHalfWidth = 28.99f;

// The lips: deep ellipsoids on the dental arch, their corners meeting the
// face; where they stand out of it is the vermilion (skinColour reds it).
// They nearly meet at the stomion (0.9 mm apart there: the mouth's line),
// and their line falls 1.1 mm towards the corners (a neutral mouth's
// corners sit a little below its middle).
constexpr float kUpperLipY = kMouthY + 3.02f, kLowerLipY = kMouthY - 2.09f;
float lipDrop(const V3& p) { return 1.11f * std::min(1.0f, (p.x() / kMouthHalfWidth) * (p.x() / kMouthHalfWidth)); }
float upperLip(const V3& p) { return ellipsoid(p + V3(0, lipDrop(p), 0), {0, kUpperLipY, 74.02f}, {kMouthHalfWidth + 1, 2.3f, 18.98f}); }
float lowerLip(const V3& p) { return ellipsoid(p + V3(0, lipDrop(p), 0), {0, kLowerLipY, 73.76f}, {kMouthHalfWidth - 1, 1.95f, 16.24f}); }

// The brows' line: its height (mm) at a distance ax from the midline.
float browY(float ax) {
  return 29.66f + 3.5f * std::sin(std::clamp((ax - 12) / 38, 0.0f, 1.0f) * float(M_PI)) - 0.06f * std::max(0.0f, ax - 40);
}

// The skin as a smooth union of simple solids (mm: x to the subject's left,
// y up, z forward; the pupils at y = 13.3). The proportions follow adult norms
// (docs/look-development.md cites them): the stomion 65 mm below the pupils
// and the chin's underside 54 mm below that, a face that narrows from
// the zygomas (midface) to the jaw's angles and the chin, and a neck that
// leans forward, narrower than the jaw, so the jaw's line casts a shadow
// (a landmark detector finds a turned face by that line).
float skinWithoutFissures(const V3& p) {
  const V3 s = mirrorX(p);
  // The cranium, and over it the hair where it grows: a shell 9 mm thick on
  // the crown, 5 at the sides and the back, thinning to nothing at its line.
  const float hair = (5 + 4 * smoothstep(20, 100, p.y())) * hairCover(p, hairlineAt(p), 22);
  float d = ellipsoid(p, {0, 28, -8}, {71.05f, 96, 96}) - hair;
  d = smin(d, ellipsoid(p, {0, -13, 26}, {66.85f, 43.8f, 60}), 24);                                 // midface, cheeks to the zygomas
  d = smin(d, ellipsoid(p, {0, -56.37f, 31.47f}, {60.03f, 45.76f, 50}), 22);                                 // lower face
  d = smin(d, capsule(s, {46.31f, -70.6f, 0}, {19.97f, -97, 54}, 8, 9), 16);                          // the mandible's lower edge
  d = smin(d, ellipsoid(p, {0, -93.29f, 65.11f}, {21.64f, 12.25f, 21.04f}), 12);                                 // chin
  d = smin(d, ellipsoid(s, {46.17f, -9.62f, 46}, {20.39f, 17, 22}), 18);                                 // cheekbones
  d = smin(d, ellipsoid(p, {0, 33.39f, 71.64f}, {54, 10.86f, 20}), 14);                                  // brow ridge
  d = smin(d, capsule(p, {0, 25.74f, 80}, {0, -15.62f, 104}, 7.0f, 10.5f), 7);                      // nose bridge to tip
  d = smin(d, ellipsoid(s, {12, -22.09f, 90}, {9, 7.5f, 9}), 5);                                // nostril wings
  // The muzzle, the teeth's arch under the lips: it brings the philtrum and
  // the skin under the lower lip forward to the lips, which would otherwise
  // stand 15 mm out of the lower face like a shelf.
  d = smin(d, ellipsoid(p, {0, kMouthY + 0.87f, 55.09f}, {28.81f, 22.16f, 33}), 10);
  // The lips' union is smooth too: a sharp min() had a crease where the two
  // are equally near, and the blend with the face carried it out past the
  // corners as a line across each cheek.
  d = smin(d, smin(upperLip(p), lowerLip(p), 1.0f), 5.19f);
  d = smin(d, capsule(p, {0, -70, -8}, {0, -235, -48}, 43, 56), 18);                         // neck, leaning forward
  // The brows' hair stands 0.7 mm off the skin, soft-edged past the painted strokes.
  const float ax = s.x();
  return d - 0.7f * smoothstep(4.5f, 1.0f, std::abs(p.y() - browY(ax))) * smoothstep(9, 15, ax) * smoothstep(55, 47, ax) * smoothstep(50, 65, p.z());
}

// Where the left eyeball sits: its front 1.5 mm behind where the skin would
// be without the eyes, so the lids can wrap it and close over it.
V3 eyeCentreAt() {
  float z = 150;
  const V3 xy(31.54f, 13.25f, 0);
  for (int i = 0; i < 2000 && skinWithoutFissures(V3(xy.x(), xy.y(), z)) > 0; ++i) z -= 0.1f;
  return {xy.x(), xy.y(), z - 1.5f - kEyeRadius};
}
const V3 kEyeCentre = eyeCentreAt();

// The palpebral fissure, the opening between the lids, as a signed distance
// (mm, negative inside) in the face's plane: about 30 mm from the inner corner
// to the outer (Farkas's ex-en, 31 mm), the outer corner 1.5 mm higher, and
// the lids' margins 4.5 mm above and 5.5 mm below the pupil's centre (the
// margin-reflex distances), so the upper lid covers the iris's top.
float fissure(const V3& s) {
  const float halfWidth = 15.0f, centreX = kEyeCentre.x() - 1.0f;
  const float dx = s.x() - centreX, dy = s.y() - (kEyeCentre.y() + 0.05f * dx);
  const float t = std::max(0.0f, 1.0f - (dx / halfWidth) * (dx / halfWidth));
  const float lid = dy > 0 ? 4.5f * std::pow(t, 0.6f) : 5.5f * std::pow(t, 0.6f);
  return std::max(std::abs(dy) - lid, std::abs(dx) - halfWidth);
}

float skin(const V3& p) {
  const V3 s = mirrorX(p);
  // The lids wrap the eyeball: near it the skin is at least 1.8 mm over it.
  const float eyeball = (s - kEyeCentre).norm() - kEyeRadius;
  float d = smin(skinWithoutFissures(p), eyeball - 1.8f, 4);
  // Inside the fissure the skin is cut back to just inside the eyeball, so
  // the eyeball shows there and the lids' margins have a thickness.
  const float cut = std::max({fissure(s), -(eyeball + 0.8f), kEyeCentre.z() + 6.0f - s.z()});
  return smax(d, -cut, 0.8f);
}

// The outermost surface point along a ray from `from` in direction `dir`.
V3 projectToSurface(const std::function<float(const V3&)>& sdf, const V3& from, const V3& dir) {
  float t = 360.0f;  // start outside the head and march in
  for (int i = 0; i < 400 && t > 0; ++i) {
    const float d = sdf(from + dir * t);
    if (d < 0.01f) break;
    t -= std::max(d * 0.6f, 0.05f);
  }
  float lo = std::max(t - 0.2f, 0.0f), hi = t + 0.6f;  // refine the crossing by bisection
  for (int i = 0; i < 30; ++i) {
    const float mid = 0.5f * (lo + hi);
    (sdf(from + dir * mid) < 0 ? lo : hi) = mid;
  }
  return from + dir * (0.5f * (lo + hi));
}

// ---- Deterministic noise for the texture. ----

uint32_t hash2(int x, int y, uint32_t seed) {
  uint32_t h = uint32_t(x) * 0x8da6b343u ^ uint32_t(y) * 0xd8163841u ^ seed * 0xcb1ab31fu;
  h ^= h >> 15;
  h *= 0x2c1b3c6du;
  h ^= h >> 12;
  h *= 0x297a2d39u;
  return h ^ (h >> 15);
}
float valueNoise(float x, float y, uint32_t seed) {
  const int xi = int(std::floor(x)), yi = int(std::floor(y));
  const float fx = x - float(xi), fy = y - float(yi);
  auto r = [&](int a, int b) { return float(hash2(a, b, seed) >> 8) / 16777216.0f; };
  const float sx = fx * fx * (3 - 2 * fx), sy = fy * fy * (3 - 2 * fy);
  return (r(xi, yi) * (1 - sx) + r(xi + 1, yi) * sx) * (1 - sy) + (r(xi, yi + 1) * (1 - sx) + r(xi + 1, yi + 1) * sx) * sy;
}
// 1 between the mouth corners, 0 beyond them: where the lips may part.
float mouthOpening(const V3& p) {
  return smoothstep(kMouthHalfWidth + 1, kMouthHalfWidth - 4, std::abs(p.x())) * smoothstep(40, 60, p.z());
}

// ---- The mesh layout. ----

constexpr int kRows = 150;     // latitude rows of the skin grid
constexpr int kColumns = 180;  // longitude columns (+1 seam column for UVs)
constexpr int kPocketRows = 10;
constexpr int kEyeRings = 18, kEyeSegments = 28;
const V3 kStarCentre(0, -15, 5);  // every skin point is seen from here along one ray

enum class Part : uint8_t { kSkinUpper, kSkinLower, kPocket, kEyeLeft, kEyeRight, kEar, kLash };

struct Layout {
  std::vector<V3> rest;
  std::vector<float> uv;
  std::vector<Part> part;
  std::vector<float> pocketFraction;  // 0 at the upper lip .. 1 at the lower lip
  std::vector<int> upperOf, lowerOf;  // pocket vertex -> its column's lip vertices; lash vertex -> its root's skin vertex
  std::vector<uint32_t> tris;
  std::vector<FaceMaterial> materials;
  // The skin grid as made: its rows' angles from the top and its points,
  // row by row (kColumns + 1 each), for painting the texture.
  std::vector<float> theta;
  std::vector<V3> skinPoints;
};

// Rows and columns are densest ahead and at the equator, across the face
// (a row is 0.6 degrees at the equator and 0.9, about 1.4 mm, at the eyes),
// sparsest at the crown and below the neck.
float thetaAt(float t) { return float(M_PI) * (t + 0.5f * std::sin(2 * float(M_PI) * t) / (2 * float(M_PI))); }
float phiAt(float u) { return 2 * float(M_PI) * (u - 0.5f) - 0.5f * std::sin(2 * float(M_PI) * (u - 0.5f)); }
V3 direction(float theta, float phi) {
  return {std::sin(theta) * std::sin(phi), std::cos(theta), std::sin(theta) * std::cos(phi)};
}

// UV charts: the skin grid takes v in [0.3, 1]; the mouth pocket v in [0.2, 0.3);
// the eyes a disc in the square [0, 0.2)^2; the ears v in [0, 0.2], the left
// u in [0.2, 0.6], the right u in [0.6, 1] (their charts' last rows and
// columns lie in the rim buried in the head, so sharing an edge is unseen).
constexpr float kSkinV0 = 0.3f, kPocketV0 = 0.2f;
constexpr int kEarRows = 44, kEarColumns = 24;
// A point of an ear's chart in its frame: y, z over the outline's box and a bit past it.
float earY(float fraction) { return 1.15f * kEarHalfLength * (2 * fraction - 1); }
float earZ(float fraction) { return -1 + 1.15f * kEarHalfWidth * (2 * fraction - 1); }

// The upper lashes: per eye kLashes tapered blades rooted along the upper
// lid's margin, pointing forward and curling up (longest, about 9.5 mm, over
// the iris's outer half; adults' upper lashes are 8-12 mm). Blades with gaps
// between them, not one sheet: a sheet reads as a band of mascara. Each
// vertex remembers its root's nearest skin vertex and moves with it (the lid
// carries its lashes when it blinks).
constexpr int kLashes = 18, kLashSegments = 4;
template <typename Add>
void addLashes(Layout& L, Add& add) {
  for (int side = 0; side < 2; ++side) {
    const float sx = side == 0 ? 1.0f : -1.0f;
    for (int k = 0; k < kLashes; ++k) {
      const float f = (float(k) + 0.5f) / kLashes;  // 0 at the inner corner .. 1 at the outer
      const float dx = -12.0f + 26.0f * f;
      const float t = std::max(0.0f, 1.0f - (dx / 15.0f) * (dx / 15.0f));
      const float marginY = kEyeCentre.y() + 0.05f * dx + 4.5f * std::pow(t, 0.6f);
      const float x = kEyeCentre.x() - 1.0f + dx;
      // On the lid just above the margin, 0.3 mm into the skin.
      const V3 root = projectToSurface(skin, V3(x, marginY + 0.6f, 0), V3(0, 0, 1)) - V3(0, 0, 0.3f);
      const V3 rootHere(sx * root.x(), root.y(), root.z());
      int nearest = -1;
      float best = 1e9f;
      for (size_t i = 0; i < L.rest.size(); ++i) {
        if (L.part[i] != Part::kSkinUpper) continue;
        const float d = (L.rest[i] - rootHere).squaredNorm();
        if (d < best) best = d, nearest = int(i);
      }
      const float jitter = 0.88f + 0.24f * float(hash2(k, side, 11) >> 8) / 16777216.0f;
      const float length = (6.0f + 3.5f * std::sin(float(M_PI) * std::min(1.0f, 1.15f * f))) * jitter;
      const V3 across = V3(1, 0.05f, 0).normalized();
      const float splay = 0.35f * (f - 0.45f);  // outward at the outer corner, inward at the inner
      V3 p = root;  // in the left eye's frame; the right eye's lashes are its mirror image
      const int first = int(L.rest.size());
      for (int i = 0; i <= kLashSegments; ++i) {
        const float s = float(i) / kLashSegments;
        const float halfWidth = 0.45f * (1 - s);
        // Two vertices across the blade, one at its tip.
        for (const V3& v : i < kLashSegments ? std::vector<V3>{p - across * halfWidth, p + across * halfWidth} : std::vector<V3>{p}) {
          const int id = add(V3(v.x() * sx, v.y(), v.z()), 0.01f, 0.01f, Part::kLash);
          L.upperOf[size_t(id)] = nearest;
        }
        // The next segment: from 20 degrees above forward at the root to 75 at the tip.
        const float up = (20.0f + 55.0f * (s + 0.5f / kLashSegments)) * float(M_PI) / 180;
        p += V3(splay, std::sin(up), std::cos(up)).normalized() * (length / kLashSegments);
      }
      for (int i = 0; i < kLashSegments; ++i) {
        const uint32_t a = uint32_t(first + 2 * i), b = a + 1, c = a + 2, d = a + 3;
        if (i + 1 < kLashSegments) {
          L.tris.insert(L.tris.end(), {a, c, d, a, d, b});
          L.materials.insert(L.materials.end(), {FaceMaterial::kLash, FaceMaterial::kLash});
        } else {
          L.tris.insert(L.tris.end(), {a, c, b});  // c: the tip
          L.materials.push_back(FaceMaterial::kLash);
        }
      }
    }
  }
}

Layout buildLayout() {
  Layout L;
  auto add = [&](const V3& p, float u, float v, Part part) {
    L.rest.push_back(p);
    L.uv.insert(L.uv.end(), {u, v});
    L.part.push_back(part);
    L.pocketFraction.push_back(0);
    L.upperOf.push_back(-1);
    L.lowerOf.push_back(-1);
    return int(L.rest.size() - 1);
  };
  // Rows in theta; the row nearest the lips' meeting line is moved onto it.
  std::vector<float> theta(kRows + 1);
  for (int i = 0; i <= kRows; ++i) theta[size_t(i)] = thetaAt(float(i) / kRows);
  const V3 mouthFront = projectToSurface(skin, kStarCentre, (V3(0, kMouthY, 90) - kStarCentre).normalized());
  const float thetaMouth = std::acos((mouthFront - kStarCentre).normalized().y());
  int mouthRow = 1;
  for (int i = 1; i < kRows; ++i) {
    if (std::abs(theta[size_t(i)] - thetaMouth) < std::abs(theta[size_t(mouthRow)] - thetaMouth)) mouthRow = i;
  }
  theta[size_t(mouthRow)] = thetaMouth;

  // The skin's points, row by row: each found on its own (in parallel), so
  // the same bits on any number of threads.
  std::vector<V3> skinPoints(size_t(kRows + 1) * size_t(kColumns + 1), V3::Zero());  // rows 0 and kRows: the poles, unused
  tbb::parallel_for(size_t(kColumns + 1), skinPoints.size() - size_t(kColumns + 1), [&](size_t k) {
    const size_t row = k / size_t(kColumns + 1), j = k % size_t(kColumns + 1);
    skinPoints[k] = projectToSurface(skin, kStarCentre, direction(theta[row], phiAt(float(j) / kColumns)));
  });
  L.theta = theta;
  L.skinPoints = skinPoints;
  auto ringAt = [&](int row, Part part) {
    std::vector<int> ring;
    const float v = kSkinV0 + (1 - kSkinV0) * (1 - theta[size_t(row)] / float(M_PI));
    for (int j = 0; j <= kColumns; ++j) {
      const float u = float(j) / kColumns;
      ring.push_back(add(skinPoints[size_t(row) * size_t(kColumns + 1) + size_t(j)], u, v, part));
    }
    return ring;
  };
  std::vector<std::vector<int>> rings;
  for (int i = 1; i <= mouthRow; ++i) rings.push_back(ringAt(i, Part::kSkinUpper));
  const std::vector<int> upperLip = rings.back();
  // The pocket: rows that dive behind the lips (teeth, then the mouth) and
  // come back; at rest they are hidden, when the lips part they show.
  std::vector<std::vector<int>> pocket;
  const V3 mouthBack(0, kMouthY, 20);
  for (int k = 1; k <= kPocketRows; ++k) {
    const float f = float(k) / (kPocketRows + 1);
    std::vector<int> ring;
    for (int j = 0; j <= kColumns; ++j) {
      const V3 lip = L.rest[size_t(upperLip[size_t(j)])];
      const float open = mouthOpening(lip);
      const float depth = 30.0f * std::pow(std::sin(float(M_PI) * f), 0.6f) * open;
      const V3 p = lip + (mouthBack - lip).normalized() * depth;
      const int id = add(p, float(j) / kColumns, kPocketV0 + 0.1f * f, Part::kPocket);
      L.pocketFraction[size_t(id)] = f;
      L.upperOf[size_t(id)] = upperLip[size_t(j)];
      ring.push_back(id);
    }
    rings.push_back(ring);
    pocket.push_back(ring);
  }
  // The lower lip's line: its own vertices where the lips can part; beyond
  // the corners the upper lip's line itself, so the skin there is one
  // surface (with a copy, each side's normals were one-sided and the seam
  // showed as a crack across the cheeks).
  std::vector<int> lowerLip;
  for (int j = 0; j <= kColumns; ++j) {
    const int u = upperLip[size_t(j)];
    if (mouthOpening(L.rest[size_t(u)]) == 0) {
      lowerLip.push_back(u);
      continue;
    }
    lowerLip.push_back(add(L.rest[size_t(u)], L.uv[2 * size_t(u)], L.uv[2 * size_t(u) + 1], Part::kSkinLower));
    L.upperOf[size_t(lowerLip.back())] = u;
  }
  for (auto& ring : pocket) {
    for (size_t j = 0; j < ring.size(); ++j) L.lowerOf[size_t(ring[j])] = lowerLip[j];
  }
  rings.push_back(lowerLip);
  for (int i = mouthRow + 1; i < kRows; ++i) rings.push_back(ringAt(i, Part::kSkinLower));

  const int top = add(projectToSurface(skin, kStarCentre, {0, 1, 0}), 0.5f, 1.0f, Part::kSkinUpper);
  const int bottom = add(projectToSurface(skin, kStarCentre, {0, -1, 0}), 0.5f, kSkinV0, Part::kSkinLower);

  auto material = [&](int a, int b, int c) {
    const int ids[3] = {a, b, c};
    float f = 0;
    bool inPocket = false;
    for (int id : ids) {
      if (L.part[size_t(id)] == Part::kPocket) {
        inPocket = true;
        f = std::max(f, L.pocketFraction[size_t(id)]);
      }
    }
    if (!inPocket) {
      // Hair where it surely grows: past the texture's ragged hairline.
      const V3 centre = (L.rest[size_t(a)] + L.rest[size_t(b)] + L.rest[size_t(c)]) / 3;
      return hairCover(centre, hairlineAt(centre), 4, 6) > 0.5f ? FaceMaterial::kHair : FaceMaterial::kSkin;
    }
    return (f > 0.1f && f < 0.35f) || (f > 0.72f && f < 0.92f) ? FaceMaterial::kTeeth : FaceMaterial::kMouthInterior;
  };
  auto tri = [&](int a, int b, int c) {
    L.tris.insert(L.tris.end(), {uint32_t(a), uint32_t(b), uint32_t(c)});
    L.materials.push_back(material(a, b, c));
  };
  for (int j = 0; j < kColumns; ++j) tri(top, rings[0][size_t(j)], rings[0][size_t(j + 1)]);
  for (size_t r = 0; r + 1 < rings.size(); ++r) {
    for (size_t j = 0; j < size_t(kColumns); ++j) {
      const int a = rings[r][j], b = rings[r][j + 1], c = rings[r + 1][j], d = rings[r + 1][j + 1];
      tri(a, c, d);
      tri(a, d, b);
    }
  }
  for (int j = 0; j < kColumns; ++j) tri(bottom, rings.back()[size_t(j + 1)], rings.back()[size_t(j)]);

  // The eyeballs: spheres looking down +z, the iris around the front pole.
  for (int side = 0; side < 2; ++side) {
    const V3 c(side == 0 ? kEyeCentre.x() : -kEyeCentre.x(), kEyeCentre.y(), kEyeCentre.z());
    const Part part = side == 0 ? Part::kEyeLeft : Part::kEyeRight;
    const int first = int(L.rest.size());
    for (int i = 0; i <= kEyeRings; ++i) {
      const float a = float(M_PI) * float(i) / kEyeRings;  // angle from the front pole
      for (int j = 0; j < kEyeSegments; ++j) {
        const float az = 2 * float(M_PI) * float(j) / kEyeSegments;
        const V3 n(std::sin(a) * std::cos(az), std::sin(a) * std::sin(az), std::cos(a));
        const float r = 0.095f * a / float(M_PI);
        add(c + n * kEyeRadius, 0.1f + r * std::cos(az), 0.1f + r * std::sin(az), part);
      }
    }
    for (int i = 0; i < kEyeRings; ++i) {
      for (int j = 0; j < kEyeSegments; ++j) {
        const int a = first + i * kEyeSegments + j, b = first + i * kEyeSegments + (j + 1) % kEyeSegments;
        const int cc = a + kEyeSegments, d = b + kEyeSegments;
        const FaceMaterial m = i < 3 ? FaceMaterial::kIris : FaceMaterial::kSclera;  // the iris: 30 degrees
        // Seen from outside the sphere, (a, b, d) and (a, d, cc) turn counter-clockwise.
        L.tris.insert(L.tris.end(), {uint32_t(a), uint32_t(b), uint32_t(d), uint32_t(a), uint32_t(d), uint32_t(cc)});
        L.materials.insert(L.materials.end(), {m, m});
      }
    }
  }
  // The ears: a grid over each ear's plane (see earHeight).
  for (int side = 0; side < 2; ++side) {
    const int first = int(L.rest.size());
    for (int i = 0; i <= kEarRows; ++i) {
      for (int j = 0; j <= kEarColumns; ++j) {
        const float fy = float(i) / kEarRows, fz = float(j) / kEarColumns;
        V3 p = earPoint(earY(fy), earZ(fz), earHeight(earY(fy), earZ(fz)));
        if (side == 1) p.x() = -p.x();
        add(p, 0.2f + 0.4f * float(side) + 0.4f * fz, 0.2f * fy, Part::kEar);
      }
    }
    for (int i = 0; i < kEarRows; ++i) {
      for (int j = 0; j < kEarColumns; ++j) {
        const uint32_t a = uint32_t(first + i * (kEarColumns + 1) + j), b = a + 1;
        const uint32_t c = a + uint32_t(kEarColumns + 1), d = c + 1;
        // Counter-clockwise seen from outside: the left ear's out (+w) is
        // y x z; the right ear is its mirror image.
        if (side == 0) {
          L.tris.insert(L.tris.end(), {a, c, d, a, d, b});
        } else {
          L.tris.insert(L.tris.end(), {a, d, c, a, b, d});
        }
        L.materials.insert(L.materials.end(), {FaceMaterial::kSkin, FaceMaterial::kSkin});
      }
    }
  }
  addLashes(L, add);
  return L;
}

// ---- Modes: smooth, localized displacement fields on the rest shape. ----

struct FieldContext {
  const Layout& layout;
  const std::vector<V3>& normals;
};
using Field = std::function<V3(const V3& p, const V3& n, Part part)>;

// Evaluates a field as a mode: pocket vertices blend their lips' displacements
// (so the pocket opens like a hinge); eyeballs move rigidly with their centre.
Eigen::VectorXf modeFrom(const FieldContext& ctx, const Field& field, bool eyesFollow) {
  const Layout& L = ctx.layout;
  const size_t n = L.rest.size();
  Eigen::VectorXf mode = Eigen::VectorXf::Zero(Eigen::Index(3 * n));
  std::vector<V3> disp(n, V3::Zero());
  for (size_t i = 0; i < n; ++i) {
    const Part part = L.part[i];
    if (part == Part::kSkinUpper || part == Part::kSkinLower || part == Part::kEar) disp[i] = field(L.rest[i], ctx.normals[i], part);
  }
  const V3 eyeL = kEyeCentre, eyeR(-kEyeCentre.x(), kEyeCentre.y(), kEyeCentre.z());
  const V3 dEyeL = eyesFollow ? field(eyeL, V3(0, 0, 1), Part::kSkinUpper) : V3::Zero();
  const V3 dEyeR = eyesFollow ? field(eyeR, V3(0, 0, 1), Part::kSkinUpper) : V3::Zero();
  for (size_t i = 0; i < n; ++i) {  // the lower lip line, welded to the upper beside the mouth
    if (L.part[i] == Part::kSkinLower && L.upperOf[i] >= 0) {
      const float open = mouthOpening(L.rest[i]);
      disp[i] = disp[i] * open + disp[size_t(L.upperOf[i])] * (1 - open);
    }
  }
  for (size_t i = 0; i < n; ++i) {
    if (L.part[i] == Part::kPocket) {
      const float f = L.pocketFraction[i];
      disp[i] = disp[size_t(L.upperOf[i])] * (1 - f) + disp[size_t(L.lowerOf[i])] * f;
    } else if (L.part[i] == Part::kEyeLeft) {
      disp[i] = dEyeL;
    } else if (L.part[i] == Part::kEyeRight) {
      disp[i] = dEyeR;
    } else if (L.part[i] == Part::kLash) {
      disp[i] = disp[size_t(L.upperOf[i])];
    }
    // Below a micrometre a Gaussian's tail is noise: cut it, so each mode is
    // exactly zero away from what it moves (and evaluates only there).
    for (int k = 0; k < 3; ++k) {
      if (std::abs(disp[i][k]) < 1e-3f) disp[i][k] = 0.0f;
    }
    mode.segment<3>(Eigen::Index(3 * i)) = disp[i];
  }
  return mode;
}

// A field applied at a centre and at its mirror image across x = 0.
Field symmetric(const V3& centre, const V3& sigma, const std::function<V3(const V3& p, const V3& n, float w, float side)>& f) {
  return [=](const V3& p, const V3& n, Part) -> V3 {
    const V3 cm(-centre.x(), centre.y(), centre.z());
    return f(p, n, gauss(p, centre, sigma), 1.0f) + (centre.x() != 0 ? f(p, n, gauss(p, cm, sigma), -1.0f) : V3::Zero());
  };
}
// One side only (side = +1: the subject's left, +x).
Field oneSide(const V3& centre, const V3& sigma, float side, const std::function<V3(const V3& p, const V3& n, float w, float side)>& f) {
  return [=](const V3& p, const V3& n, Part) -> V3 {
    return f(p, n, gauss(p, V3(side * centre.x(), centre.y(), centre.z()), sigma), side);
  };
}

Field translate(const V3& c, const V3& s, const V3& v) {
  return symmetric(c, s, [v](const V3&, const V3&, float w, float side) -> V3 { return V3(v.x() * side, v.y(), v.z()) * w; });
}
Field push(const V3& c, const V3& s, float mm) {
  return symmetric(c, s, [mm](const V3&, const V3& n, float w, float) -> V3 { return n * (mm * w); });
}
Field scale(const V3& c, const V3& s, const V3& k) {
  return [=](const V3& p, const V3&, Part) -> V3 { return (p - c).cwiseProduct(k) * gauss(p, c, s); };
}

struct NamedField {
  const char* name;
  Field field;
};

std::vector<NamedField> identityFields() {
  return {
      {"jaw_width", scale({0, -70, 20}, {80, 35, 70}, {0.07f, 0, 0})},
      {"face_length", translate({0, -82, 40}, {70, 38, 80}, {0, -5, 0})},
      {"nose_length", translate({0, -14, 106}, {12, 12, 15}, {0, 0, 5})},
      {"nose_width", scale({0, -18, 92}, {18, 10, 14}, {0.25f, 0, 0})},
      {"nose_bridge_height", push({0, 14, 84}, {8, 18, 10}, 3)},
      {"nose_tip_lift", translate({0, -17, 104}, {10, 8, 10}, {0, 3, 0})},
      {"cheek_fullness", push({45, -25, 48}, {20, 20, 20}, 4)},
      {"brow_ridge", push({0, 32, 72}, {45, 8, 12}, 3)},
      {"upper_lip_thickness", push({0, kUpperLipY, 88}, {20, 4, 8}, 2)},
      {"lower_lip_thickness", push({0, kLowerLipY, 86}, {20, 5, 8}, 2)},
      {"chin_protrusion", translate({0, -88, 58}, {25, 18, 20}, {0, 0, 5})},
      {"chin_width", scale({0, -88, 52}, {30, 20, 25}, {0.15f, 0, 0})},
      {"forehead_height", translate({0, 70, 48}, {60, 25, 50}, {0, 5, 0})},
      {"forehead_slope", translate({0, 55, 66}, {50, 20, 25}, {0, 0, -4})},
      {"head_width", scale({0, 30, -10}, {90, 80, 90}, {0.05f, 0, 0})},
      {"head_length", scale({0, 30, -10}, {90, 80, 90}, {0, 0, 0.05f})},
      {"skull_height", translate({0, 100, -10}, {80, 30, 80}, {0, 6, 0})},
      {"eye_spacing", translate(kEyeCentre, {12, 10, 12}, {3, 0, 0})},
      {"eye_depth", translate(kEyeCentre, {16, 12, 12}, {0, 0, -3})},
      {"eye_height", translate(kEyeCentre, {15, 12, 12}, {0, 2.5f, 0})},
      {"ear_size", symmetric(kEarCentre, {12, 30, 20}, [](const V3& p, const V3&, float w, float side) -> V3 {
         return V3((p.x() - side * kEarCentre.x()) * 0.1f, (p.y() - kEarCentre.y()) * 0.15f, (p.z() - kEarCentre.z()) * 0.1f) * w; })},
      {"ear_protrusion", translate({78, -2, -9}, {10, 28, 16}, {5, 0, 0})},
      {"neck_thickness", scale({0, -150, -15}, {70, 60, 70}, {0.08f, 0, 0.08f})},
      {"jowls", push({48, -70, 30}, {18, 16, 20}, 4)},
      {"temples", push({62, 35, 30}, {15, 20, 20}, -3)},
      {"mouth_width", scale({0, kMouthY, 84}, {30, 10, 15}, {0.12f, 0, 0})},
      {"philtrum_depth", push({0, -30, 93}, {6, 6, 6}, -1.5f)},
      {"cheekbone_height", translate({41, -6, 50}, {18, 14, 18}, {0, 3, 0})},
      {"cheekbone_width", translate({41, -6, 50}, {18, 14, 18}, {3, 0, 0})},
      {"nostril_flare", push({12, -19, 92}, {6, 5, 6}, 2)},
      {"lip_protrusion", translate({0, kMouthY, 84}, {22, 12, 10}, {0, 0, 3})},
      {"face_flatness", push({0, -10, 80}, {40, 50, 20}, -4)},
      {"jaw_angle", translate({55, -75, -5}, {15, 15, 15}, {4, -3, 0})},
      {"chin_height", translate({0, -95, 48}, {25, 12, 25}, {0, -4, 0})},
      {"upper_face_width", scale({0, 20, 40}, {70, 25, 50}, {0.05f, 0, 0})},
      {"nose_hump", push({0, 4, 92}, {6, 8, 6}, 2)},
      {"eyelid_fullness", push({32, 21, 70}, {12, 5, 8}, 1.5f)},
      {"cheek_hollow", push({45, -40, 44}, {14, 12, 14}, -3)},
      {"brow_height", translate({32, 32, 70}, {18, 6, 12}, {0, 3, 0})},
      {"crown_back", translate({0, 40, -90}, {60, 50, 30}, {0, 0, -6})},
      {"lip_corner_height", translate({25, kMouthY, 78}, {6, 6, 8}, {0, 2, 0})},
      {"jaw_asymmetry", [](const V3& p, const V3&, Part) -> V3 { return V3(3, 0, 0) * gauss(p, {0, -70, 40}, {50, 30, 50}); }},
  };
}

// The jaw: lower-face skin (and the lower half of the pocket) turns about a
// hinge axis near the ears; the weight fades towards the neck and the back.
float jawWeight(const V3& p, Part part) {
  if (part != Part::kSkinLower) return 0;
  // Beside the mouth the skin is joined across the lip line, so it follows
  // the jaw only further down: it stretches there instead of tearing.
  const float lateral = std::max(mouthOpening(p), smoothstep(0, 28, kMouthY - p.y()));
  return smoothstep(-30, 15, p.z()) * smoothstep(-135, -100, p.y()) * lateral;
}
V3 jawRotation(const V3& p, float angle) {
  const V3 hinge(0, -8, -22);
  const Eigen::Matrix3f r = Eigen::AngleAxisf(angle, V3::UnitX()).toRotationMatrix();
  return r * (p - hinge) + hinge - p;
}

float lipWeight(const V3& p) {
  return gauss(p, {0, kMouthY, 86}, {20, 8, 14}) * smoothstep(55, 70, p.z()) *
         smoothstep(kMouthHalfWidth + 5, kMouthHalfWidth - 1, std::abs(p.x()));
}

std::vector<NamedField> expressionFields() {
  auto upper = [](Part part) { return part == Part::kSkinUpper ? 1.0f : 0.0f; };
  auto lower = [](Part part) { return part == Part::kSkinLower ? 1.0f : 0.0f; };
  auto corner = [](float side) { return V3(side * kMouthHalfWidth, kMouthY, 78); };
  auto eyelid = [](float side) {
    // Blink: the skin across the eye's opening comes forward and down over the eyeball.
    return [side](const V3& p, const V3&, Part part) -> V3 {
      const V3 c(side * kEyeCentre.x(), kEyeCentre.y(), kEyeCentre.z());
      const float ex = (p.x() - c.x()) / 17.0f, ey = (p.y() - c.y() - 1.0f) / 10.0f;
      const float inside = 1.0f - smoothstep(0.7f, 1.2f, ex * ex + ey * ey);
      if (inside <= 0 || part != Part::kSkinUpper || p.z() < c.z()) return V3::Zero();
      const float r2 = std::max(0.0f, kEyeRadius * kEyeRadius - (p.x() - c.x()) * (p.x() - c.x()) - (p.y() - c.y()) * (p.y() - c.y()));
      const float cover = c.z() + std::sqrt(r2) + 1.2f;  // just in front of the eyeball
      const float lidDown = p.y() > c.y() ? -3.0f * inside : 0.0f;
      return V3(0, lidDown, std::max(0.0f, cover - p.z()) * inside);
    };
  };
  auto cheek = [](float side) { return V3(side * 42, -22, 50); };
  return {
      {"jawOpen", [](const V3& p, const V3&, Part part) -> V3 { return jawRotation(p, 0.30f) * jawWeight(p, part); }},
      {"mouthClose", [=](const V3& p, const V3&, Part part) -> V3 {  // lips together while the jaw is open (b, m, p)
         return V3(0, -7.0f * upper(part) + 7.0f * lower(part), 0) * lipWeight(p); }},
      {"mouthPress", [=](const V3& p, const V3&, Part part) -> V3 {
         return V3(0, -1.2f * upper(part) + 1.2f * lower(part), -1.5f) * lipWeight(p); }},
      {"mouthPucker", [](const V3& p, const V3&, Part) -> V3 { return V3(-0.35f * p.x(), 0, 7) * lipWeight(p); }},
      {"mouthFunnel", [=](const V3& p, const V3&, Part part) -> V3 {
         return V3(-0.25f * p.x(), 3.0f * upper(part) - 3.0f * lower(part), 5) * lipWeight(p); }},
      {"mouthStretch_L", oneSide(corner(1), {9, 9, 10}, 1, [](const V3&, const V3&, float w, float s) -> V3 { return V3(6 * s, 0, -2) * w; })},
      {"mouthStretch_R", oneSide(corner(1), {9, 9, 10}, -1, [](const V3&, const V3&, float w, float s) -> V3 { return V3(6 * s, 0, -2) * w; })},
      {"mouthSmile_L", oneSide(corner(1), {13, 11, 14}, 1, [](const V3&, const V3&, float w, float s) -> V3 { return V3(5 * s, 7, -4) * w; })},
      {"mouthSmile_R", oneSide(corner(1), {13, 11, 14}, -1, [](const V3&, const V3&, float w, float s) -> V3 { return V3(5 * s, 7, -4) * w; })},
      {"mouthFrown_L", oneSide(corner(1), {9, 9, 10}, 1, [](const V3&, const V3&, float w, float) -> V3 { return V3(0, -4, 0) * w; })},
      {"mouthFrown_R", oneSide(corner(1), {9, 9, 10}, -1, [](const V3&, const V3&, float w, float) -> V3 { return V3(0, -4, 0) * w; })},
      {"mouthUpperUp", [=](const V3& p, const V3&, Part part) -> V3 { return V3(0, 3.5f, 0.5f) * (lipWeight(p) * upper(part)); }},
      {"mouthLowerDown", [=](const V3& p, const V3&, Part part) -> V3 { return V3(0, -4, 1) * (lipWeight(p) * lower(part)); }},
      {"mouthRollIn", [](const V3& p, const V3&, Part) -> V3 { return V3(0, 0, -3) * lipWeight(p); }},
      {"mouthLeft", [](const V3& p, const V3&, Part) -> V3 { return V3(5, 0, 0) * gauss(p, {0, kMouthY, 84}, {24, 12, 14}); }},
      {"mouthRight", [](const V3& p, const V3&, Part) -> V3 { return V3(-5, 0, 0) * gauss(p, {0, kMouthY, 84}, {24, 12, 14}); }},
      {"jawLeft", [](const V3& p, const V3&, Part part) -> V3 { return V3(6, 0, 0) * jawWeight(p, part); }},
      {"jawRight", [](const V3& p, const V3&, Part part) -> V3 { return V3(-6, 0, 0) * jawWeight(p, part); }},
      {"jawForward", [](const V3& p, const V3&, Part part) -> V3 { return V3(0, 0, 5) * jawWeight(p, part); }},
      {"eyeBlink_L", eyelid(1)},
      {"eyeBlink_R", eyelid(-1)},
      {"browInnerUp", translate({14, 31, 74}, {9, 7, 10}, {0, 5, 0})},
      {"browOuterUp_L", oneSide({38, 31, 66}, {11, 7, 12}, 1, [](const V3&, const V3&, float w, float) -> V3 { return V3(0, 5, 0) * w; })},
      {"browOuterUp_R", oneSide({38, 31, 66}, {11, 7, 12}, -1, [](const V3&, const V3&, float w, float) -> V3 { return V3(0, 5, 0) * w; })},
      {"browDown", translate({24, 31, 72}, {14, 7, 12}, {-2, -4, 0})},
      {"cheekPuff", symmetric(cheek(1), {16, 16, 16}, [](const V3&, const V3& n, float w, float) -> V3 { return n * (7 * w); })},
      {"cheekSquint", translate({36, 0, 58}, {12, 8, 12}, {0, 2.5f, 0})},
      {"noseSneer", translate({12, -14, 90}, {7, 8, 8}, {0, 3, 0})},
  };
}

// ---- The texture, painted in UV space from the rest shape. ----

// Where a texel of the skin's chart lies on the head: the skin grid's points
// interpolated (the chart is the grid: u its columns, v its rows' angles),
// so what is painted follows the surface as meshed, the cut lids' and the
// lips' crease included.
struct SkinPainter {
  const Layout& layout;
  V3 pointAt(float u, float v) const {
    const std::vector<float>& theta = layout.theta;
    const float t = float(M_PI) * (1 - (v - kSkinV0) / (1 - kSkinV0));
    // Rows 1 .. kRows - 1 are the grid's (the poles are single vertices).
    const size_t row = size_t(std::clamp(int(std::upper_bound(theta.begin(), theta.end(), t) - theta.begin()) - 1, 1, kRows - 2));
    const float fr = std::clamp((t - theta[row]) / (theta[row + 1] - theta[row]), 0.0f, 1.0f);
    const float x = std::clamp(u, 0.0f, 1.0f) * kColumns;
    const size_t col = size_t(std::min(int(x), kColumns - 1));
    const float fc = x - float(col);
    auto at = [&](size_t r, size_t c) { return layout.skinPoints[r * size_t(kColumns + 1) + c]; };
    return (at(row, col) * (1 - fc) + at(row, col + 1) * fc) * (1 - fr) + (at(row + 1, col) * (1 - fc) + at(row + 1, col + 1) * fc) * fr;
  }
};

V3 skinColour(const V3& p, float u, float v) {
  const float n1 = valueNoise(u * 40, v * 40, 1), n2 = valueNoise(u * 160, v * 160, 2), n3 = valueNoise(u * 600, v * 600, 3);
  V3 c = V3(0.86f, 0.66f, 0.55f) * (0.94f + 0.08f * n1 + 0.04f * n2 + 0.03f * n3);  // sRGB
  const float ax = std::abs(p.x());
  // Cheeks a little redder; the nose tip too.
  c = c.cwiseProduct(V3(1.0f, 0.96f, 0.95f)) * (1 - 0.4f * gauss(V3(ax, p.y(), p.z()), {42, -20, 50}, {15, 14, 20})) +
      V3(0.88f, 0.58f, 0.52f) * 0.4f * gauss(V3(ax, p.y(), p.z()), {42, -20, 50}, {15, 14, 20});
  // Lips.
  const float lipY = p.y() + lipDrop(p) - kMouthY;  // above (+) or below the lips' line
  const float lips = smoothstep(1.15f, 0.85f, std::pow(ax / (kMouthHalfWidth + 4), 2.0f) + std::pow(lipY / (lipY > 0 ? 3.75f : 1.87f), 2.0f)) * smoothstep(62, 74, p.z());
  c = c * (1 - lips) + V3(0.70f, 0.36f, 0.35f) * (0.95f + 0.1f * n2) * lips;
  // Eyebrows: an arch of short dark strokes.
  const float brow = smoothstep(2.8f, 1.2f, std::abs(p.y() - browY(ax))) * smoothstep(8.72f, 12.72f, ax) * smoothstep(52, 46, ax) * smoothstep(55, 65, p.z());
  const float strokes = 0.55f + 0.45f * valueNoise(u * 900, v * 250, 4);
  c = c * (1 - brow * strokes) + V3(0.23f, 0.16f, 0.12f) * brow * strokes;
  // The lids' margins: the upper lashes' dark line along the fissure, a
  // fainter one below, and the caruncle's pink in the inner corner.
  {
    const V3 m = mirrorX(p);
    const float f = fissure(m);
    const bool upperLid = m.y() > kEyeCentre.y() + 0.05f * (m.x() - kEyeCentre.x() + 1.0f);
    const float margin = smoothstep(2.2f, 0.2f, f) * smoothstep(-2.0f, -0.5f, f);
    const float inner = smoothstep(-10.0f, -13.0f, m.x() - kEyeCentre.x()) * smoothstep(1.0f, -0.5f, f);
    c = c * (1 - 0.6f * inner) + V3(0.82f, 0.52f, 0.50f) * 0.6f * inner;
    const float lash = margin * (upperLid ? 0.9f : 0.35f) * (1 - inner);
    c = c * (1 - lash) + V3(0.10f, 0.07f, 0.06f) * lash;
  }
  // Hair on the crown and the back, not on the face or the ears.
  // Strands run down the chart (v); across it the noise stays under the
  // texture's Nyquist rate (1024 texels in u), or it aliases into a ragged
  // comb at the hairline. The line itself is thinned by the same strands.
  const float strands = valueNoise(u * 320, v * 40, 6);
  const float hair = hairCover(p, hairlineAt(p) + 3 * valueNoise(u * 30, v * 30, 5) + 2 * strands, 6);
  c = c * (1 - hair) + V3(0.16f, 0.11f, 0.08f) * (0.78f + 0.22f * strands) * hair;
  return c;
}

V3 textureColour(const SkinPainter& painter, float u, float v) {
  if (v >= kSkinV0) return skinColour(painter.pointAt(u, v), u, v);
  if (v >= kPocketV0) {  // the mouth: teeth rows, then the dark mouth
    const float f = (v - kPocketV0) / 0.1f;
    const bool teeth = (f > 0.1f && f < 0.35f) || (f > 0.72f && f < 0.92f);
    if (teeth) return V3(0.84f, 0.82f, 0.76f) * (0.9f + 0.1f * std::abs(std::sin(u * kColumns * 0.9f)));
    // Behind the lower teeth, the tongue; above and behind it the dark mouth.
    const float tongue = smoothstep(0.42f, 0.52f, f) * smoothstep(0.74f, 0.70f, f) * smoothstep(0.42f, 0.30f, std::abs(u - 0.5f));
    const V3 mouth = V3(0.30f, 0.09f, 0.10f) * (0.6f + 0.4f * std::abs(f - 0.55f) * 2);
    return mouth * (1 - tongue) + V3(0.62f, 0.30f, 0.30f) * (0.9f + 0.1f * valueNoise(u * 300, f * 40, 8)) * tongue;
  }
  const float r = std::hypot(u - 0.1f, v - 0.1f);  // the eye's disc
  if (u < 0.2f && v < 0.2f && r > 0.1f) return V3(0.07f, 0.05f, 0.045f);  // its corners: the lashes
  if (u < 0.2f && v < 0.2f) {
    // On the 12 mm eyeball, the disc's radius r is 0.095 x the angle from
    // the front pole over pi: a 4.3 mm pupil (r 0.0055) and an 11.8 mm iris
    // (r 0.0155, 29.5 degrees), its rim darker (the limbal ring).
    if (r < 0.0055f) return V3(0.03f, 0.03f, 0.03f);
    if (r < 0.0155f) {
      const float az = std::atan2(v - 0.1f, u - 0.1f);
      return V3(0.33f, 0.24f, 0.16f) * (0.75f + 0.25f * valueNoise(az * 12, r * 700, 7)) * (1 - 0.4f * smoothstep(0.012f, 0.0155f, r));
    }
    return V3(0.93f, 0.91f, 0.88f) * (1 - 0.25f * smoothstep(0.06f, 0.095f, r));
  }
  if (v < 0.2f) {  // an ear: its skin, a little redder (thin, the blood shows through)
    const float side = u >= 0.6f ? 1.0f : 0.0f, fz = (u - 0.2f - 0.4f * side) / 0.4f, fy = v / 0.2f;
    V3 p = earPoint(earY(fy), earZ(fz), earHeight(earY(fy), earZ(fz)));
    if (side > 0) p.x() = -p.x();
    return skinColour(p, u, v).cwiseProduct(V3(1.0f, 0.93f, 0.92f));
  }
  return V3(0.5f, 0.5f, 0.5f);
}

}  // namespace

MorphableModel makeBuiltinHead() {
  Layout layout = buildLayout();
  const size_t n = layout.rest.size();
  MorphableModel m;
  m.name = "posetalk-builtin-head";
  m.source = "made by posetalk's builtin_head.cpp (signed-distance head, procedural texture), version 1";
  m.mean.resize(Eigen::Index(3 * n));
  for (size_t i = 0; i < n; ++i) m.mean.segment<3>(Eigen::Index(3 * i)) = layout.rest[i];
  m.triangles = layout.tris;
  m.materials = layout.materials;
  m.uvs = layout.uv;

  // Rest normals (area-weighted), for the modes that push along the surface.
  std::vector<V3> normals(n, V3::Zero());
  for (size_t t = 0; t < layout.tris.size(); t += 3) {
    const V3& a = layout.rest[layout.tris[t]];
    const V3 fn = (layout.rest[layout.tris[t + 1]] - a).cross(layout.rest[layout.tris[t + 2]] - a);
    for (int k = 0; k < 3; ++k) normals[layout.tris[t + size_t(k)]] += fn;
  }
  for (V3& v : normals) v = v.norm() > 0 ? v.normalized() : V3(0, 0, 1);
  FieldContext ctx{layout, normals};

  const std::vector<NamedField> ids = identityFields(), exps = expressionFields();
  // Each mode and each texture row is made on its own (in parallel: the head
  // is made at every start-up), so the head is the same bits on any number
  // of threads.
  m.identityBasis.resize(Eigen::Index(3 * n), Eigen::Index(ids.size()));
  m.expressionBasis.resize(Eigen::Index(3 * n), Eigen::Index(exps.size()));
  tbb::parallel_for(size_t(0), ids.size() + exps.size(), [&](size_t k) {
    if (k < ids.size()) {
      m.identityBasis.col(Eigen::Index(k)) = modeFrom(ctx, ids[k].field, true);
    } else {
      m.expressionBasis.col(Eigen::Index(k - ids.size())) = modeFrom(ctx, exps[k - ids.size()].field, false);
    }
  });
  for (const NamedField& f : ids) m.identityNames.push_back(f.name);
  for (const NamedField& f : exps) m.expressionNames.push_back(f.name);

  // The texture.
  const SkinPainter painter{layout};
  m.textureWidth = m.textureHeight = 1024;
  m.texture.resize(size_t(m.textureWidth) * size_t(m.textureHeight) * 3);
  tbb::parallel_for(0, m.textureHeight, [&](int y) {
    const float v = 1.0f - (float(y) + 0.5f) / float(m.textureHeight);  // row 0 is v = 1
    for (int x = 0; x < m.textureWidth; ++x) {
      const float u = (float(x) + 0.5f) / float(m.textureWidth);
      const V3 c = textureColour(painter, u, v);
      for (int k = 0; k < 3; ++k) {
        m.texture[(size_t(y) * size_t(m.textureWidth) + size_t(x)) * 3 + size_t(k)] =
            uint8_t(std::lround(std::clamp(c[k], 0.0f, 1.0f) * 255.0f));
      }
    }
  });

  // The gloss map: skin shines more where it is oilier and stretched over
  // bone (the forehead, the nose's ridge and tip, the chin: the T-zone) and
  // where it is wet (the lips), less on the cheeks and the ears. The zones
  // are weighted over the face's plane, on the surface facing forward.
  m.gloss.assign(n, 1.0f);
  auto zone = [](const V3& p, float x0, float y0, float sx, float sy) {
    return std::exp(-0.5f * ((p.x() - x0) * (p.x() - x0) / (sx * sx) + (p.y() - y0) * (p.y() - y0) / (sy * sy)));
  };
  for (size_t i = 0; i < n; ++i) {
    const V3& p = layout.rest[i];
    if (layout.part[i] == Part::kEar) m.gloss[i] = 0.75f;
    if (layout.part[i] != Part::kSkinUpper && layout.part[i] != Part::kSkinLower) continue;
    const float front = smoothstep(45, 70, p.z());
    const float nose = std::exp(-0.5f * std::pow(std::max(0.0f, capsule(p, {0, 24, 80}, {0, -16, 104}, 7.0f, 10.5f)) / 3.0f, 2.0f));
    const float tZone = 0.8f * zone(p, 0, 48, 28, 16) * front + 1.0f * nose * smoothstep(-24, -14, p.y()) + 0.4f * zone(p, 0, -96, 14, 9) * front;
    m.gloss[i] = std::min(2.5f, 0.75f + tZone + 0.9f * lipWeight(p));
  }

  // Regions.
  float noseTipY = 0, noseTipZ = -1e9f;
  for (size_t i = 0; i < n; ++i) {
    if (layout.part[i] == Part::kSkinUpper && std::abs(layout.rest[i].x()) < 3 && layout.rest[i].z() > noseTipZ) {
      noseTipZ = layout.rest[i].z();
      noseTipY = layout.rest[i].y();
    }
  }
  for (size_t i = 0; i < n; ++i) {
    const V3& p = layout.rest[i];
    const Part part = layout.part[i];
    const auto id = uint32_t(i);
    if (part == Part::kEyeLeft || part == Part::kEyeRight) {
      m.regions["eyes"].push_back(id);
      continue;
    }
    if (part == Part::kEar) {
      m.regions["ears"].push_back(id);
      continue;
    }
    if (part == Part::kLash) {
      m.regions["lashes"].push_back(id);
      continue;
    }
    if (part == Part::kPocket) {
      m.regions["mouth_interior"].push_back(id);
      m.regions["lower_face"].push_back(id);
      continue;
    }
    if (p.y() < noseTipY && p.z() > -10 && p.y() > -125) m.regions["lower_face"].push_back(id);
    if (lipWeight(p) > 0.25f) m.regions["lips"].push_back(id);
  }
  m.validate("the built-in head");
  m.buildExpressionSpans();
  return m;
}

}  // namespace posetalk
