// The posetalk binary as users run it: mux and synth end to end, --help on
// every subcommand, and every bad input answered by one line naming the file
// or option, a nonzero exit, and nothing at the output path.
#include <gtest/gtest.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/sysmacros.h>
#include <sys/un.h>
#include <sys/wait.h>
#include <fcntl.h>
#include <signal.h>
#include <unistd.h>

#include <filesystem>
#include <functional>
#include <fstream>
#include <set>

#include <OpenImageIO/imageio.h>

#include "src/audio/wav_writer.h"
#include "src/video/mp4_writer.h"
#include "tests/test_support.h"

namespace posetalk {
namespace {

using test::quote;
using test::ScratchDir;
namespace fs = std::filesystem;

// A speech-like test sound: a tone of `seconds` at 44.1 kHz stereo.
std::string makeTone(const ScratchDir& dir, const std::string& name, double seconds) {
  const std::string path = dir / name;
  test::ffmpeg("-f lavfi -i sine=frequency=220:sample_rate=44100:duration=" +
               std::to_string(seconds) + " -ac 2 -c:a pcm_s16le " + quote(path));
  return path;
}

std::string makeFrames(const ScratchDir& dir, int count, int width = 64, int height = 48) {
  const std::string frames = dir / "frames";
  fs::create_directories(frames);
  for (int i = 0; i < count; ++i) {
    char name[32];
    std::snprintf(name, sizeof name, "/frame.%04d.png", i + 1);
    test::writeSolidPng(frames + name, width, height, uint8_t(i * 5), 100, 150);
  }
  return frames;
}

void expectMatchingDurations(const std::string& mp4, double fps) {
  test::MediaProbe p = test::probe(mp4);
  const test::StreamProbe* v = p.find("video");
  const test::StreamProbe* a = p.find("audio");
  ASSERT_TRUE(v && a) << mp4;
  EXPECT_EQ(v->codec, "h264");
  EXPECT_EQ(a->codec, "aac");
  EXPECT_EQ(v->pixelFormat, "yuv420p");
  EXPECT_NEAR(v->durationSeconds, a->durationSeconds, 1.0 / fps);
}

TEST(Mux, FolderOfFramesAndSpeechMakeAnMp4) {
  ScratchDir dir;
  const std::string frames = makeFrames(dir, 45);
  const std::string audio = makeTone(dir, "speech.wav", 1.5);
  const std::string out = dir / "out.mp4";
  test::CommandResult r = test::posetalk("mux --frames " + quote(frames) + " --audio " +
                                         quote(audio) + " -o " + quote(out));
  ASSERT_EQ(r.exitCode, 0) << r.err;
  expectMatchingDurations(out, 30);
  const test::MediaProbe media = test::probe(out);  // kept: find() points into it
  const test::StreamProbe* a = media.find("audio");
  ASSERT_TRUE(a);
  EXPECT_EQ(a->sampleRate, 44100);  // the sound track keeps the speech's own rate
  EXPECT_EQ(a->channels, 2);
  // ffprobe, the tool users check with, agrees.
  test::CommandResult probe = test::run(
      "ffprobe -v error -show_entries stream=codec_name -of csv=p=0 " + quote(out));
  EXPECT_EQ(probe.out, "h264\naac\n");
}

TEST(Mux, PatternsSelectFramesByNumber) {
  ScratchDir dir;
  const std::string frames = makeFrames(dir, 12);
  test::writeSolidPng(frames + "/other.png", 64, 48, 0, 0, 0);  // not matched by the pattern
  const std::string audio = makeTone(dir, "a.wav", 0.4);
  for (std::string pattern : {"frame.####.png", "frame.%04d.png"}) {
    const std::string out = dir / "out.mp4";
    test::CommandResult r = test::posetalk("mux --frames " + quote(frames + "/" + pattern) +
                                           " --audio " + quote(audio) + " -o " + quote(out));
    ASSERT_EQ(r.exitCode, 0) << pattern << ": " << r.err;
    expectMatchingDurations(out, 30);
    fs::remove(out);
  }
}

TEST(Mux, TheAudioSetsTheLength) {
  ScratchDir dir;
  const std::string frames = makeFrames(dir, 10);
  const std::string audio = makeTone(dir, "a.wav", 2.0);
  const std::string out = dir / "out.mp4";
  test::CommandResult r = test::posetalk("mux --fps 25 --frames " + quote(frames) + " --audio " +
                                         quote(audio) + " -o " + quote(out));
  ASSERT_EQ(r.exitCode, 0) << r.err;
  EXPECT_NE(r.err.find("held the last frame"), std::string::npos) << r.err;
  test::MediaProbe p = test::probe(out);
  ASSERT_TRUE(p.find("video"));
  EXPECT_NEAR(p.find("video")->durationSeconds, 2.0, 1.0 / 25);
  expectMatchingDurations(out, 25);
}

TEST(Mux, ReadsLinearExrFrames) {
  ScratchDir dir;
  const std::string frames = dir / "exr";
  fs::create_directories(frames);
  std::vector<float> px(32 * 32 * 4, 0.5f);  // RGBA, linear 0.5 = sRGB 188
  for (int i = 0; i < 5; ++i) {
    const std::string path = frames + "/f" + std::to_string(i) + ".exr";
    auto out = OIIO::ImageOutput::create(path);
    ASSERT_TRUE(out);
    ASSERT_TRUE(out->open(path, OIIO::ImageSpec(32, 32, 4, OIIO::TypeDesc::HALF)));
    ASSERT_TRUE(out->write_image(OIIO::TypeDesc::FLOAT, px.data()));
    out->close();
  }
  const std::string out = dir / "out.mp4";
  test::CommandResult r = test::posetalk("-q mux --frames " + quote(frames) + " --audio " +
                                         quote(makeTone(dir, "a.wav", 0.2)) + " -o " + quote(out));
  ASSERT_EQ(r.exitCode, 0) << r.err;
  EXPECT_TRUE(r.err.empty()) << "--quiet printed: " << r.err;
  const std::string raw = dir / "f.gray";
  test::ffmpeg("-i " + quote(out) + " -frames:v 1 -f rawvideo -pix_fmt gray " + quote(raw));
  std::string y = test::readFile(raw);
  ASSERT_FALSE(y.empty());
  // Linear 0.5 is sRGB 188; ffmpeg's gray output expands the limited range back.
  EXPECT_NEAR(uint8_t(y[y.size() / 2]), 188, 3);
}

TEST(Synth, SpeaksTextIntoAnMp4) {
  ScratchDir dir;
  const std::string out = dir / "talk.mp4";
  test::CommandResult r =
      test::posetalk("synth --text 'Hello there.' --width 128 --height 96 -o " + quote(out));
  ASSERT_EQ(r.exitCode, 0) << r.err;
  expectMatchingDurations(out, 30);
  test::MediaProbe p = test::probe(out);
  EXPECT_GT(p.find("audio")->durationSeconds, 0.4);
  EXPECT_EQ(p.find("video")->width, 128);
}

TEST(Synth, TakesAnyAudioFile) {
  ScratchDir dir;
  const std::string audio = dir / "speech.m4a";
  test::ffmpeg("-f lavfi -i sine=frequency=300:sample_rate=48000:duration=1 -c:a aac " +
               quote(audio));
  const std::string out = dir / "talk.mp4";
  test::CommandResult r = test::posetalk("synth --audio " + quote(audio) +
                                         " --width 64 --height 64 --fps 24 -o " + quote(out));
  ASSERT_EQ(r.exitCode, 0) << r.err;
  expectMatchingDurations(out, 24);
}

bool isCharDevice(const std::string& path, unsigned major, unsigned minor) {
  struct stat st {};
  return lstat(path.c_str(), &st) == 0 && S_ISCHR(st.st_mode) && st.st_rdev == makedev(major, minor);
}

// -o /dev/null times a run: the MP4 goes nowhere and /dev/null stays a
// device; /dev/full is one line; a link is followed; a socket is refused.
TEST(Synth, ADeviceIsASinkALinkIsFollowedASocketIsRefused) {
  ScratchDir dir;
  const std::string tiny = "-q synth -D camera.width=64 -D camera.height=64 -D samples=1 --text 'Hi.' -o ";
  const std::string tmp = dir / "tmp";
  fs::create_directories(tmp);
  const std::string env = "TMPDIR=" + quote(tmp) + " ";
  if (geteuid() == 0) {
    // A node of /dev/null's and /dev/full's numbers first: should posetalk
    // ever replace the node again, only the scratch one is lost.
    const std::string null = dir / "null", full = dir / "full";
    ASSERT_EQ(mknod(null.c_str(), S_IFCHR | 0666, makedev(1, 3)), 0);
    ASSERT_EQ(mknod(full.c_str(), S_IFCHR | 0666, makedev(1, 7)), 0);
    test::CommandResult r = test::run(env + test::timeoutPrefix(120) + quote(POSETALK_BIN) + " " + tiny + quote(null));
    ASSERT_EQ(r.exitCode, 0) << r.err;
    ASSERT_TRUE(isCharDevice(null, 1, 3)) << "synth -o replaced a device node with a file";
    r = test::run(env + test::timeoutPrefix(120) + quote(POSETALK_BIN) + " " + tiny + quote(full));
    EXPECT_EQ(r.exitCode, 1);
    ASSERT_EQ(r.errLines().size(), 1u) << r.err;
    EXPECT_NE(r.err.find("-o " + full + ": write failed: No space left on device"), std::string::npos) << r.err;
    EXPECT_TRUE(isCharDevice(full, 1, 7));
  }
  test::CommandResult r = test::run(env + test::timeoutPrefix(120) + quote(POSETALK_BIN) + " " + tiny + "/dev/null");
  EXPECT_EQ(r.exitCode, 0) << r.err;
  EXPECT_TRUE(isCharDevice("/dev/null", 1, 3)) << "/dev/null is no longer a character device";
  EXPECT_TRUE(fs::is_empty(tmp)) << "the scratch MP4 was left in $TMPDIR";

  std::ofstream(dir / "real.mp4") << "an earlier take";
  fs::create_symlink("real.mp4", dir / "link.mp4");
  r = test::posetalk(tiny + quote(dir / "link.mp4"));
  ASSERT_EQ(r.exitCode, 0) << r.err;
  EXPECT_TRUE(fs::is_symlink(dir / "link.mp4"));
  EXPECT_EQ(fs::read_symlink(dir / "link.mp4"), "real.mp4");
  expectMatchingDurations(dir / "real.mp4", 30);

  const std::string sock = dir / "out.sock";
  const int fd = socket(AF_UNIX, SOCK_STREAM, 0);
  sockaddr_un addr{};
  addr.sun_family = AF_UNIX;
  std::snprintf(addr.sun_path, sizeof addr.sun_path, "%s", sock.c_str());
  ASSERT_EQ(bind(fd, reinterpret_cast<const sockaddr*>(&addr), sizeof addr), 0);
  r = test::posetalk(tiny + quote(sock));
  close(fd);
  EXPECT_EQ(r.exitCode, 1);
  ASSERT_EQ(r.errLines().size(), 1u) << r.err;
  EXPECT_NE(r.err.find("-o " + sock + ": is a socket"), std::string::npos) << r.err;
  EXPECT_TRUE(fs::is_socket(sock));
}

TEST(Cli, EverySubcommandHasHelp) {
  for (std::string cmd : {"", "synth", "mux", "render", "features", "dataset", "dataset synth",
                          "dataset import", "dataset check", "dataset info", "train", "train posegan", "train pgface", "train vid2vid", "dataset render-video", "eval vid2vid", "eval video", "finetune", "predict", "eval", "figures",
                          "model", "model info", "model import"}) {
    test::CommandResult r = test::posetalk(cmd + " --help");
    EXPECT_EQ(r.exitCode, 0) << cmd;
    EXPECT_NE(r.out.find("Usage:"), std::string::npos) << cmd;
  }
}

// --- Bad input: one line naming the culprit, nonzero exit, nothing written. ---

struct BadRun {
  std::string args;      // after "posetalk"
  std::string culprit;   // what the error line must name
};

void expectCleanFailure(const ScratchDir& outDir, const std::string& out, const BadRun& bad) {
  test::CommandResult r = test::posetalk(bad.args);
  EXPECT_NE(r.exitCode, 0) << bad.args;
  std::vector<std::string> lines = r.errLines();
  ASSERT_EQ(lines.size(), 1u) << bad.args << "\nstderr:\n" << r.err;
  EXPECT_NE(lines[0].find("error"), std::string::npos) << lines[0];
  EXPECT_NE(lines[0].find(bad.culprit), std::string::npos) << lines[0];
  EXPECT_FALSE(fs::exists(out)) << out << " was left behind by: " << bad.args;
  for (const std::string& name : outDir.list()) {
    EXPECT_EQ(name.find(".tmp"), std::string::npos) << "temporary file left: " << name;
  }
}

class BadInput : public ::testing::Test {
 protected:
  void SetUp() override {
    frames = makeFrames(in, 3);
    audio = makeTone(in, "ok.wav", 0.3);
    outPath = out / "out.mp4";
  }
  // Each bad audio file, given to both mux and synth.
  void expectBadAudio(const std::string& file, const std::string& culprit) {
    expectCleanFailure(out, outPath, {"mux --frames " + quote(frames) + " --audio " + quote(file) +
                                          " -o " + quote(outPath), culprit});
    expectCleanFailure(out, outPath, {"synth --audio " + quote(file) + " -o " + quote(outPath),
                                      culprit});
  }
  ScratchDir in, out;
  std::string frames, audio, outPath;
};

TEST_F(BadInput, MissingAudioFile) { expectBadAudio(in / "nope.wav", "nope.wav: no such file"); }

TEST_F(BadInput, FolderAsAudio) { expectBadAudio(in.path(), "is a folder"); }

TEST_F(BadInput, EmptyFile) {
  std::ofstream(in / "empty.wav").close();
  expectBadAudio(in / "empty.wav", "empty.wav: is empty");
}

TEST_F(BadInput, TextFileRenamedWav) {
  std::ofstream(in / "notes.wav") << "These are my notes, not a sound.\nSecond line.\n";
  expectBadAudio(in / "notes.wav", "notes.wav");
}

TEST_F(BadInput, WavHeaderPromisesMoreThanTheFileHolds) {
  const std::string full = makeTone(in, "full.wav", 2.0);
  std::string bytes = test::readFile(full);
  std::ofstream(in / "cut.wav", std::ios::binary) << bytes.substr(0, bytes.size() / 2);
  expectBadAudio(in / "cut.wav", "cut.wav: truncated WAV");
}

TEST_F(BadInput, VideoWithoutAudio) {
  const std::string video = in / "silent.mp4";
  test::ffmpeg("-f lavfi -i testsrc=size=64x48:rate=25:duration=1 -c:v libx264 -preset ultrafast " +
               quote(video));
  expectBadAudio(video, "silent.mp4: has a video stream but no audio stream");
}

TEST_F(BadInput, ZeroLengthAudio) {
  writeWav16(in / "zero.wav", {}, 16000, 1);
  expectBadAudio(in / "zero.wav", "zero.wav: contains no audio samples");
}

TEST_F(BadInput, UnwritableOutputFolder) {
  // A read-only folder stops everyone but root; root is stopped by sysfs.
  std::vector<std::string> candidates;
  const std::string ro = in / "readonly";
  fs::create_directories(ro);
  chmod(ro.c_str(), 0555);
  candidates.push_back(ro);
  candidates.push_back("/sys");
  std::string unwritable;
  for (const std::string& dir : candidates) {
    const std::string probePath = dir + "/.posetalk-write-probe";
    int fd = open(probePath.c_str(), O_WRONLY | O_CREAT | O_EXCL, 0644);
    if (fd < 0) {
      unwritable = dir;
      break;
    }
    close(fd);
    unlink(probePath.c_str());
  }
  ASSERT_FALSE(unwritable.empty()) << "no unwritable folder found to test with";
  const std::string target = unwritable + "/out.mp4";
  for (std::string cmd : {"mux --frames " + quote(frames) + " --audio " + quote(audio),
                          "synth --audio " + quote(audio)}) {
    test::CommandResult r = test::posetalk(cmd + " -o " + quote(target));
    EXPECT_NE(r.exitCode, 0);
    ASSERT_EQ(r.errLines().size(), 1u) << r.err;
    EXPECT_NE(r.err.find("cannot write to folder " + unwritable), std::string::npos) << r.err;
    EXPECT_FALSE(fs::exists(target));
  }
}

// Missing parent folders of an output are made (newcomer_test.cpp has every
// command); one that cannot be made is one line naming it.
TEST_F(BadInput, MissingOutputFoldersAreMadeOrNamed) {
  const std::string target = out / "no/such/folder/out.mp4";
  test::CommandResult r = test::posetalk("-q mux --frames " + quote(frames) + " --audio " + quote(audio) + " -o " + quote(target));
  ASSERT_EQ(r.exitCode, 0) << r.err;
  expectMatchingDurations(target, 30);
  std::ofstream(out / "file") << "not a folder";
  const std::string blocked = out / "file/folder/out.mp4";
  expectCleanFailure(out, blocked, {"mux --frames " + quote(frames) + " --audio " + quote(audio) + " -o " + quote(blocked),
                                    "-o " + blocked + ": cannot make folder " + out / "file/folder" + ": " + out / "file" +
                                        " is not a folder"});
}

TEST_F(BadInput, FramesOfDifferingSizes) {
  test::writeSolidPng(frames + "/frame.0004.png", 32, 32, 0, 0, 0);
  expectCleanFailure(out, outPath, {"mux --frames " + quote(frames) + " --audio " + quote(audio) +
                                        " -o " + quote(outPath),
                                    "frame.0004.png: is 32x32, but the first frame"});
}

TEST_F(BadInput, EmptyFrameFolder) {
  const std::string empty = in / "empty-frames";
  fs::create_directories(empty);
  expectCleanFailure(out, outPath, {"mux --frames " + quote(empty) + " --audio " + quote(audio) +
                                        " -o " + quote(outPath), "holds no frames"});
}

TEST_F(BadInput, FrameThatIsNotAnImage) {
  std::ofstream(frames + "/frame.0004.png") << "not a png";
  expectCleanFailure(out, outPath, {"mux --frames " + quote(frames) + " --audio " + quote(audio) +
                                        " -o " + quote(outPath), "frame.0004.png"});
}

TEST_F(BadInput, BadOptionsAreNamed) {
  const std::string base =
      "mux --frames " + quote(frames) + " --audio " + quote(audio) + " -o " + quote(outPath);
  expectCleanFailure(out, outPath, {base + " --fps fast", "--fps fast"});
  expectCleanFailure(out, outPath, {base + " --crf 99", "--crf 99"});
  expectCleanFailure(out, outPath, {base + " --preset quick", "--preset quick"});
  expectCleanFailure(out, outPath, {base + " --bogus", "--bogus"});
  expectCleanFailure(out, outPath, {"mux --frames " + quote(frames) + " -o " + quote(outPath),
                                    "--audio"});
  expectCleanFailure(out, outPath, {"synth --audio " + quote(audio) + " --text hi -o " +
                                        quote(outPath), "--text"});
}

TEST_F(BadInput, AnExistingOutputIsKeptOnFailure) {
  std::ofstream(outPath) << "precious";
  test::CommandResult r = test::posetalk("mux --frames " + quote(frames) + " --audio " +
                                         quote(in / "nope.wav") + " -o " + quote(outPath));
  EXPECT_NE(r.exitCode, 0);
  EXPECT_EQ(test::readFile(outPath), "precious");
}

// The same when the run fails part-way, with the MP4 half written: frame 30 of
// 40 is a PNG whose header is whole (mux's check of every frame before it
// starts passes it) and whose pixels are cut off, so the error comes when the
// encoder reaches it.
TEST_F(BadInput, AnExistingOutputIsKeptOnAFailureMidRun) {
  const std::string many = makeFrames(in, 40, 64, 48);
  const std::string bad = many + "/frame.0030.png";
  const std::string whole = test::readFile(bad);
  std::ofstream(bad, std::ios::binary | std::ios::trunc) << whole.substr(0, whole.size() / 2);
  const std::string longer = makeTone(in, "two.wav", 2.0);
  std::ofstream(outPath) << "precious";
  test::CommandResult r = test::posetalk("mux --frames " + quote(many) + " --audio " + quote(longer) + " -o " +
                                         quote(outPath));
  EXPECT_EQ(r.exitCode, 1) << r.err;
  // One line, posetalk's (libpng's own line and its leak are not reached).
  const std::vector<std::string> lines = r.errLines();
  ASSERT_EQ(lines.size(), 1u) << r.err;
  EXPECT_NE(lines.back().find("frame.0030.png: truncated PNG (it ends inside its IDAT chunk)"), std::string::npos) << r.err;
  EXPECT_EQ(test::readFile(outPath), "precious");
  for (const std::string& name : out.list()) EXPECT_TRUE(name == "out.mp4") << "left: " << name;
}

}  // namespace
}  // namespace posetalk

