// posetalk dataset synth | import | check | info: build person-specific
// datasets (src/data) and check that their speakers are worth learning from
// (src/eval).
#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <set>

#include "src/app/commands.h"
#include "src/app/encoding_options.h"
#include "src/audio/phonetic_features.h"
#include "src/core/error.h"
#include "src/core/progress.h"
#include "src/data/dataset.h"
#include "src/data/synthetic_dataset.h"
#include "src/data/tracker_import.h"
#include "src/pipeline/head_video.h"
#include "src/app/vid2vid_frames.h"
#include "src/eval/dataset_checks.h"
#include "src/face/builtin_head.h"
#include "src/face/model_file.h"
#include "src/video/mp4_writer.h"

namespace posetalk {
namespace {

void say(const std::string& line) {
  if (!ProgressBar::quiet()) std::fprintf(stderr, "%s\n", line.c_str());
}

double minutesOf(const DatasetSpeaker& s, double fps) {
  size_t frames = 0;
  for (const DatasetClip& c : s.clips) frames += c.frames;
  return double(frames) / fps / 60.0;
}

void addSynth(CLI::App& dataset) {
  struct Options {
    std::string output, into, model = "builtin", fps = "30";
    int speakers = 0;
    double minutes = 10, clipSeconds = 40;
    std::vector<std::string> styles;
    bool noJitter = false, force = false, noAugment = false, styleVoices = false;
    std::string features;
  };
  auto o = std::make_shared<Options>();
  CLI::App* cmd = dataset.add_subcommand(
      "synth",
      "Build a dataset of synthetic speakers from nothing but this machine: each reads random\n"
      "sentences with its own espeak-ng voice; the mouth follows the phonemes, the head follows\n"
      "the speech in the speaker's style (nods on stressed syllables, pitch with F0, turns at\n"
      "phrases, rest in pauses), and the 'tracked' poses get tracker jitter that the Gaussian\n"
      "filter then removes. Built-in speakers: " +
          [] {
            std::string names;
            for (const SpeakerStyle& s : builtinSpeakerStyles()) names += (names.empty() ? "" : ", ") + s.name;
            return names;
          }() +
          " (data/speakers/*.json;\nsee docs/synthetic-speakers.md).");
  CLI::Option* output = cmd->add_option("-o,--output", o->output, "The dataset folder to create");
  cmd->add_option("--into", o->into, "Add the speakers to this existing dataset instead (same --fps and --model)")
      ->excludes(output);
  cmd->add_option("--speakers", o->speakers, "How many built-in speakers, in name order (default 5, or 0 with --style)")
      ->check(CLI::Range(0, 1000));
  cmd->add_option("--minutes", o->minutes, "Minutes of speech per speaker")->check(CLI::Range(0.05, 600.0))->capture_default_str();
  cmd->add_option("--clip-seconds", o->clipSeconds, "Length of each clip (a 'video')")->check(CLI::Range(5.0, 3600.0))->capture_default_str();
  cmd->add_option("--style", o->styles, "A speaker style JSON to add, or a built-in speaker's name (repeatable; keys as in data/speakers)");
  cmd->add_option("--model", o->model, "The morphable model the coefficients drive: builtin or a .ptm file")->capture_default_str();
  cmd->add_option("--fps", o->fps, "Video frame rate")->capture_default_str();
  cmd->add_flag("--no-jitter", o->noJitter, "Tracked poses without tracker jitter");
  cmd->add_option("--features", o->features,
                  "What the models will hear: phonetic (PocketSphinx's phones + relative prosody) or speech29\n"
                  "(MFCCs + prosody, the features of posetalk before 0.2); --into keeps the dataset's own")
      ->check(CLI::IsMember({"phonetic", "speech29"}));
  cmd->add_flag("--no-augment", o->noAugment,
                "Features from the clean speech (default: through a random telephone line, room, noise and gain per clip)");
  cmd->add_flag("--style-voices", o->styleVoices,
                "Every clip in the style's own espeak-ng voice (default: half the clips in other English voices)");
  cmd->add_flag("--force", o->force, "Replace an existing dataset at -o (only once the new one is complete)");
  cmd->callback([o] {
    if (o->output.empty() && o->into.empty()) fail("dataset synth: give -o DIR (a new dataset) or --into DIR (an existing one)");
    if (!o->into.empty() && o->force) fail("--force: only with -o (--into never replaces anything)");
    const FrameRate fps = parseFrameRate(o->fps);
    SyntheticDatasetOptions s;
    const auto& builtin = builtinSpeakerStyles();
    const int count = o->speakers > 0 ? o->speakers : (o->styles.empty() ? 5 : 0);
    if (count > int(builtin.size())) {
      fail("--speakers {}: there are {} built-in speakers; add more with --style FILE", count, builtin.size());
    }
    s.speakers.assign(builtin.begin(), builtin.begin() + count);
    for (const std::string& f : o->styles) {
      const auto named = std::find_if(builtin.begin(), builtin.end(), [&](const SpeakerStyle& b) { return b.name == f; });
      s.speakers.push_back(named != builtin.end() && !std::filesystem::exists(f) ? *named : readSpeakerStyle(f));
    }
    std::set<std::string> names;
    for (const SpeakerStyle& st : s.speakers) {
      if (!names.insert(st.name).second) fail("--style: two speakers are called {}", st.name);
    }
    s.minutesPerSpeaker = o->minutes;
    s.clipSeconds = o->clipSeconds;
    s.jitter = !o->noJitter;
    s.augment = !o->noAugment;
    s.varyVoices = !o->styleVoices;
    if (!o->features.empty()) {
      s.featureType = o->features == "phonetic" ? kPhoneticFeatureType : kSpeech29FeatureType;
    } else if (!o->into.empty() && std::filesystem::exists(std::filesystem::path(o->into) / "dataset.json")) {
      s.featureType = readDataset(o->into).featureType;
    }
    s.seed = globalOptions().seed;
    s.fpsNum = fps.num, s.fpsDen = fps.den;
    const MorphableModel model = loadModelNamed(o->model);
    ProgressBar bar("dataset synth", int64_t(o->minutes * 60 * double(s.speakers.size())), "s of speech", true);
    const std::string& dir = o->into.empty() ? o->output : o->into;
    const SynthMode mode = !o->into.empty() ? SynthMode::Extend : o->force ? SynthMode::Replace : SynthMode::Create;
    const DatasetInfo info = buildSyntheticDataset(dir, model, o->model, s, mode,
                                                   [&](double done, double) { bar.update(int64_t(done)); });
    bar.finish();
    size_t clips = 0;
    double minutes = 0;
    for (const DatasetSpeaker& sp : info.speakers) clips += sp.clips.size(), minutes += minutesOf(sp, info.fps());
    say(fmt::format("wrote {}: {} speakers, {} clips, {:.1f} minutes at {} fps", dir, info.speakers.size(), clips,
                    minutes, info.fps()));
  });
}

void addRenderVideo(CLI::App& dataset) {
  struct Options {
    std::string dataset, speaker;
    HeadVideoOptions scene;
    bool force = false;
    std::vector<std::string> splits;
  };
  auto o = std::make_shared<Options>();
  CLI::App* cmd = dataset.add_subcommand(
      "render-video",
      "Give a synthetic speaker's clips a video (<clip>/video.mp4, with the clip's audio): its\n"
      "poses and coefficients rendered with a scene, for vid2vid to learn from. Use a richer scene\n"
      "than the one vid2vid's conditioning frames get, e.g. scenes/vid2vid-target.json.");
  cmd->add_option("--data", o->dataset, "The dataset folder")->required();
  cmd->add_option("--speaker", o->speaker, "Whose clips")->required();
  addSceneOptions(*cmd, o->scene);
  cmd->add_flag("--force", o->force, "Replace videos the clips already have");
  cmd->add_option("--split", o->splits, "Only the clips of this split (repeatable; default: all), e.g. test for eval vid2vid")
      ->check(CLI::IsMember({"train", "validation", "test"}));
  cmd->callback([o] {
    std::vector<Split> splits;
    for (const std::string& name : o->splits) {
      splits.push_back(name == "train" ? Split::Train : name == "validation" ? Split::Validation : Split::Test);
    }
    const int n = renderClipVideos(o->dataset, o->speaker, withGlobalOptions(o->scene), o->force, splits);
    say(fmt::format("wrote {} videos for {} in {}", n, o->speaker, o->dataset));
  });
}

void addImport(CLI::App& dataset) {
  auto o = std::make_shared<TrackerImportOptions>();
  CLI::App* cmd = dataset.add_subcommand(
      "import",
      "Add a video to a dataset (created if missing) from what OpenFace and Deep3DFaceRecon\n"
      "made of it: poses from OpenFace FeatureExtraction's CSV (frames with success = 0 are\n"
      "dropped and the clip is cut there, as at frame gaps and pose jumps), coefficients\n"
      "from Deep3DFaceRecon (a folder of per-frame .mat files with id/exp/tex/angle/gamma/trans,\n"
      "or of 257-vectors as .npy/.txt, or one [T, 257] .npy), the audio from the video itself.\n"
      "Nothing is written unless everything checks out.");
  cmd->add_option("--video", o->video, "The video (its audio track and frame rate are used)")->required();
  cmd->add_option("--openface", o->openface, "OpenFace FeatureExtraction CSV of the video")->required();
  cmd->add_option("--coeffs", o->coefficients, "Deep3DFaceRecon coefficients of the video")->required();
  cmd->add_option("--speaker", o->speaker, "Whose video it is (a dataset folder per speaker)")->required();
  cmd->add_option("--into", o->dataset, "The dataset folder")->required();
  cmd->add_option("--max-angle-jump", o->maxAngleJump, "Cut the clip where a rotation jumps more (deg/frame)")->capture_default_str();
  cmd->add_option("--max-translation-jump", o->maxTranslationJump, "... or a translation (mm/frame)")->capture_default_str();
  cmd->add_option("--min-frames", o->minFrames, "Drop pieces shorter than this")->check(CLI::Range(1, 1 << 20))->capture_default_str();
  cmd->add_option("--filter-half-width", o->filterHalfWidth, "Eq. 1's m (frames)")->check(CLI::Range(0, 100))->capture_default_str();
  cmd->add_option("--filter-sigma", o->filterSigma, "Eq. 1's Gaussian sigma (frames)")->check(CLI::Range(0.1, 100.0))->capture_default_str();
  cmd->callback([o] {
    o->splitSeed = globalOptions().seed;
    const TrackerImportResult r = importTrackedVideo(*o);
    say(fmt::format("added {} clip(s) of speaker {} to {} ({} frames kept, {} dropped)", r.clips.size(), o->speaker,
                    o->dataset, r.framesKept, r.framesDropped));
  });
}

void addCheck(CLI::App& dataset) {
  auto dir = std::make_shared<std::string>();
  CLI::App* cmd = dataset.add_subcommand(
      "check",
      "Check that a dataset's speakers are learnable: (1) the paper's Table 1: a one-class SVM\n"
      "on the (features x 6) correlations between speech features and pose over 256 frames scores true\n"
      "pairs above pose-shuffled pairs, per speaker; (2) an SVM on pose-motion statistics\n"
      "names the speaker of held-out windows. Exit 1 if a check fails. Then, not a check, each\n"
      "speaker's head motion while speaking (spread and range per phrase, pitch : yaw, angular\n"
      "speed, nods a minute) beside published figures for real heads (docs/synthetic-speakers.md).");
  cmd->add_option("--data", *dir, "The dataset folder")->required();
  cmd->callback([dir] {
    const DatasetInfo info = readDataset(*dir);
    CheckOptions options;
    options.seed = globalOptions().seed;
    bool ok = true;
    std::printf("Audio-pose coupling (Table 1): one-class SVM on the feature x pose correlations, 256 frames\n\n");
    std::printf("| speaker | train windows | test windows | true accepted | shuffled accepted | true score | shuffled score | AUC | |\n");
    std::printf("|---|---|---|---|---|---|---|---|---|\n");
    for (const CouplingScore& s : checkAudioPoseCoupling(*dir, info, options)) {
      std::printf("| %s | %zu | %zu | %.2f | %.2f | %.3f | %.3f | %.2f | %s |\n", s.speaker.c_str(), s.trainWindows,
                  s.testWindows, s.trueAccepted, s.shuffledAccepted, s.trueScore, s.shuffledScore, s.auc,
                  s.passed() ? "pass" : "FAIL");
      ok = ok && s.passed();
    }
    if (info.speakers.size() >= 2) {
      const SeparabilityScore sep = checkSpeakerSeparability(*dir, info, options);
      std::printf("\nSpeakers from pose motion alone (SVM on 256-frame motion statistics, test windows)\n\n");
      std::printf("| true \\ predicted |");
      for (const std::string& n : sep.speakers) std::printf(" %s |", n.c_str());
      std::printf("\n|---|");
      for (size_t k = 0; k < sep.speakers.size(); ++k) std::printf("---|");
      std::printf("\n");
      for (size_t a = 0; a < sep.speakers.size(); ++a) {
        std::printf("| %s |", sep.speakers[a].c_str());
        for (int c : sep.confusion[a]) std::printf(" %d |", c);
        std::printf("\n");
      }
      std::printf("\naccuracy %.3f (chance %.3f): %s\n", sep.accuracy, sep.chance, sep.passed() ? "pass" : "FAIL");
      ok = ok && sep.passed();
    }
    std::printf("\nHead motion while speaking, beside what is published for real heads (not a check: the\n"
                "published figures are one actress reading neutral sentences, docs/synthetic-speakers.md)\n\n");
    std::printf("| speaker | phrases | std per phrase, pitch / yaw / roll (deg) | range per phrase (deg) | pitch : yaw "
                "| angular speed, mean / 95th pct. (deg/s) | nods per minute of speech |\n|---|---|---|---|---|---|---|\n");
    std::printf("| published (Busso et al. 2007) | | 3.3 / 0.9 / 0.8 | 9.5 / 2.3 / 2.3 | 3.7 | | |\n");
    for (const HeadMotionStatistics& m : headMotionStatistics(*dir, info)) {
      std::printf("| %s | %zu | %.1f / %.1f / %.1f | %.1f / %.1f / %.1f | %.2f | %.1f / %.0f | %.0f |\n", m.speaker.c_str(),
                  m.phrases, m.phraseStd[0], m.phraseStd[1], m.phraseStd[2], m.phraseRange[0], m.phraseRange[1],
                  m.phraseRange[2], m.phraseStd[0] / std::max(1e-9, m.phraseStd[1]), m.speedMean, m.speed95,
                  m.nodsPerMinute);
    }
    std::fflush(stdout);
    if (!ok) fail("{}: a check failed (see the tables above)", *dir);
  });
}

void addInfo(CLI::App& dataset) {
  auto dir = std::make_shared<std::string>();
  CLI::App* cmd = dataset.add_subcommand("info", "Print a dataset's speakers, clips, splits and statistics");
  cmd->add_option("--data", *dir, "The dataset folder")->required();
  cmd->callback([dir] {
    const DatasetInfo info = readDataset(*dir);
    std::printf("%s: format v%d (%s), %g fps, features %s [%d], model %s (%d identity + %d expression)\n", dir->c_str(),
                info.version, info.createdBy.c_str(), info.fps(), info.featureType.c_str(), info.featureDims,
                info.model.c_str(), info.identityDims, info.expressionDims);
    for (const DatasetSpeaker& s : info.speakers) {
      int counts[3] = {0, 0, 0};
      for (const DatasetClip& c : s.clips) counts[int(c.split)]++;
      std::printf("  %-12s %s %3zu clips (%d train, %d validation, %d test), %.1f min; mean pose %.1f %.1f %.1f deg, %.0f %.0f %.0f mm\n",
                  s.name.c_str(), s.synthetic ? "synthetic" : "real     ", s.clips.size(), counts[0], counts[1],
                  counts[2], minutesOf(s, info.fps()), s.poses.mean[0] * 180 / M_PI, s.poses.mean[1] * 180 / M_PI,
                  s.poses.mean[2] * 180 / M_PI, s.poses.mean[3], s.poses.mean[4], s.poses.mean[5]);
    }
  });
}

}  // namespace

void addDatasetCommands(CLI::App& dataset) {
  addSynth(dataset);
  addImport(dataset);
  addRenderVideo(dataset);
  addCheck(dataset);
  addInfo(dataset);
}

}  // namespace posetalk
