// src/motion: PoseGAN training (determinism, checkpoints, resuming after a
// kill), inference of any length without seams, and its model files.
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <array>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <set>
#include <thread>

#include "src/core/error.h"
#include "src/data/dataset.h"
#include "src/data/pose_csv.h"
#include "src/data/synthetic_dataset.h"
#include "src/face/builtin_head.h"
#include "src/motion/lip_closure.h"
#include "src/motion/pgface.h"
#include "src/motion/pose_postfilter.h"
#include "src/motion/posegan.h"
#include "tests/test_support.h"

namespace posetalk {
namespace {

namespace fs = std::filesystem;
using test::quote;

// A small synthetic dataset, made once for the whole suite.
const std::string& dataset() {
  static test::ScratchDir dir;
  static const std::string path = [] {
    SyntheticDatasetOptions o;
    for (const SpeakerStyle& s : builtinSpeakerStyles()) {
      if (s.name == "ada" || s.name == "boris") o.speakers.push_back(s);
    }
    o.minutesPerSpeaker = 1.5;
    o.clipSeconds = 15;
    const std::string p = dir / "ds";
    buildSyntheticDataset(p, makeBuiltinHead(), "builtin", o, SynthMode::Create, {});
    return p;
  }();
  return path;
}

PoseTrainOptions tiny(const std::string& output) {
  PoseTrainOptions o;
  o.dataset = dataset();
  o.output = output;
  o.config.window = 32;
  o.config.width = 8;
  o.stride = 8;
  o.epochs = 3;
  o.batch = 16;
  o.learningRate = 1e-3;
  o.threads = 1;
  o.seed = 5;
  return o;
}

TEST(PoseGan, TrainsDeterministicallyAndKeepsTheBestEpoch) {
  test::ScratchDir dir;
  int reports = 0;
  const PoseModelInfo a = trainPoseGan(tiny(dir / "a.pose"), [&](const TrainProgress&) { ++reports; });
  EXPECT_GT(reports, 3);
  EXPECT_TRUE(fs::exists(dir / "a.pose"));
  EXPECT_FALSE(fs::exists(dir / "a.pose.ckpt"));  // removed when done
  EXPECT_GE(a.bestEpoch, 1);
  EXPECT_LE(a.bestEpoch, 3);
  EXPECT_TRUE(std::isfinite(a.validationLoss));
  ASSERT_EQ(a.speakers.size(), 2u);
  trainPoseGan(tiny(dir / "b.pose"), {});
  EXPECT_EQ(test::readFile(dir / "a.pose"), test::readFile(dir / "b.pose"));
  PoseTrainOptions other = tiny(dir / "c.pose");
  other.seed = 6;
  trainPoseGan(other, {});
  EXPECT_NE(test::readFile(dir / "a.pose"), test::readFile(dir / "c.pose"));
}

TEST(PoseGan, GeneratesAnyLengthWithoutSeams) {
  test::ScratchDir dir;
  PoseTrainOptions o = tiny(dir / "m.pose");
  o.epochs = 6;
  trainPoseGan(o, {});
  const PoseGenerator g(dir / "m.pose");
  const DatasetInfo info = readDataset(dataset());
  const DatasetSpeaker& ada = *info.speaker("ada");
  NpyArray features;
  for (const DatasetClip& c : ada.clips) {  // a long input: all of ada's clips back to back
    const NpyArray f = readClip(dataset(), info, ada, c).features;
    features.data.insert(features.data.end(), f.data.begin(), f.data.end());
  }
  const size_t fd = size_t(info.featureDims);
  features.data.resize(size_t(1000 + 7) * fd);  // not a multiple of the window
  features.shape = {1007, fd};
  const std::vector<HeadPose> poses = g.generate(features, "ada");
  ASSERT_EQ(poses.size(), 1007u);
  // Windows of 32 start every 24 frames (a quarter overlaps, crossfaded);
  // the tail's window ends at the last frame. Where windows join the head
  // moves as it does inside them: no jump (the largest step at a join within
  // 1.5x the largest inside) and no more motion on average (1.25x). A join
  // is 9 of every 24 frames, so with the noise input the single largest step
  // of a seamless take lands in one about a third of the time.
  std::vector<bool> join(poses.size(), false);
  for (size_t s = 24; s < poses.size(); s += 24) {
    const size_t start = std::min(s, poses.size() - 32);
    for (size_t i = start; i <= std::min(poses.size() - 1, s + 8); ++i) join[i] = true;
  }
  // How much ada really moves: the mean frame-to-frame step of her clips'
  // poses, per dimension, in units of her pose std.
  std::array<double, 6> realStep{};
  double realSteps = 0;
  for (const DatasetClip& c : ada.clips) {
    const std::vector<HeadPose> real = posesFromNpy(readClip(dataset(), info, ada, c).poses);
    for (size_t i = 1; i < real.size(); ++i) {
      for (size_t d = 0; d < 6; ++d) realStep[d] += std::abs(double(toArray(real[i])[d] - toArray(real[i - 1])[d])) / ada.poses.std[d];
    }
    realSteps += double(real.size() - 1);
  }
  for (int d = 0; d < 6; ++d) {
    auto v = [&](size_t i) { return double(toArray(poses[i])[size_t(d)] - toArray(poses[i - 1])[size_t(d)]) / ada.poses.std[size_t(d)]; };
    double inside = 0, seam = 0, insideSum = 0, seamSum = 0, insideCount = 0, seamCount = 0;
    for (size_t i = 1; i < poses.size(); ++i) {
      const double step = std::abs(v(i));
      (join[i] ? seam : inside) = std::max(join[i] ? seam : inside, step);
      (join[i] ? seamSum : insideSum) += step;
      (join[i] ? seamCount : insideCount) += 1;
    }
    EXPECT_LE(seam, 1.5 * inside) << "pose dimension " << d;
    EXPECT_LE(seamSum / seamCount, 1.25 * insideSum / insideCount) << "pose dimension " << d;
    EXPECT_TRUE(std::isfinite(inside));
    // The head moves: a constant (or nearly constant) pose is seamless too,
    // so the take must move on average at least half as much as ada does
    // (0 <= 0 would pass the seam checks above).
    const double moved = insideSum / insideCount, real = realStep[size_t(d)] / realSteps;
    std::printf("pose dimension %d: mean step %.4f std inside windows, %.4f at joins, ada's own %.4f\n", d, moved,
                seamSum / seamCount, real);
    EXPECT_GE(moved, 0.5 * real) << "pose dimension " << d << ": the head barely moves";
    EXPECT_GE(seamSum / seamCount, 0.5 * real) << "pose dimension " << d << ": the head stops at the joins";
  }
  // The first frame starts at the speaker's mean pose.
  EXPECT_NEAR(poses[0].yaw, ada.poses.mean[1], 0.5 * ada.poses.std[1]);
  // Shorter than a window.
  NpyArray shortFeatures = features;
  shortFeatures.data.resize(20 * fd);
  shortFeatures.shape = {20, fd};
  EXPECT_EQ(g.generate(shortFeatures, "boris").size(), 20u);
  EXPECT_THROW(g.generate(features, "carol"), Error);
  // The noise input: another seed is another take, the same seed the same one.
  ASSERT_GT(g.info().config.noiseDims, 0);
  const std::vector<HeadPose> again = g.generate(features, "ada", nullptr, 0), other = g.generate(features, "ada", nullptr, 1);
  double differs = 0;
  for (size_t i = 0; i < poses.size(); ++i) {
    EXPECT_EQ(toArray(again[i]), toArray(poses[i]));
    differs += std::abs(other[i].yaw - poses[i].yaw);
  }
  EXPECT_GT(differs, 0.0);
  // Training calibrated each speaker's postfilter; generate applies it
  // unless told not to, and keeps the start pose.
  ASSERT_FALSE(g.info().speaker("ada")->postfilter.identity());
  const HeadPose start = poses[500];
  const std::vector<HeadPose> filtered = g.generate(features, "ada", &start, 3),
                              raw = g.generate(features, "ada", &start, 3, false);
  EXPECT_EQ(toArray(filtered[0]), toArray(raw[0]));
  EXPECT_NEAR(filtered[0].yaw, start.yaw, 1e-6);
  double changed = 0;
  for (size_t i = 0; i < raw.size(); ++i) changed += std::abs(filtered[i].yaw - raw[i].yaw);
  EXPECT_GT(changed, 0.0);
  // The CNN baseline is the paper's: deterministic, no noise channels.
  PoseTrainOptions c = tiny(dir / "cnn.pose");
  c.config.adversarial = false;
  c.epochs = 1;
  trainPoseGan(c, {});
  const PoseGenerator cnn(dir / "cnn.pose");
  EXPECT_EQ(cnn.info().config.noiseDims, 0);
  const std::vector<HeadPose> c1 = cnn.generate(features, "ada", nullptr, 0), c2 = cnn.generate(features, "ada", nullptr, 7);
  for (size_t i = 0; i < c1.size(); ++i) EXPECT_EQ(toArray(c1[i]), toArray(c2[i]));
  EXPECT_TRUE(cnn.info().speaker("ada")->postfilter.identity());
  try {
    calibratePoseModel(dir / "cnn.pose", dataset(), 0);
    ADD_FAILURE() << "calibrated a CNN";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("cnn.pose: a deterministic pose model"), std::string::npos) << e.what();
  }
  // Calibrating again on the same data gives the same file.
  const std::string before = test::readFile(dir / "m.pose");
  calibratePoseModel(dir / "m.pose", dataset(), o.seed, dir / "again.pose");
  EXPECT_EQ(test::readFile(dir / "again.pose"), before);
}

TEST(PoseGan, DamagedModelFilesAreClearErrors) {
  test::ScratchDir dir;
  trainPoseGan(tiny(dir / "m.pose"), {});
  const std::string bytes = test::readFile(dir / "m.pose");
  std::ofstream(dir / "cut.pose", std::ios::binary) << bytes.substr(0, bytes.size() - 1000);
  std::ofstream(dir / "text.pose") << "hello\n";
  auto message = [](const std::string& path) {
    try {
      PoseGenerator g(path);
    } catch (const Error& e) {
      return std::string(e.what());
    }
    return std::string("(no error)");
  };
  EXPECT_NE(message(dir / "cut.pose").find("cut.pose: truncated or damaged pose model weights"), std::string::npos)
      << message(dir / "cut.pose");
  EXPECT_NE(message(dir / "text.pose").find("not a posetalk pose model"), std::string::npos);
  EXPECT_NE(message(dir / "none.pose").find("no such pose model file"), std::string::npos);
  // Bytes flipped all over the weights: each file loads and generates finite
  // poses, or is one posetalk Error; never a library's exception, never NaN.
  const DatasetInfo info = readDataset(dataset());
  const DatasetSpeaker& ada = *info.speaker("ada");
  const NpyArray features = readClip(dataset(), info, ada, ada.clips[0]).features;
  const size_t weights = bytes.find('\n', bytes.find('\n') + 1) + 1;
  int errors = 0;
  for (int k = 0; k < 24; ++k) {
    std::string damaged = bytes;
    for (int j = 0; j < 8; ++j) damaged[weights + (size_t(k) * 7919 + size_t(j) * 104729) % (bytes.size() - weights)] ^= 0xff;
    const std::string path = dir / ("flip" + std::to_string(k) + ".pose");
    std::ofstream(path, std::ios::binary) << damaged;
    try {
      const PoseGenerator g(path);
      for (const HeadPose& p : g.generate(features, "ada")) {
        for (float v : toArray(p)) ASSERT_TRUE(std::isfinite(v)) << path;
      }
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find(path), std::string::npos) << e.what();
      ++errors;
    } catch (const std::exception& e) {
      ADD_FAILURE() << path << ": " << e.what();
    }
  }
  std::printf("%d of 24 damaged pose models refused\n", errors);
}