namespace posetalk {
namespace {

// A run stopped part-way leaves nothing at the output path: SIGTERM (and
// SIGINT/SIGHUP, when not ignored) remove the temporary file; SIGKILL can leave only the hidden temporary.
class Interrupted : public ::testing::TestWithParam<const char*> {};

TEST_P(Interrupted, LeavesNothingAtTheOutputPath) {
  const bool kill = std::string(GetParam()) == "KILL";
  ScratchDir dir;
  const std::string audio = dir / "long.wav";
  test::ffmpeg("-f lavfi -i sine=frequency=200:sample_rate=16000:duration=60 -c:a pcm_s16le " +
               quote(audio));
  const std::string out = dir / "out.mp4";
  const std::string scratchTmp = dir / "tmp";  // $TMPDIR: synth's sound track goes there
  fs::create_directories(scratchTmp);
  // A minute at 512x512, preset slow: minutes of work, stopped once the MP4's
  // temporary file is there (the frames are being encoded into it).
  test::Background synth("env TMPDIR=" + quote(scratchTmp) + " " + quote(POSETALK_BIN) +
                         " -q synth --preset slow --audio " + quote(audio) + " -o " + quote(out) +
                         " >/dev/null 2>&1");
  const std::string tempPrefix = ".out.mp4." + std::to_string(synth.pid()) + "-";
  auto temps = [&] {
    std::vector<std::string> found;
    for (const std::string& name : dir.list()) {
      if (name.rfind(tempPrefix, 0) == 0 && name.size() > 4 && name.substr(name.size() - 4) == ".tmp") found.push_back(name);
    }
    return found;
  };
  ASSERT_TRUE(test::waitUntil([&] { return !temps().empty() || !synth.running(); }, 60));
  ASSERT_EQ(temps().size(), 1u) << "no temporary " << tempPrefix << "*.tmp beside the output while synth ran";
  EXPECT_FALSE(fs::is_empty(scratchTmp)) << "no sound track in $TMPDIR while synth ran";
  ASSERT_TRUE(synth.kill(kill ? SIGKILL : SIGTERM)) << "the run finished before it was stopped";
  const int status = synth.wait();
  if (kill) {
    EXPECT_TRUE(WIFSIGNALED(status) && WTERMSIG(status) == SIGKILL) << "wait status " << status;
  } else {
    // The handler removes the temporary files and exits 128 + SIGTERM, as a shell reports a signal.
    EXPECT_TRUE(WIFEXITED(status)) << "wait status " << status;
    EXPECT_EQ(WEXITSTATUS(status), 128 + SIGTERM) << "wait status " << status;
  }
  EXPECT_FALSE(fs::exists(out));
  if (!kill) {
    for (const std::string& name : dir.list()) {
      EXPECT_EQ(name.find(".tmp"), std::string::npos) << "left: " << name;
    }
    EXPECT_TRUE(fs::is_empty(scratchTmp)) << "a temporary file in $TMPDIR was left";
  } else {
    // SIGKILL cannot be caught: only the hidden temporary may stay.
    for (const std::string& name : dir.list()) {
      EXPECT_TRUE(name == "long.wav" || name == "tmp" || name.rfind(tempPrefix, 0) == 0) << "left: " << name;
    }
  }
}

INSTANTIATE_TEST_SUITE_P(Signals, Interrupted, ::testing::Values("TERM", "KILL"));

}  // namespace
}  // namespace posetalk

