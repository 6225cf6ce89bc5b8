// The networks, training and inference of vid2vid.h: the only translation
// unit of vid2vid/ that includes LibTorch.
#include "vid2vid/vid2vid.h"

#include <oneapi/dnnl/dnnl.hpp>
#include <torch/script.h>
#include <torch/torch.h>

#include <cmath>
#include <condition_variable>
#include <exception>
#include <filesystem>
#include <fstream>
#include <mutex>
#include <thread>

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

// --- fast inference ----------------------------------------------------------------

namespace {

// The native generator's forward for one frame, scheduled by hand: the same
// layers and weights as GeneratorImpl::forward, within float rounding (the
// images within a level of 8 bits; tests/vid2vid_test.cpp compares them), at
// about half the time (bench/bench_vid2vid.cpp). What it saves, measured at
// 256x256 on one thread:
//   - every buffer is allocated once per frame size; the input is converted
//     from RGB8 straight into the first convolution's padded buffer, and the
//     output from the last convolution's straight to RGB8;
//   - reflection padding (ATen's costs a pass as long as an instance norm)
//     is a row copy into a padded buffer, made by the pass that normalizes;
//   - instance norm, ReLU and the residual sums are one pass per channel;
//   - each transposed convolution (stride 2) is the equivalent convolution
//     with 2x2 kernels making the four output phases as channels (oneDNN's
//     fast path; LibTorch's transposed convolution is slower, and its bytes
//     depend on the thread count);
//   - the last 7x7 convolution to 3 channels (oneDNN is slow with so few
//     outputs) runs on its input rearranged in 4x4 blocks ("space to
//     depth"): a 3x3 convolution from 16x the channels to 48 outputs, the
//     4x4 pixels of each of the 3 output channels, the same products;
//   - every convolution is a oneDNN primitive made once (DnnlConv), and the
//     residual blocks' 3x3 convolutions and that last one run its Winograd
//     kernel where the CPU has one (about half the time, within 1e-6), the
//     direct one elsewhere: the bytes are the same for any thread count,
//     but may differ between CPUs of other kinds.
// One of the generator's convolutions as a oneDNN primitive made once:
// its weights reordered once into the kernel's layout (ATen's conv2d does
// it on every call), its input and output plain [1, C, H, W] buffers the
// caller owns, reordered to and from the kernel's blocked layouts. A 3x3,
// stride-1 convolution with 16k channels in and out (the residual blocks',
// and the last one over 4x4 blocks) takes oneDNN's Winograd kernel where
// the CPU has one (AVX-512 here): about half the direct kernel's time (0.83
// vs 1.57 ms at 64 channels, 64x64, reorders included), within 1e-6 of its
// values. Elsewhere, or for other shapes, the direct kernel (brgconv). If
// oneDNN makes neither, ok() is false and at::conv2d runs instead. One
// instance runs on one thread at a time (its own stream and scratchpad).
class DnnlConv {
 public:
  // weight [O, C, k, k], bias [O]; the input is [1, C, inH, inW], the
  // output [1, O, h, w], as at::conv2d with `stride` and zero padding `pad`
  // makes it (the padding after the frame is what that leaves over). The
  // input's planes may be taller than the rows it reads (`planeRows`): then
  // it is a slice of rows of a bigger tensor.
  DnnlConv(const torch::Tensor& weight, const torch::Tensor& bias, int64_t inH, int64_t inW, int64_t h, int64_t w,
           int64_t stride = 1, int64_t pad = 0, int64_t planeRows = 0) {
    using namespace dnnl;
    const int64_t out = weight.size(0), in = weight.size(1), k = weight.size(2);
    const int64_t padBottom = (h - 1) * stride + k - inH - pad, padRight = (w - 1) * stride + k - inW - pad;
    const bool winograd = k == 3 && stride == 1 && pad == 0 && out % 16 == 0 && in % 16 == 0;
    try {
      static engine cpu(engine::kind::cpu, 0);
      engine_ = cpu;
      stream_ = stream(engine_);
      const memory::dims src{1, in, inH, inW}, wei{out, in, k, k}, bia{out}, dst{1, out, h, w};
      const auto f32 = memory::data_type::f32;
      const auto any = memory::format_tag::any;
      primitive_attr attr;
      attr.set_scratchpad_mode(scratchpad_mode::user);
      auto make = [&](algorithm a) {
        const convolution_forward::desc d(prop_kind::forward_inference, a, memory::desc(src, f32, any),
                                          memory::desc(wei, f32, any), memory::desc(bia, f32, memory::format_tag::x),
                                          memory::desc(dst, f32, any), {stride, stride}, {pad, pad},
                                          {padBottom, padRight});
        return convolution_forward::primitive_desc(d, attr, engine_);
      };
      convolution_forward::primitive_desc pd;
      try {
        pd = make(winograd ? algorithm::convolution_winograd : algorithm::convolution_direct);
      } catch (const dnnl::error&) {
        if (!winograd) throw;
        pd = make(algorithm::convolution_direct);  // no Winograd kernel for this CPU
      }
      conv_ = convolution_forward(pd);
      const int64_t rows = planeRows > 0 ? planeRows : inH;
      plainSrc_ = memory(memory::desc(src, f32, memory::dims{in * rows * inW, rows * inW, inW, 1}), engine_, nullptr);
      plainDst_ = memory({dst, f32, memory::format_tag::nchw}, engine_, nullptr);
      src_ = memory(pd.src_desc(), engine_);
      dst_ = memory(pd.dst_desc(), engine_);
      scratch_ = memory(pd.scratchpad_desc(), engine_);
      weightsHeld_ = weight.contiguous();
      biasHeld_ = bias.contiguous();
      memory plainWeights({wei, f32, memory::format_tag::oihw}, engine_, weightsHeld_.data_ptr<float>());
      weights_ = memory(pd.weights_desc(), engine_);
      reorder(plainWeights, weights_).execute(stream_, plainWeights, weights_);
      bias_ = memory({bia, f32, memory::format_tag::x}, engine_, biasHeld_.data_ptr<float>());
      toBlocked_ = reorder(plainSrc_, src_);
      fromBlocked_ = reorder(dst_, plainDst_);
      stream_.wait();
      ok_ = true;
    } catch (const dnnl::error&) {
      ok_ = false;
    }
  }
  bool ok() const { return ok_; }
  // `in` (its first element where the convolution reads from) and `out`
  // [1, O, h, w], contiguous.
  void run(const float* in, const torch::Tensor& out) {
    plainSrc_.set_data_handle(const_cast<float*>(in));
    plainDst_.set_data_handle(out.data_ptr<float>());
    toBlocked_.execute(stream_, plainSrc_, src_);
    conv_.execute(stream_, {{DNNL_ARG_SRC, src_}, {DNNL_ARG_WEIGHTS, weights_}, {DNNL_ARG_BIAS, bias_},
                            {DNNL_ARG_DST, dst_}, {DNNL_ARG_SCRATCHPAD, scratch_}});
    fromBlocked_.execute(stream_, dst_, plainDst_);
    stream_.wait();
  }

