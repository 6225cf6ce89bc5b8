// Exports (issue 15): `posetalk export` and `synth --export` as users run
// them, read back by other code than the writer's: the .glb with tinygltf
// and judged by the Khronos glTF-Validator, the Live Link CSV as text, the
// OBJ sequence by counting and reading it. The expected vertices come from
// posetalk's own evaluation (MorphableModel::evaluate and poseToTransform),
// converted to metres and glTF's axes here, not by the exporter's code.
#include <gtest/gtest.h>
#include <tiny_gltf.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <random>
#include <sstream>

#include "src/core/npy.h"
#include "src/data/pose_csv.h"
#include "src/data/tracker_import.h"
#include "src/face/ict_importer.h"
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

constexpr double kFps = 30;

// A take as predict writes one: poses.csv and coeffs.npy, the identity the
// same in every row (as synth's), the expression and the pose moving.
struct Take {
  std::vector<HeadPose> poses;
  std::vector<float> coeffs;  // frames x (identity + expression)
};

Take makeTake(const MorphableModel& model, const std::string& dir, int frames, unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<float> gauss(0, 0.4f);
  std::uniform_real_distribution<float> unit(0, 1);
  Take t;
  const int ni = model.identityCount(), ne = model.expressionCount();
  std::vector<float> identity(static_cast<size_t>(ni));
  for (float& v : identity) v = gauss(rng);
  for (int i = 0; i < frames; ++i) {
    HeadPose p;
    // Large enough turns that an axis or sign mistake moves vertices by centimetres.
    p.pitch = 0.3f * std::sin(0.3f * float(i)), p.yaw = 0.6f * std::cos(0.2f * float(i)), p.roll = -0.25f + 0.02f * float(i);
    p.tx = 20 - 3.0f * float(i), p.ty = -15 + 2.0f * float(i), p.tz = 600 + 5.0f * float(i);
    t.poses.push_back(p);
    t.coeffs.insert(t.coeffs.end(), identity.begin(), identity.end());
    for (int k = 0; k < ne; ++k) t.coeffs.push_back(0.8f * unit(rng));
  }
  fs::create_directories(dir);
  writePoseCsv(dir + "/poses.csv", t.poses, kFps);
  writeNpy(dir + "/coeffs.npy", t.coeffs.data(), {size_t(frames), size_t(ni + ne)});
  // What export reads back: the CSV keeps 4-6 decimals.
  t.poses = readPoseCsv(dir + "/poses.csv").poses;
  return t;
}

// posetalk's own vertices of frame i in the scene frame the exports use
// (docs/exports.md): camera (OpenCV axes, mm) -> x right, y up, z towards
// the viewer, metres.
std::vector<Eigen::Vector3d> expectedVertices(const MorphableModel& model, const Take& t, int i) {
  const int ni = model.identityCount(), ne = model.expressionCount();
  const float* row = &t.coeffs[size_t(i) * size_t(ni + ne)];
  const Eigen::VectorXf v = model.evaluate(Eigen::Map<const Eigen::VectorXf>(row, ni), Eigen::Map<const Eigen::VectorXf>(row + ni, ne));
  const Eigen::Affine3f toCamera = poseToTransform(t.poses[size_t(i)]);
  std::vector<Eigen::Vector3d> out;
  for (int k = 0; k < model.vertexCount(); ++k) {
    const Eigen::Vector3f c = toCamera * Eigen::Vector3f(v[3 * k], v[3 * k + 1], v[3 * k + 2]);
    out.emplace_back(0.001 * c.x(), -0.001 * c.y(), -0.001 * c.z());
  }
  return out;
}

