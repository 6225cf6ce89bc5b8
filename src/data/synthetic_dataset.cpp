#include "src/data/synthetic_dataset.h"

#include <algorithm>
#include <cmath>

#include "src/audio/phonetic_features.h"
#include "src/audio/resample.h"
#include "src/audio/speech_features.h"
#include "src/core/error.h"
#include "src/core/random.h"
#include "src/data/sentence_generator.h"
#include "src/data/speech_augmentation.h"
#include "src/data/speech_synthesizer.h"
#include "src/data/synthetic_motion.h"
#include "src/data/visemes.h"

namespace posetalk {
namespace {


int expressionIndex(const MorphableModel& model, const char* name) {
  const auto& n = model.expressionNames;
  const auto it = std::find(n.begin(), n.end(), name);
  return it == n.end() ? -1 : int(it - n.begin());
}

}  // namespace

std::vector<float> syntheticIdentity(const SpeakerStyle& style, int identityDims) {
  Random random(uint64_t(style.identitySeed), "identity");
  std::vector<float> id(static_cast<size_t>(identityDims));
  for (float& x : id) x = float(style.identityScale * std::clamp(random.normal(), -2.5, 2.5));
  return id;
}

SyntheticClip synthesizeClip(const SpeakerStyle& style, const MorphableModel& model, double seconds,
                             const SyntheticDatasetOptions& options, uint64_t clipSeed) {
  SyntheticClip clip;
  Random random(clipSeed);
  SpeechVoice voice;
  voice.name = style.voice;
  voice.wordsPerMinute = style.wordsPerMinute;
  voice.pitch = style.pitch;
  voice.pitchRange = style.pitchRange;
  if (options.varyVoices) {
    // Half the clips in the style's own voice, the rest in any English
    // accent and variant espeak-ng ships, a little higher or lower: the
    // lips must follow the phones whoever speaks them.
    Random pick(clipSeed, "voice");
    static const std::vector<std::string> variants = espeakVariants();
    static const char* const accents[] = {"en-us", "en", "en-gb-x-rp", "en-gb-scotland", "en-029", "en-gb-x-gbclan",
                                          "en-gb-x-gbcwmd"};
    if (!variants.empty() && pick.chance(0.5)) {
      voice.name = std::string(accents[pick.below(std::size(accents))]) + "+" + variants[pick.below(variants.size())];
      voice.pitch = std::clamp(voice.pitch + int(pick.uniform(-15, 15)), 0, 100);
    }
  }
  clip.voice = voice.name;

  // Utterances separated by pauses until the clip is long enough. They are
  // planned in batches sized from the speaking rate, each batch spoken by
  // one espeak-ng process; what a batch speaks beyond the length is unused.
  std::vector<float> audio;
  std::vector<SpeechEvent> events;
  int rate = 0;
  auto spoken = [&] { return rate ? double(audio.size()) / rate : 0.0; };
  while (spoken() < seconds) {
    std::vector<std::string> texts;
    std::vector<double> pauses;
    double planned = 0;
    while (planned < 1.2 * (seconds - spoken()) + 2) {
      std::string text;
      const int sentences = style.sentencesMin + int(random.below(size_t(style.sentencesMax - style.sentencesMin + 1)));
      for (int k = 0; k < sentences; ++k) text += (k ? " " : "") + randomSentence(random);
      pauses.push_back(random.uniform(style.pauseMin, style.pauseMax));
      // ~6 characters a word, plus espeak-ng's own pauses at punctuation.
      planned += pauses.back() + double(text.size()) / 6.0 / style.wordsPerMinute * 60.0 * 1.15;
      texts.push_back(std::move(text));
    }
    const std::vector<Speech> batch = synthesizeSpeechBatch(texts, voice);
    for (size_t k = 0; k < batch.size() && spoken() < seconds; ++k) {
      // The utterance that ends nearest the length is the clip's last.
      const double length = pauses[k] + double(batch[k].samples.size()) / batch[k].sampleRate;
      if (spoken() > 0 && spoken() + 0.5 * length > seconds) {
        audio.resize(size_t(std::ceil(seconds * rate)), 0.0f);  // the rest of the clip is a pause
        break;
      }
      rate = batch[k].sampleRate;
      audio.insert(audio.end(), size_t(pauses[k] * rate), 0.0f);
      const double offset = spoken();
      for (SpeechEvent e : batch[k].events) {
        e.seconds += offset;
        events.push_back(e);
      }
      audio.insert(audio.end(), batch[k].samples.begin(), batch[k].samples.end());
      clip.transcript += texts[k] + "\n";
    }
  }
  audio.insert(audio.end(), size_t(style.pauseMin * rate), 0.0f);  // end in silence
  clip.audio16k = resampleMono(audio, rate, 16000);
  const double end = double(audio.size()) / rate;

  ClipArrays& a = clip.arrays;
  // The motion follows the clean speech's prosody (the person hears
  // themselves, not the telephone line); the models get what the channel let through.
  const NpyArray prosody = speechFeatures(clip.audio16k, options.fpsNum, options.fpsDen);
  if (options.augment) {
    const SpeechChannel channel = drawSpeechChannel(clipSeed);
    clip.audio16k = applySpeechChannel(clip.audio16k, channel, clipSeed);
    clip.channel = channel.describe();
  }
  a.features = featuresOfType(options.featureType, clip.audio16k, options.fpsNum, options.fpsDen);
  const size_t frames = a.features.rows();
  const double fps = double(options.fpsNum) / options.fpsDen;
  POSETALK_CHECK(prosody.rows() == frames);

  SyntheticMotion motion = speechDrivenMotion(style, events, prosody, fps, random);
  const std::vector<HeadPose> tracked = options.jitter ? addTrackerJitter(motion.poses, style, random) : motion.poses;
  a.posesClean = posesToNpy(motion.poses);
  a.posesTracked = posesToNpy(tracked);
  a.poses = posesToNpy(gaussianFilterPoses(tracked, 3, 1.5));

  // Coefficients: the speaker's identity, then visemes + blinks + brows.
  const auto id = syntheticIdentity(style, model.identityCount());
  const size_t ne = size_t(model.expressionCount()), width = id.size() + ne;
  const std::vector<float> mouth =
      visemeCoefficients(events, end, model.expressionNames, fps, frames, style.articulation);
  const int blinkL = expressionIndex(model, "eyeBlink_L"), blinkR = expressionIndex(model, "eyeBlink_R");
  const int brow = expressionIndex(model, "browInnerUp");
  a.coefficients.shape = {frames, width};
  a.coefficients.data.resize(frames * width);
  for (size_t i = 0; i < frames; ++i) {
    float* row = &a.coefficients.data[i * width];
    std::copy(id.begin(), id.end(), row);
    float* e = row + id.size();
    std::copy_n(&mouth[i * ne], ne, e);
    for (int k : {blinkL, blinkR}) {
      if (k >= 0) e[k] = motion.blink[i];
    }
    if (brow >= 0) e[brow] = std::min(1.0f, e[brow] + float(style.browOnStress) * motion.nod[i]);
  }
  return clip;
}

DatasetInfo buildSyntheticDataset(const std::string& dir, const MorphableModel& model, const std::string& modelName,
                                  const SyntheticDatasetOptions& o, SynthMode mode,
                                  const std::function<void(double, double)>& progress) {
  if (o.speakers.empty()) fail("dataset synth: no speakers");
  if (o.minutesPerSpeaker <= 0) failUsage("--minutes {}: expected a positive number", o.minutesPerSpeaker);
  DatasetInfo settings;
  settings.fpsNum = o.fpsNum, settings.fpsDen = o.fpsDen;
  settings.model = modelName;
  settings.identityDims = model.identityCount();
  settings.expressionDims = model.expressionCount();
  settings.expressionNames = model.expressionNames;
  settings.splitSeed = o.seed;
  settings.featureType = o.featureType;
  settings.featureDims = featureDimsOfType(o.featureType);
  settings.createdBy = "posetalk " POSETALK_VERSION;
  DatasetBuilder builder = mode == SynthMode::Extend ? DatasetBuilder::extend(dir, settings)
                                                    : DatasetBuilder::create(dir, settings, mode == SynthMode::Replace);
  if (mode == SynthMode::Extend) {
    const DatasetInfo& info = builder.info();
    if (info.fpsNum * int64_t(o.fpsDen) != int64_t(o.fpsNum) * info.fpsDen) {
      fail("--into {}: the dataset is at {:.3f} fps, --fps asks for {:.3f}", dir, info.fps(), double(o.fpsNum) / o.fpsDen);
    }
    if (info.featureType != o.featureType) {
      fail("--into {}: the dataset's features are {}, this synthesis would make {} (--features)", dir, info.featureType,
           o.featureType);
    }
    if (info.model != modelName || info.identityDims != settings.identityDims ||
        info.expressionDims != settings.expressionDims) {
      fail("--into {}: the dataset's coefficients drive model {} ({} + {}), --model is {} ({} + {})", dir, info.model,
           info.identityDims, info.expressionDims, modelName, settings.identityDims, settings.expressionDims);
    }
    for (const SpeakerStyle& style : o.speakers) {
      if (info.speaker(style.name)) fail("--into {}: already has a speaker {}; nothing was added", dir, style.name);
    }
  }

  const double total = o.minutesPerSpeaker * 60.0;
  const int clips = std::max(1, int(std::lround(total / o.clipSeconds)));
  const double totalAll = total * double(o.speakers.size());
  double done = 0;
  for (const SpeakerStyle& style : o.speakers) {
    for (int k = 0; k < clips; ++k) {
      const std::string name = "clip" + std::string(k < 9 ? "0" : "") + std::to_string(k + 1);
      const uint64_t seed = mix64(o.seed) ^ hashString(style.name + "/" + name);
      SyntheticClip c;
      try {
        c = synthesizeClip(style, model, total / clips, o, seed);
      } catch (const Error& e) {
        fail("{} (speaker {}): {}", style.file, style.name, e.what());
      }
      std::map<std::string, std::string> source = {{"generator", "posetalk " POSETALK_VERSION " dataset synth"},
                                                   {"speech", espeakVersion() + ", voice " + c.voice},
                                                   {"channel", c.channel.empty() ? "clean" : c.channel},
                                                   {"seed", std::to_string(o.seed)},
                                                   {"tracker_jitter", o.jitter ? "yes" : "no"}};
      builder.addClip(style.name, name, c.audio16k, c.arrays, source, true, style.json, {{"transcript.txt", c.transcript}});
      done += total / clips;
      if (progress) progress(done, totalAll);
    }
  }
  return builder.commit();
}

}  // namespace posetalk