 private:
  bool ok_ = false;
  dnnl::engine engine_;
  dnnl::stream stream_;
  dnnl::convolution_forward conv_;
  dnnl::reorder toBlocked_, fromBlocked_;
  dnnl::memory plainSrc_, plainDst_, src_, dst_, weights_, bias_, scratch_;
  torch::Tensor weightsHeld_, biasHeld_;
};

// Two threads, and the same bytes for one or two: every layer is cut in two
// halves -- of its output channels, or of its rows for the first and last
// convolutions (few outputs) -- each half a convolution of its own
// (oneDNN's, through at::conv2d, on one thread) followed by its channels'
// normalization pass. The halves are the
// same computations whichever thread runs them, and on one thread they run
// one after the other. (oneDNN's own threads may not give the same bytes:
// at 64x64 two of them differed from one.)
class FastGenerator {
 public:
  // Whether the configuration and frame size fit this schedule.
  static bool fits(const Vid2VidConfig& c, int width, int height) {
    return c.downsampling >= 1 && width % 4 == 0 && height % 4 == 0 && width % (1 << c.downsampling) == 0 &&
           height % (1 << c.downsampling) == 0 && (width >> c.downsampling) >= 2 && (height >> c.downsampling) >= 2;
  }

  // `threads` 2 or more (0: all cores) runs the halves on two threads.
  FastGenerator(GeneratorImpl& g, const Vid2VidConfig& c, int width, int height, int threads)
      : config_(c), width_(width), height_(height) {
    torch::NoGradGuard noGrad;
    std::vector<std::shared_ptr<nn::Module>> layers = g.net->children();
    size_t k = 0;
    auto convAt = [&](std::shared_ptr<nn::Module> m) -> Conv {
      auto* conv = m->as<nn::Conv2dImpl>();
      if (!conv) fail("vid2vid: unexpected generator layer {}", m->name());
      return {conv->weight.detach().contiguous(), conv->bias.detach().contiguous()};
    };
    first_ = convAt(layers[k]), k += 3;
    for (int i = 0; i < c.downsampling; ++i) down_.push_back(halves(convAt(layers[k]))), k += 3;
    for (int i = 0; i < c.residualBlocks; ++i, ++k) {
      auto* block = layers[k]->as<ResidualBlockImpl>();
      if (!block) fail("vid2vid: unexpected generator layer {}", layers[k]->name());
      const auto body = block->body->children();
      residual_.push_back({halves(convAt(body[0])), halves(convAt(body[3]))});
    }
    for (int i = 0; i < c.downsampling; ++i, k += 3) {
      auto* t = layers[k]->as<nn::ConvTranspose2dImpl>();
      if (!t) fail("vid2vid: unexpected generator layer {}", layers[k]->name());
      up_.push_back(halves(phaseConvolution(t->weight.detach(), t->bias.detach())));
    }
    last_ = blockConvolution(convAt(layers[k]));

    // The buffers: [1, C, H, W] tensors, written in place frame after frame.
    const int64_t inputs = c.temporal ? 9 : 3, w0 = c.width;
    input_ = torch::zeros({1, inputs, height + 6, width + 6});
    int64_t ch = w0, h = height, w = width;
    for (int i = 0; i < c.downsampling; ++i) {
      downInput_.push_back(torch::empty({1, ch, h, w}));  // zero padding: the convolution's own
      ch *= 2, h /= 2, w /= 2;
    }
    stream_ = torch::empty({1, ch, h, w});
    if (c.residualBlocks > 0) {
      paddedStream_ = torch::empty({1, ch, h + 2, w + 2});
      paddedInner_ = torch::empty({1, ch, h + 2, w + 2});
    }
    for (int i = 0; i < c.downsampling; ++i) {
      upInput_.push_back(torch::zeros({1, ch, h + 1, w + 1}));  // a zero row and column after the frame
      ch /= 2, h *= 2, w *= 2;
    }
    lastInput_ = torch::zeros({1, ch * 16, (height + 8) / 4, (width + 8) / 4});
    // Every convolution's halves as oneDNN primitives, made once (DnnlConv).
    {
      auto plan = [](const Conv& conv, int64_t inRows, int64_t inCols, int64_t rows, int64_t cols, int64_t stride = 1,
                     int64_t pad = 0, int64_t planeRows = 0) {
        Step st;
        st.dnnl = std::make_unique<DnnlConv>(conv.weight, conv.bias, inRows, inCols, rows, cols, stride, pad, planeRows);
        if (st.dnnl->ok()) {
          st.out = torch::empty({1, conv.weight.size(0), rows, cols});
        } else {
          st.dnnl.reset();
        }
        return st;
      };
      const int64_t H = height, W = width;
      for (size_t half = 0; half < 2; ++half) firstSteps_[half] = plan(first_, H / 2 + 6, W + 6, H / 2, W, 1, 0, H + 6);
      int64_t dh = H, dw = W;
      for (const Halves& d : down_) {
        downSteps_.push_back({plan(d[0], dh, dw, dh / 2, dw / 2, 2, 1), plan(d[1], dh, dw, dh / 2, dw / 2, 2, 1)});
        dh /= 2, dw /= 2;
      }
      for (const auto& [one, two] : residual_) {
        auto step = [&](const Conv& conv) { return plan(conv, dh + 2, dw + 2, dh, dw); };
        residualSteps_.push_back({step(one[0]), step(one[1]), step(two[0]), step(two[1])});
      }
      for (const Halves& u : up_) {
        upSteps_.push_back({plan(u[0], dh + 1, dw + 1, dh, dw), plan(u[1], dh + 1, dw + 1, dh, dw)});
        dh *= 2, dw *= 2;
      }
      // The last convolution, in its two halves of block rows (see next()).
      const int64_t blockRows = H / 4, blockCols = W / 4, split = blockRows % 2 ? blockRows : blockRows / 2;
      for (int64_t half = 0; half < 2; ++half) {
        const int64_t from = half * split, to = std::min(blockRows, from + split);
        if (from < to) {
          lastSteps_[size_t(half)] = plan(last_, to - from + 2, blockCols + 2, to - from, blockCols, 1, 0, lastInput_.size(2));
        }
      }
    }
    for (int64_t px = 0; px < width + 6; ++px) columns_.push_back(reflect(px - 3, width));
    output_ = torch::empty({3, int64_t(height) * width});
    const int n = threads > 0 ? threads : int(std::thread::hardware_concurrency());
    if (n >= 2) worker_ = std::thread([this] { work(); });
  }