// An accessor's floats, as any glTF reader must see them: no buffer view
// means zeros, a sparse accessor replaces the listed elements.
std::vector<float> readFloats(const tinygltf::Model& m, int index) {
  const tinygltf::Accessor& a = m.accessors.at(size_t(index));
  EXPECT_EQ(a.componentType, TINYGLTF_COMPONENT_TYPE_FLOAT);
  const size_t n = size_t(tinygltf::GetNumComponentsInType(uint32_t(a.type)));
  std::vector<float> out(a.count * n, 0.0f);
  if (a.bufferView >= 0) {
    const tinygltf::BufferView& v = m.bufferViews.at(size_t(a.bufferView));
    const size_t stride = v.byteStride ? v.byteStride : n * sizeof(float);
    const unsigned char* base = m.buffers.at(size_t(v.buffer)).data.data() + v.byteOffset + a.byteOffset;
    for (size_t e = 0; e < a.count; ++e) std::memcpy(&out[e * n], base + e * stride, n * sizeof(float));
  }
  if (a.sparse.isSparse) {
    const tinygltf::BufferView& iv = m.bufferViews.at(size_t(a.sparse.indices.bufferView));
    const tinygltf::BufferView& vv = m.bufferViews.at(size_t(a.sparse.values.bufferView));
    const unsigned char* ib = m.buffers.at(size_t(iv.buffer)).data.data() + iv.byteOffset + size_t(a.sparse.indices.byteOffset);
    const unsigned char* vb = m.buffers.at(size_t(vv.buffer)).data.data() + vv.byteOffset + size_t(a.sparse.values.byteOffset);
    for (int s = 0; s < a.sparse.count; ++s) {
      uint32_t e = 0;
      switch (a.sparse.indices.componentType) {
        case TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE: e = ib[s]; break;
        case TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT: { uint16_t x; std::memcpy(&x, ib + 2 * s, 2); e = x; break; }
        default: std::memcpy(&e, ib + 4 * size_t(s), 4);
      }
      std::memcpy(&out.at(e * n), vb + size_t(s) * n * sizeof(float), n * sizeof(float));
    }
  }
  return out;
}

tinygltf::Model loadGlb(const std::string& path) {
  tinygltf::TinyGLTF loader;
  tinygltf::Model m;
  std::string err, warn;
  EXPECT_TRUE(loader.LoadBinaryFromFile(&m, &err, &warn, path)) << err;
  EXPECT_TRUE(err.empty()) << err;
  return m;
}

// The Khronos glTF-Validator on the file (scripts/validate-gltf.js; npm's
// gltf-validator, which install-deps.sh installs): 0 errors, 0 warnings.
void expectValid(const std::string& glb) {
  const test::CommandResult r = test::run("node " + quote(POSETALK_SOURCE_DIR "/scripts/validate-gltf.js") + " " + quote(glb));
  EXPECT_EQ(r.exitCode, 0) << r.out << r.err;
  EXPECT_NE(r.out.find(": 0 errors, 0 warnings"), std::string::npos) << r.out << r.err;
}

// Frame i of the .glb as a viewer shows it: base + sum of weights x targets,
// then the head node's rotation and translation, keys read from the animation.
struct GlbAnimation {
  std::vector<float> times, weights, rotations, translations;
};
GlbAnimation animationOf(const tinygltf::Model& m) {
  GlbAnimation a;
  EXPECT_EQ(m.animations.size(), 1u);
  for (const tinygltf::AnimationChannel& c : m.animations.at(0).channels) {
    EXPECT_EQ(c.target_node, 0);
    const tinygltf::AnimationSampler& s = m.animations[0].samplers.at(size_t(c.sampler));
    EXPECT_EQ(s.interpolation, "LINEAR");
    const std::vector<float> times = readFloats(m, s.input);
    if (a.times.empty()) a.times = times;
    EXPECT_EQ(times, a.times) << "every channel keys the same frames";
    (c.target_path == "weights" ? a.weights : c.target_path == "rotation" ? a.rotations : a.translations) = readFloats(m, s.output);
  }
  return a;
}

std::vector<Eigen::Vector3d> glbVertices(const tinygltf::Model& m, const GlbAnimation& a, int i) {
  const tinygltf::Primitive& p = m.meshes.at(0).primitives.at(0);
  std::vector<float> pos = readFloats(m, p.attributes.at("POSITION"));
  const size_t targets = p.targets.size();
  for (size_t k = 0; k < targets; ++k) {
    const float w = a.weights.at(size_t(i) * targets + k);
    const std::vector<float> d = readFloats(m, p.targets[k].at("POSITION"));
    for (size_t j = 0; j < pos.size(); ++j) pos[j] += w * d[j];
  }
  const Eigen::Quaterniond q(a.rotations.at(4 * size_t(i) + 3), a.rotations[4 * size_t(i)], a.rotations[4 * size_t(i) + 1],
                             a.rotations[4 * size_t(i) + 2]);
  const Eigen::Vector3d t(a.translations.at(3 * size_t(i)), a.translations[3 * size_t(i) + 1], a.translations[3 * size_t(i) + 2]);
  std::vector<Eigen::Vector3d> out;
  for (size_t v = 0; v < pos.size() / 3; ++v) out.push_back(q.normalized() * Eigen::Vector3d(pos[3 * v], pos[3 * v + 1], pos[3 * v + 2]) + t);
  return out;
}

double maxDistance(const std::vector<Eigen::Vector3d>& a, const std::vector<Eigen::Vector3d>& b) {
  EXPECT_EQ(a.size(), b.size());
  double worst = 0;
  for (size_t v = 0; v < std::min(a.size(), b.size()); ++v) worst = std::max(worst, (a[v] - b[v]).norm());
  return worst;
}

