// src/data datasets, synthetic speakers and tracker import; src/eval's
// dataset checks. The CLI's bad-input answers for `dataset` are here too.
#include <gtest/gtest.h>
#include <fmt/format.h>
#include <matio.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <functional>
#include <map>

#include "src/core/error.h"
#include "src/core/npy.h"
#include "src/core/random.h"
#include "src/audio/phonetic_features.h"
#include "src/data/dataset.h"
#include "src/data/pose_preprocessing.h"
#include "src/data/speaker_style.h"
#include "src/data/synthetic_dataset.h"
#include "src/data/synthetic_motion.h"
#include "src/data/tracker_import.h"
#include "src/data/visemes.h"
#include "src/eval/dataset_checks.h"
#include "src/face/builtin_head.h"
#include "tests/test_support.h"

namespace posetalk {
namespace {

namespace fs = std::filesystem;
using test::posetalk;
using test::quote;
using test::ScratchDir;

const MorphableModel& head() {
  static const MorphableModel m = makeBuiltinHead();
  return m;
}

const SpeakerStyle& style(const std::string& name) {
  for (const SpeakerStyle& s : builtinSpeakerStyles()) {
    if (s.name == name) return s;
  }
  throw std::runtime_error("no built-in speaker " + name);
}

int column(const std::vector<std::string>& names, const char* name) {
  return int(std::find(names.begin(), names.end(), name) - names.begin());
}

std::string listing(const std::string& dir) {
  std::string out;
  for (const auto& e : fs::recursive_directory_iterator(dir)) out += e.path().string() + "\n";
  return out;
}

TEST(Splits, SevenOneTwoByClipDeterministicBySeed) {
  std::vector<std::string> names;
  for (int i = 0; i < 20; ++i) names.push_back("clip" + std::to_string(i));
  const auto a = assignSplits(names, 7), b = assignSplits(names, 7), c = assignSplits(names, 8);
  EXPECT_EQ(a, b);
  EXPECT_NE(a, c);
  EXPECT_EQ(std::count(a.begin(), a.end(), Split::Train), 14);
  EXPECT_EQ(std::count(a.begin(), a.end(), Split::Validation), 2);
  EXPECT_EQ(std::count(a.begin(), a.end(), Split::Test), 4);
  // A clip's split depends on the names, not their order.
  std::vector<std::string> reversed(names.rbegin(), names.rend());
  const auto r = assignSplits(reversed, 7);
  for (size_t i = 0; i < names.size(); ++i) EXPECT_EQ(a[i], r[names.size() - 1 - i]);
  // Three clips: one of each.
  const auto small = assignSplits({"x", "y", "z"}, 1);
  EXPECT_EQ(std::count(small.begin(), small.end(), Split::Test), 1);
  EXPECT_EQ(std::count(small.begin(), small.end(), Split::Validation), 1);
}

TEST(Visemes, ClosureRoundingAndOpeningFollowThePhonemes) {
  const auto& names = head().expressionNames;
  // "p a: m u: _" : a bilabial, an open vowel, a bilabial, a rounded vowel, a pause.
  const std::vector<SpeechEvent> events = {
      {SpeechEvent::Phoneme, 0.50, "p"},  {SpeechEvent::Phoneme, 0.60, "A:"}, {SpeechEvent::Phoneme, 0.85, "m"},
      {SpeechEvent::Phoneme, 0.95, "u:"}, {SpeechEvent::Phoneme, 1.20, "_:"}};
  const double fps = 100;  // a frame every 10 ms
  const size_t frames = 200;
  const std::vector<float> c = visemeCoefficients(events, 2.0, names, fps, frames);
  const size_t n = names.size();
  auto at = [&](double t, const char* name) { return c[size_t(std::lround(t * fps)) * n + size_t(column(names, name))]; };
  EXPECT_LT(at(0.2, "jawOpen"), 0.005f);  // before speech: rest
  EXPECT_GT(at(0.72, "jawOpen"), 0.45f);                     // open vowel
  EXPECT_LT(at(0.90, "jawOpen"), 0.1f * at(0.72, "jawOpen"));  // /m/ between vowels raises the jaw...
  EXPECT_NEAR(at(0.90, "mouthClose"), at(0.90, "jawOpen"), 1e-4);  // ...and the lips meet
  EXPECT_GT(at(0.90, "mouthPress"), 0.3f);
  EXPECT_GT(at(1.08, "mouthPucker"), 0.5f);  // rounded vowel
  EXPECT_LT(at(0.72, "mouthPucker"), 0.05f);
  // Coarticulation: the lips start rounding before /u:/ begins.
  EXPECT_GT(at(0.93, "mouthPucker"), at(0.80, "mouthPucker") + 0.05f);
  EXPECT_LT(at(1.9, "jawOpen"), 0.01f);  // back to rest in the pause
}

TEST(SyntheticSpeaker, ClipIsDeterministicAndTheFilterRemovesJitter) {
  SyntheticDatasetOptions o;
  const SyntheticClip a = synthesizeClip(style("ada"), head(), 20, o, 42);
  const SyntheticClip b = synthesizeClip(style("ada"), head(), 20, o, 42);
  EXPECT_EQ(a.audio16k, b.audio16k);
  EXPECT_EQ(a.arrays.posesTracked.data, b.arrays.posesTracked.data);
  EXPECT_EQ(a.arrays.coefficients.data, b.arrays.coefficients.data);
  const SyntheticClip c = synthesizeClip(style("ada"), head(), 20, o, 43);
  EXPECT_NE(a.transcript, c.transcript);

  const size_t t = a.arrays.poses.rows();
  ASSERT_GE(double(t), 20 * 30.0);
  EXPECT_EQ(a.arrays.features.rows(), t);
  EXPECT_NEAR(double(a.audio16k.size()) / 16000.0 * 30.0, double(t), 1.0);
  // Fig. 4: Eq. 1's filter removes the tracker's jitter: the frame-to-frame
  // motion of the filtered poses is much closer to the truth's than the
  // tracked poses' is, and the filter does not delay the motion.
  for (int d : {0, 1, 2, 3}) {
    auto at = [&](const NpyArray& p, size_t i) { return double(p.data[i * 6 + size_t(d)]); };
    double tracked = 0, filtered = 0;
    for (size_t i = 1; i < t; ++i) {
      const double truth = at(a.arrays.posesClean, i) - at(a.arrays.posesClean, i - 1);
      tracked += std::pow(at(a.arrays.posesTracked, i) - at(a.arrays.posesTracked, i - 1) - truth, 2);
      filtered += std::pow(at(a.arrays.poses, i) - at(a.arrays.poses, i - 1) - truth, 2);
    }
    EXPECT_LT(filtered, 0.25 * tracked) << "pose dimension " << d;
    auto lagError = [&](int lag) {
      double e = 0;
      for (size_t i = 5; i + 5 < t; ++i) e += std::pow(at(a.arrays.poses, size_t(long(i) + lag)) - at(a.arrays.posesClean, i), 2);
      return e;
    };
    EXPECT_LT(lagError(0), lagError(1)) << "pose dimension " << d;
    EXPECT_LT(lagError(0), lagError(-1)) << "pose dimension " << d;
  }
}

TEST(SyntheticSpeaker, MouthOpensWithTheSoundAtZeroLag) {
  SyntheticDatasetOptions o;
  o.augment = false;  // the speaker's own sound (a room's reverberation would smear the energy)
  const SyntheticClip clip = synthesizeClip(style("chen"), head(), 30, o, 5);
  const auto& x = clip.arrays;
  const size_t t = x.features.rows(), width = x.coefficients.cols(), fd = x.features.cols();
  ASSERT_EQ(fd, size_t(kPhoneticFeatureDims));
  const size_t jaw = size_t(head().identityCount() + column(head().expressionNames, "jawOpen"));
  std::vector<double> energy(t), jawOpen(t);
  // The relative energy the models hear (column 40).
  for (size_t i = 0; i < t; ++i) energy[i] = x.features.data[i * fd + 40], jawOpen[i] = x.coefficients.data[i * width + jaw];
  auto corr = [&](int lag) {
    double sa = 0, sb = 0, saa = 0, sbb = 0, sab = 0, n = 0;
    for (size_t i = 10; i + 10 < t; ++i) {
      const double a = energy[i], b = jawOpen[size_t(long(i) + lag)];
      sa += a, sb += b, saa += a * a, sbb += b * b, sab += a * b, ++n;
    }
    return (sab - sa * sb / n) / std::sqrt((saa - sa * sa / n) * (sbb - sb * sb / n));
  };
  int best = 0;
  for (int lag = -6; lag <= 6; ++lag) {
    if (corr(lag) > corr(best)) best = lag;
  }
  EXPECT_LE(std::abs(best), 1) << "mouth and sound are " << best << " frames apart";
  // 0.39 since the jaw rises at /p b m/ (an /m/ sounds with the jaw nearly
  // shut); a mouth that ignored the sound would sit near 0.
  EXPECT_GT(corr(best), 0.35);
}

TEST(SpeakerStyle, BuiltInsParseAndDifferAndBadKeysAreNamed) {
  ASSERT_GE(builtinSpeakerStyles().size(), 5u);
  std::map<std::string, int> voices;
  for (const SpeakerStyle& s : builtinSpeakerStyles()) voices[s.voice]++;
  EXPECT_EQ(voices.size(), builtinSpeakerStyles().size());  // a distinct voice each
  try {
    parseSpeakerStyle(R"({"nod": {"amplitude": 3}})", "mine.json", "mine");
    FAIL() << "a misspelt key was accepted";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("mine.json: unknown key nod.amplitude"), std::string::npos) << e.what();
  }
  try {
    parseSpeakerStyle(R"({"nod": {"probability": 3}})", "mine.json", "mine");
    FAIL() << "a probability of 3 was accepted";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("nod.probability"), std::string::npos) << e.what();
  }
}

