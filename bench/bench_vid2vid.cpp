// vid2vid's speed: inference frames/s of the default generator (temporal,
// vid2vid.h's Vid2VidConfig) at 256x256 and 512x512 on one thread and on
// two (and of the network module's own forward on the same frames, with how
// far their frames differ), beside the renderer's
// frames/s on the same frames in the same run (synth's default 4 samples per
// pixel; the ratio is what --vid2vid adds to synth), and the time of a
// training iteration (batch 2, generator + 3 discriminators, forward and
// backward) at 256x256, each beside a plain LibTorch iteration of the same
// networks (plain_reference.h) run right after it: the ratio posetalk/plain
// is what posetalk's training code adds. Training runs on one thread
// unless --train-threads says otherwise (bench_motion.cpp says why: on 2
// threads, with other jobs running, the ratio went from 0.96 to 1.76 between
// two runs of the same code; on one, 0.84 and 0.85).
//
//   build/bench/bench_vid2vid [--frames 20] [--iterations 4] [--threads 0] [--train-threads 1]
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>

#include "bench/bench_common.h"
#include "bench/plain_reference.h"
#include "src/app/commands.h"
#include "src/pipeline/head_video.h"
#include "src/core/error.h"
#include "vid2vid/vid2vid.h"

using namespace posetalk;
using bench::secondsSince;

namespace {

int run(int argc, char** argv) {
  int frames = 20, iterations = 4, threads = 0, trainThreads = 1;
  for (int i = 1; i + 1 < argc; i += 2) {
    const std::string a = argv[i];
    if (a == "--frames") frames = std::atoi(argv[i + 1]);
    else if (a == "--iterations") iterations = std::max(1, std::atoi(argv[i + 1]));
    else if (a == "--threads") threads = std::atoi(argv[i + 1]);
    else if (a == "--train-threads") trainThreads = std::atoi(argv[i + 1]);
    else {
      std::fprintf(stderr, "bench_vid2vid: unknown option %s\n", argv[i]);
      return 2;
    }
  }
  const std::string dir = (std::filesystem::temp_directory_path() / ("bench_vid2vid." + std::to_string(getpid()))).string();
  std::filesystem::create_directories(dir);
  const bench::RemovedAtExit cleanup{dir};  // also when a check fails

  // Training: a few iterations on rendered frames (their own targets: the
  // content does not change the time), then the model file for inference.
  const int trainSize = 256;
  Vid2VidData data;
  data.width = data.height = trainSize;
  {
    HeadVideo head({"", {"camera.width=256", "camera.height=256", "samples=1"}, "", threads, std::nullopt});
    Vid2VidRun run;
    for (int f = 0; f < 4; ++f) {
      HeadPose pose = head.restPose();
      pose.yaw = 0.05f * float(f);
      const uint8_t* rgb = head.renderRgb8(f, pose, Eigen::VectorXf::Zero(head.model().identityCount()),
                                           Eigen::VectorXf::Zero(head.model().expressionCount()));
      run.renders.insert(run.renders.end(), rgb, rgb + trainSize * trainSize * 3);
      run.mouth.push_back({100, 150, 156, 190});
    }
    run.targets = run.renders;
    data.runs.push_back(run);
  }
  Vid2VidTrainOptions t;
  t.output = dir + "/bench.v2v";
  t.threads = trainThreads;
  t.checkpointEvery = 1000;
  t.iterations = 1 + iterations;  // the first warms up
  const bench::PlainReference plain =
      bench::plainVid2VidTraining(t.output, t.config, trainSize, trainSize, t.batch, t.discriminatorScales,
                                   trainThreads);
  bench::InterleavedSteps steps(plain);
  steps.started();
  trainVid2Vid(t, data, [&](const Vid2VidProgress&) { steps.stepped(); });
  plain.check();
  std::printf("vid2vid default model (width %d, %d downsamplings, %d residual blocks, temporal)\n", t.config.width,
              t.config.downsampling, t.config.residualBlocks);
  std::printf("  training at %dx%d, batch %d, on %d thread(s), %d iterations (medians): posetalk %.2f s, "
              "plain LibTorch %.2f s; ratio posetalk/plain %.2f\n",
              trainSize, trainSize, t.batch, trainThreads, steps.timed(), steps.posetalk(), steps.plain(),
              steps.ratio());

  for (int size : {256, 512}) {
    HeadVideo head({"", {"camera.width=" + std::to_string(size), "camera.height=" + std::to_string(size)}, "", threads, std::nullopt});
    Vid2VidGenerator g(t.output), two(t.output, 2), module(t.output);
    module.useModuleForward(true);  // the network module's own forward, to compare
    g.check(size, size);
    two.check(size, size);
    module.check(size, size);
    std::vector<uint8_t> out, twoOut, moduleOut;
    double render = 0, generate = 0, twoGenerate = 0, moduleGenerate = 0;
    bool sameBytes = true;
    int maxDifference = 0;
    size_t differing = 0;
    for (int f = 0; f < frames; ++f) {
      HeadPose pose = head.restPose();
      pose.yaw = 0.2f * std::sin(0.1f * float(f));
      const auto r0 = std::chrono::steady_clock::now();
      const uint8_t* rgb = head.renderRgb8(f, pose, Eigen::VectorXf::Zero(head.model().identityCount()),
                                           Eigen::VectorXf::Zero(head.model().expressionCount()));
      render += secondsSince(r0);
      const auto g0 = std::chrono::steady_clock::now();
      g.next(rgb, size, size, out);
      generate += secondsSince(g0);
      const auto t0 = std::chrono::steady_clock::now();
      two.next(rgb, size, size, twoOut);
      twoGenerate += secondsSince(t0);
      sameBytes = sameBytes && twoOut == out;
      const auto m0 = std::chrono::steady_clock::now();
      module.next(rgb, size, size, moduleOut);
      moduleGenerate += secondsSince(m0);
      for (size_t i = 0; i < out.size(); ++i) {
        const int d = std::abs(int(out[i]) - int(moduleOut[i]));
        maxDifference = std::max(maxDifference, d);
        differing += d != 0;
      }
    }
    std::printf("  %dx%d: generator %.1f frames/s (%.0f ms), renderer (4 spp) %.1f frames/s; ratio generator/renderer "
                "time %.2f\n",
                size, size, frames / generate, 1000 * generate / frames, frames / render, generate / render);
    std::printf("    on 2 threads %.1f frames/s (%.0f ms), %s bytes as on one\n", frames / twoGenerate,
                1000 * twoGenerate / frames, sameBytes ? "the same" : "NOT THE SAME");
    std::printf("    the module's own forward (Vid2VidGenerator::useModuleForward) %.1f frames/s (%.0f ms); its frames "
                "and the generator's differ by at most %d levels, in %.4f%% of the bytes\n",
                frames / moduleGenerate, 1000 * moduleGenerate / frames, maxDifference,
                100.0 * double(differing) / double(out.size() * size_t(frames)));
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  try {
    return run(argc, argv);
  } catch (const Error& e) {  // a reference that no longer matches posetalk's networks
    std::fprintf(stderr, "bench_vid2vid: %s\n", e.what());
    return 1;
  }
}
