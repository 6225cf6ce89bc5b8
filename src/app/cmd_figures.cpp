// posetalk figures: plots of the CSVs eval --out and eval vid2vid --out write
// (src/eval/figures.h).
#include <cstdio>

#include "src/app/commands.h"
#include "src/app/encoding_options.h"
#include "src/eval/figures.h"

namespace posetalk {

void addFiguresCommand(CLI::App& app) {
  auto o = std::make_shared<FigureOptions>();
  CLI::App* cmd = app.add_subcommand(
      "figures",
      "Plot evaluation results: from the CSVs that `eval --out` and `eval vid2vid --out` wrote,\n"
      "Tables 1-4 and vid2vid's scores as bar charts (one bar per method) and, from poses.csv,\n"
      "every speaker's pitch, yaw and roll over the first test window, the real motion beside\n"
      "each method's. Writes table1-5, vid2vid and poses-<speaker> .png (or .svg) for the CSVs found.");
  cmd->add_option("--eval", o->input, "The folder eval --out (or eval vid2vid --out) wrote")->required();
  cmd->add_option("--out", o->output, "The folder for the figures (default: the --eval folder)");
  cmd->add_option("--format", o->format, "png or svg")->capture_default_str();
  cmd->add_option("--scale", o->scale, "PNG pixels per point (2 for high-DPI screens)")->capture_default_str();
  cmd->callback([o] {
    FigureOptions f = *o;
    if (f.output.empty()) f.output = f.input;
    for (const std::string& path : makeFigures(f)) {
      if (!globalOptions().quiet) std::fprintf(stderr, "wrote %s\n", path.c_str());
    }
  });
}

}  // namespace posetalk