// Speech laid out by hand for speechDrivenMotion: words of a consonant and
// a vowel of the given length, one every `spacing` seconds from `start`, a
// clause end after every `clause` words (0: none) and a pause at the end;
// speech29 feature rows with F0 = f0(t) semitones, voiced in the words.
struct HandSpeech {
  std::vector<SpeechEvent> events;
  NpyArray features;
};
HandSpeech handSpeech(const std::vector<double>& vowels, double start, double spacing, size_t clause,
                      const std::function<double(double)>& f0, double seconds) {
  HandSpeech h;
  for (size_t w = 0; w < vowels.size(); ++w) {
    const double t = start + spacing * double(w);
    if (clause > 0 && w > 0 && w % clause == 0) h.events.push_back({SpeechEvent::ClauseEnd, t - 0.01, ""});
    h.events.push_back({SpeechEvent::WordStart, t, ""});
    h.events.push_back({SpeechEvent::Phoneme, t, "t"});
    h.events.push_back({SpeechEvent::Phoneme, t + 0.05, "a"});
    h.events.push_back({SpeechEvent::Phoneme, t + 0.05 + vowels[w], "n"});
  }
  const double end = start + spacing * double(vowels.size());
  h.events.push_back({SpeechEvent::Phoneme, end, "_:"});
  const size_t frames = size_t(seconds * 30);
  h.features.shape = {frames, 29};
  h.features.data.assign(frames * 29, 0.0f);
  for (size_t i = 0; i < frames; ++i) {
    const double t = double(i) / 30;
    if (t < start || t > end) continue;
    h.features.data[i * 29 + 27] = float(f0(t));
    h.features.data[i * 29 + 28] = 1.0f;
  }
  return h;
}