  ~FastGenerator() {
    if (!worker_.joinable()) return;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      quit_ = true;
    }
    wake_.notify_all();
    worker_.join();
  }
  FastGenerator(const FastGenerator&) = delete;
  FastGenerator& operator=(const FastGenerator&) = delete;

  int width() const { return width_; }
  int height() const { return height_; }

  // A new sequence: the previous rendering and frame are zeros.
  void reset() {
    if (config_.temporal) input_.slice(1, 3, 9).zero_();
  }

  void next(const uint8_t* rgb, std::vector<uint8_t>& out) {
    torch::NoGradGuard noGrad;
    const int64_t H = height_, W = width_, plane = (H + 6) * (W + 6);
    float* in = input_.data_ptr<float>();
    // The previous rendering moves to channels 3-5 (6-8 hold the previous frame).
    if (config_.temporal) std::copy_n(in, 3 * plane, in + 3 * plane);
    {
      std::vector<float>& dense = scratch(size_t(H * W));
      for (int c = 0; c < 3; ++c) {
        for (int64_t i = 0; i < H * W; ++i) dense[size_t(i)] = float(rgb[3 * i + c]) / 127.5f - 1.0f;
        reflectPad(dense.data(), H, W, 3, in + c * plane);
      }
    }
    // 7x7, then the strided 3x3 convolutions; each normalized (+ ReLU) into
    // the next one's input. Each step below runs its two halves (h = 0, 1),
    // on two threads or one after the other.
    // The 7x7 convolution in two halves of its rows.
    torch::Tensor x[2];
    both([&](int h) { x[h] = apply(firstSteps_[size_t(h)], input_.slice(2, h * H / 2, (h + 1) * H / 2 + 6), first_); });
    const int64_t c0 = x[0].size(1) / 2;
    both([&](int h) { normalizeHalves(x, h * c0, (h + 1) * c0, downInput_[0]); });
    const bool blocks = !residual_.empty();
    for (size_t i = 0; i < down_.size(); ++i) {
      both([&](int h) {
        const torch::Tensor y = apply(downSteps_[i][size_t(h)], downInput_[i], down_[i][size_t(h)], 2, 1);
        const int64_t n = y.size(1), offset = h * n;
        if (i + 1 < down_.size()) {
          normalize(y, 0, n, offset, true, downInput_[i + 1]);
        } else {  // the residual blocks' stream, and its reflection-padded copy
          normalize(y, 0, n, offset, true, stream_, blocks ? &paddedStream_ : nullptr, blocks ? nullptr : &upInput_[0]);
        }
      });
    }
    for (size_t b = 0; b < residual_.size(); ++b) {
      both([&](int h) {
        const torch::Tensor t = apply(residualSteps_[b][size_t(h)], paddedStream_, residual_[b].first[size_t(h)]);
        normalize(t, 0, t.size(1), h * t.size(1), true, torch::Tensor(), &paddedInner_);
      });
      const bool last = b + 1 == residual_.size();
      both([&](int h) {
        const torch::Tensor t = apply(residualSteps_[b][size_t(2 + h)], paddedInner_, residual_[b].second[size_t(h)]);
        addNormalized(t, h * t.size(1), stream_, last ? nullptr : &paddedStream_, last ? &upInput_[0] : nullptr);
      });
    }
    // Upsampling: the four phases as channels, normalized together.
    for (size_t i = 0; i < up_.size(); ++i) {
      both([&](int h) {
        const torch::Tensor y = apply(upSteps_[i][size_t(h)], upInput_[i], up_[i][size_t(h)]);
        interleavePhases(y, h * y.size(1) / 4, i + 1 < up_.size() ? &upInput_[i + 1] : nullptr);
      });
    }
    // The last convolution (the top and bottom halves of its block rows, if
    // it has an even number), its 4x4 blocks back to pixels, tanh.
    const int64_t bh = H / 4, bw = W / 4, split = bh % 2 ? bh : bh / 2;
    float* o = output_.data_ptr<float>();
    both([&](int h) {
      const int64_t from = h * split, to = std::min(bh, from + split);
      if (from >= to) return;
      torch::Tensor y = apply(lastSteps_[size_t(h)], lastInput_.slice(2, from, to + 2), last_);
      y.tanh_();
      const float* yp = y.data_ptr<float>();
      const int64_t rows = to - from;
      for (int c = 0; c < 3; ++c) {
        for (int64_t r = 4 * from; r < 4 * to; ++r) {
          for (int64_t x0 = 0; x0 < W; ++x0) {
            const float v = yp[((c * 16 + (r & 3) * 4 + (x0 & 3)) * rows + (r >> 2) - from) * bw + (x0 >> 2)];
            o[c * H * W + r * W + x0] = std::clamp(v, -1.0f, 1.0f);
          }
        }
      }
    });
    for (int c = 0; c < 3 && config_.temporal; ++c) reflectPad(o + c * H * W, H, W, 3, in + (6 + c) * plane);
    out.resize(size_t(H * W * 3));
    for (int64_t i = 0; i < H * W; ++i) {
      for (int c = 0; c < 3; ++c) {
        out[size_t(3 * i + c)] =
            uint8_t(std::clamp(std::nearbyint((o[c * H * W + i] + 1.0f) * 127.5f), 0.0f, 255.0f));
      }
    }
  }

