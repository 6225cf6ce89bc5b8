// `posetalk dataset import`: a real video and what the trackers people
// already run made of it, into a dataset:
//   - head poses from OpenFace FeatureExtraction's CSV (pose_T*, pose_R*;
//     frames with success = 0 are dropped and the clip is cut there, as at
//     frame gaps and pose jumps);
//   - face coefficients from Deep3DFaceRecon: a folder of per-frame .mat
//     files (id, exp and optionally tex, angle, gamma, trans), or of
//     per-frame 257-vectors (.npy or .txt), or one [T, 257] .npy;
//   - the audio from the video file itself.
// Every length is checked against the others, and nothing is written into
// the dataset unless all of it is good (DatasetBuilder).
#pragma once

#include <string>
#include <vector>

#include "src/core/npy.h"
#include "src/data/dataset.h"

namespace posetalk {

// Deep3DFaceRecon's 257-vector layout (DESIGN.md).
constexpr int kDeep3dIdentity = 80, kDeep3dExpression = 64, kDeep3dCoefficients = 257;

struct FaceCoefficients {
  int identityDims = 0, expressionDims = 0;
  NpyArray values;  // [T, identity + expression]
  std::string source;  // "per-frame .mat", ...
};
FaceCoefficients readDeep3dCoefficients(const std::string& path);

struct TrackerImportOptions {
  std::string video, openface, coefficients, speaker, dataset;
  double maxAngleJump = 20.0;        // deg per frame: a larger jump cuts the clip
  double maxTranslationJump = 60.0;  // mm per frame
  int minFrames = 32;                // shorter pieces are dropped
  int filterHalfWidth = 3;
  double filterSigma = 1.5;
  uint64_t splitSeed = 0;            // for a new dataset
};

struct TrackerImportResult {
  std::vector<std::string> clips;  // added
  size_t framesKept = 0, framesDropped = 0;
  DatasetInfo dataset;
};
TrackerImportResult importTrackedVideo(const TrackerImportOptions& options);

}  // namespace posetalk
