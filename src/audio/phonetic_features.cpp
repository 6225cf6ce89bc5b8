#include "src/audio/phonetic_features.h"

#include <algorithm>
#include <cmath>

#include "src/audio/audio_decoder.h"
#include "src/audio/speech_features.h"
#include "src/core/error.h"

namespace posetalk {

const char* const kPhoneticFeatureType = "posetalk-phonetic-v1";
const char* const kSpeech29FeatureType = "posetalk-speech-29";

namespace {

constexpr int kEnergy = 26, kF0 = 27, kVoicing = 28;  // columns of the 29 speech features
constexpr double kContextSeconds = 4.0;
constexpr int kPhoneSteps = 16;  // samples of the triangular window per frame span

// The q-quantile of v (copied: callers keep their order).
float quantile(std::vector<float> v, double q) {
  if (v.empty()) return 0.0f;
  const auto k = size_t(std::clamp(q, 0.0, 1.0) * double(v.size() - 1) + 0.5);
  std::nth_element(v.begin(), v.begin() + long(k), v.end());
  return v[k];
}

}  // namespace

NpyArray phoneticFeatures(const std::vector<PhoneSegment>& phones, const NpyArray& speech29, double fps) {
  const size_t frames = speech29.rows(), dims = size_t(kPhoneticFeatureDims), sd = speech29.cols();
  POSETALK_CHECK(sd == size_t(kSpeechFeatureDims));
  NpyArray out;
  out.shape = {frames, dims};
  out.data.assign(frames * dims, 0.0f);
  const int silence = kPhoneCount - 1;

  // Phones: the triangular window sampled at kPhoneSteps points a frame
  // span on either side; a time past the last phone is silence.
  size_t at = 0;  // the phone that holds the current sample (times only grow)
  const double h = 1.0 / fps;
  for (size_t i = 0; i < frames; ++i) {
    float* row = &out.data[i * dims];
    const double t = double(i) / fps;
    double sum = 0;
    while (at > 0 && phones[at].start > t - h) --at;
    for (int k = -kPhoneSteps; k < kPhoneSteps; ++k) {
      const double u = (k + 0.5) / kPhoneSteps;  // in (-1, 1)
      const double tau = t + u * h, w = 1.0 - std::abs(u);
      while (at + 1 < phones.size() && phones[at].end <= tau) ++at;
      const bool inside = !phones.empty() && tau >= phones[at].start && tau < phones[at].end;
      row[inside ? phones[at].phone : silence] += float(w);
      sum += w;
    }
    for (int p = 0; p < kPhoneCount; ++p) row[p] = float(row[p] / sum);
  }

  // Prosody relative to the speech within kContextSeconds either side.
  const auto context = size_t(std::lround(kContextSeconds * fps));
  auto col = [&](size_t i, int k) { return speech29.data[i * sd + size_t(k)]; };
  std::vector<float> relative(frames);
  for (size_t i = 0; i < frames; ++i) {
    const size_t a = i > context ? i - context : 0, b = std::min(frames, i + context + 1);
    std::vector<float> energy, f0;
    for (size_t j = a; j < b; ++j) {
      energy.push_back(col(j, kEnergy));
      if (col(j, kVoicing) > 0.5f && col(j, kF0) != 0.0f) f0.push_back(col(j, kF0));
    }
    relative[i] = std::clamp(col(i, kEnergy) - quantile(energy, 0.95), -40.0f, 6.0f);
    float* row = &out.data[i * dims];
    const bool voiced = col(i, kF0) != 0.0f && !f0.empty();
    row[42] = voiced ? std::clamp(col(i, kF0) - quantile(f0, 0.5), -12.0f, 12.0f) : 0.0f;
    row[43] = col(i, kVoicing);
  }
  for (size_t i = 0; i < frames; ++i) {
    float* row = &out.data[i * dims];
    row[40] = relative[i];
    row[41] = relative[std::min(i + 1, frames - 1)] - relative[i > 0 ? i - 1 : 0];
  }
  return out;
}

int featureDimsOfType(const std::string& type) {
  if (type == kPhoneticFeatureType) return kPhoneticFeatureDims;
  if (type == kSpeech29FeatureType) return kSpeechFeatureDims;
  fail("feature type {}: unknown (posetalk knows {} and {})", type, kPhoneticFeatureType, kSpeech29FeatureType);
}

std::vector<std::string> featureNamesOfType(const std::string& type) {
  featureDimsOfType(type);
  if (type == kSpeech29FeatureType) return {kSpeechFeatureNames, kSpeechFeatureNames + kSpeechFeatureDims};
  std::vector<std::string> names;
  for (const char* p : kPhoneNames) names.push_back(std::string("phone_") + p);
  for (const char* n : {"energy_rel_db", "energy_rel_delta_db", "f0_rel_semitones", "voicing"}) names.push_back(n);
  return names;
}

namespace {
// The recognizer's phones, also handed to the caller who asked for them.
std::vector<PhoneSegment> finishInto(PhoneRecognizer& recognizer, std::vector<PhoneSegment>* out) {
  std::vector<PhoneSegment> phones = recognizer.finish();
  if (out) *out = phones;
  return phones;
}
}  // namespace

NpyArray featuresOfType(const std::string& type, const std::vector<float>& samples16k, int fpsNum, int fpsDen,
                        int threads, std::vector<PhoneSegment>* phones) {
  featureDimsOfType(type);
  if (phones) phones->clear();
  if (type == kSpeech29FeatureType) return speechFeatures(samples16k, fpsNum, fpsDen);
  // The decoders work on the phones while this thread computes the prosody.
  PhoneRecognizer recognizer(threads);
  recognizer.push(samples16k.data(), samples16k.size());
  const NpyArray speech = speechFeatures(samples16k, fpsNum, fpsDen);
  return phoneticFeatures(finishInto(recognizer, phones), speech, double(fpsNum) / fpsDen);
}

NpyArray featuresOfType(const std::string& type, const std::string& audioPath, int fpsNum, int fpsDen, int threads,
                        std::vector<PhoneSegment>* phones) {
  featureDimsOfType(type);
  if (phones) phones->clear();
  if (type == kSpeech29FeatureType) return speechFeatures(audioPath, fpsNum, fpsDen);
  // One pass over the file feeds both the speech features and the phones.
  AudioDecoder audio(audioPath, {16000, 1});
  SpeechFeatureExtractor extractor(fpsNum, fpsDen);
  PhoneRecognizer recognizer(threads);
  NpyArray speech;
  SpeechFeatureFrame frame;
  auto drain = [&] {
    while (extractor.next(frame)) speech.data.insert(speech.data.end(), frame.begin(), frame.end());
  };
  std::vector<float> chunk(16000);
  while (size_t n = audio.read(chunk.data(), chunk.size())) {
    extractor.push(chunk.data(), n);
    recognizer.push(chunk.data(), n);
    drain();
  }
  extractor.finish();
  drain();
  speech.shape = {speech.data.size() / kSpeechFeatureDims, size_t(kSpeechFeatureDims)};
  return phoneticFeatures(finishInto(recognizer, phones), speech, double(fpsNum) / fpsDen);
}

}  // namespace posetalk
