#include "src/eval/model_eval.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <map>
#include <memory>

#include "src/core/atomic_output.h"
#include "src/core/error.h"
#include "src/core/random.h"
#include "src/data/dataset.h"
#include "src/eval/dataset_checks.h"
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
  size_t n = 0;
  void add(const std::vector<float>& fake, const std::vector<float>& real) {
    const size_t t = real.size() / 6;
    double p = 0, m = 0;
    for (size_t i = 0; i < t * 6; ++i) p += std::pow(double(fake[i]) - real[i], 2);
    for (size_t d = 0; d < 6; ++d) p += std::pow(double(fake[d]) - real[d], 2) * double(t);  // the initial-pose term
    for (size_t i = 6; i < t * 6; ++i) m += std::pow((double(fake[i]) - fake[i - 6]) - (double(real[i]) - real[i - 6]), 2);
    pose += p / double(t * 6);
    motion += m / double((t - 1) * 6);
    ++n;
  }
};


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
  std::unique_ptr<SpeakerClassifier> judge;
  if (o.classifierEpochs > 0) {
    ClassifierOptions c;
    c.window = o.window;
    c.epochs = o.classifierEpochs;
    c.seed = o.seed;
    judge = std::make_unique<SpeakerClassifier>(o.dataset, data, c);
    report.classifierTrainingAccuracy = judge->trainingAccuracy();
  }
  struct Tally {
    double sum = 0, named = 0;
    size_t n = 0;
    std::map<size_t, double> others;  // speaker index -> summed probability
  };
  std::map<std::string, Tally> confidence, coupling;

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
    size_t windowIndex = 0;
    for (const DatasetClip* c : tests) {
      const ClipArrays a = readClip(o.dataset, data, s, *c);
      const NpyArray nf = normalizeColumns(a.features, featureMean(data), featureStd(data));
      const NpyArray np = normalizeColumns(a.poses, poseMean(s), poseStd(s));
      for (size_t b = 0; b + o.window <= c->frames; b += o.window, ++windowIndex) {
        const std::vector<float> truth = rows(np, b, o.window).data;
        // Table 2's losses, Table 1's acceptance and Table 4's confidence in the true speaker.
        auto score = [&](const std::string& method, const std::vector<float>& fake) {
          if (method != "Real") pose[method].add(fake, truth);
          if (svm && method != "Mean") {  // a constant pose correlates with nothing: Pearson is undefined
            NpyArray window;
            window.shape = {o.window, 6};
            window.data = fake;
            const double d = svm->decision(a.features, b, window, 0);
            Tally& t = coupling[method];
            t.sum += d, t.named += d >= 0, ++t.n;
          }
          if (!judge && windowIndex > 0) return;
          std::vector<HeadPose> poses;
          for (size_t t = 0; t < o.window; ++t) {
            std::array<float, 6> v;
            std::copy_n(&fake[t * 6], 6, v.begin());
            poses.push_back(s.poses.denormalize(v));
          }
          if (windowIndex == 0) report.tracks.push_back({s.name, method, poses});
          if (!judge) return;
          const std::vector<float> p = judge->probabilities(poses);
          Tally& t = confidence[method];
          t.sum += p[speakerIndex];
          t.named += std::max_element(p.begin(), p.end()) - p.begin() == long(speakerIndex);
          ++t.n;
          for (size_t k = 0; k < p.size(); ++k) {
            if (k != speakerIndex) t.others[k] += p[k];
          }
        };
        score("Real", truth);
        score("Mean", meanPoseBaseline(o.window));
        score("Random", randomPoseBaseline(corpus, o.window, mix64(o.seed ^ hashString(s.name)) + windowIndex));
        score("NN", nearestNeighbourPoses(corpus, rows(nf, b, o.window)));
        std::array<float, 6> start;
        std::copy_n(&a.poses.data[b * 6], 6, start.begin());
        const HeadPose p0 = fromArray(start);
        for (auto [name, g] : {std::pair<const char*, PoseGenerator*>{"CNN", cnn.get()}, {"PoseGAN", gan.get()}}) {
          if (!g) continue;
          const std::vector<HeadPose> out = g->generate(rows(a.features, b, o.window), s.name, &p0);
          std::vector<float> fake;
          for (const HeadPose& h : out) {
            const auto v = s.poses.normalize(h);
            fake.insert(fake.end(), v.begin(), v.end());
          }
          score(name, fake);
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
            energy.push_back(a.features.data[t * a.features.cols() + 26]);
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
    report.table2.push_back({m, x.pose / double(x.n), x.motion / double(x.n), x.n});
  }
  for (const std::string& m : {std::string("Real"), std::string("Mean"), std::string("Random"), std::string("NN"),
                               std::string("CNN"), std::string("PoseGAN")}) {
    if (const auto c = confidence.find(m); c != confidence.end()) {
      const Tally& t = c->second;
      ConfidenceScore score{m, t.sum / double(t.n), t.named / double(t.n), "", 0, t.n};
      for (const auto& [k, sum] : t.others) {
        if (sum / double(t.n) > score.rivalConfidence) score.rival = data.speakers[k].name, score.rivalConfidence = sum / double(t.n);
      }
      report.table4.push_back(score);
    }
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
    md += "| method | confidence | named | most likely other | windows |\n|---|---|---|---|---|\n";
    for (const ConfidenceScore& c : r.table4) {
      md += fmt::format("| {} | {:.3f} | {:.3f} | {} {:.3f} | {} |\n", c.method, c.confidence, c.named, c.rival,
                        c.rivalConfidence, c.windows);
    }
  }
  if (r.hasOffset) {
    md += fmt::format("\nAudio-visual offset (PGFace's jaw opening vs speech energy): {} frames (correlation {:.2f})\n",
                      r.avOffset, r.avCorrelation);
  }
  return md;
}

void writeEvalCsv(const ModelEvalReport& r, const std::string& dir) {
  std::string t2 = "method,L_pose,L_p_motion,windows\n", t3 = "method,L_shape,L_s_motion,frames\n";
  std::string t1 = "method,accepted,mean_decision,windows\n", t4 = "method,true_speaker_confidence,named,rival,rival_confidence,windows\n";
  for (const CouplingRow& c : r.table1) t1 += fmt::format("{},{:.6f},{:.6f},{}\n", c.method, c.accepted, c.score, c.windows);
  for (const ConfidenceScore& c : r.table4) {
    t4 += fmt::format("{},{:.6f},{:.6f},{},{:.6f},{}\n", c.method, c.confidence, c.named, c.rival, c.rivalConfidence, c.windows);
  }
  writeFileAtomically((std::filesystem::path(dir) / "table1.csv").string(), t1);
  writeFileAtomically((std::filesystem::path(dir) / "table4.csv").string(), t4);
  for (const PoseScore& p : r.table2) t2 += fmt::format("{},{:.6f},{:.6f},{}\n", p.method, p.pose, p.motion, p.windows);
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