// A style whose head does nothing but what `json` turns on.
SpeakerStyle stillStyle(const std::string& json) {
  SpeakerStyle s = parseSpeakerStyle(json, "test.json", "test");
  s.restPitch = s.restYaw = s.restRoll = 0;
  s.speakPitch = s.speakYaw = s.speakRoll = 0;
  s.swayAngle = s.swayTranslation = 0;
  s.blinkRate = 0;
  return s;
}

TEST(SyntheticSpeaker, WithNodProsodyTheProminentStressesGetTheNods) {
  std::vector<double> vowels;
  Random draw(5);
  for (int w = 0; w < 40; ++w) vowels.push_back(draw.uniform(0.08, 0.3));
  const HandSpeech h = handSpeech(vowels, 0.5, 0.6, 0, [](double) { return 0.0; }, 26);
  // Whether the nodded stresses are exactly the longer vowels (the loudness is the same everywhere).
  auto separated = [&](double prosody) {
    const SpeakerStyle st = stillStyle(fmt::format(
        R"({{"nod": {{"probability": 0.5, "min_interval_s": 0, "prosody": {}}}, "phrase_turn": {{"amplitude_deg": 0}}}})",
        prosody));
    Random random(11);
    const SyntheticMotion m = speechDrivenMotion(st, h.events, h.features, 30, random);
    EXPECT_EQ(m.stressTimes.size(), vowels.size());
    EXPECT_GT(m.nodTimes.size(), 10u);
    EXPECT_LT(m.nodTimes.size(), 30u);
    double shortestNodded = 1e9, longestSkipped = 0;
    for (size_t w = 0; w < vowels.size(); ++w) {
      const double onset = 0.5 + 0.6 * double(w) + 0.05;
      const bool nodded = std::any_of(m.nodTimes.begin(), m.nodTimes.end(), [&](double t) { return std::abs(t - onset) < 1e-6; });
      (nodded ? shortestNodded : longestSkipped) = nodded ? std::min(shortestNodded, vowels[w]) : std::max(longestSkipped, vowels[w]);
    }
    return shortestNodded > longestSkipped;
  };
  EXPECT_TRUE(separated(1.0));
  EXPECT_FALSE(separated(0.0));  // a coin: short vowels get nods too
}

