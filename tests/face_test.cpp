// src/face: the pose convention, the morphable model's linearity, the model
// file, the OBJ reader and the ICT-FaceKit importer.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <set>
#include <fstream>
#include <map>
#include <cstring>
#include <tuple>

#include <nlohmann/json.hpp>

#include "src/core/error.h"
#include "src/face/head_pose.h"
#include "src/face/ict_importer.h"
#include "src/face/model_file.h"
#include "src/face/obj_reader.h"
#include "tests/test_support.h"

namespace posetalk {
namespace {

using test::ScratchDir;
namespace fs = std::filesystem;

Eigen::Vector3f apply(const HeadPose& p, Eigen::Vector3f x) { return poseToTransform(p) * x; }

TEST(HeadPose, ZeroPoseFacesTheCameraUpright) {
  HeadPose p;
  p.tz = 600;
  // The nose (in front of the head, +z in the head frame) is nearer the camera.
  EXPECT_TRUE(apply(p, {0, 0, 100}).isApprox(Eigen::Vector3f(0, 0, 500)));
  // Up in the head frame is up in the image (camera -y).
  EXPECT_TRUE(apply(p, {0, 50, 0}).isApprox(Eigen::Vector3f(0, -50, 600)));
  // The subject's left is the viewer's right (camera +x).
  EXPECT_TRUE(apply(p, {30, 0, 0}).isApprox(Eigen::Vector3f(30, 0, 600)));
}

TEST(HeadPose, EulerOrderIsRxRyRz) {
  HeadPose p{0.3f, -0.5f, 0.2f, 10, -20, 700};
  auto rx = [](float a) {
    Eigen::Matrix3f m;
    m << 1, 0, 0, 0, std::cos(a), -std::sin(a), 0, std::sin(a), std::cos(a);
    return m;
  };
  auto ry = [](float a) {
    Eigen::Matrix3f m;
    m << std::cos(a), 0, std::sin(a), 0, 1, 0, -std::sin(a), 0, std::cos(a);
    return m;
  };
  auto rz = [](float a) {
    Eigen::Matrix3f m;
    m << std::cos(a), -std::sin(a), 0, std::sin(a), std::cos(a), 0, 0, 0, 1;
    return m;
  };
  const Eigen::Matrix3f f = Eigen::Vector3f(1, -1, -1).asDiagonal();
  const Eigen::Vector3f x(12, -34, 56);
  const Eigen::Vector3f expected = rx(p.pitch) * ry(p.yaw) * rz(p.roll) * f * x + Eigen::Vector3f(10, -20, 700);
  EXPECT_TRUE(apply(p, x).isApprox(expected, 1e-5f));
  // A rigid transform: lengths are kept.
  EXPECT_NEAR((apply(p, x) - apply(p, {0, 0, 0})).norm(), x.norm(), 1e-3);
}

MorphableModel tinyModel() {
  MorphableModel m;
  m.name = "tiny";
  m.source = "test";
  m.mean.resize(9);
  m.mean << 0, 0, 0, 1, 0, 0, 0, 1, 0;
  m.identityBasis = Eigen::MatrixXf::Random(9, 2);
  m.expressionBasis = Eigen::MatrixXf::Random(9, 3);
  m.identityNames = {"wide", "long"};
  m.expressionNames = {"jawOpen", "smile", "blink"};
  m.triangles = {0, 1, 2};
  m.materials = {FaceMaterial::kSkin};
  m.uvs = {0, 0, 1, 0, 0, 1};
  m.albedo = {0.5f, 0.4f, 0.3f, 0.5f, 0.4f, 0.3f, 0.5f, 0.4f, 0.3f};
  m.regions["lower_face"] = {0, 1};
  m.regions["lips"] = {1};
  return m;
}

TEST(MorphableModel, IsLinearInItsCoefficients) {
  MorphableModel m = tinyModel();
  EXPECT_TRUE(m.evaluate(Eigen::VectorXf::Zero(2), Eigen::VectorXf::Zero(3)).isApprox(m.mean));
  Eigen::VectorXf e = Eigen::VectorXf::Zero(3);
  e[1] = 1;
  EXPECT_TRUE(m.evaluate(Eigen::VectorXf::Zero(2), e).isApprox(m.mean + m.expressionBasis.col(1)));
  Eigen::VectorXf id(2);
  id << 0.5f, -2.0f;
  EXPECT_TRUE(m.evaluate(id, e).isApprox(m.mean + m.identityBasis * id + m.expressionBasis.col(1)));
}

TEST(ModelFile, RoundTripsExactly) {
  ScratchDir dir;
  MorphableModel m = tinyModel();
  saveModel(m, dir / "m.ptm");
  MorphableModel back = loadModel(dir / "m.ptm");
  EXPECT_EQ(back.name, "tiny");
  EXPECT_TRUE(back.mean == m.mean);
  EXPECT_TRUE(back.identityBasis == m.identityBasis);
  EXPECT_TRUE(back.expressionBasis == m.expressionBasis);
  EXPECT_EQ(back.expressionNames, m.expressionNames);
  EXPECT_EQ(back.triangles, m.triangles);
  EXPECT_EQ(back.uvs, m.uvs);
  EXPECT_EQ(back.albedo, m.albedo);
  EXPECT_EQ(back.regions, m.regions);
  EXPECT_TRUE(back.gloss.empty());
  // The gloss map is optional: saved when there is one, and checked.
  m.gloss = {0.5f, 1, 2};
  saveModel(m, dir / "glossy.ptm");
  EXPECT_EQ(loadModel(dir / "glossy.ptm").gloss, m.gloss);
  m.gloss = {1, 1};
  EXPECT_THROW(saveModel(m, dir / "bad.ptm"), Error);
  m.gloss = {1, -1, 1};
  EXPECT_THROW(saveModel(m, dir / "bad.ptm"), Error);
  EXPECT_FALSE(std::filesystem::exists(dir / "bad.ptm"));
}

// loadModel refuses `path` with one short Error naming it and saying `words`.
void expectLoadError(const std::string& path, const std::string& words) {
  try {
    loadModel(path);
    ADD_FAILURE() << path << " loaded";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find(words), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find(path), std::string::npos) << e.what();
    EXPECT_LT(std::string(e.what()).size(), 300u) << e.what();
  }
}

TEST(ModelFile, TruncatedDamagedOrForeignFilesAreErrors) {
  ScratchDir dir;
  saveModel(tinyModel(), dir / "m.ptm");
  const std::string bytes = test::readFile(dir / "m.ptm");
  std::ofstream(dir / "cut.ptm", std::ios::binary) << bytes.substr(0, bytes.size() - 20);
  std::string flipped = bytes;
  flipped[bytes.size() / 2] ^= 0x40;
  std::ofstream(dir / "flipped.ptm", std::ios::binary) << flipped;
  std::string newer = bytes;
  newer[8] = 99;  // the version field
  std::ofstream(dir / "newer.ptm", std::ios::binary) << newer;
  std::ofstream(dir / "obj.ptm") << "v 0 0 0\n";
  expectLoadError(dir / "cut.ptm", "truncated or damaged");
  expectLoadError(dir / "flipped.ptm", "truncated or damaged");
  expectLoadError(dir / "newer.ptm", "version 99");
  expectLoadError(dir / "obj.ptm", "not a posetalk model file");
  expectLoadError(dir / "none.ptm", "no such model file");
}

// A .ptm whose checksum is right but whose header asks for absurd sizes, or
// whose shape is NaN: one line naming the file, nothing allocated for it.
TEST(ModelFile, AbsurdCountsWithAValidChecksumAreErrors) {
  ScratchDir dir;
  saveModel(tinyModel(), dir / "m.ptm");
  const std::string bytes = test::readFile(dir / "m.ptm");
  uint32_t jsonBytes = 0;
  std::memcpy(&jsonBytes, bytes.data() + 12, 4);
  const size_t arrays = (16 + size_t(jsonBytes) + 15) / 16 * 16;
  const nlohmann::json meta = nlohmann::json::parse(bytes.substr(16, jsonBytes));
  // The file again with other metadata (and the arrays as they were), checksummed as saveModel does.
  auto rewrite = [&](const nlohmann::json& m, const std::string& name, const std::string& body) {
    const std::string text = m.dump();
    std::string b = bytes.substr(0, 12);
    const auto n = uint32_t(text.size());
    b.append(reinterpret_cast<const char*>(&n), 4);
    b += text;
    b.resize((b.size() + 15) / 16 * 16, '\0');
    b += body;
    uint64_t h = 1469598103934665603ull;
    for (char c : b) h = (h ^ uint8_t(c)) * 1099511628211ull;
    b.append(reinterpret_cast<const char*>(&h), 8);
    std::ofstream(dir / name, std::ios::binary) << b;
    return std::string(dir / name);
  };
  const std::string body = bytes.substr(arrays, bytes.size() - 8 - arrays);
  auto withArray = [&](const std::string& array, const nlohmann::json& count) {
    nlohmann::json m = meta;
    for (auto& a : m["arrays"]) {
      if (a["name"] == array) a["count"] = count;
    }
    return m;
  };
  nlohmann::json huge = meta;
  huge["vertices"] = 1e12;
  std::vector<std::pair<std::string, std::string>> cases = {
      {rewrite(huge, "vertices.ptm", body), "the vertex count"},
      {rewrite(withArray("triangles", -1), "triangles.ptm", body), "an array's length"},
      {rewrite(withArray("materials", uint64_t(-1)), "materials.ptm", body), "an array's length"},
  };
  // The mean shape NaN: the first array's first float.
  std::string nanBody = body;
  const float nan = std::nanf("");
  std::memcpy(nanBody.data(), &nan, 4);
  ASSERT_EQ(meta["arrays"][0]["name"], "mean");
  cases.push_back({rewrite(meta, "nan.ptm", nanBody), "NaN"});
  for (const auto& [path, words] : cases) expectLoadError(path, words);
}

TEST(ObjReader, ReadsPolygonsInEveryIndexForm) {
  ScratchDir dir;
  std::ofstream(dir / "q.obj") << "# a quad and a triangle\nv 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\n"
                                  "vt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\nvn 0 0 1\n"
                                  "usemtl A\nf 1/1/1 2/2/1 3/3/1 4/4/1\nusemtl B\nf -4//1 -3//1 -1//1\n";
  ObjMesh m = readObj(dir / "q.obj");
  EXPECT_EQ(m.positions.size(), 12u);
  EXPECT_EQ(m.uvs.size(), 8u);
  ASSERT_EQ(m.faceCount(), 2u);
  EXPECT_EQ(m.faceStart[1] - m.faceStart[0], 4u);
  EXPECT_EQ(m.cornerVertex[6], 3);  // -1 is the last vertex
  EXPECT_EQ(m.cornerUv[5], -1);     // v//vn has no uv
  EXPECT_EQ(m.materials[m.faceMaterial[0]], "A");
  EXPECT_EQ(m.materials[m.faceMaterial[1]], "B");
  std::ofstream(dir / "bad.obj") << "v 0 0 0\nf 1 2 3\n";
  EXPECT_THROW(readObj(dir / "bad.obj"), Error);
}

// Tests that need ../shared skip without it, but fail where it must be:
// when POSETALK_SHARED names it, or on CI (CI=true) beside a ../shared folder.
TEST(SharedFolder, MissingIsAFailureWhereItIsExpected) {
  EXPECT_FALSE(test::sharedFolderRequired(nullptr, nullptr, true));  // a checkout beside ../shared, not CI: skip
  EXPECT_FALSE(test::sharedFolderRequired(nullptr, nullptr, false));  // a fresh clone, .ci/run: skip
  EXPECT_FALSE(test::sharedFolderRequired("false", nullptr, true));
  EXPECT_FALSE(test::sharedFolderRequired(nullptr, "", true));
  EXPECT_TRUE(test::sharedFolderRequired("true", nullptr, true));     // CI with ../shared: the subset must be found
  EXPECT_FALSE(test::sharedFolderRequired("true", nullptr, false));   // CI on a clone with no ../shared: skip
  EXPECT_TRUE(test::sharedFolderRequired(nullptr, "/somewhere/shared", false));
  EXPECT_TRUE(test::sharedFolderRequired("false", "/somewhere/shared", false));
}

TEST(IctImporter, ImportsTheKitInMillimetresWithRegions) {
  POSETALK_NEED_ICT_FACEKIT(folder, POSETALK_SOURCE_DIR);
  MorphableModel m = importIctFaceKit(folder);
  EXPECT_EQ(m.identityCount(), 10);
  EXPECT_EQ(m.expressionCount(), 53);
  EXPECT_GT(m.vertexCount(), 26719);  // split along UV seams
  // A head is about 15-30 cm wide: millimetres, not centimetres.
  float lo = 1e9f, hi = -1e9f;
  for (int i = 0; i < m.vertexCount(); ++i) lo = std::min(lo, m.mean[3 * i]), hi = std::max(hi, m.mean[3 * i]);
  EXPECT_GT(hi - lo, 150.0f);
  EXPECT_LT(hi - lo, 300.0f);
  for (const char* r : {"lower_face", "lips", "eyes", "mouth_interior"}) {
    EXPECT_GT(m.regions[r].size(), 100u) << r;
  }
  // jawOpen moves the lower face down (-y), and barely touches the eyes.
  const auto jaw = std::find(m.expressionNames.begin(), m.expressionNames.end(), "jawOpen") - m.expressionNames.begin();
  ASSERT_LT(jaw, m.expressionCount());
  double lowerDy = 0, eyeMove = 0;
  for (uint32_t v : m.regions["lower_face"]) lowerDy += m.expressionBasis(3 * v + 1, jaw);
  for (uint32_t v : m.regions["eyes"]) eyeMove += m.expressionBasis.col(jaw).segment<3>(3 * v).norm();
  EXPECT_LT(lowerDy / double(m.regions["lower_face"].size()), -1.0);  // mm
  EXPECT_LT(eyeMove / double(m.regions["eyes"].size()), 0.1);
}

// The kit's eyes are a clear outer shell over a ball its texture paints:
// without the texture, a ray straight into the eye must meet the iris or
// pupil (dark), not an opaque white shell.
TEST(IctImporter, EyesShowTheirIrises) {
  POSETALK_NEED_ICT_FACEKIT(folder, POSETALK_SOURCE_DIR);
  const MorphableModel m = importIctFaceKit(folder);
  auto vertex = [&](uint32_t v) { return Eigen::Vector3d(m.mean[3 * v], m.mean[3 * v + 1], m.mean[3 * v + 2]); };
  for (const double side : {-1.0, 1.0}) {
    Eigen::Vector3d centre = Eigen::Vector3d::Zero();
    double n = 0, front = -1e9;
    for (uint32_t v : m.regions.at("eyes")) {
      if (side * vertex(v).x() <= 0) continue;
      centre += vertex(v), n += 1, front = std::max(front, vertex(v).z());
    }
    ASSERT_GT(n, 100) << side;
    centre /= n;
    // The nearest triangle along -z from in front of the eye (Moller-Trumbore).
    const Eigen::Vector3d origin(centre.x(), centre.y(), front + 50), dir(0, 0, -1);
    double nearest = 1e9;
    size_t hit = m.materials.size();
    for (size_t t = 0; t < m.materials.size(); ++t) {
      const Eigen::Vector3d a = vertex(m.triangles[3 * t]), e1 = vertex(m.triangles[3 * t + 1]) - a, e2 = vertex(m.triangles[3 * t + 2]) - a;
      const Eigen::Vector3d p = dir.cross(e2);
      const double det = e1.dot(p);
      if (std::abs(det) < 1e-12) continue;
      const Eigen::Vector3d s = origin - a;
      const double u = s.dot(p) / det;
      const Eigen::Vector3d qv = s.cross(e1);
      const double w = dir.dot(qv) / det, d = e2.dot(qv) / det;
      if (u < 0 || w < 0 || u + w > 1 || d <= 0 || d >= nearest) continue;
      nearest = d, hit = t;
    }
    ASSERT_LT(hit, m.materials.size()) << side;
    double albedo = 0;
    for (int c = 0; c < 3; ++c) albedo += m.albedo[size_t(m.triangles[3 * hit + size_t(c)]) * 3] / 3;
    EXPECT_LT(albedo, 0.3) << "side " << side << ": the ray met material " << int(m.materials[hit]) << " of albedo " << albedo
                           << " at " << (origin + nearest * dir).transpose() << " centre " << centre.transpose();
  }
}

// A material the importer does not know renders in a colour that shows and
// is named by `model info`; the kit's own twelve are all known.
TEST(IctImporter, UnknownMaterialsShowAndAreNamed) {
  POSETALK_NEED_ICT_FACEKIT(folder, POSETALK_SOURCE_DIR);
  ScratchDir dir;
  const std::filesystem::path kit = dir / "kit";
  std::filesystem::create_directory(kit);
  for (const auto& e : std::filesystem::directory_iterator(folder)) {
    if (e.path().filename() != "generic_neutral_mesh.obj") std::filesystem::create_symlink(e.path(), kit / e.path().filename());
  }
  std::ifstream in(std::string(folder) + "/generic_neutral_mesh.obj");
  std::ofstream out(kit / "generic_neutral_mesh.obj");
  for (std::string l; std::getline(in, l);) out << (l == "usemtl M_BackHead" ? "usemtl M_Hat" : l) << "\n";
  out.close();
  const MorphableModel known = importIctFaceKit(folder);
  EXPECT_TRUE(known.unknownMaterials.empty());
  const MorphableModel m = importIctFaceKit(kit.string());
  ASSERT_EQ(m.unknownMaterials, std::vector<std::string>{"M_Hat"});
  int magenta = 0;
  for (int v = 0; v < m.vertexCount(); ++v) magenta += m.albedo[size_t(v) * 3 + 1] < 0.1f && m.albedo[size_t(v) * 3] > 0.7f;
  EXPECT_GT(magenta, 100);
  saveModel(m, dir / "hat.ptm");
  EXPECT_EQ(loadModel(dir / "hat.ptm").unknownMaterials, m.unknownMaterials);
  const auto info = test::posetalk("model info " + test::quote(dir / "hat.ptm"));
  ASSERT_EQ(info.exitCode, 0) << info.err;
  EXPECT_NE(info.out.find("1 unknown to posetalk, rendered as skin in magenta: M_Hat"), std::string::npos) << info.out;
}

TEST(IctImporter, ForeignFoldersAreErrors) {
  ScratchDir dir;
  EXPECT_THROW(importIctFaceKit(dir.path()), Error);
  EXPECT_THROW(importIctFaceKit(dir / "missing"), Error);
}

}  // namespace
}  // namespace posetalk

