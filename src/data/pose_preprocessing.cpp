#include "src/data/pose_preprocessing.h"

#include <algorithm>
#include <cmath>

#include "src/core/error.h"

namespace posetalk {

std::array<float, 6> toArray(const HeadPose& p) { return {p.pitch, p.yaw, p.roll, p.tx, p.ty, p.tz}; }
HeadPose fromArray(const std::array<float, 6>& v) { return {v[0], v[1], v[2], v[3], v[4], v[5]}; }

NpyArray posesToNpy(const std::vector<HeadPose>& poses) {
  NpyArray a;
  a.shape = {poses.size(), 6};
  a.data.reserve(poses.size() * 6);
  for (const HeadPose& p : poses) {
    const auto v = toArray(p);
    a.data.insert(a.data.end(), v.begin(), v.end());
  }
  return a;
}

std::vector<HeadPose> posesFromNpy(const NpyArray& a) {
  POSETALK_CHECK(a.cols() == 6 || a.rows() == 0);
  std::vector<HeadPose> poses(a.rows());
  for (size_t i = 0; i < a.rows(); ++i) {
    std::array<float, 6> v;
    std::copy_n(&a.data[i * 6], 6, v.begin());
    poses[i] = fromArray(v);
  }
  return poses;
}

std::vector<HeadPose> gaussianFilterPoses(const std::vector<HeadPose>& poses, int m, double sigma) {
  POSETALK_CHECK(m >= 0 && sigma > 0);
  std::vector<double> kernel(size_t(2 * m + 1));
  for (int k = -m; k <= m; ++k) kernel[size_t(k + m)] = std::exp(-0.5 * double(k * k) / (sigma * sigma));
  const auto n = long(poses.size());
  std::vector<HeadPose> out(poses.size());
  for (long i = 0; i < n; ++i) {
    std::array<double, 6> sum{};
    double weight = 0;
    for (long k = std::max(0L, i - m); k <= std::min(n - 1, i + m); ++k) {
      const double w = kernel[size_t(k - i + m)];
      const auto p = toArray(poses[size_t(k)]);
      for (int d = 0; d < 6; ++d) sum[size_t(d)] += w * p[size_t(d)];
      weight += w;
    }
    std::array<float, 6> v;
    for (int d = 0; d < 6; ++d) v[size_t(d)] = float(sum[size_t(d)] / weight);
    out[size_t(i)] = fromArray(v);
  }
  return out;
}

std::vector<ClipRange> cutAtDiscontinuities(const std::vector<HeadPose>& poses, const std::vector<long>& frameNumbers,
                                            float maxAngle, float maxTranslation) {
  POSETALK_CHECK(frameNumbers.empty() || frameNumbers.size() == poses.size());
  std::vector<ClipRange> clips;
  size_t begin = 0;
  for (size_t i = 1; i <= poses.size(); ++i) {
    bool cut = i == poses.size();
    if (!cut) {
      const auto a = toArray(poses[i - 1]), b = toArray(poses[i]);
      for (int d = 0; d < 3; ++d) cut = cut || std::abs(b[size_t(d)] - a[size_t(d)]) > maxAngle;
      for (int d = 3; d < 6; ++d) cut = cut || std::abs(b[size_t(d)] - a[size_t(d)]) > maxTranslation;
      if (!frameNumbers.empty()) cut = cut || frameNumbers[i] != frameNumbers[i - 1] + 1;
    }
    if (cut) {
      if (i > begin) clips.push_back({begin, i});
      begin = i;
    }
  }
  return clips;
}

PoseNormalization PoseNormalization::fit(const std::vector<std::vector<HeadPose>>& clips) {
  PoseNormalization n;
  std::array<double, 6> sum{}, sq{};
  double count = 0;
  for (const auto& clip : clips) {
    for (const HeadPose& p : clip) {
      const auto v = toArray(p);
      for (int d = 0; d < 6; ++d) sum[size_t(d)] += v[size_t(d)], sq[size_t(d)] += double(v[size_t(d)]) * v[size_t(d)];
      ++count;
    }
  }
  if (count == 0) fail("pose normalization: no poses");
  for (int d = 0; d < 6; ++d) {
    n.mean[size_t(d)] = sum[size_t(d)] / count;
    const double var = std::max(0.0, sq[size_t(d)] / count - n.mean[size_t(d)] * n.mean[size_t(d)]);
    n.std[size_t(d)] = std::sqrt(var) > 1e-8 ? std::sqrt(var) : 1.0;  // a constant dimension stays as it is
  }
  return n;
}

std::array<float, 6> PoseNormalization::normalize(const HeadPose& p) const {
  auto v = toArray(p);
  for (int d = 0; d < 6; ++d) v[size_t(d)] = float((v[size_t(d)] - mean[size_t(d)]) / std[size_t(d)]);
  return v;
}

HeadPose PoseNormalization::denormalize(const std::array<float, 6>& v) const {
  std::array<float, 6> p;
  for (int d = 0; d < 6; ++d) p[size_t(d)] = float(v[size_t(d)] * std[size_t(d)] + mean[size_t(d)]);
  return fromArray(p);
}

}  // namespace posetalk

namespace posetalk {

std::vector<size_t> slidingWindowStarts(const std::vector<ClipRange>& clips, size_t length, size_t stride) {
  POSETALK_CHECK(length > 0 && stride > 0);
  std::vector<size_t> starts;
  for (const ClipRange& c : clips) {
    for (size_t s = c.begin; s + length <= c.end; s += stride) starts.push_back(s);
  }
  return starts;
}

std::vector<size_t> centredWindow(const ClipRange& clip, size_t target, size_t length) {
  POSETALK_CHECK(target >= clip.begin && target < clip.end && length > 0);
  std::vector<size_t> frames;
  const long first = long(target) - long(length / 2 - 1);  // the target is frame length/2 (the 8th of 16)
  for (size_t k = 0; k < length; ++k) {
    const long f = std::clamp(first + long(k), long(clip.begin), long(clip.end) - 1);
    frames.push_back(size_t(f));
  }
  return frames;
}

}  // namespace posetalk
