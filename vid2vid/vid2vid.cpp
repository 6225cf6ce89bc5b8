// The networks, training and inference of vid2vid.h: the only translation
// unit of vid2vid/ that includes LibTorch.
#include "vid2vid/vid2vid.h"

#include <torch/script.h>
#include <torch/torch.h>

#include <cmath>
#include <filesystem>
#include <fstream>

#include "src/core/torch_support.h"
#include "src/core/input_file.h"

namespace posetalk {
namespace {

// LibTorch's messages run to many lines of C++ context: the first, elided.
std::string firstLine(const std::string& what) {
  std::string line = what.substr(0, what.find('\n'));
  return line.size() > 160 ? line.substr(0, 157) + "..." : line;
}

namespace nn = torch::nn;
namespace F = torch::nn::functional;

constexpr const char* kMagic = "POSETALK-VID2VID-MODEL";
constexpr int kVersion = 1;

nn::Conv2d conv(int in, int out, int k, int stride, int pad, bool reflect) {
  auto o = nn::Conv2dOptions(in, out, k).stride(stride).padding(pad);
  if (reflect) o.padding_mode(torch::kReflect);
  return nn::Conv2d(o);
}

nn::InstanceNorm2d norm(int channels) { return nn::InstanceNorm2d(nn::InstanceNorm2dOptions(channels)); }

struct ResidualBlockImpl : nn::Module {
  nn::Sequential body;
  explicit ResidualBlockImpl(int c) {
    body = register_module("body", nn::Sequential(conv(c, c, 3, 1, 1, true), norm(c), nn::ReLU(),
                                                  conv(c, c, 3, 1, 1, true), norm(c)));
  }
  torch::Tensor forward(const torch::Tensor& x) { return x + body->forward(x); }
};
TORCH_MODULE(ResidualBlock);

// pix2pixHD's global generator.
struct GeneratorImpl : nn::Module {
  nn::Sequential net;
  explicit GeneratorImpl(const Vid2VidConfig& c) {
    int ch = c.width;
    net->push_back(conv(c.temporal ? 9 : 3, ch, 7, 1, 3, true));
    net->push_back(norm(ch));
    net->push_back(nn::ReLU());
    for (int i = 0; i < c.downsampling; ++i, ch *= 2) {
      net->push_back(conv(ch, 2 * ch, 3, 2, 1, false));
      net->push_back(norm(2 * ch));
      net->push_back(nn::ReLU());
    }
    for (int i = 0; i < c.residualBlocks; ++i) net->push_back(ResidualBlock(ch));
    for (int i = 0; i < c.downsampling; ++i, ch /= 2) {
      net->push_back(nn::ConvTranspose2d(nn::ConvTranspose2dOptions(ch, ch / 2, 3).stride(2).padding(1).output_padding(1)));
      net->push_back(norm(ch / 2));
      net->push_back(nn::ReLU());
    }
    net->push_back(conv(ch, 3, 7, 1, 3, true));
    net->push_back(nn::Tanh());
    register_module("net", net);
  }
  torch::Tensor forward(const torch::Tensor& x) { return net->forward(x); }
};
TORCH_MODULE(Generator);

// A PatchGAN (pix2pixHD's NLayerDiscriminator, 3 strided layers): returns
// every layer's output, the last being the patch predictions.
struct PatchDiscriminatorImpl : nn::Module {
  std::vector<nn::Sequential> layers;
  PatchDiscriminatorImpl(int in, int width) {
    auto lrelu = [] { return nn::LeakyReLU(nn::LeakyReLUOptions().negative_slope(0.2)); };
    auto c4 = [](int a, int b, int stride) { return nn::Conv2d(nn::Conv2dOptions(a, b, 4).stride(stride).padding(2)); };
    int ch = width;
    add(nn::Sequential(c4(in, ch, 2), lrelu()));
    for (int i = 0; i < 2; ++i, ch *= 2) add(nn::Sequential(c4(ch, 2 * ch, 2), norm(2 * ch), lrelu()));
    add(nn::Sequential(c4(ch, 2 * ch, 1), norm(2 * ch), lrelu()));
    add(nn::Sequential(c4(2 * ch, 1, 1)));
  }
  void add(nn::Sequential s) { layers.push_back(register_module("layer" + std::to_string(layers.size()), s)); }
  std::vector<torch::Tensor> forward(torch::Tensor x) {
    std::vector<torch::Tensor> out;
    for (auto& l : layers) out.push_back(x = l->forward(x));
    return out;
  }
};
TORCH_MODULE(PatchDiscriminator);

// PatchGANs at full resolution and at successive halvings.
struct MultiscaleDiscriminatorImpl : nn::Module {
  std::vector<PatchDiscriminator> scales;
  MultiscaleDiscriminatorImpl(int in, int width, int count) {
    for (int i = 0; i < count; ++i) {
      scales.push_back(register_module("scale" + std::to_string(i), PatchDiscriminator(in, width)));
    }
  }
  std::vector<std::vector<torch::Tensor>> forward(torch::Tensor x) {
    std::vector<std::vector<torch::Tensor>> out;
    for (size_t i = 0; i < scales.size(); ++i) {
      if (i > 0) x = F::avg_pool2d(x, F::AvgPool2dFuncOptions(3).stride(2).padding(1).count_include_pad(false));
      out.push_back(scales[i]->forward(x));
    }
    return out;
  }
};
TORCH_MODULE(MultiscaleDiscriminator);

// Adds the LSGAN loss of every scale's patch predictions against `target` to `loss`.
void lsgan(const std::vector<std::vector<torch::Tensor>>& outputs, float target, torch::Tensor& loss) {
  for (const auto& scale : outputs) loss = loss + F::mse_loss(scale.back(), torch::full_like(scale.back(), target));
}

// pix2pixHD's feature matching: L1 between the discriminators' features of
// the fake and of the real pair, every layer but the last, averaged.
torch::Tensor featureMatching(const std::vector<std::vector<torch::Tensor>>& fake,
                              const std::vector<std::vector<torch::Tensor>>& real) {
  torch::Tensor loss = torch::zeros({});
  for (size_t s = 0; s < fake.size(); ++s) {
    const size_t layers = fake[s].size() - 1;
    for (size_t l = 0; l < layers; ++l) {
      loss = loss + F::l1_loss(fake[s][l], real[s][l].detach()) / double(layers * fake.size());
    }
  }
  return loss;
}

// RGB8 rows -> [3, H, W] in [-1, 1] and back.
torch::Tensor toTensor(const uint8_t* rgb, int w, int h) {
  return torch::from_blob(const_cast<uint8_t*>(rgb), {h, w, 3}, torch::kUInt8)
      .permute({2, 0, 1})
      .to(torch::kFloat32)
      .div(127.5)
      .sub(1.0);
}

void toRgb8(const torch::Tensor& chw, std::vector<uint8_t>& out) {
  const torch::Tensor t =
      chw.detach().add(1.0).mul(127.5).round().clamp(0, 255).to(torch::kUInt8).permute({1, 2, 0}).contiguous();
  out.assign(t.data_ptr<uint8_t>(), t.data_ptr<uint8_t>() + t.numel());
}

json configJson(const Vid2VidConfig& c) {
  return {{"width", c.width}, {"downsampling", c.downsampling}, {"residual_blocks", c.residualBlocks},
          {"temporal", c.temporal}};
}

void checkConfig(const Vid2VidConfig& c) {
  if (c.width < 1 || c.width > 256) fail("vid2vid: width {}: expected 1 to 256 channels", c.width);
  if (c.downsampling < 0 || c.downsampling > 6) fail("vid2vid: downsampling {}: expected 0 to 6", c.downsampling);
  if (c.residualBlocks < 0 || c.residualBlocks > 64) fail("vid2vid: residual blocks {}: expected 0 to 64", c.residualBlocks);
}

}  // namespace

// --- training ------------------------------------------------------------------

namespace {

// One iteration's rows: per frame of the rollout, [rows, 3, H, W] renderings
// and real frames and [rows, 1, H, W] L1 weights (1, more in the mouth's box).
struct Vid2VidBatch {
  std::vector<torch::Tensor> render, real, weight;
  torch::Tensor weightMean;  // over the whole batch, every process's rows
};

// The batch of iteration `it` comes from (seed, iteration) only: a resumed
// run sees what an uninterrupted one would, and every process draws the
// whole batch's samples alike but makes images of its rows [first, end)
// only. The weights, cheap, are made for every row: the L1 term divides by
// the whole batch's mean weight, computed as one process computes it (so
// one process's bytes stay what they were before there were several).
Vid2VidBatch drawBatch(const Vid2VidTrainOptions& o, const Vid2VidData& data,
                       const std::vector<std::pair<size_t, size_t>>& samples, size_t span, int it, size_t first,
                       size_t end) {
  const int w = data.width, h = data.height;
  Random random(o.seed, "vid2vid iteration " + std::to_string(it));
  std::vector<std::vector<torch::Tensor>> rs(span), ys(span), ws(span);  // [frame][row]
  const size_t bytes = size_t(w) * size_t(h) * 3;
  for (size_t b = 0; b < size_t(o.batch); ++b) {
    const auto [run, t] = samples[random.below(samples.size())];
    const Vid2VidRun& seq = data.runs[run];
    for (size_t j = 0; j < span; ++j) {
      const size_t k = t + 1 - span + j;
      torch::Tensor weight = torch::ones({1, h, w});
      const auto& m = seq.mouth[k];
      if (m[2] > m[0] && m[3] > m[1]) weight.slice(1, m[1], m[3]).slice(2, m[0], m[2]).fill_(1.0 + o.mouthWeight);
      ws[j].push_back(weight);
      if (b < first || b >= end) continue;
      rs[j].push_back(toTensor(&seq.renders[k * bytes], w, h));
      ys[j].push_back(toTensor(&seq.targets[k * bytes], w, h));
    }
  }
  Vid2VidBatch batch;
  std::vector<torch::Tensor> all(span);
  for (size_t j = 0; j < span; ++j) {
    batch.render.push_back(torch::stack(rs[j]));
    batch.real.push_back(torch::stack(ys[j]));
    all[j] = torch::stack(ws[j]);
    batch.weight.push_back(all[j].slice(0, int64_t(first), int64_t(end)));
  }
  batch.weightMean = torch::cat(all).mean();
  return batch;
}

}  // namespace

void trainVid2Vid(const Vid2VidTrainOptions& o, const Vid2VidData& data,
                  const std::function<void(const Vid2VidProgress&)>& progress,
                  const std::function<void(int, const std::vector<uint8_t>&, int, int)>& sample, int sampleEvery) {
  checkConfig(o.config);
  const int w = data.width, h = data.height, multiple = 1 << o.config.downsampling;
  if (w % multiple || h % multiple) {
    fail("vid2vid: frames of {}x{} cannot go through {} downsamplings: the size must be a multiple of {}", w, h,
         o.config.downsampling, multiple);
  }
  // Checked before meeting the others, so that every process stops at once.
  if (o.batch < o.parallel.world) {
    failUsage("vid2vid: a batch of {} frame pairs cannot be shared by {} processes: each needs at least one", o.batch,
              o.parallel.world);
  }
  // A sample is `span` consecutive frames ending at t. The temporal generator
  // rolls out three: the first as a sequence's first frame, the next two
  // from the frames it made, as at inference (one step from a first frame
  // only would never show it its own later outputs).
  const bool temporal = o.config.temporal;
  const size_t span = temporal ? 3 : 2;
  std::vector<std::pair<size_t, size_t>> samples;  // (run, last frame t)
  for (size_t r = 0; r < data.runs.size(); ++r) {
    for (size_t t = span - 1; t < data.runs[r].frames(); ++t) samples.push_back({r, t});
  }
  if (samples.empty()) fail("vid2vid: no training samples (runs of at least {} frames are needed)", span);
  torchutil::setThreads(o.threads);
  torch::manual_seed(o.seed);
  Generator g(o.config);
  MultiscaleDiscriminator dImage(6, 16, o.discriminatorScales), dTemporal(12, 16, 1);
  // Data parallel: every process starts from rank 0's weights and takes its
  // share of each batch; the gradients are summed before every step.
  DataParallel parallel(o.parallel);
  parallel.broadcastParameters(*g), parallel.broadcastParameters(*dImage), parallel.broadcastParameters(*dTemporal);
  const auto adam = torch::optim::AdamOptions(o.learningRate).betas({0.5, 0.999});
  torch::optim::Adam optG(g->parameters(), adam), optDImage(dImage->parameters(), adam),
      optDTemporal(dTemporal->parameters(), adam);
  torchutil::Checkpoint ckpt;
  ckpt.modules = {{"g", g.get()}, {"d_image", dImage.get()}, {"d_temporal", dTemporal.get()}};
  ckpt.optimizers = {{"opt_g", &optG}, {"opt_d_image", &optDImage}, {"opt_d_temporal", &optDTemporal}};
  const std::string ckptPath = o.output + ".ckpt";
  Vid2VidProgress p;
  p.iterations = o.iterations;
  p.world = parallel.world();
  p.resumed = ckpt.load(ckptPath);
  if (parallel.world() > 1) {
    // Every process resumes from rank 0's checkpoint: one that found another
    // (or none) would step out of time with the others and hang them.
    double at[2] = {double(ckpt.epoch), double(ckpt.epoch) * double(ckpt.epoch)};
    parallel.sum(at, 2);
    if (at[0] * at[0] != at[1] * double(parallel.world())) {
      fail("{}: the {} processes found different checkpoints (this one would start at iteration {}): every "
           "process must see rank 0's",
           ckptPath, parallel.world(), ckpt.epoch);
    }
  }
  g->train(), dImage->train(), dTemporal->train();
  const auto [first, end] = parallel.share(size_t(o.batch));
  // Each mean-type loss, over this process's rows, weighted by its share:
  // the summed gradients are the whole batch's.
  const double share = double(end - first) / double(o.batch);

  for (int it = ckpt.epoch; it < o.iterations; ++it) {
    const Vid2VidBatch batch = drawBatch(o, data, samples, span, it, first, end);
    const std::vector<torch::Tensor>& render = batch.render;
    const std::vector<torch::Tensor>& real = batch.real;
    std::vector<torch::Tensor> fake(span);
    for (size_t j = 0; j < span; ++j) {
      if (!temporal) {
        fake[j] = g->forward(render[j]);
      } else if (j == 0) {
        const torch::Tensor none = torch::zeros_like(render[0]);
        fake[0] = g->forward(torch::cat({render[0], none, none}, 1));  // a sequence's first frame
      } else {
        fake[j] = g->forward(torch::cat({render[j], render[j - 1], fake[j - 1]}, 1));
      }
    }
    // Every frame is a pair for the image discriminators; consecutive frames for the temporal one.
    const torch::Tensor renders = torch::cat(render), reals = torch::cat(real), fakes = torch::cat(fake),
                        weights = torch::cat(batch.weight);
    torch::Tensor realSeq, fakeSeq;  // the temporal discriminator's inputs (the temporal model only)
    if (temporal) {
      std::vector<torch::Tensor> realSeqs, fakeSeqs;
      for (size_t j = 1; j < span; ++j) {
        realSeqs.push_back(torch::cat({render[j - 1], render[j], real[j - 1], real[j]}, 1));
        fakeSeqs.push_back(torch::cat({render[j - 1], render[j], fake[j - 1], fake[j]}, 1));
      }
      realSeq = torch::cat(realSeqs), fakeSeq = torch::cat(fakeSeqs);
    }

    // Discriminators.
    optDImage.zero_grad(), optDTemporal.zero_grad();
    torch::Tensor lossD = torch::zeros({});
    lsgan(dImage->forward(torch::cat({renders, reals}, 1)), 1.0f, lossD);
    lsgan(dImage->forward(torch::cat({renders, fakes.detach()}, 1)), 0.0f, lossD);
    if (temporal) {
      lsgan(dTemporal->forward(realSeq), 1.0f, lossD);
      lsgan(dTemporal->forward(fakeSeq.detach()), 0.0f, lossD);
    }
    lossD = lossD * (0.5 * share);
    lossD.backward();
    parallel.sumGradients(*dImage);
    if (temporal) parallel.sumGradients(*dTemporal);  // the per-frame model leaves it without gradients
    optDImage.step(), optDTemporal.step();

    // Generator: fool them, match their features, stay close to the frame
    // (more so at the mouth) and, with temporal smoothing, change from frame
    // to frame as the video does.
    optG.zero_grad();
    torch::Tensor lossG = torch::zeros({});
    const auto realFeatures = [&] {
      torch::NoGradGuard noGrad;
      return dImage->forward(torch::cat({renders, reals}, 1));
    }();
    const auto fakeFeatures = dImage->forward(torch::cat({renders, fakes}, 1));
    lsgan(fakeFeatures, 1.0f, lossG);
    torch::Tensor fm = featureMatching(fakeFeatures, realFeatures);
    if (temporal) {
      const auto realTemporal = [&] {
        torch::NoGradGuard noGrad;
        return dTemporal->forward(realSeq);
      }();
      const auto fakeTemporal = dTemporal->forward(fakeSeq);
      lsgan(fakeTemporal, 1.0f, lossG);
      fm = fm + featureMatching(fakeTemporal, realTemporal);
      torch::Tensor change = torch::zeros({});
      for (size_t j = 1; j < span; ++j) {
        change = change + ((fake[j] - fake[j - 1]) - (real[j] - real[j - 1])).abs().mean() / double(span - 1);
      }
      lossG = lossG + o.temporalL1 * change;
    }
    // The weighted mean over the whole batch, sum(|d| w) / sum(w): this
    // process's rows' part of it.
    const torch::Tensor l1 = ((fakes - reals).abs() * weights).mean() * share / batch.weightMean;
    lossG = share * (lossG + o.featureMatching * fm) + o.l1 * l1;
    lossG.backward();
    parallel.sumGradients(*g);
    optG.step();

    p.iteration = it + 1;
    double losses[3] = {lossG.item<double>(), lossD.item<double>(), l1.item<double>()};
    parallel.sum(losses, 3);  // the whole batch's
    p.generatorLoss = losses[0], p.discriminatorLoss = losses[1], p.l1 = losses[2];
    p.communicationSeconds = parallel.communicationSeconds();
    // The strip shows the batch's first row, rank 0's.
    if (parallel.leader() && sample && sampleEvery > 0 && p.iteration % sampleEvery == 0) {
      std::vector<uint8_t> a, b, c, strip(size_t(w) * 3 * size_t(h) * 3);
      toRgb8(render.back()[0], a), toRgb8(fake.back()[0], b), toRgb8(real.back()[0], c);
      for (int y = 0; y < h; ++y) {
        for (int k = 0; k < 3; ++k) {
          const std::vector<uint8_t>& src = k == 0 ? a : k == 1 ? b : c;
          std::copy_n(&src[size_t(y) * size_t(w) * 3], size_t(w) * 3, &strip[(size_t(y) * 3 + size_t(k)) * size_t(w) * 3]);
        }
      }
      sample(p.iteration, strip, 3 * w, h);
    }
    if (p.iteration % o.checkpointEvery == 0 && p.iteration < o.iterations) {
      ckpt.epoch = p.iteration;
      if (parallel.leader()) ckpt.save(ckptPath);
    }
    if (progress) progress(p);
  }

  json j = {{"version", kVersion}, {"kind", "vid2vid"}, {"config", configJson(o.config)},
            {"trained", {{"width", w}, {"height", h}, {"iterations", o.iterations}, {"speaker", o.speaker},
                         {"dataset", o.dataset}}},
            {"created_by", "posetalk " POSETALK_VERSION}};
  if (!parallel.leader()) return;  // rank 0 writes the model
  torchutil::writeModelFile(o.output, kMagic, j, *g);
  std::error_code ec;
  std::filesystem::remove(ckptPath, ec);
}

// --- inference -------------------------------------------------------------------

struct Vid2VidGenerator::Impl {
  std::string path;
  Vid2VidModelInfo info;
  Generator native{nullptr};
  torch::jit::Module script;
  torch::Tensor previousRender, previousOutput;  // [1, 3, H, W]