#include "src/core/npy.h"

namespace posetalk {
namespace {

void writePoses(const std::string& path, int n, double yawStep = 0.1) {
  std::ofstream f(path);
  // OpenFace pads its column names with spaces.
  f << "frame, face_id, timestamp, confidence, success, pose_Tx, pose_Ty, pose_Tz, pose_Rx, pose_Ry, pose_Rz\n";
  for (int i = 0; i < n; ++i) {
    f << i + 1 << ", 0, " << i / 30.0 << ", 0.98, 1, 0, 0, 650, 0, " << yawStep * i << ", 0\n";
  }
}

TEST(Render, WritesNumberedFramesAndResumes) {
  ScratchDir dir;
  writePoses(dir / "poses.csv", 3);
  const std::string out = dir / "out";
  fs::create_directories(out);
  const std::string common = "render -D camera.width=48 -D camera.height=48 -D samples=1 --motion " +
                             quote(dir / "poses.csv");
  const std::string base = common + " -o " + quote(out + "/f.####.png");
  test::CommandResult r = test::posetalk(base);
  ASSERT_EQ(r.exitCode, 0) << r.err;
  for (const char* f : {"f.0001.png", "f.0002.png", "f.0003.png"}) EXPECT_TRUE(fs::exists(out + "/" + f)) << f;
  // --resume leaves finished frames alone; --frames renders a range only.
  fs::remove(out + "/f.0002.png");
  const auto before = fs::last_write_time(out + "/f.0001.png");
  r = test::posetalk(base + " --resume");
  ASSERT_EQ(r.exitCode, 0) << r.err;
  EXPECT_TRUE(fs::exists(out + "/f.0002.png"));
  EXPECT_EQ(fs::last_write_time(out + "/f.0001.png"), before);
  r = test::posetalk(common + " --frames 3 --aovs z,n,mask -o " + quote(out + "/g.%03d.exr"));
  ASSERT_EQ(r.exitCode, 0) << r.err;
  EXPECT_TRUE(fs::exists(out + "/g.003.exr"));
  EXPECT_FALSE(fs::exists(out + "/g.001.exr"));
}

// SIGKILLed part-way through a sequence, then run again with --resume: every
// frame has the bytes of a run never interrupted, no frame at its path is a
// partial one, and only the killed run's hidden temporary may remain.
TEST(Render, AKilledSequenceResumesToTheSameBytes) {
  ScratchDir dir;
  const int n = 150;
  writePoses(dir / "poses.csv", n, 0.01);
  const std::string render = quote(POSETALK_BIN) + " -q render -D camera.width=64 -D camera.height=64 -D samples=1 --motion " +
                             quote(dir / "poses.csv") + " -o ";
  const test::CommandResult whole = test::run(render + quote(dir / "whole/f.####.png"));
  ASSERT_EQ(whole.exitCode, 0) << whole.err;
  auto frame = [](int i) {
    char name[32];
    std::snprintf(name, sizeof name, "f.%04d.png", i);
    return std::string(name);
  };
  const std::string killed = dir / "killed";
  auto framesThere = [&] {
    int count = 0;
    for (int i = 1; i <= n; ++i) count += fs::exists(killed + "/" + frame(i)) ? 1 : 0;
    return count;
  };
  int atKill = 0;
  std::set<std::string> killedTemps;  // hidden .f.NNNN.png.<pid>-<k>.tmp of the killed run
  {
    test::Background run(render + quote(killed + "/f.####.png") + " >/dev/null 2>&1");
    ASSERT_TRUE(test::waitUntil([&] { return framesThere() >= 10 || !run.running(); }, 60));
    ASSERT_TRUE(run.kill(SIGKILL)) << "the run finished before it was killed";
    const int status = run.wait();
    EXPECT_TRUE(WIFSIGNALED(status) && WTERMSIG(status) == SIGKILL) << "wait status " << status;
    atKill = framesThere();
    // Frames 1..k are there, whole, and nothing after them.
    for (int i = 1; i <= n; ++i) {
      const std::string path = killed + "/" + frame(i);
      if (i <= atKill) {
        ASSERT_TRUE(fs::exists(path)) << frame(i) << " missing before the last frame written, " << frame(atKill);
        EXPECT_TRUE(test::readFile(path) == test::readFile(dir / ("whole/" + frame(i)))) << frame(i) << " is partial";
      } else {
        EXPECT_FALSE(fs::exists(path)) << frame(i);
      }
    }
    for (const auto& e : fs::directory_iterator(killed)) {
      const std::string name = e.path().filename().string();
      if (name[0] != '.') continue;
      killedTemps.insert(name);
      EXPECT_NE(name.find("." + std::to_string(run.pid()) + "-"), std::string::npos) << name;
      EXPECT_EQ(name.substr(name.size() - 4), ".tmp") << name;
    }
    EXPECT_LE(killedTemps.size(), 1u) << "frames are written one at a time";
  }
  ASSERT_LT(atKill, n) << "the run finished before it was killed";
  const test::CommandResult resumed = test::run(render + quote(killed + "/f.####.png") + " --resume");
  ASSERT_EQ(resumed.exitCode, 0) << resumed.err;
  for (int i = 1; i <= n; ++i) {
    ASSERT_TRUE(fs::exists(killed + "/" + frame(i))) << frame(i);
    EXPECT_TRUE(test::readFile(killed + "/" + frame(i)) == test::readFile(dir / ("whole/" + frame(i)))) << frame(i) << " differs";
  }
  size_t files = 0;
  for (const auto& e : fs::directory_iterator(killed)) {
    const std::string name = e.path().filename().string();
    ++files;
    if (name[0] == '.') {
      EXPECT_EQ(killedTemps.count(name), 1u) << "the resumed run left " << name;
    } else {
      EXPECT_TRUE(name.size() == 10 && name.rfind("f.", 0) == 0 && name.substr(6) == ".png") << "left: " << name;
    }
  }
  EXPECT_EQ(files, size_t(n) + killedTemps.size());
}

TEST(Render, BadMotionIsNamed) {
  ScratchDir dir;
  writePoses(dir / "poses.csv", 2);
  std::ofstream(dir / "noposes.csv") << "frame,timestamp\n1,0\n";
  std::vector<float> wrong(2 * 5, 0.0f);
  writeNpy(dir / "wrong.npy", wrong.data(), {2, 5});
  const std::string out = dir / "f.####.png";
  expectCleanFailure(dir, out, {"render --motion " + quote(dir / "noposes.csv") + " -o " + quote(out), "no pose_Tx column"});
  expectCleanFailure(dir, out, {"render --motion " + quote(dir / "poses.csv") + " --coeffs " + quote(dir / "wrong.npy") +
                                    " -o " + quote(out), "wrong.npy: expected [frames, 70]"});
  expectCleanFailure(dir, out, {"render --motion " + quote(dir / "poses.csv") + " --frames 5-9 -o " + quote(out),
                                "--frames 5-9: the motion has frames 1-2"});
  expectCleanFailure(dir, out, {"render --motion " + quote(dir / "poses.csv") + " -o " + quote(dir / "single.png"),
                                "need a frame number"});
  expectCleanFailure(dir, out, {"render --motion " + quote(dir / "poses.csv") + " --scene " + quote(dir / "none.json") +
                                    " -o " + quote(out), "none.json: no such scene file"});
}

// Readers take regular files only: /dev/zero (endless) and a folder, given to
// each, are one line naming the path within seconds, not a hang or bad_alloc.
TEST(Inputs, DevicesAndFoldersAreOneLineForEveryReader) {
  ScratchDir dir;
  writePoses(dir / "poses.csv", 2);
  fs::create_directories(dir / "folder");
  const std::string video = dir / "v.mp4";
  test::ffmpeg("-f lavfi -i testsrc=size=64x48:rate=25:duration=0.5 -f lavfi -i sine=duration=0.5 -c:v libx264 "
               "-preset ultrafast -c:a aac -shortest " + quote(video));
  const std::string out = dir / "out";
  const std::string poses = quote(dir / "poses.csv");
  struct Case {
    std::string reader;
    std::function<std::string(const std::string&)> args;  // posetalk's arguments for a bad input X
    std::string named;                                     // the path the line names ("" = X)
    bool landmarks = false;                                // X is $POSETALK_DLIB_LANDMARKS instead
    bool zeroOnly = false;                                 // a folder here means something else
  };
  // Inputs found inside a folder are given as a link (to /dev/zero) or a folder of that name.
  auto inside = [&](const std::string& folder, const std::string& name, const std::string& x) {
    fs::remove_all(dir / folder);
    fs::create_directories(dir / folder);
    const std::string at = dir / folder + "/" + name;
    if (x == "/dev/zero") fs::create_symlink(x, at);
    else fs::create_directories(at);
    return at;
  };
  const std::vector<Case> cases = {
      {"pose CSV", [&](const std::string& x) { return "render --motion " + quote(x) + " -o " + quote(out + "/f.####.png"); }, "",
       false, true},  // --motion FOLDER is a take: its poses.csv, next
      {"pose CSV of a take", [&](const std::string& x) {
         inside("take", "poses.csv", x);
         return "render --motion " + quote(dir / "take") + " -o " + quote(out + "/f.####.png"); }, dir / "take/poses.csv"},
      {"pose CSV (dataset import)", [&](const std::string& x) {
         return "dataset import --video " + quote(video) + " --openface " + quote(x) + " --coeffs " + quote(dir / "c") +
                " --speaker s --into " + quote(out + "/ds"); }, ""},
      {"NPY (render --coeffs)", [&](const std::string& x) {
         return "render --motion " + poses + " --coeffs " + quote(x) + " -o " + quote(out + "/f.####.png"); }, ""},
      {"NPY (features --from)", [&](const std::string& x) {
         return "features --from " + quote(x) + " --from-fps 50 -o " + quote(out + "/f.npy"); }, ""},
      {"scene JSON", [&](const std::string& x) {
         return "render --motion " + poses + " --scene " + quote(x) + " -o " + quote(out + "/f.####.png"); }, ""},
      {"scene background image", [&](const std::string& x) {
         return "render --motion " + poses + " -D " + quote("background=\"" + x + "\"") + " -o " + quote(out + "/f.####.png"); }, ""},
      {"scene texture image", [&](const std::string& x) {
         return "render --motion " + poses + " -D " + quote("material={\"texture\": \"" + x + "\"}") + " -o " +
                quote(out + "/f.####.png"); }, ""},
      {"model info", [&](const std::string& x) { return "model info " + quote(x); }, ""},
      {"pose model", [&](const std::string& x) { return "predict --text Hi --pose-model " + quote(x) + " -o " + quote(out + "/take"); }, ""},
      {"face model", [&](const std::string& x) { return "predict --text Hi --face-model " + quote(x) + " -o " + quote(out + "/take"); }, ""},
      {"vid2vid model", [&](const std::string& x) {
         return "synth --text Hi --vid2vid " + quote(x) + " -o " + quote(out + "/t.mp4"); }, ""},
      {"speaker style", [&](const std::string& x) { return "dataset synth --style " + quote(x) + " -o " + quote(out + "/ds"); }, ""},
      {"BFM .mat", [&](const std::string& x) { return "model import --bfm " + quote(x) + " -o " + quote(out + "/m.ptm"); }, ""},
      {"ICT OBJ", [&](const std::string& x) {
         inside("ict", "generic_neutral_mesh.obj", x);
         return "model import --ict " + quote(dir / "ict") + " -o " + quote(out + "/m.ptm"); }, dir / "ict/generic_neutral_mesh.obj"},
      {"figures CSV", [&](const std::string& x) {
         inside("eval", "table2.csv", x);
         return "figures --eval " + quote(dir / "eval") + " --out " + quote(out + "/fig"); }, dir / "eval/table2.csv"},
      {"dlib landmarks", [&](const std::string&) { return "eval video --no-phones " + quote(video); }, "", true},
  };
  for (const std::string& x : {std::string("/dev/zero"), dir / "folder"}) {
    const bool zero = x == "/dev/zero";
    for (const Case& c : cases) {
      if (c.zeroOnly && !zero) continue;
      const std::string args = c.args(x);
      const std::string env = c.landmarks ? "POSETALK_DLIB_LANDMARKS=" + quote(x) + " " : "";
      const std::string named = c.named.empty() ? x : c.named;
      const auto r = test::run(env + test::timeoutPrefix(10) + quote(POSETALK_BIN) + " -q " + args);
      EXPECT_EQ(r.exitCode, 1) << c.reader << " (" << x << "): " << args << "\n" << r.err;
      ASSERT_EQ(r.errLines().size(), 1u) << c.reader << " (" << x << "): " << r.err;
      const std::string what = zero ? ": is a character device (not a regular file), expected " : ": is a folder, expected ";
      EXPECT_NE(r.err.find(named + what), std::string::npos) << c.reader << ": " << r.err;
      EXPECT_FALSE(fs::exists(out)) << c.reader << " left " << out;
    }
  }
}

// An NPY whose header promises more than the file holds, or a shape that is
// not whole numbers, is one line naming it before anything is allocated.
TEST(Inputs, AbsurdNpyShapesAreOneLine) {
  ScratchDir dir;
  writePoses(dir / "poses.csv", 2);
  for (const char* shape : {"(2576980378, 0)", "(-43, 70)", "(99999999999999999999, 3)", "(2576980378, 70)"}) {
    std::string header = "{'descr': '<f4', 'fortran_order': False, 'shape': " + std::string(shape) + ", }";
    while ((10 + header.size() + 1) % 64 != 0) header += ' ';
    header += '\n';
    std::string bytes("\x93NUMPY\x01\x00", 8);
    bytes += char(header.size() & 0xff);
    bytes += char(header.size() >> 8);
    bytes += header + std::string(2 * 70 * 4, '\0');
    const std::string npy = dir / "absurd.npy";
    std::ofstream(npy, std::ios::binary | std::ios::trunc) << bytes;
    for (const std::string& args : {"render --motion " + quote(dir / "poses.csv") + " --coeffs " + quote(npy) + " -o " + quote(dir / "f.####.png"),
                                   "features --from " + quote(npy) + " --from-fps 50 -o " + quote(dir / "f.npy")}) {
      const auto r = test::run(test::timeoutPrefix(10) + quote(POSETALK_BIN) + " " + args);
      EXPECT_EQ(r.exitCode, 1) << shape << ": " << args << "\n" << r.err;
      ASSERT_EQ(r.errLines().size(), 1u) << r.err;
      EXPECT_NE(r.err.find(npy + ": its header"), std::string::npos) << r.err;
      for (const char* library : {"stoull", "_M_default_append", "bad_alloc", "vector"}) {
        EXPECT_EQ(r.err.find(library), std::string::npos) << r.err;
      }
    }
  }
}

}  // namespace
}  // namespace posetalk

