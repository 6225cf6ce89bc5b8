#include "src/motion/posegan.h"

#include "src/motion/data_parallel.h"


#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "src/core/atomic_output.h"
#include "src/core/error.h"
#include "src/core/json_reader.h"
#include "src/core/random.h"
#include "src/data/dataset.h"
#include "src/motion/torch_common.h"

namespace posetalk {
namespace {

namespace fs = std::filesystem;
using torchutil::conv;
using torchutil::lrelu;
constexpr const char* kMagic = "POSETALK-POSE-MODEL";

// Generator: audio encoder, then a 1D U-Net (4 levels down, 4 up, skips),
// the initial pose embedded at the input and at the output.
struct GeneratorImpl : torch::nn::Module {
  explicit GeneratorImpl(const PoseGanConfig& c) {
    const int w = c.width;
    enc1 = register_module("enc1", conv(c.featureDims + c.noiseDims, w, 5));
    enc2 = register_module("enc2", conv(w, w, 5));
    poseIn = register_module("pose_in", torch::nn::Linear(6, w));
    const int ch[5] = {2 * w, 2 * w, 4 * w, 4 * w, 4 * w};
    for (int l = 0; l < 4; ++l) {
      down.push_back(register_module("down" + std::to_string(l), conv(ch[l], ch[l + 1], 4, 2)));
      up.push_back(register_module("up" + std::to_string(l), conv(ch[l + 1] + ch[l], ch[l], 3)));
    }
    poseOut = register_module("pose_out", torch::nn::Linear(6, w));
    head1 = register_module("head1", conv(2 * w + w, w, 3));
    head2 = register_module("head2", conv(w, 6, 1));
  }
  // audio [B, D, T], initial pose [B, 6], noise [B, noiseDims, T] (or
  // undefined without noise) -> poses [B, 6, T]
  torch::Tensor forward(const torch::Tensor& audio, const torch::Tensor& p0, const torch::Tensor& noise = {}) {
    const int64_t t = audio.size(2);
    torch::Tensor x = lrelu(enc2(lrelu(enc1(noise.defined() ? torch::cat({audio, noise}, 1) : audio))));
    x = torch::cat({x, lrelu(poseIn(p0)).unsqueeze(2).expand({-1, -1, t})}, 1);
    std::vector<torch::Tensor> skips;
    for (auto& d : down) {
      skips.push_back(x);
      x = lrelu(d->forward(x));
    }
    for (int l = 3; l >= 0; --l) {
      x = x.repeat_interleave(2, 2);
      x = lrelu(up[size_t(l)]->forward(torch::cat({x, skips[size_t(l)]}, 1)));
    }
    x = torch::cat({x, lrelu(poseOut(p0)).unsqueeze(2).expand({-1, -1, t})}, 1);
    // The motion relative to the initial pose, anchored so that the first
    // frame is the initial pose: L_pose's |p - y^_0| term holds exactly and
    // chained windows join without a jump.
    const torch::Tensor motion = head2(lrelu(head1(x)));
    return p0.unsqueeze(2) + (motion - motion.narrow(2, 0, 1));
  }
  torch::nn::Conv1d enc1{nullptr}, enc2{nullptr}, head1{nullptr}, head2{nullptr};
  torch::nn::Linear poseIn{nullptr}, poseOut{nullptr};
  std::vector<torch::nn::Conv1d> down, up;
};
TORCH_MODULE(Generator);

// Discriminator: strided 1D convolutions over (audio, pose) -> patch scores.
struct DiscriminatorImpl : torch::nn::Module {
  explicit DiscriminatorImpl(const PoseGanConfig& c) {
    const int w = c.width;
    c1 = register_module("c1", conv(c.featureDims + 6, w, 4, 2));
    c2 = register_module("c2", conv(w, 2 * w, 4, 2));
    c3 = register_module("c3", conv(2 * w, 4 * w, 4, 2));
    c4 = register_module("c4", conv(4 * w, 1, 3));
  }
  torch::Tensor forward(const torch::Tensor& audio, const torch::Tensor& poses) {
    torch::Tensor x = torch::cat({audio, poses}, 1);
    return c4(lrelu(c3(lrelu(c2(lrelu(c1(x)))))));
  }
  torch::nn::Conv1d c1{nullptr}, c2{nullptr}, c3{nullptr}, c4{nullptr};
};
TORCH_MODULE(Discriminator);

// The reconstruction terms, per window: alpha L_pose + beta L_p-motion.
torch::Tensor reconstruction(const torch::Tensor& fake, const torch::Tensor& real, double alpha, double beta) {
  const torch::Tensor pose = (fake - real).pow(2).mean({1, 2}) +
                             (fake.select(2, 0) - real.select(2, 0)).pow(2).mean(1);
  const torch::Tensor dFake = fake.slice(2, 1) - fake.slice(2, 0, -1), dReal = real.slice(2, 1) - real.slice(2, 0, -1);
  const torch::Tensor motion = (dFake - dReal).pow(2).mean({1, 2});
  return alpha * pose + beta * motion;
}

// L_amp per window: the spread and the speed of each axis held to the real
// window's (per-window std over time, of the pose and of its change).
torch::Tensor amplitude(const torch::Tensor& fake, const torch::Tensor& real) {
  auto spread = [](const torch::Tensor& x) { return (x - x.mean(2, true)).pow(2).mean(2).add(1e-6).sqrt(); };
  const torch::Tensor dFake = fake.slice(2, 1) - fake.slice(2, 0, -1), dReal = real.slice(2, 1) - real.slice(2, 0, -1);
  return (spread(fake) - spread(real)).pow(2).mean(1) + (spread(dFake) - spread(dReal)).pow(2).mean(1);
}

// Noise [B, C, T] from samples every kPoseNoiseStride frames, linearly
// interpolated: slow enough to choose a turn, not to jitter.
torch::Tensor interpolateNoise(const torch::Tensor& coarse, int64_t t, double phase) {
  const auto n = static_cast<size_t>(t);
  std::vector<int64_t> lo(n), hi(n);
  std::vector<float> frac(n);
  for (int64_t i = 0; i < t; ++i) {
    const double pos = (double(i) + phase) / kPoseNoiseStride;
    lo[size_t(i)] = int64_t(pos);
    hi[size_t(i)] = int64_t(pos) + 1;
    frac[size_t(i)] = float(pos - std::floor(pos));
  }
  const torch::Tensor f = torch::tensor(frac);
  return coarse.index_select(2, torch::tensor(lo)) * (1 - f) + coarse.index_select(2, torch::tensor(hi)) * f;
}

// Coarse noise [batch, dims, samples] from posetalk's portable generator:
// the same draws on every system and in a resumed run.
torch::Tensor seededNoise(uint64_t seed, const std::string& stream, int64_t batch, int64_t dims, int64_t samples) {
  std::vector<float> z(size_t(batch * dims * samples));
  Random random(seed, stream);
  for (float& v : z) v = float(random.normal());
  return torch::tensor(z).reshape({batch, dims, samples});
}

// --- the model file: a magic line, a JSON line, then the torch archive -------

json infoToJson(const PoseModelInfo& m) {
  json j;
  j["version"] = kPoseModelVersion;
  j["kind"] = m.config.adversarial ? "posegan" : "cnn";
  j["config"] = {{"feature_dims", m.config.featureDims}, {"window", m.config.window}, {"width", m.config.width},
                 {"adversarial", m.config.adversarial}, {"noise_dims", m.config.noiseDims}};
  json speakers = json::array();
  for (const PoseModelSpeaker& s : m.speakers) {
    json js = torchutil::speakerPosesJson(s.name, s.poses);
    if (!s.postfilter.identity()) {
      js["postfilter"] = {{"sigmas_s", s.postfilter.sigmas}, {"gains", s.postfilter.gains}};
      if (s.postfilter.levels()) {
        js["postfilter"]["spread"] = s.postfilter.spread;
        js["postfilter"]["spread_window"] = s.postfilter.spreadWindow;
      }
      if (s.postfilter.meanTakes > 0) {
        js["postfilter"]["mean_takes"] = s.postfilter.meanTakes;
        js["postfilter"]["departure_gains"] = s.postfilter.departureGains;
      }
    }
    speakers.push_back(js);
  }
  j["speakers"] = speakers;
  torchutil::writeCommon(j, m);
  return j;
}

PoseModelInfo infoFromJson(const json& j, const std::string& file) {
  JsonReader r(file, j);
  PoseModelInfo m;
  torchutil::checkVersion(r, file, "pose model", kPoseModelVersion);
  {
    JsonReader c = r.object("config");
    m.config.featureDims = c.integer("feature_dims", 1, 100000);
    m.config.window = c.integer("window", 16, 1 << 16);
    m.config.width = c.integer("width", 1, 4096);
    m.config.adversarial = c.boolean("adversarial");
    m.config.noiseDims = c.integerOr("noise_dims", 0, 1024, 0);  // version 1: no noise
  }
  torchutil::readCommon(r, size_t(m.config.featureDims), m);
  const json& speakers = r.raw("speakers");
  for (size_t i = 0; i < speakers.size(); ++i) {
    JsonReader s(file, speakers[i], "speakers[" + std::to_string(i) + "]");
    PoseModelSpeaker sp;
    torchutil::readSpeakerPoses(s, sp.name, sp.poses);
    if (s.has("postfilter")) {
      JsonReader f = s.object("postfilter");
      const std::vector<float> sigmas = f.numbers("sigmas_s", kPostfilterBands - 1);
      for (size_t b = 0; b + 1 < kPostfilterBands; ++b) {
        if (!(sigmas[b] > 0 && sigmas[b] < 60)) fail("{}: speakers[{}].postfilter.sigmas_s: expected 0 to 60 s", file, i);
        sp.postfilter.sigmas[b] = sigmas[b];
      }
      // Version 5: the mean take's and the departure's gains; a blend may give a source nothing.
      if (f.has("mean_takes")) sp.postfilter.meanTakes = f.integer("mean_takes", 1, 64);
      const bool blend = sp.postfilter.meanTakes > 0;
      auto readGains = [&](const char* key, std::array<std::array<double, kPostfilterBands>, 6>& to) {
        const json& gains = f.raw(key);
        bool ok = gains.is_array() && gains.size() == 6;
        for (size_t k = 0; ok && k < 6; ++k) {
          ok = gains[k].is_array() && gains[k].size() == kPostfilterBands;
          for (size_t b = 0; ok && b < kPostfilterBands; ++b) {
            ok = gains[k][b].is_number() && (blend ? gains[k][b].get<double>() >= 0 : gains[k][b].get<double>() > 0) &&
                 gains[k][b].get<double>() < 100;
            if (ok) to[k][b] = gains[k][b].get<double>();
          }
        }
        if (!ok) fail("{}: speakers[{}].postfilter.{}: expected 6 rows of {} gains between 0 and 100", file, i, key, kPostfilterBands);
      };
      readGains("gains", sp.postfilter.gains);
      if (blend) readGains("departure_gains", sp.postfilter.departureGains);
      if (f.has("spread")) {  // version 4: the take's level
        const std::vector<float> spread = f.numbers("spread", 6);
        for (size_t k = 0; k < 6; ++k) {
          if (!(spread[k] >= 0 && spread[k] < 100)) fail("{}: speakers[{}].postfilter.spread: expected 6 spreads of 0 to 100", file, i);
          sp.postfilter.spread[k] = spread[k];
        }
        sp.postfilter.spreadWindow = f.integer("spread_window", 2, 1 << 16);
      }
    }
    m.speakers.push_back(sp);
  }
  return m;
}

void saveModelFile(const std::string& path, const PoseModelInfo& info, Generator& g) {
  torchutil::writeModelFile(path, kMagic, infoToJson(info), *g);
}

std::pair<PoseModelInfo, std::string> readModelFile(const std::string& path) {
  auto [j, bytes] = torchutil::readModelFile(path, kMagic, "pose model");
  return {infoFromJson(j, path), bytes};
}

void loadWeights(Generator& g, const std::string& bytes, const std::string& path) {
  torchutil::loadWeights(*g, bytes, path, "pose model");
}

// --- training data ------------------------------------------------------------

struct ClipTensors {
  torch::Tensor audio, poses;  // [D, T], [6, T], normalized
};

struct WindowRef {
  size_t clip;
  int64_t start;
};

struct Batch {
  torch::Tensor audio, poses;
};

Batch gather(const std::vector<ClipTensors>& clips, const std::vector<WindowRef>& refs, size_t from, size_t count,
             int64_t window) {
  std::vector<torch::Tensor> a, p;
  for (size_t k = from; k < from + count; ++k) {
    const ClipTensors& c = clips[refs[k].clip];
    a.push_back(c.audio.narrow(1, refs[k].start, window));
    p.push_back(c.poses.narrow(1, refs[k].start, window));
  }
  return {torch::stack(a), torch::stack(p)};
}

}  // namespace

const PoseModelSpeaker* PoseModelInfo::speaker(const std::string& name) const {
  for (const PoseModelSpeaker& s : speakers) {
    if (s.name == name) return &s;
  }
  return nullptr;
}

PoseModelInfo trainPoseGan(const PoseTrainOptions& o, const std::function<void(const TrainProgress&)>& progress) {
  const DatasetInfo data = readDataset(o.dataset);
  if (o.output.empty()) fail("-o: give the model file to write");
  PoseModelInfo info;
  info.config = o.config;
  info.config.featureDims = data.featureDims;
  if (!info.config.adversarial) info.config.noiseDims = 0;  // the CNN baseline is the paper's: deterministic
  const int takes = info.config.noiseDims > 0 ? std::max(1, o.takes) : 1;
  if (info.config.window % 16 != 0) failUsage("--window {}: must be a multiple of 16", info.config.window);
  info.featureType = data.featureType;
  info.fpsNum = data.fpsNum, info.fpsDen = data.fpsDen;
  info.featureMean = data.features.mean, info.featureStd = data.features.std;
  info.createdBy = "posetalk " POSETALK_VERSION;
  info.dataset = fs::weakly_canonical(o.dataset).filename().string();  // its name: model files do not depend on where it lives

  torchutil::setThreads(o.threads);
  torch::manual_seed(o.seed);
  Generator g(info.config);
  Discriminator d(info.config);
  if (!o.init.empty()) {
    auto [base, bytes] = readModelFile(o.init);
    if (base.config.featureDims != info.config.featureDims || base.config.width != info.config.width ||
        base.config.window != info.config.window || base.featureType != info.featureType) {
      fail("--init {}: its features ({} [{}]), width {} or window {} differ from this training's", o.init,
           base.featureType, base.config.featureDims, base.config.width, base.config.window);
    }
    if (base.config.noiseDims != info.config.noiseDims || base.config.adversarial != info.config.adversarial) {
      fail("--init {}: a {} with {} noise channels; this training makes a {} with {}", o.init,
           base.config.adversarial ? "PoseGAN" : "CNN", base.config.noiseDims,
           info.config.adversarial ? "PoseGAN" : "CNN", info.config.noiseDims);
    }
    loadWeights(g, bytes, o.init);
    info.featureMean = base.featureMean, info.featureStd = base.featureStd;  // keep the pretrained normalization
  }

  // Windows of the chosen speakers' training clips (stride `stride`) and
  // validation clips (stride window/4), poses normalized per speaker.
  std::vector<std::string> names = o.speakers.empty() ? data.speakerNames() : o.speakers;
  std::vector<ClipTensors> clips;
  std::vector<WindowRef> train, validation;
  const int64_t window = info.config.window;
  for (const std::string& name : names) {
    const DatasetSpeaker* s = data.speaker(name);
    if (!s) fail("--speaker {}: not in dataset {}", name, o.dataset);
    info.speakers.push_back({s->name, s->poses, {}});
    for (const DatasetClip& c : s->clips) {
      if (c.split == Split::Test || int64_t(c.frames) < window) continue;
      const ClipArrays arrays = readClip(o.dataset, data, *s, c);
      clips.push_back({torchutil::normalizedColumns(arrays.features, info.featureMean, info.featureStd),
                       torchutil::normalizedPoses(arrays.poses, s->poses)});
      const int64_t step = c.split == Split::Train ? o.stride : window / 4;
      for (int64_t b = 0; b + window <= int64_t(c.frames); b += step) {
        (c.split == Split::Train ? train : validation).push_back({clips.size() - 1, b});
      }
    }
  }
  if (train.empty()) fail("{}: no training clip of at least {} frames for the chosen speakers", o.dataset, window);
  if (validation.empty()) validation = train;  // tiny datasets: validate on the training windows

  // Data parallel: every process starts from rank 0's weights and takes its
  // share of each batch; the gradients are summed before every step.
  DataParallel parallel(o.parallel);
  parallel.broadcastParameters(*g);
  parallel.broadcastParameters(*d);
  torch::optim::Adam optG(g->parameters(), torch::optim::AdamOptions(o.learningRate).betas({0.5, 0.999}));
  torch::optim::Adam optD(d->parameters(), torch::optim::AdamOptions(o.learningRate).betas({0.5, 0.999}));

  // Resume from the checkpoint if there is one for this output.
  const std::string checkpointPath = o.output + ".ckpt";
  Generator bestG(info.config);
  torchutil::Checkpoint checkpoint;
  checkpoint.modules = {{"generator", g.ptr().get()}, {"discriminator", d.ptr().get()}, {"best", bestG.ptr().get()}};
  checkpoint.optimizers = {{"opt_g", &optG}, {"opt_d", &optD}};
  const bool resumed = checkpoint.load(checkpointPath);
  const int firstEpoch = checkpoint.epoch + 1;

  const size_t perEpoch = o.maxWindows > 0 ? std::min(o.maxWindows, train.size()) : train.size();
  const size_t steps = (perEpoch + size_t(o.batch) - 1) / size_t(o.batch);
  TrainProgress report;
  report.epochs = o.epochs;
  report.steps = steps;
  report.resumed = resumed;
  for (int epoch = firstEpoch; epoch <= o.epochs; ++epoch) {
    // The order of an epoch depends only on (seed, epoch): a resumed run
    // sees the same batches as an uninterrupted one.
    std::vector<WindowRef> order;
    for (size_t i : torchutil::epochOrder(train.size(), o.seed, "posegan", epoch)) order.push_back(train[i]);
    g->train();
    d->train();
    report.epoch = epoch;
    report.validationLoss = -1;
    for (size_t step = 0; step < steps; ++step) {
      const size_t from = step * size_t(o.batch), count = std::min(size_t(o.batch), perEpoch - from);
      // This process's rows of the batch; each loss, a mean over its rows, is
      // weighted by its share, so the summed gradients are the whole batch's.
      const auto [mine, mineEnd] = parallel.share(count);
      const size_t local = mineEnd - mine;
      const double weight = double(local) / double(count);
      if (local == 0) {  // fewer windows than processes: nothing to add but zeros
        if (info.config.adversarial) {
          optD.zero_grad();
          parallel.sumGradients(*d);
          optD.step();
        }
        optG.zero_grad();
        parallel.sumGradients(*g);
        optG.step();
        double losses[2] = {0, 0};
        parallel.sum(losses, 2);
        continue;
      }
      const Batch b = gather(clips, order, from + mine, local, window);
      const torch::Tensor p0 = b.poses.select(2, 0);
      // `takes` samples of the window, each with its own noise.
      std::vector<torch::Tensor> fakes;
      for (int k = 0; k < takes; ++k) {
        torch::Tensor noise;
        if (info.config.noiseDims > 0) {
          const std::string stream = fmt::format("posegan train noise {} {} {}", epoch, step, k);
          const double phase = Random(o.seed, stream + " phase").uniform() * kPoseNoiseStride;
          noise = interpolateNoise(
              seededNoise(o.seed, stream, int64_t(count), info.config.noiseDims, window / kPoseNoiseStride + 2)
                  .narrow(0, int64_t(mine), int64_t(local)),
              window, phase);
        }
        fakes.push_back(g->forward(b.audio, p0, noise));
      }
      double lossD = 0;
      if (info.config.adversarial) {
        optD.zero_grad();
        torch::Tensor dl = (d->forward(b.audio, b.poses) - 1).pow(2).mean();
        for (const torch::Tensor& f : fakes) dl = dl + d->forward(b.audio, f.detach()).pow(2).mean() / takes;
        dl = 0.5 * weight * dl;
        dl.backward();
        parallel.sumGradients(*d);
        optD.step();
        lossD = dl.item<double>();
      }
      optG.zero_grad();
      // The reconstruction terms on each window's best take (the variety loss).
      std::vector<torch::Tensor> rec;
      for (const torch::Tensor& f : fakes) rec.push_back(reconstruction(f, b.poses, o.alpha, o.beta));
      torch::Tensor gl = std::get<0>(torch::stack(rec).min(0)).mean();
      for (const torch::Tensor& f : fakes) {
        if (info.config.adversarial) gl = gl + o.lambda * (d->forward(b.audio, f) - 1).pow(2).mean() / takes;
        if (o.gamma > 0 && info.config.noiseDims > 0) gl = gl + o.gamma * amplitude(f, b.poses).mean() / takes;
      }
      // Diversity-sensitive term (Yang et al., DSGAN, ICLR 2019; Mao et al.,
      // MSGAN, CVPR 2019): two takes of one window should differ, up to
      // `diversityCap` (in the speaker's normalized units) on average, or
      // the generator learns to ignore its noise.
      if (takes >= 2 && o.delta > 0) {
        const torch::Tensor apart = (fakes[0] - fakes[1]).abs().mean({1, 2});
        gl = gl - o.delta * apart.clamp_max(o.diversityCap).mean();
      }
      gl = weight * gl;
      gl.backward();
      parallel.sumGradients(*g);
      optG.step();
      double losses[2] = {gl.item<double>(), lossD};
      parallel.sum(losses, 2);  // the whole batch's
      report.step = step + 1;
      report.world = parallel.world();
      report.communicationSeconds = parallel.communicationSeconds();
      report.generatorLoss = losses[0];
      report.discriminatorLoss = losses[1];
      if (progress) progress(report);
    }
    // Validation: the reconstruction terms only.
    g->eval();
    double sum = 0;
    {
      torch::NoGradGuard noGrad;
      for (size_t from = 0; from < validation.size(); from += size_t(o.batch)) {
        const size_t count = std::min(size_t(o.batch), validation.size() - from);
        const Batch b = gather(clips, validation, from, count, window);
        // One take with the validation's fixed noise (drawn from the seed), as inference makes it.
        torch::Tensor noise;
        if (info.config.noiseDims > 0) {
          noise = interpolateNoise(seededNoise(o.seed, fmt::format("posegan validation noise {}", from), int64_t(count),
                                               info.config.noiseDims, window / kPoseNoiseStride + 2),
                                   window, 0);
        }
        // Validation scores what the generator is trained for, less L_GAN:
        // with the noise, L_amp too, or the epoch kept would be the one
        // that averages the takes best, not the one that moves like the person.
        const torch::Tensor y = g->forward(b.audio, b.poses.select(2, 0), noise);
        torch::Tensor v = reconstruction(y, b.poses, o.alpha, o.beta);
        if (info.config.noiseDims > 0 && o.gamma > 0) v = v + o.gamma * amplitude(y, b.poses);
        sum += v.sum().item<double>();
      }
    }
    report.validationLoss = sum / double(validation.size());
    if (report.validationLoss < checkpoint.bestLoss || o.keepLast) {
      checkpoint.bestLoss = report.validationLoss;
      checkpoint.bestEpoch = epoch;
      torchutil::copyParameters(*g, *bestG);
    }
    if (progress) progress(report);
    checkpoint.epoch = epoch;
    if (parallel.leader()) checkpoint.save(checkpointPath);  // atomically: a killed run resumes after this epoch
  }
  info.epochs = o.epochs;
  info.bestEpoch = checkpoint.bestEpoch;
  info.validationLoss = checkpoint.bestLoss;
  if (!parallel.leader()) return info;  // rank 0 writes the model
  saveModelFile(o.output, info, bestG);
  fs::remove(checkpointPath);
  // The CNN baseline stays the paper's; a deterministic generator has no takes to calibrate on.
  if (info.config.noiseDims > 0) return calibratePoseModel(o.output, o.dataset, o.seed);
  return info;
}

PoseModelInfo calibratePoseModel(const std::string& modelPath, const std::string& dataset, uint64_t seed,
                                 const std::string& output) {
  const DatasetInfo data = readDataset(dataset);
  auto [j, bytes] = torchutil::readModelFile(modelPath, kMagic, "pose model");
  PoseModelInfo info = infoFromJson(j, modelPath);
  if (info.config.noiseDims == 0) {
    fail("{}: a deterministic pose model (the CNN baseline or a PoseGAN without noise); the postfilter is "
         "calibrated on the takes of a PoseGAN with noise", modelPath);
  }
  if (std::abs(data.fps() - info.fps()) > 1e-9) {
    fail("--data {}: {} frames per second; the pose model {} was trained at {}", dataset, data.fps(), modelPath, info.fps());
  }
  if (data.featureType != info.featureType || data.featureDims != info.config.featureDims) {
    fail("--data {}: features {} [{}]; the pose model {} hears {} [{}]", dataset, data.featureType, data.featureDims,
         modelPath, info.featureType, info.config.featureDims);
  }
  const PoseGenerator generator(modelPath);
  const auto window = size_t(info.config.window);
  bool calibrated = false;
  for (PoseModelSpeaker& sp : info.speakers) {
    const DatasetSpeaker* s = data.speaker(sp.name);
    if (!s) continue;
    // Training and validation clips: the gains are ratios of two spreads,
    // and a speaker's validation minute holds too few turns to fix the slow
    // bands (boris's slowest yaw band: 1.00 on validation alone, 1.54 on
    // both); elsewhere the two agree within about 15% (dana's 1.38 and 1.38),
    // so the clips it trained on do not make the generator look larger.
    std::vector<const DatasetClip*> clips;
    for (const DatasetClip& c : s->clips) {
      if (c.split != Split::Test && c.frames >= window) clips.push_back(&c);
    }
    PostfilterSums sums;
    for (const DatasetClip* c : clips) {
      const ClipArrays a = readClip(dataset, data, *s, *c);
      for (size_t b = 0; b + window <= c->frames; b += window / 4) {
        NpyArray features;
        features.shape = {window, a.features.cols()};
        features.data.assign(a.features.data.begin() + long(b * a.features.cols()),
                             a.features.data.begin() + long((b + window) * a.features.cols()));
        std::vector<float> real(a.poses.data.begin() + long(b * 6), a.poses.data.begin() + long((b + window) * 6));
        const HeadPose start{real[0], real[1], real[2], real[3], real[4], real[5]};
        auto rowsOf = [](const std::vector<HeadPose>& poses) {
          std::vector<float> v;
          for (const HeadPose& h : poses) v.insert(v.end(), {h.pitch, h.yaw, h.roll, h.tx, h.ty, h.tz});
          return v;
        };
        const std::vector<float> mean = rowsOf(generator.meanTake(features, sp.name, &start, kMeanTakes));
        for (uint64_t take = 0; take < 4; ++take) {
          sums.add(rowsOf(generator.generate(features, sp.name, &start, seed + take, false)), real, info.fps(), &mean);
        }
      }
    }
    if (sums.windows == 0) continue;
    sp.postfilter = sums.solve();
    // The windows were in degrees and millimetres; generate() filters the
    // speaker's normalized poses, so the level targets are divided by the
    // normalization's spread (the gains are ratios and need nothing).
    for (size_t k = 0; k < 6; ++k) sp.postfilter.spread[k] /= std::max(1e-12, double(sp.poses.std[k]));
    calibrated = true;
  }
  if (!calibrated) fail("--data {}: none of the pose model's speakers has a clip of {} frames there", dataset, window);
  json updated = infoToJson(info);
  writeFileAtomically(output.empty() ? modelPath : output, std::string(kMagic) + "\n" + updated.dump() + "\n" + bytes);
  return info;
}

struct PoseGenerator::Impl {
  PoseModelInfo info;
  Generator g{nullptr};
  std::string path;