  torch::Tensor run(const torch::Tensor& render) {
    // Inference on one thread: the same bytes whatever --threads says. Set
    // here, not once at load: OpenMP's thread count belongs to the calling
    // thread, and synth's frames may come through another thread than the
    // one that loaded the model (set once, --threads 1 and 2 differed).
    if (at::get_num_threads() != 1) at::set_num_threads(1);  // a call costs even without a change
    if (!previousRender.defined() || previousRender.sizes() != render.sizes()) {
      previousRender = torch::zeros_like(render), previousOutput = torch::zeros_like(render);
    }
    torch::Tensor out;
    if (info.torchScript) {
      const c10::IValue v = script.forward({render, previousRender, previousOutput});
      if (!v.isTensor()) fail("{}: the TorchScript module's forward returned no tensor", path);
      out = v.toTensor();
    } else {
      out = native->forward(info.config.temporal ? torch::cat({render, previousRender, previousOutput}, 1) : render);
    }
    if (out.dim() != 4 || out.size(0) != 1 || out.size(1) != 3 || out.size(2) != render.size(2) ||
        out.size(3) != render.size(3)) {
      fail("{}: made a {} tensor from a [1, 3, {}, {}] frame; expected the same shape", path,
           c10::str(out.sizes()), render.size(2), render.size(3));
    }
    previousRender = render, previousOutput = out.to(torch::kFloat32).clamp(-1, 1);
    return previousOutput;
  }
};

Vid2VidGenerator::Vid2VidGenerator(const std::string& path) : impl_(std::make_unique<Impl>()) {
  Impl& d = *impl_;
  d.path = path;
  requireRegularFile(path, "vid2vid model");
  std::string first;
  {
    std::ifstream f(path, std::ios::binary);
    std::getline(f, first);
  }
  if (first == kMagic) {
    auto [j, weights] = torchutil::readModelFile(path, kMagic, "vid2vid model");
    try {
      JsonReader r(path, j);
      torchutil::checkVersion(r, path, "vid2vid model", kVersion);
      JsonReader c = r.object("config");
      d.info.config.width = c.integer("width", 1, 256);
      d.info.config.downsampling = c.integer("downsampling", 0, 6);
      d.info.config.residualBlocks = c.integer("residual_blocks", 0, 64);
      d.info.config.temporal = c.boolean("temporal");
      JsonReader t = r.object("trained");
      d.info.trainedWidth = t.integer("width", 1, 1 << 16);
      d.info.trainedHeight = t.integer("height", 1, 1 << 16);
      d.info.iterations = t.integer("iterations", 0, 1 << 30);
      d.info.speaker = t.string("speaker");
      d.info.dataset = t.string("dataset");
      d.info.createdBy = r.string("created_by");
    } catch (const Error& e) {
      fail("{}: damaged vid2vid model: {}", path, e.what());
    }
    d.native = Generator(d.info.config);
    torchutil::loadWeights(*d.native, weights, path, "vid2vid model");
    d.native->eval();
  } else if (first.rfind("POSETALK-", 0) == 0) {
    fail("{}: a {} file, not a vid2vid model", path, first);
  } else {
    try {
      d.script = torch::jit::load(path);
    } catch (const std::exception&) {
      fail("{}: neither a posetalk vid2vid model nor a TorchScript module", path);
    }
    d.script.eval();
    d.info.torchScript = true;
  }
}

Vid2VidGenerator::~Vid2VidGenerator() = default;

const Vid2VidModelInfo& Vid2VidGenerator::info() const { return impl_->info; }

void Vid2VidGenerator::check(int width, int height) {
  const int multiple = impl_->info.torchScript ? 1 : 1 << impl_->info.config.downsampling;
  if (width % multiple || height % multiple) {
    fail("{}: makes frames whose size is a multiple of {}; {}x{} is not", impl_->path, multiple, width, height);
  }
  torch::NoGradGuard noGrad;
  try {
    impl_->run(torch::zeros({1, 3, height, width}));
  } catch (const c10::Error& e) {
    fail("{}: cannot make a {}x{} frame: {}", impl_->path, width, height, firstLine(e.what_without_backtrace()));
  }
  reset();
}

void Vid2VidGenerator::next(const uint8_t* render, int width, int height, std::vector<uint8_t>& out) {
  torch::NoGradGuard noGrad;
  try {
    toRgb8(impl_->run(toTensor(render, width, height).unsqueeze(0))[0], out);
  } catch (const c10::Error& e) {
    fail("{}: {}", impl_->path, firstLine(e.what_without_backtrace()));
  }
}

void Vid2VidGenerator::reset() { impl_->previousRender = torch::Tensor(), impl_->previousOutput = torch::Tensor(); }

}  // namespace posetalk
