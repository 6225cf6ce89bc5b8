// PoseGAN (the paper's Sec. 4.1): a person's head-pose sequence from their
// speech. The generator is a CNN audio encoder over the per-frame speech
// features followed by a 1D U-Net over T = 256 frames; the window's initial
// pose is embedded at the input layer and at the U-Net's output, where the
// generator predicts the motion relative to it, anchored so that the window's
// first frame is the initial pose (chained windows cannot jump). The discriminator is a 1D
// CNN over (audio, pose sequence) with patch outputs. Loss:
//   alpha L_pose + beta L_p-motion + lambda L_GAN + gamma L_amp - delta L_div   (1, 10, 0.01, 5, 1)
//   L_pose     = |p - y^_0|^2 + mean_t |y_t - y^_t|^2
//   L_p-motion = mean_t |(y_t - y_{t-1}) - (y^_t - y^_{t-1})|^2
//   L_amp      = mean_axes (std_t y - std_t y^)^2 + (std_t dy - std_t dy^)^2
// on poses normalized per speaker, L_GAN least-squares (Mao et al. 2017).
// Without the GAN term the same generator is the paper's "CNN" baseline.
//
// Beyond the paper, so that the head moves as much as the person does: the
// reconstruction terms alone reward the average of every motion that could
// follow a sentence (which way a turn goes is not in the audio), and that
// average barely moves. So the generator also takes a noise sequence
// (`noiseDims` channels, one sample every 8 frames, linearly interpolated)
// beside the audio; it is trained on `takes` samples per window with the
// reconstruction terms on the best one only (the "variety loss" of Gupta
// et al., Social GAN, 2018), which rewards takes that differ where the
// future is uncertain, L_div = min(mean |take 1 - take 2|, 0.5) rewards the
// takes for differing at all (DSGAN, Yang et al. 2019), and L_amp holds each
// take's spread and speed to the real window's. Inference draws the noise from a seed: another seed is
// another take. noiseDims = 0, takes = 1, gamma = 0, delta = 0 is the paper's PoseGAN.
// Each speaker's takes then pass a postfilter calibrated after training
// (pose_postfilter.h: a gain per pose dimension and frequency band), so that
// the head moves as much and as fast as that person's, not only on average.
//
// Inference of any length chains windows: the first starts from the
// speaker's mean pose, each next one from the pose the one before generated
// at its first frame. Windows overlap by a quarter and the overlap
// crossfades (1 - (1 - u)^2: fastest where the two still agree), so the
// joins move as the windows do; the tail is a
// window ending at the last frame.
//
// LibTorch stays inside posegan.cpp (it costs ~16 s per translation unit).
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "src/core/npy.h"
#include "src/data/pose_preprocessing.h"
#include "src/face/head_pose.h"
#include "src/motion/data_parallel.h"
#include "src/motion/pose_postfilter.h"