  struct Speech;
  Speech prepare(const NpyArray& features, const std::string& speaker, const HeadPose* start) const;
  torch::Tensor noise(const Speech& sp, uint64_t seed, const std::string& stream, int64_t batch) const;
  torch::Tensor mean(const Speech& sp, int count);
  std::vector<HeadPose> denormalized(const Speech& sp, const torch::Tensor& rows) const;

  // Takes [B, 6, total] of the normalized audio [D, total] from the
  // normalized start pose p0 [1, 6], one per noise sequence [B, C, total]
  // (undefined: one take of a deterministic model).
  // Windows overlap by a quarter: each next one starts from the pose the
  // previous one generated at its start, and the overlap crossfades from the
  // old frames to the new, so the joins are as smooth as the windows.
  torch::Tensor takes(const torch::Tensor& audio, const torch::Tensor& start, const torch::Tensor& noise) {
    const int64_t total = audio.size(1), window = info.config.window, batch = noise.defined() ? noise.size(0) : 1;
    torch::Tensor out = torch::zeros({batch, 6, total});
    torch::Tensor p0 = start.expand({batch, 6}).contiguous();
    const int64_t overlap = window / 4;
    int64_t done = 0;  // frames generated
    while (done < total) {
      const int64_t first = done == 0 ? 0 : std::min(done - overlap, total - window);
      if (done > 0) p0 = out.select(2, first).clone();
      const torch::Tensor y = g->forward(audio.narrow(1, first, window).unsqueeze(0).expand({batch, -1, -1}), p0,
                                         noise.defined() ? noise.narrow(2, first, window) : torch::Tensor());
      const int64_t shared = done - first;  // frames both windows generated
      for (int64_t i = 0; i < shared; ++i) {
        // The new window starts at the old one's pose and drifts from it, so
        // the weight moves fastest where the two still agree: 1 - (1 - u)^2
        // adds less speed at the join than a linear fade (with the noise
        // input, two windows' takes of the same frames differ more).
        const float u = float(i + 1) / float(shared + 1), w = 1 - (1 - u) * (1 - u);
        out.select(2, first + i).mul_(1 - w).add_(y.select(2, i), w);
      }
      out.narrow(2, done, window - shared).copy_(y.narrow(2, shared, window - shared));
      done = first + window;
    }
    return out;
  }
};

PoseGenerator::PoseGenerator(const std::string& path) : impl_(std::make_unique<Impl>()) {
  auto [info, bytes] = readModelFile(path);
  impl_->info = info;
  impl_->path = path;
  impl_->g = Generator(info.config);
  loadWeights(impl_->g, bytes, path);
  impl_->g->eval();
}

PoseGenerator::~PoseGenerator() = default;
const PoseModelInfo& PoseGenerator::info() const { return impl_->info; }

// What every take of one speech shares: the speaker, the normalized audio
// [D, total] (padded with the mean to one window), the normalized start
// pose [1, 6].
struct PoseGenerator::Impl::Speech {
  const PoseModelSpeaker* speaker = nullptr;
  torch::Tensor audio, p0;
  int64_t frames = 0, total = 0;
};

PoseGenerator::Impl::Speech PoseGenerator::Impl::prepare(const NpyArray& features, const std::string& speaker,
                                                         const HeadPose* start) const {
  Speech sp;
  sp.speaker = info.speaker(speaker);
  if (!sp.speaker) {
    std::string known;
    for (const PoseModelSpeaker& k : info.speakers) known += (known.empty() ? "" : ", ") + k.name;
    fail("--speaker {}: the pose model knows {}", speaker, known);
  }
  if (features.cols() != size_t(info.config.featureDims)) {
    fail("features have {} dimensions, the pose model wants {}", features.cols(), info.config.featureDims);
  }
  const int64_t window = info.config.window;
  sp.frames = int64_t(features.rows());
  sp.total = std::max(sp.frames, window);
  if (sp.frames == 0) return sp;
  sp.audio = torchutil::normalizedColumns(features, info.featureMean, info.featureStd);  // [D, T]
  if (sp.frames < window) sp.audio = torch::cat({sp.audio, torch::zeros({sp.audio.size(0), window - sp.frames})}, 1);
  sp.p0 = torch::zeros({1, 6});  // the mean pose, normalized
  if (start) {
    const std::array<float, 6> v = sp.speaker->poses.normalize(*start);
    sp.p0 = torch::tensor(std::vector<float>(v.begin(), v.end())).unsqueeze(0);
  }
  return sp;
}

// One noise sequence per take for the whole audio, drawn from the seed with
// posetalk's portable generator (the same take on every system): the
// windows slice it, so overlapping windows hear the same noise.
torch::Tensor PoseGenerator::Impl::noise(const Speech& sp, uint64_t seed, const std::string& stream,
                                         int64_t batch) const {
  if (info.config.noiseDims == 0) return {};
  const int64_t samples = sp.total / kPoseNoiseStride + 2;
  return interpolateNoise(seededNoise(seed, stream, batch, info.config.noiseDims, samples), sp.total, 0);
}

// The mean take: kMeanTakes (or `count`) takes of fixed seeds in one batch,
// the same motion under every --seed. Normalized, [6, total].
torch::Tensor PoseGenerator::Impl::mean(const Speech& sp, int count) {
  const torch::Tensor m = takes(sp.audio, sp.p0, noise(sp, 0, "posegan mean take", count)).mean(0);
  // Damaged weights can load and still compute NaN: refuse it here, not as a video with no head.
  if (!torch::isfinite(m).all().item<bool>()) fail("{}: the pose model's output is not finite (damaged weights?)", path);
  return m;
}

std::vector<HeadPose> PoseGenerator::Impl::denormalized(const Speech& sp, const torch::Tensor& rows) const {
  std::vector<HeadPose> poses(static_cast<size_t>(sp.frames));
  const float* r = rows.data_ptr<float>();
  for (int64_t i = 0; i < sp.frames; ++i) {
    std::array<float, 6> v;
    std::copy_n(r + i * 6, 6, v.begin());
    poses[size_t(i)] = sp.speaker->poses.denormalize(v);
  }
  return poses;
}

std::vector<HeadPose> PoseGenerator::generate(const NpyArray& features, const std::string& speaker,
                                              const HeadPose* start, uint64_t seed, bool postfilter) const {
  // One thread: the same bytes for any --threads (a split reduction would
  // round differently), and inference is a few milliseconds a window.
  torchutil::setThreads(1);
  torch::NoGradGuard noGrad;
  const Impl::Speech sp = impl_->prepare(features, speaker, start);
  if (sp.frames == 0) return {};
  const torch::Tensor out = impl_->takes(sp.audio, sp.p0, impl_->noise(sp, seed, "posegan noise", 1))[0];
  // Damaged weights can load and still compute NaN: refuse it here, not as a video with no head.
  if (!torch::isfinite(out).all().item<bool>()) {
    fail("{}: the pose model's output is not finite (damaged weights?)", impl_->path);
  }
  // The speaker's postfilter, on the normalized poses (its gains are per
  // dimension), relative to the first frame, so the start pose is kept.
  torch::Tensor rows = out.narrow(1, 0, sp.frames).t().contiguous();  // [T, 6]
  const PosePostfilter& filter = sp.speaker->postfilter;
  if (postfilter) {
    torch::Tensor meanRows;  // only a blending filter reads the mean take
    if (filter.meanTakes > 0) meanRows = impl_->mean(sp, filter.meanTakes).narrow(1, 0, sp.frames).t().contiguous();
    applyPostfilter(filter, impl_->info.fps(), rows.data_ptr<float>(), size_t(sp.frames),
                    meanRows.defined() ? meanRows.data_ptr<float>() : nullptr);
  }
  return impl_->denormalized(sp, rows);
}

std::vector<HeadPose> PoseGenerator::meanTake(const NpyArray& features, const std::string& speaker,
                                              const HeadPose* start, int takes) const {
  torchutil::setThreads(1);
  torch::NoGradGuard noGrad;
  const Impl::Speech sp = impl_->prepare(features, speaker, start);
  if (sp.frames == 0) return {};
  if (impl_->info.config.noiseDims == 0) fail("{}: a deterministic pose model has no mean take", impl_->path);
  return impl_->denormalized(sp, impl_->mean(sp, takes).narrow(1, 0, sp.frames).t().contiguous());
}

}  // namespace posetalk
