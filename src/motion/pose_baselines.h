// The paper's pose baselines (Table 2), on poses normalized per speaker
// ([6, T] row-major per frame: frame t is values [6t, 6t + 6)):
//   Mean   -- the speaker's mean pose throughout (0 when normalized);
//   Random -- a real sequence of the speaker's, from a random place in
//             their training clips;
//   NN     -- for each window, the poses of the training window whose speech
//             features are nearest (L2 on the normalized features).
// (CNN is PoseGAN's generator trained without the GAN loss: a .pose file.)
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "src/core/npy.h"
#include "src/data/dataset.h"

namespace posetalk {

// A speaker's training material, normalized: features [T, D] and poses [T, 6] per clip.
struct PoseCorpus {
  std::vector<NpyArray> features, poses;
};

// A speaker's training clips, normalized with the dataset's feature
// statistics and the speaker's pose statistics.
PoseCorpus readPoseCorpus(const std::string& datasetDir, const DatasetInfo& info, const DatasetSpeaker& speaker);
// The dataset's feature statistics applied to any [T, D] array.
NpyArray normalizeColumns(const NpyArray& a, const std::vector<double>& mean, const std::vector<double>& sd);
std::vector<double> featureMean(const DatasetInfo& info), featureStd(const DatasetInfo& info);
std::vector<double> poseMean(const DatasetSpeaker& s), poseStd(const DatasetSpeaker& s);

std::vector<float> meanPoseBaseline(size_t frames);
std::vector<float> randomPoseBaseline(const PoseCorpus& corpus, size_t frames, uint64_t seed);
// `features` [frames, D] normalized; candidate windows every `stride` frames.
std::vector<float> nearestNeighbourPoses(const PoseCorpus& corpus, const NpyArray& features, size_t stride = 16);

// A sequence of any length for `posetalk synth`: "random" or "nn", window
// by window of `window` frames (each its own draw or neighbour, as in the
// evaluation; the last window shorter). The joins jump: these are
// baselines, not motion models.
std::vector<float> baselineSequence(const std::string& method, const PoseCorpus& corpus, const NpyArray& features,
                                    size_t window, uint64_t seed);

}  // namespace posetalk