namespace posetalk {
namespace {

TEST(Synth, SameBytesForAnyThreadCount) {
  ScratchDir dir;
  const std::string audio = makeTone(dir, "a.wav", 0.5);
  for (const char* threads : {"1", "2"}) {
    test::CommandResult r = test::posetalk(std::string("-q --threads ") + threads + " synth --audio " + quote(audio) +
                                           " --width 96 --height 96 -D samples=2 -o " +
                                           quote(dir / (std::string("t") + threads + ".mp4")));
    ASSERT_EQ(r.exitCode, 0) << r.err;
  }
  EXPECT_TRUE(test::readFile(dir / "t1.mp4") == test::readFile(dir / "t2.mp4"));
}

// The bytes may not depend on what happens to be in memory: glibc fills every
// allocation with a different byte under each MALLOC_PERTURB_. (x264's
// MB-tree read such bytes at a width like this one, and these three runs gave
// three different files; see mp4_writer.cpp.)
TEST(Synth, SameBytesWhateverUninitialisedMemoryHolds) {
  ScratchDir dir;
  for (const char* perturb : {"1", "85", "170"}) {
    const test::CommandResult r =
        test::run(std::string("MALLOC_PERTURB_=") + perturb + " " + quote(POSETALK_BIN) +
                  " -q synth --text 'Hello there, how are you today? Fine.' --width 64 --height 64 -D samples=1 -o " +
                  quote(dir / (std::string(perturb) + ".mp4")));
    ASSERT_EQ(r.exitCode, 0) << r.err;
  }
  EXPECT_TRUE(test::readFile(dir / "1.mp4") == test::readFile(dir / "85.mp4"));
  EXPECT_TRUE(test::readFile(dir / "1.mp4") == test::readFile(dir / "170.mp4"));
  EXPECT_FALSE(mbtreeIsDeterministic(64) || mbtreeIsDeterministic(200) || mbtreeIsDeterministic(720));
  EXPECT_TRUE(mbtreeIsDeterministic(512) && mbtreeIsDeterministic(1280) && mbtreeIsDeterministic(126));
}

}  // namespace
}  // namespace posetalk

