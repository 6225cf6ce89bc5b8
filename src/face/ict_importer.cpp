#include "src/face/ict_importer.h"

#include <Eigen/Dense>
#include <nlohmann/json.hpp>

#include "src/core/json_reader.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <regex>
#include <unordered_map>

#include "src/core/error.h"
#include "src/core/input_file.h"
#include "src/core/sha256.h"
#include "src/face/obj_reader.h"

namespace posetalk {
namespace fs = std::filesystem;
namespace {

constexpr float kCentimetre = 10.0f;  // ICT is in cm, models are in mm
constexpr int kIctVertices = 26719;

// Vertex ranges of the ICT topology (inclusive), from the kit's documentation.
struct Range {
  int first, last;
  bool contains(int v) const { return v >= first && v <= last; }
};
constexpr Range kFace{0, 9408}, kMouthSocket{11248, 13293}, kGumsTongue{14062, 17038},
    kTeeth{17039, 21450}, kEyeballs{21451, 24590};

constexpr int kUnknownMaterial = -2;  // rendered as skin, in kFallbackAlbedo

// The kit's materials; -1: a transparent overlay, not rendered. The lashes
// too: the kit draws them as cards cut out by an alpha texture, and drawn
// opaque they were a thick black band above and below each eye.
int materialFor(const std::string& name) {
  static const std::map<std::string, int> kMap = {
      {"M_Face", int(FaceMaterial::kSkin)},          {"M_BackHead", int(FaceMaterial::kSkin)},
      {"M_GumsTongue", int(FaceMaterial::kMouthInterior)}, {"M_Teeth", int(FaceMaterial::kTeeth)},
      {"M_ScleraLeft", int(FaceMaterial::kSclera)},  {"M_ScleraRight", int(FaceMaterial::kSclera)},
      {"M_IrisLeft", int(FaceMaterial::kIris)},      {"M_IrisRight", int(FaceMaterial::kIris)},
      {"M_EyeLashes", -1},                            {"M_LacrimalFluid", -1},
      {"M_EyeBlend", -1},                            {"M_EyeOcclusion", -1}};
  auto it = kMap.find(name);
  return it == kMap.end() ? kUnknownMaterial : it->second;
}

// A colour no face has, so that a material posetalk does not know shows.
const float kFallbackAlbedo[3] = {0.8f, 0.05f, 0.8f};

// Linear-RGB albedo per material, for a model without a texture.
const float kAlbedo[kFaceMaterialCount][3] = {
    {0.58f, 0.38f, 0.30f},  // skin
    {0.78f, 0.76f, 0.72f},  // sclera
    {0.10f, 0.06f, 0.04f},  // iris
    {0.80f, 0.76f, 0.66f},  // teeth
    {0.45f, 0.12f, 0.12f},  // mouth interior
    {0.03f, 0.02f, 0.02f},  // hair
    {0.03f, 0.02f, 0.02f},  // lashes
};

std::vector<std::string> expressionNames(const std::string& folder) {
  std::vector<std::string> names;
  const std::string index = folder + "/vertex_indices.json";
  if (fs::exists(index)) {
    requireRegularFile(index, "JSON file");
    std::ifstream f(index);
    try {
      nlohmann::json j = nlohmann::json::parse(f);
      names = j.at("expressions").get<std::vector<std::string>>();
    } catch (const nlohmann::json::exception& e) {
      fail("{}: cannot read the expression list ({})", index, jsonProblem(e));
    }
  } else {
    for (const auto& e : fs::directory_iterator(folder)) {
      std::string stem = e.path().stem().string();
      if (e.path().extension() == ".obj" && stem != "generic_neutral_mesh" &&
          stem.rfind("identity", 0) != 0) {
        names.push_back(stem);
      }
    }
    std::sort(names.begin(), names.end());
  }
  return names;
}

// The kit draws an eye as two shells: the outer one (its "sclera"
// material) is the clear, wet surface with the cornea's bulge, the inner one
// (its "iris" material) a ball whose texture paints the white, the iris and
// the pupil. Without the texture both render in one colour: opaque white
// shells, eyes without irises. So, seen along the eye's axis (+z, the way
// the neutral face looks), the outer shell's cap within the iris's radius
// is left out (the cornea, clear), and the inner ball is coloured by
// position: the iris within 5.9 mm of the axis (the horizontal visible iris
// diameter of adults is about 11.8 mm), a pupil within 1.8 mm, white
// elsewhere on the front; the ball's back is dark, as it shows only through
// the kit's pupil, a hole in the ball. Returns the pupil's vertices (their albedo is darker). The
// eye's centre is a least-squares sphere through its inner ball.
// The cornea's opening is a little wider than the iris, so that its edge (a
// row of whole triangles) falls on the ball's white, and the iris's outline
// is the ball's own, in its vertex colours.
constexpr double kIrisRadiusMm = 5.9, kPupilRadiusMm = 1.8, kCorneaRadiusMm = 7.5;
std::vector<uint32_t> openCorneas(MorphableModel& m, std::vector<FaceMaterial>& vertexMaterial) {
  auto vertex = [&](uint32_t v) { return Eigen::Vector3d(m.mean[3 * v], m.mean[3 * v + 1], m.mean[3 * v + 2]); };
  const Eigen::Vector3d axis = Eigen::Vector3d::UnitZ();
  std::vector<char> drop(m.materials.size(), 0);
  std::vector<uint32_t> pupil;
  for (const double side : {-1.0, 1.0}) {  // the eyes lie either side of x = 0
    auto onSide = [&](size_t t) { return side * vertex(m.triangles[3 * t]).x() > 0; };
    std::vector<uint32_t> ball;
    for (size_t t = 0; t < m.materials.size(); ++t) {
      if (onSide(t) && m.materials[t] == FaceMaterial::kIris) {
        ball.insert(ball.end(), {m.triangles[3 * t], m.triangles[3 * t + 1], m.triangles[3 * t + 2]});
      }
    }
    if (ball.size() < 12) continue;
    // |p|^2 = 2 c.p + k, linear in (c, k).
    Eigen::MatrixXd a(Eigen::Index(ball.size()), 4);
    Eigen::VectorXd b(Eigen::Index(ball.size()));
    for (size_t i = 0; i < ball.size(); ++i) {
      const Eigen::Vector3d p = vertex(ball[i]);
      a.row(Eigen::Index(i)) << 2 * p.x(), 2 * p.y(), 2 * p.z(), 1;
      b[Eigen::Index(i)] = p.squaredNorm();
    }
    const Eigen::Vector3d centre = a.colPivHouseholderQr().solve(b).head<3>();
    auto radial = [&](const Eigen::Vector3d& p) { return ((p - centre) - (p - centre).dot(axis) * axis).norm(); };
    auto front = [&](const Eigen::Vector3d& p) { return (p - centre).dot(axis) > 0; };
    for (size_t t = 0; t < m.materials.size(); ++t) {
      if (!onSide(t)) continue;
      const Eigen::Vector3d c = (vertex(m.triangles[3 * t]) + vertex(m.triangles[3 * t + 1]) + vertex(m.triangles[3 * t + 2])) / 3;
      if (m.materials[t] == FaceMaterial::kSclera && front(c) && radial(c) < kCorneaRadiusMm) drop[t] = 1;
    }
    for (uint32_t v = 0; v < uint32_t(vertexMaterial.size()); ++v) {
      if (vertexMaterial[v] != FaceMaterial::kIris || side * vertex(v).x() <= 0) continue;
      const Eigen::Vector3d p = vertex(v);
      // The ball is open at the pupil: what shows through it is the ball's
      // back (nothing else sees it: the outer shell covers the ball but for
      // the cornea), so all of the back is the pupil's dark.
      if (!front(p) || radial(p) < kPupilRadiusMm) pupil.push_back(v);
      if (front(p) && radial(p) >= kIrisRadiusMm) vertexMaterial[v] = FaceMaterial::kSclera;
    }
  }
  size_t kept = 0;
  for (size_t t = 0; t < m.materials.size(); ++t) {
    if (drop[t]) continue;
    std::copy_n(&m.triangles[3 * t], 3, &m.triangles[3 * kept]);
    m.materials[kept++] = m.materials[t];
  }
  m.triangles.resize(3 * kept);
  m.materials.resize(kept);
  return pupil;
}

}  // namespace

MorphableModel importIctFaceKit(const std::string& folder) {
  if (!fs::is_directory(folder)) fail("{}: not a folder (expected an ICT-FaceKit folder of OBJs)", folder);
  const std::string neutralPath = folder + "/generic_neutral_mesh.obj";
  if (!fs::exists(neutralPath)) fail("{}: no generic_neutral_mesh.obj (not an ICT-FaceKit folder?)", folder);
  ObjMesh neutral = readObj(neutralPath);
  const int v0 = int(neutral.positions.size() / 3);
  if (v0 != kIctVertices) {
    fail("{}: has {} vertices, expected the ICT-FaceKit topology's {}", neutralPath, v0, kIctVertices);
  }

  // Split vertices along UV seams: one model vertex per (position, uv) pair.
  MorphableModel m;
  std::vector<int32_t> original;  // model vertex -> ICT vertex
  std::unordered_map<int64_t, uint32_t> split;
  std::vector<FaceMaterial> vertexMaterial;
  auto vertexFor = [&](int32_t v, int32_t t) {
    const int64_t key = int64_t(v) * (int64_t(1) << 32) + (t + 1);
    auto [it, inserted] = split.emplace(key, uint32_t(original.size()));
    if (inserted) {
      original.push_back(v);
      m.uvs.push_back(t >= 0 ? neutral.uvs[size_t(t) * 2] : 0.0f);
      m.uvs.push_back(t >= 0 ? neutral.uvs[size_t(t) * 2 + 1] : 0.0f);
    }
    return it->second;
  };
  std::vector<char> unknownVertex;
  for (size_t f = 0; f < neutral.faceCount(); ++f) {
    const std::string& name = neutral.materials[neutral.faceMaterial[f]];
    int material = materialFor(name);
    const bool unknown = material == kUnknownMaterial;
    if (unknown) {
      material = int(FaceMaterial::kSkin);
      if (std::find(m.unknownMaterials.begin(), m.unknownMaterials.end(), name) == m.unknownMaterials.end()) {
        m.unknownMaterials.push_back(name);
      }
    }
    if (material < 0) continue;
    const uint32_t a = neutral.faceStart[f], n = neutral.faceStart[f + 1] - a;
    std::vector<uint32_t> ids;
    for (uint32_t c = 0; c < n; ++c) ids.push_back(vertexFor(neutral.cornerVertex[a + c], neutral.cornerUv[a + c]));
    for (uint32_t c = 1; c + 1 < n; ++c) {  // a fan: quads become two triangles
      m.triangles.insert(m.triangles.end(), {ids[0], ids[c], ids[c + 1]});
      m.materials.push_back(FaceMaterial(material));
    }
    vertexMaterial.resize(original.size(), FaceMaterial::kSkin);
    unknownVertex.resize(original.size(), 0);
    for (uint32_t id : ids) vertexMaterial[id] = FaceMaterial(material), unknownVertex[id] = unknown;
  }
  const auto nv = Eigen::Index(original.size());

  auto gather = [&](const std::vector<float>& positions, float* out) {
    for (Eigen::Index i = 0; i < nv; ++i) {
      for (int k = 0; k < 3; ++k) out[3 * i + k] = positions[size_t(original[size_t(i)]) * 3 + size_t(k)] * kCentimetre;
    }
  };
  m.mean.resize(3 * nv);
  gather(neutral.positions, m.mean.data());
  const std::vector<uint32_t> pupil = openCorneas(m, vertexMaterial);

  auto loadModes = [&](const std::vector<std::string>& names, Eigen::MatrixXf& basis) {
    basis.resize(3 * nv, Eigen::Index(names.size()));
    for (size_t j = 0; j < names.size(); ++j) {
      const std::string path = folder + "/" + names[j] + ".obj";
      if (!fs::exists(path)) fail("{}: missing (the kit lists it)", path);
      ObjMesh shape = readObj(path, true);
      if (shape.positions.size() != neutral.positions.size()) {
        fail("{}: has {} vertices, the neutral mesh {}", path, shape.positions.size() / 3, v0);
      }
      gather(shape.positions, basis.col(Eigen::Index(j)).data());
      basis.col(Eigen::Index(j)) -= m.mean;
    }
  };
  std::vector<std::string> identities;
  for (const auto& e : fs::directory_iterator(folder)) {
    if (std::regex_match(e.path().filename().string(), std::regex(R"(identity\d+\.obj)"))) {
      identities.push_back(e.path().stem().string());
    }
  }
  std::sort(identities.begin(), identities.end());
  m.identityNames = identities;
  m.expressionNames = expressionNames(folder);
  loadModes(m.identityNames, m.identityBasis);
  loadModes(m.expressionNames, m.expressionBasis);

  m.albedo.resize(size_t(nv) * 3);
  for (Eigen::Index i = 0; i < nv; ++i) {
    for (int k = 0; k < 3; ++k) m.albedo[size_t(i) * 3 + size_t(k)] = kAlbedo[int(vertexMaterial[size_t(i)])][k];
  }
  for (uint32_t v : pupil) std::fill_n(&m.albedo[size_t(v) * 3], 3, 0.01f);
  for (Eigen::Index i = 0; i < nv; ++i) {
    if (unknownVertex[size_t(i)]) std::copy_n(kFallbackAlbedo, 3, &m.albedo[size_t(i) * 3]);
  }

  // Regions. The lower face: face vertices below the nose tip, and the mouth.
  Eigen::Index noseTip = 0;
  for (Eigen::Index i = 0; i < nv; ++i) {
    if (kFace.contains(original[size_t(i)]) && m.mean[3 * i + 2] > m.mean[3 * noseTip + 2]) noseTip = i;
  }
  const float noseY = m.mean[3 * noseTip + 1];
  // The lips: face vertices the lip modes move most (data, not a guess of where lips are).
  Eigen::VectorXf lipMotion = Eigen::VectorXf::Zero(nv);
  for (size_t j = 0; j < m.expressionNames.size(); ++j) {
    const std::string& n = m.expressionNames[j];
    if (n == "mouthPucker" || n == "mouthFunnel" || n == "mouthRollLower" || n == "mouthRollUpper") {
      for (Eigen::Index i = 0; i < nv; ++i) {
        lipMotion[i] += m.expressionBasis.col(Eigen::Index(j)).segment<3>(3 * i).norm();
      }
    }
  }
  const float lipThreshold = 0.35f * lipMotion.maxCoeff();
  for (Eigen::Index i = 0; i < nv; ++i) {
    const int o = original[size_t(i)];
    const auto id = uint32_t(i);
    const bool mouth = kMouthSocket.contains(o) || kGumsTongue.contains(o) || kTeeth.contains(o);
    if (mouth) m.regions["mouth_interior"].push_back(id);
    if (kEyeballs.contains(o)) m.regions["eyes"].push_back(id);
    if (kFace.contains(o) && lipThreshold > 0 && lipMotion[i] >= lipThreshold) m.regions["lips"].push_back(id);
    if ((kFace.contains(o) && m.mean[3 * i + 1] < noseY) || mouth) m.regions["lower_face"].push_back(id);
  }

  m.name = "ict-facekit";
  // The folder's name and the files' checksums, never this machine's path:
  // a model shared with someone else says what it was made from, not where.
  fs::path named = fs::absolute(folder).lexically_normal();
  if (!named.has_filename()) named = named.parent_path();
  m.source = "ICT-FaceKit (ICT Face Model Light, MIT license) imported from a folder " + named.filename().string() +
             ": " + std::to_string(m.identityCount()) + " identities, " + std::to_string(m.expressionCount()) +
             " expressions";
  std::vector<std::string> read = {"generic_neutral_mesh"};
  read.insert(read.end(), m.identityNames.begin(), m.identityNames.end());
  read.insert(read.end(), m.expressionNames.begin(), m.expressionNames.end());
  for (const std::string& stem : read) m.sourceFiles.push_back({stem + ".obj", sha256File(folder + "/" + stem + ".obj")});
  if (fs::exists(folder + "/vertex_indices.json")) {
    m.sourceFiles.push_back({"vertex_indices.json", sha256File(folder + "/vertex_indices.json")});
  }
  m.validate(folder);
  m.buildExpressionSpans();
  return m;
}

}  // namespace posetalk
