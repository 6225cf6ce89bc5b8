#include "src/eval/dataset_checks.h"

#include <libsvm/svm.h>

#include <algorithm>
#include <cmath>

#include <Eigen/Geometry>
#include <numeric>

#include "src/core/error.h"
#include "src/core/random.h"
#include "src/audio/audio_decoder.h"
#include "src/eval/motion_realism.h"

namespace posetalk {
namespace {

void silent(const char*) {}

struct Window {
  const ClipArrays* clip;
  size_t begin;
};

std::vector<ClipArrays> loadClips(const std::string& dir, const DatasetInfo& info, const DatasetSpeaker& s,
                                  std::vector<Split> splits) {
  std::vector<ClipArrays> out;
  for (const DatasetClip& c : s.clips) {
    if (std::find(splits.begin(), splits.end(), c.split) != splits.end()) out.push_back(readClip(dir, info, s, c));
  }
  return out;
}

std::vector<Window> windowsOf(const std::vector<ClipArrays>& clips, const CheckOptions& o) {
  std::vector<Window> w;
  for (const ClipArrays& c : clips) {
    for (size_t b = 0; b + o.window <= c.poses.rows(); b += o.stride) w.push_back({&c, b});
  }
  return w;
}

// libsvm's sparse rows, dense here: index -1 ends a row.
struct SvmRows {
  std::vector<std::vector<svm_node>> rows;
  std::vector<svm_node*> pointers;
  std::vector<double> labels;
  void add(const std::vector<float>& x, double label) {
    std::vector<svm_node> r;
    for (size_t k = 0; k < x.size(); ++k) r.push_back({int(k + 1), double(x[k])});
    r.push_back({-1, 0});
    rows.push_back(std::move(r));
    labels.push_back(label);
  }
  svm_problem problem() {
    pointers.clear();
    for (auto& r : rows) pointers.push_back(r.data());
    return {int(rows.size()), labels.data(), pointers.data()};
  }
};

struct Model {
  svm_model* m = nullptr;
  ~Model() { svm_free_and_destroy_model(&m); }
};

svm_model* train(SvmRows& rows, svm_parameter& p, svm_problem& problem) {
  problem = rows.problem();
  if (const char* error = svm_check_parameter(&problem, &p)) fail("libsvm: {}", error);
  return svm_train(&problem, &p);
}

double predict(const svm_model* m, const std::vector<float>& x, double* decision) {
  std::vector<svm_node> r;
  for (size_t k = 0; k < x.size(); ++k) r.push_back({int(k + 1), double(x[k])});
  r.push_back({-1, 0});
  return svm_predict_values(m, r.data(), decision);
}

svm_parameter baseParameters(int type, double gamma) {
  svm_parameter p{};
  p.svm_type = type;
  p.kernel_type = RBF;
  p.gamma = gamma;
  p.cache_size = 100;
  p.eps = 1e-3;
  p.C = 10;
  p.nu = 0.1;
  p.shrinking = 1;
  p.probability = 0;
  return p;
}

template <typename T>
double pearson(const T* a, size_t strideA, const T* b, size_t strideB, size_t n) {
  double ma = 0, mb = 0;
  for (size_t i = 0; i < n; ++i) ma += a[i * strideA], mb += b[i * strideB];
  ma /= double(n), mb /= double(n);
  double sab = 0, saa = 0, sbb = 0;
  for (size_t i = 0; i < n; ++i) {
    const double x = a[i * strideA] - ma, y = b[i * strideB] - mb;
    sab += x * y, saa += x * x, sbb += y * y;
  }
  return saa > 1e-12 && sbb > 1e-12 ? sab / std::sqrt(saa * sbb) : 0.0;
}

// Pose-motion statistics of one window (its mean pose does not enter).
std::vector<float> motionFeatures(const NpyArray& poses, size_t begin, size_t n, double fps) {
  std::vector<double> p(n * 6), v((n - 1) * 6), acc((n - 2) * 6);
  for (size_t i = 0; i < n; ++i) {
    for (size_t d = 0; d < 6; ++d) {
      p[i * 6 + d] = poses.data[(begin + i) * 6 + d] * (d < 3 ? 180.0 / M_PI : 1.0);  // deg, mm
    }
  }
  for (size_t i = 0; i + 1 < n; ++i) {
    for (size_t d = 0; d < 6; ++d) v[i * 6 + d] = p[(i + 1) * 6 + d] - p[i * 6 + d];
  }
  for (size_t i = 0; i + 2 < n; ++i) {
    for (size_t d = 0; d < 6; ++d) acc[i * 6 + d] = v[(i + 1) * 6 + d] - v[i * 6 + d];
  }
  auto spread = [](const std::vector<double>& x, size_t rows, size_t d) {
    double m = 0, s = 0;
    for (size_t i = 0; i < rows; ++i) m += x[i * 6 + d];
    m /= double(rows);
    for (size_t i = 0; i < rows; ++i) s += (x[i * 6 + d] - m) * (x[i * 6 + d] - m);
    return std::sqrt(s / double(rows));
  };
  std::vector<float> f;
  for (size_t d = 0; d < 6; ++d) f.push_back(float(std::log(spread(p, n, d) + 1e-3)));
  for (size_t d = 0; d < 6; ++d) f.push_back(float(std::log(spread(v, n - 1, d) + 1e-3)));
  for (size_t d = 0; d < 6; ++d) f.push_back(float(std::log(spread(acc, n - 2, d) + 1e-3)));
  f.push_back(float(pearson(&v[0], 6, &v[1], 6, n - 1)));  // pitch-yaw velocity
  f.push_back(float(pearson(&v[1], 6, &v[2], 6, n - 1)));  // yaw-roll
  f.push_back(float(pearson(&v[0], 6, &v[2], 6, n - 1)));  // pitch-roll
  f.push_back(float(pearson(&p[1], 6, &p[2], 6, n)));      // yaw-roll posture
  // Where the angular velocity's energy lies: < 1, 1-2.5, 2.5-5, > 5 Hz.
  const size_t m = n - 1;
  for (size_t d = 0; d < 3; ++d) {
    double band[4] = {0, 0, 0, 0}, total = 1e-12;
    for (size_t k = 1; k <= m / 2; ++k) {
      double re = 0, im = 0;
      for (size_t i = 0; i < m; ++i) {
        const double phase = 2 * M_PI * double(k * i) / double(m);
        re += v[i * 6 + d] * std::cos(phase), im -= v[i * 6 + d] * std::sin(phase);
      }
      const double hz = double(k) * fps / double(m), power = re * re + im * im;
      band[hz < 1 ? 0 : hz < 2.5 ? 1 : hz < 5 ? 2 : 3] += power;
      total += power;
    }
    for (double b : band) f.push_back(float(b / total));
  }
  return f;
}

}  // namespace

std::vector<float> featurePoseCorrelations(const NpyArray& features, size_t featureBegin, const NpyArray& poses,
                                           size_t poseBegin, size_t frames) {
  const size_t fd = features.cols();
  std::vector<float> out;
  out.reserve(fd * 6);
  for (size_t a = 0; a < fd; ++a) {
    for (size_t b = 0; b < 6; ++b) {
      out.push_back(float(pearson(&features.data[featureBegin * fd + a], fd, &poses.data[poseBegin * 6 + b], 6, frames)));
    }
  }
  return out;
}

struct CouplingModel::Impl {
  SvmRows rows;  // libsvm's model points into its training rows: they live as long
  svm_problem problem{};
  svm_parameter parameters{};
  Model model;
  size_t window = 0;
};

CouplingModel::CouplingModel(const std::string& dir, const DatasetInfo& info, const DatasetSpeaker& s,
                             const CheckOptions& o)
    : impl_(std::make_unique<Impl>()) {
  svm_set_print_string_function(silent);
  impl_->window = o.window;
  const std::vector<ClipArrays> clips = loadClips(dir, info, s, {Split::Train});
  for (const Window& w : windowsOf(clips, o)) {
    impl_->rows.add(featurePoseCorrelations(w.clip->features, w.begin, w.clip->poses, w.begin, o.window), 1);
  }
  if (impl_->rows.rows.empty()) {
    fail("speaker {}: needs training clips of at least {} frames for the audio-pose check", s.name, o.window);
  }
  impl_->parameters = baseParameters(ONE_CLASS, 1.0 / double(impl_->rows.rows[0].size() - 1));
  impl_->model.m = train(impl_->rows, impl_->parameters, impl_->problem);
}

CouplingModel::~CouplingModel() = default;

size_t CouplingModel::trainingWindows() const { return impl_->rows.rows.size(); }

double CouplingModel::decision(const NpyArray& features, size_t featureBegin, const NpyArray& poses,
                               size_t poseBegin) const {
  double d = 0;
  predict(impl_->model.m, featurePoseCorrelations(features, featureBegin, poses, poseBegin, impl_->window), &d);
  return d;
}

std::vector<CouplingScore> checkAudioPoseCoupling(const std::string& dir, const DatasetInfo& info,
                                                  const CheckOptions& o) {
  std::vector<CouplingScore> scores;
  for (const DatasetSpeaker& s : info.speakers) {
    CouplingScore score;
    score.speaker = s.name;
    std::vector<ClipArrays> testClips = loadClips(dir, info, s, {Split::Test});
    std::vector<Window> testW = windowsOf(testClips, o);
    if (testW.size() < 2) {  // too little test data: the validation clips join in
      testClips = loadClips(dir, info, s, {Split::Test, Split::Validation});
      testW = windowsOf(testClips, o);
    }
    if (testW.size() < 2) {
      fail("speaker {}: needs test clips of at least {} frames for the audio-pose check", s.name, o.window);
    }
    const CouplingModel model(dir, info, s, o);

    Random random(o.seed, "coupling " + s.name);
    std::vector<double> truth, shuffled;
    for (size_t k = 0; k < testW.size(); ++k) {
      const Window& w = testW[k];
      truth.push_back(model.decision(w.clip->features, w.begin, w.clip->poses, w.begin));
      // The pose of another, non-overlapping window of the same speaker.
      size_t other = k;
      for (int tries = 0; tries < 100 && (other == k || (testW[other].clip == w.clip &&
                                                          std::abs(long(testW[other].begin) - long(w.begin)) < long(o.window)));
           ++tries) {
        other = random.below(testW.size());
      }
      if (other == k) continue;
      shuffled.push_back(model.decision(w.clip->features, w.begin, testW[other].clip->poses, testW[other].begin));
    }
    score.trainWindows = model.trainingWindows();
    score.testWindows = testW.size();
    auto mean = [](const std::vector<double>& x) { return x.empty() ? 0.0 : std::accumulate(x.begin(), x.end(), 0.0) / double(x.size()); };
    auto accepted = [](const std::vector<double>& x) {
      return x.empty() ? 0.0 : double(std::count_if(x.begin(), x.end(), [](double v) { return v >= 0; })) / double(x.size());
    };
    score.trueScore = mean(truth), score.shuffledScore = mean(shuffled);
    score.trueAccepted = accepted(truth), score.shuffledAccepted = accepted(shuffled);
    double above = 0;
    for (double t : truth) {
      for (double f : shuffled) above += t > f ? 1.0 : t == f ? 0.5 : 0.0;
    }
    score.auc = truth.empty() || shuffled.empty() ? 0 : above / double(truth.size() * shuffled.size());
    scores.push_back(score);
  }
  return scores;
}

SeparabilityScore checkSpeakerSeparability(const std::string& dir, const DatasetInfo& info, const CheckOptions& o) {
  svm_set_print_string_function(silent);
  SeparabilityScore score;
  score.speakers = info.speakerNames();
  const size_t n = score.speakers.size();
  if (n < 2) fail("{}: the separability check needs at least two speakers", dir);
  std::vector<std::vector<float>> trainX, testX;
  std::vector<int> trainY, testY;
  for (size_t k = 0; k < n; ++k) {
    const DatasetSpeaker& s = info.speakers[k];
    for (Split split : {Split::Train, Split::Test}) {
      const std::vector<ClipArrays> clips = loadClips(dir, info, s, {split});
      for (const Window& w : windowsOf(clips, o)) {
        (split == Split::Train ? trainX : testX).push_back(motionFeatures(w.clip->poses, w.begin, o.window, info.fps()));
        (split == Split::Train ? trainY : testY).push_back(int(k));
      }
    }
  }
  if (trainX.empty() || testX.empty()) fail("{}: no training or test windows of {} frames", dir, o.window);
  // Standardize with the training windows' statistics.
  const size_t dims = trainX[0].size();
  std::vector<double> mean(dims, 0), sd(dims, 0);
  for (const auto& x : trainX) {
    for (size_t d = 0; d < dims; ++d) mean[d] += x[d];
  }
  for (double& m : mean) m /= double(trainX.size());
  for (const auto& x : trainX) {
    for (size_t d = 0; d < dims; ++d) sd[d] += (x[d] - mean[d]) * (x[d] - mean[d]);
  }
  for (double& s : sd) s = std::max(1e-6, std::sqrt(s / double(trainX.size())));
  auto standardize = [&](std::vector<float>& x) {
    for (size_t d = 0; d < dims; ++d) x[d] = float((x[d] - mean[d]) / sd[d]);
  };
  SvmRows rows;
  for (size_t i = 0; i < trainX.size(); ++i) {
    standardize(trainX[i]);
    rows.add(trainX[i], trainY[i]);
  }
  svm_parameter p = baseParameters(C_SVC, 1.0 / double(dims));
  svm_problem problem;
  Model model{train(rows, p, problem)};
  score.confusion.assign(n, std::vector<int>(n, 0));
  size_t right = 0;
  std::vector<double> decision(n * (n - 1) / 2);
  for (size_t i = 0; i < testX.size(); ++i) {
    standardize(testX[i]);
    const int predicted = int(predict(model.m, testX[i], decision.data()));
    score.confusion[size_t(testY[i])][size_t(predicted)]++;
    right += predicted == testY[i];
  }
  score.accuracy = double(right) / double(testX.size());
  score.chance = 1.0 / double(n);
  return score;
}

// The runs [begin, end) of v that equal `value`.
static std::vector<std::pair<size_t, size_t>> runsOf(const std::vector<bool>& v, bool value) {
  std::vector<std::pair<size_t, size_t>> out;
  for (size_t t = 0; t < v.size();) {
    if (v[t] != value) { ++t; continue; }
    size_t e = t;
    while (e < v.size() && v[e] == value) ++e;
    out.push_back({t, e});
    t = e;
  }
  return out;
}

std::vector<HeadMotionStatistics> headMotionStatistics(const std::string& datasetDir, const DatasetInfo& info) {
  constexpr double kDeg = 180.0 / M_PI;
  const double fps = info.fps();
  const auto gapFrames = size_t(std::lround(0.15 * fps)), minPhrase = size_t(std::lround(1.0 * fps));
  const auto nodReach = size_t(std::lround(0.5 * fps));
  std::vector<HeadMotionStatistics> out;
  for (const DatasetSpeaker& s : info.speakers) {
    HeadMotionStatistics st;
    st.speaker = s.name;
    std::vector<double> speeds;
    size_t speechFrames = 0, nods = 0;
    for (const DatasetClip& c : s.clips) {
      const ClipArrays a = readClip(datasetDir, info, s, c);
      const NpyArray& poses = a.posesClean.data.empty() ? a.poses : a.posesClean;
      const size_t n = poses.rows();
      auto angle = [&](size_t t, int k) { return double(poses.data[t * 6 + size_t(k)]) * kDeg; };
      std::vector<double> energy =
          frameEnergyDb(AudioDecoder::decodeAll(clipPath(datasetDir, s.name, c.name) + "/audio.wav"), fps, n);
      std::vector<double> sorted = energy;
      std::sort(sorted.begin(), sorted.end());
      const double floorDb = sorted.empty() ? 0 : sorted[sorted.size() / 10];
      std::vector<bool> speech(n);
      for (size_t t = 0; t < n; ++t) speech[t] = energy[t] > floorDb + 15;
      // Silences shorter than 0.15 s are inside a phrase (a stop's closure).
      for (const auto& [t, e] : runsOf(speech, false)) {
        if (t > 0 && e < n && e - t < gapFrames) std::fill(speech.begin() + long(t), speech.begin() + long(e), true);
      }
      std::vector<Eigen::Matrix3d> rotation(n);
      for (size_t t = 0; t < n; ++t) {
        rotation[t] = (Eigen::AngleAxisd(angle(t, 0) / kDeg, Eigen::Vector3d::UnitX()) *
                       Eigen::AngleAxisd(angle(t, 1) / kDeg, Eigen::Vector3d::UnitY()) *
                       Eigen::AngleAxisd(angle(t, 2) / kDeg, Eigen::Vector3d::UnitZ())).toRotationMatrix();
      }
      for (size_t t = 0; t < n; ++t) {
        if (!speech[t]) continue;
        ++speechFrames;
        if (t > 0 && speech[t - 1]) speeds.push_back(Eigen::AngleAxisd(rotation[t - 1].transpose() * rotation[t]).angle() * kDeg * fps);
        // A nod: a turn of the pitch angle, either way, 2 deg above its
        // lowest in the half second before and after it.
        if (t >= nodReach && t + nodReach < n) {
          for (double sign : {1.0, -1.0}) {
            const double here = sign * angle(t, 0);
            double before = here, after = here, peak = here;
            for (size_t u = t - nodReach; u < t; ++u) before = std::min(before, sign * angle(u, 0)), peak = std::max(peak, sign * angle(u, 0));
            for (size_t u = t + 1; u <= t + nodReach; ++u) after = std::min(after, sign * angle(u, 0)), peak = std::max(peak, sign * angle(u, 0));
            if (here >= peak && here > sign * angle(t - 1, 0) && here - before >= 2 && here - after >= 2) ++nods;
          }
        }
      }
      for (const auto& [t, e] : runsOf(speech, true)) {
        if (e - t < minPhrase) continue;
        ++st.phrases;
        for (int k = 0; k < 3; ++k) {
          double sum = 0, sq = 0, lo = 1e9, hi = -1e9;
          for (size_t u = t; u < e; ++u) {
            const double x = angle(u, k);
            sum += x, sq += x * x, lo = std::min(lo, x), hi = std::max(hi, x);
          }
          const double mean = sum / double(e - t);
          st.phraseStd[k] += std::sqrt(std::max(0.0, sq / double(e - t) - mean * mean));
          st.phraseRange[k] += hi - lo;
        }
      }
    }
    for (int k = 0; k < 3; ++k) {
      st.phraseStd[k] /= double(std::max<size_t>(1, st.phrases));
      st.phraseRange[k] /= double(std::max<size_t>(1, st.phrases));
    }
    st.speechMinutes = double(speechFrames) / fps / 60;
    if (!speeds.empty()) {
      st.speedMean = std::accumulate(speeds.begin(), speeds.end(), 0.0) / double(speeds.size());
      std::sort(speeds.begin(), speeds.end());
      st.speed95 = speeds[std::min(speeds.size() - 1, size_t(0.95 * double(speeds.size())))];
    }
    st.nodsPerMinute = st.speechMinutes > 0 ? double(nods) / st.speechMinutes : 0;
    out.push_back(st);
  }
  return out;
}

}  // namespace posetalk
