#include "src/export/gltf_export.h"

#include <stb_image_write.h>
#include <tiny_gltf.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <map>
#include <sstream>
#include <tuple>

#include "src/core/error.h"

#ifndef POSETALK_VERSION
#define POSETALK_VERSION "unknown"
#endif

namespace posetalk {
namespace {

// Builds the one binary buffer of a .glb: every accessor in a buffer view of
// its own, each starting at a multiple of 4 bytes (the glTF rule for
// float and uint32 data).
class BufferBuilder {
 public:
  explicit BufferBuilder(tinygltf::Model& m) : m_(m) {
    m_.buffers.emplace_back();
  }

  int view(const void* bytes, size_t size, int target = 0) {
    std::vector<unsigned char>& data = m_.buffers[0].data;
    data.resize((data.size() + 3) / 4 * 4, 0);
    tinygltf::BufferView v;
    v.buffer = 0;
    v.byteOffset = data.size();
    v.byteLength = size;
    v.target = target;
    const auto* p = static_cast<const unsigned char*>(bytes);
    data.insert(data.end(), p, p + size);
    m_.bufferViews.push_back(v);
    return int(m_.bufferViews.size() - 1);
  }

  // A float accessor of `components`-vectors (1: SCALAR, 3: VEC3, 4: VEC4),
  // with the min and max glTF wants for positions and animation inputs.
  int floats(const std::vector<float>& values, int components, int target, bool withBounds) {
    tinygltf::Accessor a;
    a.bufferView = view(values.data(), values.size() * sizeof(float), target);
    a.componentType = TINYGLTF_COMPONENT_TYPE_FLOAT;
    a.count = values.size() / size_t(components);
    a.type = typeOf(components);
    if (withBounds) bounds(values, components, a);
    m_.accessors.push_back(a);
    return int(m_.accessors.size() - 1);
  }

  // A morph target's POSITION deltas: sparse (the moved vertices' indices
  // and deltas) when that is smaller than all of them; no data at all when
  // nothing moves (glTF reads an accessor without a buffer view as zeros).
  int deltas(const std::vector<float>& values) {
    std::vector<uint32_t> moved;
    std::vector<float> nonzero;
    for (size_t v = 0; v < values.size() / 3; ++v) {
      if (values[3 * v] != 0.0f || values[3 * v + 1] != 0.0f || values[3 * v + 2] != 0.0f) {
        moved.push_back(uint32_t(v));
        nonzero.insert(nonzero.end(), &values[3 * v], &values[3 * v] + 3);
      }
    }
    if (moved.size() * 16 >= values.size() * 4) return floats(values, 3, TINYGLTF_TARGET_ARRAY_BUFFER, true);
    tinygltf::Accessor a;
    a.bufferView = -1;
    a.componentType = TINYGLTF_COMPONENT_TYPE_FLOAT;
    a.count = values.size() / 3;
    a.type = TINYGLTF_TYPE_VEC3;
    bounds(values, 3, a);
    if (!moved.empty()) {
      a.sparse.isSparse = true;
      a.sparse.count = int(moved.size());
      a.sparse.indices.bufferView = view(moved.data(), moved.size() * sizeof(uint32_t));
      a.sparse.indices.byteOffset = 0;
      a.sparse.indices.componentType = TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT;
      a.sparse.values.bufferView = view(nonzero.data(), nonzero.size() * sizeof(float));
      a.sparse.values.byteOffset = 0;
    }
    m_.accessors.push_back(a);
    return int(m_.accessors.size() - 1);
  }

  int indices(const std::vector<uint32_t>& values) {
    tinygltf::Accessor a;
    a.bufferView = view(values.data(), values.size() * sizeof(uint32_t), TINYGLTF_TARGET_ELEMENT_ARRAY_BUFFER);
    a.componentType = TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT;
    a.count = values.size();
    a.type = TINYGLTF_TYPE_SCALAR;
    m_.accessors.push_back(a);
    return int(m_.accessors.size() - 1);
  }

 private:
  static int typeOf(int components) {
    return components == 1 ? TINYGLTF_TYPE_SCALAR
           : components == 2 ? TINYGLTF_TYPE_VEC2
           : components == 3 ? TINYGLTF_TYPE_VEC3
                             : TINYGLTF_TYPE_VEC4;
  }
  // Bounds of the floats as stored, so the validator's check is exact.
  static void bounds(const std::vector<float>& values, int components, tinygltf::Accessor& a) {
    a.minValues.assign(size_t(components), values.empty() ? 0.0 : 1e300);
    a.maxValues.assign(size_t(components), values.empty() ? 0.0 : -1e300);
    for (size_t i = 0; i < values.size(); ++i) {
      const size_t c = i % size_t(components);
      a.minValues[c] = std::min(a.minValues[c], double(values[i]));
      a.maxValues[c] = std::max(a.maxValues[c], double(values[i]));
    }
  }