 private:
  struct Conv {
    torch::Tensor weight, bias;
  };
  // One half of a convolution as run: oneDNN's primitive and its output
  // buffer, or (no primitive) at::conv2d.
  struct Step {
    std::unique_ptr<DnnlConv> dnnl;
    torch::Tensor out;
  };
  static torch::Tensor apply(Step& st, const torch::Tensor& input, const Conv& c, int64_t stride = 1, int64_t pad = 0) {
    if (!st.dnnl) return at::conv2d(input, c.weight, c.bias, {stride, stride}, {pad, pad}).contiguous();
    st.dnnl->run(input.data_ptr<float>(), st.out);
    return st.out;
  }
  using Halves = std::array<Conv, 2>;

  // The first and second half of a convolution's output channels.
  static Halves halves(const Conv& c) {
    const int64_t n = c.weight.size(0) / 2;
    auto half = [&](int64_t from, int64_t to) {
      return Conv{c.weight.slice(0, from, to).contiguous(), c.bias.slice(0, from, to).contiguous()};
    };
    return {half(0, n), half(n, 2 * n)};
  }

  // step(0) and step(1): on this thread and the worker at once, or one after the other.
  void both(const std::function<void(int)>& step) {
    if (!worker_.joinable()) {
      step(0), step(1);
      return;
    }
    {
      std::lock_guard<std::mutex> lock(mutex_);
      job_ = &step, failure_ = nullptr;
    }
    wake_.notify_all();
    std::exception_ptr mine;
    try {
      step(0);
    } catch (...) {
      mine = std::current_exception();
    }
    std::unique_lock<std::mutex> lock(mutex_);
    done_.wait(lock, [&] { return job_ == nullptr; });
    if (mine) std::rethrow_exception(mine);
    if (failure_) std::rethrow_exception(failure_);
  }

