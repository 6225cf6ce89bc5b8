// Helpers the suites share: scratch folders, running commands (the real
// posetalk binary and FFmpeg's own ffmpeg to make test inputs), reading media
// back with libavformat, and measuring a tone's frequency.
#pragma once

#include <gtest/gtest.h>

#include <sys/types.h>

#include <cstdint>
#include <filesystem>
#include <functional>
#include <string>
#include <vector>

namespace posetalk::test {

// A fresh folder under the build's temp dir, removed with everything in it.
class ScratchDir {
 public:
  ScratchDir();
  ~ScratchDir();
  const std::string& path() const { return path_; }
  std::string operator/(const std::string& name) const { return path_ + "/" + name; }
  // Files in the folder (names only), to check nothing was left behind.
  std::vector<std::string> list() const;

 private:
  std::string path_;
};

struct CommandResult {
  int exitCode = -1;
  std::string out, err;
  // stderr split into lines (no trailing empty line).
  std::vector<std::string> errLines() const;
};

// "timeout N " for a command line, N times $POSETALK_TEST_TIME_SCALE (default
// 1): a bound that catches hangs, widened where everything runs slower on
// purpose (scripts/check-sanitizers.sh sets 6 for ASan and UBSan).
std::string timeoutPrefix(int seconds);
// That factor ($POSETALK_TEST_TIME_SCALE, at least 1).
double timeScale();

// Runs `command` through /bin/sh, capturing stdout and stderr.
CommandResult run(const std::string& command);
// Runs the posetalk binary under test with `args` (already shell-quoted).
CommandResult posetalk(const std::string& args);
// Runs ffmpeg quietly to make a test input; fails the test on error.
void ffmpeg(const std::string& args);
std::string quote(const std::string& s);

struct StreamProbe {
  std::string type;   // "video" or "audio"
  std::string codec;  // "h264", "aac", ...
  double durationSeconds = 0;
  double startSeconds = 0;  // the stream's start_time (edit lists applied)
  int width = 0, height = 0;
  std::string pixelFormat;
  int sampleRate = 0, channels = 0;
};
struct MediaProbe {
  std::string format;
  std::vector<StreamProbe> streams;
  const StreamProbe* find(const std::string& type) const;
};
// Reads a media file's streams with libavformat.
MediaProbe probe(const std::string& path);
// The order of the top-level MP4 boxes ("ftyp", "moov", "mdat", ...).
std::vector<std::string> mp4TopLevelBoxes(const std::string& path);

// The frequency of a pure tone, from its rising zero crossings (interpolated).
double measureFrequency(const std::vector<float>& samples, int sampleRate, int channels = 1,
                        int channel = 0);

// Writes an 8-bit RGB PNG filled with one colour.
void writeSolidPng(const std::string& path, int width, int height, uint8_t r, uint8_t g, uint8_t b);

std::string readFile(const std::string& path);

// A command started in the background through /bin/sh -c "exec COMMAND", so
// pid() is the command's own process (to be signalled, e.g. SIGKILL mid-run).
// The destructor kills and reaps it if it is still running.
class Background {
 public:
  explicit Background(const std::string& command);
  ~Background();
  Background(const Background&) = delete;
  Background& operator=(const Background&) = delete;
  pid_t pid() const { return pid_; }
  // Sends `signal`; false if the process is gone already.
  bool kill(int signal);
  // Waits for the process to end; its raw waitpid() status (WIFEXITED, WIFSIGNALED, ...).
  int wait();
  // True while it runs (reaps it, keeping the status for wait(), once it has ended).
  bool running();

 private:
  pid_t pid_ = -1;
  int status_ = 0;
  bool reaped_ = false;
};

// Polls `ready` every few milliseconds until it is true (returns true) or
// `seconds` times timeScale() have passed (returns false): under the
// sanitizers a PGFace training took more than 60 s to its first checkpoint.
bool waitUntil(const std::function<bool()>& ready, double seconds);

// Where the tests find the ICT-FaceKit subset: $POSETALK_SHARED/facemodels/ict-facekit
// when POSETALK_SHARED is set (and not empty), else ../shared/facemodels/ict-facekit
// beside the checkout `sourceDir`.
std::string ictFaceKitFolder(const std::string& sourceDir);
// Whether a missing ICT-FaceKit subset is a failure rather than a skip: when
// POSETALK_SHARED is set (it names where the folder must be), or on CI
// (CI=true) when a shared folder sits beside the checkout but the subset is
// not where the tests look (a wrong path must not turn the tests into
// skips). A CI machine with no shared folder at all skips them: many CI
// services set CI=true on clones that never have one. `ci` and `shared` are
// those variables' values (nullptr: unset).
bool sharedFolderRequired(const char* ci, const char* shared, bool besideTheCheckout);
bool sharedFolderRequired(const std::string& sourceDir);  // from the environment and the checkout's neighbours

}  // namespace posetalk::test

// In a test body: `folder` names the ICT-FaceKit subset (ictFaceKitFolder), and
// the test fails if it is missing where it is required (sharedFolderRequired),
// else skips with a note saying how to run it.
#define POSETALK_NEED_ICT_FACEKIT(folder, sourceDir)                                                              \
  const std::string folder = ::posetalk::test::ictFaceKitFolder(sourceDir);                                     \
  if (!std::filesystem::exists(folder + "/generic_neutral_mesh.obj")) {                                         \
    if (::posetalk::test::sharedFolderRequired(sourceDir)) {                                                    \
      FAIL() << "the ICT-FaceKit subset is not at " << folder                                                   \
             << ", and POSETALK_SHARED (or CI=true with ../shared present) says it must be there";             \
    }                                                                                                           \
    GTEST_SKIP() << "the ICT-FaceKit subset is not at " << folder                                               \
                 << " (set POSETALK_SHARED to the folder holding facemodels/)";                                \
  }

namespace posetalk::test {

}  // namespace posetalk::test