TEST(SyntheticSpeaker, TheHeadFollowsF0OnEveryAxisAndMovesAtPhraseOnsets) {
  const std::vector<double> vowels(30, 0.12);
  auto f0 = [](double t) { return 3 * std::sin(2 * M_PI * t / 2.5); };
  const HandSpeech h = handSpeech(vowels, 1.0, 0.3, 0, f0, 12);
  constexpr double kDeg = 180 / M_PI;
  {
    const SpeakerStyle st = stillStyle(R"({"nod": {"probability": 0}, "phrase_turn": {"amplitude_deg": 0, "roll_per_yaw": 0},
        "pitch_per_semitone_deg": 0.5, "yaw_per_semitone_deg": 0.5, "roll_per_semitone_deg": -0.5})");
    Random random(3);
    const SyntheticMotion m = speechDrivenMotion(st, h.events, h.features, 30, random);
    double sq = 0;
    for (const HeadPose& p : m.poses) {
      EXPECT_FLOAT_EQ(p.yaw, p.pitch);
      EXPECT_FLOAT_EQ(p.roll, -p.pitch);
      sq += double(p.pitch) * p.pitch;
    }
    EXPECT_GT(std::sqrt(sq / double(m.poses.size())) * kDeg, 0.4);  // F0 moved the head
  }
  {
    const SpeakerStyle st = stillStyle(R"({"nod": {"probability": 0}, "phrase_turn": {"amplitude_deg": 0}, "pitch_per_semitone_deg": 0,
        "phrase_onset": {"pitch_deg": -4, "yaw_deg": 2, "lead_s": 0.2, "decay_s": 1.5}})");
    Random random(3);
    const SyntheticMotion m = speechDrivenMotion(st, h.events, h.features, 30, random);
    EXPECT_EQ(m.poses[20].pitch, 0.0f);                       // 0.33 s before the voice: still
    EXPECT_NEAR(m.poses[27].pitch * kDeg, -2.0, 0.3);         // 0.1 s before: half way up
    EXPECT_NEAR(m.poses[30].pitch * kDeg, -4.0, 1e-3);        // at the onset
    EXPECT_NEAR(m.poses[75].pitch * kDeg, -4.0 * std::exp(-1.0), 1e-3);  // one decay later
    EXPECT_NEAR(m.poses[75].yaw * kDeg, 2.0 * std::exp(-1.0), 1e-3);
  }
}

TEST(SyntheticSpeaker, TurnsAlternateSidesAtTheStylesOdds) {
  const std::vector<double> vowels(60, 0.1);  // 12 s of words, a clause every 2 s
  const HandSpeech h = handSpeech(vowels, 1.0, 0.2, 10, [](double) { return 0.0; }, 15);
  auto sides = [&](double alternation) {
    const SpeakerStyle st = stillStyle(fmt::format(
        R"({{"nod": {{"probability": 0}}, "pitch_per_semitone_deg": 0,
            "phrase_turn": {{"amplitude_deg": 4, "bias_deg": 1, "time_constant_s": 0.2, "alternation": {}}}}})", alternation));
    Random random(9);
    const SyntheticMotion m = speechDrivenMotion(st, h.events, h.features, 30, random);
    std::string s;  // the side of the bias at the end of each clause
    for (int c = 0; c < 6; ++c) s += m.poses[size_t((1.0 + 2.0 * c + 1.9) * 30)].yaw * 180 / M_PI > 1 ? 'R' : 'L';
    return s;
  };
  EXPECT_TRUE(sides(1.0) == "LRLRLR" || sides(1.0) == "RLRLRL") << sides(1.0);
  EXPECT_TRUE(sides(0.0) == "LLLLLL" || sides(0.0) == "RRRRRR") << sides(0.0);
}

