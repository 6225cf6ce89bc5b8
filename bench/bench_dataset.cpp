// Dataset making: speech features for 60 s of audio (target < 0.5 s),
// beside the bare FFTW work the MFCCs need (three 25 ms windows per frame) in
// the same run; and `dataset synth` for 5 speakers (target: 5 x 10 minutes
// in < 10 minutes), beside espeak-ng alone speaking the same amount.
//
//   build/bench/bench_dataset [--minutes 10] [--speakers 5]
#include <fftw3.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>
#include <vector>

#include "bench/bench_common.h"
#include "src/audio/resample.h"
#include "src/audio/speech_features.h"
#include "src/core/random.h"
#include "src/data/sentence_generator.h"
#include "src/data/speech_synthesizer.h"
#include "src/data/synthetic_dataset.h"
#include "src/face/builtin_head.h"

using namespace posetalk;

using bench::secondsSince;

int main(int argc, char** argv) {
  double minutes = 10;
  int speakers = 5;
  for (int i = 1; i + 1 < argc; i += 2) {
    const std::string a = argv[i];
    if (a == "--minutes") minutes = std::atof(argv[i + 1]);
    else if (a == "--speakers") speakers = std::atoi(argv[i + 1]);
    else {
      std::fprintf(stderr, "bench_dataset: unknown option %s\n", argv[i]);
      return 2;
    }
  }

  // 60 s of speech to analyse, and espeak-ng's own speed while making it.
  Random random(1);
  std::vector<std::string> texts;
  for (int k = 0; k < 40; ++k) texts.push_back(randomSentence(random));
  auto t0 = std::chrono::steady_clock::now();
  const std::vector<Speech> batch = synthesizeSpeechBatch(texts, {});
  const double speakSeconds = secondsSince(t0);
  std::vector<float> audio;
  for (const Speech& s : batch) audio.insert(audio.end(), s.samples.begin(), s.samples.end());
  const double spoken = double(audio.size()) / batch[0].sampleRate;
  audio.resize(size_t(60.0 * batch[0].sampleRate), 0.0f);
  const std::vector<float> pcm = resampleMono(audio, batch[0].sampleRate, 16000);

  // Features, best of 3.
  double features = 1e9;
  size_t frames = 0;
  for (int r = 0; r < 3; ++r) {
    t0 = std::chrono::steady_clock::now();
    frames = speechFeatures(pcm, 30, 1).rows();
    features = std::min(features, secondsSince(t0));
  }
  // The bare FFTs: 3 windows (t, t +- 20 ms) of 400 samples, padded to 512, per frame.
  std::vector<float> in(512, 0.0f);
  std::vector<fftwf_complex> out(257);
  fftwf_plan plan = fftwf_plan_dft_r2c_1d(512, in.data(), out.data(), FFTW_ESTIMATE);
  double fft = 1e9;
  for (int r = 0; r < 3; ++r) {
    t0 = std::chrono::steady_clock::now();
    for (size_t f = 0; f < frames * 3; ++f) {
      const size_t at = (f * 177) % (pcm.size() - 400);
      std::copy_n(pcm.data() + at, 400, in.data());
      fftwf_execute(plan);
    }
    fft = std::min(fft, secondsSince(t0));
  }
  fftwf_destroy_plan(plan);
  std::printf("features, 60 s of audio (%zu frames at 30 fps): %.3f s (target < 0.5 s); bare FFTs %.3f s, ratio %.1fx\n",
              frames, features, fft, features / fft);

  // dataset synth.
  const MorphableModel model = makeBuiltinHead();
  SyntheticDatasetOptions o;
  const auto& styles = builtinSpeakerStyles();
  o.speakers.assign(styles.begin(), styles.begin() + std::min<long>(speakers, long(styles.size())));
  o.minutesPerSpeaker = minutes;
  const std::string dir = (std::filesystem::temp_directory_path() / ("bench_dataset_" + std::to_string(getpid()))).string();
  t0 = std::chrono::steady_clock::now();
  const DatasetInfo info = buildSyntheticDataset(dir, model, "builtin", o, SynthMode::Create, {});
  const double synth = secondsSince(t0);
  double made = 0;
  for (const DatasetSpeaker& s : info.speakers) {
    for (const DatasetClip& c : s.clips) made += double(c.frames) / info.fps();
  }
  std::filesystem::remove_all(dir);
  const double espeakOnly = speakSeconds / spoken * made;
  std::printf("dataset synth, %zu speakers x %.0f min (%.1f min of speech): %.1f s (target < 600 s), "
              "%.0fx real time; espeak-ng alone for as much speech %.1f s, ratio %.2fx\n",
              info.speakers.size(), minutes, made / 60, synth, made / synth, espeakOnly, synth / espeakOnly);
  return 0;
}
