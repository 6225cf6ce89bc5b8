// posetalk render: a pose + coefficient sequence -> ray-traced frames on disk.
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <regex>
#include <sstream>

#include "renderer/image_output.h"
#include "src/app/commands.h"
#include "src/app/encoding_options.h"
#include "src/app/head_video.h"
#include "src/core/error.h"
#include "src/core/npy.h"
#include "src/core/progress.h"
#include "src/data/pose_csv.h"

namespace posetalk {
namespace {

namespace fs = std::filesystem;

// "frame.####.png" or "frame.%04d.png" with frame number n.
std::string framePath(const std::string& pattern, int64_t n) {
  std::smatch m;
  static const std::regex hashes("#+"), printfStyle("%0?([0-9]{0,2})d");
  char digits[32];
  if (std::regex_search(pattern, m, hashes)) {
    std::snprintf(digits, sizeof digits, "%0*lld", int(m.length(0)), static_cast<long long>(n));
    return m.prefix().str() + digits + m.suffix().str();
  }
  if (std::regex_search(pattern, m, printfStyle)) {
    const int width = m[1].length() ? std::stoi(m[1].str()) : 0;
    std::snprintf(digits, sizeof digits, "%0*lld", width, static_cast<long long>(n));
    return m.prefix().str() + digits + m.suffix().str();
  }
  return pattern;
}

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
    applyGlobalOptions();
    const uint32_t aovs = o->aovs.empty() ? kAovNone : parseAovs(o->aovs);
    std::string posesPath = o->motion, coeffsPath = o->coeffs;
    if (fs::is_directory(o->motion)) {
      posesPath = (fs::path(o->motion) / "poses.csv").string();
      if (coeffsPath.empty() && fs::exists(fs::path(o->motion) / "coeffs.npy")) {
        coeffsPath = (fs::path(o->motion) / "coeffs.npy").string();
      }
    }
    const PoseSequence poses = readPoseCsv(posesPath);
    HeadVideo head(o->video);
    const MorphableModel& model = head.model();
    const int64_t frames = int64_t(poses.poses.size());
    NpyArray coeffs;
    if (!coeffsPath.empty()) {
      coeffs = readNpy(coeffsPath);
      const size_t want = size_t(model.identityCount() + model.expressionCount());
      if (coeffs.shape.size() != 2 || coeffs.shape[1] != want) {
        fail("{}: expected [frames, {}] coefficients ({} identity + {} expression of model {}), got {} values per row",
             coeffsPath, want, model.identityCount(), model.expressionCount(), model.name, coeffs.cols());
      }
      if (int64_t(coeffs.rows()) != frames) {
        fail("{}: {} rows of coefficients but {} has {} poses", coeffsPath, coeffs.rows(), posesPath, frames);
      }
      // Coefficients are a few units at most (N(0, 1) identities, 0..1
      // expressions); NaN or 1e30 would render a frame with no head.
      for (size_t i = 0; i < coeffs.data.size(); ++i) {
        if (!std::isfinite(coeffs.data[i]) || std::abs(coeffs.data[i]) > 1e3f) {
          fail("{}: row {} holds {}, expected finite coefficients within +-1000", coeffsPath, i / want + 1,
               coeffs.data[i]);
        }
      }
    }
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
