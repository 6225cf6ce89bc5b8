// The whole `posetalk synth`, as a user runs it: 30 s of recorded human
// speech (scripts/make-human-speech.sh's allison-16k) to a 512x512 MP4 at the
// default settings, beside the old default (4 samples in every pixel) and
// the --vid2vid path at 256x256, all in the same run. For each: the
// real-time factor (wall time / audio length), synth's own stage times
// (`synth --stats`: sound track, features and motion, rendering, what
// encoding adds), frames/s and peak memory; then the default's speed-up
// over the old default. Image quality per setting (PSNR against 256 samples)
// is bench_render's.
//
//   build/bench/bench_synth [--audio FILE] [--seconds 30]
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "bench/bench_common.h"

#ifndef POSETALK_BIN
#error "POSETALK_BIN must name the posetalk binary"
#endif

namespace fs = std::filesystem;

namespace {

std::string quote(const std::string& s) { return posetalk::bench::shellQuote(s); }

struct Run {
  double wall = 0;
  std::string stats;  // synth's --stats line
};

Run runSynth(const std::string& audio, const std::string& out, const std::string& extra, const fs::path& dir) {
  const fs::path log = dir / "stats.txt";
  const std::string command = quote(POSETALK_BIN) + " -q synth --stats --audio " + quote(audio) + " -o " + quote(out) +
                              " " + extra + " 2> " + quote(log.string());
  const auto start = std::chrono::steady_clock::now();
  const int status = std::system(command.c_str());
  Run r;
  r.wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  std::ifstream in(log);
  std::stringstream text;
  text << in.rdbuf();
  if (!WIFEXITED(status) || WEXITSTATUS(status) != 0) {
    std::fprintf(stderr, "bench_synth: failed: %s\n%s", command.c_str(), text.str().c_str());
    std::exit(1);
  }
  r.stats = text.str();
  while (!r.stats.empty() && r.stats.back() == '\n') r.stats.pop_back();
  return r;
}

}  // namespace

int main(int argc, char** argv) {
  std::string audio;
  int seconds = 30;
  for (int i = 1; i + 1 < argc; i += 2) {
    const std::string a = argv[i];
    if (a == "--audio") audio = argv[i + 1];
    else if (a == "--seconds") seconds = std::atoi(argv[i + 1]);
    else {
      std::fprintf(stderr, "bench_synth: unknown option %s\n", argv[i]);
      return 2;
    }
  }
  const fs::path dir = fs::temp_directory_path() / ("posetalk-bench-synth-" + std::to_string(getpid()));
  fs::create_directories(dir);
  if (audio.empty()) {
    const std::string make = "sh " + quote(POSETALK_SOURCE_DIR "/scripts/make-human-speech.sh") + " " +
                             quote((dir / "speech").string()) + " " + std::to_string(seconds) + " > /dev/null";
    if (std::system(make.c_str()) != 0) {
      std::fprintf(stderr, "bench_synth: scripts/make-human-speech.sh failed (run scripts/install-deps.sh)\n");
      return 1;
    }
    audio = (dir / "speech" / "allison-16k.wav").string();
  }
  std::printf("bench_synth: posetalk synth on %s\n", audio.c_str());
  struct Setting {
    const char* name;
    std::string options;
  };
  const std::vector<Setting> settings = {
      {"defaults (512x512, 9 spp adaptive, x264 medium)", ""},
      {"old default (4 spp in every pixel)", "-D samples=4 -D adaptive_contrast=0"},
      {"--vid2vid models/vid2vid-ada.v2v at 256x256",
       "--width 256 --height 256 --vid2vid " + quote(POSETALK_SOURCE_DIR "/models/vid2vid-ada.v2v")},
  };
  std::vector<double> walls;
  for (const Setting& s : settings) {
    const Run r = runSynth(audio, (dir / "out.mp4").string(), s.options, dir);
    walls.push_back(r.wall);
    std::printf("  %-50s wall %.2f s\n    %s\n", s.name, r.wall, r.stats.c_str());
    std::fflush(stdout);
  }
  std::printf("  defaults / old default: %.2fx the speed\n", walls[1] / walls[0]);
  fs::remove_all(dir);
  return 0;
}
