#include "renderer/image_output.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <OpenImageIO/imageio.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <filesystem>

#include "src/core/atomic_output.h"
#include "src/core/error.h"

namespace posetalk {
namespace {

// The definition: sRGB's curve, rounded to 8 bits.
uint8_t encodeSrgbExactly(float linear) {
  float v = linear > 0.0f ? linear : 0.0f;  // NaN -> 0
  v = v >= 1.0f ? 1.0f : (v <= 0.0031308f ? 12.92f * v : 1.055f * std::pow(v, 1.0f / 2.4f) - 0.055f);
  return uint8_t(std::lround(v * 255.0f));
}

// The same bytes without a powf per channel (a sixth of synth's CPU time at one
// sample per pixel went there): the curve is monotonic, so code k starts at
// the smallest float that encodes to k, found once by bisection on the
// floats' bit patterns; a value's code is then a bucket lookup and a step or
// two along those thresholds.
struct SrgbTable {
  static constexpr int kBuckets = 4096;
  float start[257];                 // start[k]: the smallest float encoding to >= k; start[256] = +inf
  uint8_t bucketCode[kBuckets + 1];  // the code of bucket b's lower end, b / kBuckets
  SrgbTable() {
    auto bits = [](float f) { uint32_t u; std::memcpy(&u, &f, 4); return u; };
    auto fromBits = [](uint32_t u) { float f; std::memcpy(&f, &u, 4); return f; };
    start[0] = 0.0f;
    for (int k = 1; k <= 255; ++k) {
      uint32_t lo = 0, hi = bits(1.0f);  // encode(lo) < k <= encode(hi)
      while (hi - lo > 1) {
        const uint32_t mid = lo + (hi - lo) / 2;
        (encodeSrgbExactly(fromBits(mid)) >= k ? hi : lo) = mid;
      }
      start[k] = fromBits(hi);
    }
    start[256] = std::numeric_limits<float>::infinity();
    for (int b = 0; b <= kBuckets; ++b) bucketCode[b] = encodeSrgbExactly(float(b) / kBuckets);
  }
  uint8_t encode(float linear) const {
    if (!(linear > 0.0f)) return 0;  // NaN too
    if (linear >= 1.0f) return 255;
    int k = bucketCode[int(linear * kBuckets)];
    while (linear >= start[k + 1]) ++k;
    return uint8_t(k);
  }
};

const SrgbTable& srgbTable() {
  static const SrgbTable table;
  return table;
}

std::string lowerExtension(const std::string& path) {
  std::string ext = std::filesystem::path(path).extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return char(std::tolower(c)); });
  return ext;
}

}  // namespace

void toSrgb8(const Framebuffer& fb, std::vector<uint8_t>& rgb) {
  rgb.resize(fb.rgb.size());
  const SrgbTable& table = srgbTable();
  // Most of a frame is one background colour: a pixel equal to the one
  // before it (bit for bit) copies its code. In stretches on all cores (a
  // stretch's first pixel is encoded), which is the same bytes: it sits on
  // synth's render thread, between two frames' tracing.
  const size_t n = fb.rgb.size() / 3;
  tbb::parallel_for(tbb::blocked_range<size_t>(0, n, 16384), [&](const tbb::blocked_range<size_t>& r) {
    uint32_t last[3] = {};
    for (size_t p = r.begin(); p < r.end(); ++p) {
      uint32_t bits[3];
      std::memcpy(bits, &fb.rgb[3 * p], sizeof bits);
      if (p > r.begin() && bits[0] == last[0] && bits[1] == last[1] && bits[2] == last[2]) {
        std::memcpy(&rgb[3 * p], &rgb[3 * p - 3], 3);
        continue;
      }
      for (size_t c = 0; c < 3; ++c) rgb[3 * p + c] = table.encode(fb.rgb[3 * p + c]);
      std::memcpy(last, bits, sizeof bits);
    }
  });
}

