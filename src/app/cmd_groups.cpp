// The subcommands of DESIGN.md whose modules are not built yet. Each says in
// --help what it will do and, when run, says plainly that it is not built and
// exits nonzero: no placeholder output.
#include "src/app/commands.h"
#include "src/core/error.h"

#include <string>
#include <vector>

namespace posetalk {
namespace {

struct Planned {
  const char* parent;  // nullptr for a top-level command
  const char* name;
  const char* what;
  const char* issue;
};

constexpr Planned kPlanned[] = {
    {nullptr, "figures", "Make the paper's figures from evaluation results", "evaluation, issue 5"},
};

}  // namespace

std::string plannedCommandIn(int argc, char** argv) {
  // The command words are the arguments that are not options or option values.
  std::vector<std::string> words;
  for (int i = 1; i < argc; ++i) {
    std::string a = argv[i];
    if (a == "-h" || a == "--help") return "";  // --help works as usual
    if (a == "--threads" || a == "--seed") {
      ++i;
      continue;
    }
    if (!a.empty() && a[0] != '-') words.push_back(a);
  }
  for (const Planned& p : kPlanned) {
    if (p.parent ? (words.size() >= 2 && words[0] == p.parent && words[1] == p.name)
                 : (!words.empty() && words[0] == p.name)) {
      return std::string("posetalk ") + (p.parent ? std::string(p.parent) + " " : "") + p.name +
             ": error: not built yet (" + p.issue + "); nothing was done";
    }
  }
  return "";
}

void addPlannedCommands(CLI::App& app) {
  CLI::App* dataset = app.add_subcommand("dataset", "Build or import person-specific datasets");
  CLI::App* model = app.add_subcommand("model", "Inspect and import morphable face models");
  addModelCommands(*model);
  CLI::App* train = app.add_subcommand("train", "Train the learned models on a dataset");
  addDatasetCommands(*dataset);
  addTrainCommands(*train);
  addPredictCommand(app);
  addEvalCommand(app);
  addFinetuneCommand(app);
  dataset->require_subcommand(1);
  train->require_subcommand(1);
  model->require_subcommand(1);
  for (const Planned& p : kPlanned) {
    CLI::App* parent = &app;
    if (p.parent) parent = std::string(p.parent) == "train" ? train : dataset;
    CLI::App* cmd = parent->add_subcommand(p.name, std::string(p.what) + "\nNot built yet (" +
                                                       p.issue + ").");
    const std::string issue = p.issue;
    cmd->callback([issue] { fail("not built yet ({}); nothing was done", issue); });
  }
}

}  // namespace posetalk