  // The worker thread: the second halves. Its own torch state: no autograd,
  // one thread for oneDNN (OpenMP's thread count is per thread).
  void work() {
    torch::NoGradGuard noGrad;
    at::set_num_threads(1);
    std::unique_lock<std::mutex> lock(mutex_);
    for (;;) {
      wake_.wait(lock, [&] { return quit_ || job_ != nullptr; });
      if (quit_) return;
      const std::function<void(int)>* step = job_;
      lock.unlock();
      std::exception_ptr failure;
      try {
        (*step)(1);
      } catch (...) {
        failure = std::current_exception();
      }
      lock.lock();
      failure_ = failure, job_ = nullptr;
      done_.notify_all();
    }
  }

  // ConvTranspose2d(C, C/2, 3, stride 2, padding 1, output padding 1) as a
  // 2x2 convolution over the input with a zero row and column after it:
  // output channel 4o + 2a + c is the transposed one's channel o at pixels
  // (2i + a, 2j + c).
  static Conv phaseConvolution(const torch::Tensor& w, const torch::Tensor& b) {
    const int64_t in = w.size(0), out = w.size(1);
    torch::Tensor k = torch::zeros({out, 2, 2, in, 2, 2});
    for (int a = 0; a < 2; ++a) {
      for (int c = 0; c < 2; ++c) {
        for (int ky = 0; ky < 3; ++ky) {
          for (int kx = 0; kx < 3; ++kx) {
            const int dy = a + 1 - ky, dx = c + 1 - kx;  // twice the input offset
            if (dy < 0 || dx < 0 || dy % 2 || dx % 2) continue;
            k.select(1, a).select(1, c).select(2, dy / 2).select(2, dx / 2).copy_(w.select(2, ky).select(2, kx).t());
          }
        }
      }
    }
    return {k.reshape({out * 4, in, 2, 2}).contiguous(), b.repeat_interleave(4).contiguous()};
  }