// A training killed with SIGKILL resumes from its checkpoint and ends with
// the same model as a run that was never interrupted.
TEST(PoseGanCli, AKilledTrainingResumes) {
  test::ScratchDir dir;
  const std::string args = "train posegan --data " + quote(dataset()) +
                           " --window 32 --width 8 --stride 4 --batch 8 --epochs 8 --lr 1e-3 --threads 1 --seed 2 ";
  ASSERT_EQ(test::posetalk(args + "-q -o " + quote(dir / "whole.pose")).exitCode, 0);
  const std::string model = dir / "killed.pose";
  test::run("(" + std::string(POSETALK_BIN) + " " + args + "-q -o " + quote(model) + " & echo $! > " + quote(dir / "pid") + ")");
  const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(60);
  while (!fs::exists(model + ".ckpt") && std::chrono::steady_clock::now() < until) {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  ASSERT_TRUE(fs::exists(model + ".ckpt")) << "no checkpoint appeared";
  test::run("kill -9 $(cat " + quote(dir / "pid") + ")");
  std::this_thread::sleep_for(std::chrono::milliseconds(200));
  ASSERT_FALSE(fs::exists(model)) << "the run finished before it could be killed";
  const auto resumed = test::posetalk(args + "-o " + quote(model));
  ASSERT_EQ(resumed.exitCode, 0) << resumed.err;
  EXPECT_NE(resumed.err.find("resuming at epoch"), std::string::npos) << resumed.err;
  EXPECT_EQ(test::readFile(model), test::readFile(dir / "whole.pose"));
}

// Data-parallel training (issue 18 item 4): two processes, each half of
// every batch, give the one-process model; a killed two-process run resumes.
TEST(PoseGanCli, TwoProcessesTrainTheOneProcessModelAndResume) {
  test::ScratchDir dir;
  // 12 steps of 9 windows (5 + 4 in two processes). A GAN's training
  // amplifies rounding: over hundreds of steps two runs drift apart as they
  // do between thread counts (1.5% in validation loss after 150 steps here),
  // so equality is asserted over a short run.
  const std::string common = "train posegan --data " + quote(dataset()) + " --window 32 --width 8 --stride 4 --batch 9 "
                             "--lr 1e-3 --threads 1 --seed 3 ";
  std::string args = common + "--epochs 3 --max-windows 36 ";
  ASSERT_EQ(test::posetalk(args + "-q -o " + quote(dir / "one.pose")).exitCode, 0);
  const int port = 20000 + int(getpid() % 20000);
  // Both ranks in the background of one shell; its exit code is rank 0's or rank 1's failure.
  auto twoProcesses = [&](const std::string& model, int p, const std::string& pidFile) {
    const std::string base = std::string(POSETALK_BIN) + " " + args + "-o " + quote(model) +
                             " --world-size 2 --master-port " + std::to_string(p);
    return "( " + base + " --rank 1 2> " + quote(model + ".err1") + " & echo $! > " + quote(pidFile + "1") + "; " +
           base + " --rank 0 2> " + quote(model + ".err0") + " & echo $! > " + quote(pidFile + "0") + "; wait )";
  };
  const test::CommandResult two = test::run(twoProcesses(dir / "two.pose", port, dir / "pid"));
  ASSERT_EQ(two.exitCode, 0) << test::readFile(dir / "two.pose.err0") << test::readFile(dir / "two.pose.err1");
  auto validationLoss = [](const std::string& model) {
    const test::CommandResult r = test::posetalk("model info " + quote(model));
    const size_t at = r.out.find("validation loss ");
    EXPECT_NE(at, std::string::npos) << r.out;
    return at == std::string::npos ? -1.0 : std::stod(r.out.substr(at + 16));
  };
  const double one = validationLoss(dir / "one.pose"), parallel = validationLoss(dir / "two.pose");
  EXPECT_NEAR(parallel, one, 1e-4 * one) << "2 processes vs 1, the same global batch of 9 (5 + 4 windows)";
  // The motion they make: the same to the CSV's precision, give or take rounding.
  const std::string speech = dir / "speech.wav";
  test::ffmpeg("-f lavfi -i sine=frequency=180:duration=3 -ar 16000 " + quote(speech));
  for (const char* m : {"one", "two"}) {
    ASSERT_EQ(test::posetalk("-q predict --audio " + quote(speech) + " --pose-model " + quote(dir / (m + std::string(".pose"))) +
                             " --speaker ada -o " + quote(dir / m) + "/")
                  .exitCode,
              0);
  }
  const PoseSequence a = readPoseCsv(dir / "one/poses.csv"), b = readPoseCsv(dir / "two/poses.csv");
  ASSERT_EQ(a.poses.size(), b.poses.size());
  double worst = 0;
  for (size_t i = 0; i < a.poses.size(); ++i) {
    worst = std::max({worst, std::abs(double(a.poses[i].pitch) - b.poses[i].pitch),
                      std::abs(double(a.poses[i].yaw) - b.poses[i].yaw), std::abs(double(a.poses[i].roll) - b.poses[i].roll)});
  }
  EXPECT_LT(worst, 2e-4) << "radians";
  EXPECT_FALSE(fs::exists(dir / "two.pose.ckpt"));

  // Both ranks killed after a checkpoint, then run again: rank 0 resumes and
  // the model is the uninterrupted two-process one (a longer run, to be
  // killed in the middle of).
  args = common + "--epochs 6 ";
  ASSERT_EQ(test::run(twoProcesses(dir / "whole.pose", port + 3, dir / "wpid")).exitCode, 0);
  const std::string killed = dir / "killed.pose";
  test::Background run("sh -c " + quote(twoProcesses(killed, port + 1, dir / "kpid")));
  ASSERT_TRUE(test::waitUntil([&] { return fs::exists(killed + ".ckpt") || !run.running(); }, 60)) << "no checkpoint";
  test::run("kill -9 $(cat " + quote(dir / "kpid0") + ") $(cat " + quote(dir / "kpid1") + ") 2> /dev/null");
  ASSERT_TRUE(test::waitUntil([&] { return !run.running(); }, 20));
  ASSERT_FALSE(fs::exists(killed)) << "the run finished before it could be killed";
  const test::CommandResult resumed = test::run(twoProcesses(killed, port + 2, dir / "rpid"));
  ASSERT_EQ(resumed.exitCode, 0) << test::readFile(killed + ".err0") << test::readFile(killed + ".err1");
  EXPECT_NE(test::readFile(killed + ".err0").find("resuming at epoch"), std::string::npos) << test::readFile(killed + ".err0");
  EXPECT_EQ(test::readFile(killed), test::readFile(dir / "whole.pose"));
  // A rank beyond the world is a usage error.
  const test::CommandResult bad = test::posetalk(args + "-o " + quote(dir / "x.pose") + " --world-size 2 --rank 2");
  EXPECT_EQ(bad.exitCode, 2) << bad.err;
}

}  // namespace
}  // namespace posetalk

