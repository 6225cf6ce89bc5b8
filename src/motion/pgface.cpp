#include "src/motion/pgface.h"

#include <algorithm>
#include <cmath>
#include <filesystem>

#include "src/data/dataset.h"
#include "src/face/model_file.h"
#include "src/motion/torch_common.h"

namespace posetalk {
namespace {

namespace fs = std::filesystem;
using torchutil::conv;
using torchutil::lrelu;
constexpr const char* kMagic = "POSETALK-FACE-MODEL";
constexpr int kBefore = 7;  // frames of context before the target (the target is the window's 8th frame)

struct NetImpl : torch::nn::Module {
  explicit NetImpl(const PgFaceConfig& c) {
    const int w = c.width;
    c1 = register_module("c1", conv(c.featureDims, w, 3));
    c2 = register_module("c2", conv(w, w, 4, 2));
    c3 = register_module("c3", conv(w, 2 * w, 4, 2));
    const int flat = 2 * w * (c.context / 4);
    f1 = register_module("f1", torch::nn::Linear(flat + 6, 4 * w));
    f2 = register_module("f2", torch::nn::Linear(4 * w, c.fixedIdentity ? c.expressionDims : c.identityDims + c.expressionDims));
  }
  // audio [B, D, context], pose [B, 6] -> coefficients [B, K']
  torch::Tensor forward(const torch::Tensor& audio, const torch::Tensor& pose) {
    torch::Tensor x = lrelu(c3(lrelu(c2(lrelu(c1(audio)))))).flatten(1);
    return f2(lrelu(f1(torch::cat({x, pose}, 1))));
  }
  torch::nn::Conv1d c1{nullptr}, c2{nullptr}, c3{nullptr};
  torch::nn::Linear f1{nullptr}, f2{nullptr};
};
TORCH_MODULE(Net);

json infoToJson(const FaceModelInfo& m) {
  json j;
  j["version"] = kFaceModelVersion;
  j["kind"] = m.config.fixedIdentity ? "fixed-identity" : "pgface";
  j["config"] = {{"feature_dims", m.config.featureDims}, {"context", m.config.context}, {"width", m.config.width},
                 {"identity_dims", m.config.identityDims}, {"expression_dims", m.config.expressionDims},
                 {"fixed_identity", m.config.fixedIdentity}};
  j["morphable_model"] = m.morphableModel;
  j["lower_face_weight"] = m.lowerFaceWeight;
  j["closure_weight"] = m.closureWeight;
  json speakers = json::array();
  for (const FaceModelSpeaker& s : m.speakers) {
    json one = torchutil::speakerPosesJson(s.name, s.poses);
    one["identity"] = s.identity;
    speakers.push_back(one);
  }
  j["speakers"] = speakers;
  torchutil::writeCommon(j, m);
  return j;
}

FaceModelInfo infoFromJson(const json& j, const std::string& file) {
  JsonReader r(file, j);
  FaceModelInfo m;
  torchutil::checkVersion(r, file, "face model", kFaceModelVersion);
  {
    JsonReader c = r.object("config");
    m.config.featureDims = c.integer("feature_dims", 1, 100000);
    m.config.context = c.integer("context", 4, 4096);
    m.config.width = c.integer("width", 1, 4096);
    m.config.identityDims = c.integer("identity_dims", 0, 100000);
    m.config.expressionDims = c.integer("expression_dims", 0, 100000);
    m.config.fixedIdentity = c.boolean("fixed_identity");
  }
  torchutil::readCommon(r, size_t(m.config.featureDims), m);
  m.morphableModel = r.string("morphable_model");
  m.lowerFaceWeight = r.number("lower_face_weight", 0, 1e6);
  m.closureWeight = r.has("closure_weight") ? r.number("closure_weight", 0, 1e6) : 0;  // none before it existed
  const json& speakers = r.raw("speakers");
  for (size_t i = 0; i < speakers.size(); ++i) {
    JsonReader s(file, speakers[i], "speakers[" + std::to_string(i) + "]");
    FaceModelSpeaker sp;
    torchutil::readSpeakerPoses(s, sp.name, sp.poses);
    sp.identity = s.numbers("identity", size_t(m.config.identityDims));
    m.speakers.push_back(sp);
  }
  return m;
}

// A clip's tensors: speech padded with its edge frames so that the window
// of frame t is padded[:, t : t + context].
struct Clip {
  torch::Tensor audio, poses, coefficients;  // [D, T + context - 1], [6, T], [K, T]
  const FaceModelSpeaker* speaker;
};

torch::Tensor padContext(const torch::Tensor& audio, int context) {
  const int64_t t = audio.size(1);
  return torch::cat({audio.narrow(1, 0, 1).expand({-1, kBefore}), audio,
                     audio.narrow(1, t - 1, 1).expand({-1, context - 1 - kBefore})}, 1).contiguous();
}


struct Sample {
  size_t clip;
  int64_t t;  // >= 1: frame t and t - 1 form a pair
};

// Full coefficients from the network's output (the speaker's identity in front for the fixed-identity baseline).
torch::Tensor coefficientsFrom(const torch::Tensor& out, const PgFaceConfig& c, const torch::Tensor& identity) {
  return c.fixedIdentity ? torch::cat({identity, out}, 1) : out;
}

struct Pairs {
  torch::Tensor audio, pose, target, identity;  // 2B rows: frames t, then frames t - 1
};

Pairs gather(const std::vector<Clip>& clips, const std::vector<Sample>& samples, const std::vector<size_t>& order,
             size_t from, size_t count, int context) {
  std::vector<torch::Tensor> a, p, c, id;
  for (int back = 0; back <= 1; ++back) {
    for (size_t k = from; k < from + count; ++k) {
      const Sample& s = samples[order[k]];
      const Clip& clip = clips[s.clip];
      const int64_t t = s.t - back;
      a.push_back(clip.audio.narrow(1, t, context));
      p.push_back(clip.poses.select(1, t));
      c.push_back(clip.coefficients.select(1, t));
      id.push_back(torch::tensor(clip.speaker->identity));
    }
  }
  return {torch::stack(a), torch::stack(p), torch::stack(c), torch::stack(id)};
}

// Where the target's lips are closed over an open jaw (/p b m/): ARKit's
// mouthClose, which the synthetic speakers and ICT-FaceKit share, at least
// 0.8 of jawOpen. Such a pair weighs 1 + closureWeight in the loss. Under a
// plain L2 loss the few frames where a recognizer's bilabial is a real
// closure are outvoted by its false alarms and the net learns to half-close;
// PGFace so trained closed 23% of the synthetic test split's closures
// (into the lowest fifth of the opening) while the recognizer heard a
// bilabial at 39% of them. Models without these names weigh every frame the same.
struct ClosureWeights {
  int64_t jawOpen = -1, mouthClose = -1;
  double weight = 0;
  ClosureWeights(const MorphableModel& model, int identityDims, double w) : weight(w) {
    const auto& n = model.expressionNames;
    const auto at = [&](const char* name) -> int64_t {
      const auto i = std::find(n.begin(), n.end(), name);
      return i == n.end() ? -1 : identityDims + int64_t(i - n.begin());
    };
    jawOpen = at("jawOpen"), mouthClose = at("mouthClose");
  }
  // [B] weights for the pairs whose frame t (the first B rows) is `target`'s.
  torch::Tensor operator()(const torch::Tensor& target) const {
    const int64_t b = target.size(0) / 2;
    if (weight <= 0 || jawOpen < 0 || mouthClose < 0) return torch::ones({b});
    const torch::Tensor t = target.narrow(0, 0, b), jaw = t.select(1, jawOpen), close = t.select(1, mouthClose);
    const torch::Tensor closed = (close > 0.01) & (close >= 0.8 * jaw);
    return 1 + weight * closed.to(torch::kFloat32);
  }
};

// mu1 L_shape + mu2 L_s-motion per pair, through the Gram matrix, weighted.
torch::Tensor faceLoss(const torch::Tensor& predicted, const torch::Tensor& target, const torch::Tensor& gram, double mu1,
                       double mu2, const ClosureWeights& closure) {
  const int64_t b = predicted.size(0) / 2;
  auto quad = [&](const torch::Tensor& e) { return (e.matmul(gram) * e).sum(1); };
  const torch::Tensor e = predicted - target;
  const torch::Tensor shape = quad(e.narrow(0, 0, b));
  const torch::Tensor motion = quad(e.narrow(0, 0, b) - e.narrow(0, b, b));
  return closure(target) * (mu1 * shape + mu2 * motion);
}


}  // namespace

MorphableModel datasetMorphableModel(const std::string& name, const std::string& dataset) {
  if (name != "builtin" && !(fs::path(name).extension() == ".ptm" && fs::exists(name))) {
    fail("dataset {}: its coefficients drive the morphable model \"{}\"; give that model as --model FILE.ptm "
         "(posetalk model import makes one)", dataset, name);
  }
  return loadModelNamed(name);
}

const FaceModelSpeaker* FaceModelInfo::speaker(const std::string& name) const {
  for (const FaceModelSpeaker& s : speakers) {
    if (s.name == name) return &s;
  }
  return nullptr;
}

Eigen::MatrixXd shapeLossGram(const MorphableModel& model, double lowerFaceWeight) {
  const Eigen::Index n3 = model.mean.size();
  Eigen::VectorXd w = Eigen::VectorXd::Ones(n3);
  const auto region = model.regions.find("lower_face");
  if (region != model.regions.end()) {
    for (uint32_t v : region->second) w.segment<3>(3 * Eigen::Index(v)).setConstant(lowerFaceWeight);
  }
  Eigen::MatrixXd b(n3, model.identityCount() + model.expressionCount());
  b << model.identityBasis.cast<double>(), model.expressionBasis.cast<double>();
  const Eigen::MatrixXd g = b.transpose() * w.asDiagonal() * b;
  return g / (w.sum() / 3.0);  // per vertex: sum over x, y, z of the squared error
}

FaceModelInfo trainPgFace(const FaceTrainOptions& o, const std::function<void(const TrainProgress&)>& progress) {
  const DatasetInfo data = readDataset(o.dataset);
  if (o.output.empty()) fail("-o: give the model file to write");
  const MorphableModel model = datasetMorphableModel(o.model.empty() ? data.model : o.model, o.dataset);
  if (model.identityCount() != data.identityDims || model.expressionCount() != data.expressionDims) {
    fail("--model: has {} identity + {} expression modes, dataset {} has {} + {}", model.identityCount(),
         model.expressionCount(), o.dataset, data.identityDims, data.expressionDims);
  }
  FaceModelInfo info;
  info.config = o.config;
  info.config.featureDims = data.featureDims;
  info.config.identityDims = data.identityDims;
  info.config.expressionDims = data.expressionDims;
  if (info.config.context % 4 != 0 || info.config.context <= kBefore) failUsage("--context {}: must be a multiple of 4 above 7", info.config.context);
  info.featureType = data.featureType;
  info.morphableModel = o.model.empty() ? data.model : o.model;
  info.fpsNum = data.fpsNum, info.fpsDen = data.fpsDen;
  info.featureMean = data.features.mean, info.featureStd = data.features.std;
  info.lowerFaceWeight = o.lowerFaceWeight;
  info.closureWeight = o.closureWeight;
  info.createdBy = "posetalk " POSETALK_VERSION;
  info.dataset = fs::weakly_canonical(o.dataset).filename().string();  // its name: model files do not depend on where it lives

  torchutil::setThreads(o.threads);
  torch::manual_seed(o.seed);
  Net net(info.config);
  if (!o.init.empty()) {
    auto [j, bytes] = torchutil::readModelFile(o.init, kMagic, "face model");
    const FaceModelInfo base = infoFromJson(j, o.init);
    if (base.config.width != info.config.width || base.config.context != info.config.context ||
        base.config.identityDims != info.config.identityDims || base.config.expressionDims != info.config.expressionDims ||
        base.config.fixedIdentity != info.config.fixedIdentity || base.featureType != info.featureType) {
      fail("--init {}: its configuration differs from this training's", o.init);
    }
    torchutil::loadWeights(*net, bytes, o.init, "face model");
    info.featureMean = base.featureMean, info.featureStd = base.featureStd;
  }

  const std::vector<std::string> names = o.speakers.empty() ? data.speakerNames() : o.speakers;
  const size_t k = size_t(info.config.identityDims + info.config.expressionDims);
  info.speakers.reserve(names.size());
  std::vector<Clip> clips;
  std::vector<Sample> train, validation;
  torch::Tensor coefficientSum = torch::zeros({int64_t(k)}, torch::kFloat64);
  double coefficientCount = 0;
  for (const std::string& name : names) {
    const DatasetSpeaker* s = data.speaker(name);
    if (!s) fail("--speaker {}: not in dataset {}", name, o.dataset);
    info.speakers.push_back({s->name, s->poses, std::vector<float>(size_t(info.config.identityDims), 0.0f)});
    FaceModelSpeaker& speaker = info.speakers.back();
    std::vector<double> idSum(size_t(info.config.identityDims), 0.0);
    double idCount = 0;
    const size_t first = clips.size();
    for (const DatasetClip& c : s->clips) {
      if (c.split == Split::Test || c.frames < 2) continue;
      const ClipArrays a = readClip(o.dataset, data, *s, c);
      const torch::Tensor coefficients =
          torch::from_blob(const_cast<float*>(a.coefficients.data.data()), {int64_t(c.frames), int64_t(k)}, torch::kFloat32)
              .t()
              .contiguous();
      clips.push_back({padContext(torchutil::normalizedColumns(a.features, info.featureMean, info.featureStd), info.config.context),
                       torchutil::normalizedPoses(a.poses, s->poses), coefficients, nullptr});
      const bool isTrain = c.split == Split::Train;
      for (int64_t t = 1; t < int64_t(c.frames); t += isTrain ? o.stride : 8) {
        (isTrain ? train : validation).push_back({clips.size() - 1, t});
      }
      if (isTrain) {
        coefficientSum += coefficients.to(torch::kFloat64).sum(1);
        coefficientCount += double(c.frames);
        for (size_t row = 0; row < c.frames; ++row) {
          for (size_t d = 0; d < idSum.size(); ++d) idSum[d] += a.coefficients.data[row * k + d];
        }
        idCount += double(c.frames);
      }
    }
    for (size_t d = 0; d < idSum.size() && idCount > 0; ++d) speaker.identity[d] = float(idSum[d] / idCount);
    for (size_t i = first; i < clips.size(); ++i) clips[i].speaker = &speaker;
  }
  if (train.empty()) fail("{}: no training frames for the chosen speakers", o.dataset);
  if (info.config.fixedIdentity) {
    // The baseline's face is one template for everyone: the mean identity
    // over all training frames (as VOCA animates a given template).
    std::vector<double> all(size_t(info.config.identityDims), 0.0);
    const torch::Tensor mean = coefficientSum / coefficientCount;
    for (size_t d = 0; d < all.size(); ++d) all[d] = mean[int64_t(d)].item<double>();
    for (FaceModelSpeaker& sp : info.speakers) {
      for (size_t d = 0; d < all.size(); ++d) sp.identity[d] = float(all[d]);
    }
  }
  if (validation.empty()) validation = train;
  // Start the output at the mean coefficients: the first steps learn the
  // speech's effect, not the average face.
  if (o.init.empty()) {
    torch::NoGradGuard noGrad;
    const torch::Tensor mean = (coefficientSum / coefficientCount).to(torch::kFloat32);
    net->f2->bias.copy_(info.config.fixedIdentity ? mean.narrow(0, info.config.identityDims, info.config.expressionDims) : mean);
  }
  const torch::Tensor gram = torch::from_blob(const_cast<double*>(shapeLossGram(model, o.lowerFaceWeight).eval().data()),
                                              {int64_t(k), int64_t(k)}, torch::kFloat64)
                                 .to(torch::kFloat32)
                                 .clone();
  const ClosureWeights closure(model, info.config.identityDims, o.closureWeight);

  DataParallel parallel(o.parallel);  // every process from rank 0's weights, a share of each batch
  parallel.broadcastParameters(*net);
  torch::optim::Adam opt(net->parameters(), torch::optim::AdamOptions(o.learningRate));
  Net best(info.config);
  torchutil::Checkpoint checkpoint;
  checkpoint.modules = {{"net", net.ptr().get()}, {"best", best.ptr().get()}};
  checkpoint.optimizers = {{"opt", &opt}};
  const std::string checkpointPath = o.output + ".ckpt";
  TrainProgress report;
  report.resumed = checkpoint.load(checkpointPath);
  const size_t perEpoch = o.maxSamples > 0 ? std::min(o.maxSamples, train.size()) : train.size();
  report.epochs = o.epochs;
  report.steps = (perEpoch + size_t(o.batch) - 1) / size_t(o.batch);
  std::vector<size_t> all(validation.size());
  for (size_t i = 0; i < all.size(); ++i) all[i] = i;
  const int context = info.config.context;
  for (int epoch = checkpoint.epoch + 1; epoch <= o.epochs; ++epoch) {
    const std::vector<size_t> order = torchutil::epochOrder(train.size(), o.seed, "pgface", epoch);
    report.epoch = epoch;
    report.validationLoss = -1;
    net->train();
    for (size_t step = 0; step < report.steps; ++step) {
      const size_t from = step * size_t(o.batch), count = std::min(size_t(o.batch), perEpoch - from);
      // This process's pairs, its mean loss weighted by its share: the summed
      // gradients are the whole batch's.
      const auto [mine, mineEnd] = parallel.share(count);
      const size_t local = mineEnd - mine;
      opt.zero_grad();
      double loss = 0;
      if (local > 0) {
        const Pairs b = gather(clips, train, order, from + mine, local, context);
        const torch::Tensor predicted = coefficientsFrom(net->forward(b.audio, b.pose), info.config, b.identity);
        const torch::Tensor l =
            double(local) / double(count) * faceLoss(predicted, b.target, gram, o.mu1, o.mu2, closure).mean();
        l.backward();
        loss = l.item<double>();
      }
      parallel.sumGradients(*net);
      opt.step();
      parallel.sum(&loss, 1);
      report.step = step + 1;
      report.world = parallel.world();
      report.communicationSeconds = parallel.communicationSeconds();
      report.generatorLoss = loss;
      if (progress) progress(report);
    }
    net->eval();
    double sum = 0;
    {
      torch::NoGradGuard noGrad;
      for (size_t from = 0; from < validation.size(); from += 256) {
        const size_t count = std::min<size_t>(256, validation.size() - from);
        const Pairs b = gather(clips, validation, all, from, count, context);
        sum += faceLoss(coefficientsFrom(net->forward(b.audio, b.pose), info.config, b.identity), b.target, gram, o.mu1, o.mu2, closure)
                   .sum()
                   .item<double>();
      }
    }
    report.validationLoss = sum / double(validation.size());
    if (report.validationLoss < checkpoint.bestLoss) {
      checkpoint.bestLoss = report.validationLoss;
      checkpoint.bestEpoch = epoch;
      torchutil::copyParameters(*net, *best);
    }
    if (progress) progress(report);
    checkpoint.epoch = epoch;
    if (parallel.leader()) checkpoint.save(checkpointPath);
  }
  info.epochs = o.epochs;
  info.bestEpoch = checkpoint.bestEpoch;
  info.validationLoss = checkpoint.bestLoss;
  if (!parallel.leader()) return info;  // rank 0 writes the model
  torchutil::writeModelFile(o.output, kMagic, infoToJson(info), *best);
  fs::remove(checkpointPath);
  return info;
}

struct FaceGenerator::Impl {
  FaceModelInfo info;
  Net net{nullptr};
  std::string path;
};

FaceGenerator::FaceGenerator(const std::string& path) : impl_(std::make_unique<Impl>()) {
  auto [j, bytes] = torchutil::readModelFile(path, kMagic, "face model");
  impl_->info = infoFromJson(j, path);
  impl_->path = path;
  impl_->net = Net(impl_->info.config);
  torchutil::loadWeights(*impl_->net, bytes, path, "face model");
  impl_->net->eval();
}

FaceGenerator::~FaceGenerator() = default;
const FaceModelInfo& FaceGenerator::info() const { return impl_->info; }

NpyArray FaceGenerator::generate(const NpyArray& features, const std::vector<HeadPose>& poses,
                                 const std::string& speaker) const {
  const FaceModelInfo& m = impl_->info;
  const FaceModelSpeaker* s = m.speaker(speaker);
  if (!s) fail("--speaker {}: the face model does not know this speaker", speaker);
  if (features.cols() != size_t(m.config.featureDims)) {
    fail("features have {} dimensions, the face model wants {}", features.cols(), m.config.featureDims);
  }
  const size_t t = features.rows(), k = size_t(m.config.identityDims + m.config.expressionDims);
  if (poses.size() != t) fail("{} poses for {} frames of speech", poses.size(), t);
  NpyArray out;
  out.shape = {t, k};
  out.data.resize(t * k);
  if (t == 0) return out;
  // One thread: the same bytes for any --threads (a split reduction would
  // round differently), and inference is a few milliseconds a window.
  torchutil::setThreads(1);
  torch::NoGradGuard noGrad;
  const torch::Tensor audio = padContext(torchutil::normalizedColumns(features, m.featureMean, m.featureStd), m.config.context);
  NpyArray poseRows;
  poseRows.shape = {t, 6};
  for (const HeadPose& p : poses) {
    const auto v = toArray(p);
    poseRows.data.insert(poseRows.data.end(), v.begin(), v.end());
  }
  const torch::Tensor pose = torchutil::normalizedPoses(poseRows, s->poses).t().contiguous();  // [T, 6]
  const torch::Tensor identity = torch::tensor(s->identity).unsqueeze(0);
  for (size_t from = 0; from < t; from += 512) {
    const size_t count = std::min<size_t>(512, t - from);
    std::vector<torch::Tensor> windows;
    for (size_t i = from; i < from + count; ++i) windows.push_back(audio.narrow(1, int64_t(i), m.config.context));
    torch::Tensor y = impl_->net->forward(torch::stack(windows), pose.narrow(0, int64_t(from), int64_t(count)));
    y = coefficientsFrom(y, m.config, identity.expand({int64_t(count), -1})).contiguous();
    if (!torch::isfinite(y).all().item<bool>()) {
      fail("{}: the face model's output is not finite (damaged weights?)", impl_->path);
    }
    std::copy_n(y.data_ptr<float>(), count * k, out.data.data() + from * k);
  }
  return out;
}

}  // namespace posetalk