std::vector<std::string> targetNames(const tinygltf::Model& m) {
  std::vector<std::string> names;
  const tinygltf::Value& extras = m.meshes.at(0).extras;
  if (!extras.Has("targetNames")) return names;
  const tinygltf::Value& list = extras.Get("targetNames");
  for (size_t k = 0; k < list.ArrayLen(); ++k) names.push_back(list.Get(int(k)).Get<std::string>());
  return names;
}

// The CSV as columns by name, one float per frame.
std::map<std::string, std::vector<float>> readLiveLink(const std::string& path, std::vector<std::string>& header,
                                                       std::vector<std::string>& timecodes) {
  std::ifstream f(path);
  std::string line;
  std::getline(f, line);
  std::stringstream h(line);
  header.clear();
  for (std::string cell; std::getline(h, cell, ',');) header.push_back(cell);
  std::map<std::string, std::vector<float>> columns;
  while (std::getline(f, line)) {
    std::stringstream row(line);
    std::string cell;
    for (size_t c = 0; std::getline(row, cell, ','); ++c) {
      if (c == 0) timecodes.push_back(cell);
      else columns[header.at(c)].push_back(std::stof(cell));
    }
  }
  return columns;
}

int indexOf(const MorphableModel& m, const std::string& name) {
  const auto it = std::find(m.expressionNames.begin(), m.expressionNames.end(), name);
  return it == m.expressionNames.end() ? -1 : int(it - m.expressionNames.begin());
}

float coefficient(const MorphableModel& m, const Take& t, int frame, const std::string& mode) {
  const int k = indexOf(m, mode);
  EXPECT_GE(k, 0) << mode;
  return t.coeffs[size_t(frame) * size_t(m.identityCount() + m.expressionCount()) + size_t(m.identityCount() + k)];
}

const char* kArkitOrder[] = {
    "EyeBlinkLeft", "EyeLookDownLeft", "EyeLookInLeft", "EyeLookOutLeft", "EyeLookUpLeft", "EyeSquintLeft",
    "EyeWideLeft", "EyeBlinkRight", "EyeLookDownRight", "EyeLookInRight", "EyeLookOutRight", "EyeLookUpRight",
    "EyeSquintRight", "EyeWideRight", "JawForward", "JawRight", "JawLeft", "JawOpen", "MouthClose", "MouthFunnel",
    "MouthPucker", "MouthRight", "MouthLeft", "MouthSmileLeft", "MouthSmileRight", "MouthFrownLeft",
    "MouthFrownRight", "MouthDimpleLeft", "MouthDimpleRight", "MouthStretchLeft", "MouthStretchRight",
    "MouthRollLower", "MouthRollUpper", "MouthShrugLower", "MouthShrugUpper", "MouthPressLeft", "MouthPressRight",
    "MouthLowerDownLeft", "MouthLowerDownRight", "MouthUpperUpLeft", "MouthUpperUpRight", "BrowDownLeft",
    "BrowDownRight", "BrowInnerUp", "BrowOuterUpLeft", "BrowOuterUpRight", "CheekPuff", "CheekSquintLeft",
    "CheekSquintRight", "NoseSneerLeft", "NoseSneerRight", "TongueOut", "HeadYaw", "HeadPitch", "HeadRoll",
    "LeftEyeYaw", "LeftEyePitch", "LeftEyeRoll", "RightEyeYaw", "RightEyePitch", "RightEyeRoll"};

void expectLiveLinkLayout(const std::vector<std::string>& header, const std::map<std::string, std::vector<float>>& columns,
                          size_t frames) {
  ASSERT_EQ(header.size(), 2 + std::size(kArkitOrder));
  EXPECT_EQ(header[0], "Timecode");
  EXPECT_EQ(header[1], "BlendShapeCount");
  for (size_t c = 0; c < std::size(kArkitOrder); ++c) EXPECT_EQ(header[c + 2], kArkitOrder[c]) << c;
  for (const auto& [name, values] : columns) EXPECT_EQ(values.size(), frames) << name;
  for (float n : columns.at("BlendShapeCount")) EXPECT_EQ(n, 61.0f);
}