namespace posetalk {
namespace {

FaceTrainOptions tinyFace(const std::string& output) {
  FaceTrainOptions o;
  o.dataset = dataset();
  o.output = output;
  o.config.width = 16;
  o.epochs = 3;
  o.batch = 32;
  o.stride = 3;
  o.learningRate = 1e-3;
  o.threads = 1;
  // The paper's plain loss: in 3 toy epochs the closure weighting trades the
  // unweighted vertex error asserted below for closures (8.08 vs the mean
  // face's 7.50 with it); its effect on full models is in docs/learning.md.
  o.closureWeight = 0;
  o.seed = 4;
  return o;
}

// The weighted vertex error of coefficients against the truth, frame by frame.
double vertexError(const NpyArray& predicted, const NpyArray& truth, const Eigen::MatrixXd& gram) {
  double sum = 0;
  const size_t k = truth.cols();
  for (size_t t = 0; t < truth.rows(); ++t) {
    Eigen::VectorXd e = Eigen::VectorXd::Zero(static_cast<Eigen::Index>(k));
    for (size_t d = 0; d < k; ++d) e[Eigen::Index(d)] = double(predicted.data[t * k + d]) - truth.data[t * k + d];
    sum += e.dot(gram * e);
  }
  return sum / double(truth.rows());
}

TEST(PgFace, LearnsTheFaceFromSpeechAndPoseDeterministically) {
  test::ScratchDir dir;
  const FaceModelInfo info = trainPgFace(tinyFace(dir / "a.face"), {});
  trainPgFace(tinyFace(dir / "b.face"), {});
  EXPECT_EQ(test::readFile(dir / "a.face"), test::readFile(dir / "b.face"));
  EXPECT_FALSE(fs::exists(dir / "a.face.ckpt"));
  ASSERT_EQ(info.speakers.size(), 2u);

  // On a test clip, the trained model's vertices are closer to the truth than
  // the mean face's (its starting point): it learned from speech and pose.
  const DatasetInfo data = readDataset(dataset());
  const DatasetSpeaker& ada = *data.speaker("ada");
  const DatasetClip* test = nullptr;
  for (const DatasetClip& c : ada.clips) {
    if (c.split == Split::Test) test = &c;
  }
  ASSERT_NE(test, nullptr);
  const ClipArrays clip = readClip(dataset(), data, ada, *test);
  const std::vector<HeadPose> poses = posesFromNpy(clip.poses);
  const FaceGenerator face(dir / "a.face");
  const NpyArray predicted = face.generate(clip.features, poses, "ada");
  ASSERT_EQ(predicted.rows(), clip.coefficients.rows());
  const Eigen::MatrixXd gram = shapeLossGram(makeBuiltinHead(), 10);
  NpyArray mean = clip.coefficients;
  const size_t k = mean.cols();
  std::vector<double> avg(k, 0.0);
  for (size_t t = 0; t < mean.rows(); ++t) {
    for (size_t d = 0; d < k; ++d) avg[d] += mean.data[t * k + d] / double(mean.rows());
  }
  for (size_t t = 0; t < mean.rows(); ++t) {
    for (size_t d = 0; d < k; ++d) mean.data[t * k + d] = float(avg[d]);
  }
  // Even this clip's own mean face (which a model cannot know) is beaten.
  EXPECT_LT(vertexError(predicted, clip.coefficients, gram), vertexError(mean, clip.coefficients, gram));
  EXPECT_THROW(face.generate(clip.features, std::vector<HeadPose>(3), "ada"), Error);
}

TEST(PgFace, TheGramMatrixGivesTheWeightedVertexError) {
  const MorphableModel m = makeBuiltinHead();
  const Eigen::MatrixXd g = shapeLossGram(m, 10);
  Eigen::VectorXf id = Eigen::VectorXf::Zero(m.identityCount()), ex = Eigen::VectorXf::Zero(m.expressionCount());
  ex[0] = 0.7f, id[3] = 0.4f;
  const Eigen::VectorXf a = m.evaluate(Eigen::VectorXf::Zero(m.identityCount()), Eigen::VectorXf::Zero(m.expressionCount()));
  const Eigen::VectorXf b = m.evaluate(id, ex);
  std::vector<double> w(size_t(m.vertexCount()), 1.0);
  for (uint32_t v : m.regions.at("lower_face")) w[v] = 10;
  double direct = 0, total = 0;
  for (int v = 0; v < m.vertexCount(); ++v) {
    direct += w[size_t(v)] * double((b.segment<3>(3 * v) - a.segment<3>(3 * v)).squaredNorm());
    total += w[size_t(v)];
  }
  Eigen::VectorXd c(m.identityCount() + m.expressionCount());
  c << id.cast<double>(), ex.cast<double>();
  EXPECT_NEAR(c.dot(g * c), direct / total, 1e-4 * direct / total);
}

}  // namespace
}  // namespace posetalk

#include "src/eval/figures.h"
#include "src/eval/model_eval.h"
#include "src/core/random.h"
#include "src/eval/motion_realism.h"

