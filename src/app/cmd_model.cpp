// posetalk model import / model info: morphable face models.
#include <cstdio>

#include "src/app/commands.h"
#include "src/app/encoding_options.h"
#include "src/core/error.h"
#include "src/core/progress.h"
#include "src/face/bfm_importer.h"
#include "src/face/ict_importer.h"
#include "src/face/model_file.h"

namespace posetalk {
namespace {

std::string joinNames(const std::vector<std::string>& names, size_t max) {
  std::string s;
  for (size_t i = 0; i < names.size() && i < max; ++i) s += (i ? ", " : "") + names[i];
  if (names.size() > max) s += fmt::format(", ... ({} more)", names.size() - max);
  return s;
}

void printInfo(const std::string& path, const MorphableModel& m) {
  Eigen::Vector3f lo = Eigen::Vector3f::Constant(1e30f), hi = -lo;
  for (int i = 0; i < m.vertexCount(); ++i) {
    lo = lo.cwiseMin(m.mean.segment<3>(3 * i));
    hi = hi.cwiseMax(m.mean.segment<3>(3 * i));
  }
  std::printf("%s\n", path.c_str());
  std::printf("  name        %s\n", m.name.c_str());
  std::printf("  source      %s\n", m.source.c_str());
  std::printf("  vertices    %d\n  triangles   %d\n", m.vertexCount(), m.triangleCount());
  std::printf("  size        %.1f x %.1f x %.1f mm (x, y, z)\n", hi.x() - lo.x(), hi.y() - lo.y(), hi.z() - lo.z());
  std::printf("  identity    %d modes: %s\n", m.identityCount(), joinNames(m.identityNames, 8).c_str());
  std::printf("  expression  %d modes: %s\n", m.expressionCount(), joinNames(m.expressionNames, 100).c_str());
  std::printf("  appearance  %s%s%s\n", m.uvs.empty() ? "no UVs" : "UVs",
              m.albedo.empty() ? "" : ", per-vertex albedo",
              m.texture.empty() ? "" : fmt::format(", {}x{} texture", m.textureWidth, m.textureHeight).c_str());
  int counts[kFaceMaterialCount] = {};
  for (FaceMaterial f : m.materials) ++counts[int(f)];
  std::printf("  materials  ");
  for (int k = 0; k < kFaceMaterialCount; ++k) {
    if (counts[k]) std::printf(" %s %d", faceMaterialName(FaceMaterial(k)), counts[k]);
  }
  std::printf(" (triangles)\n  regions    ");
  for (const auto& [name, ids] : m.regions) std::printf(" %s %zu", name.c_str(), ids.size());
  std::printf(" (vertices)\n");
}

}  // namespace

void addModelCommands(CLI::App& model) {
  {
    auto path = std::make_shared<std::string>();
    CLI::App* cmd = model.add_subcommand("info", "Print a model's sizes, modes, materials and regions");
    cmd->add_option("model", *path, "A .ptm model file")->required();
    cmd->callback([path] {
      applyGlobalOptions();
      printInfo(*path, loadModel(*path));
    });
  }
  {
    struct Options {
      std::string ict, bfm, output;
    };
    auto o = std::make_shared<Options>();
    CLI::App* cmd = model.add_subcommand(
        "import",
        "Convert a face model into posetalk's .ptm format (loads in milliseconds).\n"
        "ICT-FaceKit: a folder with generic_neutral_mesh.obj, identityNNN.obj and the\n"
        "ARKit-named expression OBJs. BFM: Deep3DFaceRecon's BFM_model_front.mat.");
    auto* ict = cmd->add_option("--ict", o->ict, "An ICT-FaceKit folder");
    cmd->add_option("--bfm", o->bfm, "Deep3DFaceRecon's BFM_model_front.mat")->excludes(ict);
    cmd->add_option("-o,--output", o->output, "The .ptm file to write")->required();
    cmd->callback([o] {
      applyGlobalOptions();
      if (o->ict.empty() && o->bfm.empty()) fail("--ict or --bfm: give the model to import");
      MorphableModel m = o->ict.empty() ? importBfm(o->bfm) : importIctFaceKit(o->ict);
      saveModel(m, o->output);
      if (!ProgressBar::quiet()) {
        std::fprintf(stderr, "wrote %s: %d vertices, %d triangles, %d identity and %d expression modes\n",
                     o->output.c_str(), m.vertexCount(), m.triangleCount(), m.identityCount(),
                     m.expressionCount());
      }
    });
  }
}

}  // namespace posetalk