  // The 7x7 convolution to 3 channels over 4x4 blocks of its reflection-
  // padded input (channel 16ci + 4sy + sx of a block is pixel (sy, sx) of
  // channel ci): a 3x3 convolution whose output channel 16o + 4ry + rx is
  // channel o at pixel (ry, rx) of each block.
  static Conv blockConvolution(const Conv& c) {
    const torch::Tensor w = c.weight.contiguous();
    const int64_t out = w.size(0), in = w.size(1);
    torch::Tensor k = torch::zeros({out, 4, 4, in, 4, 4, 3, 3});  // [o, ry, rx, ci, sy, sx, by, bx]
    auto ka = k.accessor<float, 8>();
    auto wa = w.accessor<float, 4>();
    for (int64_t o = 0; o < out; ++o) {
      for (int ry = 0; ry < 4; ++ry) {
        for (int rx = 0; rx < 4; ++rx) {
          for (int64_t ci = 0; ci < in; ++ci) {
            for (int ky = 0; ky < 7; ++ky) {
              for (int kx = 0; kx < 7; ++kx) {
                const int py = ry + ky, px = rx + kx;
                ka[o][ry][rx][ci][py % 4][px % 4][py / 4][px / 4] = wa[o][ci][ky][kx];
              }
            }
          }
        }
      }
    }
    return {k.reshape({out * 16, in * 16, 3, 3}).contiguous(), c.bias.repeat_interleave(16).contiguous()};
  }

  std::vector<float>& scratch(size_t n) {
    if (scratch_.size() < n) scratch_.resize(n);
    return scratch_;
  }

  static int64_t reflect(int64_t i, int64_t n) { return i < 0 ? -i : i >= n ? 2 * (n - 1) - i : i; }

  // A [h, w] plane into a [h + 2p, w + 2p] one, reflected at the edges.
  static void reflectPad(const float* src, int64_t h, int64_t w, int64_t p, float* dst) {
    const int64_t pw = w + 2 * p;
    for (int64_t r = 0; r < h + 2 * p; ++r) {
      const float* s = src + reflect(r - p, h) * w;
      float* d = dst + r * pw;
      for (int64_t i = 0; i < p; ++i) d[i] = s[p - i], d[p + w + i] = s[w - 2 - i];
      std::copy_n(s, w, d + p);
    }
  }

  // A [h, w] plane into the top left of a [h + 1, w + 1] one (the rest stays zero).
  static void cornerCopy(const float* src, int64_t h, int64_t w, float* dst) {
    for (int64_t r = 0; r < h; ++r) std::copy_n(src + r * w, w, dst + r * (w + 1));
  }

  // Instance norm's mean and 1/sqrt(variance + eps) of n values (biased
  // variance, two passes, as ATen's).
  static std::pair<float, float> moments(const float* const* planes, int count, int64_t n) {
    double sum = 0;
    for (int k = 0; k < count; ++k) sum += laneSum(planes[k], n, 0.0f);
    const double total = double(n) * count, mean = sum / total;
    double squares = 0;
    for (int k = 0; k < count; ++k) squares += laneSum(planes[k], n, float(mean), true);
    return {float(mean), float(1.0 / std::sqrt(squares / total + 1e-5))};
  }

  // The sum of x (or of (x - m)^2), in 16 float lanes per row of 256 and
  // double between: a fixed order, and close to the exact sum.
  static double laneSum(const float* x, int64_t n, float m, bool squares = false) {
    double total = 0;
    for (int64_t start = 0; start < n; start += 256) {
      const int64_t end = std::min(n, start + 256);
      float lane[16] = {};
      int64_t i = start;
      for (; i + 16 <= end; i += 16) {
        for (int l = 0; l < 16; ++l) {
          const float d = x[i + l] - m;
          lane[l] += squares ? d * d : d;
        }
      }
      for (; i < end; ++i) {
        const float d = x[i] - m;
        lane[0] += squares ? d * d : d;
      }
      double s = 0;
      for (float v : lane) s += double(v);
      total += s;
    }
    return squares ? total : total + double(m) * double(n);
  }

