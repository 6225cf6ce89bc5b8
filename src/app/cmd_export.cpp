// posetalk export: a take (a predict folder) -> glTF 2.0, Live Link Face
// CSV, OBJ sequences (src/export, docs/exports.md).
#include <algorithm>
#include <cmath>
#include <cstdio>

#include "src/app/commands.h"
#include "src/app/encoding_options.h"
#include "src/app/motion_folder.h"
#include "src/core/error.h"
#include "src/core/progress.h"
#include "src/export/motion_exports.h"
#include "src/face/model_file.h"
#include "src/video/mp4_writer.h"

namespace posetalk {
namespace {

// The rate the pose CSV's timestamps keep (predict writes i / fps to six
// decimals; OpenFace to three): a whole rate or an NTSC one when within 0.1%.
double frameRateOf(const PoseSequence& poses, const std::string& path) {
  const size_t n = poses.timestamps.size();
  if (n < 2) return 30;
  const double span = poses.timestamps.back() - poses.timestamps.front();
  const double rate = double(n - 1) / span;
  if (!(span > 0) || !std::isfinite(rate)) {
    fail("{}: its timestamps do not say a frame rate (the first and last are {} s and {} s); give --fps", path,
         poses.timestamps.front(), poses.timestamps.back());
  }
  for (double whole : {std::round(rate), std::round(rate * 1.001)}) {
    for (double c : {whole, whole * 1000 / 1001}) {
      if (c > 0 && std::abs(rate - c) < 1e-3 * c) return c;
    }
  }
  return rate;
}

}  // namespace

void addExportCommand(CLI::App& app) {
  struct Options {
    std::string motion, coeffs, model = "builtin", fps;
    std::vector<std::string> outputs;
  };
  auto o = std::make_shared<Options>();
  CLI::App* cmd = app.add_subcommand(
      "export",
      "Hand a take to other tools: a predict folder's motion as glTF 2.0 (.glb: the head mesh with\n"
      "a morph target per expression mode, its texture, and an animation of the weights and the head's\n"
      "rotation and translation, one key per frame; metres, +y up), ARKit curves in Live Link Face's\n"
      "CSV layout (.csv, for Unreal and Blender), one OBJ or binary PLY per frame (frame.####.obj,\n"
      "frame.####.ply), or as trackers write it for research code: OpenFace 2.0's pose CSV\n"
      "(take.openface.csv) and Deep3DFaceRecon's 257-vectors ([frames, 257] .npy). The format\n"
      "follows the name; several -o in one run. docs/exports.md says how to load each.");
  cmd->add_option("--motion", o->motion, "A folder with poses.csv (and coeffs.npy), as predict writes, or a pose CSV")
      ->required();
  cmd->add_option("--coeffs", o->coeffs, "Coefficients NPY [frames, identity+expression] (default: motion/coeffs.npy, else zeros)");
  cmd->add_option("--model", o->model, "The face model the motion drives: 'builtin' (the built-in head, as render's\n"
                                       "default scene), a .ptm or a glTF 2.0 avatar (.glb)")
      ->capture_default_str();
  cmd->add_option("--fps", o->fps, "The video's frame rate (default: what the pose CSV's timestamps say, e.g. 30 or 30000/1001)");
  cmd->add_option("-o,--output", o->outputs, "An export: take.glb, take.csv, take.openface.csv, take.npy, obj/frame.####.obj or\n"
                                          "ply/frame.####.ply (repeatable)")
      ->required();

  cmd->callback([o] {
    // Unknown formats and unwritable paths fail before any reading.
    MotionExports exports(o->outputs, "-o");
    const MotionFiles files = motionFiles(o->motion, o->coeffs);
    const PoseSequence poses = readPoseCsv(files.poses);
    const MorphableModel model = loadModelNamed(o->model);
    exports.check(model);
    ExportTake take;
    take.fps = o->fps.empty() ? frameRateOf(poses, files.poses) : parseFrameRate(o->fps).value();
    take.poses = poses.poses;
    const size_t frames = poses.poses.size(), ni = size_t(model.identityCount()), ne = size_t(model.expressionCount());
    take.identity = Eigen::VectorXf::Zero(Eigen::Index(ni));
    take.expressions.assign(frames * ne, 0.0f);
    if (!files.coeffs.empty()) {
      const NpyArray c = readCoefficients(files.coeffs, model, frames, files.poses);
      // One face shape for the take, as synth's (the mean of PGFace's per-frame identities).
      for (size_t i = 0; i < frames; ++i) {
        for (size_t d = 0; d < ni; ++d) take.identity[Eigen::Index(d)] += c.data[i * (ni + ne) + d] / float(frames);
        std::copy_n(&c.data[i * (ni + ne) + ni], ne, &take.expressions[i * ne]);
      }
    }
    exports.write(model, take);
    exports.commit();
    if (!ProgressBar::quiet()) {
      for (const std::string& line : exports.summary()) std::fprintf(stderr, "wrote %s\n", line.c_str());
    }
  });
}

}  // namespace posetalk