TEST(Export, BuiltinHeadGlbCsvAndObjMatchPosetalksOwnFrames) {
  ScratchDir dir;
  const MorphableModel model = loadModelNamed("builtin");
  const int frames = 12;
  const Take take = makeTake(model, dir / "take", frames, 1);
  const test::CommandResult r = test::posetalk("export --motion " + quote(dir / "take") + " -o " + quote(dir / "take.glb") +
                                               " -o " + quote(dir / "take.csv") + " -o " + quote(dir / "obj/frame.####.obj"));
  ASSERT_EQ(r.exitCode, 0) << r.err;
  expectValid(dir / "take.glb");

  const tinygltf::Model glb = loadGlb(dir / "take.glb");
  ASSERT_EQ(glb.meshes.size(), 1u);
  const tinygltf::Primitive& prim = glb.meshes[0].primitives.at(0);
  EXPECT_EQ(prim.targets.size(), size_t(model.expressionCount()));
  EXPECT_EQ(targetNames(glb), model.expressionNames);
  EXPECT_EQ(glb.images.size(), 1u) << "the built-in head's texture";
  EXPECT_EQ(glb.materials.at(0).pbrMetallicRoughness.baseColorTexture.index, 0);
  const GlbAnimation anim = animationOf(glb);
  ASSERT_EQ(anim.times.size(), size_t(frames)) << "one key per frame";
  for (int i = 0; i < frames; ++i) EXPECT_NEAR(anim.times[size_t(i)], i / kFps, 1e-6);
  EXPECT_NEAR(anim.times.back(), frames / kFps, 1.0 / kFps) << "the video's duration within one frame";
  for (int i = 0; i < frames; ++i) {
    const double d = maxDistance(glbVertices(glb, anim, i), expectedVertices(model, take, i));
    EXPECT_LT(d, 1e-4) << "frame " << i + 1 << ": metres";
  }

  std::vector<std::string> header, timecodes;
  const auto csv = readLiveLink(dir / "take.csv", header, timecodes);
  expectLiveLinkLayout(header, csv, size_t(frames));
  EXPECT_EQ(timecodes.at(0), "00:00:00:00.000");
  EXPECT_EQ(timecodes.at(11), "00:00:00:11.000");
  for (int i = 0; i < frames; ++i) {
    // As ARKit spells them, an unsided mode drives both sides, mouthRollIn both lips.
    EXPECT_EQ(csv.at("JawOpen")[size_t(i)], coefficient(model, take, i, "jawOpen"));
    EXPECT_EQ(csv.at("EyeBlinkLeft")[size_t(i)], coefficient(model, take, i, "eyeBlink_L"));
    EXPECT_EQ(csv.at("EyeBlinkRight")[size_t(i)], coefficient(model, take, i, "eyeBlink_R"));
    EXPECT_EQ(csv.at("MouthSmileRight")[size_t(i)], coefficient(model, take, i, "mouthSmile_R"));
    EXPECT_EQ(csv.at("BrowDownLeft")[size_t(i)], coefficient(model, take, i, "browDown"));
    EXPECT_EQ(csv.at("BrowDownRight")[size_t(i)], coefficient(model, take, i, "browDown"));
    EXPECT_EQ(csv.at("BrowInnerUp")[size_t(i)], coefficient(model, take, i, "browInnerUp"));
    EXPECT_EQ(csv.at("MouthRollLower")[size_t(i)], coefficient(model, take, i, "mouthRollIn"));
    EXPECT_EQ(csv.at("MouthRollUpper")[size_t(i)], coefficient(model, take, i, "mouthRollIn"));
    EXPECT_EQ(csv.at("TongueOut")[size_t(i)], 0.0f) << "the built-in head has no tongue mode";
    EXPECT_EQ(csv.at("EyeLookUpLeft")[size_t(i)], 0.0f);
    EXPECT_EQ(csv.at("HeadYaw")[size_t(i)], -take.poses[size_t(i)].yaw);
    EXPECT_EQ(csv.at("HeadPitch")[size_t(i)], take.poses[size_t(i)].pitch);
    EXPECT_EQ(csv.at("HeadRoll")[size_t(i)], -take.poses[size_t(i)].roll);
  }

  // One OBJ per frame, each frame's posed head.
  size_t objs = 0;
  for (const auto& e : fs::directory_iterator(dir / "obj")) objs += e.path().extension() == ".obj";
  EXPECT_EQ(objs, size_t(frames));
  for (int i : {0, frames - 1}) {
    char name[32];
    std::snprintf(name, sizeof name, "obj/frame.%04d.obj", i + 1);
    std::ifstream f(dir / name);
    std::vector<Eigen::Vector3d> vertices;
    for (std::string line; std::getline(f, line);) {
      if (line.rfind("v ", 0) != 0) continue;
      std::istringstream s(line.substr(2));
      Eigen::Vector3d v;
      s >> v.x() >> v.y() >> v.z();
      vertices.push_back(v);
    }
    EXPECT_LT(maxDistance(vertices, expectedVertices(model, take, i)), 1e-5) << name;
  }
}