namespace posetalk {
namespace {

// A head turning in all three axes (radians), `scale` times as far about `rest`.
std::vector<HeadPose> turning(size_t frames, double scale, double phase = 0, double rest = 0.1) {
  std::vector<HeadPose> p(frames);
  for (size_t t = 0; t < frames; ++t) {
    const double x = double(t) * 0.15 + phase;
    p[t].pitch = float(rest + scale * 0.03 * std::sin(x));
    p[t].yaw = float(-rest + scale * 0.06 * std::sin(0.5 * x + 1));
    p[t].roll = float(scale * 0.02 * std::cos(0.7 * x));
    p[t].tz = 650;
  }
  return p;
}

TEST(MotionRealism, AmplitudeRatiosArePooledOverWindows) {
  AmplitudeSums same, doubled, still;
  for (int w = 0; w < 3; ++w) {
    const std::vector<HeadPose> real = turning(256, 1, w);
    same.add(real, real);
    // Twice the motion about another rest pose: the rest pose is not amplitude.
    doubled.add(turning(256, 2, w, 0.3), real);
    still.add(std::vector<HeadPose>(256, real[0]), real);
  }
  for (size_t k = 0; k < 3; ++k) {
    EXPECT_DOUBLE_EQ(same.ratio()[k], 1.0);
    EXPECT_NEAR(doubled.ratio()[k], 2.0, 1e-5);
    EXPECT_EQ(still.ratio()[k], 0.0);
  }
  EXPECT_DOUBLE_EQ(same.velocityRatio(), 1.0);
  EXPECT_NEAR(doubled.velocityRatio(), 2.0, 1e-5);
  EXPECT_EQ(still.velocityRatio(), 0.0);
  EXPECT_NEAR(same.realRms()[1], 0.06 / std::sqrt(2.0), 0.01);
  // A window where the real head rests does not blow the ratio up: the sums
  // pool, so the generated head moving there counts against the motion elsewhere.
  AmplitudeSums pooled;
  const std::vector<HeadPose> real = turning(256, 1);
  pooled.add(real, real);
  pooled.add(turning(256, 0.1), std::vector<HeadPose>(256, real[0]));
  EXPECT_TRUE(std::isfinite(pooled.ratio()[0]));
  EXPECT_NEAR(pooled.ratio()[0], std::sqrt(1.0 + 0.01), 1e-3);
  AmplitudeSums merged = same;
  merged.merge(doubled);
  EXPECT_NEAR(merged.ratio()[0], std::sqrt((1.0 + 4.0) / 2.0), 1e-5);
  EXPECT_EQ(merged.windows, 6u);
}

// A slow turn and a fast wobble, each with its own size: [frames][6] rows.
std::vector<float> slowAndFast(size_t frames, double slow, double fast, double phase = 0) {
  std::vector<float> p(frames * 6);
  for (size_t t = 0; t < frames; ++t) {
    const double x = double(t) / 30.0;
    for (size_t k = 0; k < 6; ++k) {
      p[t * 6 + k] = float(0.1 * double(k) + slow * std::sin(2 * M_PI * 0.15 * x + phase + double(k)) +
                           fast * std::sin(2 * M_PI * 3.0 * x + 2 * phase + double(k)));
    }
  }
  return p;
}

TEST(PosePostfilter, BandsAddUpToTheMotionAndKeepTheFirstFrame) {
  const std::vector<float> p = slowAndFast(256, 1, 0.2);
  std::vector<double> d(256);
  for (size_t t = 0; t < d.size(); ++t) d[t] = p[t * 6 + 1];
  const PosePostfilter f;
  const auto bands = motionBands(d, f, 30);
  ASSERT_EQ(bands.size(), kPostfilterBands);
  for (size_t t = 0; t < d.size(); ++t) {
    double sum = 0;
    for (const auto& b : bands) sum += b[t];
    EXPECT_NEAR(sum, d[t] - d[0], 1e-9);
  }
  for (const auto& b : bands) EXPECT_NEAR(b[0], 0.0, 1e-12);
  // The 3 Hz wobble (0.2) lives in the three fastest bands, the 0.15 Hz turn
  // (1) mostly in the slowest.
  double fast = 0, slow = 0;
  for (size_t t = 16; t < d.size() - 16; ++t) {  // away from the ends' reflections
    const double x = double(t) / 30.0, wobble = 0.2 * std::sin(2 * M_PI * 3.0 * x + 1);
    fast += std::pow(bands[0][t] + bands[1][t] + bands[2][t] - wobble, 2);
    slow += std::pow(bands[kPostfilterBands - 1][t], 2);
  }
  EXPECT_LT(std::sqrt(fast / 224), 0.02);
  EXPECT_GT(std::sqrt(slow / 224), 0.5);
  // Gains of 1 change nothing; any gains keep the first frame exactly.
  std::vector<float> same = p;
  applyPostfilter(f, 30, same.data(), 256);
  EXPECT_EQ(same, p);
  PosePostfilter g;
  for (auto& row : g.gains) row = {4, 3, 2, 0.5, 0.25, 2};
  std::vector<float> filtered = p;
  applyPostfilter(g, 30, filtered.data(), 256);
  for (size_t k = 0; k < 6; ++k) EXPECT_EQ(filtered[k], p[k]);
  EXPECT_NE(filtered, p);
}

TEST(PosePostfilter, CalibrationGivesTheRealSpreadAndSpeed) {
  // The generator turns at half the real size and wobbles at twice the real
  // speed: one gain could not fix both; the bands' gains do.
  PostfilterSums sums;
  AmplitudeSums before;
  std::vector<std::pair<std::vector<float>, std::vector<float>>> windows;
  for (int w = 0; w < 4; ++w) {
    windows.push_back({slowAndFast(256, 0.5, 0.2, 0.7 * w), slowAndFast(256, 1, 0.1, 0.7 * w + 0.3)});
    sums.add(windows.back().first, windows.back().second, 30);
  }
  EXPECT_EQ(sums.windows, 4u);
  const PosePostfilter f = sums.solve();
  AmplitudeSums raw, filtered;
  auto poses = [](const std::vector<float>& v) {
    std::vector<HeadPose> out(v.size() / 6);
    for (size_t t = 0; t < out.size(); ++t) out[t] = {v[t * 6], v[t * 6 + 1], v[t * 6 + 2], v[t * 6 + 3], v[t * 6 + 4], v[t * 6 + 5]};
    return out;
  };
  for (auto [generated, real] : windows) {
    raw.add(poses(generated), poses(real));
    applyPostfilter(f, 30, generated.data(), 256);
    filtered.add(poses(generated), poses(real));
  }
  EXPECT_GT(raw.velocityRatio(), 1.3);
  EXPECT_LT(raw.ratio()[1], 0.7);
  for (size_t k = 0; k < 3; ++k) EXPECT_NEAR(filtered.ratio()[k], 1.0, 0.1) << "axis " << k;
  EXPECT_NEAR(filtered.velocityRatio(), 1.0, 0.1);
  // A dimension the real head never moves in keeps gain 1.
  PostfilterSums still;
  still.add(slowAndFast(256, 0.5, 0.2), std::vector<float>(256 * 6, 0.25f), 30);
  EXPECT_TRUE(still.solve().identity());
}

TEST(PosePostfilter, BlendingTheMeanTakeFollowsTheTruthAndKeepsTakesApart) {
  // The speech predicts half of each window's real motion (the mean take);
  // each take adds a motion of its own the truth does not follow.
  auto plus = [](std::vector<float> a, const std::vector<float>& b) {  // b relative to its first frame
    for (size_t i = 0; i < a.size(); ++i) a[i] += b[i] - b[i % 6];
    return a;
  };
  struct Window {
    std::vector<float> real, mean;
    std::array<std::vector<float>, 2> takes;
  };
  std::vector<Window> windows;
  PostfilterSums single, blended;
  for (int w = 0; w < 8; ++w) {
    Window win;
    win.real = slowAndFast(256, 1, 0.1, 0.7 * w);
    win.mean.resize(win.real.size());
    for (size_t i = 0; i < win.mean.size(); ++i) win.mean[i] = float(win.real[i % 6] + 0.5 * (win.real[i] - win.real[i % 6]));
    for (int i = 0; i < 2; ++i) {
      win.takes[size_t(i)] = plus(win.mean, slowAndFast(256, 0.6, 0.15, 0.7 * w + 2.1 + i));
      single.add(win.takes[size_t(i)], win.real, 30);
      blended.add(win.takes[size_t(i)], win.real, 30, &win.mean);
    }
    windows.push_back(std::move(win));
  }
  const PosePostfilter one = single.solve(), blend = blended.solve();
  EXPECT_EQ(one.meanTakes, 0);
  EXPECT_EQ(blend.meanTakes, kMeanTakes);
  EXPECT_FALSE(blend.identity());
  // Equal gains for both sources are the single-source filter: the bands are linear.
  PosePostfilter same = one;
  same.meanTakes = 1;
  same.departureGains = same.gains;
  std::vector<float> a = windows[0].takes[0], b = a;
  applyPostfilter(one, 30, a.data(), 256);
  applyPostfilter(same, 30, b.data(), 256, windows[0].mean.data());
  for (size_t i = 0; i < a.size(); ++i) EXPECT_NEAR(a[i], b[i], 1e-5);
  // Blended, the takes are closer to the truth than scaled alone, at the
  // blend's spread, and two takes still differ.
  double errorOne = 0, errorBlend = 0;
  std::array<double, 6> spread{}, realSpread{}, apart{};
  for (Window& win : windows) {
    std::array<std::vector<float>, 2> out;
    for (size_t i = 0; i < 2; ++i) {
      std::vector<float> x = win.takes[i];
      applyPostfilter(one, 30, x.data(), 256);
      out[i] = win.takes[i];
      applyPostfilter(blend, 30, out[i].data(), 256, win.mean.data());
      EXPECT_EQ(std::vector<float>(out[i].begin(), out[i].begin() + 6), std::vector<float>(win.real.begin(), win.real.begin() + 6))
          << "the first frame stays";
      for (size_t j = 0; j < x.size(); ++j) {
        errorOne += std::pow(x[j] - win.real[j], 2);
        errorBlend += std::pow(out[i][j] - win.real[j], 2);
      }
      for (size_t k = 0; k < 6; ++k) {
        spread[k] += windowedSpread(out[i].data(), 256, k, 256);
        realSpread[k] += windowedSpread(win.real.data(), 256, k, 256);
      }
    }
    for (size_t j = 0; j < out[0].size(); ++j) apart[j % 6] += std::abs(out[0][j] - out[1][j]) / 256;
  }
  EXPECT_LT(errorBlend, 0.7 * errorOne);
  for (size_t k = 0; k < 6; ++k) {
    const double ratio = std::sqrt(spread[k] / realSpread[k]);
    EXPECT_NEAR(ratio, blendSpread(k), 0.1) << "dimension " << k;
    // Over the real spread: at least what the departure's share gives.
    EXPECT_GT(apart[k] / double(windows.size()) / std::sqrt(realSpread[k] / double(2 * windows.size())), 0.3)
        << "dimension " << k;
  }
}

TEST(PosePostfilter, TheTakesLevelMovesTowardsThePersonsSpread) {
  // Identity gains, a level target per dimension over 256-frame windows.
  PosePostfilter f;
  f.spreadWindow = 256;
  std::vector<float> take = slowAndFast(600, 0.5, 0.1);
  std::vector<double> have(6);
  for (size_t k = 0; k < 6; ++k) have[k] = std::sqrt(windowedSpread(take.data(), 600, k, 256));
  f.spread = {2 * have[0], have[1], 0.5 * have[2], 100 * have[3], 0.01 * have[4], 0};
  std::vector<float> levelled = take;
  applyPostfilter(f, 30, levelled.data(), 600);
  const double a = kLevelStrength;
  const double expected[6] = {std::pow(2.0, a), 1, std::pow(0.5, a), std::min(std::pow(100.0, a), kLevelLimit),
                              std::max(std::pow(0.01, a), 1 / kLevelLimit), 1};
  for (size_t k = 0; k < 6; ++k) {
    EXPECT_EQ(levelled[k], take[k]) << "the first frame stays, dimension " << k;
    EXPECT_NEAR(std::sqrt(windowedSpread(levelled.data(), 600, k, 256)) / have[k], expected[k], 1e-4) << "dimension " << k;
  }
  // A take of one window or less keeps the generator's level (within a
  // window it follows the speech); at one and a half windows, half the strength.
  for (size_t frames : {200, 256}) {
    std::vector<float> shortTake(take.begin(), take.begin() + long(frames * 6)), same = shortTake;
    applyPostfilter(f, 30, same.data(), frames);
    EXPECT_EQ(same, shortTake) << frames << " frames";
  }
  std::vector<float> mid(take.begin(), take.begin() + 384 * 6), midAfter = mid;
  applyPostfilter(f, 30, midAfter.data(), 384);
  const double midHave = std::sqrt(windowedSpread(mid.data(), 384, 0, 256));
  EXPECT_NEAR(std::sqrt(windowedSpread(midAfter.data(), 384, 0, 256)) / midHave,
              std::pow(f.spread[0] / midHave, 0.5 * kLevelStrength), 1e-4);
  // A head that does not move stays still.
  std::vector<float> still(600 * 6, 0.25f), stillAfter = still;
  applyPostfilter(f, 30, stillAfter.data(), 600);
  EXPECT_EQ(stillAfter, still);
  // The windows: every window / 4 frames, and one more that ends at the last frame.
  std::vector<float> ramp(300 * 6);
  for (size_t t = 0; t < 300; ++t) ramp[t * 6] = float(t);
  const double window = 256, rampVariance = (window * window - 1) / 12;  // of any 256 consecutive integers
  EXPECT_NEAR(windowedSpread(ramp.data(), 300, 0, 256), rampVariance, 1e-6);
  EXPECT_NEAR(windowedSpread(ramp.data(), 100, 0, 256), (100.0 * 100 - 1) / 12, 1e-6) << "shorter: the whole take";
  // Calibration gives the real windows' spread as the target.
  PostfilterSums sums;
  sums.add(slowAndFast(256, 0.5, 0.2), slowAndFast(256, 1, 0.1), 30);
  const PosePostfilter solved = sums.solve();
  const std::vector<float> real = slowAndFast(256, 1, 0.1);
  EXPECT_EQ(solved.spreadWindow, 256);
  for (size_t k = 0; k < 6; ++k) {
    EXPECT_NEAR(solved.spread[k], std::sqrt(windowedSpread(real.data(), 256, k, 256)), 1e-5) << "dimension " << k;
  }
}

TEST(MotionRealism, DiversityIsTheMeanDifferenceOfTwoTakes) {
  DiversitySums d;
  std::vector<HeadPose> a = turning(100, 1), b = a;
  for (size_t t = 0; t < b.size(); ++t) b[t].yaw += t % 2 ? 0.01f : -0.01f;
  d.add(a, a);
  d.add(a, b);
  EXPECT_EQ(d.mean()[0], 0.0);
  EXPECT_NEAR(d.mean()[1], 0.005, 1e-6);  // 0.01 on half the frames
  EXPECT_EQ(d.mean()[2], 0.0);
}

TEST(MotionRealism, BeatsAreSpeedMinimaAndScoreByDistanceToSpeechBeats) {
  // argrelextrema(np.less, order=2): strictly below every neighbour within 2; never the edges.
  EXPECT_EQ(strictLocalMinima({3, 2, 1, 2, 3, 3, 0.5, 3, 1, 3, 3}, 2), (std::vector<size_t>{2, 6}));
  EXPECT_EQ(strictLocalMinima({1, 2, 3, 2, 1}, 1), std::vector<size_t>{});
  EXPECT_EQ(strictLocalMinima({2, 1, 1, 2}, 1), std::vector<size_t>{});  // a flat floor is no beat
  EXPECT_EQ(beatOrder(30), 5u);
  EXPECT_EQ(beatOrder(60), 10u);  // mint's order at AIST++'s rate
  // A yaw swing: the head is slowest where it turns back, every half period.
  std::vector<HeadPose> swing(120);
  for (size_t t = 0; t < swing.size(); ++t) swing[t].yaw = float(0.1 * std::sin(2 * M_PI * (double(t) + 0.25) / 40));
  // It turns at 9.75, 29.75, ...: the slowest step ends at frames 10, 30, ...
  EXPECT_EQ(motionBeats(swing, 30), (std::vector<size_t>{10, 30, 50, 70, 90, 110}));
  EXPECT_TRUE(motionBeats(std::vector<HeadPose>(120), 30).empty()) << "a still head makes no beats";

  BeatSums on, near, off, none;
  const std::vector<size_t> speech = {10, 40, 70, 100};
  on.add({10, 40, 70}, speech);
  near.add({13, 43, 67}, speech);  // 3 frames away: exp(-1/2)
  off.add({25, 55, 85}, speech);   // 15 frames away
  none.add({}, speech);
  EXPECT_DOUBLE_EQ(on.mean(), 1.0);
  EXPECT_NEAR(near.mean(), std::exp(-0.5), 1e-12);
  EXPECT_LT(off.mean(), 1e-5);
  EXPECT_EQ(none.mean(), 0.0);
  BeatSums both = on;
  both.merge(near);
  EXPECT_NEAR(both.mean(), (3 + 3 * std::exp(-0.5)) / 6, 1e-12);
}

TEST(MotionRealism, SpeechBeatsAreEnergyOnsets) {
  // Quiet noise with tone bursts starting at known frames (30 fps, 16 kHz).
  const double fps = 30;
  const size_t frames = 150;
  std::vector<float> audio(size_t(frames / fps * 16000));
  Random random(1);
  for (float& s : audio) s = float(1e-4 * random.normal());
  const std::vector<size_t> starts = {20, 45, 80, 120};
  for (size_t f : starts) {
    for (size_t i = size_t(double(f) / fps * 16000); i < size_t((double(f) + 8) / fps * 16000); ++i) {
      audio[i] += float(0.3 * std::sin(2 * M_PI * 220 * double(i) / 16000));
    }
  }
  const std::vector<size_t> onsets = energyOnsets(frameEnergyDb(audio, fps, frames));
  ASSERT_EQ(onsets.size(), starts.size());
  for (size_t i = 0; i < starts.size(); ++i) EXPECT_LE(std::abs(long(onsets[i]) - long(starts[i])), 1) << i;
  EXPECT_TRUE(energyOnsets(frameEnergyDb(std::vector<float>(audio.size(), 0.0f), fps, frames)).empty());
}

TEST(MotionRealism, FrechetDistanceOfGaussians) {
  Random random(3);
  std::vector<std::vector<float>> a, shifted;
  for (int i = 0; i < 200; ++i) {
    std::vector<float> x(5);
    for (size_t k = 0; k < x.size(); ++k) x[k] = float(random.normal() * (1.0 + double(k)));
    x[1] += 0.5f * x[0];  // correlated
    a.push_back(x);
    for (size_t k = 0; k < x.size(); ++k) x[k] += float(k == 2 ? 3.0 : k == 4 ? -4.0 : 0.0);
    shifted.push_back(x);
  }
  const Gaussian g = fitGaussian(a);
  EXPECT_EQ(g.samples, 200u);
  EXPECT_NEAR(frechetDistance(g, g), 0.0, 1e-9);
  EXPECT_NEAR(frechetDistance(g, fitGaussian(shifted)), 25.0, 1e-3);  // |(0, 0, 3, 0, -4)|^2
  // 1-D: N(0, 1) vs N(0, 4): 1 + 4 - 2 * sqrt(1 * 4) = 1
  Gaussian one, four;
  one.mean = four.mean = Eigen::VectorXd::Zero(1);
  one.covariance = Eigen::MatrixXd::Constant(1, 1, 1.0);
  four.covariance = Eigen::MatrixXd::Constant(1, 1, 4.0);
  EXPECT_NEAR(frechetDistance(one, four), 1.0, 1e-12);
  EXPECT_NEAR(frechetDistance(four, one), 1.0, 1e-12);
  // Rank-deficient covariances (fewer windows than dimensions) stay finite and symmetric.
  const std::vector<std::vector<float>> few(a.begin(), a.begin() + 3), other(shifted.begin() + 3, shifted.begin() + 6);
  const double ab = frechetDistance(fitGaussian(few), fitGaussian(other)), ba = frechetDistance(fitGaussian(other), fitGaussian(few));
  EXPECT_TRUE(std::isfinite(ab) && ab > 0);
  EXPECT_NEAR(ab, ba, 1e-6 * ab);
}

TEST(ModelEval, TablesTwoAndThreeOnTheTestSplit) {
  test::ScratchDir dir;
  trainPoseGan(tiny(dir / "gan.pose"), {});
  PoseTrainOptions cnn = tiny(dir / "cnn.pose");
  cnn.config.adversarial = false;
  trainPoseGan(cnn, {});
  trainPgFace(tinyFace(dir / "pg.face"), {});
  FaceTrainOptions fixed = tinyFace(dir / "fixed.face");
  fixed.config.fixedIdentity = true;
  trainPgFace(fixed, {});

  ModelEvalOptions o;
  o.dataset = dataset();
  o.window = 32;
  o.posegan = dir / "gan.pose";
  o.cnn = dir / "cnn.pose";
  o.pgface = dir / "pg.face";
  o.fixedFace = dir / "fixed.face";
  o.classifierEpochs = 8;
  const ModelEvalReport r = evaluateModels(o);
  ASSERT_EQ(r.table2.size(), 5u);
  ASSERT_EQ(r.table3.size(), 2u);
  for (const PoseScore& p : r.table2) {
    EXPECT_TRUE(std::isfinite(p.pose) && p.pose > 0) << p.method;
    EXPECT_GT(p.windows, 0u);
  }
  // Mean never moves: its L_p-motion is the true motion's energy, which every
  // method that follows the truth even roughly must not exceed by much, and
  // its L_pose is the truth's spread (about 2 for normalized poses: the
  // window term plus the initial-pose term).
  EXPECT_NEAR(r.table2[0].pose, 2.0, 1.0);
  EXPECT_EQ(r.table2[0].method, "Mean");
  EXPECT_EQ(r.table2[4].method, "PoseGAN");
  // The generators start from the true initial pose: they beat Mean there.
  EXPECT_LT(r.table2[4].pose, r.table2[0].pose);
  EXPECT_LT(r.table2[3].pose, r.table2[0].pose);
  for (const FaceScore& f : r.table3) EXPECT_TRUE(std::isfinite(f.shape) && f.shape > 0) << f.method;
  ASSERT_EQ(r.table4.size(), 6u);  // Real, Mean, Random, NN, CNN, PoseGAN
  EXPECT_EQ(r.table4[0].method, "Real");
  for (const ConfidenceScore& c : r.table4) {
    EXPECT_TRUE(c.confidence >= 0 && c.confidence <= 1) << c.method;
    EXPECT_TRUE(c.rival == "ada" || c.rival == "boris") << c.method << " " << c.rival;
    EXPECT_LE(c.confidence + c.rivalConfidence, 1.0 + 1e-6) << c.method;
  }
  // Two speakers: the judge knows real motion better than a head that never moves.
  EXPECT_GT(r.table4[0].confidence, r.table4[1].confidence);
  EXPECT_TRUE(r.hasOffset);
  EXPECT_LE(std::abs(r.avOffset), 2) << "correlation " << r.avCorrelation;
  // Table 1: the SVM fitted on real (speech, pose) correlations prefers the
  // real test windows to real poses from elsewhere.
  ASSERT_EQ(r.table1.size(), 5u);  // Real, Random, NN, CNN, PoseGAN
  EXPECT_EQ(r.table1[0].method, "Real");
  EXPECT_EQ(r.table1[1].method, "Random");
  EXPECT_GT(r.table1[0].score, r.table1[1].score);
  for (const CouplingRow& c : r.table1) EXPECT_TRUE(c.accepted >= 0 && c.accepted <= 1) << c.method;
  // Table 4's amplitude-aware judge scores the same methods in the same order.
  ASSERT_EQ(r.table4Amplitude.size(), r.table4.size());
  for (size_t i = 0; i < r.table4.size(); ++i) {
    EXPECT_EQ(r.table4Amplitude[i].method, r.table4[i].method);
    EXPECT_TRUE(r.table4Amplitude[i].confidence >= 0 && r.table4Amplitude[i].confidence <= 1) << r.table4[i].method;
  }
  EXPECT_GT(r.table4Amplitude[0].confidence, r.table4Amplitude[1].confidence) << "real motion over a still head";
  // Table 5: a row per (method, speaker) and one over all speakers.
  ASSERT_EQ(r.table5.size(), 6u * 3u);
  auto row = [&](const std::string& method, const std::string& speaker) {
    const auto it = std::find_if(r.table5.begin(), r.table5.end(),
                                 [&](const MotionRealismRow& x) { return x.method == method && x.speaker == speaker; });
    EXPECT_NE(it, r.table5.end()) << method << " " << speaker;
    return it == r.table5.end() ? MotionRealismRow{} : *it;
  };
  const MotionRealismRow real = row("Real", "all"), mean = row("Mean", "all");
  for (size_t k = 0; k < 3; ++k) {
    EXPECT_DOUBLE_EQ(real.amplitude[k], 1.0);
    EXPECT_EQ(mean.amplitude[k], 0.0);  // the mean pose never moves
    EXPECT_EQ(mean.diversity[k], 0.0);
    EXPECT_EQ(row("NN", "all").diversity[k], 0.0);  // no seed: the same take twice
    EXPECT_GT(row("Random", "all").diversity[k], 0.0);  // another seed, another stretch of real motion
    EXPECT_GT(real.realRmsDegrees[k], 0.0);
  }
  EXPECT_DOUBLE_EQ(real.velocity, 1.0);
  EXPECT_EQ(mean.velocity, 0.0);
  EXPECT_FALSE(real.hasDiversity);
  EXPECT_TRUE(mean.hasDiversity);
  ASSERT_TRUE(real.hasFrechet && mean.hasFrechet);
  EXPECT_NEAR(real.frechet, 0.0, 1e-4) << "real windows against themselves";
  EXPECT_GT(mean.frechet, 10 * (real.frechet + 1e-3));
  EXPECT_EQ(mean.motionBeats, 0u);
  EXPECT_EQ(mean.beatAlign, 0.0);
  EXPECT_GT(real.motionBeats, 0u);
  EXPECT_TRUE(real.beatAlign > 0 && real.beatAlign <= 1);
  EXPECT_GT(r.speechBeats, 0u);
  EXPECT_EQ(row("PoseGAN", "ada").windows + row("PoseGAN", "boris").windows, row("PoseGAN", "all").windows);
  EXPECT_EQ(row("PoseGAN", "all").windows, r.table2[4].windows);

  // One speaker's windows only: fewer, and the judges still know both speakers.
  ModelEvalOptions one = o;
  one.speakers = {"boris"};
  one.classifierEpochs = 2;
  const ModelEvalReport b = evaluateModels(one);
  ASSERT_EQ(b.table2.size(), 5u);
  EXPECT_LT(b.table2[0].windows, r.table2[0].windows);
  EXPECT_GT(b.table2[0].windows, 0u);

  writeEvalCsv(r, dir.path());
  EXPECT_NE(test::readFile(dir / "table2.csv").find("PoseGAN,"), std::string::npos);
  EXPECT_NE(test::readFile(dir / "eval.md").find("| Fixed identity |"), std::string::npos);
  EXPECT_NE(test::readFile(dir / "table4.csv").find("Real,"), std::string::npos);
  // The paper's judge's columns first, as before; the amplitude-aware one's after.
  EXPECT_EQ(test::readFile(dir / "table4.csv")
                .rfind("method,true_speaker_confidence,named,rival,rival_confidence,windows,amplitude_confidence,"
                       "amplitude_named,amplitude_rival,amplitude_rival_confidence\n",
                       0),
            0u);
  const std::string t5 = test::readFile(dir / "table5.csv");
  EXPECT_EQ(t5.rfind("method,speaker,amplitude_pitch,amplitude_yaw,amplitude_roll,velocity,frechet,", 0), 0u);
  EXPECT_NE(t5.find("\nReal,all,1.000000,1.000000,1.000000,1.000000,"), std::string::npos) << t5;
  EXPECT_NE(t5.find("\nMean,boris,0.000000,0.000000,0.000000,0.000000,"), std::string::npos) << t5;
  EXPECT_NE(test::readFile(dir / "eval.md").find("Table 5: motion realism"), std::string::npos);
  EXPECT_NE(test::readFile(dir / "table1.csv").find("PoseGAN,"), std::string::npos);
  // Every method's poses over each speaker's first test window, for the figures.
  const std::string poses = test::readFile(dir / "poses.csv");
  EXPECT_EQ(poses.rfind("speaker,method,frame,pose_Rx,pose_Ry,pose_Rz,pose_Tx,pose_Ty,pose_Tz\n", 0), 0u);
  const size_t at = poses.find("\nada,Real,0,");
  ASSERT_NE(at, std::string::npos);
  {  // the real track is the first test clip's tracked pose, in radians and millimetres
    const DatasetInfo info = readDataset(o.dataset);
    const DatasetSpeaker& ada = *info.speaker("ada");
    const auto first = std::find_if(ada.clips.begin(), ada.clips.end(), [](const DatasetClip& c) { return c.split == Split::Test; });
    ASSERT_NE(first, ada.clips.end());
    const HeadPose truth = posesFromNpy(readClip(o.dataset, info, ada, *first).poses)[0];
    double rx = 0, ry = 0, rz = 0, tx = 0, ty = 0, tz = 0;
    ASSERT_EQ(std::sscanf(poses.c_str() + at, "\nada,Real,0,%lf,%lf,%lf,%lf,%lf,%lf", &rx, &ry, &rz, &tx, &ty, &tz), 6);
    EXPECT_NEAR(rx, truth.pitch, 1e-5);
    EXPECT_NEAR(ry, truth.yaw, 1e-5);
    EXPECT_NEAR(rz, truth.roll, 1e-5);
    EXPECT_NEAR(tz, truth.tz, 1e-3);
  }
  EXPECT_NE(poses.find("\nboris,PoseGAN,31,"), std::string::npos);  // one window of 32
  EXPECT_EQ(poses.find("\nboris,PoseGAN,32,"), std::string::npos);
  FigureOptions figures;
  figures.input = figures.output = dir.path();
  const std::vector<std::string> written = makeFigures(figures);
  EXPECT_EQ(written.size(), 7u);  // table1-5, poses-ada, poses-boris
  EXPECT_EQ(written[4], dir / "table5.png");
  EXPECT_EQ(written.back(), dir / "poses-boris.png");
}

TEST(SynthCli, PoseBaselinesDrawOnTheDataset) {
  test::ScratchDir dir;
  trainPgFace(tinyFace(dir / "pg.face"), {});
  const std::string common = "synth --text 'Hello there.' --speaker boris --face-model " + quote(dir / "pg.face") +
                             " --width 32 --height 32 -D samples=1 -q";
  for (const char* method : {"random", "nn"}) {
    const std::string out = dir / (std::string(method) + ".mp4");
    const auto r = test::posetalk(common + " --pose-model " + method + " --data " + quote(dataset()) + " -o " + quote(out));
    EXPECT_EQ(r.exitCode, 0) << method << ": " << r.err;
    EXPECT_GT(fs::file_size(out), 1000u) << method;
  }
  const auto noData = test::posetalk(common + " --pose-model nn -o " + quote(dir / "x.mp4"));
  EXPECT_EQ(noData.exitCode, 1);
  EXPECT_NE(noData.err.find("--pose-model nn: needs --data"), std::string::npos) << noData.err;
  const auto nobody = test::posetalk("synth --text 'Hi.' --speaker zed --pose-model random --data " + quote(dataset()) +
                                     " --face-model " + quote(dir / "pg.face") + " -q -o " + quote(dir / "y.mp4"));
  EXPECT_EQ(nobody.exitCode, 1);
  EXPECT_NE(nobody.err.find("--speaker zed: not in --data"), std::string::npos) << nobody.err;
  EXPECT_FALSE(fs::exists(dir / "x.mp4") || fs::exists(dir / "y.mp4"));
}

}  // namespace
}  // namespace posetalk

