#include "src/eval/face_proportions.h"

#include <complex>

namespace posetalk {
namespace {

Eigen::Vector2f eyeCentre(const FaceLandmarks& p, int first) {
  Eigen::Vector2f c = Eigen::Vector2f::Zero();
  for (int k = first; k < first + 6; ++k) c += p[size_t(k)];
  return c / 6.0f;
}

float interocular(const FaceLandmarks& p) { return (eyeCentre(p, 36) - eyeCentre(p, 42)).norm(); }

}  // namespace

FaceProportions faceProportions(const FaceLandmarks& p) {
  FaceProportions f;
  f.interocular = interocular(p);
  if (!(f.interocular > 0)) return f;
  auto across = [&](int a, int b) { return (p[size_t(a)] - p[size_t(b)]).norm() / f.interocular; };
  f.width = across(0, 16);
  f.height = across(27, 8);
  f.mouth = across(48, 54);
  return f;
}

LandmarkDistance alignedLandmarkDistance(const FaceLandmarks& face, const FaceLandmarks& reference) {
  // The least-squares similarity in closed form, points as complex numbers:
  // about the centroids, the scaled rotation z = sum conj(s) d / sum |s|^2.
  using C = std::complex<double>;
  C cs = 0, cd = 0;
  for (int k = 0; k < 68; ++k) cs += C(face[size_t(k)].x(), face[size_t(k)].y()), cd += C(reference[size_t(k)].x(), reference[size_t(k)].y());
  cs /= 68.0, cd /= 68.0;
  C num = 0;
  double den = 0;
  for (int k = 0; k < 68; ++k) {
    const C a = C(face[size_t(k)].x(), face[size_t(k)].y()) - cs, b = C(reference[size_t(k)].x(), reference[size_t(k)].y()) - cd;
    num += std::conj(a) * b, den += std::norm(a);
  }
  const C z = den > 0 ? num / den : C(0);
  const double unit = interocular(reference);
  float d[68];
  for (int k = 0; k < 68; ++k) {
    const C moved = z * (C(face[size_t(k)].x(), face[size_t(k)].y()) - cs) + cd;
    d[k] = unit > 0 ? float(std::abs(moved - C(reference[size_t(k)].x(), reference[size_t(k)].y())) / unit) : 0;
  }
  auto mean = [&](int first, int end) {
    float s = 0;
    for (int k = first; k < end; ++k) s += d[k];
    return s / float(end - first);
  };
  LandmarkDistance r;
  r.all = mean(0, 68), r.jaw = mean(0, 17), r.brows = mean(17, 27), r.nose = mean(27, 36), r.eyes = mean(36, 48);
  r.mouth = mean(48, 68);
  return r;
}

}  // namespace posetalk
