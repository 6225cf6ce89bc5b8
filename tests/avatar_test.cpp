// glTF 2.0 avatars in (issue 15 item 1): an avatar made here, by this
// file's own small glTF writer (tinygltf), not posetalk's exporter: a head
// mesh with ARKit-named morph targets in several spellings, a texture and a
// non-identity node transform under a parent. It imports (`model import
// --gltf` and `--model head.glb`) with the vertices this file computes from
// what it wrote, renders with its texture, and talks in `synth` (PGFace's
// jaw through the shared names, PoseGAN's head). The built-in head goes out
// through posetalk's exporter and comes back the same, and bad files are
// one line each.
#include <gtest/gtest.h>
#include <sys/stat.h>
#include <tiny_gltf.h>

#include <OpenImageIO/imageio.h>

#include <Eigen/Geometry>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <functional>
#include <map>
#include <sstream>

#include "src/core/npy.h"
#include "src/data/pose_csv.h"
#include "src/face/gltf_importer.h"
#include "src/face/model_file.h"
#include "tests/test_support.h"

#ifndef POSETALK_SOURCE_DIR
#error "POSETALK_SOURCE_DIR must name the source tree"
#endif

namespace posetalk {
namespace {

namespace fs = std::filesystem;
using test::quote;
using test::ScratchDir;

// A round head of radius 9 cm (metres, +y up, the face towards +z, as glTF
// wants) and its morph targets, each a function of the rest position.
struct Avatar {
  std::vector<Eigen::Vector3d> positions;
  std::vector<float> uvs;  // glTF's: v down
  std::vector<uint32_t> triangles;
  std::vector<std::string> targetNames;
  std::vector<std::vector<Eigen::Vector3d>> targets;
  // The mesh node's transform under its parent's.
  Eigen::Affine3d parent = Eigen::Affine3d::Identity(), child = Eigen::Affine3d::Identity();
  Eigen::Affine3d world() const { return parent * child; }
};

using Shape = std::function<Eigen::Vector3d(const Eigen::Vector3d&)>;

Avatar makeAvatar(const std::vector<std::pair<std::string, Shape>>& shapes) {
  Avatar a;
  const int rings = 18, segments = 28;
  for (int r = 0; r <= rings; ++r) {
    const double lat = M_PI * r / rings;  // 0 at the top
    for (int s = 0; s <= segments; ++s) {
      const double lon = 2 * M_PI * s / segments;
      a.positions.emplace_back(0.09 * std::sin(lat) * std::sin(lon), 0.09 * std::cos(lat), 0.09 * std::sin(lat) * std::cos(lon));
      a.uvs.push_back(float(s) / segments);
      a.uvs.push_back(float(r) / rings);
    }
  }
  for (int r = 0; r < rings; ++r) {
    for (int s = 0; s < segments; ++s) {
      const uint32_t i = uint32_t(r * (segments + 1) + s), j = i + uint32_t(segments + 1);
      a.triangles.insert(a.triangles.end(), {i, j, i + 1, i + 1, j, j + 1});  // counter-clockwise from outside
    }
  }
  for (const auto& [name, shape] : shapes) {
    a.targetNames.push_back(name);
    std::vector<Eigen::Vector3d> d;
    for (const Eigen::Vector3d& p : a.positions) d.push_back(shape(p));
    a.targets.push_back(d);
  }
  // Not identity: the mesh node turned, scaled and moved, under a parent that moves it again.
  a.parent.translate(Eigen::Vector3d(0.004, -0.012, 0.006));
  a.child.translate(Eigen::Vector3d(-0.01, 0.02, 0.0)).rotate(Eigen::AngleAxisd(0.35, Eigen::Vector3d(0.2, 1, 0.1).normalized())).scale(1.1);
  return a;
}

// A talking head's shapes, named as ARKit names them in several spellings:
// the jaw drops the lower half, the lips close, funnel and pucker, the eyes blink.
std::vector<std::pair<std::string, Shape>> arkitShapes() {
  auto below = [](const Eigen::Vector3d& p) { return std::max(0.0, -p.y() - 0.005); };
  auto mouth = [](const Eigen::Vector3d& p) { return p.z() > 0.05 && std::abs(p.y() + 0.03) < 0.03 ? 1.0 : 0.0; };
  auto eye = [](const Eigen::Vector3d& p, double side) { return p.z() > 0.04 && p.y() > 0.01 && p.y() < 0.05 && p.x() * side > 0.01 ? 1.0 : 0.0; };
  return {
      {"jawOpen", [=](const Eigen::Vector3d& p) { return Eigen::Vector3d(0, -0.35 * below(p), 0.05 * below(p)); }},
      {"MouthClose", [=](const Eigen::Vector3d& p) { return Eigen::Vector3d(0, 0.004 * mouth(p), 0); }},
      {"mouthFunnel", [=](const Eigen::Vector3d& p) { return Eigen::Vector3d(-0.2 * p.x() * mouth(p), 0, 0.006 * mouth(p)); }},
      {"mouthPucker", [=](const Eigen::Vector3d& p) { return Eigen::Vector3d(-0.3 * p.x() * mouth(p), 0, 0.008 * mouth(p)); }},
      {"EyeBlinkLeft", [=](const Eigen::Vector3d& p) { return Eigen::Vector3d(0, -0.006 * eye(p, 1), 0); }},
      {"eyeBlink_R", [=](const Eigen::Vector3d& p) { return Eigen::Vector3d(0, -0.006 * eye(p, -1), 0); }},
      {"Fatten", [](const Eigen::Vector3d& p) { return Eigen::Vector3d(0.05 * p); }},  // no ARKit name: a mode nobody drives
  };
}

std::vector<unsigned char> solidPng(const std::string& scratch, uint8_t r, uint8_t g, uint8_t b) {
  test::writeSolidPng(scratch, 16, 16, r, g, b);
  const std::string bytes = test::readFile(scratch);
  return std::vector<unsigned char>(bytes.begin(), bytes.end());
}

// This file's glTF writer: one buffer, a node "head" under a node "root",
// the texture in the .glb (or, for a .gltf, beside it as a PNG).
class AvatarWriter {
 public:
  explicit AvatarWriter(const Avatar& a) {
    m.asset.version = "2.0";
    m.asset.generator = "posetalk avatar_test";
    m.buffers.emplace_back();
    std::vector<float> pos, uv;
    for (const Eigen::Vector3d& p : a.positions) pos.insert(pos.end(), {float(p.x()), float(p.y()), float(p.z())});
    tinygltf::Primitive prim;
    prim.mode = TINYGLTF_MODE_TRIANGLES;
    prim.attributes["POSITION"] = floats(pos, 3, true);
    prim.attributes["TEXCOORD_0"] = floats(a.uvs, 2, false);
    prim.indices = indices(a.triangles);
    tinygltf::Value::Array names;
    for (size_t k = 0; k < a.targets.size(); ++k) {
      std::vector<float> d;
      for (const Eigen::Vector3d& v : a.targets[k]) d.insert(d.end(), {float(v.x()), float(v.y()), float(v.z())});
      prim.targets.push_back({{"POSITION", floats(d, 3, true)}});
      names.emplace_back(a.targetNames[k]);
    }
    prim.material = 0;
    tinygltf::Mesh mesh;
    mesh.name = "Head";
    mesh.primitives.push_back(prim);
    mesh.weights.assign(a.targets.size(), 0.0);
    tinygltf::Value::Object extras;
    extras["targetNames"] = tinygltf::Value(names);
    mesh.extras = tinygltf::Value(extras);
    m.meshes.push_back(mesh);
    tinygltf::Material material;
    material.name = "skin";
    material.pbrMetallicRoughness.baseColorTexture.index = 0;
    m.materials.push_back(material);
    m.textures.push_back([] { tinygltf::Texture t; t.source = 0; return t; }());
    auto node = [](const Eigen::Affine3d& t, const std::string& name) {
      tinygltf::Node n;
      n.name = name;
      // As TRS, the way editors write it; the importer must compose them.
      Eigen::Matrix3d rotation, scale;
      t.computeRotationScaling(&rotation, &scale);
      const Eigen::Quaterniond q(rotation);
      n.rotation = {q.x(), q.y(), q.z(), q.w()};
      n.scale = {scale(0, 0), scale(1, 1), scale(2, 2)};
      n.translation = {t.translation().x(), t.translation().y(), t.translation().z()};
      return n;
    };
    tinygltf::Node root = node(a.parent, "root"), head = node(a.child, "head");
    head.mesh = 0;
    root.children = {1};
    m.nodes = {root, head};
    m.scenes.push_back([] { tinygltf::Scene s; s.nodes = {0}; return s; }());
    m.defaultScene = 0;
  }

