#include "tests/test_support.h"

#include <algorithm>

#include <cstdlib>

#include <OpenImageIO/imageio.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <thread>

#include <array>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>

extern "C" {
#include <libavformat/avformat.h>
#include <libavutil/pixdesc.h>
}

#ifndef POSETALK_BIN
#error "POSETALK_BIN must name the posetalk binary under test"
#endif

namespace posetalk::test {
namespace fs = std::filesystem;

ScratchDir::ScratchDir() {
  std::string base = fs::temp_directory_path().string() + "/posetalk-test-XXXXXX";
  char* made = mkdtemp(base.data());
  if (!made) throw std::runtime_error("mkdtemp failed");
  path_ = made;
}

ScratchDir::~ScratchDir() {
  std::error_code ec;
  // A test may have made a folder read-only; make it removable again.
  for (auto& e : fs::recursive_directory_iterator(path_, ec)) {
    if (e.is_directory(ec)) fs::permissions(e.path(), fs::perms::owner_all, fs::perm_options::add, ec);
  }
  fs::remove_all(path_, ec);
}

std::vector<std::string> ScratchDir::list() const {
  std::vector<std::string> names;
  for (auto& e : fs::directory_iterator(path_)) names.push_back(e.path().filename().string());
  return names;
}

std::vector<std::string> CommandResult::errLines() const {
  std::vector<std::string> lines;
  std::istringstream in(err);
  for (std::string line; std::getline(in, line);) lines.push_back(line);
  return lines;
}

std::string quote(const std::string& s) {
  std::string q = "'";
  for (char c : s) q += (c == '\'') ? std::string("'\\''") : std::string(1, c);
  return q + "'";
}

std::string readFile(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(f), {});
}

double timeScale() {
  double scale = 1;
  if (const char* v = std::getenv("POSETALK_TEST_TIME_SCALE"); v && *v) scale = std::max(1.0, std::atof(v));
  return scale;
}

std::string timeoutPrefix(int seconds) {
  return "timeout " + std::to_string(int(std::ceil(seconds * timeScale()))) + " ";
}

CommandResult run(const std::string& command) {
  ScratchDir capture;
  std::string out = capture / "out", err = capture / "err";
  std::string full = "(" + command + ") >" + quote(out) + " 2>" + quote(err);
  int status = std::system(full.c_str());
  CommandResult r;
  r.exitCode = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
  r.out = readFile(out);
  r.err = readFile(err);
  return r;
}

CommandResult posetalk(const std::string& args) { return run(quote(POSETALK_BIN) + " " + args); }

Background::Background(const std::string& command) {
  const std::string script = "exec " + command;
  pid_ = fork();
  if (pid_ < 0) throw std::runtime_error("fork failed");
  if (pid_ == 0) {
    execl("/bin/sh", "sh", "-c", script.c_str(), static_cast<char*>(nullptr));
    _exit(127);
  }
}

Background::~Background() {
  if (running()) {
    ::kill(pid_, SIGKILL);
    wait();
  }
}

bool Background::kill(int signal) { return running() && ::kill(pid_, signal) == 0; }

int Background::wait() {
  if (!reaped_) {
    while (waitpid(pid_, &status_, 0) < 0 && errno == EINTR) {
    }
    reaped_ = true;
  }
  return status_;
}

bool Background::running() {
  if (reaped_) return false;
  const pid_t r = waitpid(pid_, &status_, WNOHANG);
  if (r == pid_) reaped_ = true;
  return !reaped_;
}

bool waitUntil(const std::function<bool()>& ready, double seconds) {
  const auto until = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds * timeScale());
  while (!ready()) {
    if (std::chrono::steady_clock::now() > until) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  return true;
}

std::string ictFaceKitFolder(const std::string& sourceDir) {
  const char* env = std::getenv("POSETALK_SHARED");
  return (env && *env ? std::string(env) : sourceDir + "/../shared") + "/facemodels/ict-facekit";
}

bool sharedFolderRequired(const char* ci, const char* shared, bool besideTheCheckout) {
  return (shared && *shared) || (ci && std::string(ci) == "true" && besideTheCheckout);
}

bool sharedFolderRequired(const std::string& sourceDir) {
  return sharedFolderRequired(std::getenv("CI"), std::getenv("POSETALK_SHARED"),
                              std::filesystem::is_directory(sourceDir + "/../shared"));
}