#include "src/face/builtin_head.h"

namespace posetalk {
namespace {

TEST(BuiltinHead, IsAClosedTexturedHeadWithTheModesSpeechNeeds) {
  MorphableModel m = makeBuiltinHead();
  EXPECT_GE(m.vertexCount(), 20000);
  EXPECT_LE(m.vertexCount(), 40000);
  EXPECT_GE(m.identityCount(), 40);
  EXPECT_GE(m.expressionCount(), 20);
  EXPECT_FALSE(m.texture.empty());
  EXPECT_EQ(m.uvs.size(), size_t(m.vertexCount()) * 2);
  for (const char* r : {"lower_face", "lips", "eyes", "mouth_interior"}) EXPECT_GT(m.regions[r].size(), 100u) << r;
  // Closed: every edge is shared by exactly two triangles (the skin with its
  // mouth pocket, and each eyeball) once the UV seam's twin vertices are
  // welded; the ears are sheets, open along their (buried) borders only,
  // and the lashes are blades (each an open strip of its own).
  EXPECT_GT(m.regions["ears"].size(), 500u);
  EXPECT_GT(m.regions["lashes"].size(), 100u);
  const std::set<uint32_t> ears(m.regions["ears"].begin(), m.regions["ears"].end());
  const std::set<uint32_t> lashes(m.regions["lashes"].begin(), m.regions["lashes"].end());
  std::map<std::tuple<float, float, float>, uint32_t> weld;
  std::vector<uint32_t> id(size_t(m.vertexCount()));
  for (int i = 0; i < m.vertexCount(); ++i) {
    auto key = std::make_tuple(m.mean[3 * i], m.mean[3 * i + 1], m.mean[3 * i + 2]);
    id[size_t(i)] = weld.emplace(key, uint32_t(i)).first->second;
  }
  std::map<std::pair<uint32_t, uint32_t>, int> edges;
  size_t degenerate = 0;
  for (size_t t = 0; t < m.triangles.size(); t += 3) {
    uint32_t v[3] = {id[m.triangles[t]], id[m.triangles[t + 1]], id[m.triangles[t + 2]]};
    if (v[0] == v[1] || v[1] == v[2] || v[0] == v[2]) {
      ++degenerate;  // collapsed pocket rows beside the mouth
      continue;
    }
    for (int k = 0; k < 3; ++k) edges[{std::min(v[k], v[(k + 1) % 3]), std::max(v[k], v[(k + 1) % 3])}]++;
  }
  size_t open = 0, earBorder = 0, lashEdges = 0;
  for (auto& [e, count] : edges) {
    const bool ear = ears.count(e.first) > 0, lash = lashes.count(e.first) > 0;
    EXPECT_EQ(ear, ears.count(e.second) > 0) << "an edge from an ear to the skin";
    EXPECT_EQ(lash, lashes.count(e.second) > 0) << "an edge from a lash to the skin";
    if (lash) {
      EXPECT_LE(count, 2) << "a lash's edge shared by more than two triangles";
      ++lashEdges;
      continue;
    }
    (ear ? earBorder : open) += count != 2;
  }
  EXPECT_GT(lashEdges, 0u);
  EXPECT_LT(double(open), 0.01 * double(edges.size())) << open << " edges not shared by two triangles";
  EXPECT_GT(earBorder, 0u);
  EXPECT_LT(earBorder, 400u) << "the ears' sheets should be open along their borders only";
  // jawOpen parts the lips: the lower lip moves down, the upper lip stays.
  const auto jaw = std::find(m.expressionNames.begin(), m.expressionNames.end(), "jawOpen") - m.expressionNames.begin();
  ASSERT_LT(jaw, m.expressionCount());
  double lower = 0, upper = 0;
  int nLower = 0, nUpper = 0;
  for (uint32_t v : m.regions["lips"]) {
    const float y = m.mean[3 * v + 1];
    if (y < -49) lower += m.expressionBasis(3 * v + 1, jaw), ++nLower;
    if (y > -41) upper += m.expressionBasis(3 * v + 1, jaw), ++nUpper;
  }
  ASSERT_GT(nLower, 10);
  ASSERT_GT(nUpper, 10);
  EXPECT_LT(lower / nLower, -5.0);          // mm down
  EXPECT_GT(upper / nUpper, -0.5);          // the upper lip stays
}

// The lashes grow from the upper lids' margins and go with the lid: a
// blink carries one eye's lashes down and leaves the other's.
TEST(BuiltinHead, TheLashesGoWithTheirLidWhenItBlinks) {
  const MorphableModel m = makeBuiltinHead();
  const auto blink = std::find(m.expressionNames.begin(), m.expressionNames.end(), "eyeBlink_L") - m.expressionNames.begin();
  ASSERT_LT(blink, m.expressionCount());
  double leftDown = 0, rightMoved = 0;
  int left = 0, right = 0;
  for (uint32_t v : m.regions.at("lashes")) {
    const float x = m.mean[3 * v], y = m.mean[3 * v + 1], z = m.mean[3 * v + 2];
    EXPECT_GT(y, 10.0f) << "a lash below the pupils";  // the pupils are at y = 13.3
    EXPECT_GT(z, 60.0f) << "a lash behind the face";
    EXPECT_LT(std::abs(std::abs(x) - 31.0f), 20.0f) << "a lash away from the eyes";
    if (x > 0) leftDown += m.expressionBasis(3 * v + 1, blink), ++left;
    else rightMoved = std::max(rightMoved, double(m.expressionBasis.col(blink).segment<3>(3 * v).norm())), ++right;
  }
  ASSERT_EQ(left, right) << "the two eyes' lashes should mirror each other";
  ASSERT_GT(left, 50);
  EXPECT_LT(leftDown / left, -1.0) << "the left lid's blink should carry its lashes down (mm)";
  EXPECT_EQ(rightMoved, 0.0);
}

TEST(BuiltinHead, IsBitIdenticalEveryRun) {
  MorphableModel a = makeBuiltinHead(), b = makeBuiltinHead();
  EXPECT_TRUE(a.mean == b.mean);
  EXPECT_TRUE(a.identityBasis == b.identityBasis);
  EXPECT_TRUE(a.expressionBasis == b.expressionBasis);
  EXPECT_EQ(a.texture, b.texture);
  EXPECT_EQ(a.triangles, b.triangles);
  EXPECT_EQ(a.uvs, b.uvs);
  EXPECT_EQ(a.gloss, b.gloss);
  EXPECT_EQ(a.materials, b.materials);
}

}  // namespace
}  // namespace posetalk