  // Instance norm (+ ReLU) of channels [begin, end) of a [1, C, h, w]
  // contiguous convolution output, in place, then copied to `dense`
  // ([1, C', h, w]), `padded` (reflection, 1 pixel) and/or `corner`
  // ([1, C', h + 1, w + 1]), those given, as their channel c + offset.
  static void normalize(const torch::Tensor& x, int64_t begin, int64_t end, int64_t offset, bool relu,
                        const torch::Tensor& dense, torch::Tensor* padded = nullptr, torch::Tensor* corner = nullptr) {
    const int64_t h = x.size(2), w = x.size(3), n = h * w;
    float* xp = x.data_ptr<float>();
    {
      for (int64_t c = begin; c < end; ++c) {
        float* p = xp + c * n;
        const int64_t d = c + offset;
        const auto [mean, rstd] = moments(&p, 1, n);
        if (relu) {
          for (int64_t i = 0; i < n; ++i) p[i] = std::max((p[i] - mean) * rstd, 0.0f);
        } else {
          for (int64_t i = 0; i < n; ++i) p[i] = (p[i] - mean) * rstd;
        }
        if (dense.defined()) std::copy_n(p, n, dense.data_ptr<float>() + d * n);
        if (padded) reflectPad(p, h, w, 1, padded->data_ptr<float>() + d * (h + 2) * (w + 2));
        if (corner) cornerCopy(p, h, w, corner->data_ptr<float>() + d * (h + 1) * (w + 1));
      }
    }
  }

  // Instance norm + ReLU of channels [begin, end) of a convolution output
  // made in two halves of its rows, in place, then copied to `dense` whole.
  static void normalizeHalves(const torch::Tensor (&x)[2], int64_t begin, int64_t end, const torch::Tensor& dense) {
    const int64_t n = x[0].size(2) * x[0].size(3);
    for (int64_t c = begin; c < end; ++c) {
      float* p[2] = {x[0].data_ptr<float>() + c * n, x[1].data_ptr<float>() + c * n};
      const auto [mean, rstd] = moments(p, 2, n);
      for (int k = 0; k < 2; ++k) {
        for (int64_t i = 0; i < n; ++i) p[k][i] = std::max((p[k][i] - mean) * rstd, 0.0f);
        std::copy_n(p[k], n, dense.data_ptr<float>() + (2 * c + k) * n);
      }
    }
  }

  // A residual block's end: the stream's channels c + offset += instance
  // norm of t's channels c; then those copied as normalize() copies.
  static void addNormalized(const torch::Tensor& t, int64_t offset, torch::Tensor& stream, torch::Tensor* padded,
                            torch::Tensor* corner) {
    const int64_t channels = t.size(1), h = t.size(2), w = t.size(3), n = h * w;
    float* tp = t.data_ptr<float>();
    float* sp = stream.data_ptr<float>();
    for (int64_t c = 0; c < channels; ++c) {
      const int64_t d = c + offset;
      float* p = tp + c * n;
      float* s = sp + d * n;
      const auto [mean, rstd] = moments(&p, 1, n);
      for (int64_t i = 0; i < n; ++i) s[i] += (p[i] - mean) * rstd;
      if (padded) reflectPad(s, h, w, 1, padded->data_ptr<float>() + d * (h + 2) * (w + 2));
      if (corner) cornerCopy(s, h, w, corner->data_ptr<float>() + d * (h + 1) * (w + 1));
    }
  }

  // A phase convolution's output [1, 4C, h, w]: instance norm + ReLU over
  // each channel's four phases, then its pixels interleaved into the next
  // upsampling's input ([1, C', 2h + 1, 2w + 1]) or, after the last, into
  // the last convolution's blocks, as channel c + offset.
  void interleavePhases(const torch::Tensor& y, int64_t offset, torch::Tensor* nextUp) {
    const int64_t channels = y.size(1) / 4, h = y.size(2), w = y.size(3), n = h * w;
    float* yp = y.data_ptr<float>();
    {
      for (int64_t c = 0; c < channels; ++c) {
        const int64_t d = c + offset;
        float* phase[4] = {yp + 4 * c * n, yp + (4 * c + 1) * n, yp + (4 * c + 2) * n, yp + (4 * c + 3) * n};
        const auto [mean, rstd] = moments(phase, 4, n);
        for (float* p : phase) {
          for (int64_t i = 0; i < n; ++i) p[i] = std::max((p[i] - mean) * rstd, 0.0f);
        }
        const int64_t H = 2 * h, W = 2 * w;
        auto at = [&](int64_t r, int64_t x) { return phase[(r & 1) * 2 + (x & 1)][(r >> 1) * w + (x >> 1)]; };
        if (nextUp) {
          float* dst = nextUp->data_ptr<float>() + d * (H + 1) * (W + 1);
          for (int64_t r = 0; r < H; ++r) {
            for (int64_t x = 0; x < W; ++x) dst[r * (W + 1) + x] = at(r, x);
          }
          continue;
        }
        // Blocks of the frame reflection-padded by 3: pixel (py, px) of the
        // padded frame is pixel (py % 4, px % 4) of block (py / 4, px / 4).
        // Written plane by plane (each (py % 4, px % 4) one after the other,
        // its rows in order), so the stores run along memory.
        const int64_t bh = lastInput_.size(2), bw = lastInput_.size(3);
        float* dst = lastInput_.data_ptr<float>() + d * 16 * bh * bw;
        for (int64_t sy = 0; sy < 4; ++sy) {
          for (int64_t sx = 0; sx < 4; ++sx) {
            float* plane = dst + (sy * 4 + sx) * bh * bw;
            for (int64_t by = 0; by < bh && 4 * by + sy < H + 6; ++by) {
              const int64_t r = reflect(4 * by + sy - 3, H);
              const float* source[2] = {phase[(r & 1) * 2] + (r >> 1) * w, phase[(r & 1) * 2 + 1] + (r >> 1) * w};
              float* out = plane + by * bw;
              for (int64_t bx = 0; bx < bw && 4 * bx + sx < W + 6; ++bx) {
                const int64_t x = columns_[size_t(4 * bx + sx)];
                out[bx] = source[x & 1][x >> 1];
              }
            }
          }
        }
      }
    }
  }

