// posetalk render: a pose + coefficient sequence -> ray-traced frames on disk.
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <regex>
#include <sstream>

#include "renderer/image_output.h"
#include "src/app/commands.h"
#include "src/app/encoding_options.h"
#include "src/pipeline/head_video.h"
#include "src/app/motion_folder.h"
#include "src/core/error.h"
#include "src/core/frame_pattern.h"
#include "src/core/npy.h"
#include "src/core/progress.h"
#include "src/data/pose_csv.h"

namespace posetalk {
namespace {

namespace fs = std::filesystem;

uint32_t parseAovs(const std::string& list) {
  uint32_t flags = kAovNone;
  std::stringstream ss(list);
  for (std::string item; std::getline(ss, item, ',');) {
    if (item == "z" || item == "depth") flags |= kAovDepth;
    else if (item == "n" || item == "normal") flags |= kAovNormal;
    else if (item == "albedo") flags |= kAovAlbedo;
    else if (item == "mask" || item == "alpha") flags |= kAovMask;
    else if (item == "uv") flags |= kAovUv;
    else fail("--aovs {}: unknown pass {}; expected z, n, albedo, mask, uv", list, item);
  }
  return flags;
}

}  // namespace

void addRenderCommand(CLI::App& app) {
  struct Options {
    std::string motion, coeffs, output, frames, aovs;
    HeadVideoOptions video;
    bool resume = false;
  };
  auto o = std::make_shared<Options>();
  CLI::App* cmd = app.add_subcommand(
      "render",
      "Ray-trace a head-motion sequence into frames (PNG, JPEG, EXR with AOV passes).\n"
      "The motion is a pose CSV in OpenFace's columns (pose_Tx..pose_Rz) and, optionally,\n"
      "morphable-model coefficients as NPY [frames, identity + expression]. Frame numbers\n"
      "start at 1, as OpenFace counts them.");
  cmd->add_option("--motion", o->motion, "A folder with poses.csv (and coeffs.npy), or a pose CSV")->required();
  cmd->add_option("--coeffs", o->coeffs, "Coefficients NPY [frames, identity+expression] (default: motion/coeffs.npy, else zeros)");
  cmd->add_option("-o,--output", o->output, "Output frames, e.g. out/frame.####.png")->required();
  cmd->add_option("--frames", o->frames, "A range of frames to render, e.g. 1-300 (for render farms)");
  cmd->add_flag("--resume", o->resume, "Skip frames whose output file already exists");
  cmd->add_option("--aovs", o->aovs, "Extra passes: z,n,albedo,mask,uv (EXR layers; mask = PNG alpha)");
  addSceneOptions(*cmd, o->video);

  cmd->callback([o] {
    const uint32_t aovs = o->aovs.empty() ? kAovNone : parseAovs(o->aovs);
    const MotionFiles files = motionFiles(o->motion, o->coeffs);
    const std::string &posesPath = files.poses, &coeffsPath = files.coeffs;
    const PoseSequence poses = readPoseCsv(posesPath);
    HeadVideo head(withGlobalOptions(o->video));
    const MorphableModel& model = head.model();
    const int64_t frames = int64_t(poses.poses.size());
    NpyArray coeffs;
    if (!coeffsPath.empty()) coeffs = readCoefficients(coeffsPath, model, size_t(frames), posesPath);
    int64_t first = 1, last = frames;
    if (!o->frames.empty()) {
      std::smatch m;
      if (!std::regex_match(o->frames, m, std::regex(R"((\d+)(?:-(\d+))?)"))) {
        failUsage("--frames {}: expected a frame or a range such as 1-300", o->frames);
      }
      if (m[1].length() > 18 || m[2].length() > 18) failUsage("--frames {}: the motion has frames 1-{}", o->frames, frames);
      first = std::stoll(m[1].str());
      last = m[2].matched ? std::stoll(m[2].str()) : first;
      if (first < 1 || last > frames || first > last) {
        failUsage("--frames {}: the motion has frames 1-{}", o->frames, frames);
      }
    }
    if (last > first && framePath(o->output, 1) == o->output) {
      fail("-o {}: several frames need a frame number in the name, e.g. frame.####.png", o->output);
    }
    ProgressBar progress("render", last - first + 1, "frames", true);
    int64_t done = 0, skipped = 0;
    Eigen::VectorXf id = Eigen::VectorXf::Zero(model.identityCount());
    Eigen::VectorXf ex = Eigen::VectorXf::Zero(model.expressionCount());
    for (int64_t n = first; n <= last; ++n) {
      const std::string path = framePath(o->output, n);
      if (o->resume && fs::exists(path)) {
        ++skipped;
      } else {
        if (!coeffs.data.empty()) {
          const float* row = &coeffs.data[size_t(n - 1) * coeffs.cols()];
          id = Eigen::Map<const Eigen::VectorXf>(row, model.identityCount());
          ex = Eigen::Map<const Eigen::VectorXf>(row + model.identityCount(), model.expressionCount());
        }
        writeFrame(path, head.render(n - 1, poses.poses[size_t(n - 1)], id, ex, aovs));
      }
      progress.update(++done);
    }
    progress.finish();
    if (!ProgressBar::quiet()) {
      std::fprintf(stderr, "rendered %lld frames to %s%s\n", static_cast<long long>(done - skipped), o->output.c_str(),
                   skipped ? fmt::format(" ({} already there)", skipped).c_str() : "");
    }
  });
}

}  // namespace posetalk
