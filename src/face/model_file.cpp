#include "src/face/model_file.h"

#include "src/face/builtin_head.h"
#include "src/face/gltf_importer.h"

#include <nlohmann/json.hpp>

#include "src/core/json_reader.h"
#include <sys/stat.h>

#include <cstring>
#include <fstream>

#include "src/core/atomic_output.h"
#include "src/core/error.h"
#include "src/core/input_file.h"

namespace posetalk {
namespace {

constexpr char kMagic[8] = {'P', 'T', 'M', 'O', 'D', 'E', 'L', '\0'};

uint64_t fnv1a(const char* data, size_t n) {
  uint64_t h = 1469598103934665603ull;
  for (size_t i = 0; i < n; ++i) h = (h ^ uint8_t(data[i])) * 1099511628211ull;
  return h;
}

void pad16(std::string& b) { b.resize((b.size() + 15) / 16 * 16, '\0'); }

struct ArrayRef {
  std::string name, type;
  const void* data;
  size_t count;
  size_t elementSize() const { return type == "u8" ? 1 : 4; }
};

}  // namespace

void saveModel(const MorphableModel& m, const std::string& path) {
  m.validate(path);
  std::vector<uint8_t> materials(m.materials.size());
  for (size_t i = 0; i < materials.size(); ++i) materials[i] = uint8_t(m.materials[i]);
  std::vector<ArrayRef> arrays = {
      {"mean", "f32", m.mean.data(), size_t(m.mean.size())},
      {"identity_basis", "f32", m.identityBasis.data(), size_t(m.identityBasis.size())},
      {"expression_basis", "f32", m.expressionBasis.data(), size_t(m.expressionBasis.size())},
      {"triangles", "u32", m.triangles.data(), m.triangles.size()},
      {"materials", "u8", materials.data(), materials.size()},
      {"uvs", "f32", m.uvs.data(), m.uvs.size()},
      {"albedo", "f32", m.albedo.data(), m.albedo.size()},
      {"gloss", "f32", m.gloss.data(), m.gloss.size()},
      {"texture", "u8", m.texture.data(), m.texture.size()},
  };
  nlohmann::json meta;
  meta["format"] = "posetalk morphable model";
  meta["version"] = kModelFileVersion;
  meta["name"] = m.name;
  meta["source"] = m.source;
  if (!m.sourceFiles.empty()) {
    for (const MorphableModel::SourceFile& f : m.sourceFiles) meta["source_files"].push_back({{"name", f.name}, {"sha256", f.sha256}});
  }
  if (!m.unknownMaterials.empty()) meta["unknown_materials"] = m.unknownMaterials;
  meta["vertices"] = m.vertexCount();
  meta["triangles"] = m.triangleCount();
  meta["identity_names"] = m.identityNames;
  meta["expression_names"] = m.expressionNames;
  meta["texture_size"] = {m.textureWidth, m.textureHeight};
  for (const auto& [name, ids] : m.regions) {
    arrays.push_back({"region:" + name, "u32", ids.data(), ids.size()});
  }
  for (const ArrayRef& a : arrays) meta["arrays"].push_back({{"name", a.name}, {"type", a.type}, {"count", a.count}});

  const std::string text = meta.dump();
  std::string b(kMagic, 8);
  const uint32_t version = kModelFileVersion, jsonBytes = uint32_t(text.size());
  b.append(reinterpret_cast<const char*>(&version), 4);
  b.append(reinterpret_cast<const char*>(&jsonBytes), 4);
  b += text;
  pad16(b);
  for (const ArrayRef& a : arrays) {
    b.append(static_cast<const char*>(a.data), a.count * a.elementSize());
    pad16(b);
  }
  const uint64_t hash = fnv1a(b.data(), b.size());
  b.append(reinterpret_cast<const char*>(&hash), 8);

  writeFileAtomically(path, b);
}

namespace {

void readArrays(const std::string& path, const std::string& b, uint32_t jsonBytes, MorphableModel& m) {
  nlohmann::json meta = nlohmann::json::parse(b.substr(16, jsonBytes));
  m.name = meta.value("name", "");
  m.source = meta.value("source", "");
  if (meta.contains("source_files")) {
    for (const auto& f : meta.at("source_files")) m.sourceFiles.push_back({f.at("name"), f.at("sha256")});
  }
  if (meta.contains("unknown_materials")) {
    const nlohmann::json& u = meta.at("unknown_materials");
    if (!u.is_array() || u.size() > 1000) fail("{}: damaged metadata (unknown_materials)", path);
    for (const auto& n : u) {
      if (!n.is_string()) fail("{}: damaged metadata (unknown_materials)", path);
      m.unknownMaterials.push_back(n.get<std::string>());
    }
  }
  m.identityNames = meta.at("identity_names").get<std::vector<std::string>>();
  m.expressionNames = meta.at("expression_names").get<std::vector<std::string>>();
  // Counts are checked against what the file holds before anything is
  // allocated: a damaged header must not ask for terabytes.
  auto bounded = [&](const nlohmann::json& j, uint64_t most, const char* what) {
    if (!j.is_number_unsigned() || j.get<uint64_t>() > most) {
      fail("{}: damaged metadata ({} is {}, expected 0 to {})", path, what, shortJson(j), most);
    }
    return j.get<uint64_t>();
  };
  if (m.identityNames.size() > 100000 || m.expressionNames.size() > 100000) fail("{}: damaged metadata (mode names)", path);
  m.textureWidth = int(bounded(meta.at("texture_size").at(0), 1 << 15, "the texture width"));
  m.textureHeight = int(bounded(meta.at("texture_size").at(1), 1 << 15, "the texture height"));
  const auto v = Eigen::Index(bounded(meta.at("vertices"), b.size() / 12, "the vertex count"));
  size_t pos = (16 + size_t(jsonBytes) + 15) / 16 * 16;
  for (const auto& a : meta.at("arrays")) {
    const std::string name = a.at("name"), type = a.at("type");
    const size_t size = type == "u8" ? 1 : 4;
    const size_t count = bounded(a.at("count"), (b.size() - 8 - std::min(pos, b.size() - 8)) / size, "an array's length");
    const size_t bytes = count * size;
    if (pos + bytes > b.size() - 8) fail("{}: array {} runs past the end of the file", path, name);
    const char* src = b.data() + pos;
    auto copyTo = [&](void* dst) {
      if (bytes > 0) std::memcpy(dst, src, bytes);  // an empty array's data() may be null
    };
    if (name == "mean") {
      m.mean.resize(Eigen::Index(count));
      copyTo(m.mean.data());
    } else if (name == "identity_basis") {
      if (size_t(3 * v) * m.identityNames.size() != count) fail("{}: identity basis size mismatch", path);
      m.identityBasis.resize(3 * v, Eigen::Index(m.identityNames.size()));
      copyTo(m.identityBasis.data());
    } else if (name == "expression_basis") {
      if (size_t(3 * v) * m.expressionNames.size() != count) fail("{}: expression basis size mismatch", path);
      m.expressionBasis.resize(3 * v, Eigen::Index(m.expressionNames.size()));
      copyTo(m.expressionBasis.data());
    } else if (name == "triangles") {
      m.triangles.resize(count);
      copyTo(m.triangles.data());
    } else if (name == "materials") {
      m.materials.resize(count);
      for (size_t i = 0; i < count; ++i) {
        if (uint8_t(src[i]) >= kFaceMaterialCount) fail("{}: unknown material {}", path, int(src[i]));
        m.materials[i] = FaceMaterial(uint8_t(src[i]));
      }
    } else if (name == "uvs") {
      m.uvs.resize(count);
      copyTo(m.uvs.data());
    } else if (name == "albedo") {
      m.albedo.resize(count);
      copyTo(m.albedo.data());
    } else if (name == "gloss") {
      m.gloss.resize(count);
      copyTo(m.gloss.data());
    } else if (name == "texture") {
      m.texture.resize(count);
      copyTo(m.texture.data());
    } else if (name.rfind("region:", 0) == 0) {
      auto& ids = m.regions[name.substr(7)];
      ids.resize(count);
      copyTo(ids.data());
    }
    pos = (pos + bytes + 15) / 16 * 16;
  }
}

}  // namespace

MorphableModel loadModel(const std::string& path) {
  struct stat st {};
  if (stat(path.c_str(), &st) != 0) fail("{}: no such model file", path);
  if (S_ISDIR(st.st_mode)) fail("{}: is a folder, expected a .ptm model file", path);
  requireRegularFile(path, "model file");
  std::ifstream f(path, std::ios::binary);
  std::string b(size_t(st.st_size), '\0');
  if (!f.read(b.data(), std::streamsize(b.size()))) fail("{}: cannot be read", path);
  if (b.size() < 24 || std::memcmp(b.data(), kMagic, 8) != 0) {
    fail("{}: not a posetalk model file (import models with `posetalk model import`)", path);
  }
  uint32_t version = 0, jsonBytes = 0;
  std::memcpy(&version, b.data() + 8, 4);
  std::memcpy(&jsonBytes, b.data() + 12, 4);
  if (version != kModelFileVersion) {
    fail("{}: model file version {}, this posetalk reads version {}; re-import it", path, version,
         kModelFileVersion);
  }
  uint64_t stored = 0;
  std::memcpy(&stored, b.data() + b.size() - 8, 8);
  if (16 + size_t(jsonBytes) > b.size() - 8 || fnv1a(b.data(), b.size() - 8) != stored) {
    fail("{}: the model file is truncated or damaged (checksum mismatch)", path);
  }
  MorphableModel m;
  try {
    readArrays(path, b, jsonBytes, m);
  } catch (const nlohmann::json::exception& e) {
    fail("{}: damaged metadata ({})", path, jsonProblem(e));
  }
  m.validate(path);
  m.buildExpressionSpans();
  return m;
}

MorphableModel loadModelNamed(const std::string& name) {
  if (name == "builtin") return makeBuiltinHead();
  // An avatar straight from its .glb: imported on each load with the
  // automatic ARKit names (`model import --gltf` keeps a blendshape map's).
  if (isGltfPath(name)) return importGltf(name);
  return loadModel(name);
}

}  // namespace posetalk
