#include "src/eval/video_eval.h"

#include <dlib/image_processing/frontal_face_detector.h>
#include <dlib/image_processing/shape_predictor.h>
#include <dlib/image_transforms/interpolation.h>
#include <dlib/image_transforms/spatial_filtering.h>
#include <fmt/format.h>

#include <Eigen/Dense>
#include <Eigen/Geometry>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>
#include <future>
#include <limits>
#include <mutex>
#include <numeric>
#include <thread>

#include "src/audio/audio_decoder.h"
#include "src/core/error.h"
#include "src/core/input_file.h"
#include "src/core/progress.h"
#include "src/face/head_pose.h"
#include "src/video/video_reader.h"

namespace posetalk {

namespace {

constexpr const char* kLandmarkEnv = "POSETALK_DLIB_LANDMARKS";
// The detector's window is 80x80 px; faces scaled to about 100 px are found
// reliably and cost a fraction of a full-resolution scan of a large frame.
constexpr float kDetectFaceWidth = 100.0f;
// The predictor runs on the face box resampled to this width (pixels), with
// this much of the box's width around it and a Gaussian blur of this sigma
// (pixels of the resampled face: 3% of its width); see landmarksIn.
constexpr double kPredictFaceWidth = 100.0;
constexpr double kPredictMargin = 0.25;
constexpr double kPredictBlur = 3.0;
// A missed detection borrows the last detected box for the landmarks only
// this many frames later (a blink of the detector, not a lost face).
constexpr int kTrackFrames = 5;
constexpr double kPi = 3.14159265358979323846;

// dlib's shape_predictor, read from the same file, but evaluated to sub-pixel
// landmarks: dlib rounds its output to whole pixels, which at an interocular
// distance of 40 px (a 256 px frame) is a step of 0.025 in mouth opening,
// a third of a speaking mouth's amplitude. Same fields and format as
// dlib::shape_predictor's serialization (version 1).
struct ShapeModel {
  dlib::matrix<float, 0, 1> initialShape;
  std::vector<std::vector<dlib::impl::regression_tree>> forests;
  std::vector<std::vector<unsigned long>> anchorIdx;
  std::vector<std::vector<dlib::vector<float, 2>>> deltas;

