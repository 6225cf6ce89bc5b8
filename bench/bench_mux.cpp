// Mux throughput: `posetalk mux` beside the `ffmpeg` command line encoding the
// same 512x512 PNG frames and audio with the same codec settings (libx264
// preset/crf/threads, yuv420p, AAC, +faststart), measured in the same run.
// Prints frames/s for each and the ratio posetalk / ffmpeg (> 1: faster).
//
//   build/bench/bench_mux [--frames 300] [--repeats 3] [--preset medium] [--crf 18]
#include <OpenImageIO/imageio.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>
#include <vector>

#include "src/audio/wav_writer.h"

#ifndef POSETALK_BIN
#error "POSETALK_BIN must name the posetalk binary"
#endif

namespace fs = std::filesystem;

namespace {

double runSeconds(const std::string& command) {
  auto start = std::chrono::steady_clock::now();
  int status = std::system(command.c_str());
  double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  if (!WIFEXITED(status) || WEXITSTATUS(status) != 0) {
    std::fprintf(stderr, "bench_mux: command failed: %s\n", command.c_str());
    std::exit(1);
  }
  return s;
}

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

// Frames with smooth shading and moving detail, like a rendered head on a
// plain background (a flat colour would make the encoder's job trivial).
void writeFrames(const std::string& dir, int count, int size) {
  std::vector<uint8_t> px(size_t(size) * size_t(size) * 3);
  for (int f = 0; f < count; ++f) {
    const double cx = size * (0.5 + 0.1 * std::sin(f * 0.07)), cy = size * (0.45 + 0.05 * std::cos(f * 0.11));
    for (int y = 0; y < size; ++y) {
      for (int x = 0; x < size; ++x) {
        const double dx = (x - cx) / (size * 0.3), dy = (y - cy) / (size * 0.38);
        const double r2 = dx * dx + dy * dy;
        uint8_t* p = &px[(size_t(y) * size_t(size) + size_t(x)) * 3];
        if (r2 < 1.0) {
          const double shade = std::sqrt(1.0 - r2) * (0.8 + 0.2 * std::sin(x * 0.3 + y * 0.2 + f * 0.5));
          p[0] = uint8_t(std::min(255.0, 230 * shade)), p[1] = uint8_t(180 * shade), p[2] = uint8_t(150 * shade);
        } else {
          p[0] = 40, p[1] = 44, p[2] = uint8_t(52 + (y * 20) / size);
        }
      }
    }
    char name[64];
    std::snprintf(name, sizeof name, "/frame.%04d.png", f + 1);
    auto out = OIIO::ImageOutput::create(dir + name);
    out->open(dir + name, OIIO::ImageSpec(size, size, 3, OIIO::TypeDesc::UINT8));
    out->write_image(OIIO::TypeDesc::UINT8, px.data());
    out->close();
  }
}

}  // namespace

int main(int argc, char** argv) {
  int frames = 300, repeats = 3, crf = 18, size = 512, threads = 4;
  std::string preset = "medium";
  for (int i = 1; i + 1 < argc; i += 2) {
    std::string a = argv[i];
    if (a == "--frames") frames = std::atoi(argv[i + 1]);
    else if (a == "--repeats") repeats = std::atoi(argv[i + 1]);
    else if (a == "--crf") crf = std::atoi(argv[i + 1]);
    else if (a == "--preset") preset = argv[i + 1];
    else if (a == "--size") size = std::atoi(argv[i + 1]);
    else {
      std::fprintf(stderr, "bench_mux: unknown option %s\n", argv[i]);
      return 2;
    }
  }
  std::string base = fs::temp_directory_path().string() + "/posetalk-bench-XXXXXX";
  if (!mkdtemp(base.data())) return 1;
  const std::string dir = base.c_str();
  const std::string frameDir = dir + "/frames";
  fs::create_directories(frameDir);
  std::fprintf(stderr, "bench_mux: writing %d frames of %dx%d...\n", frames, size, size);
  writeFrames(frameDir, frames, size);
  // Audio exactly as long as the frames, 44.1 kHz stereo.
  const int rate = 44100;
  std::vector<float> audio(size_t(frames) * rate / 30 * 2);
  for (size_t i = 0; i < audio.size(); ++i) audio[i] = 0.3f * float(std::sin(double(i / 2) * 2 * M_PI * 220 / rate));
  posetalk::writeWav16(dir + "/audio.wav", audio, rate, 2);

  const std::string settings = " -crf " + std::to_string(crf) + " -preset " + preset;
  const std::string ours = std::string("'") + POSETALK_BIN + "' -q mux --frames '" + frameDir +
                           "' --audio '" + dir + "/audio.wav' -o '" + dir + "/ours.mp4' --fps 30 --crf " +
                           std::to_string(crf) + " --preset " + preset + " --encoder-threads " +
                           std::to_string(threads) + " --audio-bitrate 160";
  const std::string theirs = "ffmpeg -nostdin -loglevel error -y -framerate 30 -i '" + frameDir +
                             "/frame.%04d.png' -i '" + dir + "/audio.wav' -c:v libx264" + settings +
                             " -pix_fmt yuv420p -threads " + std::to_string(threads) +
                             " -c:a aac -b:a 160k -movflags +faststart -shortest '" + dir + "/ffmpeg.mp4'";
  std::vector<double> tOurs, tTheirs, sOurs, sTheirs;
  for (int r = 0; r < repeats; ++r) {  // alternate, so drift in machine load hits both
    tOurs.push_back(runSeconds(ours));
    tTheirs.push_back(runSeconds(theirs));
    // Process start-up alone (loading shared libraries), to separate it out.
    sOurs.push_back(runSeconds(std::string("'") + POSETALK_BIN + "' --version >/dev/null"));
    sTheirs.push_back(runSeconds("ffmpeg -loglevel error -version >/dev/null"));
  }
  const double fpsOurs = frames / median(tOurs), fpsTheirs = frames / median(tTheirs);
  const double steadyOurs = frames / (median(tOurs) - median(sOurs));
  const double steadyTheirs = frames / (median(tTheirs) - median(sTheirs));
  std::printf("mux %dx%d, %d frames, libx264 preset %s crf %d, %d encoder threads, median of %d\n",
              size, size, frames, preset.c_str(), crf, threads, repeats);
  std::printf("  posetalk mux : %7.1f frames/s\n", fpsOurs);
  std::printf("  ffmpeg       : %7.1f frames/s\n", fpsTheirs);
  std::printf("  ratio posetalk/ffmpeg: %.2f\n", fpsOurs / fpsTheirs);
  std::printf("  start-up: posetalk %.2f s, ffmpeg %.2f s; without it: %.1f vs %.1f frames/s, ratio %.2f\n",
              median(sOurs), median(sTheirs), steadyOurs, steadyTheirs, steadyOurs / steadyTheirs);
  std::printf("  sizes: posetalk %ju bytes, ffmpeg %ju bytes\n",
              std::uintmax_t(fs::file_size(dir + "/ours.mp4")), std::uintmax_t(fs::file_size(dir + "/ffmpeg.mp4")));
  fs::remove_all(dir);
  return 0;
}