namespace posetalk {
namespace {

TEST(FinetuneCli, PersonalizesBothNetworksToOneSpeaker) {
  test::ScratchDir dir;
  trainPoseGan(tiny(dir / "all.pose"), {});
  trainPgFace(tinyFace(dir / "all.face"), {});
  const auto r = test::posetalk("finetune --data " + quote(dataset()) + " --speaker boris --pose-init " +
                                quote(dir / "all.pose") + " --face-init " + quote(dir / "all.face") + " -o " +
                                quote(dir / "boris") + " --epochs 2 --threads 1 -q");
  ASSERT_EQ(r.exitCode, 0) << r.err;
  const PoseGenerator pose(dir / "boris/posegan-boris.pose");
  ASSERT_EQ(pose.info().speakers.size(), 1u);
  EXPECT_EQ(pose.info().speakers[0].name, "boris");
  EXPECT_EQ(pose.info().config.window, 32);  // the pretrained network's shape
  EXPECT_NE(test::readFile(dir / "boris/posegan-boris.pose"), test::readFile(dir / "all.pose"));
  const FaceGenerator face(dir / "boris/pgface-boris.face");
  EXPECT_EQ(face.info().speakers.size(), 1u);
  const auto bad = test::posetalk("finetune --data " + quote(dataset()) + " --speaker nobody --pose-init " +
                                  quote(dir / "all.pose") + " --face-init " + quote(dir / "all.face") + " -o " +
                                  quote(dir / "x") + " -q");
  EXPECT_EQ(bad.exitCode, 1);
  EXPECT_NE(bad.err.find("--speaker nobody: not in dataset"), std::string::npos) << bad.err;
}

}  // namespace
}  // namespace posetalk