// A binary little-endian PLY's vertex positions (x y z, the first three
// float properties) and its face count, read by this test, not the writer.
std::vector<Eigen::Vector3d> readPly(const std::string& path, size_t& faces, bool& texcoords) {
  const std::string b = test::readFile(path);
  const size_t end = b.find("end_header\n");
  EXPECT_NE(end, std::string::npos) << path;
  std::istringstream header(b.substr(0, end));
  size_t vertices = 0, properties = 0;
  texcoords = false;
  bool inVertex = false;
  for (std::string line; std::getline(header, line);) {
    std::istringstream w(line);
    std::string word, kind;
    w >> word;
    if (word == "format") {
      EXPECT_EQ(line, "format binary_little_endian 1.0");
    }
    if (word == "element") {
      w >> kind;
      inVertex = kind == "vertex";
      (inVertex ? vertices : faces) = 0;
      w >> (inVertex ? vertices : faces);
    }
    if (word == "property" && inVertex) {
      std::string type, name;
      w >> type >> name;
      EXPECT_EQ(type, "float");
      texcoords |= name == "s";
      ++properties;
    }
  }
  std::vector<Eigen::Vector3d> out;
  const char* p = b.data() + end + 11;
  for (size_t v = 0; v < vertices; ++v) {
    float xyz[3];
    std::memcpy(xyz, p + v * properties * 4, 12);
    out.emplace_back(xyz[0], xyz[1], xyz[2]);
  }
  const size_t faceBytes = b.size() - (end + 11) - vertices * properties * 4;
  EXPECT_EQ(faceBytes, faces * 13) << "each face: a count byte and three uint32 indices";
  return out;
}