  tinygltf::Model& m_;
};

// Smooth vertex normals of the neutral face, area-weighted. Vertices split
// along UV seams share a position: their normals are summed together, so a
// seam does not show as a crease.
std::vector<float> vertexNormals(const MorphableModel& model, const std::vector<float>& positions) {
  const size_t n = size_t(model.vertexCount());
  // Double precision: a small triangle's squared area in m^2 underflows a float.
  std::vector<Eigen::Vector3d> sum(n, Eigen::Vector3d::Zero());
  auto at = [&](uint32_t v) { return Eigen::Vector3d(positions[3 * v], positions[3 * v + 1], positions[3 * v + 2]); };
  for (size_t f = 0; f + 2 < model.triangles.size(); f += 3) {
    const uint32_t a = model.triangles[f], b = model.triangles[f + 1], c = model.triangles[f + 2];
    const Eigen::Vector3d area = (at(b) - at(a)).cross(at(c) - at(a));  // twice the area, outward (CCW)
    sum[a] += area, sum[b] += area, sum[c] += area;
  }
  std::map<std::tuple<float, float, float>, Eigen::Vector3d> welded;
  for (size_t v = 0; v < n; ++v) {
    // (Eigen's vectors start uninitialized: the map's default would be garbage.)
    auto [it, added] = welded.try_emplace({positions[3 * v], positions[3 * v + 1], positions[3 * v + 2]}, sum[v]);
    if (!added) it->second += sum[v];
  }
  std::vector<float> normals(3 * n);
  for (size_t v = 0; v < n; ++v) {
    const Eigen::Vector3d& s = welded.at({positions[3 * v], positions[3 * v + 1], positions[3 * v + 2]});
    // A vertex on no triangle (or only degenerate ones) still needs a unit normal.
    const Eigen::Vector3f u = s.norm() > 1e-30 ? Eigen::Vector3f(s.normalized().cast<float>()) : Eigen::Vector3f(0, 0, 1);
    normals[3 * v] = u.x(), normals[3 * v + 1] = u.y(), normals[3 * v + 2] = u.z();
  }
  return normals;
}

std::vector<unsigned char> pngOf(const MorphableModel& model) {
  std::vector<unsigned char> png;
  auto append = [](void* context, void* data, int size) {
    auto* out = static_cast<std::vector<unsigned char>*>(context);
    const auto* p = static_cast<const unsigned char*>(data);
    out->insert(out->end(), p, p + size);
  };
  // Row 0 is the top (v = 1), which glTF's texture coordinates (v down) put first too.
  if (!stbi_write_png_to_func(append, &png, model.textureWidth, model.textureHeight, 3, model.texture.data(),
                              model.textureWidth * 3)) {
    fail("model {}: cannot encode its {}x{} texture as PNG", model.name, model.textureWidth, model.textureHeight);
  }
  return png;
}

}  // namespace

std::string gltfBinary(const MorphableModel& model, const ExportTake& take) {
  take.validate(model, "the take");
  tinygltf::Model m;
  m.asset.version = "2.0";
  m.asset.generator = "posetalk " POSETALK_VERSION;
  BufferBuilder buffer(m);
  const size_t nv = size_t(model.vertexCount());
  const int modes = model.expressionCount();

  // The mesh: the take's neutral face in metres.
  const Eigen::VectorXf neutral = model.evaluate(take.identity, Eigen::VectorXf::Zero(modes));
  std::vector<float> positions(3 * nv);
  for (size_t i = 0; i < 3 * nv; ++i) positions[i] = kMetresPerMillimetre * neutral[Eigen::Index(i)];
  tinygltf::Primitive prim;
  prim.mode = TINYGLTF_MODE_TRIANGLES;
  prim.attributes["POSITION"] = buffer.floats(positions, 3, TINYGLTF_TARGET_ARRAY_BUFFER, true);
  prim.attributes["NORMAL"] = buffer.floats(vertexNormals(model, positions), 3, TINYGLTF_TARGET_ARRAY_BUFFER, false);
  prim.indices = buffer.indices(model.triangles);
  // The gloss map (how much each vertex shines, 1 = the material's own) as
  // an application-specific attribute, which glTF lets a file carry with a
  // leading underscore; posetalk's importer reads it back.
  if (!model.gloss.empty()) prim.attributes["_GLOSS"] = buffer.floats(model.gloss, 1, TINYGLTF_TARGET_ARRAY_BUFFER, false);

  tinygltf::Material material;
  material.name = model.name + "-skin";
  material.pbrMetallicRoughness.metallicFactor = 0.0;
  material.pbrMetallicRoughness.roughnessFactor = 0.6;
  if (!model.uvs.empty()) {
    // posetalk's v points up, glTF's down.
    std::vector<float> uv(model.uvs.size());
    for (size_t v = 0; v < nv; ++v) uv[2 * v] = model.uvs[2 * v], uv[2 * v + 1] = 1.0f - model.uvs[2 * v + 1];
    prim.attributes["TEXCOORD_0"] = buffer.floats(uv, 2, TINYGLTF_TARGET_ARRAY_BUFFER, false);
  }
  if (!model.texture.empty() && !model.uvs.empty()) {
    const std::vector<unsigned char> png = pngOf(model);
    tinygltf::Image image;
    image.name = model.name + "-albedo";
    image.mimeType = "image/png";
    image.bufferView = buffer.view(png.data(), png.size());
    m.images.push_back(image);
    tinygltf::Sampler sampler;
    sampler.magFilter = TINYGLTF_TEXTURE_FILTER_LINEAR;
    sampler.minFilter = TINYGLTF_TEXTURE_FILTER_LINEAR_MIPMAP_LINEAR;
    m.samplers.push_back(sampler);
    tinygltf::Texture texture;
    texture.source = 0;
    texture.sampler = 0;
    m.textures.push_back(texture);
    material.pbrMetallicRoughness.baseColorTexture.index = 0;
  } else if (!model.albedo.empty()) {
    // Linear RGB, as glTF's COLOR_0 is.
    prim.attributes["COLOR_0"] = buffer.floats(model.albedo, 3, TINYGLTF_TARGET_ARRAY_BUFFER, false);
  }
  m.materials.push_back(material);
  prim.material = 0;

  // One morph target per expression mode: its vertex offsets in metres.
  tinygltf::Value::Array targetNames;
  std::vector<float> delta(3 * nv);
  for (int k = 0; k < modes; ++k) {
    const auto col = model.expressionBasis.col(k);
    for (size_t i = 0; i < 3 * nv; ++i) delta[i] = kMetresPerMillimetre * col[Eigen::Index(i)];
    prim.targets.push_back({{"POSITION", buffer.deltas(delta)}});
    targetNames.emplace_back(model.expressionNames[size_t(k)]);
  }
  tinygltf::Mesh mesh;
  mesh.name = model.name;
  mesh.primitives.push_back(prim);
  if (modes > 0) {
    mesh.weights.assign(size_t(modes), 0.0);
    // Not in the core spec, but where Blender, three.js and Babylon.js look
    // for the targets' names.
    tinygltf::Value::Object extras;
    extras["targetNames"] = tinygltf::Value(targetNames);
    mesh.extras = tinygltf::Value(extras);
  }
  m.meshes.push_back(mesh);

  tinygltf::Node head;
  head.name = "head";
  head.mesh = 0;
  const SceneTransform first = headToScene(take.poses[0]);
  head.rotation = {first.rotation.x(), first.rotation.y(), first.rotation.z(), first.rotation.w()};
  head.translation = {first.translation.x(), first.translation.y(), first.translation.z()};
  m.nodes.push_back(head);

  // The animation: key i at i / fps, for the weights, the rotation and the translation.
  const int64_t frames = take.frames();
  std::vector<float> times(static_cast<size_t>(frames)), rotations, translations, weights;
  Eigen::Quaternionf previous = first.rotation;
  for (int64_t i = 0; i < frames; ++i) {
    times[size_t(i)] = float(double(i) / take.fps);
    const SceneTransform t = headToScene(take.poses[size_t(i)]);
    // q and -q are the same rotation; keep neighbours on one side so that
    // slerp between keys takes the short way.
    Eigen::Quaternionf q = t.rotation;
    if (q.dot(previous) < 0) q.coeffs() = -q.coeffs();
    previous = q;
    rotations.insert(rotations.end(), {q.x(), q.y(), q.z(), q.w()});
    translations.insert(translations.end(), {t.translation.x(), t.translation.y(), t.translation.z()});
    const float* e = take.expression(i, modes);
    weights.insert(weights.end(), e, e + modes);
  }
  tinygltf::Animation animation;
  animation.name = "talk";
  const int input = buffer.floats(times, 1, 0, true);
  auto channel = [&](const std::vector<float>& values, int components, const char* path) {
    tinygltf::AnimationSampler s;
    s.input = input;
    s.output = buffer.floats(values, components, 0, false);
    s.interpolation = "LINEAR";
    animation.samplers.push_back(s);
    tinygltf::AnimationChannel c;
    c.sampler = int(animation.samplers.size() - 1);
    c.target_node = 0;
    c.target_path = path;
    animation.channels.push_back(c);
  };
  channel(rotations, 4, "rotation");
  channel(translations, 3, "translation");
  if (modes > 0) channel(weights, 1, "weights");
  m.animations.push_back(animation);

  tinygltf::Scene scene;
  scene.name = "posetalk";
  scene.nodes = {0};
  m.scenes.push_back(scene);
  m.defaultScene = 0;

  std::ostringstream out;
  tinygltf::TinyGLTF writer;
  if (!writer.WriteGltfSceneToStream(&m, out, false, true)) fail("model {}: tinygltf could not write the .glb", model.name);
  return out.str();
}

}  // namespace posetalk
