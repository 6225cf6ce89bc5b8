// posetalk: speech in, MP4 of a ray-traced 3D talking head out.
//
// One top-level catch turns every user error into one line on stderr,
// "posetalk <command>: error: <file or option>: <what is wrong>", and a
// nonzero exit: 1 for bad input or a failed run, 2 for bad usage.
#include <CLI/CLI.hpp>

#include <cstdio>
#include <exception>
#include <string>

#include "src/app/commands.h"
#include "src/audio/audio_decoder.h"
#include "src/core/atomic_output.h"
#include "src/core/error.h"
#include "src/core/progress.h"

#ifndef POSETALK_VERSION
#define POSETALK_VERSION "unknown"
#endif

namespace {

std::string commandName(const CLI::App& app) {
  std::string name = "posetalk";
  const CLI::App* at = &app;
  while (true) {
    auto subs = at->get_subcommands();
    if (subs.empty()) break;
    at = subs.front();
    name += " " + at->get_name();
  }
  return name;
}

// Messages are one line: fold any newline a library put into one.
std::string oneLine(std::string s) {
  while (!s.empty() && (s.back() == '\n' || s.back() == '\r')) s.pop_back();
  for (char& c : s) {
    if (c == '\n' || c == '\r') c = ' ';
  }
  return s;
}

}  // namespace

int main(int argc, char** argv) {
  using namespace posetalk;
  installCleanupSignalHandlers();

  CLI::App app{"posetalk " POSETALK_VERSION
               ": audio-driven 3D talking heads with personalized head motion.\n"
               "Speech in; out comes an MP4 of a ray-traced 3D head whose lips follow the words\n"
               "and whose head moves the way one particular person moves when they talk.\n"
               "Run `posetalk <command> --help` for a command's options."};
  app.require_subcommand(1);
  app.fallthrough();
  app.set_version_flag("--version", "posetalk " POSETALK_VERSION);
  GlobalOptions& g = globalOptions();
  app.add_flag("-q,--quiet", g.quiet, "No progress bar or notes on stderr (errors still print)");
  app.add_flag("-v,--verbose", g.verbose, "Also print FFmpeg's own warnings");
  app.add_option("--threads", g.threads, "Worker threads; 0 = all cores. Output bytes never depend on it")
      ->check(CLI::Range(0, 1024));
  app.add_option("--seed", g.seed, "Seed of every random choice; same seed, same output")
      ->each([&g](const std::string&) { g.seedGiven = true; });

  addSynthCommand(app);
  addRenderCommand(app);
  addFeaturesCommand(app);
  addMuxCommand(app);
  addCommandGroups(app);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    if (e.get_exit_code() == 0) return app.exit(e);  // --help, --version
    std::fprintf(stderr, "%s: error: %s\n", commandName(app).c_str(), oneLine(e.what()).c_str());
    return 2;
  } catch (const Error& e) {
    std::fprintf(stderr, "%s: error: %s\n", commandName(app).c_str(), oneLine(e.what()).c_str());
    return 1;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "%s: error: %s\n", commandName(app).c_str(), oneLine(e.what()).c_str());
    return 1;
  }
  return 0;
}