TEST(Export, OpenFaceCsvDeep3dVectorsAndPlyRoundTripThroughTheImporters) {
  ScratchDir dir;
  const MorphableModel model = loadModelNamed("builtin");
  const int frames = 9, ni = model.identityCount(), ne = model.expressionCount();
  const Take take = makeTake(model, dir / "take", frames, 4);
  const test::CommandResult r =
      test::posetalk("export --motion " + quote(dir / "take") + " -o " + quote(dir / "t.openface.csv") + " -o " +
                     quote(dir / "t.npy") + " -o " + quote(dir / "ply/frame.####.ply"));
  ASSERT_EQ(r.exitCode, 0) << r.err;

  // OpenFace's CSV through the reader `dataset import --openface` uses.
  const std::string header = test::readFile(dir / "t.openface.csv").substr(0, 60);
  EXPECT_EQ(header.rfind("frame, face_id, timestamp, confidence, success, ", 0), 0u) << "OpenFace's own header: " << header;
  const PoseSequence poses = readPoseCsv(dir / "t.openface.csv");
  ASSERT_EQ(poses.poses.size(), size_t(frames));
  for (int i = 0; i < frames; ++i) {
    const HeadPose &a = poses.poses[size_t(i)], &b = take.poses[size_t(i)];
    EXPECT_NEAR(a.tx, b.tx, 1e-4);
    EXPECT_NEAR(a.ty, b.ty, 1e-4);
    EXPECT_NEAR(a.tz, b.tz, 1e-4);
    EXPECT_NEAR(a.pitch, b.pitch, 1e-6);
    EXPECT_NEAR(a.yaw, b.yaw, 1e-6);
    EXPECT_NEAR(a.roll, b.roll, 1e-6);
    EXPECT_EQ(poses.frames[size_t(i)], i + 1);
    EXPECT_TRUE(poses.success[size_t(i)]);
    EXPECT_NEAR(poses.timestamps[size_t(i)], i / kFps, 1e-6);
  }

  // The 257-vectors through the reader `dataset import --coeffs` uses: id
  // 0:80 and exp 80:144 are the take's (the model's modes first, then 0).
  const FaceCoefficients c = readDeep3dCoefficients(dir / "t.npy");
  ASSERT_EQ(c.values.rows(), size_t(frames));
  ASSERT_EQ(c.values.cols(), 144u);
  for (int i = 0; i < frames; ++i) {
    const float* row = &c.values.data[size_t(i) * 144];
    // (The take's one identity is the mean of its rows': equal within rounding.)
    for (int k = 0; k < 80; ++k) EXPECT_FLOAT_EQ(row[k], k < ni ? take.coeffs[size_t(i) * size_t(ni + ne) + size_t(k)] : 0.0f) << i << " id " << k;
    for (int k = 0; k < 64; ++k) EXPECT_EQ(row[80 + k], k < ne ? coefficient(model, take, i, model.expressionNames[size_t(k)]) : 0.0f) << i << " exp " << k;
  }
  // angle and trans in Deep3DFaceRecon's own terms: world = Rz Ry Rx * shape
  // + trans in units of 100 mm, the camera at z = 10 looking down -z; so the
  // scene (camera at the origin, metres) is 0.1 * (world - (0, 0, 10)).
  const NpyArray raw = readNpy(dir / "t.npy");
  for (int i : {0, frames - 1}) {
    const float* v = &raw.data[size_t(i) * 257];
    const Eigen::Matrix3d rot = (Eigen::AngleAxisd(v[226], Eigen::Vector3d::UnitZ()) * Eigen::AngleAxisd(v[225], Eigen::Vector3d::UnitY()) *
                                 Eigen::AngleAxisd(v[224], Eigen::Vector3d::UnitX())).toRotationMatrix();
    const Eigen::Vector3d trans(v[254], v[255], v[256]);
    const float* row = &take.coeffs[size_t(i) * size_t(ni + ne)];
    const Eigen::VectorXf shape = model.evaluate(Eigen::Map<const Eigen::VectorXf>(row, ni), Eigen::Map<const Eigen::VectorXf>(row + ni, ne));
    std::vector<Eigen::Vector3d> deep3d;
    for (int k = 0; k < model.vertexCount(); ++k) {
      const Eigen::Vector3d world = rot * (0.01 * shape.segment<3>(3 * k).cast<double>()) + trans;
      deep3d.push_back(0.1 * (world - Eigen::Vector3d(0, 0, 10)));
    }
    EXPECT_LT(maxDistance(deep3d, expectedVertices(model, take, i)), 1e-5) << "frame " << i + 1 << ": metres";
  }

  // One binary PLY per frame, each the posed head.
  size_t plys = 0;
  for (const auto& e : fs::directory_iterator(dir / "ply")) plys += e.path().extension() == ".ply";
  EXPECT_EQ(plys, size_t(frames));
  for (int i : {0, frames - 1}) {
    char name[32];
    std::snprintf(name, sizeof name, "ply/frame.%04d.ply", i + 1);
    size_t faces = 0;
    bool st = false;
    EXPECT_LT(maxDistance(readPly(dir / name, faces, st), expectedVertices(model, take, i)), 1e-6) << name;
    EXPECT_EQ(faces, size_t(model.triangleCount()));
    EXPECT_TRUE(st) << "texture coordinates";
  }

  // A model whose modes do not fit the 257-vector: one line, nothing written.
  MorphableModel big = model;
  big.identityBasis = Eigen::MatrixXf::Zero(big.mean.size(), 81);
  big.identityNames.assign(81, "id");
  saveModel(big, dir / "big.ptm");
  fs::create_directories(dir / "out");
  const test::CommandResult bad = test::posetalk("export --motion " + quote(dir / "take/poses.csv") + " --model " + quote(dir / "big.ptm") +
                                                 " -o " + quote(dir / "out/t.npy") + " -o " + quote(dir / "out/t.openface.csv"));
  EXPECT_EQ(bad.exitCode, 1);
  ASSERT_EQ(bad.errLines().size(), 1u) << bad.err;
  EXPECT_NE(bad.err.find("-o " + dir / "out/t.npy" + ": model " + big.name + ": its 81 identity and " + std::to_string(ne) +
                         " expression modes do not fit Deep3DFaceRecon's 257-vector"),
            std::string::npos) << bad.err;
  EXPECT_TRUE(fs::is_empty(dir / "out")) << "neither file";
}

