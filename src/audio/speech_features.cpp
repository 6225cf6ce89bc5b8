#include "src/audio/speech_features.h"

#include <fftw3.h>

#include <algorithm>
#include <cmath>
#include <mutex>

#include "src/audio/audio_decoder.h"
#include "src/core/error.h"

namespace posetalk {

const char* const kSpeechFeatureNames[kSpeechFeatureDims] = {
    "mfcc0",  "mfcc1",  "mfcc2",  "mfcc3",  "mfcc4",  "mfcc5",  "mfcc6",  "mfcc7",  "mfcc8",  "mfcc9",
    "mfcc10", "mfcc11", "mfcc12", "dmfcc0", "dmfcc1", "dmfcc2", "dmfcc3", "dmfcc4", "dmfcc5", "dmfcc6",
    "dmfcc7", "dmfcc8", "dmfcc9", "dmfcc10", "dmfcc11", "dmfcc12", "log_energy_db", "f0_semitones",
    "voicing"};

namespace {

constexpr int kRate = kAnalysisSampleRate;
constexpr int kWindow = 400;       // 25 ms
constexpr int kFft = 512;
constexpr int kMel = 40;
constexpr int kCeps = 13;
constexpr int kDelta = 320;        // +-20 ms for the MFCC change
constexpr int kPitchWindow = 640;  // 40 ms
constexpr int kMinLag = kRate / 500, kMaxLag = kRate / 50;

double hzToMel(double hz) { return 2595.0 * std::log10(1.0 + hz / 700.0); }
double melToHz(double mel) { return 700.0 * (std::pow(10.0, mel / 2595.0) - 1.0); }

}  // namespace

struct SpeechFeatureExtractor::Impl {
  int64_t num, den;
  std::deque<float> buffer;  // samples [bufferStart, bufferStart + size)
  int64_t bufferStart = 0, total = 0, nextFrame = 0;
  bool finished = false;
  std::vector<float> hann, fftIn;
  fftwf_complex* fftOut = nullptr;
  fftwf_plan plan = nullptr;
  std::vector<std::vector<float>> mel;  // [kMel][kFft/2+1]

  Impl(int n, int d) : num(n), den(d) {
    hann.resize(kWindow);
    for (int k = 0; k < kWindow; ++k) hann[size_t(k)] = float(0.5 - 0.5 * std::cos(2 * M_PI * k / kWindow));
    fftIn.assign(kFft, 0.0f);
    fftOut = fftwf_alloc_complex(kFft / 2 + 1);
    {
      static std::mutex planning;  // FFTW's planner is not thread-safe
      std::lock_guard<std::mutex> lock(planning);
      plan = fftwf_plan_dft_r2c_1d(kFft, fftIn.data(), fftOut, FFTW_ESTIMATE);
    }
    const double lo = hzToMel(20), hi = hzToMel(8000);
    mel.assign(kMel, std::vector<float>(kFft / 2 + 1, 0.0f));
    for (int m = 0; m < kMel; ++m) {  // triangular filters, equally spaced in mel
      const double f0 = melToHz(lo + (hi - lo) * m / (kMel + 1)), f1 = melToHz(lo + (hi - lo) * (m + 1) / (kMel + 1)),
                   f2 = melToHz(lo + (hi - lo) * (m + 2) / (kMel + 1));
      for (int b = 0; b <= kFft / 2; ++b) {
        const double f = double(b) * kRate / kFft;
        const double w = f < f0 || f > f2 ? 0.0 : (f <= f1 ? (f - f0) / (f1 - f0) : (f2 - f) / (f2 - f1));
        mel[size_t(m)][size_t(b)] = float(w);
      }
    }
  }
  ~Impl() {
    fftwf_destroy_plan(plan);
    fftwf_free(fftOut);
  }

  float sample(int64_t i) const {  // zero outside the audio
    if (i < bufferStart || i >= bufferStart + int64_t(buffer.size())) return 0.0f;
    return buffer[size_t(i - bufferStart)];
  }
  int64_t centre(int64_t frame) const { return (2 * frame * kRate * den + num) / (2 * num); }  // round(i*16000/fps)
  bool frameExists(int64_t frame) const { return frame * kRate * den < total * num; }