  template <typename Image>
  FaceLandmarks predict(const Image& img, const dlib::rectangle& rect) const {
    dlib::matrix<float, 0, 1> shape = initialShape;
    std::vector<float> pixels;
    for (size_t level = 0; level < forests.size(); ++level) {
      dlib::impl::extract_feature_pixel_values(img, rect, shape, initialShape, anchorIdx[level], deltas[level], pixels);
      unsigned long leaf = 0;
      // A plain loop: dlib's matrix += goes through BLAS (saxpy) for every one
      // of the ~7000 trees, which costs more than the addition itself.
      float* s = &shape(0);
      const long n = shape.size();
      for (const dlib::impl::regression_tree& tree : forests[level]) {
        const float* d = &tree(pixels, leaf)(0);
        for (long k = 0; k < n; ++k) s[k] += d[k];
      }
    }
    const dlib::point_transform_affine toImage = dlib::impl::unnormalizing_tform(rect);
    FaceLandmarks out;
    for (size_t i = 0; i < out.size(); ++i) {
      const dlib::vector<double, 2> p = toImage(dlib::impl::location(shape, i));
      out[i] = Eigen::Vector2f(float(p.x()), float(p.y()));
    }
    return out;
  }
};

void greyFromRgb(const uint8_t* rgb, size_t pixels, uint8_t* grey) {
  for (size_t i = 0; i < pixels; ++i, rgb += 3) {
    grey[i] = uint8_t((77 * rgb[0] + 150 * rgb[1] + 29 * rgb[2] + 128) >> 8);  // BT.601 luma
  }
}

// Resamples the region of a grey image whose top-left corner is (x0, y0)
// into an image of outW x outH pixels, each `1 / scale` source pixels wide:
// shrinking averages the source pixels an output pixel covers (a bilinear
// shrink by 3x aliases the fine texture HOG and the predictor look at),
// enlarging interpolates bilinearly. Outside the image the edge repeats.
void resampleRegion(const uint8_t* src, int w, int h, double x0, double y0, double scale, int outW, int outH,
                    dlib::array2d<unsigned char>& dst) {
  struct Taps {
    int first = 0;
    std::vector<float> weights;
  };
  auto taps = [scale](double origin, int size, int out) {
    std::vector<Taps> t(static_cast<size_t>(out));
    const double step = 1.0 / scale;
    for (int o = 0; o < out; ++o) {
      Taps& tap = t[size_t(o)];
      std::vector<std::pair<int, float>> raw;
      if (step > 1) {
        const double a = origin + o * step, b = a + step;
        for (int s = int(std::floor(a)); s < int(std::ceil(b)); ++s) {
          raw.emplace_back(s, float((std::min(b, s + 1.0) - std::max(a, double(s))) / step));
        }
      } else {
        const double centre = origin + (o + 0.5) * step - 0.5;
        const int s = int(std::floor(centre));
        const float f = float(centre - s);
        raw = {{s, 1 - f}, {s + 1, f}};
      }
      // Clamp to the image: repeated edge pixels add to the edge's weight.
      tap.first = std::clamp(raw.front().first, 0, size - 1);
      const int last = std::clamp(raw.back().first, 0, size - 1);
      tap.weights.assign(size_t(last - tap.first + 1), 0.0f);
      for (const auto& [s, wgt] : raw) tap.weights[size_t(std::clamp(s, 0, size - 1) - tap.first)] += wgt;
    }
    return t;
  };
  const std::vector<Taps> tx = taps(x0, w, outW), ty = taps(y0, h, outH);
  // Vertical pass over the columns the output needs, then horizontal.
  const int left = tx.front().first, right = tx.back().first + int(tx.back().weights.size());
  std::vector<float> column(static_cast<size_t>(w));
  dst.set_size(outH, outW);
  for (int y = 0; y < outH; ++y) {
    const Taps& t = ty[size_t(y)];
    std::fill(column.begin() + left, column.begin() + right, 0.0f);
    for (size_t k = 0; k < t.weights.size(); ++k) {
      const uint8_t* line = src + size_t(t.first + int(k)) * size_t(w);
      const float wgt = t.weights[k];
      for (int x = left; x < right; ++x) column[size_t(x)] += wgt * line[x];
    }
    for (int x = 0; x < outW; ++x) {
      const Taps& u = tx[size_t(x)];
      float sum = 0;
      for (size_t k = 0; k < u.weights.size(); ++k) sum += u.weights[k] * column[size_t(u.first) + k];
      dst[y][x] = uint8_t(std::clamp(std::lround(sum), 0L, 255L));
    }
  }
}

Eigen::Vector2f meanOf(const FaceLandmarks& p, int first, int last) {
  Eigen::Vector2f m = Eigen::Vector2f::Zero();
  for (int i = first; i <= last; ++i) m += p[size_t(i)];
  return m / float(last - first + 1);
}

double pearson(const std::vector<double>& x, const std::vector<double>& y) {
  const size_t n = x.size();
  if (n < 3) return 0;
  const double mx = std::accumulate(x.begin(), x.end(), 0.0) / n, my = std::accumulate(y.begin(), y.end(), 0.0) / n;
  double sxy = 0, sxx = 0, syy = 0;
  for (size_t i = 0; i < n; ++i) {
    sxy += (x[i] - mx) * (y[i] - my);
    sxx += (x[i] - mx) * (x[i] - mx);
    syy += (y[i] - my) * (y[i] - my);
  }
  if (sxx <= 0 || syy <= 0) return 0;
  return sxy / std::sqrt(sxx * syy);
}

struct MeanStd {
  double mean = 0, std = 0;
};
MeanStd meanStd(const std::vector<double>& v) {
  MeanStd r;
  if (v.empty()) return r;
  r.mean = std::accumulate(v.begin(), v.end(), 0.0) / double(v.size());
  double ss = 0;
  for (double x : v) ss += (x - r.mean) * (x - r.mean);
  r.std = std::sqrt(ss / double(v.size()));
  return r;
}

// Speech energy of each video frame: RMS (dB) over [i/fps - 1/(2 fps), i/fps + 1/(2 fps)).
std::vector<float> frameEnergyDb(const std::vector<float>& samples, int frames, double fps) {
  std::vector<float> out(static_cast<size_t>(frames));
  const double rate = kAnalysisSampleRate;
  for (int i = 0; i < frames; ++i) {
    const long a = std::max(0L, long(std::lround((i - 0.5) / fps * rate)));
    const long b = std::min(long(samples.size()), long(std::lround((i + 0.5) / fps * rate)));
    double ss = 0;
    for (long k = a; k < b; ++k) ss += double(samples[size_t(k)]) * samples[size_t(k)];
    const double meanSquare = b > a ? ss / double(b - a) : 0.0;
    out[size_t(i)] = float(10.0 * std::log10(meanSquare + 1e-10));  // -100 dB: digital silence
  }
  return out;
}

template <typename F>
void parallelFor(int count, int threads, F&& body) {
  threads = std::max(1, std::min(threads, count));
  if (threads == 1) {
    for (int i = 0; i < count; ++i) body(i);
    return;
  }
  std::atomic<int> next{0};
  std::vector<std::thread> pool;
  std::mutex errorMutex;
  std::exception_ptr error;
  for (int t = 0; t < threads; ++t) {
    pool.emplace_back([&] {
      try {
        for (int i; (i = next++) < count;) body(i);
      } catch (...) {
        std::lock_guard<std::mutex> lock(errorMutex);
        if (!error) error = std::current_exception();
        next = count;
      }
    });
  }
  for (std::thread& t : pool) t.join();
  if (error) std::rethrow_exception(error);
}

}  // namespace

std::string dlibLandmarkModelPath() {
  const char* env = std::getenv(kLandmarkEnv);
  if (env && *env) return env;
  return "/usr/share/dlib/shape_predictor_68_face_landmarks.dat";
}

// ---------------------------------------------------------------------------
// FaceLandmarker

struct FaceLandmarker::Impl {
  std::string path;
  ShapeModel shape;
  // dlib's object_detector keeps scratch state in operator(), so each
  // concurrent call takes a detector of its own from this pool.
  mutable std::mutex poolMutex;
  mutable std::vector<std::unique_ptr<dlib::frontal_face_detector>> pool;