TEST(Export, IctFaceKitHeadExportsAll53Modes) {
  // Skipped only where the shared folder is not promised (test_support.h).
  POSETALK_NEED_ICT_FACEKIT(folder, POSETALK_SOURCE_DIR);
  ScratchDir dir;
  const MorphableModel model = importIctFaceKit(folder);
  saveModel(model, dir / "ict.ptm");
  ASSERT_EQ(model.expressionCount(), 53);
  const int frames = 5;
  const Take take = makeTake(model, dir / "take", frames, 2);
  const test::CommandResult r = test::posetalk("export --model " + quote(dir / "ict.ptm") + " --motion " + quote(dir / "take") +
                                               " -o " + quote(dir / "ict.glb") + " -o " + quote(dir / "ict.csv"));
  ASSERT_EQ(r.exitCode, 0) << r.err;
  expectValid(dir / "ict.glb");
  const tinygltf::Model glb = loadGlb(dir / "ict.glb");
  EXPECT_EQ(glb.meshes.at(0).primitives.at(0).targets.size(), 53u);
  EXPECT_EQ(targetNames(glb), model.expressionNames);
  const GlbAnimation anim = animationOf(glb);
  ASSERT_EQ(anim.times.size(), size_t(frames));
  EXPECT_EQ(anim.weights.size(), size_t(frames) * 53);
  for (int i : {0, frames - 1}) EXPECT_LT(maxDistance(glbVertices(glb, anim, i), expectedVertices(model, take, i)), 1e-4) << i;

  std::vector<std::string> header, timecodes;
  const auto csv = readLiveLink(dir / "ict.csv", header, timecodes);
  expectLiveLinkLayout(header, csv, size_t(frames));
  for (int i = 0; i < frames; ++i) {
    // Every ICT mode is an ARKit curve (51 of the 52: no tongue); _L is Left.
    for (const std::string& mode : model.expressionNames) {
      std::string curve = mode;
      curve[0] = char(std::toupper(static_cast<unsigned char>(curve[0])));
      if (curve.size() > 2 && curve.compare(curve.size() - 2, 2, "_L") == 0) curve = curve.substr(0, curve.size() - 2) + "Left";
      if (curve.size() > 2 && curve.compare(curve.size() - 2, 2, "_R") == 0) curve = curve.substr(0, curve.size() - 2) + "Right";
      if (curve == "BrowInnerUpLeft" || curve == "BrowInnerUpRight" || curve == "CheekPuffLeft" || curve == "CheekPuffRight") continue;
      ASSERT_TRUE(csv.count(curve)) << mode << " -> " << curve;
      EXPECT_EQ(csv.at(curve)[size_t(i)], coefficient(model, take, i, mode)) << curve;
    }
    // ARKit has one inner brow raise and one puff: the mean of ICT's two sides.
    EXPECT_FLOAT_EQ(csv.at("BrowInnerUp")[size_t(i)],
                    (coefficient(model, take, i, "browInnerUp_L") + coefficient(model, take, i, "browInnerUp_R")) / 2);
    EXPECT_FLOAT_EQ(csv.at("CheekPuff")[size_t(i)],
                    (coefficient(model, take, i, "cheekPuff_L") + coefficient(model, take, i, "cheekPuff_R")) / 2);
    EXPECT_EQ(csv.at("TongueOut")[size_t(i)], 0.0f);
  }
}

TEST(Export, SynthWritesTheVideoTheGlbAndTheCsvFromOneRun) {
  ScratchDir dir;
  const test::CommandResult r =
      test::posetalk("synth --text " + quote("Papa made a map.") + " --width 64 --height 64 -D samples=1 -o " +
                     quote(dir / "talk.mp4") + " --export " + quote(dir / "talk.glb") + " --export " + quote(dir / "talk.csv"));
  ASSERT_EQ(r.exitCode, 0) << r.err;
  expectValid(dir / "talk.glb");
  const test::MediaProbe mp4 = test::probe(dir / "talk.mp4");
  const test::StreamProbe* video = mp4.find("video");
  ASSERT_TRUE(video);
  const size_t videoFrames = size_t(std::lround(video->durationSeconds * kFps));
  const GlbAnimation anim = animationOf(loadGlb(dir / "talk.glb"));
  EXPECT_EQ(anim.times.size(), videoFrames) << "one key per video frame";
  EXPECT_NEAR(anim.times.back(), video->durationSeconds, 1.0 / kFps + 1e-6);
  std::vector<std::string> header, timecodes;
  const auto csv = readLiveLink(dir / "talk.csv", header, timecodes);
  expectLiveLinkLayout(header, csv, videoFrames);
  // The weights the .glb keys are the curves the CSV holds (PGFace drives the
  // built-in head; its jawOpen is the JawOpen column).
  const MorphableModel model = loadModelNamed("builtin");
  const size_t jaw = size_t(indexOf(model, "jawOpen")), modes = size_t(model.expressionCount());
  float opened = 0;
  for (size_t i = 0; i < videoFrames; ++i) {
    EXPECT_EQ(anim.weights.at(i * modes + jaw), csv.at("JawOpen").at(i)) << i;
    opened = std::max(opened, csv.at("JawOpen")[i]);
  }
  EXPECT_GT(opened, 0.05f) << "the mouth opens somewhere in the sentence";
}

TEST(Export, HelpNamesTheFormats) {
  test::CommandResult r = test::posetalk("export --help");
  EXPECT_EQ(r.exitCode, 0);
  for (const char* word : {"Usage:", "--motion", ".glb", ".csv", "frame.####.obj", "docs/exports.md"}) {
    EXPECT_NE(r.out.find(word), std::string::npos) << word;
  }
  r = test::posetalk("synth --help");
  EXPECT_NE(r.out.find("--export"), std::string::npos);
  r = test::posetalk("--help");
  EXPECT_NE(r.out.find("export"), std::string::npos) << "the command list names it";
}

