#include "src/motion/pose_baselines.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "src/core/error.h"
#include "src/core/random.h"

namespace posetalk {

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

}  // namespace posetalk
