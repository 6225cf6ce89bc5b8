// posetalk synth: speech -> motion -> frames -> MP4, streaming.
//
// Motion: by default the shipped models (models/posegan-<speaker>.pose and
// models/pgface.face, trained by scripts/train-default-models.sh): PoseGAN's
// head poses and PGFace's face (src/motion/learned_motion.h). --pose-model
// mean keeps the speaker's mean pose (the paper's Mean baseline);
// --face-model loudness: the jaw follows the loudness, on any head. Another
// head than the built-in one (--model ict.ptm, --model avatar.glb) takes
// PGFace's expression through the ARKit names their modes share, and keeps
// its own identity (src/motion/learned_motion.h). Defaults (shipped models,
// speaker ada, the sample speech) come from src/pipeline/defaults.h, which
// predict, eval and finetune share. The work is src/pipeline/synth.h's.
#include <algorithm>
#include <cstdio>

#include "src/app/commands.h"
#include "src/app/encoding_options.h"
#include "src/core/progress.h"
#include "src/core/error.h"
#include "src/pipeline/batch.h"
#include "src/pipeline/defaults.h"
#include "src/pipeline/synth.h"

namespace posetalk {

void addSpeechOptions(CLI::App& cmd, std::string& audio, std::string& text, const std::string& audioHelp) {
  auto* a = cmd.add_option("--audio", audio, audioHelp);
  cmd.add_option("--text", text, "Speak this text with espeak-ng instead of an audio file")
      ->excludes(a)
      ->check([](const std::string& t) { return t.find_first_not_of(" \t\n") == std::string::npos ? std::string("is empty") : std::string(); });
}

void addLipClosureFlag(CLI::App& cmd, bool& off) {
  cmd.add_flag("--no-lip-closures", off,
               "Leave PGFace's mouth as it is: no closing of the lips at the /p b m/ that PocketSphinx\n"
               "hears, no rest in its pauses (src/motion/lip_closure.h)");
}

void addPostfilterFlag(CLI::App& cmd, bool& off) {
  cmd.add_flag("--no-postfilter", off,
               "PoseGAN's own motion, without the speaker's calibrated postfilter (the gains per\n"
               "frequency band that make the head move as much and as fast as the person: docs/learning.md)");
}

void addSynthCommand(CLI::App& app) {
  auto o = std::make_shared<SynthOptions>();
  auto noLipClosures = std::make_shared<bool>(false), noPostfilter = std::make_shared<bool>(false),
       stats = std::make_shared<bool>(false);
  auto batch = std::make_shared<BatchOptions>();
  auto frames = std::make_shared<std::string>();
  batch->report = "batch-report.csv";
  CLI::App* cmd = app.add_subcommand(
      "synth",
      "Speech in, talking-head MP4 out: audio -> head motion -> ray-traced frames -> MP4,\n"
      "streamed frame by frame (memory does not grow with the audio's length), the next frame\n"
      "rendered while the last one is encoded.\n"
      "Without --audio it speaks the bundled sample speech (made with espeak-ng).\n"
      "Motion: PoseGAN's head poses in the chosen speaker's style and PGFace's face, from\n"
      "the shipped models (models/), or models you trained.");
  addSpeechOptions(*cmd, o->audio, o->text, "Any audio or video file FFmpeg reads");
  CLI::Option* output = cmd->add_option("-o,--output", o->output, "The MP4 to write");
  cmd->add_option("--speaker", o->speaker, "Whose head motion: a speaker of the pose model (shipped: ada, boris, chen, dana, emil)")
      ->capture_default_str();
  cmd->add_option("--pose-model", o->poseModel,
                  "posegan (the shipped model of --speaker); the paper's baselines: mean (the speaker's mean\n"
                  "pose), random (a random real sequence of theirs per 256 frames; needs --data), nn (the poses\n"
                  "of the nearest training speech per 256 frames; needs --data), cnn (the shipped PoseGAN\n"
                  "generator trained without the GAN loss); or a .pose file")
      ->capture_default_str();
  cmd->add_option("--data", o->data, "The dataset whose training clips --pose-model random|nn draw on");
  cmd->add_option("--face-model", o->faceModel,
                  "pgface (the shipped model of the built-in head; it drives any --model whose modes carry ARKit's\n"
                  "names, e.g. ICT-FaceKit or a glTF avatar, through them), loudness (the jaw follows the loudness;\n"
                  "any --model), or a .face file (train pgface)")
      ->capture_default_str();
  cmd->add_option("--vid2vid", o->vid2vid,
                  "Refine every rendered frame with this image-to-image generator (train vid2vid, or a\n"
                  "TorchScript module: forward(render_t, render_prev, generated_prev), [1,3,H,W] in [-1,1])");
  cmd->add_option("--export", o->exports,
                  "Also write the video's motion, from the same run: take.glb (glTF 2.0), take.csv (Live Link\n"
                  "Face's ARKit curves), take.openface.csv (OpenFace's poses), take.npy (Deep3DFaceRecon's\n"
                  "257-vectors), obj/frame.####.obj or ply/frame.####.ply (repeatable; as `posetalk export`,\n"
                  "docs/exports.md)")
      ->expected(1)
      ->multi_option_policy(CLI::MultiOptionPolicy::TakeAll);
  addLipClosureFlag(*cmd, *noLipClosures);
  addPostfilterFlag(*cmd, *noPostfilter);
  cmd->add_flag("--stats", *stats,
                "Print the time of each stage (sound track, features and motion, rendering, encoding),\n"
                "the real-time factor and the peak memory on stderr (build/bench/bench_synth reads it)");
  addSceneOptions(*cmd, o->video);
  cmd->add_option("--width", o->width, "Frame width (overrides camera.width)")->check(CLI::Range(16, 8192));
  cmd->add_option("--height", o->height, "Frame height (overrides camera.height)")->check(CLI::Range(16, 8192));
  addEncodingOptions(*cmd, o->encoding);
  cmd->add_option("--frames", *frames,
                  "Only these frames of the whole video, e.g. 1-900 or 901- (to the end), with their stretch\n"
                  "of the sound: chunks for a render farm, joined by `posetalk mux --concat` into the video one\n"
                  "run would make (docs/farm.md)");
  CLI::Option* jobs =
      cmd->add_option("--batch", batch->jobs,
                      "Many videos from one process: a CSV with a header naming its columns, any of audio, text,\n"
                      "output (required), speaker, scene, model, pose_model, face_model, seed, overrides (-D\n"
                      "values separated by ';'); the other options here apply to every row. Relative paths are\n"
                      "the CSV's folder's. A failed row is reported and the others still run; exit 1 if any failed")
          ->excludes(output)
          ->excludes("--audio")
          ->excludes("--text")
          ->excludes("--export");
  cmd->add_option("--report", batch->report, "With --batch: the report, a row per item (item, output, status, seconds, frames, error)")
      ->needs(jobs)
      ->capture_default_str();
  cmd->add_flag("--resume", batch->resume, "With --batch: skip the items whose video exists and decodes")->needs(jobs);
  cmd->add_option("--jobs", batch->parallel, "With --batch: items made at once (each on its share of the cores)")
      ->needs(jobs)
      ->check(CLI::Range(1, 64))
      ->capture_default_str();

  cmd->callback([o, noLipClosures, noPostfilter, stats, batch, frames] {
    SynthOptions options = *o;
    if (!frames->empty() && !batch->jobs.empty()) failUsage("--frames: not with --batch (a batch item is a whole video)");
    if (!frames->empty()) options.frames = parseFrameRange(*frames, "--frames");
    options.lipClosures = !*noLipClosures;
    options.postfilter = !*noPostfilter;
    const GlobalOptions& g = globalOptions();
    options.threads = g.threads;
    if (g.seedGiven) options.seed = g.seed;
    if (!batch->jobs.empty()) {
      batch->defaults = options;
      const BatchSummary b = runBatch(*batch);
      if (!ProgressBar::quiet()) {
        std::fprintf(stderr, "synth --batch: %d written, %d skipped (already there), %d failed; report %s\n", b.done,
                     b.skipped, b.failed, batch->report.c_str());
      }
      if (b.failed > 0) fail("--batch {}: {} of {} items failed (listed above and in {})", batch->jobs, b.failed,
                             b.done + b.skipped + b.failed, batch->report);
      return;
    }
    if (options.output.empty()) failUsage("-o: required (the MP4 to write), or give --batch jobs.csv");
    options.progressLabel = "synth";
    const SynthResult r = synthesize(options);
    if (!ProgressBar::quiet()) {
      std::fprintf(stderr, "wrote %s: %lld frames, %.3f s (speaker %s; pose: %s; face: %s%s%s)\n", o->output.c_str(),
                   static_cast<long long>(r.frames), r.videoSeconds, o->speaker.c_str(), r.poseSource.c_str(),
                   r.faceSource.c_str(), o->vid2vid.empty() ? "" : "; vid2vid: ", o->vid2vid.c_str());
      for (const std::string& line : r.exportSummary) std::fprintf(stderr, "wrote %s\n", line.c_str());
    }
    if (*stats) {
      std::fprintf(stderr,
                   "synth stats: sound track %.2f s, features and motion %.2f s, rendering %.2f s (%.1f ms a frame, "
                   "beside the encoder), encoding and muxing %.2f s (of which waiting for frames %.2f s); %lld frames, "
                   "%.2f s of video in %.2f s: real-time factor %.3f; peak memory %.0f MB\n",
                   r.soundTrack, r.motion, r.rendering, 1000 * r.rendering / double(std::max<int64_t>(1, r.frames)),
                   r.encoding, r.waitingForFrames, static_cast<long long>(r.frames), r.videoSeconds, r.total,
                   r.total / std::max(1e-9, r.videoSeconds), r.peakMemoryMB);
    }
  });
}

}  // namespace posetalk
