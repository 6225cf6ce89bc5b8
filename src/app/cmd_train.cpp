// posetalk train posegan, posetalk predict: the learned head motion
// (src/motion/posegan.h) from the command line.
#include <cstdio>
#include <filesystem>

#include "src/app/commands.h"
#include "src/pipeline/defaults.h"
#include "src/app/encoding_options.h"
#include "src/pipeline/head_video.h"
#include "src/app/vid2vid_frames.h"
#include "renderer/image_output.h"
#include "src/audio/phonetic_features.h"
#include "src/audio/speech_features.h"
#include "src/core/atomic_output.h"
#include "src/core/error.h"
#include "src/core/progress.h"
#include "src/data/pose_csv.h"
#include "src/core/npy.h"
#include "src/face/model_file.h"
#include "src/motion/lip_closure.h"
#include "src/motion/pgface.h"
#include "src/motion/posegan.h"

namespace posetalk {
namespace {

// One progress bar over all remaining steps, and a line per epoch.
std::function<void(const TrainProgress&)> reporter(ProgressBar& bar, const std::string& output) {
  auto firstEpoch = std::make_shared<int>(0);
  return [&bar, output, firstEpoch](const TrainProgress& p) {
    if (*firstEpoch == 0) {
      *firstEpoch = p.epoch;
      if (p.resumed && !ProgressBar::quiet()) std::fprintf(stderr, "resuming at epoch %d from %s.ckpt\n", p.epoch, output.c_str());
      bar.setTotal(int64_t(p.steps) * (p.epochs - p.epoch + 1));
    }
    bar.update(int64_t(p.steps) * (p.epoch - *firstEpoch) + int64_t(p.step));
    if (p.validationLoss >= 0 && !ProgressBar::quiet()) {
      const std::string d = p.discriminatorLoss > 0 ? fmt::format(" (D {:.4f})", p.discriminatorLoss) : "";
      std::fprintf(stderr, "\repoch %d/%d: train %.4f%s validation %.4f\n", p.epoch, p.epochs, p.generatorLoss, d.c_str(),
                   p.validationLoss);
    }
  };
}

// --world-size, --rank, --master-addr, --master-port: data-parallel training
// (src/motion/data_parallel.h), over what the environment says (torchrun's
// variables, or Slurm's under srun).
struct ParallelFlags {
  int world = 0, rank = -1, port = 0;
  std::string addr;
};

void addParallelOptions(CLI::App& cmd, ParallelFlags& f) {
  cmd.add_option("--world-size", f.world,
                 "Train across this many processes, each a share of every batch (default: $WORLD_SIZE, or\n"
                 "$SLURM_NTASKS under srun, else 1); the model is the one-process model with the same --batch")
      ->check(CLI::Range(1, 4096));
  cmd.add_option("--rank", f.rank, "This process's rank, 0 to world size - 1 (default: $RANK or $SLURM_PROCID); rank 0 writes")
      ->check(CLI::Range(0, 4095));
  cmd.add_option("--master-addr", f.addr, "Where rank 0 listens for the others (default: $MASTER_ADDR, else 127.0.0.1)");
  cmd.add_option("--master-port", f.port, "Its port (default: $MASTER_PORT, else 29500)")->check(CLI::Range(1, 65535));
}

DataParallelConfig parallelConfig(const ParallelFlags& f) {
  DataParallelConfig c = dataParallelFromEnvironment();
  if (f.world > 0) c.world = f.world;
  if (f.rank >= 0) c.rank = f.rank;
  if (!f.addr.empty()) c.masterAddr = f.addr;
  if (f.port > 0) c.masterPort = f.port;
  if (c.rank >= c.world) failUsage("--rank {}: must be below the world size {}", c.rank, c.world);
  return c;
}

void addPgFace(CLI::App& train) {
  auto o = std::make_shared<FaceTrainOptions>();
  CLI::App* cmd = train.add_subcommand(
      "pgface",
      "Train PGFace on a dataset: the face's identity + expression coefficients of a frame from\n"
      "the 16 frames of speech around it and the head's pose, with the paper's loss on the\n"
      "model's vertices (lower face x10, plus the frame-to-frame change x10). Checkpoints and\n"
      "resuming as for posegan.");
  cmd->add_option("--data", o->dataset, "The dataset folder")->required();
  cmd->add_option("--speaker", o->speakers, "Train on these speakers only (repeatable; default all)");
  cmd->add_option("-o,--output", o->output, "The model file to write")->required();
  cmd->add_option("--init", o->init, "Start from this model (fine-tuning)");
  cmd->add_option("--model", o->model, "The morphable model of the coefficients (default: the dataset's)");
  cmd->add_option("--epochs", o->epochs, "Passes over the training frames")->check(CLI::Range(1, 100000))->capture_default_str();
  cmd->add_option("--batch", o->batch, "Frame pairs per step")->check(CLI::Range(1, 65536))->capture_default_str();
  cmd->add_option("--lr", o->learningRate, "Adam's learning rate")->check(CLI::Range(1e-7, 1.0))->capture_default_str();
  cmd->add_option("--stride", o->stride, "Frames between training samples")->check(CLI::Range(1, 4096))->capture_default_str();
  cmd->add_option("--width", o->config.width, "Channels of the first layer")->check(CLI::Range(4, 1024))->capture_default_str();
  cmd->add_option("--mu1", o->mu1, "Weight of L_shape")->capture_default_str();
  cmd->add_option("--mu2", o->mu2, "Weight of L_s-motion")->capture_default_str();
  cmd->add_option("--lower-face-weight", o->lowerFaceWeight, "Weight of the lower face's vertices")->capture_default_str();
  cmd->add_option("--closure-weight", o->closureWeight,
                  "Extra weight of frames whose lips close over an open jaw (/p b m/: ARKit's mouthClose)")
      ->capture_default_str()
      ->check(CLI::Range(0.0, 1000.0));
  cmd->add_option("--max-samples", o->maxSamples, "Use at most this many frames an epoch (quick runs; 0 = all)");
  cmd->add_flag("--fixed-identity", o->config.fixedIdentity, "Predict the expression only (the paper's baseline, as VOCA)");
  auto parallel = std::make_shared<ParallelFlags>();
  addParallelOptions(*cmd, *parallel);
  cmd->callback([o, parallel] {
    FaceTrainOptions opts = *o;
    opts.seed = globalOptions().seed;
    opts.threads = globalOptions().threads;
    opts.parallel = parallelConfig(*parallel);
    const bool leader = opts.parallel.rank == 0;
    ProgressBar bar("train pgface", 0, "steps", leader);
    const FaceModelInfo info = trainPgFace(opts, reporter(bar, opts.output));
    bar.finish();
    if (!ProgressBar::quiet() && leader) {
      std::fprintf(stderr, "wrote %s: best epoch %d of %d, validation loss %.4f mm^2\n", opts.output.c_str(),
                   info.bestEpoch, info.epochs, info.validationLoss);
    }
  });
}

void addVid2Vid(CLI::App& train) {
  struct Options {
    Vid2VidTrainOptions train;
    Vid2VidFrameOptions frames;
    int sampleEvery = 100;
    bool perFrame = false;
  };
  auto o = std::make_shared<Options>();
  CLI::App* cmd = train.add_subcommand(
      "vid2vid",
      "Train the image-to-image generator (Chan et al.) that turns posetalk's renderings of a\n"
      "speaker into their video's frames: the speaker's clips' videos (<clip>/video.mp4) against\n"
      "their poses and coefficients rendered with the conditioning scene (the default scene unless\n"
      "--scene) at the video's size. pix2pixHD's global generator with temporal smoothing,\n"
      "multi-scale PatchGANs, feature matching and an L1 term weighted up at the mouth. Progress\n"
      "with losses and ETA; a checkpoint every 50 iterations (a killed run resumes); sample strips\n"
      "(rendering | generated | video) in OUTPUT.samples/. --world-size N trains across N\n"
      "processes, each a share of every batch (--batch at least N), as train posegan.");
  cmd->add_option("--data", o->frames.dataset, "The dataset folder")->required();
  cmd->add_option("--speaker", o->frames.speaker, "Whose video")->required();
  cmd->add_option("-o,--output", o->train.output, "The model file to write")->required();
  addSceneOptions(*cmd, o->frames.conditioning);
  cmd->add_option("--iterations", o->train.iterations, "Training iterations")->check(CLI::Range(1, 10000000))->capture_default_str();
  cmd->add_option("--batch", o->train.batch, "Frame pairs per iteration (over all the processes)")->check(CLI::Range(1, 256))->capture_default_str();
  cmd->add_option("--lr", o->train.learningRate, "Adam's learning rate")->check(CLI::Range(1e-7, 1.0))->capture_default_str();
  cmd->add_option("--frames", o->frames.maxFrames, "Training frames, spread over the clips (runs of 8)")
      ->check(CLI::Range(2, 1000000))
      ->capture_default_str();
  cmd->add_option("--width", o->train.config.width, "Channels of the generator's first layer")->check(CLI::Range(1, 256))->capture_default_str();
  cmd->add_option("--downsampling", o->train.config.downsampling, "Strided convolutions (frame sizes: multiples of 2^this)")
      ->check(CLI::Range(0, 6))
      ->capture_default_str();
  cmd->add_option("--blocks", o->train.config.residualBlocks, "Residual blocks")->check(CLI::Range(0, 64))->capture_default_str();
  cmd->add_flag("--per-frame", o->perFrame, "No temporal smoothing: each frame from its rendering alone (the baseline)");
  cmd->add_option("--mouth-weight", o->train.mouthWeight, "Extra L1 weight in the mouth's box")->capture_default_str();
  cmd->add_option("--samples-every", o->sampleEvery, "Write a sample strip every N iterations (0: never)")
      ->check(CLI::Range(0, 1000000))
      ->capture_default_str();
  auto parallel = std::make_shared<ParallelFlags>();
  addParallelOptions(*cmd, *parallel);
  cmd->callback([o, parallel] {
    Vid2VidTrainOptions t = o->train;
    t.config.temporal = !o->perFrame;
    t.seed = globalOptions().seed;
    t.threads = globalOptions().threads;
    t.speaker = o->frames.speaker;
    t.dataset = std::filesystem::path(o->frames.dataset).lexically_normal().filename().string();
    t.parallel = parallelConfig(*parallel);
    // Before the frames are rendered: every process has a share of each batch.
    if (t.batch < t.parallel.world) {
      failUsage("--batch {}: smaller than --world-size {}; each process needs at least one frame pair of every batch",
                t.batch, t.parallel.world);
    }
    const bool leader = t.parallel.rank == 0;
    Vid2VidFrameOptions f = o->frames;
    f.conditioning = withGlobalOptions(f.conditioning);
    f.splits = {Split::Train};
    f.progress = leader;  // one progress bar, rank 0's
    const Vid2VidData data = loadVid2VidFrames(f);
    const std::string samples = t.output + ".samples";
    if (o->sampleEvery > 0 && leader) makeFolders(samples, "-o", t.output);
    ProgressBar bar("train vid2vid", t.iterations, "iterations", leader);  // one progress bar, rank 0's
    bool first = true;
    Vid2VidProgress last;
    int steps = 0;
    trainVid2Vid(
        t, data,
        [&](const Vid2VidProgress& p) {
          if (first && p.resumed && leader && !ProgressBar::quiet()) {
            std::fprintf(stderr, "resuming at iteration %d from %s.ckpt\n", p.iteration - 1, t.output.c_str());
          }
          first = false;
          last = p;
          ++steps;
          bar.update(p.iteration);
          if (leader && !ProgressBar::quiet() && (p.iteration % 50 == 0 || p.iteration == p.iterations)) {
            std::fprintf(stderr, "\riteration %d/%d: G %.4f D %.4f L1 %.4f\n", p.iteration, p.iterations, p.generatorLoss,
                         p.discriminatorLoss, p.l1);
          }
        },
        [&](int iteration, const std::vector<uint8_t>& rgb, int w, int h) {
          writeRgb8(fmt::format("{}/iter_{:07d}.png", samples, iteration), rgb.data(), w, h);
        },
        o->sampleEvery);
    bar.finish();
    if (!ProgressBar::quiet() && leader && last.world > 1 && steps > 0) {
      std::fprintf(stderr, "data parallel: %d processes, %d iterations, %.2f ms an iteration summing gradients\n",
                   last.world, steps, 1000 * last.communicationSeconds / double(steps));
    }
    if (!ProgressBar::quiet() && leader) {
      std::fprintf(stderr, "wrote %s (%dx%d frames, %zu runs)\n", t.output.c_str(), data.width, data.height, data.runs.size());
    }
  });
}

}  // namespace

void addTrainCommands(CLI::App& train) {
  addPgFace(train);
  addVid2Vid(train);
  auto o = std::make_shared<PoseTrainOptions>();
  auto cnn = std::make_shared<bool>(false);
  CLI::App* cmd = train.add_subcommand(
      "posegan",
      "Train PoseGAN on a dataset's training clips (256-frame windows, stride 5), keeping the\n"
      "epoch that does best on the validation clips. A checkpoint (<model>.ckpt, with the\n"
      "optimizers' state) is written every epoch; running the same command again resumes\n"
      "from it. Deterministic for a given --seed and --threads.");
  cmd->add_option("--data", o->dataset, "The dataset folder")->required();
  cmd->add_option("--speaker", o->speakers, "Train on these speakers only (repeatable; default all)");
  cmd->add_option("-o,--output", o->output, "The model file to write")->required();
  cmd->add_option("--init", o->init, "Start from this model (fine-tuning) instead of random weights");
  cmd->add_option("--epochs", o->epochs, "Passes over the training windows")->check(CLI::Range(1, 100000))->capture_default_str();
  cmd->add_option("--batch", o->batch, "Windows per step")->check(CLI::Range(1, 4096))->capture_default_str();
  cmd->add_option("--lr", o->learningRate, "Adam's learning rate")->check(CLI::Range(1e-7, 1.0))->capture_default_str();
  cmd->add_option("--stride", o->stride, "Frames between training windows")->check(CLI::Range(1, 4096))->capture_default_str();
  cmd->add_option("--width", o->config.width, "Channels of the first level")->check(CLI::Range(4, 1024))->capture_default_str();
  cmd->add_option("--window", o->config.window, "Frames per window (multiple of 16)")->check(CLI::Range(16, 4096))->capture_default_str();
  cmd->add_option("--alpha", o->alpha, "Weight of L_pose")->capture_default_str();
  cmd->add_option("--beta", o->beta, "Weight of L_p-motion")->capture_default_str();
  cmd->add_option("--lambda", o->lambda, "Weight of L_GAN")->capture_default_str();
  cmd->add_option("--gamma", o->gamma, "Weight of L_amp (each take's spread and speed held to the real window's)")
      ->check(CLI::Range(0.0, 1e6))
      ->capture_default_str();
  cmd->add_option("--delta", o->delta, "Weight of the diversity term (two takes of a window should differ)")
      ->check(CLI::Range(0.0, 1e6))
      ->capture_default_str();
  cmd->add_option("--noise", o->config.noiseDims, "Channels of the generator's noise input (0: the paper's deterministic PoseGAN)")
      ->check(CLI::Range(0, 64))
      ->capture_default_str();
  cmd->add_option("--takes", o->takes, "Samples per window; L_pose and L_p-motion score the best (the variety loss)")
      ->check(CLI::Range(1, 16))
      ->capture_default_str();
  cmd->add_option("--max-windows", o->maxWindows, "Use at most this many windows an epoch (quick runs; 0 = all)");
  cmd->add_flag("--no-gan", *cnn, "Train without the GAN loss: the paper's CNN baseline");
  auto parallel = std::make_shared<ParallelFlags>();
  addParallelOptions(*cmd, *parallel);
  cmd->callback([o, cnn, parallel] {
    PoseTrainOptions opts = *o;
    opts.config.adversarial = !*cnn;
    opts.seed = globalOptions().seed;
    opts.threads = globalOptions().threads;
    opts.parallel = parallelConfig(*parallel);
    const bool leader = opts.parallel.rank == 0;
    ProgressBar bar("train posegan", 0, "steps", leader);  // one progress bar, rank 0's
    TrainProgress last;
    size_t steps = 0;
    const auto report = reporter(bar, opts.output);
    const PoseModelInfo info = trainPoseGan(opts, [&](const TrainProgress& p) {
      if (p.validationLoss < 0) ++steps;
      last = p;
      report(p);
    });
    bar.finish();
    if (!ProgressBar::quiet() && leader && last.world > 1 && steps > 0) {
      std::fprintf(stderr, "data parallel: %d processes, %zu steps, %.2f ms a step summing gradients\n", last.world, steps,
                   1000 * last.communicationSeconds / double(steps));
    }
    if (!ProgressBar::quiet() && leader) {
      std::fprintf(stderr, "wrote %s: best epoch %d of %d, validation loss %.4f\n", opts.output.c_str(), info.bestEpoch,
                   info.epochs, info.validationLoss);
    }
  });
}

void addFinetuneCommand(CLI::App& app) {
  struct Options {
    std::string dataset, speaker, poseInit, faceInit, output, poseEpoch = "last";
    int epochs = 20, batch = 16;
  };
  auto o = std::make_shared<Options>();
  CLI::App* cmd = app.add_subcommand(
      "finetune",
      "Personalize both networks to a new speaker from a few minutes of their data (the paper's\n"
      "recipe: 20 epochs, batch 16), starting from models pretrained on everyone (by default the\n"
      "shipped ones). Writes OUT/posegan-NAME.pose and OUT/pgface-NAME.face, usable with\n"
      "synth/predict --pose-model/--face-model --speaker NAME.");
  cmd->add_option("--data", o->dataset, "A dataset holding the speaker")->required();
  cmd->add_option("--speaker", o->speaker, "The speaker to personalize to")->required();
  cmd->add_option("--pose-init", o->poseInit, "The pretrained PoseGAN (default: the shipped models/posegan-pretrained.pose)");
  cmd->add_option("--face-init", o->faceInit, "The pretrained PGFace (default: the shipped models/pgface.face)");
  cmd->add_option("-o,--output", o->output, "The folder for the two models (made if missing)")->required();
  cmd->add_option("--epochs", o->epochs, "Epochs of each fine-tuning")->check(CLI::Range(1, 10000))->capture_default_str();
  cmd->add_option("--batch", o->batch, "Batch size")->check(CLI::Range(1, 4096))->capture_default_str();
  cmd->add_option("--pose-epoch", o->poseEpoch,
                  "Which PoseGAN epoch to keep: last, or best on validation (L_pose on a few validation\n"
                  "seconds favours the pretrained average motion over the person's style)")
      ->check(CLI::IsMember({"last", "best"}))
      ->capture_default_str();
  cmd->callback([o] {
    if (o->poseInit.empty()) o->poseInit = shippedModel("posegan-pretrained.pose", "--pose-init");
    if (o->faceInit.empty()) o->faceInit = shippedModel("pgface.face", "--face-init");
    makeFolders(o->output, "-o");
    PoseTrainOptions pose;
    pose.dataset = o->dataset;
    pose.speakers = {o->speaker};
    pose.init = o->poseInit;
    pose.output = (std::filesystem::path(o->output) / ("posegan-" + o->speaker + ".pose")).string();
    pose.epochs = o->epochs;
    pose.batch = o->batch;
    pose.keepLast = o->poseEpoch == "last";
    pose.seed = globalOptions().seed;
    pose.threads = globalOptions().threads;
    {
      // The pretrained network's shape.
      const PoseGenerator base(o->poseInit);
      pose.config = base.info().config;
    }
    FaceTrainOptions face;
    face.dataset = o->dataset;
    face.speakers = {o->speaker};
    face.init = o->faceInit;
    face.output = (std::filesystem::path(o->output) / ("pgface-" + o->speaker + ".face")).string();
    face.epochs = o->epochs;
    face.batch = o->batch;
    face.seed = globalOptions().seed;
    face.threads = globalOptions().threads;
    {
      const FaceGenerator base(o->faceInit);
      face.config = base.info().config;
      face.lowerFaceWeight = base.info().lowerFaceWeight;
      face.closureWeight = base.info().closureWeight;
    }
    {
      ProgressBar bar("finetune posegan", 0, "steps", true);
      trainPoseGan(pose, reporter(bar, pose.output));
    }
    {
      ProgressBar bar("finetune pgface", 0, "steps", true);
      trainPgFace(face, reporter(bar, face.output));
    }
    if (!ProgressBar::quiet()) std::fprintf(stderr, "wrote %s and %s\n", pose.output.c_str(), face.output.c_str());
  });
}

void addPredictCommand(CLI::App& app) {
  struct Options {
    std::string audio, text, model = "posegan", faceModel = "pgface", speaker = kDefaultSpeaker, output;
    bool noLipClosures = false, noPostfilter = false;
  };
  auto o = std::make_shared<Options>();
  CLI::App* cmd = app.add_subcommand(
      "predict",
      "Head poses and face coefficients for speech, without rendering: writes DIR/poses.csv\n"
      "(OpenFace's columns) and DIR/coeffs.npy [frames, identity+expression], renderable with\n"
      "`posetalk render --motion DIR`. By default as synth: the shipped models (models/) and\n"
      "speaker ada; without --audio, the bundled sample speech. A predict folder holds one take:\n"
      "an earlier take's files there are replaced (its coeffs.npy removed with --face-model none).");
  addSpeechOptions(*cmd, o->audio, o->text, "Any audio or video file FFmpeg reads (default: the bundled sample speech)");
  cmd->add_option("--pose-model", o->model,
                  "posegan (the shipped models/posegan-<speaker>.pose), cnn (the shipped models/cnn.pose),\n"
                  "or a .pose file from `posetalk train posegan`")
      ->capture_default_str();
  cmd->add_option("--face-model", o->faceModel,
                  "pgface (the shipped models/pgface.face), none (poses only, no coeffs.npy), or a .face\n"
                  "file from `posetalk train pgface`")
      ->capture_default_str();
  cmd->add_option("--speaker", o->speaker, "Whose motion: a speaker the pose model knows (shipped: ada, boris, chen, dana, emil)")
      ->capture_default_str();
  cmd->add_option("-o,--output", o->output, "The folder to write (made if missing)")->required();
  addLipClosureFlag(*cmd, o->noLipClosures);
  addPostfilterFlag(*cmd, o->noPostfilter);
  cmd->callback([o] {
    namespace fs = std::filesystem;
    if (fs::exists(o->output) && !fs::is_directory(o->output)) fail("-o {}: exists and is not a folder", o->output);
    const std::string poseModel = o->model == "posegan" ? shippedPoseModel(o->speaker, "--speaker", "--pose-model FILE")
                                  : o->model == "cnn"   ? shippedModel("cnn.pose", "--pose-model")
                                                        : o->model;
    const std::string faceModel = o->faceModel == "pgface" ? shippedModel("pgface.face", "--face-model")
                                  : o->faceModel == "none" ? std::string()
                                                           : o->faceModel;
    const PoseGenerator generator(poseModel);
    std::unique_ptr<FaceGenerator> face;
    if (!faceModel.empty()) face = std::make_unique<FaceGenerator>(faceModel);  // a bad model fails before the work
    const PoseModelInfo& info = generator.info();
    if (face && int64_t(face->info().fpsNum) * info.fpsDen != int64_t(info.fpsNum) * face->info().fpsDen) {
      fail("--face-model {}: runs at another frame rate than --pose-model {}", faceModel, poseModel);
    }
    std::unique_ptr<TemporarySpeechFile> speech;
    const std::string audioPath = audioOrSpeech(o->audio, o->text, speech);
    std::vector<PhoneSegment> phones;
    const NpyArray features =
        featuresOfType(info.featureType, audioPath, info.fpsNum, info.fpsDen, globalOptions().threads, &phones);
    const std::vector<HeadPose> poses = generator.generate(features, o->speaker, nullptr, globalOptions().seed, !o->noPostfilter);
    // One take: poses.csv and coeffs.npy replace the earlier take's together,
    // and an earlier coeffs.npy goes when this take has none.
    const std::string posesPath = (fs::path(o->output) / "poses.csv").string();
    const std::string coeffsPath = (fs::path(o->output) / "coeffs.npy").string();
    std::vector<std::pair<std::string, std::string>> files;
    std::vector<std::string> stale;
    if (face) {
      NpyArray coefficients = face->generate(features, poses, o->speaker);
      if (!o->noLipClosures && !phones.empty()) {  // as synth's, at the models' rate
        // The constraints need the expressions' names, which the head the
        // face model drives has; a .ptm since moved leaves the mouth as PGFace made it.
        try {
          const MorphableModel head = loadModelNamed(face->info().morphableModel);
          if (size_t(head.identityCount() + head.expressionCount()) == coefficients.cols()) {
            applyArticulation(phones, double(info.fpsNum) / info.fpsDen, coefficients.rows(), head.expressionNames,
                              coefficients.data.data(), coefficients.cols(), size_t(head.identityCount()));
          }
        } catch (const Error& e) {
          if (!ProgressBar::quiet()) std::fprintf(stderr, "predict: no lip closures (%s)\n", e.what());
        }
      }
      files.emplace_back(coeffsPath, npyBytes(coefficients.data.data(), coefficients.shape));
    } else {
      stale.push_back(coeffsPath);
    }
    files.emplace_back(posesPath, poseCsvText(poses, double(info.fpsNum) / info.fpsDen));
    replaceFilesTogether(files, stale);
    if (!ProgressBar::quiet()) {
      std::fprintf(stderr, "wrote %s: %zu frames (speaker %s; pose: %s; face: %s)\n",
                   face ? (posesPath + " and coeffs.npy").c_str() : posesPath.c_str(), poses.size(), o->speaker.c_str(),
                   poseModel.c_str(), face ? faceModel.c_str() : "none");
    }
  });
}

}  // namespace posetalk
