#include "src/data/tracker_import.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "src/audio/audio_decoder.h"
#include "src/audio/phonetic_features.h"
#include "src/audio/speech_features.h"
#include "src/core/csv.h"
#include "src/core/error.h"
#include "src/core/input_file.h"
#include "src/data/pose_csv.h"
#include "src/face/mat_reader.h"

namespace posetalk {
namespace fs = std::filesystem;

namespace {

// "frame_10.mat" after "frame_9.mat": digit runs compare as numbers.
bool naturalLess(const std::string& a, const std::string& b) {
  size_t i = 0, j = 0;
  while (i < a.size() && j < b.size()) {
    if (std::isdigit(static_cast<unsigned char>(a[i])) && std::isdigit(static_cast<unsigned char>(b[j]))) {
      size_t i2 = i, j2 = j;
      while (i2 < a.size() && std::isdigit(static_cast<unsigned char>(a[i2]))) ++i2;
      while (j2 < b.size() && std::isdigit(static_cast<unsigned char>(b[j2]))) ++j2;
      const std::string na = a.substr(i, i2 - i), nb = b.substr(j, j2 - j);
      const std::string ta = na.substr(std::min(na.find_first_not_of('0'), na.size()));
      const std::string tb = nb.substr(std::min(nb.find_first_not_of('0'), nb.size()));
      if (ta.size() != tb.size()) return ta.size() < tb.size();
      if (ta != tb) return ta < tb;
      i = i2, j = j2;
    } else {
      if (a[i] != b[j]) return a[i] < b[j];
      ++i, ++j;
    }
  }
  return a.size() - i < b.size() - j;
}

void checkFinite(const std::vector<float>& v, const std::string& file, const char* what) {
  for (float x : v) {
    if (!std::isfinite(x)) fail("{}: {} holds a NaN or infinite value", file, what);
  }
}

// One 257-vector: id 0:80, exp 80:144 kept.
void append257(FaceCoefficients& c, const std::vector<float>& v, const std::string& file) {
  if (v.size() != size_t(kDeep3dCoefficients)) {
    fail("{}: has {} values, expected Deep3DFaceRecon's {} (id, exp, tex, angle, gamma, trans)", file, v.size(),
         kDeep3dCoefficients);
  }
  checkFinite(v, file, "the coefficients");
  c.values.data.insert(c.values.data.end(), v.begin(), v.begin() + kDeep3dIdentity + kDeep3dExpression);
}

void appendMat(FaceCoefficients& c, const std::string& file) {
  const MatReader mat(file);
  const char* kind = "a Deep3DFaceRecon coefficient file";
  const std::vector<double> id = mat.vector("id", kind), exp = mat.vector("exp", kind);
  const std::pair<const char*, size_t> optional[] = {{"angle", 3}, {"trans", 3}, {"gamma", 27}};
  for (const auto& [name, size] : optional) {
    const MatMatrix m = mat.matrix(name, false, kind);
    if (!m.empty() && m.data.size() != size) fail("{}: {} has {} values, expected {}", file, name, m.data.size(), size);
  }
  // An empty id or exp (a 0x0 matrix) would make rows of no width.
  if (id.empty() || exp.empty()) fail("{}: id has {} and exp {} values, expected some of each", file, id.size(), exp.size());
  if (c.identityDims == 0) c.identityDims = int(id.size()), c.expressionDims = int(exp.size());
  if (id.size() != size_t(c.identityDims) || exp.size() != size_t(c.expressionDims)) {
    fail("{}: id has {} and exp {} values, but the first frame's had {} and {}", file, id.size(), exp.size(),
         c.identityDims, c.expressionDims);
  }
  std::vector<float> row(id.begin(), id.end());
  row.insert(row.end(), exp.begin(), exp.end());
  checkFinite(row, file, "id or exp");
  c.values.data.insert(c.values.data.end(), row.begin(), row.end());
}

std::vector<float> readTextVector(const std::string& file) {
  requireRegularFile(file, "text file of coefficients");
  std::ifstream f(file);
  std::vector<float> v;
  std::string token;
  while (f >> token) {
    char* end = nullptr;
    const float x = std::strtof(token.c_str(), &end);
    if (*end != '\0') fail("{}: \"{}\" is not a number", file, printableCell(token));
    v.push_back(x);
  }
  return v;
}

}  // namespace

FaceCoefficients readDeep3dCoefficients(const std::string& path) {
  FaceCoefficients c;
  if (fs::is_regular_file(path) && fs::path(path).extension() == ".npy") {
    const NpyArray a = readNpy(path);
    if (a.shape.size() != 2 || a.cols() != size_t(kDeep3dCoefficients)) {
      fail("--coeffs {}: expected a [frames, {}] array of Deep3DFaceRecon coefficients", path, kDeep3dCoefficients);
    }
    c.identityDims = kDeep3dIdentity, c.expressionDims = kDeep3dExpression;
    for (size_t t = 0; t < a.rows(); ++t) {
      append257(c, std::vector<float>(a.data.begin() + long(t * a.cols()), a.data.begin() + long((t + 1) * a.cols())),
                path);
    }
    c.source = "[T, 257] .npy";
  } else if (fs::is_directory(path)) {
    std::vector<std::string> files;
    for (const auto& e : fs::directory_iterator(path)) {
      const std::string ext = e.path().extension().string();
      if (e.is_regular_file() && (ext == ".mat" || ext == ".npy" || ext == ".txt")) files.push_back(e.path().string());
    }
    std::sort(files.begin(), files.end(), naturalLess);
    if (files.empty()) fail("--coeffs {}: holds no .mat, .npy or .txt coefficient files", path);
    const std::string ext = fs::path(files[0]).extension().string();
    for (const std::string& f : files) {
      if (fs::path(f).extension() != ext) fail("--coeffs {}: mixes {} and {} files", path, ext, fs::path(f).extension().string());
      if (ext == ".mat") {
        appendMat(c, f);
      } else {
        c.identityDims = kDeep3dIdentity, c.expressionDims = kDeep3dExpression;
        append257(c, ext == ".npy" ? readNpy(f).data : readTextVector(f), f);
      }
    }
    c.source = "per-frame " + ext;
  } else {
    fail("--coeffs {}: expected a folder of per-frame .mat/.npy/.txt files or a [T, 257] .npy", path);
  }
  const size_t width = size_t(c.identityDims + c.expressionDims);
  c.values.shape = {c.values.data.size() / width, width};
  return c;
}

TrackerImportResult importTrackedVideo(const TrackerImportOptions& o) {
  // Read and check everything before the dataset is touched.
  const PoseSequence tracked = readPoseCsv(o.openface);
  const FaceCoefficients coeffs = readDeep3dCoefficients(o.coefficients);
  const size_t frames = tracked.poses.size();
  if (coeffs.values.rows() != frames) {
    fail("--coeffs {}: has {} frames but --openface {} has {}; they must come from the same video", o.coefficients,
         coeffs.values.rows(), o.openface, frames);
  }
  const FrameRate rate = probeVideoFrameRate(o.video);
  if (rate.num <= 0) fail("--video {}: has no video stream to take the frame rate from", o.video);
  const double fps = double(rate.num) / rate.den;
  const std::vector<float> audio = AudioDecoder::decodeAll(o.video, {kAnalysisSampleRate, 1});
  const double seconds = double(audio.size()) / kAnalysisSampleRate;
  const auto audioFrames = size_t(std::ceil(seconds * fps - 1e-6));
  const double tolerance = 2.0 + 0.005 * double(frames);
  if (std::abs(double(audioFrames) - double(frames)) > tolerance) {
    fail("--video {}: its audio lasts {} frames ({:.2f} s at {:.3f} fps) but --openface {} has {} frames", o.video,
         audioFrames, seconds, fps, o.openface, frames);
  }
  // A new dataset hears the phonetic features; an existing one keeps its own.
  const std::string featureType = fs::exists(fs::path(o.dataset) / "dataset.json") ? readDataset(o.dataset).featureType
                                                                                    : kPhoneticFeatureType;
  NpyArray features = featuresOfType(featureType, audio, rate.num, rate.den);
  const size_t fd = features.cols();
  features.data.resize(frames * fd);  // the audio may be a frame longer or shorter
  for (size_t t = features.rows(); t < frames; ++t) {
    std::copy_n(&features.data[(features.rows() - 1) * fd], fd, &features.data[t * fd]);
  }
  features.shape = {frames, fd};

  DatasetInfo settings;
  settings.fpsNum = rate.num, settings.fpsDen = rate.den;
  settings.model = coeffs.identityDims == kDeep3dIdentity && coeffs.expressionDims == kDeep3dExpression
                       ? "bfm-deep3dfacerecon"
                       : "deep3dfacerecon";
  settings.identityDims = coeffs.identityDims;
  settings.expressionDims = coeffs.expressionDims;
  for (int k = 0; k < coeffs.expressionDims; ++k) settings.expressionNames.push_back(fmt::format("exp{:02d}", k));
  settings.splitSeed = o.splitSeed;
  settings.featureType = featureType;
  settings.featureDims = featureDimsOfType(featureType);
  settings.filterHalfWidth = o.filterHalfWidth, settings.filterSigma = o.filterSigma;
  settings.createdBy = "posetalk " POSETALK_VERSION;
  DatasetBuilder builder = DatasetBuilder::extend(o.dataset, settings);
  const DatasetInfo& info = builder.info();
  if (info.fpsNum * int64_t(rate.den) != int64_t(rate.num) * info.fpsDen) {
    fail("--video {}: runs at {:.3f} fps but dataset {} is at {:.3f} fps", o.video, fps, o.dataset, info.fps());
  }
  if (info.identityDims != coeffs.identityDims || info.expressionDims != coeffs.expressionDims) {
    fail("--coeffs {}: has {} identity + {} expression coefficients, dataset {} holds {} + {} ({})", o.coefficients,
         coeffs.identityDims, coeffs.expressionDims, o.dataset, info.identityDims, info.expressionDims, info.model);
  }

  // Clips: tracked stretches (success = 1), cut again at frame gaps and jumps.
  TrackerImportResult result;
  constexpr double kDeg = M_PI / 180.0;
  const std::string stem = fs::path(o.video).stem().string();
  size_t i = 0;
  int index = 0;
  while (i < frames) {
    while (i < frames && !tracked.success[i]) ++i, ++result.framesDropped;
    size_t j = i;
    while (j < frames && tracked.success[j]) ++j;
    if (j == i) break;
    const std::vector<HeadPose> run(tracked.poses.begin() + long(i), tracked.poses.begin() + long(j));
    const std::vector<long> numbers(tracked.frames.begin() + long(i), tracked.frames.begin() + long(j));
    for (const ClipRange& piece : cutAtDiscontinuities(run, numbers, float(o.maxAngleJump * kDeg), float(o.maxTranslationJump))) {
      const size_t a = i + piece.begin, b = i + piece.end, n = b - a;
      if (n < size_t(o.minFrames)) {
        result.framesDropped += n;
        continue;
      }
      ClipArrays arrays;
      const std::vector<HeadPose> raw(tracked.poses.begin() + long(a), tracked.poses.begin() + long(b));
      arrays.posesTracked = posesToNpy(raw);
      arrays.poses = posesToNpy(gaussianFilterPoses(raw, o.filterHalfWidth, o.filterSigma));
      auto rows = [&](const NpyArray& x) {
        NpyArray y;
        y.shape = {n, x.cols()};
        y.data.assign(x.data.begin() + long(a * x.cols()), x.data.begin() + long(b * x.cols()));
        return y;
      };
      arrays.features = rows(features);
      arrays.coefficients = rows(coeffs.values);
      const auto s0 = std::min(audio.size(), size_t(std::llround(double(a) / fps * kAnalysisSampleRate)));
      const auto s1 = std::min(audio.size(), size_t(std::llround(double(b) / fps * kAnalysisSampleRate)));
      const std::vector<float> sound(audio.begin() + long(s0), audio.begin() + long(s1));
      const std::string name = fmt::format("{}_{:02d}", stem, ++index);
      builder.addClip(o.speaker, name, sound, arrays,
                      {{"video", fs::absolute(o.video).string()},
                       {"video_frames", fmt::format("{}-{}", tracked.frames[a], tracked.frames[b - 1])},
                       {"poses", "OpenFace FeatureExtraction CSV " + fs::absolute(o.openface).string()},
                       {"coefficients", "Deep3DFaceRecon " + coeffs.source + " " + fs::absolute(o.coefficients).string()},
                       {"importer", "posetalk " POSETALK_VERSION " dataset import"}});
      result.clips.push_back(name);
      result.framesKept += n;
    }
    i = j;
  }
  if (result.clips.empty()) {
    fail("--openface {}: no tracked stretch of at least {} frames (success = 1, no jumps); nothing was imported",
         o.openface, o.minFrames);
  }
  result.dataset = builder.commit();
  return result;
}

}  // namespace posetalk
