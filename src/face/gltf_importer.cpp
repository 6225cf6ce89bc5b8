#include "src/face/gltf_importer.h"

#include <tiny_gltf.h>

#include <Eigen/Geometry>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <functional>
#include <map>
#include <set>
#include <tuple>

#include "src/core/error.h"
#include "src/core/input_file.h"
#include "src/core/json_reader.h"
#include "src/core/sha256.h"
#include "src/face/arkit_blendshapes.h"

namespace posetalk {
namespace fs = std::filesystem;
namespace {

constexpr double kMillimetresPerMetre = 1000.0;

// Required extensions whose absence changes nothing posetalk reads: quantized
// attributes are read by their component type (below), an unlit material's
// base colour is still its colour.
const std::set<std::string> kReadableExtensions = {"KHR_mesh_quantization", "KHR_materials_unlit"};

std::string lower(std::string s) {
  for (char& c : s) c = char(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

// tinygltf's messages run over several lines; one line for the user.
std::string oneLine(std::string s) {
  for (char& c : s) {
    if (c == '\n' || c == '\r') c = ' ';
  }
  while (!s.empty() && s.back() == ' ') s.pop_back();
  return s.size() > 300 ? s.substr(0, 300) + "..." : s;
}

uint32_t le32(const std::string& b, size_t at) {
  uint32_t v = 0;
  std::memcpy(&v, b.data() + at, 4);
  return v;
}

// The JSON chunk of a .glb, its container checked first: tinygltf reads
// past a short file's end into whatever the header promised.
std::string glbJson(const std::string& path, const std::string& b) {
  if (b.size() < 20) fail("{}: truncated .glb ({} bytes, shorter than its headers)", path, b.size());
  const uint32_t version = le32(b, 4), length = le32(b, 8), jsonLength = le32(b, 12);
  if (version != 2) fail("{}: a glTF {} binary; posetalk reads glTF 2.0", path, version);
  if (length > b.size()) fail("{}: truncated .glb (its header says {} bytes, the file has {})", path, length, b.size());
  if (le32(b, 16) != 0x4E4F534Au) fail("{}: damaged .glb (the first chunk is not its JSON)", path);
  if (20 + uint64_t(jsonLength) > length) fail("{}: truncated .glb (its JSON chunk runs past the end)", path);
  size_t at = 20 + jsonLength;
  while (at + 8 <= length) {  // the BIN chunk, and any other
    const uint64_t chunk = le32(b, at);
    if (at + 8 + chunk > length) fail("{}: truncated .glb (a chunk of {} bytes runs past the end)", path, chunk);
    at += 8 + size_t(chunk);
  }
  return b.substr(20, jsonLength);
}

void checkRequiredExtensions(const std::string& path, const std::string& jsonText, bool binary) {
  json j;
  try {
    j = json::parse(jsonText);
  } catch (const json::exception& e) {
    fail("{}: {} ({})", path, binary ? "damaged .glb: its JSON chunk is not valid JSON" : "not a glTF file: neither a glTF binary nor glTF JSON",
         jsonProblem(e));
  }
  if (!j.is_object()) fail("{}: not a glTF file (its JSON is not an object)", path);
  // tinygltf decodes embedded images from their buffer views while it loads,
  // without checking the view against its buffer: checked here first.
  auto size = [&](const json& o, const char* key) -> uint64_t {
    if (!o.contains(key)) return 0;
    const json& v = o.at(key);
    if (!v.is_number_unsigned() || v.get<uint64_t>() > (uint64_t(1) << 53)) {
      fail("{}: {} {}: expected a whole number of bytes, got {}", path, "a buffer or buffer view's", key, shortJson(v));
    }
    return v.get<uint64_t>();
  };
  const json none = json::array();
  const json& buffers = j.contains("buffers") && j["buffers"].is_array() ? j["buffers"] : none;
  const json& views = j.contains("bufferViews") && j["bufferViews"].is_array() ? j["bufferViews"] : none;
  for (size_t v = 0; v < views.size(); ++v) {
    const json& view = views[v];
    if (!view.is_object()) fail("{}: buffer view {} is not an object", path, v);
    const json& b = view.contains("buffer") ? view["buffer"] : json();
    if (!b.is_number_unsigned() || b.get<uint64_t>() >= buffers.size() || !buffers[b.get<size_t>()].is_object()) {
      fail("{}: buffer view {} names no buffer of the file", path, v);
    }
    if (size(view, "byteOffset") + size(view, "byteLength") > size(buffers[b.get<size_t>()], "byteLength")) {
      fail("{}: buffer view {} runs past the end of its buffer (the file is truncated or damaged)", path, v);
    }
  }
  if (j.contains("images") && j["images"].is_array()) {
    for (size_t i = 0; i < j["images"].size(); ++i) {
      const json& image = j["images"][i];
      if (!image.is_object() || !image.contains("bufferView")) continue;
      const json& v = image["bufferView"];
      if (!v.is_number_unsigned() || v.get<uint64_t>() >= views.size()) fail("{}: image {} names no buffer view of the file", path, i);
    }
  }
  if (!j.contains("extensionsRequired")) return;
  for (const json& e : j.at("extensionsRequired")) {
    const std::string name = e.is_string() ? e.get<std::string>() : shortJson(e);
    if (!kReadableExtensions.count(name)) {
      fail("{}: requires the glTF extension {}, which posetalk does not read (export the avatar without it, e.g. "
           "without Draco or meshopt compression)", path, name);
    }
  }
}

// More elements than any head has (ICT-FaceKit: 26,719 vertices), so that a
// declared count cannot make posetalk allocate without bound.
constexpr size_t kMaxElements = size_t(1) << 24;
// More shape values (3 x vertices x modes, the dense expression basis) than
// any avatar needs (100,000 vertices x 220 modes): a file that instances one
// mesh many times or names many targets on one accessor costs little to
// write, the model it describes a lot of memory.
constexpr size_t kMaxBasisValues = size_t(1) << 26;

// One element's components as floats: normalized integers to [0,1] or
// [-1,1] (glTF 2.0 3.11), other integers as they are (KHR_mesh_quantization).
float component(const unsigned char* p, int type, bool normalized) {
  switch (type) {
    case TINYGLTF_COMPONENT_TYPE_FLOAT: { float v; std::memcpy(&v, p, 4); return v; }
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE: return normalized ? float(*p) / 255.0f : float(*p);
    case TINYGLTF_COMPONENT_TYPE_BYTE: { const auto v = int8_t(*p); return normalized ? std::max(float(v) / 127.0f, -1.0f) : float(v); }
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT: { uint16_t v; std::memcpy(&v, p, 2); return normalized ? float(v) / 65535.0f : float(v); }
    case TINYGLTF_COMPONENT_TYPE_SHORT: { int16_t v; std::memcpy(&v, p, 2); return normalized ? std::max(float(v) / 32767.0f, -1.0f) : float(v); }
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT: { uint32_t v; std::memcpy(&v, p, 4); return float(v); }
    default: return NAN;
  }
}

// An unsigned integer component exactly (as a float, one above 2^24 would round).
uint32_t unsignedInteger(const unsigned char* p, size_t size) {
  if (size == 1) return *p;
  if (size == 2) { uint16_t v; std::memcpy(&v, p, 2); return v; }
  uint32_t v;
  std::memcpy(&v, p, 4);
  return v;
}

bool isUnsignedInteger(int componentType) {
  return componentType == TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE || componentType == TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT ||
         componentType == TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT;
}

class Reader {
 public:
  Reader(const std::string& path, const tinygltf::Model& m) : path_(path), m_(m) {
    for (const tinygltf::Buffer& b : m.buffers) bufferBytes_ += b.data.size();
  }

  // Accessor `index` as `components` floats per element, sparse substitutes
  // applied; every byte range checked against its buffer.
  std::vector<float> floats(int index, int components, const std::string& what) const {
    if (index < 0 || size_t(index) >= m_.accessors.size()) fail("{}: {} names accessor {}, which is not in the file", path_, what, index);
    const tinygltf::Accessor& a = m_.accessors[size_t(index)];
    const int n = tinygltf::GetNumComponentsInType(uint32_t(a.type));
    if (n != components) fail("{}: {} has {} components per element, expected {}", path_, what, n, components);
    const int size = tinygltf::GetComponentSizeInBytes(uint32_t(a.componentType));
    if (size <= 0 || a.componentType == TINYGLTF_COMPONENT_TYPE_DOUBLE) {
      fail("{}: {} has a component type {} glTF 2.0 does not allow", path_, what, a.componentType);
    }
    // An accessor without a buffer view is all zeros of any declared count:
    // bounded here, before allocating (the others are bounded by their bytes).
    if (a.count > kMaxElements) fail("{}: {} declares {} elements, more than posetalk reads ({})", path_, what, a.count, kMaxElements);
    // Zeros cost nothing to declare. In a real file an accessor without a
    // view is a sparse morph target as long as a POSITION whose vertices take
    // at least a byte each in a buffer: more elements than the buffers have
    // bytes is a file asking for memory, not an avatar.
    if (a.bufferView < 0 && a.count > bufferBytes_) {
      fail("{}: {} declares {} elements and no buffer view, more than the file's {} bytes of buffers describe", path_, what, a.count,
           bufferBytes_);
    }
    const unsigned char* base = nullptr;
    size_t stride = 0;
    if (a.bufferView >= 0) std::tie(base, stride) = range(a.bufferView, a.byteOffset, a.count, size_t(size) * size_t(n), what, false);
    std::vector<float> out(a.count * size_t(n), 0.0f);
    if (base) {
      for (size_t e = 0; e < a.count; ++e) {
        for (int c = 0; c < n; ++c) out[e * size_t(n) + size_t(c)] = component(base + e * stride + size_t(c * size), a.componentType, a.normalized);
      }
    }
    if (a.sparse.isSparse) {
      // Unsigned integers only (glTF 2.0 3.6.2.3): a negative or fractional
      // index would name no element (and converting one to a size is undefined).
      if (!isUnsignedInteger(a.sparse.indices.componentType)) fail("{}: {}: its sparse indices are not unsigned integers", path_, what);
      const int isize = tinygltf::GetComponentSizeInBytes(uint32_t(a.sparse.indices.componentType));
      if (a.sparse.count < 0 || size_t(a.sparse.count) > a.count || a.sparse.indices.byteOffset < 0 || a.sparse.values.byteOffset < 0) {
        fail("{}: {}: a sparse part with a negative offset or more substitutes than elements", path_, what);
      }
      const size_t count = size_t(a.sparse.count);
      // Sparse indices and values are tightly packed (glTF 2.0 3.6.2.3): a buffer view's stride does not apply.
      const auto ib = range(a.sparse.indices.bufferView, size_t(a.sparse.indices.byteOffset), count, size_t(isize), what, true).first;
      const auto vb = range(a.sparse.values.bufferView, size_t(a.sparse.values.byteOffset), count, size_t(size) * size_t(n), what, true).first;
      for (size_t s = 0; s < count; ++s) {
        const size_t e = unsignedInteger(ib + s * size_t(isize), size_t(isize));
        if (e >= a.count) fail("{}: {}: a sparse index {} past its {} elements", path_, what, e, a.count);
        for (int c = 0; c < n; ++c) {
          out[e * size_t(n) + size_t(c)] = component(vb + (s * size_t(n) + size_t(c)) * size_t(size), a.componentType, a.normalized);
        }
      }
    }
    for (float v : out) {
      if (!std::isfinite(v)) fail("{}: {} holds a NaN or infinite value", path_, what);
    }
    return out;
  }

  size_t count(int index) const { return index >= 0 && size_t(index) < m_.accessors.size() ? m_.accessors[size_t(index)].count : 0; }

 private:
  // The bytes of `count` elements of `element` bytes at `offset` in buffer
  // view `view`, every step checked without overflowing (a damaged or hostile
  // file can declare any count, offset or stride).
  std::pair<const unsigned char*, size_t> range(int view, size_t offset, size_t count, size_t element,
                                                const std::string& what, bool packed) const {
    if (view < 0 || size_t(view) >= m_.bufferViews.size()) fail("{}: {} names buffer view {}, which is not in the file", path_, what, view);
    const tinygltf::BufferView& v = m_.bufferViews[size_t(view)];
    if (v.buffer < 0 || size_t(v.buffer) >= m_.buffers.size()) fail("{}: {}: its buffer view names no buffer", path_, what);
    const size_t stride = packed || v.byteStride == 0 ? element : v.byteStride;
    const std::vector<unsigned char>& data = m_.buffers[size_t(v.buffer)].data;
    auto past = [&] { fail("{}: {} runs past the end of its buffer (the file is truncated or damaged)", path_, what); };
    if (v.byteOffset > data.size() || v.byteLength > data.size() - v.byteOffset) past();
    if (count > 0) {
      if (element == 0 || stride < element || offset > v.byteLength || element > v.byteLength - offset) past();
      if (count - 1 > (v.byteLength - offset - element) / stride) past();
    }
    return {data.data() + v.byteOffset + offset, stride};
  }

  // Accessor `index` as vertex indices, exactly (as floats, indices above
  // 2^24 would round): unsigned bytes, shorts or ints only (glTF 2.0 3.7.2.1).
 public:
  std::vector<uint32_t> indices(int index, const std::string& what) const {
    if (index < 0 || size_t(index) >= m_.accessors.size()) fail("{}: {} names accessor {}, which is not in the file", path_, what, index);
    const tinygltf::Accessor& a = m_.accessors[size_t(index)];
    const int type = a.componentType;
    if (a.type != TINYGLTF_TYPE_SCALAR || !isUnsignedInteger(type)) {
      fail("{}: {} are not unsigned integer scalars", path_, what);
    }
    if (a.bufferView < 0 || a.sparse.isSparse) fail("{}: {} have no buffer view of their own or are sparse; glTF 2.0 wants one", path_, what);
    const auto size = size_t(tinygltf::GetComponentSizeInBytes(uint32_t(type)));
    const auto [base, stride] = range(a.bufferView, a.byteOffset, a.count, size, what, false);
    std::vector<uint32_t> out(a.count);
    for (size_t e = 0; e < a.count; ++e) out[e] = unsignedInteger(base + e * stride, size);
    return out;
  }
  // The accessor's components per element, 0 for no such accessor.
  int components(int index) const {
    return index >= 0 && size_t(index) < m_.accessors.size() ? tinygltf::GetNumComponentsInType(uint32_t(m_.accessors[size_t(index)].type)) : 0;
  }

 private:
  std::string path_;
  const tinygltf::Model& m_;
  size_t bufferBytes_ = 0;
};

Eigen::Matrix4d localMatrix(const tinygltf::Node& n) {
  Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
  if (n.matrix.size() == 16) {
    for (int c = 0; c < 4; ++c) {
      for (int r = 0; r < 4; ++r) m(r, c) = n.matrix[size_t(c * 4 + r)];  // column-major
    }
    return m;
  }
  Eigen::Affine3d t = Eigen::Affine3d::Identity();
  if (n.translation.size() == 3) t.translate(Eigen::Vector3d(n.translation[0], n.translation[1], n.translation[2]));
  if (n.rotation.size() == 4) t.rotate(Eigen::Quaterniond(n.rotation[3], n.rotation[0], n.rotation[1], n.rotation[2]).normalized());
  if (n.scale.size() == 3) t.scale(Eigen::Vector3d(n.scale[0], n.scale[1], n.scale[2]));
  return t.matrix();
}

// A name in a mesh's extras (where Blender, three.js and posetalk's own
// exporter put the targets' names), else a primitive's.
std::vector<std::string> targetNames(const tinygltf::Mesh& mesh) {
  std::vector<std::string> names;
  for (const tinygltf::Value* extras : {&mesh.extras, mesh.primitives.empty() ? nullptr : &mesh.primitives[0].extras}) {
    if (!extras || !extras->IsObject() || !extras->Has("targetNames")) continue;
    const tinygltf::Value& list = extras->Get("targetNames");
    if (!list.IsArray()) continue;
    for (size_t k = 0; k < list.ArrayLen(); ++k) {
      const tinygltf::Value& v = list.Get(int(k));
      names.push_back(v.IsString() ? v.Get<std::string>() : "");
    }
    return names;
  }
  return names;
}

// What a part is made of, from its names: eyes, teeth and lashes shade as
// such; everything else as skin.
FaceMaterial materialOf(const std::string& names) {
  const std::string n = lower(names);
  auto has = [&](const char* w) { return n.find(w) != std::string::npos; };
  if (has("teeth") || has("tooth")) return FaceMaterial::kTeeth;
  if (has("lash") || has("brow")) return FaceMaterial::kLash;
  if (has("hair")) return FaceMaterial::kHair;
  if (has("iris") || has("pupil")) return FaceMaterial::kIris;
  if (has("eye")) return FaceMaterial::kSclera;
  if (has("tongue") || has("gum") || has("mouth")) return FaceMaterial::kMouthInterior;
  return FaceMaterial::kSkin;
}

uint8_t toSrgb8(float linear) {
  const float c = std::clamp(linear, 0.0f, 1.0f);
  const float s = c <= 0.0031308f ? 12.92f * c : 1.055f * std::pow(c, 1.0f / 2.4f) - 0.055f;
  return uint8_t(std::lround(s * 255.0f));
}

float fromSrgb8(uint8_t v) {
  const float c = float(v) / 255.0f;
  return c <= 0.04045f ? c / 12.92f : std::pow((c + 0.055f) / 1.055f, 2.4f);
}

// One base-colour image (or a flat colour) in the model's one texture.
struct Tile {
  int image = -1;                         // -1: a flat colour
  Eigen::Vector4d factor{1, 1, 1, 1};     // baseColorFactor, linear
  int x0 = 0, width = 0, height = 0;
  std::vector<uint8_t> rgb;               // sRGB, row 0 at the top (glTF's v = 0)
};

Tile makeTile(const std::string& path, const tinygltf::Model& m, int image, const Eigen::Vector4d& factor) {
  Tile t;
  t.image = image, t.factor = factor;
  const bool plain = (factor.head<3>().array() == 1.0).all();
  if (image < 0) {
    t.width = t.height = 4;
    const uint8_t c[3] = {toSrgb8(float(factor[0])), toSrgb8(float(factor[1])), toSrgb8(float(factor[2]))};
    for (int i = 0; i < 16; ++i) t.rgb.insert(t.rgb.end(), c, c + 3);
    return t;
  }
  const tinygltf::Image& im = m.images.at(size_t(image));
  const int comps = im.component, bytes = im.bits == 16 ? 2 : 1;
  if (im.image.empty() || im.width <= 0 || im.height <= 0 || comps < 1 || comps > 4 ||
      im.image.size() < size_t(im.width) * size_t(im.height) * size_t(comps * bytes)) {
    fail("{}: its base-colour image {} ({}) could not be decoded", path, image, im.uri.empty() ? im.name : im.uri);
  }
  t.width = im.width, t.height = im.height;
  t.rgb.resize(size_t(im.width) * size_t(im.height) * 3);
  for (size_t p = 0; p < size_t(im.width) * size_t(im.height); ++p) {
    for (int c = 0; c < 3; ++c) {
      const size_t at = (p * size_t(comps) + size_t(comps < 3 ? 0 : c)) * size_t(bytes);
      // 16-bit PNGs are big-endian in the file, decoded to native order by stb.
      uint8_t v = bytes == 1 ? im.image[at] : uint8_t([&] { uint16_t x; std::memcpy(&x, &im.image[at], 2); return x >> 8; }());
      // The factor multiplies the colour in linear light (glTF 2.0 3.9.2).
      if (!plain) v = toSrgb8(fromSrgb8(v) * float(factor[c]));
      t.rgb[p * 3 + size_t(c)] = v;
    }
  }
  return t;
}

// The files a .gltf names (buffers, images beside it) read by posetalk's one
// rule for inputs, not tinygltf's defaults: those open a FIFO to see that it
// exists (and wait forever for a writer), and read a folder as a file of the
// size lseek claims for it (2^63 bytes on ext4: std::bad_alloc). The first
// refusal is kept for the error message (tinygltf's own would wrap it).
bool fileExists(const std::string& path, void*) {
  std::error_code ec;
  return fs::exists(path, ec);
}

std::string expandNothing(const std::string& path, void*) { return path; }

bool readNamedFile(std::vector<unsigned char>* out, std::string* err, const std::string& path, void* problem) {
  try {
    const std::string bytes = readRegularFile(path, "buffer or image file");
    out->assign(bytes.begin(), bytes.end());
    return true;
  } catch (const Error& e) {
    auto* first = static_cast<std::string*>(problem);
    if (first->empty()) *first = e.what();
    if (err) *err += e.what();
    return false;
  }
}

bool writeNothing(std::string* err, const std::string& path, const std::vector<unsigned char>&, void*) {
  if (err) *err += path + ": the importer writes no files";
  return false;
}

// One mesh instance in the scene: a node, its mesh, the per-vertex
// transform it gets (the node's world matrix, or its skin's).
struct Instance {
  int node = -1, mesh = -1, skin = -1;
  Eigen::Matrix4d world;
};

}  // namespace

bool isGltfPath(const std::string& path) {
  const std::string ext = lower(fs::path(path).extension().string());
  return ext == ".glb" || ext == ".gltf";
}

BlendshapeMap readBlendshapeMap(const std::string& path) {
  const std::string text = readRegularFile(path, "blendshape map (JSON)");
  json j;
  try {
    j = json::parse(text);
  } catch (const json::exception& e) {
    for (const char* word : {"NaN", "Infinity"}) {
      if (text.find(word) != std::string::npos) {
        fail("{}: holds {}, which is not a number JSON can hold: a weight must be a finite number", path, word);
      }
    }
    fail("{}: not valid JSON ({})", path, jsonProblem(e));
  }
  if (!j.is_object()) fail("{}: expected an object {{\"their name\": \"ARKit name\", ...}}, got {}", path, shortJson(j));
  BlendshapeMap map;
  map.path = path;
  auto known = [&](const std::string& theirs, const std::string& ours) {
    if (!drivenThroughArkit(ours)) {
      fail("{}: \"{}\" maps to \"{}\", which is not an ARKit blendshape name (jawOpen, mouthClose, eyeBlinkLeft, ...)",
           path, theirs, ours);
    }
    const std::string arkit = arkitBlendshapeName(ours);
    return arkit.empty() ? ours : arkit;
  };
  for (const auto& [theirs, value] : j.items()) {
    std::vector<std::pair<std::string, float>> to;
    if (value.is_string()) {
      to.push_back({known(theirs, value.get<std::string>()), 1.0f});
    } else if (value.is_object()) {
      for (const auto& [ours, w] : value.items()) {
        if (!w.is_number() || !std::isfinite(w.get<double>())) {
          fail("{}: \"{}\" -> \"{}\": the weight {} is not a finite number", path, theirs, ours, shortJson(w));
        }
        to.push_back({known(theirs, ours), w.get<float>()});
      }
      if (to.empty()) fail("{}: \"{}\" maps to an empty object (give null to leave the target out)", path, theirs);
    } else if (!value.is_null()) {
      fail("{}: \"{}\": expected an ARKit name, an object of weights or null, got {}", path, theirs, shortJson(value));
    }
    map.entries.push_back({theirs, to});
  }
  return map;
}

MorphableModel importGltf(const std::string& path, const BlendshapeMap* map) {
  const std::string bytes = readRegularFile(path, "glTF file");
  const bool binary = bytes.size() >= 4 && bytes.compare(0, 4, "glTF") == 0;
  if (!binary && lower(fs::path(path).extension().string()) == ".glb") {
    fail("{}: not a glTF binary (.glb files start with \"glTF\")", path);
  }
  checkRequiredExtensions(path, binary ? glbJson(path, bytes) : bytes, binary);

  tinygltf::TinyGLTF loader;
  std::string namedFileProblem;
  loader.SetFsCallbacks({&fileExists, &expandNothing, &readNamedFile, &writeNothing, &namedFileProblem});
  tinygltf::Model m;
  std::string err, warn;
  const std::string base = fs::path(path).parent_path().string();
  const bool ok = binary ? loader.LoadBinaryFromMemory(&m, &err, &warn, reinterpret_cast<const unsigned char*>(bytes.data()),
                                                        unsigned(bytes.size()), base)
                         : loader.LoadASCIIFromString(&m, &err, &warn, bytes.data(), unsigned(bytes.size()), base);
  if (!ok && !namedFileProblem.empty()) fail("{}: a file it names: {}", path, namedFileProblem);
  if (!ok) fail("{}: not a readable glTF 2.0 file ({})", path, oneLine(err.empty() ? "tinygltf gave no reason" : err));
  if (m.meshes.empty()) fail("{}: has no mesh (posetalk imports a head mesh with morph targets)", path);

  // The scene's nodes and their world transforms.
  std::vector<int> parent(m.nodes.size(), -1);
  for (size_t n = 0; n < m.nodes.size(); ++n) {
    for (int c : m.nodes[n].children) {
      if (c < 0 || size_t(c) >= m.nodes.size() || parent[size_t(c)] >= 0) fail("{}: node {} has a bad child {}", path, n, c);
      parent[size_t(c)] = int(n);
    }
  }
  std::vector<Eigen::Matrix4d> world(m.nodes.size());
  std::vector<bool> known(m.nodes.size(), false);
  // Iterative, parents first: a chain of many nodes must not exhaust the stack.
  auto worldOf = [&](int node, size_t) -> const Eigen::Matrix4d& {
    std::vector<int> chain;
    for (int n = node; n >= 0 && !known[size_t(n)]; n = parent[size_t(n)]) {
      if (chain.size() > m.nodes.size()) fail("{}: its node hierarchy has a cycle", path);
      chain.push_back(n);
    }
    for (auto n = chain.rbegin(); n != chain.rend(); ++n) {
      const Eigen::Matrix4d local = localMatrix(m.nodes[size_t(*n)]);
      const int up = parent[size_t(*n)];
      world[size_t(*n)] = up < 0 ? local : Eigen::Matrix4d(world[size_t(up)] * local);
      known[size_t(*n)] = true;
    }
    return world[size_t(node)];
  };
  std::vector<int> roots;
  if (!m.scenes.empty()) {
    const size_t s = m.defaultScene >= 0 && size_t(m.defaultScene) < m.scenes.size() ? size_t(m.defaultScene) : 0;
    roots = m.scenes[s].nodes;
  } else {
    for (size_t n = 0; n < m.nodes.size(); ++n) {
      if (parent[n] < 0) roots.push_back(int(n));
    }
  }
  std::vector<Instance> instances;
  std::vector<int> stack(roots.rbegin(), roots.rend());
  std::set<int> visited;
  while (!stack.empty()) {
    const int n = stack.back();
    stack.pop_back();
    if (n < 0 || size_t(n) >= m.nodes.size() || !visited.insert(n).second) continue;
    const tinygltf::Node& node = m.nodes[size_t(n)];
    if (node.mesh >= 0) {
      if (size_t(node.mesh) >= m.meshes.size()) fail("{}: node {} names mesh {}, which is not in the file", path, n, node.mesh);
      instances.push_back({n, node.mesh, node.skin, worldOf(n, 0)});
    }
    for (auto c = node.children.rbegin(); c != node.children.rend(); ++c) stack.push_back(*c);
  }
  if (instances.empty()) fail("{}: no node of its scene shows a mesh", path);

  bool anyTargets = false, anySkin = false;
  // What the scene's instances add up to, bounded before any is read: a
  // mesh shown by many nodes is read once per node.
  size_t sceneVertices = 0, targetValues = 0;
  for (const Instance& i : instances) {
    for (const tinygltf::Primitive& p : m.meshes[size_t(i.mesh)].primitives) {
      anyTargets |= !p.targets.empty();
      anySkin |= i.skin >= 0 || p.attributes.count("JOINTS_0");
      // (An accessor declaring more than kMaxElements is refused by name when read.)
      const auto pos = p.attributes.find("POSITION");
      const size_t declared = pos != p.attributes.end() && pos->second >= 0 && size_t(pos->second) < m.accessors.size()
                                  ? m.accessors[size_t(pos->second)].count
                                  : 0;
      const size_t nv = declared <= kMaxElements ? declared : 0;
      sceneVertices += nv;
      targetValues += 3 * nv * std::min(p.targets.size(), kMaxBasisValues);
      if (sceneVertices > kMaxElements) {
        fail("{}: its scene shows more than {} vertices (its meshes once per node that shows them), more than posetalk reads", path,
             kMaxElements);
      }
      if (targetValues > kMaxBasisValues) {
        fail("{}: its morph targets move more than {} values (3 x vertices x targets, over the nodes that show them), more than posetalk reads", path,
             kMaxBasisValues);
      }
    }
  }
  if (!anyTargets && anySkin) {
    fail("{}: a skinned rig without morph targets; posetalk drives a face through morph targets (blendshapes, e.g. "
         "ARKit's 52), not bones", path);
  }
  if (!anyTargets) fail("{}: its meshes have no morph targets (posetalk drives a face through them: ARKit-named blendshapes)", path);

  // Their names to posetalk's modes.
  std::map<std::string, std::vector<std::pair<std::string, float>>> mapped;
  if (map) {
    for (const auto& [theirs, to] : map->entries) mapped[theirs] = to;
    std::set<std::string> present;
    for (const Instance& i : instances) {
      for (const std::string& n : targetNames(m.meshes[size_t(i.mesh)])) present.insert(n);
    }
    for (const auto& [theirs, to] : map->entries) {
      if (!present.count(theirs)) {
        std::string list;
        for (const std::string& n : present) list += (list.empty() ? "" : ", ") + n;
        fail("{}: \"{}\" names no morph target of {} (it has: {})", map->path, theirs, path, list.size() > 200 ? list.substr(0, 200) + "..." : list);
      }
    }
  }
  MorphableModel model;
  std::map<std::string, int> modeIndex;
  auto modeOf = [&](const std::string& name) {
    auto [it, added] = modeIndex.emplace(name, int(model.expressionNames.size()));
    if (added) model.expressionNames.push_back(name);
    return it->second;
  };

  // Geometry, mesh by mesh; deltas are gathered per mode and vertex.
  std::vector<double> positions;
  std::vector<float> gltfUvs;                        // glTF's (v down); -1 where none
  std::vector<int> vertexTile;                       // per vertex
  std::vector<Eigen::Vector3f> colours;              // COLOR_0 x factor, linear
  std::vector<float> gloss;                          // _GLOSS (posetalk's export), 1 where none
  bool anyGloss = false;
  std::vector<std::map<int, Eigen::Vector3d>> deltas;  // per mode: vertex -> mm
  std::vector<Tile> tiles;
  std::map<std::pair<int, std::vector<double>>, int> tileOf;
  bool textured = false;
  Reader read(path, m);
  size_t targetCount = 0;
  std::set<std::string> meshNames;
  for (const Instance& inst : instances) {
    const tinygltf::Mesh& mesh = m.meshes[size_t(inst.mesh)];
    const std::string meshName = mesh.name.empty() ? fmt::format("mesh {}", inst.mesh) : "mesh " + mesh.name;
    meshNames.insert(meshName);
    const std::vector<std::string> names = targetNames(mesh);
    size_t targets = 0;
    for (size_t p = 0; p < mesh.primitives.size(); ++p) {
      const size_t t = mesh.primitives[p].targets.size();
      if (p > 0 && t != targets) {
        fail("{}: {}: primitive 0 has {} morph targets, primitive {} has {} (glTF wants the same number in every "
             "primitive of a mesh)", path, meshName, targets, p, t);
      }
      targets = t;
    }
    if (!mesh.weights.empty() && mesh.weights.size() != targets) {
      fail("{}: {}: {} default weights for {} morph targets", path, meshName, mesh.weights.size(), targets);
    }
    // The default weights (the node's, else the mesh's) are the face a viewer
    // shows at rest: they are baked into the rest shape, from which the modes
    // then move.
    const std::vector<double>& defaults = !m.nodes[size_t(inst.node)].weights.empty() ? m.nodes[size_t(inst.node)].weights : mesh.weights;
    if (!defaults.empty() && defaults.size() != targets) {
      fail("{}: {}: node {} has {} default weights for {} morph targets", path, meshName, inst.node, defaults.size(), targets);
    }
    for (double w : defaults) {
      if (!std::isfinite(w)) fail("{}: {}: a default weight is not a finite number", path, meshName);
    }
    if (targets > 0 && names.size() != targets) {
      if (names.empty()) fail("{}: {}: its {} morph targets have no names (mesh.extras.targetNames), so none can be driven", path, meshName, targets);
      fail("{}: {}: names {} morph targets (extras.targetNames), its primitives have {}", path, meshName, names.size(), targets);
    }
    targetCount += targets;
    // Target k of this mesh drives these modes with these weights.
    std::vector<std::vector<std::pair<int, float>>> drives(targets);
    std::map<std::string, size_t> automatic;
    for (size_t k = 0; k < targets; ++k) {
      const auto it = mapped.find(names[k]);
      if (it != mapped.end()) {
        for (const auto& [ours, w] : it->second) drives[k].push_back({modeOf(ours), w});
        continue;
      }
      const std::string arkit = arkitBlendshapeName(names[k]);
      const std::string ours = arkit.empty() ? names[k] : arkit;
      if (ours.empty()) fail("{}: {}: morph target {} has an empty name", path, meshName, k);
      const auto [prev, fresh] = automatic.emplace(ours, k);
      if (!fresh) {
        fail("{}: {}: morph targets \"{}\" and \"{}\" are both {}; a --blendshape-map says which is which (null leaves one "
             "out)", path, meshName, names[prev->second], names[k], ours);
      }
      drives[k].push_back({modeOf(ours), 1.0f});
    }
    deltas.resize(model.expressionNames.size());

    // A skinned mesh ignores its node's transform (glTF 2.0 3.7.3): its
    // vertices follow its joints, here in the scene's rest pose.
    std::vector<Eigen::Matrix4d> jointMatrices;
    if (inst.skin >= 0) {
      if (size_t(inst.skin) >= m.skins.size()) fail("{}: node {} names skin {}, which is not in the file", path, inst.node, inst.skin);
      const tinygltf::Skin& skin = m.skins[size_t(inst.skin)];
      std::vector<float> ibm;
      if (skin.inverseBindMatrices >= 0) ibm = read.floats(skin.inverseBindMatrices, 16, "skin " + std::to_string(inst.skin) + "'s inverse bind matrices");
      if (!ibm.empty() && ibm.size() != skin.joints.size() * 16) fail("{}: skin {}: inverse bind matrices do not match its joints", path, inst.skin);
      for (size_t j = 0; j < skin.joints.size(); ++j) {
        const int joint = skin.joints[j];
        if (joint < 0 || size_t(joint) >= m.nodes.size()) fail("{}: skin {} names a joint {} that is not a node", path, inst.skin, joint);
        Eigen::Matrix4d inverse = Eigen::Matrix4d::Identity();
        if (!ibm.empty()) inverse = Eigen::Map<const Eigen::Matrix4f>(&ibm[j * 16]).cast<double>();
        jointMatrices.push_back(worldOf(joint, 0) * inverse);
      }
    }

    for (size_t p = 0; p < mesh.primitives.size(); ++p) {
      const tinygltf::Primitive& prim = mesh.primitives[p];
      const std::string where = fmt::format("{} primitive {}", meshName, p);
      if (prim.mode != TINYGLTF_MODE_TRIANGLES && prim.mode != -1) {
        if (prim.mode == TINYGLTF_MODE_POINTS || prim.mode == TINYGLTF_MODE_LINE || prim.mode == TINYGLTF_MODE_LINE_LOOP ||
            prim.mode == TINYGLTF_MODE_LINE_STRIP) {
          continue;  // points and lines show no surface
        }
        if (prim.mode != TINYGLTF_MODE_TRIANGLE_STRIP && prim.mode != TINYGLTF_MODE_TRIANGLE_FAN) {
          fail("{}: {}: unknown primitive mode {}", path, where, prim.mode);
        }
      }
      const auto pos = prim.attributes.find("POSITION");
      if (pos == prim.attributes.end()) fail("{}: {}: has no POSITION", path, where);
      const std::vector<float> xyz = read.floats(pos->second, 3, where + " POSITION");
      const size_t nv = xyz.size() / 3, first = positions.size() / 3;

      // Per-vertex transforms.
      std::vector<Eigen::Matrix4d> transform;
      if (!jointMatrices.empty() && prim.attributes.count("JOINTS_0") && prim.attributes.count("WEIGHTS_0")) {
        const std::vector<float> joints = read.floats(prim.attributes.at("JOINTS_0"), 4, where + " JOINTS_0");
        const std::vector<float> weights = read.floats(prim.attributes.at("WEIGHTS_0"), 4, where + " WEIGHTS_0");
        if (joints.size() != xyz.size() / 3 * 4 || weights.size() != joints.size()) fail("{}: {}: JOINTS_0 or WEIGHTS_0 do not match POSITION", path, where);
        transform.resize(nv, Eigen::Matrix4d::Zero());
        for (size_t v = 0; v < nv; ++v) {
          double sum = 0;
          for (int c = 0; c < 4; ++c) {
            const double w = weights[v * 4 + size_t(c)];
            if (w == 0) continue;
            // Checked as read (any component type, normalized or not) before it
            // becomes an index: a negative or huge one converts to no size.
            const float joint = joints[v * 4 + size_t(c)];
            if (!(joint >= 0 && joint < float(jointMatrices.size())) || joint != std::floor(joint)) {
              fail("{}: {}: a vertex names joint {} of {}", path, where, joint, jointMatrices.size());
            }
            const auto j = size_t(joint);
            transform[v] += w * jointMatrices[j];
            sum += w;
          }
          transform[v] = sum > 0 ? Eigen::Matrix4d(transform[v] / sum) : inst.world;
        }
      }
      auto at = [&](size_t v) -> const Eigen::Matrix4d& { return transform.empty() ? inst.world : transform[v]; };
      for (size_t v = 0; v < nv; ++v) {
        const Eigen::Vector4d q = at(v) * Eigen::Vector4d(xyz[3 * v], xyz[3 * v + 1], xyz[3 * v + 2], 1.0);
        for (int c = 0; c < 3; ++c) positions.push_back(kMillimetresPerMetre * q[c]);
      }
      for (size_t k = 0; k < prim.targets.size(); ++k) {
        const auto t = prim.targets[k].find("POSITION");
        if (t == prim.targets[k].end()) continue;  // a target that moves normals only
        if (read.count(t->second) != nv) {
          fail("{}: {}: morph target {} (\"{}\") has {} positions, the primitive {}", path, where, k, names[k], read.count(t->second), nv);
        }
        const std::vector<float> d = read.floats(t->second, 3, fmt::format("{} morph target {}", where, k));
        for (size_t v = 0; v < nv; ++v) {
          if (d[3 * v] == 0 && d[3 * v + 1] == 0 && d[3 * v + 2] == 0) continue;
          const Eigen::Vector3d moved = kMillimetresPerMetre * (at(v).topLeftCorner<3, 3>() * Eigen::Vector3d(d[3 * v], d[3 * v + 1], d[3 * v + 2]));
          if (!defaults.empty() && defaults[k] != 0) {
            for (int c = 0; c < 3; ++c) positions[3 * (first + v) + size_t(c)] += defaults[k] * moved[c];
          }
          for (const auto& [mode, w] : drives[k]) {
            auto [it, added] = deltas[size_t(mode)].emplace(first + v, Eigen::Vector3d::Zero());
            it->second += double(w) * moved;
          }
        }
      }

      // The base colour: a texture through TEXCOORD_n, a factor, vertex colours.
      const tinygltf::Material* mat = prim.material >= 0 && size_t(prim.material) < m.materials.size() ? &m.materials[size_t(prim.material)] : nullptr;
      Eigen::Vector4d factor(1, 1, 1, 1);
      int image = -1, texCoord = 0;
      if (mat) {
        const auto& f = mat->pbrMetallicRoughness.baseColorFactor;
        if (f.size() == 4) factor = Eigen::Vector4d(f[0], f[1], f[2], f[3]);
        const int tex = mat->pbrMetallicRoughness.baseColorTexture.index;
        if (tex >= 0) {
          if (size_t(tex) >= m.textures.size()) fail("{}: {}: its material names texture {}, which is not in the file", path, where, tex);
          image = m.textures[size_t(tex)].source;
          if (image < 0 || size_t(image) >= m.images.size()) {
            fail("{}: {}: its base-colour texture has no image posetalk reads (a KTX2 or WebP one needs its extension)", path, where);
          }
          texCoord = mat->pbrMetallicRoughness.baseColorTexture.texCoord;
        }
      }
      const auto uvAttr = prim.attributes.find("TEXCOORD_" + std::to_string(texCoord));
      if (image >= 0 && uvAttr == prim.attributes.end()) image = -1;  // a texture it cannot map
      std::vector<float> uv;
      if (image >= 0) {
        uv = read.floats(uvAttr->second, 2, where + " TEXCOORD_" + std::to_string(texCoord));
        if (uv.size() != nv * 2) fail("{}: {}: {} texture coordinates for {} vertices", path, where, uv.size() / 2, nv);
        textured = true;
      }
      const std::pair<int, std::vector<double>> key{image, {factor[0], factor[1], factor[2]}};
      auto [tile, fresh] = tileOf.emplace(key, int(tiles.size()));
      if (fresh) {
        Tile t;
        t.image = image, t.factor = factor;
        tiles.push_back(t);
      }
      for (size_t v = 0; v < nv; ++v) {
        gltfUvs.push_back(image >= 0 ? uv[2 * v] : 0.5f);
        gltfUvs.push_back(image >= 0 ? uv[2 * v + 1] : 0.5f);
        vertexTile.push_back(tile->second);
      }
      std::vector<float> rgb;
      if (const auto c = prim.attributes.find("COLOR_0"); c != prim.attributes.end()) {
        const int n = read.components(c->second);
        const std::vector<float> raw = read.floats(c->second, n == 4 ? 4 : 3, where + " COLOR_0");
        for (size_t v = 0; v < nv && raw.size() == nv * size_t(n); ++v) rgb.insert(rgb.end(), &raw[v * size_t(n)], &raw[v * size_t(n)] + 3);
      }
      if (const auto g = prim.attributes.find("_GLOSS"); g != prim.attributes.end()) {
        const std::vector<float> values = read.floats(g->second, 1, where + " _GLOSS");
        if (values.size() != nv) fail("{}: {}: {} _GLOSS values for {} vertices", path, where, values.size(), nv);
        gloss.insert(gloss.end(), values.begin(), values.end());
        anyGloss = true;
      } else {
        gloss.insert(gloss.end(), nv, 1.0f);
      }
      for (size_t v = 0; v < nv; ++v) {
        Eigen::Vector3f c = factor.head<3>().cast<float>();
        if (!rgb.empty()) c = c.cwiseProduct(Eigen::Vector3f(rgb[3 * v], rgb[3 * v + 1], rgb[3 * v + 2]));
        colours.push_back(c);
      }

      // Triangles, counter-clockwise from outside as glTF's; a mirroring
      // transform (negative determinant) turns them, so they are turned back.
      std::vector<uint32_t> index;
      if (prim.indices >= 0) {
        for (uint32_t i : read.indices(prim.indices, where + " indices")) {
          if (size_t(i) >= nv) fail("{}: {}: an index {} past its {} vertices", path, where, i, nv);
          index.push_back(i);
        }
      } else {
        for (size_t v = 0; v < nv; ++v) index.push_back(uint32_t(v));
      }
      std::vector<uint32_t> tri;
      if (prim.mode == TINYGLTF_MODE_TRIANGLE_STRIP) {
        for (size_t i = 2; i < index.size(); ++i) {
          if (i % 2 == 0) tri.insert(tri.end(), {index[i - 2], index[i - 1], index[i]});
          else tri.insert(tri.end(), {index[i - 1], index[i - 2], index[i]});
        }
      } else if (prim.mode == TINYGLTF_MODE_TRIANGLE_FAN) {
        for (size_t i = 2; i < index.size(); ++i) tri.insert(tri.end(), {index[0], index[i - 1], index[i]});
      } else {
        if (index.size() % 3 != 0) fail("{}: {}: {} indices, not a whole number of triangles", path, where, index.size());
        tri = index;
      }
      const bool mirrored = inst.world.topLeftCorner<3, 3>().determinant() < 0 && transform.empty();
      const std::string partNames = mesh.name + " " + m.nodes[size_t(inst.node)].name + " " + (mat ? mat->name : "");
      const FaceMaterial material = materialOf(partNames);
      for (size_t i = 0; i + 2 < tri.size(); i += 3) {
        const uint32_t a = uint32_t(first) + tri[i], b = uint32_t(first) + tri[i + 1], c = uint32_t(first) + tri[i + 2];
        if (mirrored) model.triangles.insert(model.triangles.end(), {a, c, b});
        else model.triangles.insert(model.triangles.end(), {a, b, c});
        model.materials.push_back(material);
      }
    }
  }
  const size_t nv = positions.size() / 3;
  if (model.triangles.empty()) fail("{}: its meshes have no triangles", path);

  model.mean.resize(Eigen::Index(3 * nv));
  for (size_t i = 0; i < 3 * nv; ++i) model.mean[Eigen::Index(i)] = float(positions[i]);
  model.identityBasis.resize(Eigen::Index(3 * nv), 0);
  // Dense: every mode holds every vertex, a map's split targets included.
  if (3 * nv * model.expressionNames.size() > kMaxBasisValues) {
    fail("{}: {} vertices x {} modes, more shape values than posetalk reads ({})", path, nv, model.expressionNames.size(), kMaxBasisValues);
  }
  model.expressionBasis = Eigen::MatrixXf::Zero(Eigen::Index(3 * nv), Eigen::Index(model.expressionNames.size()));
  for (size_t k = 0; k < deltas.size(); ++k) {
    for (const auto& [v, d] : deltas[k]) model.expressionBasis.block<3, 1>(Eigen::Index(3 * v), Eigen::Index(k)) = d.cast<float>();
  }

  // Colour: the textures side by side in one (posetalk's models have one),
  // flat-coloured parts as small tiles of their colour; without any texture,
  // per-vertex albedo.
  if (textured) {
    int width = 0, height = 0;
    for (Tile& t : tiles) {
      t = makeTile(path, m, t.image, t.factor);
      t.x0 = width;
      width += t.width;
      height = std::max(height, t.height);
    }
    if (width > (1 << 15) || height > (1 << 15)) fail("{}: its textures side by side are {}x{}, over posetalk's 32768", path, width, height);
    model.textureWidth = width, model.textureHeight = height;
    model.texture.assign(size_t(width) * size_t(height) * 3, 0);
    for (const Tile& t : tiles) {
      for (int y = 0; y < t.height; ++y) {
        std::memcpy(&model.texture[(size_t(y) * size_t(width) + size_t(t.x0)) * 3], &t.rgb[size_t(y) * size_t(t.width) * 3], size_t(t.width) * 3);
      }
    }
    model.uvs.resize(2 * nv);
    for (size_t v = 0; v < nv; ++v) {
      const Tile& t = tiles[size_t(vertexTile[v])];
      // REPEAT, glTF's default wrap: coordinates outside [0, 1] come back in.
      auto wrap = [](double x) { return x >= 0 && x <= 1 ? x : x - std::floor(x); };
      const double u = wrap(gltfUvs[2 * v]), w = wrap(gltfUvs[2 * v + 1]);
      if (tiles.size() == 1) {
        model.uvs[2 * v] = float(u), model.uvs[2 * v + 1] = float(1.0 - w);  // posetalk's v points up
      } else {
        model.uvs[2 * v] = float((t.x0 + u * t.width) / width);
        model.uvs[2 * v + 1] = float(1.0 - w * t.height / height);
      }
    }
  } else {
    for (const Eigen::Vector3f& c : colours) model.albedo.insert(model.albedo.end(), {c.x(), c.y(), c.z()});
  }
  if (anyGloss) model.gloss = gloss;  // validated with the rest below

  // Regions, from what the modes move (data, not a guess of where a mouth is):
  // the lips are what the lip modes move most, the lower face what the jaw moves.
  auto motionOf = [&](std::initializer_list<const char*> modes) {
    Eigen::VectorXf motion = Eigen::VectorXf::Zero(Eigen::Index(nv));
    for (const char* name : modes) {
      const auto it = modeIndex.find(name);
      if (it == modeIndex.end()) continue;
      for (size_t v = 0; v < nv; ++v) motion[Eigen::Index(v)] += model.expressionBasis.col(it->second).segment<3>(Eigen::Index(3 * v)).norm();
    }
    return motion;
  };
  const Eigen::VectorXf lips = motionOf({"mouthPucker", "mouthFunnel", "mouthRollLower", "mouthRollUpper", "mouthRollIn", "mouthClose"});
  const Eigen::VectorXf jaw = motionOf({"jawOpen"});
  for (size_t v = 0; v < nv; ++v) {
    const auto id = uint32_t(v);
    if (lips.maxCoeff() > 0 && lips[Eigen::Index(v)] >= 0.35f * lips.maxCoeff()) model.regions["lips"].push_back(id);
    if (jaw.maxCoeff() > 0 && jaw[Eigen::Index(v)] >= 0.05f * jaw.maxCoeff()) model.regions["lower_face"].push_back(id);
  }
  for (size_t f = 0; f < model.materials.size(); ++f) {
    const FaceMaterial mt = model.materials[f];
    const char* region = mt == FaceMaterial::kSclera || mt == FaceMaterial::kIris ? "eyes"
                         : mt == FaceMaterial::kTeeth || mt == FaceMaterial::kMouthInterior ? "mouth_interior"
                                                                                              : nullptr;
    if (region) {
      for (int c = 0; c < 3; ++c) model.regions[region].push_back(model.triangles[3 * f + size_t(c)]);
    }
  }
  for (auto& [name, ids] : model.regions) {
    std::sort(ids.begin(), ids.end());
    ids.erase(std::unique(ids.begin(), ids.end()), ids.end());
  }

  const fs::path file = fs::path(path).filename();
  model.name = file.stem().string();
  int arkit = 0;
  for (const std::string& n : model.expressionNames) arkit += drivenThroughArkit(n);
  model.source = fmt::format("glTF 2.0 avatar imported from {}: {} morph targets in {} meshes, {} modes ({} with ARKit's names){}",
                             file.string(), targetCount, meshNames.size(), model.expressionCount(), arkit,
                             map ? ", blendshape map " + fs::path(map->path).filename().string() : "");
  model.sourceFiles.push_back({file.string(), sha256Hex(bytes)});
  // The files beside a .gltf that it names (a percent-encoded name that is
  // not on disk as written is left out: tinygltf found it decoded).
  std::vector<std::string> uris;
  for (const tinygltf::Buffer& b : m.buffers) uris.push_back(b.uri);
  for (const tinygltf::Image& im : m.images) uris.push_back(im.uri);
  for (const std::string& uri : uris) {
    const fs::path beside = fs::path(base) / uri;
    if (!uri.empty() && !tinygltf::IsDataURI(uri) && fs::is_regular_file(beside)) model.sourceFiles.push_back({uri, sha256File(beside.string())});
  }
  if (map) model.sourceFiles.push_back({fs::path(map->path).filename().string(), sha256File(map->path)});
  model.validate(path);
  model.buildExpressionSpans();
  return model;
}

}  // namespace posetalk