  void mfcc(int64_t c, float* out, float* energyDb) {
    double energy = 0;
    for (int k = 0; k < kWindow; ++k) {
      const float s = sample(c - kWindow / 2 + k);
      energy += double(s) * s;
      fftIn[size_t(k)] = s * hann[size_t(k)];
    }
    std::fill(fftIn.begin() + kWindow, fftIn.end(), 0.0f);
    fftwf_execute(plan);
    float logMel[kMel];
    for (int m = 0; m < kMel; ++m) {
      double e = 0;
      for (int b = 0; b <= kFft / 2; ++b) {
        const float w = mel[size_t(m)][size_t(b)];
        if (w > 0) e += w * (double(fftOut[b][0]) * fftOut[b][0] + double(fftOut[b][1]) * fftOut[b][1]);
      }
      logMel[m] = float(std::log(e + 1e-10));
    }
    for (int k = 0; k < kCeps; ++k) {  // DCT-II, orthonormal
      double sum = 0;
      for (int m = 0; m < kMel; ++m) sum += logMel[m] * std::cos(M_PI * k * (m + 0.5) / kMel);
      out[k] = float(sum * std::sqrt((k == 0 ? 1.0 : 2.0) / kMel));
    }
    if (energyDb) *energyDb = float(10.0 * std::log10(energy / kWindow + 1e-10));
  }

  // YIN (de Cheveigne & Kawahara 2002): the cumulative-mean-normalized
  // difference function's first dip under 0.15, refined by a parabola.
  void pitch(int64_t c, float& f0, float& voicing) {
    float x[kPitchWindow];
    for (int k = 0; k < kPitchWindow; ++k) x[k] = sample(c - kPitchWindow / 2 + k);
    const int n = kPitchWindow - kMaxLag;
    std::vector<float> d(size_t(kMaxLag) + 1, 0.0f);
    for (int tau = 1; tau <= kMaxLag; ++tau) {
      double s = 0;
      for (int j = 0; j < n; ++j) {
        const double diff = double(x[j]) - x[j + tau];
        s += diff * diff;
      }
      d[size_t(tau)] = float(s);
    }
    double running = 0;
    std::vector<float> cmnd(size_t(kMaxLag) + 1, 1.0f);
    for (int tau = 1; tau <= kMaxLag; ++tau) {
      running += d[size_t(tau)];
      cmnd[size_t(tau)] = running > 0 ? float(d[size_t(tau)] * tau / running) : 1.0f;
    }
    int best = -1;
    for (int tau = kMinLag; tau < kMaxLag; ++tau) {
      if (cmnd[size_t(tau)] < 0.15f) {
        while (tau + 1 < kMaxLag && cmnd[size_t(tau + 1)] < cmnd[size_t(tau)]) ++tau;
        best = tau;
        break;
      }
    }
    float minimum = 1.0f;
    for (int tau = kMinLag; tau < kMaxLag; ++tau) minimum = std::min(minimum, cmnd[size_t(tau)]);
    voicing = std::clamp(1.0f - minimum, 0.0f, 1.0f);
    if (best < 0) {
      f0 = 0;
      return;
    }
    const float a = cmnd[size_t(best - 1)], b = cmnd[size_t(best)], cc = cmnd[size_t(best + 1)];
    const float denom = a - 2 * b + cc;
    const float shift = std::abs(denom) > 1e-12f ? 0.5f * (a - cc) / denom : 0.0f;
    const float period = float(best) + std::clamp(shift, -1.0f, 1.0f);
    f0 = float(12.0 * std::log2(double(kRate) / period / 100.0));
  }

