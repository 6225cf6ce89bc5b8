// Errors in posetalk's words (issue 16): one line naming the file or option,
// no text of nlohmann, the standard library or CLI11 leaking through, control
// bytes escaped, long values elided, and one exit-code rule: 2 for usage (an
// option's value malformed or out of range, an unknown command), 1 for input.
#include <gtest/gtest.h>
#include <sys/stat.h>
#include <sys/sysmacros.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <string>

#include "src/core/npy.h"
#include "src/face/builtin_head.h"
#include "tests/test_support.h"

namespace posetalk {
namespace {

using test::quote;
using test::ScratchDir;

// One line on stderr that names `culprit`, with none of the libraries' words.
void expectOneCleanLine(const test::CommandResult& r, const std::string& args, int exitCode, const std::string& culprit) {
  EXPECT_EQ(r.exitCode, exitCode) << args << ": " << r.err;
  const std::vector<std::string> lines = r.errLines();
  ASSERT_EQ(lines.size(), 1u) << args << ":\n" << r.err;
  EXPECT_NE(lines[0].find(culprit), std::string::npos) << args << ": " << lines[0];
  for (const char* leak : {"json.exception", "stoll", "stoi", "stoull", "std::", "_M_", "A subcommand is required"}) {
    EXPECT_EQ(lines[0].find(leak), std::string::npos) << args << ": " << lines[0];
  }
  for (char c : lines[0]) EXPECT_TRUE(c == '\t' || static_cast<unsigned char>(c) >= 0x20) << args << ": a control byte";
  EXPECT_LT(lines[0].size(), 400u) << args << ": " << lines[0];
}

class Errors : public ::testing::Test {
 protected:
  void SetUp() override {
    // A tiny motion to render: two frames of OpenFace's pose columns.
    std::ofstream(dir / "poses.csv") << "frame,pose_Tx,pose_Ty,pose_Tz,pose_Rx,pose_Ry,pose_Rz\n"
                                        "1,0,0,650,0,0,0\n2,0,0,650,0,0.01,0\n";
    small = " -D camera.width=32 -D camera.height=32 -D samples=1";
    render = "render --motion " + quote(dir / "poses.csv") + small + " -o " + quote(dir / "f.####.png");
  }
  ScratchDir dir;
  std::string small, render;
};

TEST_F(Errors, UsageExitsTwo) {
  for (const auto& [args, culprit] : std::vector<std::pair<std::string, std::string>>{
           {"bogus", "bogus: not a posetalk command"},
           {"", "give a command"},
           {render + " --frames 99999999999999999999", "--frames 99999999999999999999"},
           {render + " --frames 1-x", "--frames 1-x"},
           {render + " --frames 3-9", "--frames 3-9: the motion has frames 1-2"},
           {render + " -D camera", "-D camera: expected key=value"},
           {render + " -D nosuch.key=1", "-D nosuch.key=1"},
           {"synth --text Hi." + small + " --crf 99 -o " + quote(dir / "a.mp4"), "--crf 99"},
           {"synth --text Hi." + small + " --fps 0 -o " + quote(dir / "a.mp4"), "--fps 0"},
           {"synth --text Hi." + small + " --preset quick -o " + quote(dir / "a.mp4"), "--preset quick"},
           {"--seed -1 synth --text Hi." + small + " -o " + quote(dir / "a.mp4"), "--seed: expected a whole number"},
           {"dataset synth -o " + quote(dir / "ds") + " --minutes nan", "--minutes: expected a finite number"}}) {
    expectOneCleanLine(test::posetalk(args), args, 2, culprit);
  }
  EXPECT_FALSE(std::filesystem::exists(dir / "a.mp4"));
  EXPECT_FALSE(std::filesystem::exists(dir / "ds"));
}

TEST_F(Errors, BadFilesExitOneInPosetalksWords) {
  std::ofstream(dir / "overflow.json") << R"({"camera": {"width": 32, "height": 32, "frame_height_mm": 390}, "samples": 1e400})";
  std::ofstream(dir / "syntax.json") << "{\"camera\": ";
  std::ofstream(dir / "nocamera.json") << "{}";
  // A speaker style whose array is long: the message quotes the start of it.
  std::string longArray = "[";
  for (int i = 0; i < 500; ++i) longArray += std::to_string(i) + (i < 499 ? "," : "]");
  std::ofstream(dir / "long.json") << R"({"camera": {"width": 32, "height": 32, "frame_height_mm": 390}, "background": )"
                                   << longArray << "}";
  // A pose CSV with control bytes where a number should be.
  std::ofstream(dir / "binary.csv") << "frame,pose_Tx,pose_Ty,pose_Tz,pose_Rx,pose_Ry,pose_Rz\n1,0,0,\x01\x1b[31m\x7f,0,0,0\n";
  // Values no head can take: a translation finite as a double but not as a
  // float, and NaN coefficients.
  std::ofstream(dir / "far.csv") << "frame,pose_Tx,pose_Ty,pose_Tz,pose_Rx,pose_Ry,pose_Rz\n1,0,0,1e39,0,0,0\n";
  const MorphableModel head = makeBuiltinHead();
  NpyArray coeffs;
  coeffs.shape = {2, size_t(head.identityCount() + head.expressionCount())};
  coeffs.data.assign(coeffs.shape[0] * coeffs.shape[1], 0.0f);
  coeffs.data[coeffs.shape[1] + 3] = std::nanf("");
  writeNpy(dir / "nan.npy", coeffs.data.data(), coeffs.shape);
  const std::string motion = " --motion " + quote(dir / "poses.csv") + " -o " + quote(dir / "g.####.png");
  for (const auto& [args, culprit] : std::vector<std::pair<std::string, std::string>>{
           {"render --scene " + quote(dir / "overflow.json") + motion, "overflow.json: not valid JSON (number overflow"},
           {"render --scene " + quote(dir / "syntax.json") + motion, "syntax.json: not valid JSON"},
           {"render --scene " + quote(dir / "nocamera.json") + motion, "nocamera.json: camera: missing"},
           {"render --scene " + quote(dir / "long.json") + motion, "long.json: background: expected an array of 3"},
           {"render --motion " + quote(dir / "binary.csv") + small + " -o " + quote(dir / "h.####.png"),
            "binary.csv:2: pose_Tz is \"\\x01\\x1b[31m\\x7f\""},
           {"render --motion " + quote(dir / "far.csv") + small + " -o " + quote(dir / "i.####.png"),
            "far.csv:2: pose_Tz is 1e+39, beyond 10000 mm"},
           {render + " --coeffs " + quote(dir / "nan.npy"), "nan.npy: row 2 holds nan"}}) {
    expectOneCleanLine(test::posetalk(args), args, 1, culprit);
  }
  EXPECT_FALSE(std::filesystem::exists(dir / "g.0001.png"));
}

// features -o DEVICE: the NPY goes into the device and no sidecar appears
// beside it (it would be a regular file among the device nodes).
TEST(Features, IntoADeviceWritesNoSidecar) {
  ScratchDir dir;
  const std::string node = dir / "null";
  ASSERT_EQ(mknod(node.c_str(), S_IFCHR | 0666, makedev(1, 3)), 0) << "mknod: the tests run as root";
  const std::string speech = dir / "speech.wav";
  test::ffmpeg("-f lavfi -i sine=frequency=220:duration=1 -ar 16000 " + quote(speech));
  const test::CommandResult r = test::posetalk("-q features --audio " + quote(speech) + " -o " + quote(node));
  ASSERT_EQ(r.exitCode, 0) << r.err;
  struct stat st {};
  ASSERT_EQ(stat(node.c_str(), &st), 0);
  EXPECT_TRUE(S_ISCHR(st.st_mode));
  EXPECT_FALSE(std::filesystem::exists(dir / "null.json"));
}

}  // namespace
}  // namespace posetalk