void ffmpeg(const std::string& args) {
  CommandResult r = run("ffmpeg -nostdin -hide_banner -loglevel error -y " + args);
  ASSERT_EQ(r.exitCode, 0) << "ffmpeg " << args << "\n" << r.err;
}

const StreamProbe* MediaProbe::find(const std::string& type) const {
  for (const auto& s : streams) {
    if (s.type == type) return &s;
  }
  return nullptr;
}

MediaProbe probe(const std::string& path) {
  MediaProbe result;
  AVFormatContext* format = nullptr;
  if (avformat_open_input(&format, path.c_str(), nullptr, nullptr) < 0) return result;
  avformat_find_stream_info(format, nullptr);
  result.format = format->iformat->name;
  for (unsigned i = 0; i < format->nb_streams; ++i) {
    const AVStream* st = format->streams[i];
    const AVCodecParameters* par = st->codecpar;
    StreamProbe s;
    s.type = par->codec_type == AVMEDIA_TYPE_VIDEO   ? "video"
             : par->codec_type == AVMEDIA_TYPE_AUDIO ? "audio"
                                                     : "other";
    s.codec = avcodec_get_name(par->codec_id);
    if (st->duration != AV_NOPTS_VALUE) s.durationSeconds = double(st->duration) * av_q2d(st->time_base);
    if (st->start_time != AV_NOPTS_VALUE) s.startSeconds = double(st->start_time) * av_q2d(st->time_base);
    s.width = par->width;
    s.height = par->height;
    if (s.type == "video") {
      const char* name = av_get_pix_fmt_name(static_cast<AVPixelFormat>(par->format));
      s.pixelFormat = name ? name : "";
    }
    s.sampleRate = par->sample_rate;
    s.channels = par->ch_layout.nb_channels;
    result.streams.push_back(s);
  }
  avformat_close_input(&format);
  return result;
}

std::vector<std::string> mp4TopLevelBoxes(const std::string& path) {
  std::vector<std::string> boxes;
  std::ifstream f(path, std::ios::binary | std::ios::ate);
  const auto size = static_cast<uint64_t>(f.tellg());
  uint64_t pos = 0;
  while (pos + 8 <= size) {
    f.seekg(std::streamoff(pos));
    unsigned char h[16];
    f.read(reinterpret_cast<char*>(h), 8);
    uint64_t box = (uint64_t(h[0]) << 24) | (uint64_t(h[1]) << 16) | (uint64_t(h[2]) << 8) | h[3];
    boxes.emplace_back(reinterpret_cast<char*>(h + 4), 4);
    if (box == 1) {  // 64-bit size follows
      f.read(reinterpret_cast<char*>(h + 8), 8);
      box = 0;
      for (int k = 8; k < 16; ++k) box = (box << 8) | h[k];
    }
    if (box < 8) break;
    pos += box;
  }
  return boxes;
}

double measureFrequency(const std::vector<float>& samples, int sampleRate, int channels,
                        int channel) {
  std::vector<double> crossings;
  const size_t n = samples.size() / size_t(channels);
  // Skip the first and last 10%: codec and resampler edges.
  for (size_t i = n / 10 + 1; i < n - n / 10; ++i) {
    double a = samples[(i - 1) * size_t(channels) + size_t(channel)];
    double b = samples[i * size_t(channels) + size_t(channel)];
    if (a < 0 && b >= 0) crossings.push_back(double(i - 1) + a / (a - b));
  }
  if (crossings.size() < 2) return 0;
  return double(crossings.size() - 1) * sampleRate / (crossings.back() - crossings.front());
}

void writeSolidPng(const std::string& path, int width, int height, uint8_t r, uint8_t g, uint8_t b) {
  std::vector<uint8_t> px(size_t(width) * size_t(height) * 3);
  for (size_t i = 0; i < px.size(); i += 3) px[i] = r, px[i + 1] = g, px[i + 2] = b;
  auto out = OIIO::ImageOutput::create(path);
  ASSERT_TRUE(out) << path;
  OIIO::ImageSpec spec(width, height, 3, OIIO::TypeDesc::UINT8);
  ASSERT_TRUE(out->open(path, spec));
  ASSERT_TRUE(out->write_image(OIIO::TypeDesc::UINT8, px.data()));
  out->close();
}

}  // namespace posetalk::test

namespace {
// Keep FFmpeg's own log lines out of the test output; posetalk reports itself.
const bool kQuietFfmpeg = [] {
  av_log_set_level(AV_LOG_QUIET);
  return true;
}();
}  // namespace
