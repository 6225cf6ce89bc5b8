// posetalk: speech in, MP4 of a ray-traced 3D talking head out.
//
// One top-level catch turns every user error into one line on stderr,
// "posetalk <command>: error: <file or option>: <what is wrong>", and a
// nonzero exit: 1 for bad input or a failed run, 2 for bad usage.
#include <CLI/CLI.hpp>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <string>

#include "src/app/commands.h"
#include "src/app/encoding_options.h"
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

// Every number option: finite (CLI11 reads "nan" and "inf" as doubles,
// and they slip past a range check such as minutes > 0), and no sign on an
// unsigned one (CLI11 wraps --seed -1 to 2^64 - 1).
void checkNumbers(CLI::App& app) {
  for (CLI::Option* o : app.get_options()) {
    const std::string type = o->get_type_name();
    if (type.rfind("FLOAT", 0) == 0) {
      o->check(CLI::Validator(
          [](std::string& v) {
            char* end = nullptr;
            const double x = std::strtod(v.c_str(), &end);
            return end != v.c_str() && *end == '\0' && !std::isfinite(x) ? std::string("expected a finite number")
                                                                            : std::string();
          },
          "", "finite"));
    } else if (type.rfind("UINT", 0) == 0) {
      o->check(CLI::Validator(
          [](std::string& v) {
            return v.find('-') != std::string::npos ? std::string("expected a whole number, 0 or more") : std::string();
          },
          "", "unsigned"));
    }
  }
  for (CLI::App* sub : app.get_subcommands({})) checkNumbers(*sub);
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

  // --quiet and --verbose take effect once, after parsing, before any command runs.
  app.parse_complete_callback([] { applyGlobalOptions(); });
  addSynthCommand(app);
  addRenderCommand(app);
  addExportCommand(app);
  addFeaturesCommand(app);
  addMuxCommand(app);
  addCommandGroups(app);
  checkNumbers(app);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    if (e.get_exit_code() == 0) return app.exit(e);  // --help, --version
    // "posetalk bogus": CLI11 says only that a subcommand is required.
    const std::vector<std::string> rest = app.remaining();
    if (app.get_subcommands().empty() && !rest.empty() && rest.front().rfind("-", 0) != 0) {
      std::string names;
      for (const CLI::App* c : app.get_subcommands({})) names += (names.empty() ? "" : ", ") + c->get_name();
      std::fprintf(stderr, "posetalk: error: %s: not a posetalk command (the commands: %s)\n",
                   oneLine(rest.front()).c_str(), names.c_str());
      return 2;
    }
    if (app.get_subcommands().empty() && rest.empty()) {
      std::string names;
      for (const CLI::App* c : app.get_subcommands({})) names += (names.empty() ? "" : ", ") + c->get_name();
      std::fprintf(stderr, "posetalk: error: give a command: %s (posetalk --help says more)\n", names.c_str());
      return 2;
    }
    std::fprintf(stderr, "%s: error: %s\n", commandName(app).c_str(), oneLine(e.what()).c_str());
    return 2;
  } catch (const UsageError& e) {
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