namespace posetalk {
namespace {

TEST(Features, WritesFramesAtTheVideoRateWithASidecar) {
  ScratchDir dir;
  const std::string audio = makeTone(dir, "a.wav", 1.0);
  test::CommandResult r = test::posetalk("features --audio " + quote(audio) + " --fps 25 -o " + quote(dir / "f.npy"));
  ASSERT_EQ(r.exitCode, 0) << r.err;
  NpyArray f = readNpy(dir / "f.npy");
  ASSERT_EQ(f.shape.size(), 2u);
  EXPECT_EQ(f.shape[0], 25u);
  EXPECT_EQ(f.shape[1], 44u);  // the phonetic features
  EXPECT_NE(test::readFile(dir / "f.json").find("\"fps\": \"25/1\""), std::string::npos);
  EXPECT_NE(test::readFile(dir / "f.json").find("posetalk-phonetic-v1"), std::string::npos);
  ASSERT_EQ(test::posetalk("features --type speech29 --audio " + quote(audio) + " --fps 25 -o " + quote(dir / "s.npy")).exitCode, 0);
  EXPECT_EQ(readNpy(dir / "s.npy").shape[1], 29u);
  r = test::posetalk("features --from " + quote(dir / "f.npy") + " --from-fps 25 --fps 50 -o " + quote(dir / "g.npy"));
  ASSERT_EQ(r.exitCode, 0) << r.err;
  EXPECT_EQ(readNpy(dir / "g.npy").shape[0], 50u);
  expectCleanFailure(dir, dir / "h.npy", {"features --audio " + quote(dir / "none.wav") + " -o " + quote(dir / "h.npy"),
                                          "none.wav: no such file"});
  expectCleanFailure(dir, dir / "h.npy", {"features --from " + quote(audio) + " -o " + quote(dir / "h.npy"),
                                          "not a NumPy .npy file"});
}

}  // namespace
}  // namespace posetalk