// Bad input: one line naming the culprit, a nonzero exit, nothing at any
// output path and no temporary file left.
void expectNothingWritten(const std::string& args, const std::string& culprit, const ScratchDir& out,
                          const std::vector<std::string>& outputs) {
  const test::CommandResult r = test::posetalk(args);
  EXPECT_NE(r.exitCode, 0) << args;
  const std::vector<std::string> lines = r.errLines();
  ASSERT_EQ(lines.size(), 1u) << args << "\n" << r.err;
  EXPECT_NE(lines[0].find("error"), std::string::npos) << lines[0];
  EXPECT_NE(lines[0].find(culprit), std::string::npos) << lines[0] << "\nexpected to name: " << culprit;
  for (const std::string& o : outputs) EXPECT_FALSE(fs::exists(o)) << o << " written by: " << args;
  for (const std::string& name : out.list()) EXPECT_EQ(name.find(".tmp"), std::string::npos) << "left: " << name;
}

TEST(Export, BadInputsAreOneLineAndWriteNothing) {
  ScratchDir in, out;
  const MorphableModel model = loadModelNamed("builtin");
  makeTake(model, in / "good", 3, 3);
  const std::vector<std::string> outputs = {out / "t.glb", out / "t.csv", out / "obj/f.0001.obj", out / "obj"};
  const std::string to = " -o " + quote(out / "t.glb") + " -o " + quote(out / "t.csv") + " -o " + quote(out / "obj/f.####.obj");
  auto exportFrom = [&](const std::string& motion) { return "export --motion " + quote(motion) + to; };

  expectNothingWritten(exportFrom(in / "missing"), in / "missing", out, outputs);
  // A folder without poses.csv, a garbled poses.csv, a garbled coeffs.npy.
  fs::create_directories(in / "empty");
  expectNothingWritten(exportFrom(in / "empty"), in / "empty/poses.csv", out, outputs);
  fs::create_directories(in / "garbled");
  std::ofstream(in / "garbled/poses.csv") << "frame,timestamp,pose_Tx\n1,0,zz\n";
  expectNothingWritten(exportFrom(in / "garbled"), "garbled/poses.csv", out, outputs);
  fs::create_directories(in / "badnpy");
  fs::copy_file(in / "good/poses.csv", in / "badnpy/poses.csv");
  std::ofstream(in / "badnpy/coeffs.npy") << "not an npy file";
  expectNothingWritten(exportFrom(in / "badnpy"), "badnpy/coeffs.npy", out, outputs);
  // NaN in the coefficients, and rows that do not fit the model.
  fs::create_directories(in / "nan");
  fs::copy_file(in / "good/poses.csv", in / "nan/poses.csv");
  std::vector<float> c(3 * 70, 0.1f);
  c[70 + 50] = std::nanf("");
  writeNpy(in / "nan/coeffs.npy", c.data(), {3, 70});
  expectNothingWritten(exportFrom(in / "nan"), "nan/coeffs.npy: row 2 holds nan", out, outputs);
  writeNpy(in / "nan/coeffs.npy", c.data(), {3, 50});
  expectNothingWritten(exportFrom(in / "nan"), "nan/coeffs.npy: expected [frames, 70]", out, outputs);
  // Unknown formats, an OBJ name without a frame number, an unwritable
  // output: the others given with it are not written either.
  const std::string good = "export --motion " + quote(in / "good") + " -o " + quote(out / "t.glb") + " -o ";
  expectNothingWritten(good + quote(out / "t.fbx"), "-o " + out / "t.fbx: cannot export to .fbx", out, outputs);
  expectNothingWritten(good + quote(out / "noext"), out / "noext", out, outputs);
  expectNothingWritten(good + quote(out / "one.obj"), "needs a frame number", out, outputs);
  std::ofstream(out / "file") << "in the way";
  expectNothingWritten(good + quote(out / "file/t.csv"), "-o " + out / "file/t.csv", out, outputs);
  expectNothingWritten("export --motion " + quote(in / "good") + " --model " + quote(in / "none.ptm") + to, "none.ptm", out,
                       outputs);
  // synth: a bad export is found before the work, and no MP4 appears.
  expectNothingWritten("synth --text Hi --width 32 --height 32 -o " + quote(out / "v.mp4") + " --export " + quote(out / "v.usdz"),
                       "--export " + out / "v.usdz", out, {out / "v.mp4"});
  expectNothingWritten("synth --text Hi --width 32 --height 32 -o " + quote(out / "v.mp4") + " --export " + quote(out / "file/v.glb"),
                       "--export " + out / "file/v.glb", out, {out / "v.mp4"});
}

}  // namespace
}  // namespace posetalk
