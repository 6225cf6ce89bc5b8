// vid2vid's speed: inference frames/s of the default generator (temporal,
// vid2vid.h's Vid2VidConfig) at 256x256 and 512x512, beside the renderer's
// frames/s on the same frames in the same run (synth's default 4 samples per
// pixel; the ratio is what --vid2vid adds to synth), and the time of one
// training iteration (batch 2, generator + 3 discriminators, forward and
// backward) at 256x256.
//
//   build/bench/bench_vid2vid [--frames 20] [--threads 0]
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>

#include "bench/bench_common.h"
#include "src/app/commands.h"
#include "src/app/head_video.h"
#include "vid2vid/vid2vid.h"

using namespace posetalk;
using bench::secondsSince;

int main(int argc, char** argv) {
  int frames = 20, threads = 0;
  for (int i = 1; i + 1 < argc; i += 2) {
    const std::string a = argv[i];
    if (a == "--frames") frames = std::atoi(argv[i + 1]);
    else if (a == "--threads") threads = std::atoi(argv[i + 1]);
    else {
      std::fprintf(stderr, "bench_vid2vid: unknown option %s\n", argv[i]);
      return 2;
    }
  }
  globalOptions().threads = threads;
  const std::string dir = (std::filesystem::temp_directory_path() / ("bench_vid2vid." + std::to_string(getpid()))).string();
  std::filesystem::create_directories(dir);

  // Training: a few iterations on rendered frames (their own targets: the
  // content does not change the time), then the model file for inference.
  const int trainSize = 256;
  Vid2VidData data;
  data.width = data.height = trainSize;
  {
    HeadVideo head({"", {"camera.width=256", "camera.height=256", "samples=1"}, ""});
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
  t.threads = threads;
  t.checkpointEvery = 1000;
  t.iterations = 1;
  trainVid2Vid(t, data, {});  // warm-up
  std::filesystem::remove(t.output);
  t.iterations = 4;
  const auto t0 = std::chrono::steady_clock::now();
  trainVid2Vid(t, data, {});
  const double iteration = secondsSince(t0) / t.iterations;
  std::printf("vid2vid default model (width %d, %d downsamplings, %d residual blocks, temporal)\n", t.config.width,
              t.config.downsampling, t.config.residualBlocks);
  std::printf("  training at %dx%d, batch %d: %.2f s an iteration (%.0f iterations an hour)\n", trainSize, trainSize,
              t.batch, iteration, 3600 / iteration);

  for (int size : {256, 512}) {
    HeadVideo head({"", {"camera.width=" + std::to_string(size), "camera.height=" + std::to_string(size)}, ""});
    Vid2VidGenerator g(t.output);
    g.check(size, size);
    std::vector<uint8_t> out;
    double render = 0, generate = 0;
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
    }
    std::printf("  %dx%d: generator %.1f frames/s (%.0f ms), renderer (4 spp) %.1f frames/s; ratio generator/renderer "
                "time %.2f\n",
                size, size, frames / generate, 1000 * generate / frames, frames / render, generate / render);
  }
  std::filesystem::remove_all(dir);
  return 0;
}
