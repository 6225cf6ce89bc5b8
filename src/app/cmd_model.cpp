// posetalk model import / info / calibrate: morphable face models; info on any
// model file; PoseGAN's motion postfilter fitted again on a dataset.
#include <cstdio>

#include "src/app/commands.h"
#include "src/app/encoding_options.h"
#include "src/app/model_info.h"
#include "src/core/error.h"
#include "src/core/progress.h"
#include "src/face/bfm_importer.h"
#include "src/face/gltf_importer.h"
#include "src/face/ict_importer.h"
#include "src/face/model_file.h"
#include "src/motion/posegan.h"

namespace posetalk {

void addModelCommands(CLI::App& model) {
  {
    auto path = std::make_shared<std::string>();
    CLI::App* cmd = model.add_subcommand(
        "info",
        "Describe any posetalk model file: a .ptm face model (source and its files' checksums,\n"
        "sizes, modes, materials, regions), a .pose, .face or .v2v learned model (kind, version,\n"
        "configuration, features, speakers, training record, size), and the command that made it.");
    cmd->add_option("model", *path, "A .ptm, .pose, .face or .v2v file")->required();
    cmd->callback([path] {
      const std::string text = describeModelFile(*path);
      std::fwrite(text.data(), 1, text.size(), stdout);
    });
  }
  {
    struct Options {
      std::string ict, bfm, gltf, blendshapeMap, output;
    };
    auto o = std::make_shared<Options>();
    CLI::App* cmd = model.add_subcommand(
        "import",
        "Convert a face model into posetalk's .ptm format (loads in milliseconds).\n"
        "ICT-FaceKit: a folder with generic_neutral_mesh.obj, identityNNN.obj and the\n"
        "ARKit-named expression OBJs. BFM: Deep3DFaceRecon's BFM_model_front.mat. glTF 2.0: an\n"
        "avatar (.glb or .gltf) with morph targets and its base-colour texture, in millimetres and its\n"
        "nodes' transforms applied; ARKit-named targets (jawOpen, eyeBlink_L, EyeBlinkLeft) are driven\n"
        "by PGFace and the head by PoseGAN in synth, no identity modes (docs/exports.md). The model\n"
        "records the folder's (or file's) name and the SHA-256 of every file it read, never\n"
        "this machine's path (`posetalk model info` prints them).");
    auto* ict = cmd->add_option("--ict", o->ict, "An ICT-FaceKit folder");
    auto* bfm = cmd->add_option("--bfm", o->bfm, "Deep3DFaceRecon's BFM_model_front.mat")->excludes(ict);
    auto* gltf = cmd->add_option("--gltf", o->gltf, "A glTF 2.0 avatar (.glb, or .gltf with its files)")->excludes(ict)->excludes(bfm);
    cmd->add_option("--blendshape-map", o->blendshapeMap,
                    "With --gltf: JSON {\"theirName\": \"arkitName\"} for morph targets not named as ARKit names\n"
                    "them (or {\"theirName\": {\"jawOpen\": 0.8}} with weights, or null to leave one out)")
        ->needs(gltf);
    cmd->add_option("-o,--output", o->output, "The .ptm file to write")->required();
    cmd->callback([o] {
      if (o->ict.empty() && o->bfm.empty() && o->gltf.empty()) fail("--ict, --bfm or --gltf: give the model to import");
      MorphableModel m;
      if (!o->gltf.empty()) {
        const BlendshapeMap map = o->blendshapeMap.empty() ? BlendshapeMap{} : readBlendshapeMap(o->blendshapeMap);
        m = importGltf(o->gltf, o->blendshapeMap.empty() ? nullptr : &map);
      } else {
        m = o->ict.empty() ? importBfm(o->bfm) : importIctFaceKit(o->ict);
      }
      saveModel(m, o->output);
      if (!ProgressBar::quiet()) {
        std::fprintf(stderr, "wrote %s: %d vertices, %d triangles, %d identity and %d expression modes\n",
                     o->output.c_str(), m.vertexCount(), m.triangleCount(), m.identityCount(),
                     m.expressionCount());
      }
    });
  }
  {
    struct Options {
      std::string model, data, output;
    };
    auto o = std::make_shared<Options>();
    CLI::App* cmd = model.add_subcommand(
        "calibrate",
        "Fit a PoseGAN model's motion postfilter again (docs/learning.md): for each of its speakers\n"
        "in the dataset and each pose dimension, gains from slow motion (turns, nods) to fast that\n"
        "blend the mean of 32 takes (what the speech predicts) with the take's own departure from it\n"
        "(what it leaves open), so that on the speaker's training and validation clips (not the test\n"
        "split) the head moves nearly as much and as fast as the real one and follows it closely.\n"
        "`train posegan` and `finetune` do this themselves; this is for models made before it (or on\n"
        "other data). The weights are unchanged; --seed picks the four takes it measures.");
    cmd->add_option("model", o->model, "A .pose file from `posetalk train posegan` (with noise)")->required();
    cmd->add_option("--data", o->data, "A dataset with the model's speakers and features")->required();
    cmd->add_option("-o,--output", o->output, "Write here instead of replacing the model file");
    cmd->callback([o] {
      const PoseModelInfo info = calibratePoseModel(o->model, o->data, globalOptions().seed, o->output);
      if (ProgressBar::quiet()) return;
      for (const PoseModelSpeaker& s : info.speakers) {
        std::string line = s.name + (s.postfilter.meanTakes > 0
                                         ? ": gains from the fastest band to the slowest, the mean take's | the departure's:"
                                         : ": gains from the fastest band to the slowest:");
        const char* axes[] = {"pitch", "yaw", "roll"};
        const bool blend = s.postfilter.meanTakes > 0;
        for (size_t k = 0; k < 3; ++k) {
          line += std::string(" ") + axes[k];
          for (double g : s.postfilter.gains[k]) line += fmt::format(" {:.2f}", g);
          if (blend) {  // the mean take's gains, then the departure's
            line += " |";
            for (double g : s.postfilter.departureGains[k]) line += fmt::format(" {:.2f}", g);
          }
          line += k < 2 ? ";" : "";
        }
        std::fprintf(stderr, "%s\n", line.c_str());
      }
    });
  }
}

}  // namespace posetalk
