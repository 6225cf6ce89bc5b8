#include "src/motion/pose_baselines.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "src/core/error.h"
#include "src/core/random.h"

namespace posetalk {

std::vector<double> featureMean(const DatasetInfo& i) { return {i.features.mean.begin(), i.features.mean.end()}; }
std::vector<double> featureStd(const DatasetInfo& i) { return {i.features.std.begin(), i.features.std.end()}; }
std::vector<double> poseMean(const DatasetSpeaker& s) { return {s.poses.mean.begin(), s.poses.mean.end()}; }
std::vector<double> poseStd(const DatasetSpeaker& s) { return {s.poses.std.begin(), s.poses.std.end()}; }

NpyArray normalizeColumns(const NpyArray& a, const std::vector<double>& mean, const std::vector<double>& sd) {
  NpyArray out = a;
  const size_t d = a.cols();
  POSETALK_CHECK(mean.size() == d && sd.size() == d);
  for (size_t i = 0; i < out.data.size(); ++i) out.data[i] = float((a.data[i] - mean[i % d]) / sd[i % d]);
  return out;
}

PoseCorpus readPoseCorpus(const std::string& dir, const DatasetInfo& info, const DatasetSpeaker& s) {
  PoseCorpus corpus;
  for (const DatasetClip& c : s.clips) {
    if (c.split != Split::Train) continue;
    const ClipArrays a = readClip(dir, info, s, c);
    corpus.features.push_back(normalizeColumns(a.features, featureMean(info), featureStd(info)));
    corpus.poses.push_back(normalizeColumns(a.poses, poseMean(s), poseStd(s)));
  }
  if (corpus.poses.empty()) fail("{}: speaker {} has no training clips", dir, s.name);
  return corpus;
}

std::vector<float> meanPoseBaseline(size_t frames) { return std::vector<float>(frames * 6, 0.0f); }

std::vector<float> randomPoseBaseline(const PoseCorpus& corpus, size_t frames, uint64_t seed) {
  Random random(seed, "random baseline");
  std::vector<float> out;
  while (out.size() < frames * 6) {  // clips shorter than the request are strung together
    const NpyArray& clip = corpus.poses[random.below(corpus.poses.size())];
    const size_t need = frames - out.size() / 6, take = std::min(need, clip.rows());
    const size_t start = clip.rows() > take ? random.below(clip.rows() - take + 1) : 0;
    out.insert(out.end(), clip.data.begin() + long(start * 6), clip.data.begin() + long((start + take) * 6));
  }
  return out;
}

std::vector<float> nearestNeighbourPoses(const PoseCorpus& corpus, const NpyArray& features, size_t stride) {
  const size_t n = features.rows(), d = features.cols();
  double best = std::numeric_limits<double>::infinity();
  size_t bestClip = 0, bestStart = 0;
  for (size_t c = 0; c < corpus.features.size(); ++c) {
    const NpyArray& f = corpus.features[c];
    if (f.rows() < n) continue;
    for (size_t s = 0; s + n <= f.rows(); s += stride) {
      double dist = 0;
      for (size_t i = 0; i < n * d && dist < best; ++i) {
        const double e = double(f.data[s * d + i]) - features.data[i];
        dist += e * e;
      }
      if (dist < best) best = dist, bestClip = c, bestStart = s;
    }
  }
  if (!std::isfinite(best)) fail("nearest neighbour: no training clip of {} frames", n);
  const NpyArray& p = corpus.poses[bestClip];
  return std::vector<float>(p.data.begin() + long(bestStart * 6), p.data.begin() + long((bestStart + n) * 6));
}

std::vector<float> baselineSequence(const std::string& method, const PoseCorpus& corpus, const NpyArray& features,
                                    size_t window, uint64_t seed) {
  if (method != "random" && method != "nn") fail("pose baseline {}: expected random or nn", method);
  std::vector<float> out;
  const size_t n = features.rows(), d = features.cols();
  for (size_t b = 0, k = 0; b < n; b += window, ++k) {
    const size_t take = std::min(window, n - b);
    NpyArray part;
    part.shape = {take, d};
    part.data.assign(features.data.begin() + long(b * d), features.data.begin() + long((b + take) * d));
    const std::vector<float> p = method == "random" ? randomPoseBaseline(corpus, take, mix64(seed) + k)
                                                    : nearestNeighbourPoses(corpus, part);
    out.insert(out.end(), p.begin(), p.end());
  }
  return out;
}

}  // namespace posetalk