namespace posetalk {
namespace {

// --- The lips close at /p b m/ (src/motion/lip_closure.h) -------------------

TEST(LipClosure, WeightsCoverTheBilabialsFramesAndAtLeastOne) {
  const std::vector<PhoneSegment> phones = {
      {phoneIndex("M"), 0.30, 0.42, 0},    // frames 9.0-12.6 at 30 fps: 9..12 inside
      {phoneIndex("AA"), 0.42, 0.90, 0},   // not a bilabial
      {phoneIndex("P"), 1.334, 1.340, 0},  // shorter than a frame: frame 40 (1.333 s) still closes
      {phoneIndex("B"), 2.00, 2.10, 0},
  };
  const std::vector<float> w = bilabialClosureWeights(phones, 30.0, 70);
  ASSERT_EQ(w.size(), 70u);
  for (int i : {9, 10, 11, 12, 40, 60, 61, 62}) EXPECT_FLOAT_EQ(w[size_t(i)], 1.0f) << "frame " << i;
  EXPECT_GT(w[13], 0.3f);                 // falling off after the phone (13 ms: 0.51)...
  EXPECT_LT(w[13], 0.7f);
  EXPECT_LT(w[14], 0.2f);
  EXPECT_FLOAT_EQ(w[25], 0.0f);           // ...and gone during the vowel
  EXPECT_FLOAT_EQ(w[0], 0.0f);
  EXPECT_LT(w[41], w[40]);
}

TEST(LipClosure, ClosesTheLipsOverAnOpenJaw) {
  const std::vector<std::string> names = {"jawOpen", "mouthClose", "mouthLowerDown", "mouthSmile_L", "mouthPress"};
  // Three rows of [identity 1 | expression 5]: closed fully, half, and left alone.
  const std::vector<float> row = {7, 0.5f, 0.1f, 0.4f, 0.3f, 0.0f};
  std::vector<float> c;
  for (int i = 0; i < 3; ++i) c.insert(c.end(), row.begin(), row.end());
  ASSERT_TRUE(applyLipClosures({1.0f, 0.5f, 0.0f}, names, c.data(), 6, 1));
  EXPECT_FLOAT_EQ(c[0], 7);     // identity untouched
  EXPECT_FLOAT_EQ(c[1], 0.0f);  // the jaw closes
  EXPECT_FLOAT_EQ(c[2], 0.0f);  // nothing left for mouthClose to shut
  EXPECT_FLOAT_EQ(c[3], 0.0f);  // the lower lip no longer drops
  EXPECT_FLOAT_EQ(c[4], 0.3f);  // a smile is not the closure's business
  EXPECT_FLOAT_EQ(c[5], 0.5f);  // the lips press
  EXPECT_FLOAT_EQ(c[7], 0.25f);  // half a closure: half the jaw
  EXPECT_FLOAT_EQ(c[11], 0.25f);
  for (int k = 12; k < 18; ++k) EXPECT_FLOAT_EQ(c[size_t(k)], row[size_t(k - 12)]);
  // A head without mouthClose: nothing to close the lips with, nothing changed.
  std::vector<float> d = {0.5f, 0.4f};
  EXPECT_FALSE(applyLipClosures({1.0f}, {"jawOpen", "mouthLowerDown"}, d.data(), 2, 0));
  EXPECT_FLOAT_EQ(d[0], 0.5f);
}

TEST(LipClosure, TheMouthRestsInPausesAndMovesNearSpeech) {
  const std::vector<PhoneSegment> phones = {
      {phoneIndex("SIL"), 0.00, 0.50, 0},  // the audio's start: rest up to the speech
      {phoneIndex("AA"), 0.50, 0.80, 0},
      {phoneIndex("SIL"), 0.80, 0.90, 0},  // shorter than 150 ms: the model's
      {phoneIndex("IY"), 0.90, 1.20, 0},
      {phoneIndex("SIL"), 1.20, 2.00, 0},  // a pause: rest in its middle, less near the speech
      {phoneIndex("AA"), 2.00, 2.30, 0},
  };
  const std::vector<float> w = pauseRestWeights(phones, 30.0, 70);
  EXPECT_NEAR(w[0], 1.0f, 1e-3);
  EXPECT_GT(w[14], 0.5f);       // 33 ms before the speech (1 - e^(-33/45) = 0.52)
  EXPECT_FLOAT_EQ(w[15], 0.0f);  // speech
  EXPECT_FLOAT_EQ(w[25], 0.0f);  // the short pause
  EXPECT_NEAR(w[48], 1.0f, 1e-3);  // the middle of the long pause
  EXPECT_LT(w[37], 0.6f);          // 33 ms after the speech
  EXPECT_LT(w[59], 0.6f);          // 33 ms before it
  const std::vector<std::string> names = {"jawOpen", "mouthFunnel", "eyeBlink_L"};
  std::vector<float> c = {0.4f, 0.2f, 0.7f, 0.4f, 0.2f, 0.7f};
  applyMouthRest({1.0f, 0.5f}, names, c.data(), 3, 0);
  EXPECT_EQ(c, (std::vector<float>{0.0f, 0.0f, 0.7f, 0.2f, 0.1f, 0.7f}));  // blinks are not the mouth
}

}  // namespace
}  // namespace posetalk

