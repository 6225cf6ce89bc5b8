#include "src/motion/lip_closure.h"

#include <algorithm>
#include <cmath>


namespace posetalk {

// The lips press together as the synthetic speakers' bilabial viseme
// presses them (src/data/visemes.cpp).
constexpr float kBilabialPress = 0.5f;

std::vector<float> bilabialClosureWeights(const std::vector<PhoneSegment>& phones, double fps, size_t frames) {
  constexpr double kFalloff = 0.02;  // s, as the synthetic speakers' closures (src/data/visemes.cpp)
  constexpr double kReach = 8 * kFalloff;
  std::vector<float> w(frames, 0.0f);
  const int p = phoneIndex("P"), b = phoneIndex("B"), m = phoneIndex("M");
  for (const PhoneSegment& s : phones) {
    if (s.phone != p && s.phone != b && s.phone != m) continue;
    // A closure shorter than a frame would fall between two frames and never
    // be seen: it lasts at least a frame, centred on the phone.
    double start = s.start, end = s.end;
    if (end - start < 1 / fps) {
      const double mid = 0.5 * (start + end);
      start = mid - 0.5 / fps, end = mid + 0.5 / fps;
    }
    const long first = std::max(0L, long(std::floor((start - kReach) * fps)));
    const long last = std::min(long(frames) - 1, long(std::ceil((end + kReach) * fps)));
    for (long i = first; i <= last; ++i) {
      const double t = double(i) / fps;
      const double outside = std::max({0.0, start - t, t - end});
      w[size_t(i)] = std::max(w[size_t(i)], float(std::exp(-outside / kFalloff)));
    }
  }
  return w;
}

bool applyLipClosures(const std::vector<float>& weights, const std::vector<std::string>& names, float* c,
                      size_t stride, size_t offset) {
  auto column = [&](const char* name) -> long {
    const auto it = std::find(names.begin(), names.end(), name);
    return it == names.end() ? -1 : long(it - names.begin());
  };
  const long jaw = column("jawOpen"), close = column("mouthClose"), press = column("mouthPress");
  if (jaw < 0 || close < 0) return false;
  // The controls that part the lips give way to the closure.
  std::vector<long> parting;
  for (const char* n : {"mouthUpperUp", "mouthUpperUp_L", "mouthUpperUp_R", "mouthLowerDown", "mouthLowerDown_L",
                        "mouthLowerDown_R", "mouthFunnel"}) {
    if (const long k = column(n); k >= 0) parting.push_back(k);
  }
  for (size_t i = 0; i < weights.size(); ++i) {
    const float w = weights[i];
    if (w <= 0) continue;
    float* row = c + i * stride + offset;
    row[jaw] *= 1.0f - w;
    row[close] *= 1.0f - w;
    if (press >= 0) row[press] = std::max(row[press], kBilabialPress * w);
    for (long k : parting) row[k] *= 1.0f - w;
  }
  return true;
}

std::vector<float> pauseRestWeights(const std::vector<PhoneSegment>& phones, double fps, size_t frames) {
  constexpr double kMinPause = 0.15, kSpread = 0.045;  // s
  std::vector<float> w(frames, 0.0f);
  const int sil = phoneIndex("SIL");
  for (const PhoneSegment& s : phones) {
    if (s.phone != sil || s.end - s.start < kMinPause) continue;
    // The audio's own ends are not speech: no blending towards them.
    const bool first = s.start <= 0, last = &s == &phones.back();
    const long a = std::max(0L, long(std::ceil(s.start * fps))), b = std::min(long(frames) - 1, long(std::floor(s.end * fps)));
    for (long i = a; i <= b; ++i) {
      const double t = double(i) / fps;
      const double d = std::min(first ? 1e9 : t - s.start, last ? 1e9 : s.end - t);
      w[size_t(i)] = float(1 - std::exp(-std::max(0.0, d) / kSpread));
    }
  }
  return w;
}

void applyMouthRest(const std::vector<float>& weights, const std::vector<std::string>& names, float* c, size_t stride,
                    size_t offset) {
  std::vector<size_t> mouth;
  for (size_t k = 0; k < names.size(); ++k) {
    if (names[k].rfind("jaw", 0) == 0 || names[k].rfind("mouth", 0) == 0) mouth.push_back(k);
  }
  for (size_t i = 0; i < weights.size(); ++i) {
    if (weights[i] <= 0) continue;
    float* row = c + i * stride + offset;
    for (size_t k : mouth) row[k] *= 1.0f - weights[i];
  }
}

void applyArticulation(const std::vector<PhoneSegment>& phones, double fps, size_t frames,
                       const std::vector<std::string>& names, float* c, size_t stride, size_t offset) {
  applyMouthRest(pauseRestWeights(phones, fps, frames), names, c, stride, offset);
  applyLipClosures(bilabialClosureWeights(phones, fps, frames), names, c, stride, offset);
}

}  // namespace posetalk