  void compute(int64_t frame, SpeechFeatureFrame& out) {
    const int64_t c = centre(frame);
    mfcc(c, out.data(), &out[26]);
    float ahead[kCeps], behind[kCeps];
    mfcc(c + kDelta, ahead, nullptr);
    mfcc(c - kDelta, behind, nullptr);
    for (int k = 0; k < kCeps; ++k) out[size_t(13 + k)] = ahead[k] - behind[k];
    pitch(c, out[27], out[28]);
  }
};

SpeechFeatureExtractor::SpeechFeatureExtractor(int fpsNum, int fpsDen) : impl_(std::make_unique<Impl>(fpsNum, fpsDen)) {
  POSETALK_CHECK(fpsNum > 0 && fpsDen > 0);
}
SpeechFeatureExtractor::~SpeechFeatureExtractor() = default;

void SpeechFeatureExtractor::push(const float* samples, size_t n) {
  impl_->buffer.insert(impl_->buffer.end(), samples, samples + n);
  impl_->total += int64_t(n);
}

void SpeechFeatureExtractor::finish() { impl_->finished = true; }

bool SpeechFeatureExtractor::next(SpeechFeatureFrame& out) {
  Impl& d = *impl_;
  if (d.finished ? !d.frameExists(d.nextFrame) : false) return false;
  const int64_t c = d.centre(d.nextFrame);
  const int64_t reach = c + kDelta + kWindow / 2;  // the last sample this frame reads
  if (!d.finished && d.bufferStart + int64_t(d.buffer.size()) <= reach) return false;
  d.compute(d.nextFrame, out);
  ++d.nextFrame;
  // Keep only what later frames can still read.
  const int64_t keepFrom = d.centre(d.nextFrame) - kDelta - kWindow / 2 - kPitchWindow;
  while (d.bufferStart < keepFrom && !d.buffer.empty()) {
    d.buffer.pop_front();
    ++d.bufferStart;
  }
  return true;
}

namespace {

// Feeds `read` (returns 0 at the end) through the extractor into [T, 29].
template <typename Read>
NpyArray extractAll(int fpsNum, int fpsDen, Read read) {
  SpeechFeatureExtractor extractor(fpsNum, fpsDen);
  NpyArray out;
  std::vector<float> chunk(4096);
  SpeechFeatureFrame frame;
  auto drain = [&] {
    while (extractor.next(frame)) out.data.insert(out.data.end(), frame.begin(), frame.end());
  };
  while (size_t n = read(chunk.data(), chunk.size())) {
    extractor.push(chunk.data(), n);
    drain();
  }
  extractor.finish();
  drain();
  out.shape = {out.data.size() / kSpeechFeatureDims, size_t(kSpeechFeatureDims)};
  return out;
}

}  // namespace

NpyArray speechFeatures(const std::string& audioPath, int fpsNum, int fpsDen) {
  AudioDecoder audio(audioPath, {kRate, 1});
  return extractAll(fpsNum, fpsDen, [&](float* to, size_t n) { return audio.read(to, n); });
}

NpyArray speechFeatures(const std::vector<float>& samples16k, int fpsNum, int fpsDen) {
  size_t at = 0;
  return extractAll(fpsNum, fpsDen, [&](float* to, size_t n) {
    n = std::min(n, samples16k.size() - at);
    std::copy_n(samples16k.data() + at, n, to);
    at += n;
    return n;
  });
}

NpyArray resampleFeatures(const NpyArray& in, double fromFps, double toFps) {
  POSETALK_CHECK(fromFps > 0 && toFps > 0);
  if (in.shape.size() != 2 || in.rows() == 0) fail("features: expected a [frames, dims] array");
  const size_t t = in.rows(), dims = in.cols();
  const auto outRows = size_t(std::ceil(double(t) * toFps / fromFps - 1e-9));
  NpyArray out;
  out.shape = {outRows, dims};
  out.data.resize(outRows * dims);
  for (size_t i = 0; i < outRows; ++i) {
    const double pos = double(i) * fromFps / toFps;  // in source frames
    const auto a = std::min(size_t(pos), t - 1), b = std::min(a + 1, t - 1);
    const float f = float(pos - double(a));
    for (size_t k = 0; k < dims; ++k) {
      out.data[i * dims + k] = in.data[a * dims + k] * (1 - f) + in.data[b * dims + k] * f;
    }
  }
  return out;
}

}  // namespace posetalk