  void embedTexture(const std::vector<unsigned char>& png) {
    tinygltf::Image image;
    image.mimeType = "image/png";
    image.bufferView = view(png.data(), png.size());
    m.images = {image};
  }
  void textureBeside(const std::string& uri) {
    tinygltf::Image image;
    image.uri = uri;
    m.images = {image};
  }

  void writeGlb(const std::string& path) {
    tinygltf::TinyGLTF w;
    ASSERT_TRUE(w.WriteGltfSceneToFile(&m, path, false, true, false, true)) << path;
  }
  // A .gltf with its buffer and image as files beside it.
  void writeGltf(const std::string& path) {
    m.buffers[0].uri = fs::path(path).stem().string() + ".bin";
    tinygltf::TinyGLTF w;
    w.SetImageWriter(nullptr, nullptr);  // the PNG is there already
    ASSERT_TRUE(w.WriteGltfSceneToFile(&m, path, false, false, true, false)) << path;
  }

  tinygltf::Model m;

  int view(const void* bytes, size_t size) {
    std::vector<unsigned char>& data = m.buffers[0].data;
    data.resize((data.size() + 3) / 4 * 4, 0);
    tinygltf::BufferView v;
    v.buffer = 0;
    v.byteOffset = data.size();
    v.byteLength = size;
    data.insert(data.end(), static_cast<const unsigned char*>(bytes), static_cast<const unsigned char*>(bytes) + size);
    m.bufferViews.push_back(v);
    return int(m.bufferViews.size() - 1);
  }
  int floats(const std::vector<float>& values, int n, bool bounds) {
    tinygltf::Accessor a;
    a.bufferView = view(values.data(), values.size() * 4);
    a.componentType = TINYGLTF_COMPONENT_TYPE_FLOAT;
    a.count = values.size() / size_t(n);
    a.type = n == 2 ? TINYGLTF_TYPE_VEC2 : TINYGLTF_TYPE_VEC3;
    if (bounds) {
      a.minValues.assign(size_t(n), 1e30), a.maxValues.assign(size_t(n), -1e30);
      for (size_t i = 0; i < values.size(); ++i) {
        a.minValues[i % size_t(n)] = std::min(a.minValues[i % size_t(n)], double(values[i]));
        a.maxValues[i % size_t(n)] = std::max(a.maxValues[i % size_t(n)], double(values[i]));
      }
    }
    m.accessors.push_back(a);
    return int(m.accessors.size() - 1);
  }
  int indices(const std::vector<uint32_t>& values) {
    tinygltf::Accessor a;
    a.bufferView = view(values.data(), values.size() * 4);
    a.componentType = TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT;
    a.count = values.size();
    a.type = TINYGLTF_TYPE_SCALAR;
    m.accessors.push_back(a);
    return int(m.accessors.size() - 1);
  }
};

int modeIndex(const MorphableModel& m, const std::string& name) {
  const auto it = std::find(m.expressionNames.begin(), m.expressionNames.end(), name);
  return it == m.expressionNames.end() ? -1 : int(it - m.expressionNames.begin());
}

// The avatar's vertices in posetalk's model space as this file sees it:
// 1000 x (world transform x (rest + weights x targets)), millimetres.
std::vector<Eigen::Vector3d> expectedMillimetres(const Avatar& a, const std::map<std::string, double>& weights) {
  std::vector<Eigen::Vector3d> out;
  for (size_t v = 0; v < a.positions.size(); ++v) {
    // What the file holds is float; so is what is expected of it.
    auto f = [](const Eigen::Vector3d& x) { return x.cast<float>().cast<double>(); };
    Eigen::Vector3d p = f(a.positions[v]);
    for (size_t k = 0; k < a.targets.size(); ++k) {
      const auto w = weights.find(a.targetNames[k]);
      if (w != weights.end()) p += w->second * f(a.targets[k][v]);
    }
    out.push_back(1000.0 * (a.world() * p));
  }
  return out;
}

double maxDistance(const MorphableModel& m, const Eigen::VectorXf& vertices, const std::vector<Eigen::Vector3d>& expected) {
  EXPECT_EQ(size_t(m.vertexCount()), expected.size());
  double worst = 0;
  for (size_t v = 0; v < std::min(expected.size(), size_t(m.vertexCount())); ++v) {
    worst = std::max(worst, (vertices.segment<3>(Eigen::Index(3 * v)).cast<double>() - expected[v]).norm());
  }
  return worst;
}

Eigen::VectorXf withMode(const MorphableModel& m, const std::string& name, float w) {
  Eigen::VectorXf e = Eigen::VectorXf::Zero(m.expressionCount());
  if (!name.empty()) e[modeIndex(m, name)] = w;
  return m.evaluate(Eigen::VectorXf::Zero(m.identityCount()), e);
}

// The avatar as imported matches what was written: every vertex at rest and
// with each ARKit mode applied (weights 1 and 0.5), in millimetres.
void expectImportedAvatar(const MorphableModel& m, const Avatar& a, const std::string& what) {
  EXPECT_EQ(m.identityCount(), 0) << what << ": the avatar's identity is its own";
  EXPECT_EQ(m.triangles, a.triangles) << what;
  const std::map<std::string, std::string> arkit = {{"jawOpen", "jawOpen"},         {"MouthClose", "mouthClose"},
                                                    {"mouthFunnel", "mouthFunnel"}, {"mouthPucker", "mouthPucker"},
                                                    {"EyeBlinkLeft", "eyeBlink_L"}, {"eyeBlink_R", "eyeBlink_R"},
                                                    {"Fatten", "Fatten"}};
  EXPECT_EQ(m.expressionCount(), int(arkit.size())) << what;
  EXPECT_LT(maxDistance(m, withMode(m, "", 0), expectedMillimetres(a, {})), 1e-4) << what << ": rest, mm";
  for (const auto& [theirs, ours] : arkit) {
    ASSERT_GE(modeIndex(m, ours), 0) << what << ": " << theirs << " should be the mode " << ours;
    for (float w : {1.0f, 0.5f}) {
      EXPECT_LT(maxDistance(m, withMode(m, ours, w), expectedMillimetres(a, {{theirs, w}})), 1e-4) << what << ": " << ours << " x " << w;
    }
  }
  ASSERT_EQ(m.textureWidth, 16);
  ASSERT_EQ(m.textureHeight, 16);
  EXPECT_EQ(m.texture[0], 30);
  EXPECT_EQ(m.texture[1], 170);
  EXPECT_EQ(m.texture[2], 60);
  // posetalk's v points up, glTF's down.
  for (size_t v = 0; v < a.positions.size(); v += 37) {
    EXPECT_NEAR(m.uvs[2 * v], a.uvs[2 * v], 1e-6);
    EXPECT_NEAR(m.uvs[2 * v + 1], 1 - a.uvs[2 * v + 1], 1e-6);
  }
  EXPECT_FALSE(m.regions.at("lower_face").empty()) << "what jawOpen moves";
  EXPECT_FALSE(m.regions.at("lips").empty()) << "what the lip modes move";
}

// The rest pose the default scene frames (head.distance_mm 650).
void writeRestTake(const std::string& dir, int frames) {
  fs::create_directories(dir);
  HeadPose p;
  p.tz = 650;
  writePoseCsv(dir + "/poses.csv", std::vector<HeadPose>(size_t(frames), p), 30);
}

std::vector<uint8_t> readRgb(const std::string& path, int& width, int& height) {
  auto in = OIIO::ImageInput::open(path);
  EXPECT_TRUE(in) << path;
  if (!in) return {};
  const OIIO::ImageSpec& spec = in->spec();
  width = spec.width, height = spec.height;
  std::vector<uint8_t> rgb(size_t(width) * size_t(height) * size_t(spec.nchannels));
  EXPECT_TRUE(in->read_image(0, 0, 0, spec.nchannels, OIIO::TypeDesc::UINT8, rgb.data()));
  if (spec.nchannels != 3) {
    std::vector<uint8_t> three;
    for (size_t p = 0; p < size_t(width) * size_t(height); ++p) {
      for (int c = 0; c < 3; ++c) three.push_back(rgb[p * size_t(spec.nchannels) + size_t(c)]);
    }
    return three;
  }
  return rgb;
}

// Pixels whose hue is the texture's: green well above red and blue.
double greenShare(const std::vector<uint8_t>& rgb) {
  size_t n = 0;
  for (size_t i = 0; i + 2 < rgb.size(); i += 3) n += rgb[i + 1] > rgb[i] + 40 && rgb[i + 1] > rgb[i + 2] + 40;
  return double(n) / double(rgb.size() / 3);
}

TEST(Avatar, ImportsWithItsTransformUnitsNamesAndTexture) {
  ScratchDir dir;
  const Avatar a = makeAvatar(arkitShapes());
  AvatarWriter w(a);
  w.embedTexture(solidPng(dir / "skin.png", 30, 170, 60));
  w.writeGlb(dir / "head.glb");
  const test::CommandResult r = test::posetalk("model import --gltf " + quote(dir / "head.glb") + " -o " + quote(dir / "head.ptm"));
  ASSERT_EQ(r.exitCode, 0) << r.err;
  const MorphableModel m = loadModel(dir / "head.ptm");
  expectImportedAvatar(m, a, "head.ptm");
  EXPECT_NE(m.source.find("head.glb"), std::string::npos) << m.source;
  ASSERT_EQ(m.sourceFiles.size(), 1u);
  EXPECT_EQ(m.sourceFiles[0].name, "head.glb");

  // --model head.glb, straight: the same model.
  const MorphableModel direct = loadModelNamed(dir / "head.glb");
  EXPECT_EQ(direct.expressionNames, m.expressionNames);
  EXPECT_TRUE(direct.mean == m.mean);
  EXPECT_TRUE(direct.expressionBasis == m.expressionBasis);

  // A .gltf whose buffer and texture are files beside it.
  AvatarWriter beside(a);
  beside.textureBeside("skin.png");
  fs::create_directories(dir / "text");
  fs::copy_file(dir / "skin.png", dir / "text/skin.png");
  beside.writeGltf(dir / "text/head.gltf");
  const MorphableModel text = importGltf(dir / "text/head.gltf");
  expectImportedAvatar(text, a, "head.gltf");
  EXPECT_EQ(text.sourceFiles.size(), 3u) << "the .gltf, its .bin and its .png";
}

// The file's default morph weights are the face a viewer shows at rest: the
// rest shape holds them (the node's weights over the mesh's), and each mode
// moves from there.
TEST(Avatar, DefaultWeightsAreTheRestFace) {
  ScratchDir dir;
  const Avatar a = makeAvatar(arkitShapes());
  const std::vector<unsigned char> png = solidPng(dir / "skin.png", 30, 170, 60);
  AvatarWriter onMesh(a);
  onMesh.embedTexture(png);
  onMesh.m.meshes[0].weights[0] = 0.5;  // jawOpen half open in the file
  onMesh.writeGlb(dir / "mesh.glb");
  const MorphableModel m = importGltf(dir / "mesh.glb");
  EXPECT_LT(maxDistance(m, withMode(m, "", 0), expectedMillimetres(a, {{"jawOpen", 0.5}})), 1e-4) << "rest";
  EXPECT_LT(maxDistance(m, withMode(m, "jawOpen", 1), expectedMillimetres(a, {{"jawOpen", 1.5}})), 1e-4) << "jawOpen from there";
  AvatarWriter onNode(a);
  onNode.embedTexture(png);
  onNode.m.meshes[0].weights[0] = 0.5;
  onNode.m.nodes[1].weights.assign(a.targets.size(), 0.0);
  onNode.m.nodes[1].weights[1] = 1;  // the node's: MouthClose, and no jawOpen
  onNode.writeGlb(dir / "node.glb");
  const MorphableModel n = importGltf(dir / "node.glb");
  EXPECT_LT(maxDistance(n, withMode(n, "", 0), expectedMillimetres(a, {{"MouthClose", 1}})), 1e-4) << "the node's weights";
}

// A part shades as its names say (the mesh's, its node's, its material's):
// lashes and brows get the short-hair material, a scalp's hair the strands'.
TEST(Avatar, PartsShadeAsTheirNamesSay) {
  ScratchDir dir;
  const Avatar a = makeAvatar(arkitShapes());
  const std::vector<unsigned char> png = solidPng(dir / "skin.png", 30, 170, 60);
  for (const auto& [name, want] : {std::pair<std::string, FaceMaterial>{"skin", FaceMaterial::kSkin},
                                   {"Eyelashes", FaceMaterial::kLash}, {"brow_L", FaceMaterial::kLash},
                                   {"Hair_cards", FaceMaterial::kHair}, {"UpperTeeth", FaceMaterial::kTeeth}}) {
    AvatarWriter w(a);
    w.embedTexture(png);
    w.m.materials[0].name = name;
    w.writeGlb(dir / "part.glb");
    const MorphableModel m = importGltf(dir / "part.glb");
    ASSERT_FALSE(m.materials.empty());
    for (FaceMaterial f : m.materials) ASSERT_EQ(int(f), int(want)) << name;
  }
}

TEST(Avatar, BlendshapeMapNamesOtherTargets) {
  ScratchDir dir;
  auto shapes = arkitShapes();
  shapes[0].first = "MouthOpen";     // a name ARKit does not use
  shapes[4].first = "Blink_Left";
  const Avatar a = makeAvatar(shapes);
  AvatarWriter w(a);
  w.embedTexture(solidPng(dir / "skin.png", 30, 170, 60));
  w.writeGlb(dir / "head.glb");
  std::ofstream(dir / "map.json") << R"({"MouthOpen": "JawOpen", "Blink_Left": {"eyeBlinkLeft": 0.5}, "Fatten": null})";
  const test::CommandResult r = test::posetalk("model import --gltf " + quote(dir / "head.glb") + " --blendshape-map " +
                                               quote(dir / "map.json") + " -o " + quote(dir / "head.ptm"));
  ASSERT_EQ(r.exitCode, 0) << r.err;
  const MorphableModel m = loadModel(dir / "head.ptm");
  EXPECT_GE(modeIndex(m, "jawOpen"), 0);
  EXPECT_EQ(modeIndex(m, "MouthOpen"), -1) << "renamed";
  EXPECT_EQ(modeIndex(m, "Fatten"), -1) << "left out";
  EXPECT_EQ(m.expressionCount(), 6);
  EXPECT_LT(maxDistance(m, withMode(m, "jawOpen", 1), expectedMillimetres(a, {{"MouthOpen", 1}})), 1e-4);
  // With a weight: eyeBlink_L at 1 moves the target half way.
  EXPECT_LT(maxDistance(m, withMode(m, "eyeBlink_L", 1), expectedMillimetres(a, {{"Blink_Left", 0.5}})), 1e-4);
}

TEST(Avatar, RendersWithItsTexture) {
  ScratchDir dir;
  const Avatar a = makeAvatar(arkitShapes());
  for (const auto& [name, g] : {std::pair<std::string, uint8_t>{"green", 170}, {"grey", 90}}) {
    AvatarWriter w(a);
    w.embedTexture(solidPng(dir / (name + ".png"), name == "green" ? 30 : 90, g, name == "green" ? 60 : 90));
    w.writeGlb(dir / (name + ".glb"));
  }
  writeRestTake(dir / "take", 1);
  double share[2];
  int k = 0;
  for (const char* name : {"green", "grey"}) {
    const test::CommandResult r = test::posetalk("render --motion " + quote(dir / "take") + " --model " + quote(dir / (std::string(name) + ".glb")) +
                                                 " -D camera.width=64 -D camera.height=64 -D samples=1 -o " +
                                                 quote(dir / (std::string(name) + "/frame.####.png")));
    ASSERT_EQ(r.exitCode, 0) << r.err;
    int width = 0, height = 0;
    share[k++] = greenShare(readRgb(dir / (std::string(name) + "/frame.0001.png"), width, height));
    EXPECT_EQ(width, 64);
  }
  EXPECT_GT(share[0], 0.10) << "the green texture on the head fills a good part of the frame";
  EXPECT_LT(share[1], 0.01) << "and it is the texture that is green, not the scene";
}

// The .glb animation of a synth --export, as weights and rotations per frame.
struct Animation {
  std::vector<float> weights, rotations;
  size_t frames = 0;
};
Animation animationOf(const std::string& glb) {
  tinygltf::TinyGLTF loader;
  tinygltf::Model m;
  std::string err, warn;
  EXPECT_TRUE(loader.LoadBinaryFromFile(&m, &err, &warn, glb)) << err;
  Animation out;
  if (m.animations.empty()) return out;
  for (const tinygltf::AnimationChannel& c : m.animations[0].channels) {
    const tinygltf::Accessor& acc = m.accessors.at(size_t(m.animations[0].samplers.at(size_t(c.sampler)).output));
    const tinygltf::BufferView& v = m.bufferViews.at(size_t(acc.bufferView));
    const size_t n = acc.count * size_t(tinygltf::GetNumComponentsInType(uint32_t(acc.type)));
    std::vector<float> values(n);
    std::memcpy(values.data(), m.buffers[0].data.data() + v.byteOffset + acc.byteOffset, n * 4);
    if (c.target_path == "weights") out.weights = values;
    if (c.target_path == "rotation") out.rotations = values, out.frames = acc.count;
  }
  return out;
}

TEST(Avatar, TalksInSynthItsLipsByPgFaceItsHeadByPoseGan) {
  ScratchDir dir;
  const Avatar a = makeAvatar(arkitShapes());
  AvatarWriter w(a);
  w.embedTexture(solidPng(dir / "skin.png", 30, 170, 60));
  w.writeGlb(dir / "head.glb");
  const test::CommandResult r = test::posetalk(
      "synth --text " + quote("Papa made a big map. Bob ate a plum by the pool, and mama sang.") + " --model " +
      quote(dir / "head.glb") + " --width 64 --height 64 -D samples=1 -o " + quote(dir / "talk.mp4") + " --export " +
      quote(dir / "talk.glb") + " --export " + quote(dir / "obj/frame.####.obj") + " --export " +
      quote(dir / "talk.openface.csv") + " --export " + quote(dir / "talk.npy"));
  ASSERT_EQ(r.exitCode, 0) << r.err;
  const MorphableModel m = loadModelNamed(dir / "head.glb");
  const Animation anim = animationOf(dir / "talk.glb");
  ASSERT_GT(anim.frames, 60u) << "a few seconds of speech";
  const size_t modes = size_t(m.expressionCount()), jaw = size_t(modeIndex(m, "jawOpen")), fat = size_t(modeIndex(m, "Fatten"));
  ASSERT_EQ(anim.weights.size(), anim.frames * modes);
  float lo = 1e9f, hi = -1e9f;
  size_t openest = 0, closest = 0;
  for (size_t i = 0; i < anim.frames; ++i) {
    const float j = anim.weights[i * modes + jaw];
    if (j > hi) hi = j, openest = i;
    if (j < lo) lo = j, closest = i;
    EXPECT_EQ(anim.weights[i * modes + fat], 0.0f) << "a mode no name reaches stays at rest";
  }
  EXPECT_GT(hi - lo, 0.1f) << "PGFace's jaw opens and closes the avatar's through the name jawOpen";
  // The trackers' files of the same run: a row per frame; the 257-vector's
  // exp holds the avatar's modes in its order (jawOpen's weight the .glb's).
  EXPECT_EQ(readPoseCsv(dir / "talk.openface.csv").poses.size(), anim.frames);
  const NpyArray coeffs = readNpy(dir / "talk.npy");
  ASSERT_EQ(coeffs.rows(), anim.frames);
  for (size_t i = 0; i < anim.frames; ++i) EXPECT_EQ(coeffs.data[i * 257 + 80 + jaw], anim.weights[i * modes + jaw]) << i;
  // The head turns: PoseGAN's pose (the rotation keys) is not one rotation.
  double turn = 0;
  const Eigen::Quaterniond q0(anim.rotations[3], anim.rotations[0], anim.rotations[1], anim.rotations[2]);
  for (size_t i = 1; i < anim.frames; ++i) {
    const Eigen::Quaterniond q(anim.rotations[4 * i + 3], anim.rotations[4 * i], anim.rotations[4 * i + 1], anim.rotations[4 * i + 2]);
    turn = std::max(turn, q0.angularDistance(q));
  }
  EXPECT_GT(turn, 0.02) << "radians: the head moves";
  // And the mouth's vertices move between the frames of the most and least open jaw (the OBJ sequence).
  auto vertices = [&](size_t frame) {
    char name[40];
    std::snprintf(name, sizeof name, "obj/frame.%04zu.obj", frame + 1);
    std::ifstream f(dir / name);
    std::vector<Eigen::Vector3d> out;
    for (std::string line; std::getline(f, line);) {
      if (line.rfind("v ", 0) != 0) continue;
      std::istringstream s(line.substr(2));
      Eigen::Vector3d v;
      s >> v.x() >> v.y() >> v.z();
      out.push_back(v);
    }
    return out;
  };
  const std::vector<Eigen::Vector3d> open = vertices(openest), shut = vertices(closest);
  ASSERT_EQ(open.size(), size_t(m.vertexCount()));
  // The chin's vertex relative to the crown's: the pose moves both, the jaw one.
  size_t chin = 0, crown = 0;
  for (size_t v = 0; v < size_t(m.vertexCount()); ++v) {
    if (m.mean[Eigen::Index(3 * v + 1)] < m.mean[Eigen::Index(3 * chin + 1)]) chin = v;
    if (m.mean[Eigen::Index(3 * v + 1)] > m.mean[Eigen::Index(3 * crown + 1)]) crown = v;
  }
  const double span = (open[chin] - open[crown]).norm() - (shut[chin] - shut[crown]).norm();
  EXPECT_GT(span, 0.002) << "metres: the open jaw's chin is further from the crown";
}

TEST(Avatar, BuiltinHeadRoundTripsThroughPosetalksGlb) {
  ScratchDir dir;
  const MorphableModel builtin = loadModelNamed("builtin");
  // One frame at pose 0: the head node's transform is the identity, so the
  // mesh comes back in the model's own frame.
  fs::create_directories(dir / "take");
  writePoseCsv(dir / "take/poses.csv", {HeadPose{}}, 30);
  const test::CommandResult r = test::posetalk("export --motion " + quote(dir / "take") + " -o " + quote(dir / "builtin.glb"));
  ASSERT_EQ(r.exitCode, 0) << r.err;
  const MorphableModel back = importGltf(dir / "builtin.glb");
  EXPECT_EQ(back.expressionNames, builtin.expressionNames);
  EXPECT_EQ(back.triangles, builtin.triangles);
  EXPECT_EQ(back.texture, builtin.texture) << "the PNG in the .glb is the texture";
  ASSERT_EQ(back.vertexCount(), builtin.vertexCount());
  double worst = 0;
  for (int k = -1; k < builtin.expressionCount(); ++k) {
    Eigen::VectorXf e = Eigen::VectorXf::Zero(builtin.expressionCount());
    if (k >= 0) e[k] = 1;
    const Eigen::VectorXf want = builtin.evaluate(Eigen::VectorXf::Zero(builtin.identityCount()), e);
    const Eigen::VectorXf got = back.evaluate(Eigen::VectorXf(), e);
    worst = std::max(worst, double((want - got).cwiseAbs().maxCoeff()));
  }
  // The .glb holds metres as floats: 1e-4 mm is a tenth of a micrometre.
  EXPECT_LT(worst, 1e-4) << "mm, the worst vertex over the neutral face and every expression mode";
  for (size_t i = 0; i < builtin.uvs.size(); ++i) ASSERT_NEAR(back.uvs[i], builtin.uvs[i], 1e-6) << i;
  EXPECT_EQ(back.gloss, builtin.gloss) << "the gloss map rides in _GLOSS";
  ASSERT_FALSE(builtin.gloss.empty());
}

// Bad files: one line naming the file and what is wrong, exit 1, nothing written.
void expectOneLine(const std::string& args, const std::string& culprit, const std::string& what, const std::string& output) {
  const test::CommandResult r = test::posetalk(args);
  EXPECT_EQ(r.exitCode, 1) << args << "\n" << r.err;
  const std::vector<std::string> lines = r.errLines();
  ASSERT_EQ(lines.size(), 1u) << args << "\n" << r.err;
  EXPECT_NE(lines[0].find(culprit), std::string::npos) << lines[0] << "\nexpected to name: " << culprit;
  EXPECT_NE(lines[0].find(what), std::string::npos) << lines[0] << "\nexpected to say: " << what;
  EXPECT_FALSE(fs::exists(output)) << output;
  for (const auto& e : fs::directory_iterator(fs::path(output).parent_path())) {
    EXPECT_EQ(e.path().filename().string().find(".tmp"), std::string::npos) << "left: " << e.path();
  }
}

// The test avatar with the texture `png`, changed by `change`, as a .glb at `path`.
std::string writeChangedAvatar(const std::string& path, const std::vector<unsigned char>& png,
                               const std::function<void(tinygltf::Model&)>& change) {
  AvatarWriter w(makeAvatar(arkitShapes()));
  w.embedTexture(png);
  change(w.m);
  w.writeGlb(path);
  return path;
}

TEST(Avatar, BadFilesAreOneLineAndWriteNothing) {
  ScratchDir dir;
  fs::create_directories(dir / "out");
  const std::string out = dir / "out/head.ptm";
  const std::vector<unsigned char> png = solidPng(dir / "skin.png", 30, 170, 60);
  auto import = [&](const std::string& file, const std::string& more = "") {
    return "model import --gltf " + quote(file) + more + " -o " + quote(out);
  };
  auto write = [&](const std::string& name, const std::function<void(tinygltf::Model&)>& change) {
    return writeChangedAvatar(dir / name, png, change);
  };

  const std::string good = write("good.glb", [](tinygltf::Model&) {});
  const std::string none = write("nomesh.glb", [](tinygltf::Model& m) { m.meshes.clear(); m.nodes[1].mesh = -1; });
  expectOneLine(import(none), none, "has no mesh", out);
  const std::string plain = write("plain.glb", [](tinygltf::Model& m) {
    m.meshes[0].primitives[0].targets.clear();
    m.meshes[0].weights.clear();
  });
  expectOneLine(import(plain), plain, "no morph targets", out);
  const std::string skinned = write("skinned.glb", [](tinygltf::Model& m) {
    m.meshes[0].primitives[0].targets.clear();
    m.meshes[0].weights.clear();
    tinygltf::Skin skin;
    skin.joints = {0};
    m.skins.push_back(skin);
    m.nodes[1].skin = 0;
  });
  expectOneLine(import(skinned), skinned, "skinned rig without morph targets", out);
  const std::string draco = write("draco.glb", [](tinygltf::Model& m) {
    m.extensionsUsed = {"KHR_draco_mesh_compression"};
    m.extensionsRequired = {"KHR_draco_mesh_compression"};
  });
  expectOneLine(import(draco), draco, "requires the glTF extension KHR_draco_mesh_compression", out);
  const std::string bytes = test::readFile(good);
  std::ofstream(dir / "cut.glb", std::ios::binary) << bytes.substr(0, bytes.size() / 2);
  expectOneLine(import(dir / "cut.glb"), dir / "cut.glb", "truncated", out);
  std::ofstream(dir / "notglb.glb") << "{\"asset\": {\"version\": \"2.0\"}}";
  expectOneLine(import(dir / "notglb.glb"), dir / "notglb.glb", "not a glTF binary", out);
  std::ofstream(dir / "notgltf.gltf") << "PTMODEL";
  expectOneLine(import(dir / "notgltf.gltf"), dir / "notgltf.gltf", "not a glTF file: neither a glTF binary nor glTF JSON", out);
  // Morph target counts that do not match the mesh: its default weights,
  // its names, a target's length.
  const std::string weights = write("weights.glb", [](tinygltf::Model& m) { m.meshes[0].weights.push_back(0); });
  expectOneLine(import(weights), weights, "8 default weights for 7 morph targets", out);
  const std::string names = write("names.glb", [](tinygltf::Model& m) {
    tinygltf::Value::Array list;
    for (const char* n : {"jawOpen", "mouthClose"}) list.emplace_back(std::string(n));
    tinygltf::Value::Object extras;
    extras["targetNames"] = tinygltf::Value(list);
    m.meshes[0].extras = tinygltf::Value(extras);
  });
  expectOneLine(import(names), names, "names 2 morph targets", out);
  const std::string shortTarget = write("short.glb", [](tinygltf::Model& m) {
    m.accessors[size_t(m.meshes[0].primitives[0].targets[2].at("POSITION"))].count -= 5;
  });
  expectOneLine(import(shortTarget), shortTarget, "morph target 2", out);
  // posetalk's own gloss map attribute, of the wrong shape.
  const std::string gloss = write("gloss.glb", [](tinygltf::Model& m) {
    auto& attributes = m.meshes[0].primitives[0].attributes;
    attributes["_GLOSS"] = attributes.at("TEXCOORD_0");
  });
  expectOneLine(import(gloss), gloss, "_GLOSS has 2 components per element, expected 1", out);
  // Hostile sizes: a count whose byte size wraps around 2^64, a buffer view
  // past its buffer (tinygltf would decode an image from it unchecked), an
  // accessor of zeros with no buffer view and an absurd count.
  const std::string wraps = write("wraps.glb", [](tinygltf::Model& m) {
    m.accessors[size_t(m.meshes[0].primitives[0].attributes.at("POSITION"))].count = 6148914691236517206u;
  });
  expectOneLine(import(wraps), wraps, "6148914691236517206 elements, more than posetalk reads", out);
  const std::string longView = write("longview.glb", [](tinygltf::Model& m) { m.bufferViews.back().byteLength += 4096; });
  expectOneLine(import(longView), longView, "buffer view 10 runs past the end of its buffer", out);  // the image's
  const std::string zeros = write("zeros.glb", [](tinygltf::Model& m) {
    tinygltf::Accessor& a = m.accessors[size_t(m.meshes[0].primitives[0].attributes.at("POSITION"))];
    a.bufferView = -1;
    a.count = size_t(1) << 40;
  });
  expectOneLine(import(zeros), zeros, "1099511627776 elements, more than posetalk reads", out);
  // Maps: NaN (Python's json.dump writes it), a name that is not ARKit's, a
  // target the file does not have.
  std::ofstream(dir / "nan.json") << R"({"Fatten": {"jawOpen": NaN}})";
  expectOneLine(import(good, " --blendshape-map " + quote(dir / "nan.json")), dir / "nan.json", "NaN", out);
  std::ofstream(dir / "unknown.json") << R"({"Fatten": "jawWobble"})";
  expectOneLine(import(good, " --blendshape-map " + quote(dir / "unknown.json")), dir / "unknown.json",
                "\"jawWobble\", which is not an ARKit blendshape name", out);
  std::ofstream(dir / "missing.json") << R"({"Smile": "mouthSmileLeft"})";
  expectOneLine(import(good, " --blendshape-map " + quote(dir / "missing.json")), dir / "missing.json",
                "\"Smile\" names no morph target", out);
  // --model straight from the bad file, in synth: the same line, no video.
  expectOneLine("synth --text Hi --width 32 --height 32 --model " + quote(dir / "cut.glb") + " -o " + quote(dir / "out/v.mp4"),
                dir / "cut.glb", "truncated", dir / "out/v.mp4");
}

// Files that cost little to write and would cost the importer much (issue 16
// items 2 and 5; fuzz/corpus/gltf/regression-* are more): a .gltf naming a
// folder or a FIFO as its buffer (tinygltf's own reader took a folder on ext4
// for 2^63 bytes, std::bad_alloc, and waited for a FIFO's writer forever),
// zeros declared with no buffer view (a 240-byte file took 1.4 GB and 13 s),
// one mesh shown by thousands of nodes. Each is one line within 10 s.
TEST(Avatar, CheapFilesThatWouldCostMuchAreOneLine) {
  ScratchDir dir;
  fs::create_directories(dir / "out");
  const std::string out = dir / "out/head.ptm";
  const std::vector<unsigned char> png = solidPng(dir / "skin.png", 30, 170, 60);
  auto expectRefused = [&](const std::string& file, const std::string& what) {
    const test::CommandResult r = test::run(test::timeoutPrefix(10) + quote(POSETALK_BIN) + " model import --gltf " + quote(file) + " -o " + quote(out));
    EXPECT_EQ(r.exitCode, 1) << file << " (124: timed out)\n" << r.err;
    const std::vector<std::string> lines = r.errLines();
    ASSERT_EQ(lines.size(), 1u) << file << "\n" << r.err;
    EXPECT_NE(lines[0].find(file), std::string::npos) << lines[0];
    EXPECT_NE(lines[0].find(what), std::string::npos) << lines[0] << "\nexpected to say: " << what;
    EXPECT_FALSE(fs::exists(out));
  };
  // The .gltf's buffer, head.bin, replaced by a folder, then by a FIFO.
  for (const char* kind : {"folder", "fifo"}) {
    const fs::path d = dir / kind;
    fs::create_directories(d);
    fs::copy_file(dir / "skin.png", d / "skin.png");
    AvatarWriter w(makeAvatar(arkitShapes()));
    w.textureBeside("skin.png");
    w.writeGltf(d / "head.gltf");
    fs::remove(d / "head.bin");
    if (std::string(kind) == "folder") {
      fs::create_directories(d / "head.bin");
      expectRefused(d / "head.gltf", "head.bin: is a folder");
    } else {
      ASSERT_EQ(mkfifo((d / "head.bin").c_str(), 0600), 0);
      expectRefused(d / "head.gltf", "head.bin: is a FIFO");
    }
  }
  auto write = [&](const std::string& name, const std::function<void(tinygltf::Model&)>& change) {
    return writeChangedAvatar(dir / name, png, change);
  };
  // 2 million vertices of zeros: more than the file's buffers have bytes.
  const std::string zeros = write("zeros.glb", [](tinygltf::Model& m) {
    tinygltf::Accessor& a = m.accessors[size_t(m.meshes[0].primitives[0].attributes.at("POSITION"))];
    a.bufferView = -1, a.count = 2'000'000, a.minValues.clear(), a.maxValues.clear();
  });
  expectRefused(zeros, "declares 2000000 elements and no buffer view");
  // The head's 551 vertices and 7 targets shown by 8,000 nodes (root and
  // head as before, the rest beside them): 92 million values of modes from
  // a few hundred kB.
  const std::string crowd = write("crowd.glb", [](tinygltf::Model& m) {
    tinygltf::Node n;
    n.mesh = 0;
    m.nodes.resize(8000, n);
    m.scenes[0].nodes = {0};
    for (int i = 2; i < 8000; ++i) m.scenes[0].nodes.push_back(i);
  });
  expectRefused(crowd, "its morph targets move more than 67108864 values");
}

}  // namespace
}  // namespace posetalk