// Two built-in speakers and one whose head ignores the speech: the checks
// pass for the first two and the coupling check fails for the third.
TEST(DatasetChecks, TableOneAndSeparabilityOnASmallSyntheticSet) {
  ScratchDir dir;
  SyntheticDatasetOptions o;
  o.speakers = {style("ada"), style("boris"),
                parseSpeakerStyle(R"({"amplitude": 0, "sway": {"angle_deg": 1.5, "time_constant_s": 0.7}})", "deaf.json",
                                  "deaf")};
  o.minutesPerSpeaker = 3;
  o.clipSeconds = 20;
  const std::string path = dir / "ds";
  const DatasetInfo info = buildSyntheticDataset(path, head(), "builtin", o, SynthMode::Create, {});
  const DatasetInfo read = readDataset(path);
  ASSERT_EQ(read.speakers.size(), 3u);
  EXPECT_EQ(read.speakers[0].clips.size(), 9u);
  EXPECT_EQ(read.identityDims, head().identityCount());
  EXPECT_EQ(read.features.mean.size(), size_t(kPhoneticFeatureDims));
  EXPECT_EQ(read.featureType, kPhoneticFeatureType);
  for (const DatasetSpeaker& s : read.speakers) {
    std::vector<std::string> names;
    for (const DatasetClip& c : s.clips) names.push_back(c.name);
    const auto splits = assignSplits(names, 0);
    for (size_t k = 0; k < s.clips.size(); ++k) {
      EXPECT_EQ(s.clips[k].split, splits[k]);
      const ClipArrays a = readClip(path, read, s, s.clips[k]);
      EXPECT_EQ(a.poses.rows(), s.clips[k].frames);
    }
  }
  const auto coupling = checkAudioPoseCoupling(path, read);
  ASSERT_EQ(coupling.size(), 3u);
  EXPECT_TRUE(coupling[0].passed()) << "ada AUC " << coupling[0].auc;
  EXPECT_TRUE(coupling[1].passed()) << "boris AUC " << coupling[1].auc;
  EXPECT_FALSE(coupling[2].passed()) << "a head that ignores speech passed with AUC " << coupling[2].auc;
  EXPECT_LT(coupling[2].auc, 0.65);
  const SeparabilityScore sep = checkSpeakerSeparability(path, read);
  EXPECT_TRUE(sep.passed()) << "accuracy " << sep.accuracy;
  // The published measures: ada nods on her accents and lifts her chin at
  // phrases (pitch her strongest axis, as Graf et al. found for real heads);
  // boris turns more; the deaf speaker's sway has no phrases' structure.
  const auto motion = headMotionStatistics(path, read);
  ASSERT_EQ(motion.size(), 3u);
  for (const HeadMotionStatistics& m : motion) {
    EXPECT_GE(m.phrases, 10u) << m.speaker;
    EXPECT_GT(m.speechMinutes, 1.0) << m.speaker;
    EXPECT_LT(m.speechMinutes, 3.5) << m.speaker;
    EXPECT_GT(m.speed95, m.speedMean) << m.speaker;
  }
  EXPECT_GT(motion[0].phraseStd[0], 1.5 * motion[0].phraseStd[1]);
  EXPECT_GT(motion[0].nodsPerMinute, 40);
  EXPECT_GT(motion[0].nodsPerMinute, 1.5 * motion[1].nodsPerMinute);
  EXPECT_GT(motion[1].phraseStd[1], motion[0].phraseStd[1]);
}

TEST(DatasetCli, SynthIsDeterministicAndRefusesToOverwrite) {
  ScratchDir dir;
  const std::string a = dir / "a", b = dir / "b";
  const std::string args = " --speakers 2 --minutes 0.4 --clip-seconds 8 -q --seed 3";
  ASSERT_EQ(posetalk("dataset synth -o " + quote(a) + args).exitCode, 0);
  ASSERT_EQ(posetalk("dataset synth -o " + quote(b) + args).exitCode, 0);
  for (const char* f : {"ada/clip01/audio.wav", "ada/clip01/poses.npy", "boris/clip03/coefficients.npy", "dataset.json"}) {
    EXPECT_EQ(test::readFile(a + "/" + f), test::readFile(b + "/" + f)) << f;
  }
  const auto again = posetalk("dataset synth -o " + quote(a) + args);
  EXPECT_EQ(again.exitCode, 1);
  EXPECT_NE(again.err.find("already exists"), std::string::npos) << again.err;
  EXPECT_EQ(posetalk("dataset synth -o " + quote(a) + " --force --speakers 1 --minutes 0.2 -q").exitCode, 0);
  EXPECT_EQ(readDataset(a).speakers.size(), 1u);
  EXPECT_EQ(dir.list().size(), 2u);  // no staging folders left
  const auto info = posetalk("dataset info --data " + quote(a));
  EXPECT_NE(info.out.find("ada"), std::string::npos);
}