  Vid2VidConfig config_;
  int width_, height_;
  Conv first_, last_;
  std::vector<Halves> down_, up_;
  std::vector<std::pair<Halves, Halves>> residual_;
  torch::Tensor input_, stream_, paddedStream_, paddedInner_, lastInput_, output_;
  std::vector<torch::Tensor> downInput_, upInput_;
  std::vector<float> scratch_;
  std::vector<int64_t> columns_;  // the last convolution's padded columns -> the frame's (reflected)
  // Each convolution's halves as planned (a residual block's: its first
  // convolution's two, then its second's).
  std::array<Step, 2> firstSteps_, lastSteps_;
  std::vector<std::array<Step, 2>> downSteps_, upSteps_;
  std::vector<std::array<Step, 4>> residualSteps_;
  // The worker thread (two threads or more) and its one job at a time.
  std::thread worker_;
  std::mutex mutex_;
  std::condition_variable wake_, done_;
  const std::function<void(int)>* job_ = nullptr;
  std::exception_ptr failure_;
  bool quit_ = false;
};

}  // namespace

// --- inference -------------------------------------------------------------------

struct Vid2VidGenerator::Impl {
  std::string path;
  Vid2VidModelInfo info;
  Generator native{nullptr};
  torch::jit::Module script;
  torch::Tensor previousRender, previousOutput;  // [1, 3, H, W]
  std::unique_ptr<FastGenerator> fast;  // native models, for the frame size it was made for
  bool moduleForward = false;
  int threads = 1;

  static void oneThread() {
    // Inference on one thread: the same bytes whatever --threads says. Set
    // here, not once at load: OpenMP's thread count belongs to the calling
    // thread, and synth's frames may come through another thread than the
    // one that loaded the model (set once, --threads 1 and 2 differed).
    if (at::get_num_threads() != 1) at::set_num_threads(1);  // a call costs even without a change
  }

  // The hand-scheduled generator for frames of this size, if it fits them.
  FastGenerator* fastFor(int width, int height) {
    if (info.torchScript || moduleForward || !FastGenerator::fits(info.config, width, height)) return nullptr;
    if (!fast || fast->width() != width || fast->height() != height) {
      fast.reset();
      fast = std::make_unique<FastGenerator>(*native, info.config, width, height, threads);
    }
    return fast.get();
  }

  torch::Tensor run(const torch::Tensor& render) {
    oneThread();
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

Vid2VidGenerator::Vid2VidGenerator(const std::string& path, int threads) : impl_(std::make_unique<Impl>()) {
  Impl& d = *impl_;
  d.path = path;
  d.threads = threads;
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
    if (FastGenerator* fast = impl_->fastFor(width, height)) {
      Impl::oneThread();
      fast->next(render, out);
      return;
    }
    toRgb8(impl_->run(toTensor(render, width, height).unsqueeze(0))[0], out);
  } catch (const c10::Error& e) {
    fail("{}: {}", impl_->path, firstLine(e.what_without_backtrace()));
  }
}

void Vid2VidGenerator::reset() {
  impl_->previousRender = torch::Tensor(), impl_->previousOutput = torch::Tensor();
  if (impl_->fast) impl_->fast->reset();
}

void Vid2VidGenerator::useModuleForward(bool on) {
  impl_->moduleForward = on;
  reset();
}

}  // namespace posetalk
