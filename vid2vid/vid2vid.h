// vid2vid: a Chan et al. ("Everybody Dance Now") image-to-image generator
// that maps posetalk's rendered head to one person's real-looking frames
// (the paper's Sec. 5.1). LibTorch stays inside vid2vid.cpp.
//
//   Generator: pix2pixHD's global generator -- a 7x7 convolution, strided
//     3x3 downsampling (each halves the size and doubles the channels),
//     residual blocks, transposed-convolution upsampling, a 7x7 convolution
//     and tanh; instance normalization, reflection padding. With temporal
//     smoothing (Chan et al.) frame t is made from the rendering at t, the
//     rendering at t-1 and the generated frame t-1 (zeros before the first
//     frame), so the video does not flicker. It trains on rollouts of three
//     frames (the first from zeros, the next two from its own output) with
//     an L1 term on the frame-to-frame change.
//   Discriminators: multi-scale PatchGANs on (rendering, frame) pairs and
//     a temporal PatchGAN on consecutive pairs; LSGAN losses, the
//     discriminators' feature-matching loss, and an L1 term weighted up in
//     the mouth's box (the talking-head analogue of Chan et al.'s face GAN).
//     No pretrained network (no VGG): the discriminators are the only
//     perceptual judges.
//
// Images cross this interface as RGB8, rows top first (width*height*3).
#pragma once

#include <array>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "src/motion/data_parallel.h"

namespace posetalk {

struct Vid2VidConfig {
  int width = 16;           // channels of the first layer (pix2pixHD's ngf)
  int downsampling = 2;     // strided convolutions; frame sizes must be multiples of 2^this
  int residualBlocks = 6;
  bool temporal = true;     // false: the per-frame generator (rendering at t only)
};

// Consecutive frames of one clip: renderings (the conditioning) and the
// real frames they must become, aligned pixel for pixel, plus the mouth's
// box in each (x0, y0, x1, y1, pixels) for the weighted L1 term.
struct Vid2VidRun {
  std::vector<uint8_t> renders, targets;
  std::vector<std::array<int, 4>> mouth;
  size_t frames() const { return mouth.size(); }
};

struct Vid2VidData {
  int width = 0, height = 0;
  std::vector<Vid2VidRun> runs;
};

struct Vid2VidTrainOptions {
  Vid2VidConfig config;
  std::string output;        // the model file; the checkpoint is output + ".ckpt"
  int iterations = 1200;
  int batch = 2;
  double learningRate = 2e-4;  // Adam, betas (0.5, 0.999) as pix2pixHD
  double featureMatching = 10, l1 = 10, mouthWeight = 4;
  double temporalL1 = 10;  // temporal model: L1 between the generated and the real frame-to-frame change
  int discriminatorScales = 2;
  int checkpointEvery = 50;  // iterations
  int threads = 0;
  uint64_t seed = 0;
  std::string speaker, dataset;  // recorded in the model file
  // Several processes, each a share of every batch (data_parallel.h): the
  // batch must have a frame pair for each.
  DataParallelConfig parallel;
};

struct Vid2VidProgress {
  int iteration = 0, iterations = 0;
  double generatorLoss = 0, discriminatorLoss = 0, l1 = 0;  // the whole batch's, in every process
  bool resumed = false;
  int world = 1;                    // processes training together
  double communicationSeconds = 0;  // so far, summing gradients and losses (waiting included)
};

// Trains on `data` (every run must have at least 2 frames). `sample(i, rgb,
// w, h)` gets a strip (rendering | generated | target) every `sampleEvery`
// iterations when set. With `options.parallel.world` > 1, every process
// calls this with the same options and data; rank 0 alone writes the
// checkpoints, the model and the samples.
void trainVid2Vid(const Vid2VidTrainOptions& options, const Vid2VidData& data,
                  const std::function<void(const Vid2VidProgress&)>& progress,
                  const std::function<void(int, const std::vector<uint8_t>&, int, int)>& sample = {},
                  int sampleEvery = 0);

struct Vid2VidModelInfo {
  Vid2VidConfig config;
  bool torchScript = false;   // a module made elsewhere (torch::jit::load)
  int trainedWidth = 0, trainedHeight = 0;
  int iterations = 0;
  std::string speaker, dataset, createdBy;
};

// Runs a generator on a stream of rendered frames. Accepts posetalk's model
// files and TorchScript modules with the signature
//   forward(render_t, render_prev, generated_prev) -> generated_t
// on float32 [1, 3, H, W] tensors in [-1, 1] (RGB, rows top first); the
// previous tensors are zeros before the first frame. Its bytes do not
// depend on `threads`: posetalk's models cut each layer in two halves that
// run on two threads when `threads` is 2 or more (0: all cores) and one
// after the other otherwise; TorchScript modules and useModuleForward run
// on one thread.
class Vid2VidGenerator {
 public:
  explicit Vid2VidGenerator(const std::string& path, int threads = 1);
  ~Vid2VidGenerator();
  Vid2VidGenerator(const Vid2VidGenerator&) = delete;
  Vid2VidGenerator& operator=(const Vid2VidGenerator&) = delete;

  const Vid2VidModelInfo& info() const;
  // Throws Error naming the model if it cannot make frames of this size
  // (it runs the model once on a blank frame to find out).
  void check(int width, int height);
  // The next frame of the sequence: `render` (RGB8) in, `out` (RGB8) out.
  void next(const uint8_t* render, int width, int height, std::vector<uint8_t>& out);
  void reset();  // a new sequence starts
  // posetalk's models run a hand-scheduled forward (the same layers and
  // weights, within float rounding; vid2vid.cpp's FastGenerator); this runs
  // the network module's own forward instead, for tests and benchmarks to
  // compare. A new sequence starts.
  void useModuleForward(bool on);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// `posetalk eval vid2vid`: on held-out runs, the generated frames against
// the real ones (PSNR in dB and SSIM on RGB in [0, 1]), and the temporal
// stability: the mean absolute difference (8-bit levels) between the
// generated and the real frame-to-frame change.
struct Vid2VidScore {
  std::string method;
  double psnr = 0, ssim = 0, flicker = 0;
  size_t frames = 0;
  std::vector<std::vector<uint8_t>> examples;  // the middle frame of the first runs (RGB8), to look at
};
Vid2VidScore scoreFrames(const std::string& method, const Vid2VidData& data,
                         const std::function<void(const Vid2VidRun&, size_t, std::vector<uint8_t>&)>& frameAt,
                         const std::function<void()>& startRun = {});
// The three rows: the identity mapping (the rendering itself), and each
// generator given (a path or empty to skip).
std::vector<Vid2VidScore> evaluateVid2Vid(const Vid2VidData& data, const std::string& temporalModel,
                                          const std::string& perFrameModel);
std::string vid2vidMarkdown(const std::vector<Vid2VidScore>& scores);
// The examples side by side, one row per example, one column per method and
// the real frame last (RGB8, rows top first): eval vid2vid's examples.png.
std::vector<uint8_t> vid2vidExamples(const Vid2VidData& data, const std::vector<Vid2VidScore>& scores, int& width,
                                     int& height);
std::string vid2vidCsv(const std::vector<Vid2VidScore>& scores);

// Image quality on RGB8 images of the same size.
double psnr(const uint8_t* a, const uint8_t* b, size_t bytes);  // dB, over all channels
double ssim(const uint8_t* a, const uint8_t* b, int width, int height);      // mean over channels, 11x11 Gaussian

}  // namespace posetalk
