#include "src/eval/model_eval.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <functional>
#include <map>
#include <memory>

#include <fmt/ranges.h>

#include "src/audio/audio_decoder.h"
#include "src/core/atomic_output.h"
#include "src/core/error.h"
#include "src/core/random.h"
#include "src/data/dataset.h"
#include "src/eval/dataset_checks.h"
#include "src/eval/motion_realism.h"
#include "src/eval/speaker_classifier.h"
#include "src/motion/pgface.h"
#include "src/motion/pose_baselines.h"
#include "src/motion/posegan.h"

namespace posetalk {
namespace {

std::string forSpeaker(std::string pattern, const std::string& speaker) {
  const size_t at = pattern.find("{speaker}");
  if (at != std::string::npos) pattern.replace(at, 9, speaker);
  return pattern;
}

NpyArray rows(const NpyArray& a, size_t from, size_t count) {
  NpyArray out;
  out.shape = {count, a.cols()};
  out.data.assign(a.data.begin() + long(from * a.cols()), a.data.begin() + long((from + count) * a.cols()));
  return out;
}

struct Sums {
  double pose = 0, motion = 0;
  std::array<double, 6> dims{};
  size_t n = 0;
  void add(const std::vector<float>& fake, const std::vector<float>& real) {
    const size_t t = real.size() / 6;
    double p = 0, m = 0;
    for (size_t i = 0; i < t * 6; ++i) {
      const double e = std::pow(double(fake[i]) - real[i], 2);
      p += e;
      dims[i % 6] += e / double(t);
    }
    for (size_t d = 0; d < 6; ++d) p += std::pow(double(fake[d]) - real[d], 2) * double(t);  // the initial-pose term
    for (size_t i = 6; i < t * 6; ++i) m += std::pow((double(fake[i]) - fake[i - 6]) - (double(real[i]) - real[i - 6]), 2);
    pose += p / double(t * 6);
    motion += m / double((t - 1) * 6);
    ++n;
  }
};

struct Tally {
  double sum = 0, named = 0;
  size_t n = 0;
  std::map<size_t, double> others;  // speaker index -> summed probability
  void add(const std::vector<float>& p, size_t speaker) {
    sum += p[speaker];
    named += std::max_element(p.begin(), p.end()) - p.begin() == long(speaker);
    ++n;
    for (size_t k = 0; k < p.size(); ++k) {
      if (k != speaker) others[k] += p[k];
    }
  }
};

ConfidenceScore confidenceScore(const std::string& method, const Tally& t, const DatasetInfo& data) {
  ConfidenceScore score{method, t.sum / double(t.n), t.named / double(t.n), "", 0, t.n};
  for (const auto& [k, sum] : t.others) {
    if (sum / double(t.n) > score.rivalConfidence) score.rival = data.speakers[k].name, score.rivalConfidence = sum / double(t.n);
  }
  return score;
}

// Table 5's sums for one method (over one speaker's windows, or merged over all).
struct Realism {
  AmplitudeSums amplitude;
  DiversitySums diversity;
  BeatSums beats;
  std::vector<std::vector<float>> embeddings;  // the amplitude-aware judge's, one per window
  void merge(const Realism& o) {
    amplitude.merge(o.amplitude);
    diversity.merge(o.diversity);
    beats.merge(o.beats);
    embeddings.insert(embeddings.end(), o.embeddings.begin(), o.embeddings.end());
  }
};

MotionRealismRow realismRow(const std::string& method, const std::string& speaker, const Realism& x, const Realism& real) {
  constexpr double deg = 180.0 / M_PI;
  MotionRealismRow r;
  r.method = method, r.speaker = speaker;
  r.amplitude = x.amplitude.ratio();
  r.velocity = x.amplitude.velocityRatio();
  if (!x.embeddings.empty() && !real.embeddings.empty()) {
    r.hasFrechet = true;
    r.frechet = frechetDistance(fitGaussian(real.embeddings), fitGaussian(x.embeddings));
  }
  const std::array<double, 3> rms = x.amplitude.realRms(), diversity = x.diversity.mean();
  r.hasDiversity = method != "Real";
  for (size_t k = 0; k < 3; ++k) {
    r.diversity[k] = diversity[k] * deg;
    r.diversityFraction[k] = rms[k] > 0 ? diversity[k] / rms[k] : 0.0;
    r.realRmsDegrees[k] = rms[k] * deg;
  }
  r.realSpeedDegrees = x.amplitude.realSpeedRms() * deg;
  r.beatAlign = x.beats.mean();
  r.motionBeats = x.beats.beats;
  r.windows = x.amplitude.windows;
  return r;
}

}  // namespace

ModelEvalReport evaluateModels(const ModelEvalOptions& o) {
  const DatasetInfo data = readDataset(o.dataset);
  ModelEvalReport report;
  std::map<std::string, Sums> pose;
  const std::vector<std::string> methods = {"Mean", "Random", "NN", "CNN", "PoseGAN"};
  double shapeSum[2] = {0, 0}, shapeMotion[2] = {0, 0};
  size_t faceFrames = 0;
  std::unique_ptr<MorphableModel> model;
  Eigen::MatrixXd gram;
  std::vector<double> energy, mouth;  // test frames, for the A/V offset
  int jaw = -1;
  std::unique_ptr<SpeakerClassifier> judge, amplitudeJudge;
  if (o.classifierEpochs > 0) {
    ClassifierOptions c;
    c.window = o.window;
    c.epochs = o.classifierEpochs;
    c.seed = o.seed;
    c.threads = o.threads;
    judge = std::make_unique<SpeakerClassifier>(o.dataset, data, c);
    report.classifierTrainingAccuracy = judge->trainingAccuracy();
    c.amplitude = true;
    amplitudeJudge = std::make_unique<SpeakerClassifier>(o.dataset, data, c);
    report.amplitudeClassifierTrainingAccuracy = amplitudeJudge->trainingAccuracy();
  }
  std::map<std::string, Tally> confidence, amplitudeConfidence, coupling;
  std::vector<std::pair<std::string, std::map<std::string, Realism>>> realism;  // per scored speaker, per method

  for (size_t speakerIndex = 0; speakerIndex < data.speakers.size(); ++speakerIndex) {
    const DatasetSpeaker& s = data.speakers[speakerIndex];
    if (!o.speakers.empty() && std::find(o.speakers.begin(), o.speakers.end(), s.name) == o.speakers.end()) continue;
    std::unique_ptr<CouplingModel> svm;
    if (o.coupling) {
      CheckOptions check;
      check.window = o.window;
      check.seed = o.seed;
      svm = std::make_unique<CouplingModel>(o.dataset, data, s, check);
    }
    const PoseCorpus corpus = readPoseCorpus(o.dataset, data, s);
    std::vector<const DatasetClip*> tests;
    for (const DatasetClip& c : s.clips) {
      if (c.split == Split::Test) tests.push_back(&c);
    }
    std::unique_ptr<PoseGenerator> gan, cnn;
    if (!o.posegan.empty()) gan = std::make_unique<PoseGenerator>(forSpeaker(o.posegan, s.name));
    if (!o.cnn.empty()) cnn = std::make_unique<PoseGenerator>(forSpeaker(o.cnn, s.name));
    std::unique_ptr<FaceGenerator> faces[2];
    if (!o.fixedFace.empty()) faces[0] = std::make_unique<FaceGenerator>(forSpeaker(o.fixedFace, s.name));
    if (!o.pgface.empty()) faces[1] = std::make_unique<FaceGenerator>(forSpeaker(o.pgface, s.name));
    if ((faces[0] || faces[1]) && !model) {
      model = std::make_unique<MorphableModel>(datasetMorphableModel(o.model.empty() ? data.model : o.model, o.dataset));
      gram = shapeLossGram(*model, faces[1] ? faces[1]->info().lowerFaceWeight : faces[0]->info().lowerFaceWeight);
      const auto it = std::find(model->expressionNames.begin(), model->expressionNames.end(), "jawOpen");
      if (it != model->expressionNames.end()) jaw = int(it - model->expressionNames.begin());
    }
    std::map<std::string, Realism>& speakerRealism = realism.emplace_back(s.name, std::map<std::string, Realism>{}).second;
    size_t windowIndex = 0;
    for (const DatasetClip* c : tests) {
      const ClipArrays a = readClip(o.dataset, data, s, *c);
      const NpyArray nf = normalizeColumns(a.features, featureMean(data), featureStd(data));
      const NpyArray np = normalizeColumns(a.poses, poseMean(s), poseStd(s));
      // Table 5's speech beats, from the sound itself (whatever the dataset's feature columns are).
      const std::vector<double> clipEnergy =
          frameEnergyDb(AudioDecoder::decodeAll(clipPath(o.dataset, s.name, c->name) + "/audio.wav"), data.fps(), c->frames);
      const std::vector<size_t> onsets = energyOnsets(clipEnergy);
      for (size_t b = 0; b + o.window <= c->frames; b += o.window, ++windowIndex) {
        const std::vector<float> truth = rows(np, b, o.window).data;
        auto denormalize = [&](const std::vector<float>& normalized) {
          std::vector<HeadPose> poses;
          for (size_t t = 0; t < o.window; ++t) {
            std::array<float, 6> v;
            std::copy_n(&normalized[t * 6], 6, v.begin());
            poses.push_back(s.poses.denormalize(v));
          }
          return poses;
        };
        const std::vector<HeadPose> truePoses = denormalize(truth);
        report.speechBeats += size_t(std::count_if(onsets.begin(), onsets.end(), [&](size_t f) { return f >= b && f < b + o.window; }));
        report.scoredSeconds += double(o.window) / data.fps();
        // Table 2's losses, Table 1's acceptance, Table 4's confidence in the
        // true speaker and Table 5's realism (take2: the same speech with
        // another seed; null for Real, which has one take).
        auto score = [&](const std::string& method, const std::vector<float>& fake, const std::vector<float>* take2) {
          if (method != "Real") pose[method].add(fake, truth);
          if (svm && method != "Mean") {  // a constant pose correlates with nothing: Pearson is undefined
            NpyArray window;
            window.shape = {o.window, 6};
            window.data = fake;
            const double d = svm->decision(a.features, b, window, 0);
            Tally& t = coupling[method];
            t.sum += d, t.named += d >= 0, ++t.n;
          }
          const std::vector<HeadPose> poses = denormalize(fake);
          if (windowIndex == 0) report.tracks.push_back({s.name, method, poses});
          Realism& x = speakerRealism[method];
          x.amplitude.add(poses, truePoses);
          if (take2) x.diversity.add(poses, denormalize(*take2));
          std::vector<size_t> beats = motionBeats(poses, data.fps());
          for (size_t& f : beats) f += b;
          x.beats.add(beats, onsets);
          if (!judge) return;
          confidence[method].add(judge->probabilities(poses), speakerIndex);
          amplitudeConfidence[method].add(amplitudeJudge->probabilities(poses), speakerIndex);
          x.embeddings.push_back(amplitudeJudge->embedding(poses));
        };
        // Mean and NN take no seed: their second take is the first.
        score("Real", truth, nullptr);
        const std::vector<float> mean = meanPoseBaseline(o.window);
        score("Mean", mean, &mean);
        auto randomTake = [&](uint64_t seed) {
          return randomPoseBaseline(corpus, o.window, mix64(seed ^ hashString(s.name)) + windowIndex);
        };
        const std::vector<float> random2 = randomTake(o.seed + 1);
        score("Random", randomTake(o.seed), &random2);
        const std::vector<float> nn = nearestNeighbourPoses(corpus, rows(nf, b, o.window));
        score("NN", nn, &nn);
        std::array<float, 6> start;
        std::copy_n(&a.poses.data[b * 6], 6, start.begin());
        const HeadPose p0 = fromArray(start);
        for (auto [name, g] : {std::pair<const char*, PoseGenerator*>{"CNN", cnn.get()}, {"PoseGAN", gan.get()}}) {
          if (!g) continue;
          auto take = [&, g = g](uint64_t seed) {
            std::vector<float> fake;
            for (const HeadPose& h : g->generate(rows(a.features, b, o.window), s.name, &p0, seed)) {
              const auto v = s.poses.normalize(h);
              fake.insert(fake.end(), v.begin(), v.end());
            }
            return fake;
          };
          const std::vector<float> second = take(o.seed + 1);
          score(name, take(o.seed), &second);
        }
      }
      // Table 3 and the A/V offset on every test frame, from the true poses.
      const std::vector<HeadPose> truePoses = posesFromNpy(a.poses);
      const size_t k = a.coefficients.cols();
      for (int f = 0; f < 2; ++f) {
        if (!faces[f]) continue;
        const NpyArray predicted = faces[f]->generate(a.features, truePoses, s.name);
        Eigen::VectorXd previous;
        for (size_t t = 0; t < c->frames; ++t) {
          Eigen::VectorXd e(static_cast<Eigen::Index>(k));
          for (size_t d = 0; d < k; ++d) e[Eigen::Index(d)] = double(predicted.data[t * k + d]) - a.coefficients.data[t * k + d];
          shapeSum[f] += e.dot(gram * e);
          if (t > 0) shapeMotion[f] += (e - previous).dot(gram * (e - previous));
          previous = e;
        }
        if (f == 1 && jaw >= 0) {
          for (size_t t = 0; t < c->frames; ++t) {
            energy.push_back(clipEnergy[t]);  // the sound's, not a feature column (their meaning depends on the type)
            mouth.push_back(predicted.data[t * k + size_t(model->identityCount() + jaw)]);
          }
        }
      }
      if (faces[0] || faces[1]) faceFrames += c->frames;
    }
  }
  for (const std::string& m : methods) {
    if (!pose.count(m)) continue;
    const Sums& x = pose[m];
    PoseScore score{m, x.pose / double(x.n), x.motion / double(x.n), x.n, {}};
    for (size_t d = 0; d < 6; ++d) score.perDimension[d] = x.dims[d] / double(x.n);
    report.table2.push_back(score);
  }
  for (const std::string& m : {std::string("Real"), std::string("Mean"), std::string("Random"), std::string("NN"),
                               std::string("CNN"), std::string("PoseGAN")}) {
    if (const auto c = confidence.find(m); c != confidence.end()) {
      report.table4.push_back(confidenceScore(m, c->second, data));
      report.table4Amplitude.push_back(confidenceScore(m, amplitudeConfidence.at(m), data));
    }
    Realism all, real;
    for (const auto& [speaker, byMethod] : realism) {
      const auto x = byMethod.find(m);
      if (x == byMethod.end()) continue;  // no test windows, or no such model
      report.table5.push_back(realismRow(m, speaker, x->second, byMethod.at("Real")));
      all.merge(x->second);
      real.merge(byMethod.at("Real"));
    }
    if (all.amplitude.windows > 0) report.table5.push_back(realismRow(m, "all", all, real));
    if (const auto c = coupling.find(m); c != coupling.end()) {
      const Tally& t = c->second;
      report.table1.push_back({m, t.named / double(t.n), t.sum / double(t.n), t.n});
    }
  }
  const char* faceNames[2] = {"Fixed identity", "PGFace"};
  for (int f = 0; f < 2; ++f) {
    if (faceFrames == 0 || (f == 0 ? o.fixedFace.empty() : o.pgface.empty())) continue;
    report.table3.push_back({faceNames[f], shapeSum[f] / double(faceFrames), shapeMotion[f] / double(faceFrames), faceFrames});
  }
  if (energy.size() > 100) {
    // The lag of the best correlation: positive when the mouth trails the sound.
    auto corr = [&](int lag) {
      double sa = 0, sb = 0, saa = 0, sbb = 0, sab = 0, n = 0;
      for (size_t i = 20; i + 20 < energy.size(); ++i) {
        const double x = energy[i], y = mouth[size_t(long(i) + lag)];
        sa += x, sb += y, saa += x * x, sbb += y * y, sab += x * y, ++n;
      }
      const double den = std::sqrt((saa - sa * sa / n) * (sbb - sb * sb / n));
      return den > 0 ? (sab - sa * sb / n) / den : 0.0;
    };
    report.hasOffset = true;
    for (int lag = -10; lag <= 10; ++lag) {
      if (corr(lag) > corr(report.avOffset)) report.avOffset = lag;
    }
    report.avCorrelation = corr(report.avOffset);
  }
  return report;
}

std::string evalMarkdown(const ModelEvalReport& r) {
  std::string md;
  if (!r.table1.empty()) {
    md += "Table 1: audio-pose coupling, the fraction of test windows a one-class SVM fitted on the speaker's "
          "real (speech, pose) correlations accepts (Random: real poses from elsewhere)\n\n";
    md += "| method | accepted | mean decision | windows |\n|---|---|---|---|\n";
    for (const CouplingRow& c : r.table1) md += fmt::format("| {} | {:.3f} | {:.3f} | {} |\n", c.method, c.accepted, c.score, c.windows);
    md += "\n";
  }
  if (!r.table2.empty()) {
    md += "Table 2: head pose on the test windows (normalized per speaker; lower is better)\n\n";
    md += "| method | L_pose | L_p-motion | windows |\n|---|---|---|---|\n";
    for (const PoseScore& p : r.table2) md += fmt::format("| {} | {:.3f} | {:.4f} | {} |\n", p.method, p.pose, p.motion, p.windows);
    md += "\n(eval --out's table2.csv has L_pose per pose dimension too.)\n";
  }
  if (!r.table3.empty()) {
    md += "\nTable 3: face shape on the test frames (mm^2 on the vertices, lower face x10)\n\n";
    md += "| method | L_shape | L_s-motion | frames |\n|---|---|---|---|\n";
    for (const FaceScore& f : r.table3) md += fmt::format("| {} | {:.3f} | {:.4f} | {} |\n", f.method, f.shape, f.motion, f.frames);
  }
  if (!r.table4.empty()) {
    md += fmt::format("\nTable 4: the speaker classifier's confidence in the true speaker, the fraction of windows it "
                      "names the true speaker, and the other speaker it believes most (its accuracy on the "
                      "training windows: {:.3f})\n\n",
                      r.classifierTrainingAccuracy);
    const bool amplitude = r.table4Amplitude.size() == r.table4.size();
    if (amplitude) {
      md += fmt::format("The amplitude-aware judge (it also reads each window's amplitude; training accuracy {:.3f}) "
                        "beside it.\n\n",
                        r.amplitudeClassifierTrainingAccuracy);
    }
    md += amplitude ? "| method | confidence | named | most likely other | amplitude-aware confidence | named | most likely other | windows |\n"
                      "|---|---|---|---|---|---|---|---|\n"
                    : "| method | confidence | named | most likely other | windows |\n|---|---|---|---|---|\n";
    for (size_t i = 0; i < r.table4.size(); ++i) {
      const ConfidenceScore& c = r.table4[i];
      md += fmt::format("| {} | {:.3f} | {:.3f} | {} {:.3f} |", c.method, c.confidence, c.named, c.rival, c.rivalConfidence);
      if (amplitude) {
        const ConfidenceScore& a = r.table4Amplitude[i];
        md += fmt::format(" {:.3f} | {:.3f} | {} {:.3f} |", a.confidence, a.named, a.rival, a.rivalConfidence);
      }
      md += fmt::format(" {} |\n", c.windows);
    }
  }
  if (!r.table5.empty()) {
    md += "\nTable 5: motion realism on Table 2's windows, all speakers pooled (per-speaker range in brackets). "
          "Amplitude: RMS deviation from the window's mean, generated / real, per axis; velocity: RMS angular "
          "velocity, generated / real (1 is right). Fréchet: squared distance between Gaussians of the real and the "
          "method's windows in the amplitude-aware judge's embedding (lower is better). Diversity: mean |take 1 - "
          "take 2| of two seeds, degrees (pitch / yaw / roll), and over the real motion's RMS deviation. Beat Align: "
          "mean over the head's speed minima of exp(-d^2 / 2 sigma^2), d the frames to the nearest speech-energy "
          "onset, sigma 3 frames\n\n";
    md += "| method | pitch | yaw | roll | velocity | Fréchet | diversity (deg) | diversity / real | Beat Align | motion beats | windows |\n"
          "|---|---|---|---|---|---|---|---|---|---|---|\n";
    auto range = [&](const MotionRealismRow& all, const std::function<double(const MotionRealismRow&)>& value) {
      double lo = 1e300, hi = -1e300;
      for (const MotionRealismRow& x : r.table5) {
        if (x.method == all.method && x.speaker != "all") lo = std::min(lo, value(x)), hi = std::max(hi, value(x));
      }
      return fmt::format("{:.2f} ({:.2f}-{:.2f})", value(all), lo, hi);
    };
    for (const MotionRealismRow& x : r.table5) {
      if (x.speaker != "all") continue;
      md += fmt::format("| {} | {} | {} | {} | {} | {} | {} | {} | {:.3f} | {} | {} |\n", x.method,
                        range(x, [](const MotionRealismRow& y) { return y.amplitude[0]; }),
                        range(x, [](const MotionRealismRow& y) { return y.amplitude[1]; }),
                        range(x, [](const MotionRealismRow& y) { return y.amplitude[2]; }),
                        range(x, [](const MotionRealismRow& y) { return y.velocity; }),
                        x.hasFrechet ? fmt::format("{:.2f}", x.frechet) : std::string("-"),
                        x.hasDiversity ? fmt::format("{:.2f} / {:.2f} / {:.2f}", x.diversity[0], x.diversity[1], x.diversity[2])
                                       : std::string("-"),
                        x.hasDiversity ? fmt::format("{:.2f} / {:.2f} / {:.2f}", x.diversityFraction[0],
                                                     x.diversityFraction[1], x.diversityFraction[2])
                                       : std::string("-"),
                        x.beatAlign, x.motionBeats, x.windows);
    }
    const MotionRealismRow& real = *std::find_if(r.table5.begin(), r.table5.end(), [](const MotionRealismRow& x) { return x.speaker == "all"; });
    md += fmt::format("\nThe real motion's RMS deviation: pitch {:.2f}, yaw {:.2f}, roll {:.2f} degrees; its RMS speed "
                      "{:.3f} degrees a frame. Speech-energy onsets: {} ({:.2f} a second).\n",
                      real.realRmsDegrees[0], real.realRmsDegrees[1], real.realRmsDegrees[2], real.realSpeedDegrees,
                      r.speechBeats, r.scoredSeconds > 0 ? double(r.speechBeats) / r.scoredSeconds : 0.0);
  }
  if (r.hasOffset) {
    md += fmt::format("\nAudio-visual offset (PGFace's jaw opening vs speech energy): {} frames (correlation {:.2f})\n",
                      r.avOffset, r.avCorrelation);
  }
  return md;
}

void writeEvalCsv(const ModelEvalReport& r, const std::string& dir) {
  std::string t2 = "method,L_pose,L_p_motion,windows,L_pose_pitch,L_pose_yaw,L_pose_roll,L_pose_tx,L_pose_ty,L_pose_tz\n", t3 = "method,L_shape,L_s_motion,frames\n";
  std::string t1 = "method,accepted,mean_decision,windows\n", t4 = "method,true_speaker_confidence,named,rival,rival_confidence,windows\n";
  for (const CouplingRow& c : r.table1) t1 += fmt::format("{},{:.6f},{:.6f},{}\n", c.method, c.accepted, c.score, c.windows);
  // The amplitude-aware judge's columns after the paper's, so readers of the old columns read on.
  const bool amplitude = r.table4Amplitude.size() == r.table4.size();
  if (amplitude) t4.insert(t4.size() - 1, ",amplitude_confidence,amplitude_named,amplitude_rival,amplitude_rival_confidence");
  for (size_t i = 0; i < r.table4.size(); ++i) {
    const ConfidenceScore& c = r.table4[i];
    t4 += fmt::format("{},{:.6f},{:.6f},{},{:.6f},{}", c.method, c.confidence, c.named, c.rival, c.rivalConfidence, c.windows);
    if (amplitude) {
      const ConfidenceScore& a = r.table4Amplitude[i];
      t4 += fmt::format(",{:.6f},{:.6f},{},{:.6f}", a.confidence, a.named, a.rival, a.rivalConfidence);
    }
    t4 += "\n";
  }
  std::string t5 =
      "method,speaker,amplitude_pitch,amplitude_yaw,amplitude_roll,velocity,frechet,diversity_pitch_deg,"
      "diversity_yaw_deg,diversity_roll_deg,diversity_pitch_fraction,diversity_yaw_fraction,diversity_roll_fraction,"
      "beat_align,motion_beats,windows\n";
  for (const MotionRealismRow& x : r.table5) {
    // Empty cells where a measure does not apply (no classifier; Real's one take).
    t5 += fmt::format("{},{},{:.6f},{:.6f},{:.6f},{:.6f},{},", x.method, x.speaker, x.amplitude[0], x.amplitude[1],
                      x.amplitude[2], x.velocity, x.hasFrechet ? fmt::format("{:.6f}", x.frechet) : "");
    t5 += x.hasDiversity ? fmt::format("{:.6f},{:.6f},{:.6f},{:.6f},{:.6f},{:.6f},", x.diversity[0], x.diversity[1],
                                       x.diversity[2], x.diversityFraction[0], x.diversityFraction[1], x.diversityFraction[2])
                         : std::string(",,,,,,");
    t5 += fmt::format("{:.6f},{},{}\n", x.beatAlign, x.motionBeats, x.windows);
  }
  if (!r.table5.empty()) writeFileAtomically((std::filesystem::path(dir) / "table5.csv").string(), t5);
  writeFileAtomically((std::filesystem::path(dir) / "table1.csv").string(), t1);
  writeFileAtomically((std::filesystem::path(dir) / "table4.csv").string(), t4);
  for (const PoseScore& p : r.table2) {
    t2 += fmt::format("{},{:.6f},{:.6f},{},{:.6f}\n", p.method, p.pose, p.motion, p.windows, fmt::join(p.perDimension, ","));
  }
  for (const FaceScore& f : r.table3) t3 += fmt::format("{},{:.6f},{:.6f},{}\n", f.method, f.shape, f.motion, f.frames);
  writeFileAtomically((std::filesystem::path(dir) / "table2.csv").string(), t2);
  writeFileAtomically((std::filesystem::path(dir) / "table3.csv").string(), t3);
  if (!r.tracks.empty()) {
    std::string poses = "speaker,method,frame,pose_Rx,pose_Ry,pose_Rz,pose_Tx,pose_Ty,pose_Tz\n";
    for (const PoseTrack& t : r.tracks) {
      for (size_t f = 0; f < t.poses.size(); ++f) {
        const HeadPose& p = t.poses[f];
        poses += fmt::format("{},{},{},{:.6f},{:.6f},{:.6f},{:.4f},{:.4f},{:.4f}\n", t.speaker, t.method, f, p.pitch,
                             p.yaw, p.roll, p.tx, p.ty, p.tz);
      }
    }
    writeFileAtomically((std::filesystem::path(dir) / "poses.csv").string(), poses);
  }
  writeFileAtomically((std::filesystem::path(dir) / "eval.md").string(), evalMarkdown(r));
}

}  // namespace posetalk