void writeFrame(const std::string& path, const Framebuffer& fb) {
  const std::string ext = lowerExtension(path);
  if (ext != ".png" && ext != ".jpg" && ext != ".jpeg" && ext != ".exr") {
    fail("{}: unknown image type {}, expected .png, .jpg or .exr", path, ext.empty() ? "(none)" : ext);
  }
  const size_t n = size_t(fb.width) * size_t(fb.height);
  AtomicOutput out(path);
  auto writer = OIIO::ImageOutput::create(path);  // chosen by the target's extension
  if (!writer) fail("{}: OpenImageIO cannot write this type ({})", path, OIIO::geterror());
  OIIO::ImageSpec spec;
  bool ok = false;
  if (ext == ".exr") {
    std::vector<std::string> names = {"R", "G", "B", "A"};
    if (!fb.depth.empty()) names.push_back("Z");
    if (!fb.normal.empty()) names.insert(names.end(), {"N.X", "N.Y", "N.Z"});
    if (!fb.albedo.empty()) names.insert(names.end(), {"albedo.R", "albedo.G", "albedo.B"});
    if (!fb.uv.empty()) names.insert(names.end(), {"uv.U", "uv.V"});
    const int nch = int(names.size());
    spec = OIIO::ImageSpec(fb.width, fb.height, nch, OIIO::TypeDesc::HALF);
    spec.channelnames = names;
    spec.alpha_channel = 3;
    spec.z_channel = fb.depth.empty() ? -1 : 4;
    spec.attribute("compression", "zip");
    // OpenImageIO stamps an EXR with the time of writing (capDate) unless
    // DateTime is given; empty leaves it out, so a frame's bytes depend on
    // its inputs only.
    spec.attribute("DateTime", "");
    std::vector<float> px(n * size_t(nch));
    for (size_t i = 0; i < n; ++i) {
      float* p = &px[i * size_t(nch)];
      int c = 0;
      for (int k = 0; k < 3; ++k) p[c++] = fb.rgb[3 * i + size_t(k)];
      p[c++] = fb.alpha[i];
      if (!fb.depth.empty()) p[c++] = fb.depth[i];
      if (!fb.normal.empty()) for (int k = 0; k < 3; ++k) p[c++] = fb.normal[3 * i + size_t(k)];
      if (!fb.albedo.empty()) for (int k = 0; k < 3; ++k) p[c++] = fb.albedo[3 * i + size_t(k)];
      if (!fb.uv.empty()) for (int k = 0; k < 2; ++k) p[c++] = fb.uv[2 * i + size_t(k)];
    }
    ok = writer->open(out.temp(), spec) && writer->write_image(OIIO::TypeDesc::FLOAT, px.data());
  } else {
    const bool png = ext == ".png" && (fb.aovs & kAovMask);
    const int nch = png ? 4 : 3;
    spec = OIIO::ImageSpec(fb.width, fb.height, nch, OIIO::TypeDesc::UINT8);
    if (png) spec.alpha_channel = 3;
    if (!png) spec.attribute("CompressionQuality", 95);
    // With the mask AOV a PNG gets the coverage as alpha (unassociated: the
    // colour already includes the background); otherwise it is plain RGB.
    spec.attribute("oiio:UnassociatedAlpha", 1);
    std::vector<uint8_t> px(n * size_t(nch));
    for (size_t i = 0; i < n; ++i) {
      for (int k = 0; k < 3; ++k) px[i * size_t(nch) + size_t(k)] = srgbTable().encode(fb.rgb[3 * i + size_t(k)]);
      if (png) px[i * 4 + 3] = uint8_t(std::lround(std::clamp(fb.alpha[i], 0.0f, 1.0f) * 255.0f));
    }
    ok = writer->open(out.temp(), spec) && writer->write_image(OIIO::TypeDesc::UINT8, px.data());
  }
  ok = writer->close() && ok;
  if (!ok) fail("{}: cannot be written ({})", path, writer->geterror());
  out.commit();
}

void writeRgb8(const std::string& path, const uint8_t* rgb, int width, int height) {
  const std::string ext = lowerExtension(path);
  if (ext != ".png" && ext != ".jpg" && ext != ".jpeg") fail("{}: unknown image type {}, expected .png or .jpg", path, ext);
  AtomicOutput out(path);
  auto writer = OIIO::ImageOutput::create(path);
  if (!writer) fail("{}: OpenImageIO cannot write this type ({})", path, OIIO::geterror());
  const OIIO::ImageSpec spec(width, height, 3, OIIO::TypeDesc::UINT8);
  bool ok = writer->open(out.temp(), spec) && writer->write_image(OIIO::TypeDesc::UINT8, rgb);
  ok = writer->close() && ok;
  if (!ok) fail("{}: cannot be written ({})", path, writer->geterror());
  out.commit();
}

}  // namespace posetalk