  std::unique_ptr<dlib::frontal_face_detector> takeDetector() const {
    {
      std::lock_guard<std::mutex> lock(poolMutex);
      if (!pool.empty()) {
        auto d = std::move(pool.back());
        pool.pop_back();
        return d;
      }
    }
    return std::make_unique<dlib::frontal_face_detector>(dlib::get_frontal_face_detector());
  }
  void giveBack(std::unique_ptr<dlib::frontal_face_detector> d) const {
    std::lock_guard<std::mutex> lock(poolMutex);
    pool.push_back(std::move(d));
  }
};

FaceLandmarker::FaceLandmarker(const std::string& modelPath) : impl_(std::make_unique<Impl>()) {
  impl_->path = modelPath;
  const bool fromEnv = std::getenv(kLandmarkEnv) && modelPath == std::getenv(kLandmarkEnv);
  const std::string named = fromEnv ? fmt::format("{} (${})", modelPath, kLandmarkEnv) : modelPath;
  std::error_code ec;
  if (std::filesystem::exists(modelPath, ec)) requireRegularFile(modelPath, "dlib shape predictor (.dat file)");
  if (!std::filesystem::is_regular_file(modelPath, ec)) {
    fail("{}: no such dlib 68-point shape predictor (install libdlib-data, or set ${} to the .dat file)", named,
         kLandmarkEnv);
  }
  std::ifstream in(modelPath, std::ios::binary);
  if (!in) fail("{}: cannot be opened for reading", named);
  try {
    int version = 0;
    dlib::deserialize(version, in);
    if (version != 1) fail("{}: not a dlib shape predictor (format version {}, expected 1)", named, version);
    ShapeModel& m = impl_->shape;
    dlib::deserialize(m.initialShape, in);
    dlib::deserialize(m.forests, in);
    dlib::deserialize(m.anchorIdx, in);
    dlib::deserialize(m.deltas, in);
  } catch (const Error&) {
    throw;
  } catch (const dlib::serialization_error& e) {
    fail("{}: not a dlib shape predictor ({})", named, std::string(e.what()).substr(0, 120));
  } catch (const std::exception&) {  // bad_alloc, length_error: sizes read from garbage
    fail("{}: not a dlib shape predictor (damaged or truncated)", named);
  }
  const ShapeModel& m = impl_->shape;
  if (m.initialShape.size() != 2 * 68 || m.forests.empty() || m.forests.size() != m.anchorIdx.size() ||
      m.forests.size() != m.deltas.size()) {
    fail("{}: a shape predictor of {} points, expected dlib's 68-point face landmarks", named, m.initialShape.size() / 2);
  }
  // Parts of the file the predictor indexes without checks.
  for (size_t level = 0; level < m.forests.size(); ++level) {
    if (m.anchorIdx[level].size() != m.deltas[level].size()) fail("{}: damaged shape predictor (cascade {})", named, level);
    for (unsigned long a : m.anchorIdx[level]) {
      if (a >= 68) fail("{}: damaged shape predictor (cascade {})", named, level);
    }
    for (const dlib::impl::regression_tree& tree : m.forests[level]) {
      if (tree.leaf_values.size() != tree.splits.size() + 1) fail("{}: damaged shape predictor (cascade {})", named, level);
      for (const auto& s : tree.splits) {
        if (s.idx1 >= m.deltas[level].size() || s.idx2 >= m.deltas[level].size()) {
          fail("{}: damaged shape predictor (cascade {})", named, level);
        }
      }
      for (const auto& leaf : tree.leaf_values) {
        if (leaf.size() != m.initialShape.size()) fail("{}: damaged shape predictor (cascade {})", named, level);
      }
    }
  }
}

FaceLandmarker::~FaceLandmarker() = default;

const std::string& FaceLandmarker::modelPath() const { return impl_->path; }

FaceLandmarker::Result FaceLandmarker::find(const uint8_t* grey, int width, int height, float detectScale) const {
  Result r;
  if (detectScale <= 0) detectScale = 1;
  dlib::array2d<unsigned char> scan;
  if (std::abs(detectScale - 1.0f) > 1e-3f) {
    resampleRegion(grey, width, height, 0, 0, detectScale, std::max(1, int(std::lround(width * detectScale))),
                   std::max(1, int(std::lround(height * detectScale))), scan);
  } else {
    scan.set_size(height, width);
    std::copy(grey, grey + size_t(width) * size_t(height), &scan[0][0]);
  }
  std::vector<dlib::rect_detection> found;
  {
    std::unique_ptr<dlib::frontal_face_detector> detector = impl_->takeDetector();
    (*detector)(scan, found, 0.0);
    impl_->giveBack(std::move(detector));
  }
  if (found.empty()) return r;
  // The largest face: a talking-head video is about the nearest person.
  const auto best = std::max_element(found.begin(), found.end(), [](const auto& a, const auto& b) {
    return a.rect.area() < b.rect.area();
  });
  const float sx = float(width) / float(scan.nc()), sy = float(height) / float(scan.nr());
  r.detected = true;
  r.box = {float(best->rect.left()) * sx, float(best->rect.top()) * sy, float(best->rect.right() + 1) * sx,
           float(best->rect.bottom() + 1) * sy};
  r.points = landmarksIn(grey, width, height, r.box);
  r.hasLandmarks = true;
  return r;
}

FaceLandmarks FaceLandmarker::landmarksIn(const uint8_t* grey, int width, int height,
                                          const std::array<float, 4>& box) const {
  // The face resampled to a fixed size and smoothed: the predictor compares
  // single pixels, and on sharp or noisy frames (a ray tracer's per-frame
  // sampling noise, sensor noise, compression) its inner-lip points jump
  // between frames by more than a speaking mouth moves. At a fixed size the
  // smoothing is the same fraction of the face at any resolution.
  const double bw = std::max(1.0f, box[2] - box[0]), scale = kPredictFaceWidth / bw;
  const double x0 = box[0] - kPredictMargin * bw, y0 = box[1] - kPredictMargin * bw;
  const int side = int(std::lround((1 + 2 * kPredictMargin) * kPredictFaceWidth));
  const int tall = int(std::lround((box[3] - box[1] + 2 * kPredictMargin * bw) * scale));
  dlib::array2d<unsigned char> crop, smooth;
  resampleRegion(grey, width, height, x0, y0, scale, side, std::max(1, tall), crop);
  dlib::gaussian_blur(crop, smooth, kPredictBlur);
  const dlib::rectangle rect(std::lround((box[0] - x0) * scale), std::lround((box[1] - y0) * scale),
                             std::lround((box[2] - x0) * scale) - 1, std::lround((box[3] - y0) * scale) - 1);
  FaceLandmarks p = impl_->shape.predict(smooth, rect);
  // dlib's coordinates are pixel centres; the crop's pixel u covers
  // [x0 + u / scale, x0 + (u + 1) / scale) in the frame.
  for (Eigen::Vector2f& q : p) {
    q.x() = float(x0 + (q.x() + 0.5) / scale - 0.5);
    q.y() = float(y0 + (q.y() + 0.5) / scale - 0.5);
  }
  return p;
}

FaceLandmarker::Result FaceLandmarker::findRgb(const uint8_t* rgb, int width, int height) const {
  std::vector<uint8_t> grey(size_t(width) * height);
  greyFromRgb(rgb, grey.size(), grey.data());
  Result r = find(grey.data(), width, height, 1.0f);
  if (!r.detected && std::max(width, height) <= 480) r = find(grey.data(), width, height, 2.0f);
  return r;
}

// ---------------------------------------------------------------------------
// Measures of one face

float mouthOpening(const FaceLandmarks& p) {
  const float gap = ((p[61] - p[67]).norm() + (p[62] - p[66]).norm() + (p[63] - p[65]).norm()) / 3.0f;
  const float eyes = (meanOf(p, 36, 41) - meanOf(p, 42, 47)).norm();
  return eyes > 0 ? gap / eyes : 0.0f;
}

const std::array<Eigen::Vector3f, kPoseLandmarkCount>& builtinHeadLandmarks() {
  // Made by video_eval_test's TemplateMatchesTheBuiltinHead (run it with
  // POSETALK_PRINT_TEMPLATE=1 to print a new table): the built-in head,
  // neutral, in the default scene at 512x512, rendered frontally, turned by
  // +-10 and +-20 degrees of yaw and tilted by +-10 of pitch; dlib's
  // landmarks in the seven renders triangulated (least squares, the
  // renderer's camera). Triangulated rather than back-projected from the
  // frontal view: the landmarks at the brows' ends, the nostrils and the eye
  // corners slide over the surface as the head turns, and the points that
  // explain where dlib puts them in every view make the angles read true
  // (back-projected, yaw read 20-30% large).
  static const std::array<Eigen::Vector3f, kPoseLandmarkCount> points = {{
      {-55.40f, 28.65f, 69.32f},  // 17
      {-45.97f, 34.63f, 78.68f},  // 18
      {-34.67f, 36.33f, 85.43f},  // 19
      {-22.85f, 35.70f, 90.89f},  // 20
      {-11.91f, 32.21f, 95.03f},  // 21
      {13.41f, 31.94f, 99.42f},  // 22
      {24.53f, 35.77f, 93.39f},  // 23
      {36.53f, 36.50f, 85.11f},  // 24
      {48.06f, 34.74f, 76.92f},  // 25
      {57.60f, 28.96f, 69.91f},  // 26
      {0.68f, 14.84f, 98.91f},  // 27
      {0.34f, 4.65f, 104.19f},  // 28
      {-0.02f, -5.37f, 110.34f},  // 29
      {-0.34f, -15.59f, 116.37f},  // 30
      {-11.64f, -28.69f, 100.25f},  // 31
      {-5.83f, -29.94f, 103.32f},  // 32
      {-0.00f, -30.82f, 105.01f},  // 33
      {5.94f, -29.97f, 102.46f},  // 34
      {11.69f, -28.89f, 98.26f},  // 35
      {-41.23f, 13.06f, 79.32f},  // 36
      {-33.79f, 17.29f, 82.61f},  // 37
      {-25.09f, 16.97f, 83.43f},  // 38
      {-18.36f, 11.28f, 81.96f},  // 39
      {-25.75f, 8.69f, 83.84f},  // 40
      {-34.38f, 8.88f, 83.12f},  // 41
      {19.48f, 11.29f, 84.42f},  // 42
      {26.48f, 17.39f, 84.48f},  // 43
      {35.32f, 17.61f, 83.39f},  // 44
      {43.15f, 13.74f, 79.70f},  // 45
      {36.16f, 9.38f, 83.97f},  // 46
      {27.32f, 8.84f, 85.27f},  // 47
  }};
  return points;
}

LandmarkPose fitHeadPose(const FaceLandmarks& points, int width, int height, double fovDegrees) {
  const auto& model = builtinHeadLandmarks();
  constexpr int n = kPoseLandmarkCount;
  const double focal = 0.5 * height / std::tan(0.5 * fovDegrees * kPi / 180.0);
  // Pixel corners, as the camera model has them (dlib's points are centres).
  Eigen::Matrix<double, 3, n> X;
  Eigen::Matrix<double, 2, n> x;
  for (int j = 0; j < n; ++j) {
    X.col(j) = model[size_t(j)].cast<double>();
    x.col(j) = points[size_t(kPoseLandmarkFirst + j)].cast<double>() + Eigen::Vector2d(0.5 - 0.5 * width, 0.5 - 0.5 * height);
  }
  const Eigen::Vector3d Xc = X.rowwise().mean();
  const Eigen::Vector2d xc = x.rowwise().mean();
  auto rotationOf = [](double pitch, double yaw, double roll) {
    HeadPose p;
    p.pitch = float(pitch), p.yaw = float(yaw), p.roll = float(roll);
    return Eigen::Matrix3d(poseToTransform(p).linear().cast<double>());  // R * F, head_pose.h
  };

  // Start: the scaled-orthographic solution. The linear affine fit of the
  // centred points, x = A X, its rows made orthonormal; s is pixels per mm.
  const Eigen::Matrix<double, 3, n> Xm = X.colwise() - Xc;
  const Eigen::Matrix<double, 2, n> xm = x.colwise() - xc;
  const Eigen::Matrix<double, 2, 3> A = (xm * Xm.transpose()) * (Xm * Xm.transpose()).inverse();
  const double s = 0.5 * (A.row(0).norm() + A.row(1).norm());
  const Eigen::Vector3d r1 = A.row(0).transpose().normalized();
  const Eigen::Vector3d r2 = (A.row(1).transpose() - A.row(1).dot(r1) * r1).normalized();
  Eigen::Matrix3d Q;
  Q << r1.transpose(), r2.transpose(), r1.cross(r2).transpose();
  // Q = R * F, so R = Q * F (F is its own inverse); R = Rx Ry Rz.
  const Eigen::Matrix3d R = Q * Eigen::Vector3d(1, -1, -1).asDiagonal();
  Eigen::Matrix<double, 6, 1> q;  // pitch, yaw, roll, tx, ty, tz
  q[0] = std::atan2(-R(1, 2), R(2, 2));
  q[1] = std::asin(std::clamp(R(0, 2), -1.0, 1.0));
  q[2] = std::atan2(-R(0, 1), R(0, 0));
  // The centroid at the depth where its scale is s, on the ray through the image centroid.
  const Eigen::Vector3d c = rotationOf(q[0], q[1], q[2]) * Xc;
  const double depth = focal / s;
  q[3] = xc.x() * depth / focal - c.x();
  q[4] = xc.y() * depth / focal - c.y();
  q[5] = depth - c.z();

  auto residuals = [&](const Eigen::Matrix<double, 6, 1>& p) {
    const Eigen::Matrix<double, 3, n> cam = (rotationOf(p[0], p[1], p[2]) * X).colwise() + p.tail<3>();
    Eigen::Matrix<double, 2 * n, 1> e;
    for (int j = 0; j < n; ++j) {
      const double z = std::max(cam(2, j), 1e-3);
      e[2 * j] = focal * cam(0, j) / z - x(0, j);
      e[2 * j + 1] = focal * cam(1, j) / z - x(1, j);
    }
    return e;
  };
  // Levenberg-Marquardt, numerical Jacobian (6 parameters, 62 residuals).
  Eigen::Matrix<double, 2 * n, 1> e = residuals(q);
  double cost = e.squaredNorm(), lambda = 1e-3;
  for (int iter = 0; iter < 50; ++iter) {
    Eigen::Matrix<double, 2 * n, 6> J;
    for (int k = 0; k < 6; ++k) {
      Eigen::Matrix<double, 6, 1> d = q;
      const double h = k < 3 ? 1e-5 : 1e-3;  // radians, mm
      d[k] += h;
      J.col(k) = (residuals(d) - e) / h;
    }
    const Eigen::Matrix<double, 6, 6> H = J.transpose() * J;
    const Eigen::Matrix<double, 6, 1> g = J.transpose() * e;
    bool improved = false;
    double gain = 0;
    for (int tries = 0; tries < 10 && !improved; ++tries) {
      Eigen::Matrix<double, 6, 6> M = H;
      M.diagonal() *= 1 + lambda;
      const Eigen::Matrix<double, 6, 1> next = q + M.ldlt().solve(-g);
      const Eigen::Matrix<double, 2 * n, 1> en = residuals(next);
      if (en.squaredNorm() < cost) {
        gain = cost - en.squaredNorm();
        q = next, e = en, cost = en.squaredNorm();
        lambda = std::max(lambda * 0.3, 1e-9);
        improved = true;
      } else {
        lambda *= 10;
      }
    }
    if (!improved || gain < 1e-10 * (1 + cost)) break;
  }
  LandmarkPose r;
  r.pitch = float(q[0]), r.yaw = float(q[1]), r.roll = float(q[2]);
  r.tx = float(q[3]), r.ty = float(q[4]), r.tz = float(q[5]);
  r.rmsError = float(std::sqrt(cost / n));
  return r;
}

// ---------------------------------------------------------------------------
// Over the frames

AvSync avSync(const std::vector<float>& mouth, const std::vector<float>& energyDb, const std::vector<bool>& valid,
              int maxOffset) {
  POSETALK_CHECK(mouth.size() == energyDb.size() && mouth.size() == valid.size() && maxOffset >= 0);
  AvSync s;
  const long n = long(mouth.size());
  std::vector<double> a, b;
  for (int k = -maxOffset; k <= maxOffset; ++k) {
    a.clear(), b.clear();
    for (long i = std::max(0L, long(-k)); i < n && i + k < n; ++i) {
      if (!valid[size_t(i + k)]) continue;
      a.push_back(mouth[size_t(i + k)]);
      b.push_back(energyDb[size_t(i)]);
    }
    s.byOffset.push_back(pearson(a, b));
  }
  const auto best = std::max_element(s.byOffset.begin(), s.byOffset.end());  // the first of equals: the most negative
  s.offset = int(best - s.byOffset.begin()) - maxOffset;
  s.correlation = *best;
  s.correlationLag0 = s.byOffset[size_t(maxOffset)];
  std::vector<double> sorted = s.byOffset;
  std::nth_element(sorted.begin(), sorted.begin() + long(sorted.size() / 2), sorted.end());
  s.confidence = s.correlation - sorted[sorted.size() / 2];
  return s;
}

namespace {
// The top of the lowest fifth of the clip's mouth openings; NaN without a face.
float closedBelow(const std::vector<VideoFrameMeasure>& frames) {
  float lo = std::numeric_limits<float>::infinity(), hi = -lo;
  for (const VideoFrameMeasure& f : frames) {
    if (f.hasLandmarks) lo = std::min(lo, f.mouth), hi = std::max(hi, f.mouth);
  }
  return hi >= lo ? lo + 0.2f * (hi - lo) : std::numeric_limits<float>::quiet_NaN();
}
}  // namespace

BilabialClosure bilabialClosure(const std::vector<VideoFrameMeasure>& frames, double fps,
                                const std::vector<PhoneSegment>& phones) {
  BilabialClosure r;
  const float below = closedBelow(frames);
  if (std::isnan(below)) return r;
  const int p = phoneIndex("P"), b = phoneIndex("B"), m = phoneIndex("M");
  const long n = long(frames.size());
  for (const PhoneSegment& s : phones) {
    if (s.phone != p && s.phone != b && s.phone != m) continue;
    // Frames shown during the phone (frame i at i/fps); a phone shorter than
    // a frame gets the frame nearest its middle.
    long first = long(std::ceil(s.start * fps - 1e-9)), last = long(std::ceil(s.end * fps - 1e-9)) - 1;
    if (last < first) first = last = long(std::lround(0.5 * (s.start + s.end) * fps));
    first = std::max(first, 0L), last = std::min(last, n - 1);
    float lowest = std::numeric_limits<float>::infinity();
    for (long i = first; i <= last; ++i) {
      if (frames[size_t(i)].hasLandmarks) lowest = std::min(lowest, frames[size_t(i)].mouth);
    }
    if (!std::isfinite(lowest)) continue;
    ++r.phones;
    if (lowest <= below) ++r.closed;
  }
  return r;
}

VideoEval evaluateVideo(const std::string& path, const FaceLandmarker& landmarker, const VideoEvalOptions& options) {
  const auto t0 = std::chrono::steady_clock::now();
  VideoEval r;
  r.path = path;
  // The sound first: a missing file, a non-media file or a silent video fails
  // here in milliseconds rather than after the frames.
  const std::vector<float> samples = AudioDecoder::decodeAll(path, {kAnalysisSampleRate, 1});
  VideoReader video(path);
  r.width = video.width(), r.height = video.height(), r.fps = video.fps();
  if (!(r.fps > 0)) fail("{}: its video stream has no frame rate", path);
  const int threads = options.threads > 0 ? options.threads : int(std::max(1u, std::thread::hardware_concurrency()));
  const double seconds = double(samples.size()) / kAnalysisSampleRate;
  ProgressBar progress("eval video", int64_t(std::ceil(seconds * r.fps)), "frames", !options.quiet);

  // Frames in batches: decoded in order (the next batch while this one is
  // measured), measured in parallel, each frame on its own, so the figures
  // do not depend on the thread count. The detection scale is fixed from the
  // first detected face (full resolution until then).
  struct Slot {
    std::vector<uint8_t> rgb, grey;
    FaceLandmarker::Result face;
  };
  const int batch = std::max(8, 4 * threads);
  std::array<std::vector<Slot>, 2> slots;
  for (auto& s : slots) s.resize(static_cast<size_t>(batch));
  auto decode = [&video, batch](std::vector<Slot>& into) {
    int got = 0;
    while (got < batch && video.next(into[size_t(got)].rgb)) ++got;
    return got;
  };
  std::vector<FaceLandmarker::Result> faces;
  float scale = 0;  // 0: not yet known
  const size_t pixels = size_t(r.width) * r.height;
  int lastDetected = -1000000;
  std::array<float, 4> lastBox{};
  int got = decode(slots[0]);
  for (int current = 0; got > 0; current = 1 - current) {
    std::future<int> next = std::async(std::launch::async, decode, std::ref(slots[size_t(1 - current)]));
    std::vector<Slot>& batchSlots = slots[size_t(current)];
    auto measure = [&](int k, float s) {
      Slot& slot = batchSlots[size_t(k)];
      slot.grey.resize(pixels);
      greyFromRgb(slot.rgb.data(), pixels, slot.grey.data());
      slot.face = landmarker.find(slot.grey.data(), r.width, r.height, s);
      // Small frames: a face under the detector's 80 px window shows up at twice the size.
      if (!slot.face.detected && s == 0 && std::max(r.width, r.height) <= 480) {
        slot.face = landmarker.find(slot.grey.data(), r.width, r.height, 2.0f);
      }
    };
    int k = 0;
    for (; k < got && scale == 0; ++k) {
      measure(k, 0);
      if (batchSlots[size_t(k)].face.detected) {
        const float w = batchSlots[size_t(k)].face.box[2] - batchSlots[size_t(k)].face.box[0];
        scale = std::clamp(kDetectFaceWidth / w, 0.2f, 2.0f);
      }
    }
    parallelFor(got - k, threads, [&](int j) { measure(k + j, scale); });
    // In order: a missed detection near a detected one keeps its landmarks.
    for (int j = 0; j < got; ++j) {
      Slot& slot = batchSlots[size_t(j)];
      const int index = int(faces.size());
      if (slot.face.detected) {
        lastDetected = index, lastBox = slot.face.box;
      } else if (index - lastDetected <= kTrackFrames) {
        slot.face.points = landmarker.landmarksIn(slot.grey.data(), r.width, r.height, lastBox);
        slot.face.box = lastBox;
        slot.face.hasLandmarks = true;
      }
      faces.push_back(slot.face);
    }
    progress.update(int64_t(faces.size()));
    got = next.get();
  }
  progress.finish();
  r.frames = int(faces.size());
  if (r.frames == 0) fail("{}: its video has no frames", path);

  const std::vector<float> energy = frameEnergyDb(samples, r.frames, r.fps);
  r.perFrame.resize(size_t(r.frames));
  std::vector<double> mouth, yaw, pitch, roll;
  int detected = 0;
  for (int i = 0; i < r.frames; ++i) {
    VideoFrameMeasure& f = r.perFrame[size_t(i)];
    const FaceLandmarker::Result& face = faces[size_t(i)];
    f.detected = face.detected;
    f.hasLandmarks = face.hasLandmarks;
    f.energyDb = energy[size_t(i)];
    detected += f.detected;
    if (!f.hasLandmarks) continue;
    f.mouth = mouthOpening(face.points);
    const LandmarkPose pose = fitHeadPose(face.points, r.width, r.height, options.fovDegrees);
    const float deg = float(180.0 / kPi);
    f.yaw = pose.yaw * deg, f.pitch = pose.pitch * deg, f.roll = pose.roll * deg;
    mouth.push_back(f.mouth), yaw.push_back(f.yaw), pitch.push_back(f.pitch), roll.push_back(f.roll);
  }
  if (detected == 0) fail("{}: no face found in any of its {} frames", path, r.frames);
  r.faceFraction = double(detected) / r.frames;
  r.landmarkFraction = double(mouth.size()) / r.frames;
  const MeanStd m = meanStd(mouth);
  r.mouthMean = m.mean, r.mouthAmplitude = m.std;
  r.yawStd = meanStd(yaw).std, r.pitchStd = meanStd(pitch).std, r.rollStd = meanStd(roll).std;

  std::vector<float> mouthPerFrame(size_t(r.frames));
  std::vector<bool> valid(size_t(r.frames));
  for (int i = 0; i < r.frames; ++i) {
    mouthPerFrame[size_t(i)] = r.perFrame[size_t(i)].mouth;
    valid[size_t(i)] = r.perFrame[size_t(i)].hasLandmarks;
  }
  r.sync = avSync(mouthPerFrame, energy, valid, options.maxOffset);

  if (options.bilabials) {
    r.hasBilabials = true;
    r.phones = recognizePhones(samples, options.threads);
    r.bilabials = bilabialClosure(r.perFrame, r.fps, r.phones);
  }
  r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return r;
}

// ---------------------------------------------------------------------------
// Tables

std::string videoEvalMarkdown(const std::vector<VideoEval>& rows) {
  std::string md =
      "| video | frames | face | mouth amplitude | A/V offset (frames) | correlation | correlation at 0 | confidence | "
      "yaw std (deg) | pitch std (deg) | roll std (deg) | /p/ /b/ /m/ closed |\n"
      "|---|---|---|---|---|---|---|---|---|---|---|---|\n";
  for (const VideoEval& v : rows) {
    const std::string closure = !v.hasBilabials        ? "-"
                                : v.bilabials.phones == 0 ? "none found"
                                                          : fmt::format("{:.0f}% of {}", 100 * v.bilabials.fraction(),
                                                                        v.bilabials.phones);
    md += fmt::format("| {} | {} | {:.1f}% | {:.4f} | {:+d} | {:.3f} | {:.3f} | {:.3f} | {:.2f} | {:.2f} | {:.2f} | {} |\n",
                      std::filesystem::path(v.path).filename().string(), v.frames, 100 * v.faceFraction,
                      v.mouthAmplitude, v.sync.offset, v.sync.correlation, v.sync.correlationLag0, v.sync.confidence,
                      v.yawStd, v.pitchStd, v.rollStd, closure);
  }
  return md;
}

std::string videoEvalCsv(const std::vector<VideoEval>& rows) {
  std::string csv =
      "video,frames,fps,face_fraction,landmark_fraction,mouth_mean,mouth_amplitude,av_offset,av_correlation,"
      "av_correlation_lag0,av_confidence,yaw_std_deg,pitch_std_deg,roll_std_deg,bilabials,bilabials_closed,"
      "bilabial_closure\n";
  for (const VideoEval& v : rows) {
    std::string name = v.path;
    if (name.find_first_of(",\"\n") != std::string::npos) {
      std::string q = "\"";
      for (char c : name) q += c == '"' ? std::string("\"\"") : std::string(1, c);
      name = q + "\"";
    }
    csv += fmt::format("{},{},{:.6g},{:.6f},{:.6f},{:.6f},{:.6f},{},{:.6f},{:.6f},{:.6f},{:.4f},{:.4f},{:.4f},", name,
                       v.frames, v.fps, v.faceFraction, v.landmarkFraction, v.mouthMean, v.mouthAmplitude,
                       v.sync.offset, v.sync.correlation, v.sync.correlationLag0, v.sync.confidence, v.yawStd,
                       v.pitchStd, v.rollStd);
    csv += v.hasBilabials ? fmt::format("{},{},{:.6f}\n", v.bilabials.phones, v.bilabials.closed, v.bilabials.fraction())
                          : std::string(",,\n");
  }
  return csv;
}

std::string videoFramesCsv(const VideoEval& v) {
  std::string csv = "frame,time,face,landmarks,mouth,energy_db,yaw_deg,pitch_deg,roll_deg,phone,closed_below\n";
  const float below = closedBelow(v.perFrame);
  size_t p = 0;
  for (size_t i = 0; i < v.perFrame.size(); ++i) {
    const VideoFrameMeasure& f = v.perFrame[i];
    const double t = double(i) / v.fps;
    while (p < v.phones.size() && v.phones[p].end <= t) ++p;
    const char* phone = p < v.phones.size() && v.phones[p].start <= t ? kPhoneNames[v.phones[p].phone] : "";
    csv += fmt::format("{},{:.4f},{},{},{:.5f},{:.2f},{:.3f},{:.3f},{:.3f},{},{:.5f}\n", i, t, int(f.detected),
                       int(f.hasLandmarks), f.mouth, f.energyDb, f.yaw, f.pitch, f.roll, phone, below);
  }
  return csv;
}

}  // namespace posetalk
