// The person-specific dataset (the paper's Sec. 3) on disk:
//
//   DATASET/dataset.json                    the manifest (format version, fps,
//                                           features, model, splits, statistics)
//   DATASET/<speaker>/<clip>/audio.wav      16 kHz mono, 16-bit
//   DATASET/<speaker>/<clip>/features.npy   [T, 29] speech features, raw
//   DATASET/<speaker>/<clip>/poses.npy      [T, 6] Gaussian-filtered (Eq. 1)
//   DATASET/<speaker>/<clip>/poses_tracked.npy  [T, 6] as the tracker wrote them
//   DATASET/<speaker>/<clip>/coefficients.npy   [T, identity + expression]
//   DATASET/<speaker>/<clip>/poses_clean.npy    synthetic speakers only: the
//                                           poses before tracker jitter
//
// Poses are (pitch, yaw, roll) in radians and (tx, ty, tz) in mm, DESIGN.md's
// convention. Every array is float32 NPY, readable with numpy.load. Clips are
// split 7/1/2 into train/validation/test by clip, from a seed; the feature
// statistics (over all training clips) and each speaker's pose statistics
// (over the speaker's training clips, "per video set") are in the manifest,
// so models normalize with them and undo it on their output.
//
// Datasets change only atomically: DatasetBuilder writes clips into a
// staging folder and commit() renames them in and rewrites the manifest.
#pragma once

#include <cstdint>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "src/core/npy.h"
#include "src/data/pose_preprocessing.h"

namespace posetalk {

constexpr int kDatasetFormatVersion = 1;

enum class Split { Train, Validation, Test };
const char* splitName(Split s);

struct DatasetClip {
  std::string name;
  size_t frames = 0;
  Split split = Split::Train;
  std::map<std::string, std::string> source;  // where it came from: files, tools and their versions
};

struct DatasetSpeaker {
  std::string name;
  bool synthetic = false;
  std::string style;  // synthetic speakers: the style file's JSON, verbatim
  std::vector<DatasetClip> clips;
  PoseNormalization poses;  // over the speaker's training clips
};

struct FeatureNormalization {
  std::vector<float> mean, std;  // per feature dimension
};

struct DatasetInfo {
  int version = kDatasetFormatVersion;
  int fpsNum = 30, fpsDen = 1;
  std::string featureType = "posetalk-speech-29";
  int featureDims = 29;
  std::string model = "builtin";  // the morphable model the coefficients drive
  int identityDims = 0, expressionDims = 0;
  std::vector<std::string> expressionNames;
  uint64_t splitSeed = 0;
  int filterHalfWidth = 3;  // Eq. 1's m, frames
  double filterSigma = 1.5;  // frames
  std::string createdBy;  // "posetalk 0.1.0"
  FeatureNormalization features;
  std::vector<DatasetSpeaker> speakers;

  double fps() const { return double(fpsNum) / fpsDen; }
  const DatasetSpeaker* speaker(const std::string& name) const;
  // Speaker names in manifest order (a speaker's index is its class label).
  std::vector<std::string> speakerNames() const;
};

struct ClipArrays {
  NpyArray features, poses, posesTracked, coefficients;
  NpyArray posesClean;  // empty unless synthetic
};

// Reads and checks the manifest: a missing one, a newer format version or a
// malformed key is an Error naming the file and key.
DatasetInfo readDataset(const std::string& dir);
std::string clipPath(const std::string& dir, const std::string& speaker, const std::string& clip);
// Reads a clip's arrays and checks their shapes against the manifest.
ClipArrays readClip(const std::string& dir, const DatasetInfo& info, const DatasetSpeaker& speaker,
                    const DatasetClip& clip);

// The 7/1/2 split by clip: the clips ordered by a hash of (seed, name) and
// cut at 70% and 80%. With three or more clips, validation and test get at
// least one each. Depends only on the names and the seed.
std::vector<Split> assignSplits(const std::vector<std::string>& clipNames, uint64_t seed);

class DatasetBuilder {
 public:
  // A new dataset at `dir`: it must not exist, unless `replace`, in which
  // case the old one is swapped out only when the new one is complete.
  static DatasetBuilder create(const std::string& dir, DatasetInfo settings, bool replace);
  // Adds to an existing dataset (or creates it with `settingsIfNew`).
  static DatasetBuilder extend(const std::string& dir, const DatasetInfo& settingsIfNew);
  DatasetBuilder(DatasetBuilder&&) noexcept;
  ~DatasetBuilder();  // an uncommitted build leaves nothing behind

  const DatasetInfo& info() const;
  // Stages one clip. `audio16k` is its sound; the arrays must all have
  // `frames` rows. `textFiles` (name -> content) go into the clip's folder
  // too (a transcript). Throws if the clip exists or shapes disagree.
  void addClip(const std::string& speaker, const std::string& clip, const std::vector<float>& audio16k,
               const ClipArrays& arrays, const std::map<std::string, std::string>& source, bool synthetic = false,
               const std::string& style = "", const std::map<std::string, std::string>& textFiles = {});
  // Recomputes splits and statistics and makes the staged clips part of the
  // dataset. Returns the manifest written.
  DatasetInfo commit();

 private:
  struct Impl;
  explicit DatasetBuilder(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace posetalk