TEST(DatasetCli, SynthIntoAddsSpeakersAndKeepsTheOnesThere) {
  ScratchDir dir;
  const std::string a = dir / "a";
  ASSERT_EQ(posetalk("dataset synth -o " + quote(a) + " --speakers 1 --minutes 0.3 --clip-seconds 6 -q").exitCode, 0);
  const std::string before = test::readFile(a + "/ada/clip01/poses.npy");
  const std::string manifest = test::readFile(a + "/dataset.json");
  const DatasetInfo first = readDataset(a);
  // A built-in speaker by name; the clips already there keep their split.
  const auto added = posetalk("dataset synth --into " + quote(a) + " --style fay --minutes 0.3 --clip-seconds 6 -q");
  ASSERT_EQ(added.exitCode, 0) << added.err;
  const DatasetInfo info = readDataset(a);
  ASSERT_EQ(info.speakerNames(), (std::vector<std::string>{"ada", "fay"}));
  EXPECT_EQ(test::readFile(a + "/ada/clip01/poses.npy"), before);
  ASSERT_EQ(info.speaker("ada")->clips.size(), 3u);
  for (size_t k = 0; k < 3; ++k) EXPECT_EQ(info.speaker("ada")->clips[k].split, first.speaker("ada")->clips[k].split);
  EXPECT_EQ(info.speaker("fay")->clips.size(), 3u);
  const std::string now = test::readFile(a + "/dataset.json");
  for (const auto& [args, message] : std::vector<std::pair<std::string, std::string>>{
           {"--style fay", "already has a speaker fay"},
           {"--style boris --fps 25", "the dataset is at 30.000 fps"},
           {"--style boris --force", "--force: only with -o"}}) {
    const auto bad = posetalk("dataset synth --into " + quote(a) + " " + args + " --minutes 0.2 -q");
    EXPECT_EQ(bad.exitCode, 1) << args;
    EXPECT_NE(bad.err.find(message), std::string::npos) << args << ": " << bad.err;
    EXPECT_EQ(test::readFile(a + "/dataset.json"), now) << args;
  }
  EXPECT_NE(now, manifest);
  const auto neither = posetalk("dataset synth --speakers 1");
  EXPECT_EQ(neither.exitCode, 1);
  EXPECT_NE(neither.err.find("give -o DIR"), std::string::npos) << neither.err;
  EXPECT_EQ(dir.list().size(), 1u);  // no staging folders left
}

// --- import -----------------------------------------------------------------

struct ImportFixture {
  ScratchDir dir;
  std::string video = dir / "talk.mp4", csv = dir / "talk.csv", coeffs = dir / "coeffs";

  // 4 s at 30 fps with a tone; OpenFace CSV with 120 rows where frames
  // 61-65 were lost (success 0); Deep3DFaceRecon .mat files per frame.
  ImportFixture() {
    test::ffmpeg("-f lavfi -i testsrc=size=64x64:rate=30 -f lavfi -i sine=frequency=300:sample_rate=16000 -t 4 "
                 "-c:v libx264 -pix_fmt yuv420p -c:a aac -shortest " + quote(video));
    writeCsv(120, [](std::ostream& row, int f) { row << f << "," << (f - 1) / 30.0 << ",0.98," << ((f >= 61 && f <= 65) ? 0 : 1); });
    fs::create_directory(coeffs);
    for (int f = 1; f <= 120; ++f) writeMat(coeffs + "/frame_" + std::to_string(f) + ".mat", f, 80, 64);
  }
  template <typename Lead>
  void writeCsv(int rows, Lead lead, const std::string& header = "frame, timestamp, confidence, success, pose_Tx, pose_Ty, pose_Tz, pose_Rx, pose_Ry, pose_Rz") {
    std::ofstream f(csv);
    f << header << "\n";
    for (int i = 1; i <= rows; ++i) {
      lead(f, i);
      f << "," << 0.1 * i << "," << -2.0 << "," << 600 + 0.01 * i << "," << 0.001 * i << "," << 0.02 << "," << -0.01 << "\n";
    }
  }
  static void writeMat(const std::string& path, int frame, size_t id, size_t exp, bool withExp = true, size_t angle = 3) {
    mat_t* mat = Mat_CreateVer(path.c_str(), nullptr, MAT_FT_MAT5);
    auto put = [&](const char* name, size_t n, float base) {
      std::vector<float> v(n);
      for (size_t k = 0; k < n; ++k) v[k] = base + 0.001f * float(k);
      size_t dims[2] = {1, n};
      matvar_t* var = Mat_VarCreate(name, MAT_C_SINGLE, MAT_T_SINGLE, 2, dims, v.data(), 0);
      Mat_VarWrite(mat, var, MAT_COMPRESSION_NONE);
      Mat_VarFree(var);
    };
    put("id", id, 1.0f);
    if (withExp) put("exp", exp, float(frame));  // the frame number, to check the order
    put("tex", 80, 0);
    put("angle", angle, 0);
    put("gamma", 27, 0);
    put("trans", 3, 0);
    Mat_Close(mat);
  }
  test::CommandResult import(const std::string& into, const std::string& extra = "") {
    return posetalk("dataset import --video " + quote(video) + " --openface " + quote(csv) + " --coeffs " + quote(coeffs) +
                    " --speaker pat --into " + quote(into) + " " + extra);
  }
};

