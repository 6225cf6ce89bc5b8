// vid2vid's evaluation: PSNR, SSIM and temporal stability of generated
// frames against the real ones (no torch here: the generators are driven
// through vid2vid.h).
#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>

#include "src/core/error.h"
#include "vid2vid/vid2vid.h"

namespace posetalk {
namespace {

// Separable 11-tap Gaussian (sigma 1.5) over the positions where it fits.
std::vector<double> blur(const std::vector<double>& image, int w, int h) {
  static const std::vector<double> kernel = [] {
    std::vector<double> k(11);
    double sum = 0;
    for (int i = 0; i < 11; ++i) sum += k[size_t(i)] = std::exp(-double((i - 5) * (i - 5)) / (2 * 1.5 * 1.5));
    for (double& v : k) v /= sum;
    return k;
  }();
  const int ow = w - 10, oh = h - 10;
  std::vector<double> rows(size_t(ow) * size_t(h)), out(size_t(ow) * size_t(oh));
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < ow; ++x) {
      double s = 0;
      for (int k = 0; k < 11; ++k) s += kernel[size_t(k)] * image[size_t(y) * size_t(w) + size_t(x + k)];
      rows[size_t(y) * size_t(ow) + size_t(x)] = s;
    }
  }
  for (int y = 0; y < oh; ++y) {
    for (int x = 0; x < ow; ++x) {
      double s = 0;
      for (int k = 0; k < 11; ++k) s += kernel[size_t(k)] * rows[size_t(y + k) * size_t(ow) + size_t(x)];
      out[size_t(y) * size_t(ow) + size_t(x)] = s;
    }
  }
  return out;
}

constexpr size_t kExamples = 3;

}  // namespace

double psnr(const uint8_t* a, const uint8_t* b, size_t n) {
  POSETALK_CHECK(n > 0);
  double se = 0;
  for (size_t i = 0; i < n; ++i) se += double(int(a[i]) - int(b[i])) * double(int(a[i]) - int(b[i]));
  const double mse = se / double(n);
  return mse <= 0 ? 100.0 : 10.0 * std::log10(255.0 * 255.0 / mse);  // identical images: capped at 100 dB
}

double ssim(const uint8_t* a, const uint8_t* b, int w, int h) {
  if (w < 11 || h < 11) fail("ssim: images of {}x{} are smaller than its 11x11 window", w, h);
  const double c1 = std::pow(0.01 * 255, 2), c2 = std::pow(0.03 * 255, 2);
  const size_t n = size_t(w) * size_t(h);
  double total = 0;
  for (int c = 0; c < 3; ++c) {
    std::vector<double> x(n), y(n), xx(n), yy(n), xy(n);
    for (size_t i = 0; i < n; ++i) {
      x[i] = a[i * 3 + size_t(c)], y[i] = b[i * 3 + size_t(c)];
      xx[i] = x[i] * x[i], yy[i] = y[i] * y[i], xy[i] = x[i] * y[i];
    }
    const auto mx = blur(x, w, h), my = blur(y, w, h), sxx = blur(xx, w, h), syy = blur(yy, w, h), sxy = blur(xy, w, h);
    double sum = 0;
    for (size_t i = 0; i < mx.size(); ++i) {
      const double vx = sxx[i] - mx[i] * mx[i], vy = syy[i] - my[i] * my[i], cxy = sxy[i] - mx[i] * my[i];
      sum += ((2 * mx[i] * my[i] + c1) * (2 * cxy + c2)) / ((mx[i] * mx[i] + my[i] * my[i] + c1) * (vx + vy + c2));
    }
    total += sum / double(mx.size());
  }
  return total / 3.0;
}

