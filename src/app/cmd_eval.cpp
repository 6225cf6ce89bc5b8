// posetalk eval: the paper's Tables 1 to 4 and the A/V offset on a
// dataset's test split (src/eval/model_eval.h).
#include <cstdio>
#include <filesystem>

#include "src/app/commands.h"
#include "src/app/encoding_options.h"
#include "src/core/error.h"
#include "src/data/dataset.h"
#include "src/eval/model_eval.h"

namespace posetalk {

void addEvalCommand(CLI::App& app) {
  auto o = std::make_shared<ModelEvalOptions>();
  auto out = std::make_shared<std::string>();
  CLI::App* cmd = app.add_subcommand(
      "eval",
      "The paper's evaluation on a dataset's test split: Table 1 (the fraction of every method's\n"
      "windows a one-class SVM on the speaker's real speech-pose correlations accepts; Random is\n"
      "real pose from elsewhere), Table 2 (L_pose, L_p-motion for Mean,\n"
      "Random, NN, CNN, PoseGAN over 256-frame windows, generators started from the true\n"
      "initial pose), Table 3 (L_shape, L_s-motion for the fixed-identity baseline and PGFace,\n"
      "from the true poses), Table 4 (a CNN speaker classifier's confidence in the true speaker\n"
      "for every method's poses) and the audio-visual offset of PGFace's mouth. Model paths may\n"
      "contain {speaker}. Prints Markdown; --out also writes eval.md and table1-4.csv.");
  cmd->add_option("--data", o->dataset, "The dataset folder")->required();
  cmd->add_option("--posegan", o->posegan, "PoseGAN model(s), e.g. 'models/posegan-{speaker}.pose'");
  cmd->add_option("--cnn", o->cnn, "CNN baseline model(s) (train posegan --no-gan)");
  cmd->add_option("--pgface", o->pgface, "PGFace model");
  cmd->add_option("--fixed-identity", o->fixedFace, "Fixed-identity baseline model (train pgface --fixed-identity)");
  cmd->add_option("--model", o->model, "The morphable model of the coefficients (default: the dataset's)");
  cmd->add_option("--speaker", o->speakers,
                  "Score only this speaker's test windows (repeatable); the judges still learn from all");
  cmd->add_option("--out", *out, "A folder for eval.md and the CSV tables");
  cmd->add_option("--classifier-epochs", o->classifierEpochs, "Training of Table 4's speaker classifier (0: no Table 4)")
      ->check(CLI::Range(0, 1000))
      ->capture_default_str();
  cmd->add_flag("!--no-table1", o->coupling, "Skip Table 1");
  cmd->callback([o, out] {
    applyGlobalOptions();
    o->seed = globalOptions().seed;
    const DatasetInfo data = readDataset(o->dataset);
    for (const std::string& name : o->speakers) {
      if (!data.speaker(name)) fail("--speaker {}: not in {} (it has {})", name, o->dataset, fmt::join(data.speakerNames(), ", "));
    }
    const ModelEvalReport r = evaluateModels(*o);
    std::printf("%s", evalMarkdown(r).c_str());
    std::fflush(stdout);
    if (!out->empty()) {
      std::filesystem::create_directories(*out);
      writeEvalCsv(r, *out);
    }
  });
}

}  // namespace posetalk