TEST(DatasetImport, OpenFaceAndDeep3dRoundTripAndCutAtTrackingLoss) {
  ImportFixture fx;
  const std::string ds = fx.dir / "ds";
  const auto r = fx.import(ds);
  ASSERT_EQ(r.exitCode, 0) << r.err;
  const DatasetInfo info = readDataset(ds);
  EXPECT_EQ(info.model, "bfm-deep3dfacerecon");
  EXPECT_EQ(info.identityDims, 80);
  EXPECT_EQ(info.expressionDims, 64);
  EXPECT_EQ(info.fps(), 30.0);
  const DatasetSpeaker& s = info.speakers.at(0);
  ASSERT_EQ(s.clips.size(), 2u);  // cut where tracking was lost
  EXPECT_EQ(s.clips[0].frames, 60u);
  EXPECT_EQ(s.clips[1].frames, 55u);
  const ClipArrays second = readClip(ds, info, s, s.clips[1]);
  // Frame 66 opens the second clip: its pose and its .mat's exp.
  EXPECT_FLOAT_EQ(second.posesTracked.data[3], 0.1f * 66);           // tx
  EXPECT_FLOAT_EQ(second.posesTracked.data[0], 0.001f * 66);         // pitch (pose_Rx)
  EXPECT_FLOAT_EQ(second.coefficients.data[80], 66.0f);              // exp[0]
  EXPECT_FLOAT_EQ(second.coefficients.data[144 * 54 + 80], 120.0f);  // the last frame
  EXPECT_EQ(second.features.rows(), 55u);
  // The clip's audio is its stretch of the video's sound track.
  const auto audio = test::probe(clipPath(ds, "pat", s.clips[1].name) + "/audio.wav");
  ASSERT_NE(audio.find("audio"), nullptr);
  EXPECT_NEAR(audio.find("audio")->durationSeconds, 55 / 30.0, 0.01);

  // A second video of the same speaker joins the dataset; the same one again is refused.
  fs::rename(fx.video, fx.dir / "more.mp4");
  fx.video = fx.dir / "more.mp4";
  ASSERT_EQ(fx.import(ds).exitCode, 0);
  EXPECT_EQ(readDataset(ds).speakers.at(0).clips.size(), 4u);
  const std::string before = listing(ds);
  const auto twice = fx.import(ds);
  EXPECT_EQ(twice.exitCode, 1);
  EXPECT_NE(twice.err.find("already has a clip more_01"), std::string::npos) << twice.err;
  EXPECT_EQ(listing(ds), before);
}

TEST(DatasetImport, ReadsThe257VectorLayout) {
  ImportFixture fx;
  std::vector<float> all(120 * 257, 0.0f);
  for (size_t t = 0; t < 120; ++t) all[t * 257 + 80] = float(t);  // exp[0]
  writeNpy(fx.dir / "coeffs.npy", all.data(), {120, 257});
  fx.coeffs = fx.dir / "coeffs.npy";
  ASSERT_EQ(fx.import(fx.dir / "ds").exitCode, 0);
  const DatasetInfo info = readDataset(fx.dir / "ds");
  const ClipArrays a = readClip(fx.dir / "ds", info, info.speakers[0], info.speakers[0].clips[1]);
  EXPECT_EQ(a.coefficients.cols(), 144u);
  EXPECT_FLOAT_EQ(a.coefficients.data[80], 65.0f);
}