namespace posetalk {

// 2: the noise input; 3: the motion postfilter; 4: its take level; 5: its blend of the mean
// take and the take's departure from it (versions 1 and 2 still load, unfiltered; version 3
// without the level; 4 scaling the take alone)
constexpr int kPoseModelVersion = 5;

struct PoseGanConfig {
  int featureDims = 29;
  int window = 256;         // frames per window (a multiple of 16)
  int width = 32;           // channels of the encoder and the U-Net's first level
  bool adversarial = true;  // false: the "CNN" baseline
  int noiseDims = 4;        // channels of the noise sequence (0: deterministic)
};
constexpr int kPoseNoiseStride = 8;  // frames between the noise's samples

struct PoseModelSpeaker {
  std::string name;
  PoseNormalization poses;  // the speaker's pose statistics (their mean is the rest pose)
  PosePostfilter postfilter;  // identity unless calibrated (PoseGAN with noise)
};

// What every learned model file records about how it was made.
struct TrainedModelInfo {
  std::string featureType;
  int fpsNum = 30, fpsDen = 1;
  double fps() const { return double(fpsNum) / fpsDen; }
  std::vector<float> featureMean, featureStd;
  int epochs = 0;             // trained
  int bestEpoch = 0;
  double validationLoss = 0;  // at the best epoch
  std::string createdBy, dataset;
};

// Everything a pose model file carries besides its weights.
struct PoseModelInfo : TrainedModelInfo {
  PoseGanConfig config;
  std::vector<PoseModelSpeaker> speakers;  // validationLoss: alpha L_pose + beta L_p-motion (+ gamma L_amp with noise)
  const PoseModelSpeaker* speaker(const std::string& name) const;
};

struct PoseTrainOptions {
  std::string dataset;
  std::vector<std::string> speakers;  // empty: all of the dataset's
  std::string output;                 // the model file; "<output>.ckpt" while training
  std::string init;                   // fine-tune from this model ("" trains from scratch)
  PoseGanConfig config;
  int epochs = 50, batch = 64, stride = 5;
  double learningRate = 1e-4, alpha = 1, beta = 10, lambda = 0.01, gamma = 5;
  // The diversity term: - delta * min(mean |take 1 - take 2|, cap).
  double delta = 1, diversityCap = 0.5;
  int takes = 2;  // samples per window; the reconstruction terms score the best
  uint64_t seed = 0;
  int threads = 0;
  size_t maxWindows = 0;  // per epoch, 0 = all (quick runs)
  // Keep the last epoch instead of the best on validation. For fine-tuning
  // on a few minutes: L_pose on one short validation clip rewards staying
  // near the pretrained average motion, not the person's style.
  bool keepLast = false;
  // Several processes, each a share of every batch (data_parallel.h); the
  // model is the one process's with the same batch. Only rank 0 writes.
  DataParallelConfig parallel;
};

struct TrainProgress {  // shared by every trainer
  int epoch = 0, epochs = 0;
  size_t step = 0, steps = 0;  // within the epoch
  double generatorLoss = 0, discriminatorLoss = 0, validationLoss = -1;
  bool resumed = false;
  int world = 1;                    // processes training together
  double communicationSeconds = 0;  // so far, summing gradients (world > 1)
};

// Trains (or resumes from "<output>.ckpt"), keeps the best epoch on the
// validation clips (or the last), writes the model file atomically and removes the
// checkpoint; a PoseGAN with noise is then calibrated (below). Deterministic
// for a given seed and thread count.
PoseModelInfo trainPoseGan(const PoseTrainOptions& options, const std::function<void(const TrainProgress&)>& progress);

// Calibrates the motion postfilter (pose_postfilter.h) of each of the model's
// speakers that `dataset` has, on that speaker's training and validation
// clips (never the test split): windows of the model's length every quarter
// window, each from the true pose at its start, four takes (seeds
// seed..seed+3) of the unfiltered generator against the real poses.
// Rewrites the model file (or writes `output`) atomically, the weights'
// bytes unchanged, and returns the model's record.
PoseModelInfo calibratePoseModel(const std::string& modelPath, const std::string& dataset, uint64_t seed,
                                 const std::string& output = "");

class PoseGenerator {
 public:
  // Throws Error naming the file if it is not a posetalk pose model, is of
  // a newer version, or is truncated.
  explicit PoseGenerator(const std::string& modelPath);
  ~PoseGenerator();
  const PoseModelInfo& info() const;
  // Poses for raw features [T, featureDims] at the model's rate, for
  // `speaker` (one the model knows), starting from their mean pose or from
  // `start` (evaluation windows start from the true initial pose). `seed`
  // draws the generator's noise (which way a turn goes): another seed is
  // another take of the same speech; the same seed, the same bytes.
  // `postfilter` false gives the generator's own motion, before the
  // speaker's calibrated postfilter.
  std::vector<HeadPose> generate(const NpyArray& features, const std::string& speaker,
                                 const HeadPose* start = nullptr, uint64_t seed = 0, bool postfilter = true) const;
  // The mean of `takes` takes of fixed seeds (the same under every seed),
  // unfiltered: what a blending postfilter (pose_postfilter.h) starts from.
  std::vector<HeadPose> meanTake(const NpyArray& features, const std::string& speaker, const HeadPose* start,
                                 int takes) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace posetalk