#include <matio.h>

#include "src/face/bfm_importer.h"

namespace posetalk {
namespace {

// Writes a tiny model in BFM_model_front.mat's layout with libmatio: a
// tetrahedron in Deep3DFaceRecon's units (100 mm), 1-based triangles.
void writeTinyBfm(const std::string& path, bool badIndex = false) {
  mat_t* mat = Mat_CreateVer(path.c_str(), nullptr, MAT_FT_MAT5);
  ASSERT_NE(mat, nullptr);
  auto put = [&](const char* name, size_t rows, size_t cols, std::vector<float> data) {
    size_t dims[2] = {rows, cols};
    matvar_t* v = Mat_VarCreate(name, MAT_C_SINGLE, MAT_T_SINGLE, 2, dims, data.data(), 0);
    Mat_VarWrite(mat, v, MAT_COMPRESSION_NONE);
    Mat_VarFree(v);
  };
  put("meanshape", 1, 12, {0, 0, 1, 1, 0, 0, -1, 0, 0, 0, 1, 0});
  std::vector<float> id(12 * 2, 0.0f), ex(12 * 3, 0.0f);
  id[0 + 2] = 0.05f;       // mode 0 moves vertex 0 forward by 5 mm
  ex[12 * 2 + 10] = 0.1f;  // mode 2 lifts vertex 3 by 10 mm (column-major)
  put("idBase", 12, 2, id);
  put("exBase", 12, 3, ex);
  put("meantex", 1, 12, std::vector<float>(12, 255.0f));
  // Column-major [4, 3]: rows (1 2 3) (1 3 4) (1 4 2) (2 4 3).
  put("tri", 4, 3, {1, 1, 1, 2, 2, 3, 4, 4, 3, 4, badIndex ? 9.0f : 2.0f, 3});
  Mat_Close(mat);
}

TEST(BfmImporter, ReadsDeep3DFaceReconsLayoutInMillimetres) {
  ScratchDir dir;
  writeTinyBfm(dir / "BFM_model_front.mat");
  MorphableModel m = importBfm(dir / "BFM_model_front.mat");
  EXPECT_EQ(m.vertexCount(), 4);
  EXPECT_EQ(m.identityCount(), 2);
  EXPECT_EQ(m.expressionCount(), 3);
  EXPECT_FLOAT_EQ(m.mean[2], 100.0f);  // 1 stored unit = 100 mm
  EXPECT_FLOAT_EQ(m.mean[3], 100.0f);
  ASSERT_EQ(m.triangles.size(), 12u);
  EXPECT_EQ((std::vector<uint32_t>(m.triangles.begin(), m.triangles.begin() + 6)), (std::vector<uint32_t>{0, 1, 2, 0, 2, 3}));
  Eigen::VectorXf id = Eigen::VectorXf::Zero(2), ex = Eigen::VectorXf::Zero(3);
  id[0] = 1;
  ex[2] = 1;
  Eigen::VectorXf v = m.evaluate(id, ex);
  EXPECT_NEAR(v[2], 105.0f, 1e-4);  // + 5 mm
  EXPECT_NEAR(v[10], 110.0f, 1e-4);  // vertex 3's y + 10 mm
  EXPECT_NEAR(m.albedo[0], 1.0f, 1e-6);  // meantex 255 = white
  // And it round-trips through posetalk's own format.
  saveModel(m, dir / "bfm.ptm");
  EXPECT_TRUE(loadModel(dir / "bfm.ptm").mean == m.mean);
}

TEST(BfmImporter, BadFilesAreErrors) {
  ScratchDir dir;
  writeTinyBfm(dir / "bad.mat", true);
  EXPECT_THROW(importBfm(dir / "bad.mat"), Error);
  std::ofstream(dir / "text.mat") << "not a mat file";
  EXPECT_THROW(importBfm(dir / "text.mat"), Error);
  EXPECT_THROW(importBfm(dir / "missing.mat"), Error);
  mat_t* mat = Mat_CreateVer((dir / "partial.mat").c_str(), nullptr, MAT_FT_MAT5);
  size_t dims[2] = {1, 3};
  float xyz[3] = {0, 0, 0};
  matvar_t* var = Mat_VarCreate("meanshape", MAT_C_SINGLE, MAT_T_SINGLE, 2, dims, xyz, 0);
  Mat_VarWrite(mat, var, MAT_COMPRESSION_NONE);
  Mat_VarFree(var);
  Mat_Close(mat);
  try {
    importBfm(dir / "partial.mat");
    ADD_FAILURE();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("has no variable idBase"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace posetalk

namespace posetalk {
namespace {

TEST(MorphableModel, SpanEvaluationEqualsDense) {
  MorphableModel m = makeBuiltinHead();
  ASSERT_EQ(m.expressionSpans.size(), size_t(m.expressionCount()));
  size_t touched = 0;
  for (const auto& spans : m.expressionSpans) {
    for (const auto& [b, e] : spans) touched += size_t(e - b);
  }
  // Local modes: on average a mode moves well under half of the head.
  EXPECT_LT(double(touched) / double(m.expressionCount()), 0.5 * double(m.mean.size()));
  Eigen::VectorXf id = Eigen::VectorXf::Random(m.identityCount());
  Eigen::VectorXf ex = Eigen::VectorXf::Random(m.expressionCount());
  Eigen::VectorXf neutral(m.mean.size()), spans(m.mean.size());
  m.evaluateIdentity(id.data(), neutral.data());
  m.evaluateExpression(neutral.data(), ex.data(), spans.data());
  const Eigen::VectorXf dense = m.mean + m.identityBasis * id + m.expressionBasis * ex;
  EXPECT_LT((spans - dense).cwiseAbs().maxCoeff(), 1e-3f);  // mm
}

}  // namespace
}  // namespace posetalk
