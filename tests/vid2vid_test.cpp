// vid2vid/: image metrics, the generator's training (determinism, resuming,
// learning a mapping), model files and TorchScript modules, and the CLI:
// dataset render-video -> train vid2vid -> eval vid2vid -> synth --vid2vid.
#include <arpa/inet.h>
#include <gtest/gtest.h>
#include <netinet/in.h>
#include <signal.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <OpenImageIO/imageio.h>
#include <torch/script.h>
#include <torch/serialize.h>

#include <array>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <functional>
#include <map>
#include <set>
#include <sstream>

#include "src/app/vid2vid_frames.h"
#include "src/core/error.h"
#include "src/data/dataset.h"
#include "src/video/video_reader.h"
#include "tests/test_support.h"
#include "vid2vid/vid2vid.h"

namespace posetalk {
namespace {

namespace fs = std::filesystem;
using test::quote;

TEST(Vid2VidMetrics, PsnrAndSsimOnKnownImages) {
  const int w = 24, h = 20;
  std::vector<uint8_t> a(size_t(w) * h * 3), b;
  for (size_t i = 0; i < a.size(); ++i) a[i] = uint8_t((i * 37) % 200 + 20);
  EXPECT_EQ(psnr(a.data(), a.data(), a.size()), 100.0);
  EXPECT_NEAR(ssim(a.data(), a.data(), w, h), 1.0, 1e-9);
  b = a;
  for (uint8_t& v : b) v = uint8_t(v + 10);  // MSE 100
  EXPECT_NEAR(psnr(a.data(), b.data(), a.size()), 10 * std::log10(255.0 * 255.0 / 100.0), 1e-9);
  // A brightness shift keeps the structure; scrambling it does not.
  std::vector<uint8_t> c = a;
  std::reverse(c.begin(), c.end());
  const double shifted = ssim(a.data(), b.data(), w, h), scrambled = ssim(a.data(), c.data(), w, h);
  EXPECT_GT(shifted, 0.9);
  EXPECT_LT(scrambled, 0.5);
  EXPECT_NEAR(ssim(a.data(), c.data(), w, h), ssim(c.data(), a.data(), w, h), 1e-12);
  EXPECT_THROW(ssim(a.data(), a.data(), 8, 8), Error);
}

// Runs of a bright square moving over a gradient; the target is the
// rendering's negative, brighter at the "mouth" box.
Vid2VidData toyData(int runs, int frames, int size = 16) {
  Vid2VidData d;
  d.width = d.height = size;
  for (int r = 0; r < runs; ++r) {
    Vid2VidRun run;
    for (int f = 0; f < frames; ++f) {
      for (int y = 0; y < size; ++y) {
        for (int x = 0; x < size; ++x) {
          const int sx = (r * 3 + f) % (size - 4), inside = x >= sx && x < sx + 4 && y >= 4 && y < 8;
          for (int c = 0; c < 3; ++c) {
            const uint8_t v = uint8_t(inside ? 230 : 10 * x + 5 * y + 20 * c);
            run.renders.push_back(v);
            run.targets.push_back(uint8_t(255 - v));
          }
        }
      }
      run.mouth.push_back({4, 8, 12, 12});
    }
    d.runs.push_back(run);
  }
  return d;
}

Vid2VidTrainOptions toyOptions(const std::string& output, int iterations) {
  Vid2VidTrainOptions o;
  o.output = output;
  o.config.width = 4;
  o.config.downsampling = 1;
  o.config.residualBlocks = 1;
  o.iterations = iterations;
  o.batch = 2;
  o.learningRate = 2e-3;
  o.checkpointEvery = 2;
  o.threads = 1;
  o.seed = 3;
  return o;
}

TEST(Vid2VidTraining, DeterministicResumesAndLearns) {
  test::ScratchDir dir;
  const Vid2VidData data = toyData(3, 4);
  trainVid2Vid(toyOptions(dir / "a.v2v", 6), data, {});
  trainVid2Vid(toyOptions(dir / "b.v2v", 6), data, {});
  EXPECT_EQ(test::readFile(dir / "a.v2v"), test::readFile(dir / "b.v2v"));
  EXPECT_FALSE(fs::exists(dir / "a.v2v.ckpt"));

  // Stopped after iteration 3 (the checkpoint holds 2), then run again: the same bytes.
  struct Stop {};
  EXPECT_THROW(trainVid2Vid(toyOptions(dir / "c.v2v", 6), data,
                            [](const Vid2VidProgress& p) {
                              if (p.iteration == 3) throw Stop{};
                            }),
               Stop);
  ASSERT_TRUE(fs::exists(dir / "c.v2v.ckpt"));
  EXPECT_FALSE(fs::exists(dir / "c.v2v"));
  bool resumed = false;
  trainVid2Vid(toyOptions(dir / "c.v2v", 6), data, [&](const Vid2VidProgress& p) { resumed = resumed || p.resumed; });
  EXPECT_TRUE(resumed);
  EXPECT_EQ(test::readFile(dir / "a.v2v"), test::readFile(dir / "c.v2v"));

  // Long enough to learn the negative: well above the identity mapping.
  std::vector<int> sampled;
  trainVid2Vid(toyOptions(dir / "d.v2v", 150), data, {},
               [&](int i, const std::vector<uint8_t>& rgb, int w, int h) {
                 EXPECT_EQ(w, 3 * data.width);
                 EXPECT_EQ(h, data.height);
                 EXPECT_EQ(rgb.size(), size_t(w) * size_t(h) * 3);
                 sampled.push_back(i);
               },
               50);
  EXPECT_EQ(sampled, (std::vector<int>{50, 100, 150}));
  const auto scores = evaluateVid2Vid(data, dir / "d.v2v", "");
  ASSERT_EQ(scores.size(), 2u);
  EXPECT_GT(scores[1].psnr, scores[0].psnr + 6) << scores[0].psnr << " vs " << scores[1].psnr;
  Vid2VidGenerator g(dir / "d.v2v");
  EXPECT_TRUE(g.info().config.temporal);
  EXPECT_EQ(g.info().config.width, 4);
  EXPECT_EQ(g.info().trainedWidth, 16);
}

// posetalk's models run a hand-scheduled forward (vid2vid.cpp's
// FastGenerator): its frames are the network module's own, within float
// rounding (a level of 8 bits in a few pixels), through a sequence (each
// frame made from the last), for the shipped temporal and per-frame
// generators and a toy one of another shape (1 downsampling, width 4); and
// on two threads, the same bytes as on one.
TEST(Vid2VidGenerator, TheHandScheduledForwardMakesTheModulesFrames) {
  test::ScratchDir dir;
  trainVid2Vid(toyOptions(dir / "toy.v2v", 2), toyData(1, 3), {});
  const std::string models = std::string(POSETALK_SOURCE_DIR) + "/models/";
  struct Case {
    std::string model;
    int size, frames;
  };
  for (const Case& c : {Case{models + "vid2vid-ada.v2v", 256, 3}, Case{models + "vid2vid-ada.v2v", 64, 12},
                        Case{models + "vid2vid-ada.v2v", 36, 3},  // 9 rows of 4x4 blocks: the last convolution uncut
                        Case{models + "vid2vid-ada-per-frame.v2v", 64, 4}, Case{dir / "toy.v2v", 16, 6}}) {
    Vid2VidGenerator fast(c.model), two(c.model, 2), module(c.model);
    module.useModuleForward(true);
    fast.check(c.size, c.size);
    two.check(c.size, c.size);
    module.check(c.size, c.size);
    std::vector<uint8_t> frame(size_t(c.size) * size_t(c.size) * 3), a, b, a2;
    int worst = 0;
    size_t differing = 0;
    for (int f = 0; f < c.frames; ++f) {
      for (int y = 0; y < c.size; ++y) {  // a moving, noisy pattern
        for (int x = 0; x < c.size; ++x) {
          for (int k = 0; k < 3; ++k) {
            const double v = 128 + 100 * std::sin(0.2 * (x + 2 * f) * 64 / c.size + 0.3 * y * (k + 1) * 64 / c.size);
            frame[(size_t(y) * size_t(c.size) + size_t(x)) * 3 + size_t(k)] = uint8_t(v + double((x * 7 + y * 13 + f) % 9));
          }
        }
      }
      fast.next(frame.data(), c.size, c.size, a);
      module.next(frame.data(), c.size, c.size, b);
      two.next(frame.data(), c.size, c.size, a2);
      ASSERT_EQ(a.size(), b.size());
      ASSERT_EQ(a, a2) << c.model << " at " << c.size << ", frame " << f << ": two threads changed the bytes";
      for (size_t i = 0; i < a.size(); ++i) {
        worst = std::max(worst, std::abs(int(a[i]) - int(b[i])));
        differing += a[i] != b[i];
      }
    }
    EXPECT_LE(worst, 1) << c.model << " at " << c.size;
    EXPECT_LT(double(differing), 1e-3 * double(c.frames) * double(a.size())) << c.model << " at " << c.size;
  }
}

TEST(Vid2VidGenerator, BadFilesAndSizesAreClearErrors) {
  test::ScratchDir dir;
  auto message = [](const std::string& path) {
    try {
      Vid2VidGenerator g(path);
      g.check(16, 16);
    } catch (const Error& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_NE(message(dir / "none.v2v").find("no such vid2vid model"), std::string::npos);
  std::ofstream(dir / "junk.pt") << "not a model";
  EXPECT_NE(message(dir / "junk.pt").find("neither a posetalk vid2vid model nor a TorchScript module"), std::string::npos);
  std::ofstream(dir / "pose.pose") << "POSETALK-POSE-MODEL\n{}\n";
  EXPECT_NE(message(dir / "pose.pose").find("a POSETALK-POSE-MODEL file, not a vid2vid model"), std::string::npos);
  trainVid2Vid(toyOptions(dir / "m.v2v", 1), toyData(1, 3), {});
  const std::string bytes = test::readFile(dir / "m.v2v");
  std::ofstream(dir / "cut.v2v", std::ios::binary) << bytes.substr(0, bytes.size() / 2);
  EXPECT_NE(message(dir / "cut.v2v").find("truncated or damaged vid2vid model weights"), std::string::npos);
  Vid2VidGenerator g(dir / "m.v2v");
  try {
    g.check(17, 16);
    ADD_FAILURE() << "an odd width passed";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("multiple of 2; 17x16 is not"), std::string::npos) << e.what();
  }
}

TEST(Vid2VidGenerator, RunsTorchScriptModulesAndChecksTheirShape) {
  test::ScratchDir dir;
  torch::jit::Module negative("Negative");
  negative.define(R"(
def forward(self, render, previous_render, previous_generated):
    return -render
)");
  negative.save(dir / "negative.pt");
  torch::jit::Module wrong("Wrong");
  wrong.define(R"(
def forward(self, render, previous_render, previous_generated):
    return render[:, 0:1]
)");
  wrong.save(dir / "wrong.pt");

  Vid2VidGenerator g(dir / "negative.pt");
  EXPECT_TRUE(g.info().torchScript);
  g.check(8, 6);
  std::vector<uint8_t> in(8 * 6 * 3), out;
  for (size_t i = 0; i < in.size(); ++i) in[i] = uint8_t(i * 5);
  g.next(in.data(), 8, 6, out);
  ASSERT_EQ(out.size(), in.size());
  for (size_t i = 0; i < in.size(); ++i) EXPECT_NEAR(int(out[i]), 255 - int(in[i]), 1) << i;
  Vid2VidGenerator bad(dir / "wrong.pt");
  try {
    bad.check(8, 6);
    ADD_FAILURE() << "a one-channel output passed";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("expected the same shape"), std::string::npos) << e.what();
  }
}

TEST(VideoReader, DecodesWhatTheWriterWrote) {
  test::ScratchDir dir;
  test::ffmpeg("-f lavfi -i color=c=red:size=32x24:rate=25 -t 0.4 -c:v libx264 -pix_fmt yuv420p " + quote(dir / "red.mp4"));
  VideoReader r(dir / "red.mp4");
  EXPECT_EQ(r.width(), 32);
  EXPECT_EQ(r.height(), 24);
  EXPECT_NEAR(r.fps(), 25, 1e-6);
  std::vector<uint8_t> rgb;
  int frames = 0;
  while (r.next(rgb)) {
    ASSERT_EQ(rgb.size(), 32u * 24 * 3);
    EXPECT_GT(rgb[0], 200);
    EXPECT_LT(rgb[1], 40);
    ++frames;
  }
  EXPECT_EQ(frames, 10);
  std::ofstream(dir / "text.mp4") << "hello";
  EXPECT_THROW(VideoReader(dir / "text.mp4"), Error);
  EXPECT_THROW(VideoReader(dir / "missing.mp4"), Error);
}

// An imported clip has no video.mp4 of its own: its frames come from the
// video it was cut from, starting at the first frame the tracker kept.
TEST(Vid2VidFrames, ImportedClipsReadTheirSourceVideoFromTheirFirstFrame) {
  test::ScratchDir dir;
  const std::string video = dir / "talk.mp4", ds = dir / "ds";
  test::ffmpeg("-f lavfi -i testsrc=size=32x32:rate=30 -t 2 -c:v libx264 -pix_fmt yuv420p " + quote(video));
  DatasetInfo settings;
  settings.model = "builtin";
  settings.identityDims = 42;
  settings.expressionDims = 28;
  for (int k = 0; k < 28; ++k) settings.expressionNames.push_back("e" + std::to_string(k));
  settings.createdBy = "test";
  {
    DatasetBuilder b = DatasetBuilder::create(ds, settings, false);
    for (const char* name : {"talk_01", "talk_02", "talk_03"}) {
      const size_t n = 30;
      ClipArrays a;
      a.features.shape = {n, 29};
      a.features.data.assign(n * 29, 0.0f);
      a.poses.shape = a.posesTracked.shape = {n, 6};
      for (size_t t = 0; t < n; ++t) a.poses.data.insert(a.poses.data.end(), {0, 0, 0, 0, 0, 650});
      a.posesTracked = a.poses;
      a.coefficients.shape = {n, 70};
      a.coefficients.data.assign(n * 70, 0.0f);
      b.addClip("pat", name, std::vector<float>(16000, 0.0f), a,
                {{"video", video}, {"video_frames", std::string(name) == "talk_02" ? "11-40" : "1-30"}});
    }
    b.commit();
  }
  Vid2VidFrameOptions o;
  o.dataset = ds;
  o.speaker = "pat";
  o.splits = {Split::Train, Split::Validation, Split::Test};
  o.conditioning.overrides = {"samples=1"};
  o.maxFrames = 90;
  o.runLength = 30;
  const Vid2VidData data = loadVid2VidFrames(o);
  ASSERT_EQ(data.width, 32);
  ASSERT_EQ(data.runs.size(), 3u);
  std::vector<std::vector<uint8_t>> frames;
  VideoReader r(video);
  for (std::vector<uint8_t> f; r.next(f);) frames.push_back(f);
  const size_t bytes = 32 * 32 * 3;
  const DatasetInfo info = readDataset(ds);
  for (size_t k = 0; k < 3; ++k) {
    const size_t first = info.speaker("pat")->clips[k].name == "talk_02" ? 10 : 0;
    const std::vector<uint8_t> got(data.runs[k].targets.begin(), data.runs[k].targets.begin() + long(bytes));
    EXPECT_EQ(got, frames[first]) << info.speaker("pat")->clips[k].name;
  }
  fs::remove(video);
  try {
    loadVid2VidFrames(o);
    ADD_FAILURE() << "a missing source video passed";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("its source video"), std::string::npos) << e.what();
  }
}

TEST(Vid2VidCli, RenderVideoTrainEvaluateAndSynth) {
  test::ScratchDir dir;
  const std::string ds = dir / "ds", small = " -D camera.width=32 -D camera.height=32 -D samples=1";
  ASSERT_EQ(test::posetalk("dataset synth -o " + quote(ds) + " --speakers 1 --minutes 0.3 --clip-seconds 6 -q").exitCode, 0);
  // Without videos, training says what to do.
  const std::string train = "train vid2vid --data " + quote(ds) + " --speaker ada -o " + quote(dir / "ada.v2v") +
                            " --frames 16 --iterations 4 --batch 1 --width 4 --downsampling 1 --blocks 1 --samples-every 2 "
                            "--threads 1 -q";
  const auto missing = test::posetalk(train);
  EXPECT_EQ(missing.exitCode, 1);
  EXPECT_NE(missing.err.find("video.mp4: missing"), std::string::npos) << missing.err;
  EXPECT_NE(missing.err.find("dataset render-video"), std::string::npos) << missing.err;

  const auto render = test::posetalk("dataset render-video --data " + quote(ds) + " --speaker ada --scene " +
                                     quote(std::string(POSETALK_SOURCE_DIR) + "/scenes/vid2vid-target.json") + small + " -q");
  ASSERT_EQ(render.exitCode, 0) << render.err;
  const test::MediaProbe p = test::probe(ds + "/ada/clip01/video.mp4");
  ASSERT_TRUE(p.find("video") && p.find("audio"));
  EXPECT_EQ(p.find("video")->width, 32);

  const auto trained = test::posetalk(train);
  ASSERT_EQ(trained.exitCode, 0) << trained.err;
  EXPECT_TRUE(fs::exists(dir / "ada.v2v.samples/iter_0000004.png"));
  const auto eval = test::posetalk("eval vid2vid --data " + quote(ds) + " --speaker ada --generator " +
                                   quote(dir / "ada.v2v") + " --frames 48 --out " + quote(dir / "eval") + " -q");
  ASSERT_EQ(eval.exitCode, 0) << eval.err;
  EXPECT_NE(eval.out.find("| Identity (the rendering) |"), std::string::npos) << eval.out;
  EXPECT_NE(eval.out.find("| Temporal generator |"), std::string::npos) << eval.out;
  EXPECT_NE(test::readFile(dir / "eval/vid2vid.csv").find("Temporal generator,"), std::string::npos);
  {  // two runs of 24: two rows of (rendering, generated, real)
    auto examples = OIIO::ImageInput::open(dir / "eval/examples.png");
    ASSERT_TRUE(examples);
    EXPECT_EQ(examples->spec().width, 3 * 32);
    EXPECT_EQ(examples->spec().height, 2 * 32);
  }

  // synth: the frames come from the generator, the sound stays.
  const std::string synth = "synth --text 'Hello.' --width 32 --height 32 -D samples=1 -q -o ";
  ASSERT_EQ(test::posetalk(synth + quote(dir / "plain.mp4")).exitCode, 0);
  const auto refined = test::posetalk(synth + quote(dir / "refined.mp4") + " --vid2vid " + quote(dir / "ada.v2v"));
  ASSERT_EQ(refined.exitCode, 0) << refined.err;
  const test::MediaProbe a = test::probe(dir / "plain.mp4"), b = test::probe(dir / "refined.mp4");
  ASSERT_TRUE(b.find("audio") && b.find("video"));
  EXPECT_NEAR(a.find("video")->durationSeconds, b.find("video")->durationSeconds, 1e-6);
  EXPECT_NE(test::readFile(dir / "plain.mp4"), test::readFile(dir / "refined.mp4"));
  const auto odd = test::posetalk("synth --text 'Hi.' --width 33 --height 32 -q -o " + quote(dir / "odd.mp4") +
                                  " --vid2vid " + quote(dir / "ada.v2v"));
  EXPECT_EQ(odd.exitCode, 1);
  EXPECT_NE(odd.err.find("33x32 is not"), std::string::npos) << odd.err;
  EXPECT_FALSE(fs::exists(dir / "odd.mp4"));
}

// A small dataset of speaker ada with its video rendered at 32x32 (the
// scene of docs/vid2vid.md): what the training tests train on.
const char* const kSmall = " -D camera.width=32 -D camera.height=32 -D samples=1";
void makeRenderedSpeaker(const std::string& ds) {
  ASSERT_EQ(test::posetalk("dataset synth -o " + quote(ds) + " --speakers 1 --minutes 0.3 --clip-seconds 6 -q").exitCode, 0);
  const auto render = test::posetalk("dataset render-video --data " + quote(ds) + " --speaker ada --scene " +
                                     quote(std::string(POSETALK_SOURCE_DIR) + "/scenes/vid2vid-target.json") + kSmall + " -q");
  ASSERT_EQ(render.exitCode, 0) << render.err;
}

// train vid2vid SIGKILLed after its checkpoint at iteration 50, run again:
// it resumes and ends with the bytes of a run never interrupted; no checkpoint
// and none of the resumed run's temporaries are left.
TEST(Vid2VidCli, AKilledTrainingResumesToTheSameBytes) {
  test::ScratchDir dir;
  const std::string ds = dir / "ds";
  ASSERT_NO_FATAL_FAILURE(makeRenderedSpeaker(ds));
  const std::string train = quote(POSETALK_BIN) + " train vid2vid --data " + quote(ds) + " --speaker ada" + kSmall +
                            " --frames 16 --iterations 120 --batch 1 --width 4 --downsampling 1 --blocks 1"
                            " --samples-every 0 --threads 1 --seed 3 -o ";
  const auto whole = test::run(train + quote(dir / "whole/m.v2v") + " -q");
  ASSERT_EQ(whole.exitCode, 0) << whole.err;
  const std::string model = dir / "killed/m.v2v";
  {
    test::Background run(train + quote(model) + " -q >/dev/null 2>&1");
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
    if (name != "m.v2v.ckpt") killedTemps.insert(name);
  }
  const auto resumed = test::run(train + quote(model));
  ASSERT_EQ(resumed.exitCode, 0) << resumed.err;
  EXPECT_NE(resumed.err.find("resuming at iteration"), std::string::npos) << resumed.err;
  EXPECT_TRUE(test::readFile(model) == test::readFile(dir / "whole/m.v2v")) << "the resumed model differs";
  EXPECT_FALSE(fs::exists(model + ".ckpt"));
  for (const auto& e : fs::directory_iterator(dir / "killed")) {
    const std::string name = e.path().filename().string();
    EXPECT_TRUE(name == "m.v2v" || killedTemps.count(name)) << "left: " << name;
  }
}

// The shipped generators on sentences ada never said (another seed than
// scripts/train-vid2vid.sh's): the temporal one far nearer the video than
// the rendering itself (the identity mapping), and steadier than the
// per-frame one (issue 20's shipped-model regression test).
TEST(Vid2VidCli, TheShippedGeneratorBeatsTheRenderingAndFlickersLessThanThePerFrameOne) {
  test::ScratchDir dir;
  const std::string ds = dir / "ds", models = std::string(POSETALK_SOURCE_DIR) + "/models/";
  ASSERT_EQ(test::posetalk("-q dataset synth -o " + quote(ds) + " --speakers 1 --minutes 0.4 --clip-seconds 8 --seed 7").exitCode, 0);
  const auto render = test::posetalk("-q dataset render-video --data " + quote(ds) + " --speaker ada --split test --scene " +
                                     quote(std::string(POSETALK_SOURCE_DIR) + "/scenes/vid2vid-target.json"));
  ASSERT_EQ(render.exitCode, 0) << render.err;
  int videos = 0;  // --split test: the held-out clip's only
  for (const auto& e : fs::recursive_directory_iterator(ds)) videos += e.path().filename() == "video.mp4";
  EXPECT_EQ(videos, 1);
  const auto r = test::posetalk("-q eval vid2vid --data " + quote(ds) + " --speaker ada --generator " +
                                quote(models + "vid2vid-ada.v2v") + " --per-frame-generator " +
                                quote(models + "vid2vid-ada-per-frame.v2v") + " --frames 48 --out " + quote(dir / "eval"));
  ASSERT_EQ(r.exitCode, 0) << r.err;
  std::map<std::string, std::vector<double>> rows;  // method -> PSNR, SSIM, flicker
  std::istringstream csv(test::readFile(dir / "eval/vid2vid.csv"));
  std::string line;
  std::getline(csv, line);
  while (std::getline(csv, line)) {
    std::istringstream cells(line);
    std::string method, cell;
    std::getline(cells, method, ',');
    while (std::getline(cells, cell, ',')) rows[method].push_back(std::atof(cell.c_str()));
  }
  ASSERT_EQ(rows.size(), 3u) << test::readFile(dir / "eval/vid2vid.csv");
  std::vector<double> identity, perFrame, temporal;
  for (const auto& [method, v] : rows) {
    if (method.find("dentity") != std::string::npos) identity = v;
    if (method.find("er-frame") != std::string::npos) perFrame = v;
    if (method.find("emporal") != std::string::npos) temporal = v;
  }
  ASSERT_GE(identity.size(), 3u);
  ASSERT_GE(perFrame.size(), 3u);
  ASSERT_GE(temporal.size(), 3u);
  EXPECT_GT(temporal[0], identity[0] + 10) << "PSNR (dB) over the rendering itself";
  EXPECT_GT(temporal[1], identity[1]) << "SSIM over the rendering itself";
  EXPECT_LT(temporal[2], perFrame[2]) << "flicker against the per-frame generator's";
}

TEST(Vid2VidCli, SameBytesForAnyThreadCount) {
  test::ScratchDir dir;
  trainVid2Vid(toyOptions(dir / "m.v2v", 2), toyData(1, 3), {});
  const std::string synth = "synth --text 'Hello.' --width 32 --height 32 -D samples=1 -q --vid2vid " + quote(dir / "m.v2v");
  ASSERT_EQ(test::posetalk(synth + " --threads 1 -o " + quote(dir / "one.mp4")).exitCode, 0);
  ASSERT_EQ(test::posetalk(synth + " --threads 2 -o " + quote(dir / "two.mp4")).exitCode, 0);
  EXPECT_EQ(test::readFile(dir / "one.mp4"), test::readFile(dir / "two.mp4"));
}

// Every tensor of a model file's weights (the archive after the magic and
// config lines), by its dotted name.
std::map<std::string, torch::Tensor> modelWeights(const std::string& path) {
  const std::string bytes = test::readFile(path);
  std::istringstream in(bytes.substr(bytes.find('\n', bytes.find('\n') + 1) + 1));
  torch::serialize::InputArchive archive;
  archive.load_from(in);
  std::map<std::string, torch::Tensor> out;
  using Archive = torch::serialize::InputArchive;
  std::function<void(Archive&, const std::string&)> walk = [&](Archive& a, const std::string& prefix) {
    for (const std::string& key : a.keys()) {
      torch::Tensor t;
      Archive sub;
      if (a.try_read(key, t)) {
        out[prefix + key] = t;
      } else if (a.try_read(key, sub)) {
        walk(sub, prefix + key + ".");
      }
    }
  };
  walk(archive, "");
  return out;
}

// A TCP port nobody listens on now (the kernel's pick), for rank 0's store.
int freePort() {
  const int s = socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  socklen_t n = sizeof a;
  const bool ok = bind(s, reinterpret_cast<sockaddr*>(&a), sizeof a) == 0 &&
                  getsockname(s, reinterpret_cast<sockaddr*>(&a), &n) == 0;
  close(s);
  return ok ? ntohs(a.sin_port) : 20000 + int(getpid() % 20000);
}

// Data-parallel training (issue 18 item 4): two processes, each part of
// every batch, give the one-process model (temporal and per-frame); a
// two-process run killed after its checkpoint resumes to the bytes of an
// uninterrupted one.
TEST(Vid2VidCli, TwoProcessesTrainTheOneProcessModelAndResume) {
  test::ScratchDir dir;
  const std::string ds = dir / "ds";
  ASSERT_NO_FATAL_FAILURE(makeRenderedSpeaker(ds));
  const std::string common = " train vid2vid --data " + quote(ds) + " --speaker ada" + kSmall +
                             " --frames 16 --width 4 --downsampling 1 --blocks 1 --threads 1 --seed 3";
  // Both ranks in the background; the exit status of each.
  auto twoProcesses = [&](const std::string& args, const std::string& model, std::vector<int>* statuses = nullptr,
                          const std::function<void(test::Background&, test::Background&)>& meanwhile = {}) {
    const std::string base = quote(POSETALK_BIN) + common + args + " -o " + quote(model) +
                             " --world-size 2 --master-port " + std::to_string(freePort()) + " --rank ";
    test::Background one(base + "1 2> " + quote(model + ".err1")), zero(base + "0 2> " + quote(model + ".err0"));
    if (meanwhile) meanwhile(zero, one);
    const int a = zero.wait(), b = one.wait();
    if (statuses) *statuses = {a, b};
    return WIFEXITED(a) && WEXITSTATUS(a) == 0 && WIFEXITED(b) && WEXITSTATUS(b) == 0;
  };
  // 2 iterations of 3 frame pairs (2 + 1 in two processes). A GAN's training
  // amplifies rounding: after 5 temporal iterations the models of 1 and 2
  // processes were 1.1e-4 apart at worst, exactly as far as 1 process's on
  // 1 and on 2 threads, so the models are compared after a short run, and
  // on the median difference besides the worst (measured: 5e-8 and 3e-5; a
  // share's losses left unweighted, or the generator's gradients not
  // summed, gave 4e-6 to 1e-5 and 8e-4).
  auto losses = [](const std::string& err) {  // the last report's G, D and L1
    std::array<double, 3> v{-1, -1, -1};
    const size_t at = err.rfind(": G ");
    if (at != std::string::npos) std::sscanf(err.c_str() + at, ": G %lf D %lf L1 %lf", &v[0], &v[1], &v[2]);
    return v;
  };
  for (const std::string variant : {"temporal", "per-frame"}) {
    const std::string args =
        " --iterations 2 --batch 3 --samples-every 1" + std::string(variant == "per-frame" ? " --per-frame" : "");
    const std::string one = dir / (variant + "-one.v2v"), two = dir / (variant + "-two.v2v");
    const auto single = test::run(quote(POSETALK_BIN) + common + args + " -o " + quote(one));
    ASSERT_EQ(single.exitCode, 0) << single.err;
    ASSERT_TRUE(twoProcesses(args, two)) << test::readFile(two + ".err0") << test::readFile(two + ".err1");
    const auto a = modelWeights(one), b = modelWeights(two);
    ASSERT_EQ(a.size(), b.size());
    // A convolution's bias ahead of an instance normalization does nothing
    // and its gradient is rounding noise, which Adam scales up to steps of
    // the learning rate: those biases wander apart between any two runs (as
    // between thread counts). In the generator, every bias but the last layer's.
    int last = 0;
    for (const auto& [name, t] : a) last = std::max(last, std::stoi(name.substr(name.find('.') + 1)));
    std::vector<torch::Tensor> differences;
    for (const auto& [name, t] : a) {
      ASSERT_TRUE(b.count(name)) << name;
      const bool normalized = name.size() > 5 && name.substr(name.size() - 5) == ".bias" &&
                              std::stoi(name.substr(name.find('.') + 1)) != last;
      if (!normalized) differences.push_back((t - b.at(name)).abs().flatten());
    }
    const torch::Tensor d = torch::cat(differences);
    const double worst = d.max().item<double>(), median = d.median().item<double>();
    std::printf("%s: 2 processes vs 1, weights apart by %.3g at worst, %.3g in the median\n", variant.c_str(), worst,
                median);
    EXPECT_LT(median, 1e-6) << variant;
    // Adam's first step is the learning rate (2e-4) times the gradient's
    // sign, so a weight whose gradient is rounding noise (one ahead of an
    // instance norm that cancels what it does) can end 2 x 2e-4 apart: on
    // the head of 2026-12-24 one of the temporal generator's 4083 did
    // (4.03e-4; the next was 7e-5). More than a few such weights is the
    // sums going wrong, not rounding.
    EXPECT_LT(worst, 4 * 2e-4) << variant;
    EXPECT_LE((d > 1e-4).sum().item<int64_t>(), d.numel() / 1000) << variant << ": weights a learning rate apart";
    // The leader reports the whole batch's losses, as one process does.
    const std::string err0 = test::readFile(two + ".err0");
    const auto l1 = losses(single.err), l2 = losses(err0);
    for (int k = 0; k < 3; ++k) EXPECT_NEAR(l2[k], l1[k], 1e-3 * l1[k] + 1e-4) << variant << "\n" << single.err << err0;
    EXPECT_NE(err0.find("data parallel: 2 processes, 2 iterations"), std::string::npos) << err0;
    EXPECT_EQ(test::readFile(two + ".err1"), "") << "rank 1 reports nothing";
    // The sample strip is the batch's first row, rank 0's (the first
    // iteration's, when the weights are still the same to 1e-8).
    auto strip = [](const std::string& path) {
      std::vector<uint8_t> rgb;
      auto in = OIIO::ImageInput::open(path);
      EXPECT_TRUE(in) << path;
      if (!in) return rgb;
      rgb.resize(size_t(in->spec().width) * size_t(in->spec().height) * size_t(in->spec().nchannels));
      in->read_image(0, 0, 0, in->spec().nchannels, OIIO::TypeDesc::UINT8, rgb.data());
      return rgb;
    };
    const auto s1 = strip(one + ".samples/iter_0000001.png"), s2 = strip(two + ".samples/iter_0000001.png");
    ASSERT_EQ(s1.size(), s2.size());
    int apart = 0;
    for (size_t k = 0; k < s1.size(); ++k) apart = std::max(apart, std::abs(int(s1[k]) - int(s2[k])));
    EXPECT_LE(apart, 1) << "8-bit levels";
    EXPECT_FALSE(fs::exists(two + ".ckpt"));
  }

  // Both ranks killed after the checkpoint at iteration 50 and started
  // again: rank 0 reports the resumption, and both take up the same iteration.
  const std::string args = " --iterations 80 --batch 2 --samples-every 0";
  ASSERT_TRUE(twoProcesses(args, dir / "whole.v2v"));
  const std::string killed = dir / "killed.v2v";
  std::vector<int> statuses;
  twoProcesses(args, killed, &statuses, [&](test::Background& zero, test::Background& one) {
    ASSERT_TRUE(test::waitUntil([&] { return fs::exists(killed + ".ckpt") || !zero.running(); }, 60));
    zero.kill(SIGKILL), one.kill(SIGKILL);
  });
  ASSERT_TRUE(WIFSIGNALED(statuses[0])) << "the run ended before it could be killed";
  ASSERT_TRUE(fs::exists(killed + ".ckpt"));
  ASSERT_FALSE(fs::exists(killed));
  {  // A rank that finds no checkpoint where rank 0 found one: both stop, naming it, rather than hang.
    const std::string base = quote(POSETALK_BIN) + common + args + " --world-size 2 --master-port " +
                             std::to_string(freePort()) + " --rank ";
    const std::string elsewhere = dir / "elsewhere.v2v";
    test::Background one(base + "1 -o " + quote(elsewhere) + " 2> " + quote(elsewhere + ".err")),
        zero(base + "0 -o " + quote(killed) + " -q 2> " + quote(killed + ".err0"));
    const int a = zero.wait(), b = one.wait();
    EXPECT_TRUE(WIFEXITED(a) && WEXITSTATUS(a) == 1) << a;
    EXPECT_TRUE(WIFEXITED(b) && WEXITSTATUS(b) == 1) << b;
    const std::string err = test::readFile(elsewhere + ".err");
    EXPECT_NE(err.find("elsewhere.v2v.ckpt: the 2 processes found different checkpoints"), std::string::npos) << err;
    EXPECT_TRUE(fs::exists(killed + ".ckpt"));
  }
  ASSERT_TRUE(twoProcesses(args, killed)) << test::readFile(killed + ".err0") << test::readFile(killed + ".err1");
  EXPECT_NE(test::readFile(killed + ".err0").find("resuming at iteration 50"), std::string::npos)
      << test::readFile(killed + ".err0");
  EXPECT_TRUE(test::readFile(killed) == test::readFile(dir / "whole.v2v")) << "the resumed model differs";
  EXPECT_FALSE(fs::exists(killed + ".ckpt"));

  // A batch the processes cannot share is a usage error naming both
  // options, before any frame is rendered or any process waited for.
  const auto bad =
      test::posetalk(common + " --iterations 2 --batch 1 --world-size 2 --rank 0 -o " + quote(dir / "x.v2v"));
  EXPECT_EQ(bad.exitCode, 2) << bad.err;
  EXPECT_NE(bad.err.find("--batch 1"), std::string::npos) << bad.err;
  EXPECT_NE(bad.err.find("--world-size 2"), std::string::npos) << bad.err;
  Vid2VidTrainOptions o = toyOptions(dir / "y.v2v", 2);
  o.batch = 1, o.parallel.world = 2;
  EXPECT_THROW(trainVid2Vid(o, toyData(1, 3), {}), Error);
}

}  // namespace
}  // namespace posetalk