// Every bad input: one line naming the file and what is wrong, exit 1, and
// the dataset (here: one that exists already) exactly as it was.
TEST(DatasetImport, BadInputsNameTheFileAndLeaveTheDatasetAlone) {
  ImportFixture fx;
  const std::string ds = fx.dir / "ds";
  ASSERT_EQ(fx.import(ds).exitCode, 0);
  fs::rename(fx.video, fx.dir / "other.mp4");
  fx.video = fx.dir / "other.mp4";
  const std::string before = listing(ds) + test::readFile(ds + "/dataset.json");
  auto expectError = [&](const std::string& what, const std::string& needle) {
    const auto r = fx.import(ds);
    EXPECT_EQ(r.exitCode, 1) << what;
    ASSERT_EQ(r.errLines().size(), 1u) << what << ": " << r.err;
    EXPECT_NE(r.err.find(needle), std::string::npos) << what << ": " << r.err;
    EXPECT_EQ(listing(ds) + test::readFile(ds + "/dataset.json"), before) << what;
  };
  auto lead = [](std::ostream& row, int f) { row << f << "," << (f - 1) / 30.0 << ",0.98,1"; };
  fx.writeCsv(120, lead, "frame, timestamp, confidence, success, pose_Tx, pose_Ty, pose_Tz, pose_Rx, pose_Ry");
  expectError("missing column", "talk.csv: no pose_Rz column");
  fx.writeCsv(120, [](std::ostream& row, int f) { row << f << "," << (f - 1) / 30.0 << "," << (f == 7 ? "high" : "0.9") << ",1"; });
  expectError("non-numeric cell", "talk.csv:8: confidence is \"high\"");
  fx.writeCsv(120, [](std::ostream& row, int f) { row << f << "," << (f - 1) / 30.0 << ",0.9," << (f == 9 ? "nan" : "1"); });
  expectError("NaN", "talk.csv:10: success is \"nan\"");
  fx.writeCsv(0, lead);
  expectError("header only", "talk.csv: has a header but no pose rows");
  fx.writeCsv(200, lead);
  fs::remove_all(fx.coeffs);
  fs::create_directory(fx.coeffs);
  for (int f = 1; f <= 200; ++f) ImportFixture::writeMat(fx.coeffs + "/f" + std::to_string(f) + ".mat", f, 80, 64);
  expectError("audio shorter than the poses", "its audio lasts 120 frames (4.00 s at 30.000 fps) but --openface");
  fx.writeCsv(120, lead);
  expectError("coefficients longer than the poses", "has 200 frames but --openface");
  fs::remove_all(fx.coeffs);
  fs::create_directory(fx.coeffs);
  for (int f = 1; f <= 120; ++f) ImportFixture::writeMat(fx.coeffs + "/f" + std::to_string(f) + ".mat", f, 80, 64, f != 50);
  expectError("a .mat without exp", "f50.mat: has no variable exp");
  ImportFixture::writeMat(fx.coeffs + "/f50.mat", 50, 80, 64, true, 2);
  expectError("a .mat with a wrong size", "f50.mat: angle has 2 values, expected 3");
  ImportFixture::writeMat(fx.coeffs + "/f50.mat", 50, 80, 60);
  expectError("a frame with other sizes", "f50.mat: id has 80 and exp 60 values");
  // A version libmatio knows neither as v5 nor as v7.3 (fuzz/corpus/deep3d_mat/regression-10 ran it out of memory).
  ImportFixture::writeMat(fx.coeffs + "/f50.mat", 50, 80, 64);
  {
    std::fstream f(fx.coeffs + "/f50.mat", std::ios::in | std::ios::out | std::ios::binary);
    f.seekp(124);
    f.write("\xff\x01", 2);
  }
  expectError("a .mat of another version", "f50.mat: not a MATLAB v5 or v7.3 .mat file (version 0x01ff)");
}

TEST(DatasetFormat, NewerVersionsAndBrokenManifestsAreRefused) {
  ScratchDir dir;
  const std::string ds = dir / "ds";
  ASSERT_EQ(posetalk("dataset synth -o " + quote(ds) + " --speakers 1 --minutes 0.2 -q").exitCode, 0);
  std::string manifest = test::readFile(ds + "/dataset.json");
  const size_t at = manifest.find("\"version\": 1");
  ASSERT_NE(at, std::string::npos);
  std::ofstream(ds + "/dataset.json") << std::string(manifest).replace(at, 12, "\"version\": 99");
  auto r = posetalk("dataset info --data " + quote(ds));
  EXPECT_EQ(r.exitCode, 1);
  EXPECT_NE(r.err.find("dataset.json: format version 99 is newer than this posetalk reads (1)"), std::string::npos) << r.err;
  std::ofstream(ds + "/dataset.json") << manifest.substr(0, manifest.size() / 2);
  r = posetalk("dataset check --data " + quote(ds));
  EXPECT_EQ(r.exitCode, 1);
  EXPECT_NE(r.err.find("dataset.json: not valid JSON"), std::string::npos) << r.err;
  r = posetalk("dataset info --data " + quote(dir / "nothing"));
  EXPECT_NE(r.err.find("no such dataset folder"), std::string::npos) << r.err;
}

}  // namespace
}  // namespace posetalk
