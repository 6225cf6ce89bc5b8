// Golden frames: the renderer's output for fixed scenes, poses and faces,
// compared with the references in golden/ by OpenImageIO's
// ImageBufAlgo::compare at OIIO's own testsuite thresholds: a frame fails
// when more than 0.02% of its pixels differ by more than 0.004, or any pixel
// by more than 0.012. On failure the new frame and a diff (x10) are written
// to <build>/golden-out/. Regenerate the references, after checking the new
// frames by eye, with:
//   POSETALK_UPDATE_GOLDEN=1 ctest --test-dir build -R Golden
// and say in the commit why the images changed.
#include <gtest/gtest.h>

#include <OpenImageIO/imagebuf.h>
#include <OpenImageIO/imagebufalgo.h>

#include <cstdlib>
#include <filesystem>
#include <algorithm>
#include <cmath>
#include <map>

#include "renderer/image_output.h"
#include "src/pipeline/head_video.h"
#include "src/face/builtin_head.h"
#include "src/face/ict_importer.h"
#include "src/face/model_file.h"
#include "tests/test_support.h"

namespace posetalk {
namespace {

namespace fs = std::filesystem;

const std::string kGoldenDir = POSETALK_SOURCE_DIR "/golden";
const std::string kScene = POSETALK_SOURCE_DIR "/scenes/golden/base.json";
const std::string kOutDir = POSETALK_BINARY_DIR "/golden-out";

struct GoldenCase {
  std::string name, extension = ".png";
  std::vector<std::string> overrides;
  HeadPose pose;  // tz is set from the scene
  std::map<std::string, float> expression;
  std::string model;  // "" = the scene's (built-in)
  uint32_t aovs = kAovNone;
};

void PrintTo(const GoldenCase& c, std::ostream* os) { *os << c.name; }

Framebuffer renderCase(const GoldenCase& c) {
  HeadVideoOptions o{kScene, c.overrides, c.model, 0, std::nullopt};
  HeadVideo video(o);
  const MorphableModel& m = video.model();
  Eigen::VectorXf id = Eigen::VectorXf::Zero(m.identityCount()), ex = Eigen::VectorXf::Zero(m.expressionCount());
  for (const auto& [name, w] : c.expression) {
    auto it = std::find(m.expressionNames.begin(), m.expressionNames.end(), name);
    if (it == m.expressionNames.end()) throw std::runtime_error("no expression " + name);
    ex[it - m.expressionNames.begin()] = w;
  }
  HeadPose pose = c.pose;
  pose.tz += video.scene().headDistance;
  return video.render(0, pose, id, ex, c.aovs);
}

struct Verdict {
  bool pass = false;
  std::string why;
};

// OIIO's testsuite rule, as idiff -fail 0.004 -failpercent 0.02 -hardfail 0.012.
Verdict compareWithGolden(const std::string& name, const std::string& extension, const Framebuffer& fb,
                          bool writeOnFailure, const std::string& probe = "") {
  const std::string golden = kGoldenDir + "/" + name + extension;
  fs::create_directories(kOutDir);
  // Probes (the sensitivity test) get their own file: tests run in parallel.
  const std::string fresh = kOutDir + "/" + name + (probe.empty() ? "" : "." + probe) + extension;
  writeFrame(fresh, fb);
  if (std::getenv("POSETALK_UPDATE_GOLDEN")) {
    fs::copy_file(fresh, golden, fs::copy_options::overwrite_existing);
    return {true, "updated"};
  }
  if (!fs::exists(golden)) return {false, golden + " is missing; regenerate with POSETALK_UPDATE_GOLDEN=1"};
  // Read both into memory now: OIIO's shared image cache would otherwise
  // serve a file rewritten within the same second from its stale copy.
  OIIO::ImageBuf a(golden), b(fresh);
  if (!a.read(0, 0, true) || !b.read(0, 0, true)) return {false, "cannot read " + golden + " or " + fresh};
  const auto r = OIIO::ImageBufAlgo::compare(a, b, 0.004f, 0.004f);
  const double pixels = double(a.spec().width) * a.spec().height;
  const bool pass = !r.error && double(r.nfail) <= 0.0002 * pixels && r.maxerror <= 0.012;
  if (!pass && writeOnFailure) {
    OIIO::ImageBuf diff = OIIO::ImageBufAlgo::absdiff(a, b);
    diff = OIIO::ImageBufAlgo::mul(diff, 10.0f);
    diff.write(kOutDir + "/" + name + ".diff" + extension);
  }
  if (pass && !writeOnFailure) fs::remove(fresh);
  return {pass, fmt::format("{} pixels over 0.004 (of {}), max error {:.4f}; new frame in {}", r.nfail,
                            size_t(pixels), r.maxerror, fresh)};
}

// A case's model made at test time, in the test's own scratch folder: no
// fixture is written while ctest lists the tests (ctest -j would race on it),
// and none is cached, so a change to the built-in head is always seen.
const std::string kVertexAlbedoModel = "<the built-in head, per-vertex albedo>";

std::string writeVertexAlbedoModel(const std::string& folder) {
  // The built-in head with its texture baked into per-vertex albedo.
  const std::string path = folder + "/builtin-vertex-albedo.ptm";
  MorphableModel m = makeBuiltinHead();
  const int w = m.textureWidth, h = m.textureHeight;
  m.albedo.resize(size_t(m.vertexCount()) * 3);
  for (int v = 0; v < m.vertexCount(); ++v) {
    const int x = std::clamp(int(m.uvs[2 * size_t(v)] * float(w)), 0, w - 1);
    const int y = std::clamp(int((1 - m.uvs[2 * size_t(v) + 1]) * float(h)), 0, h - 1);
    for (int k = 0; k < 3; ++k) {
      const float c = float(m.texture[(size_t(y) * size_t(w) + size_t(x)) * 3 + size_t(k)]) / 255.0f;
      m.albedo[3 * size_t(v) + size_t(k)] = c <= 0.04045f ? c / 12.92f : std::pow((c + 0.055f) / 1.055f, 2.4f);
    }
  }
  m.texture.clear();
  m.textureWidth = m.textureHeight = 0;
  saveModel(m, path);
  return path;
}

std::vector<GoldenCase> cases() {
  std::vector<GoldenCase> c;
  c.push_back({"neutral_front", ".png", {}, {}, {}, "", kAovNone});
  GoldenCase turned{"yaw_pitch", ".png", {}, {}, {}, "", kAovNone};
  turned.pose.yaw = 0.6f;
  turned.pose.pitch = -0.3f;
  c.push_back(turned);
  c.push_back({"jaw_open", ".png", {}, {}, {{"jawOpen", 0.8f}, {"eyeBlink_L", 1.0f}}, "", kAovNone});
  c.push_back({"sh_light_only", ".png", {"lights.directional=[]"}, {}, {}, "", kAovNone});
  c.push_back({"shadowed_key_light", ".png",
               {"lights.sh=[0.1,0,0,0,0,0,0,0,0, 0.1,0,0,0,0,0,0,0,0, 0.1,0,0,0,0,0,0,0,0]",
                R"(lights.directional=[{"direction": [-1.0, 0.2, 0.35], "color": [2.2, 2.1, 2.0], "shadows": true}])"},
               {}, {}, "", kAovNone});
  c.push_back({"vertex_albedo", ".png", {}, {}, {}, kVertexAlbedoModel, kAovNone});
  // The look-development views (scripts/make-look-development.sh): the camera
  // and its lights round the person, the shoulders turning with the head.
  c.push_back({"three_quarter", ".png", {"camera.orbit_deg=[35, 0]", "shoulders={}"}, {}, {}, "", kAovNone});
  c.push_back({"profile", ".png", {"camera.orbit_deg=[90, 0]", "shoulders={}"}, {}, {}, "", kAovNone});
  c.push_back({"from_above", ".png", {"camera.orbit_deg=[0, 20]", "shoulders={}"}, {}, {{"jawOpen", 0.5f}}, "", kAovNone});
  c.push_back({"aovs", ".exr", {}, {}, {{"jawOpen", 0.4f}}, "", kAovDepth | kAovNormal | kAovAlbedo | kAovMask | kAovUv});
  return c;
}

class Golden : public ::testing::TestWithParam<GoldenCase> {};

TEST_P(Golden, MatchesTheReference) {
  GoldenCase c = GetParam();
  test::ScratchDir scratch;
  if (c.model == kVertexAlbedoModel) c.model = writeVertexAlbedoModel(scratch.path());
  const Verdict v = compareWithGolden(c.name, c.extension, renderCase(c), true);
  EXPECT_TRUE(v.pass) << c.name << ": " << v.why;
}

INSTANTIATE_TEST_SUITE_P(Frames, Golden, ::testing::ValuesIn(cases()),
                         [](const auto& p) { return p.param.name; });

TEST(GoldenIct, AnIctFaceKitHeadMatchesTheReference) {
  POSETALK_NEED_ICT_FACEKIT(folder, POSETALK_SOURCE_DIR);
  test::ScratchDir scratch;
  const std::string model = scratch / "ict.ptm";
  saveModel(importIctFaceKit(folder), model);
  GoldenCase c{"ict_facekit", ".png", {}, {}, {{"jawOpen", 0.3f}}, model, kAovNone};
  c.pose.ty = 30;  // the ICT head's origin sits lower than the built-in head's
  const Verdict v = compareWithGolden(c.name, c.extension, renderCase(c), true);
  EXPECT_TRUE(v.pass) << v.why;
}

// The comparison is not blind: a changed light or camera must fail it.
TEST(GoldenSensitivity, AChangedLightOrCameraFails) {
  if (std::getenv("POSETALK_UPDATE_GOLDEN")) GTEST_SKIP() << "regenerating";
  GoldenCase light{"neutral_front", ".png", {"lights.directional=[{\"direction\": [0.45, 0.5, 1.0], \"color\": [1.4, 1.18, 1.08], \"shadows\": true, \"angle_deg\": 3}]"}, {}, {}, "", kAovNone};
  EXPECT_FALSE(compareWithGolden("neutral_front", ".png", renderCase(light), false, "light").pass);
  GoldenCase camera{"neutral_front", ".png", {"camera.frame_height_mm=320"}, {}, {}, "", kAovNone};
  EXPECT_FALSE(compareWithGolden("neutral_front", ".png", renderCase(camera), false, "camera").pass);
  GoldenCase same{"neutral_front", ".png", {}, {}, {}, "", kAovNone};
  EXPECT_TRUE(compareWithGolden("neutral_front", ".png", renderCase(same), false, "same").pass);
}

}  // namespace
}  // namespace posetalk