namespace posetalk {
namespace {

// PGFace as PoseGAN: SIGKILLed after its first checkpoint, run again, it
// resumes and ends with the bytes of a run never interrupted; no checkpoint
// and none of the resumed run's temporaries are left.
// Data-parallel PGFace: two processes, each half of every batch, give the
// one-process model's validation loss.
TEST(PgFaceCli, TwoProcessesTrainTheOneProcessModel) {
  test::ScratchDir dir;
  const std::string args = "train pgface --data " + quote(dataset()) +
                           " --width 16 --batch 33 --epochs 3 --stride 3 --max-samples 330 --lr 1e-3 --threads 1 --seed 4 ";
  ASSERT_EQ(test::posetalk("-q " + args + "-o " + quote(dir / "one.face")).exitCode, 0);
  const int port = 20000 + int((getpid() + 7919) % 20000);
  const std::string two = dir / "two.face";
  const std::string base = std::string(POSETALK_BIN) + " -q " + args + "-o " + quote(two) + " --world-size 2 --master-port " +
                           std::to_string(port);
  const test::CommandResult r = test::run("( " + base + " --rank 1 & " + base + " --rank 0; wait )");
  ASSERT_EQ(r.exitCode, 0) << r.err;
  auto validationLoss = [](const std::string& model) {
    const test::CommandResult info = test::posetalk("model info " + quote(model));
    const size_t at = info.out.find("validation loss ");
    EXPECT_NE(at, std::string::npos) << info.out;
    return at == std::string::npos ? -1.0 : std::stod(info.out.substr(at + 16));
  };
  const double one = validationLoss(dir / "one.face");
  EXPECT_NEAR(validationLoss(two), one, 1e-4 * one) << "2 processes (17 + 16 pairs a step) vs 1";
  EXPECT_FALSE(fs::exists(two + ".ckpt"));
}

TEST(PgFaceCli, AKilledTrainingResumesToTheSameBytes) {
  test::ScratchDir dir;
  const std::string args = quote(POSETALK_BIN) + " train pgface --data " + quote(dataset()) +
                           " --width 16 --epochs 8 --batch 32 --stride 3 --lr 1e-3 --threads 1 --seed 4 ";
  const auto whole = test::run(args + "-q -o " + quote(dir / "whole/m.face"));
  ASSERT_EQ(whole.exitCode, 0) << whole.err;
  const std::string model = dir / "killed/m.face";
  {
    test::Background run(args + "-q -o " + quote(model) + " >/dev/null 2>&1");
    ASSERT_TRUE(test::waitUntil([&] { return fs::exists(model + ".ckpt") || !run.running(); }, 60));
    ASSERT_TRUE(run.kill(SIGKILL)) << "the run ended before it could be killed";
    const int status = run.wait();
    EXPECT_TRUE(WIFSIGNALED(status) && WTERMSIG(status) == SIGKILL) << "wait status " << status;
  }
  ASSERT_TRUE(fs::exists(model + ".ckpt"));
  ASSERT_FALSE(fs::exists(model)) << "the run finished before it could be killed";
  std::set<std::string> killedTemps;
  for (const auto& e : fs::directory_iterator(dir / "killed")) {
    const std::string name = e.path().filename().string();
    if (name != "m.face.ckpt") killedTemps.insert(name);
  }
  const auto resumed = test::run(args + "-o " + quote(model));
  ASSERT_EQ(resumed.exitCode, 0) << resumed.err;
  EXPECT_NE(resumed.err.find("resuming at epoch"), std::string::npos) << resumed.err;
  EXPECT_TRUE(test::readFile(model) == test::readFile(dir / "whole/m.face")) << "the resumed model differs";
  EXPECT_FALSE(fs::exists(model + ".ckpt"));
  for (const auto& e : fs::directory_iterator(dir / "killed")) {
    const std::string name = e.path().filename().string();
    EXPECT_TRUE(name == "m.face" || killedTemps.count(name)) << "left: " << name;
  }
}

}  // namespace
}  // namespace posetalk