Vid2VidScore scoreFrames(const std::string& method, const Vid2VidData& data,
                         const std::function<void(const Vid2VidRun&, size_t, std::vector<uint8_t>&)>& frameAt,
                         const std::function<void()>& startRun) {
  Vid2VidScore s;
  s.method = method;
  const size_t bytes = size_t(data.width) * size_t(data.height) * 3;
  size_t changes = 0;
  std::vector<uint8_t> made, previous;
  for (const Vid2VidRun& run : data.runs) {
    if (startRun) startRun();
    for (size_t t = 0; t < run.frames(); ++t) {
      frameAt(run, t, made);
      POSETALK_CHECK(made.size() == bytes);
      if (t == run.frames() / 2 && s.examples.size() < kExamples) s.examples.push_back(made);
      const uint8_t* target = &run.targets[t * bytes];
      s.psnr += psnr(made.data(), target, bytes);
      s.ssim += ssim(made.data(), target, data.width, data.height);
      ++s.frames;
      if (t > 0) {
        const uint8_t* y0 = &run.targets[(t - 1) * bytes];
        double d = 0;
        for (size_t i = 0; i < bytes; ++i) {
          d += std::abs((double(made[i]) - previous[i]) - (double(target[i]) - y0[i]));
        }
        s.flicker += d / double(bytes);
        ++changes;
      }
      previous.swap(made);
    }
  }
  if (s.frames == 0) fail("eval vid2vid: no frames to score");
  s.psnr /= double(s.frames), s.ssim /= double(s.frames);
  s.flicker = changes ? s.flicker / double(changes) : 0;
  return s;
}

std::vector<uint8_t> vid2vidExamples(const Vid2VidData& data, const std::vector<Vid2VidScore>& scores, int& width,
                                     int& height) {
  const size_t w = size_t(data.width), h = size_t(data.height), rows = std::min(kExamples, data.runs.size());
  const size_t columns = scores.size() + 1;
  width = int(w * columns), height = int(h * rows);
  std::vector<uint8_t> grid(w * columns * h * rows * 3);
  for (size_t r = 0; r < rows; ++r) {
    const Vid2VidRun& run = data.runs[r];
    for (size_t c = 0; c < columns; ++c) {
      const uint8_t* src = c < scores.size() ? scores[c].examples.at(r).data() : &run.targets[run.frames() / 2 * w * h * 3];
      for (size_t y = 0; y < h; ++y) {
        std::copy_n(src + y * w * 3, w * 3, &grid[((r * h + y) * w * columns + c * w) * 3]);
      }
    }
  }
  return grid;
}

std::vector<Vid2VidScore> evaluateVid2Vid(const Vid2VidData& data, const std::string& temporalModel,
                                          const std::string& perFrameModel) {
  const size_t bytes = size_t(data.width) * size_t(data.height) * 3;
  std::vector<Vid2VidScore> scores;
  scores.push_back(scoreFrames("Identity (the rendering)", data, [&](const Vid2VidRun& run, size_t t, std::vector<uint8_t>& out) {
    out.assign(run.renders.begin() + long(t * bytes), run.renders.begin() + long((t + 1) * bytes));
  }));
  for (const auto& [name, path] : {std::pair<const char*, std::string>{"Per-frame generator", perFrameModel},
                                   {"Temporal generator", temporalModel}}) {
    if (path.empty()) continue;
    Vid2VidGenerator g(path);
    g.check(data.width, data.height);
    scores.push_back(scoreFrames(
        name, data,
        [&](const Vid2VidRun& run, size_t t, std::vector<uint8_t>& out) {
          g.next(&run.renders[t * bytes], data.width, data.height, out);
        },
        [&] { g.reset(); }));
  }
  return scores;
}

std::string vid2vidMarkdown(const std::vector<Vid2VidScore>& scores) {
  std::string md =
      "vid2vid on held-out frames: generated vs real (PSNR, SSIM: higher is better; flicker: mean |generated - real| "
      "frame-to-frame change in 8-bit levels, lower is better)\n\n"
      "| method | PSNR (dB) | SSIM | flicker | frames |\n|---|---|---|---|---|\n";
  for (const Vid2VidScore& s : scores) {
    md += fmt::format("| {} | {:.2f} | {:.4f} | {:.3f} | {} |\n", s.method, s.psnr, s.ssim, s.flicker, s.frames);
  }
  return md;
}

std::string vid2vidCsv(const std::vector<Vid2VidScore>& scores) {
  std::string csv = "method,psnr_db,ssim,flicker,frames\n";
  for (const Vid2VidScore& s : scores) {
    csv += fmt::format("{},{:.6f},{:.6f},{:.6f},{}\n", s.method, s.psnr, s.ssim, s.flicker, s.frames);
  }
  return csv;
}

}  // namespace posetalk
