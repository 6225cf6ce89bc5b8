// Writes the seed corpora of the fuzz targets into fuzz/corpus/<target>/:
// small valid files of each format (and the headers of the shipped models),
// from which libFuzzer mutates. Run from the source tree after a format
// changes: build-fuzz/fuzz/fuzz_make_seeds fuzz/corpus
#include <matio.h>
#include <nlohmann/json.hpp>
#include <stb_image_write.h>

#include <algorithm>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "src/core/npy.h"
#include "src/data/pose_csv.h"
#include "src/face/model_file.h"
#include "src/face/morphable_model.h"

namespace fs = std::filesystem;
using namespace posetalk;

namespace {

void writeText(const fs::path& path, const std::string& text) { std::ofstream(path, std::ios::binary) << text; }

// A tetrahedron with one identity mode and two ARKit-named expression modes.
MorphableModel tinyModel() {
  MorphableModel m;
  m.name = "fuzz-seed";
  m.source = "fuzz/make_seeds.cpp";
  m.mean.resize(12);
  m.mean << 0, 0, 0, 100, 0, 0, 0, 100, 0, 0, 0, 100;
  m.identityBasis = Eigen::MatrixXf::Constant(12, 1, 1.0f);
  m.expressionBasis = Eigen::MatrixXf::Identity(12, 2);
  m.identityNames = {"id0"};
  m.expressionNames = {"jawOpen", "mouthClose"};
  m.triangles = {0, 2, 1, 0, 1, 3, 0, 3, 2, 1, 2, 3};
  m.materials.assign(4, FaceMaterial::kSkin);
  m.albedo.assign(12, 0.5f);
  m.regions["mouth"] = {1, 2};
  return m;
}

// The first two lines (magic and configuration) of a learned model and a few
// bytes of what follows.
std::string headerOf(const fs::path& model) {
  std::ifstream in(model, std::ios::binary);
  std::string magic, config;
  std::getline(in, magic);
  std::getline(in, config);
  std::string weights(64, '\0');
  in.read(weights.data(), std::streamsize(weights.size()));
  weights.resize(size_t(in.gcount()));
  return magic + "\n" + config + "\n" + weights;
}

void writeDeep3dMat(const fs::path& path) {
  mat_t* mat = Mat_CreateVer(path.c_str(), nullptr, MAT_FT_MAT5);
  if (!mat) throw std::runtime_error("cannot write " + path.string());
  auto put = [&](const char* name, size_t n) {
    std::vector<double> v(n);
    for (size_t i = 0; i < n; ++i) v[i] = 0.01 * double(i % 7) - 0.02;
    size_t dims[2] = {1, n};
    matvar_t* var = Mat_VarCreate(name, MAT_C_DOUBLE, MAT_T_DOUBLE, 2, dims, v.data(), 0);
    Mat_VarWrite(mat, var, MAT_COMPRESSION_NONE);
    Mat_VarFree(var);
  };
  put("id", 80), put("exp", 64), put("tex", 80), put("angle", 3), put("gamma", 27), put("trans", 3);
  Mat_Close(mat);
}

// A glTF 2.0 file built by hand, JSON and one binary buffer, so that the
// seeds hold what exporters write but tinygltf's writer does not (sparse
// accessors, quantized attributes) and every byte is chosen here.
class GltfBuilder {
 public:
  nlohmann::json j = {{"asset", {{"version", "2.0"}, {"generator", "posetalk fuzz/make_seeds.cpp"}}}};

  int view(const void* bytes, size_t size) {
    bin_.resize((bin_.size() + 3) / 4 * 4, '\0');
    j["bufferViews"].push_back({{"buffer", 0}, {"byteOffset", bin_.size()}, {"byteLength", size}});
    bin_.append(static_cast<const char*>(bytes), size);
    return int(j["bufferViews"].size() - 1);
  }
  // An accessor over `values` stored as `componentType`; with bounds for POSITION.
  template <class T>
  int accessor(const std::vector<T>& values, int componentType, const char* type, int components, bool normalized = false, bool bounds = false) {
    nlohmann::json a = {{"bufferView", view(values.data(), values.size() * sizeof(T))},
                        {"componentType", componentType}, {"count", values.size() / size_t(components)}, {"type", type}};
    if (normalized) a["normalized"] = true;
    if (bounds) {
      std::vector<double> lo(size_t(components), 1e30), hi(size_t(components), -1e30);
      for (size_t i = 0; i < values.size(); ++i) {
        lo[i % size_t(components)] = std::min(lo[i % size_t(components)], double(values[i]));
        hi[i % size_t(components)] = std::max(hi[i % size_t(components)], double(values[i]));
      }
      a["min"] = lo, a["max"] = hi;
    }
    j["accessors"].push_back(a);
    return int(j["accessors"].size() - 1);
  }

  // The .glb container: header, the JSON chunk padded with spaces, the BIN chunk with zeros.
  std::string glb() {
    finish(false);
    std::string text = j.dump();
    text.resize((text.size() + 3) / 4 * 4, ' ');
    std::string b = bin_;
    b.resize((b.size() + 3) / 4 * 4, '\0');
    std::string out;
    auto u32 = [&](uint32_t v) { out.append(reinterpret_cast<const char*>(&v), 4); };
    out += "glTF";
    u32(2), u32(uint32_t(12 + 8 + text.size() + 8 + b.size()));
    u32(uint32_t(text.size())), u32(0x4E4F534Au), out += text;
    u32(uint32_t(b.size())), u32(0x004E4942u), out += b;
    return out;
  }
  // A .gltf: the buffer as a data: URI, so the file stands alone.
  std::string gltf() {
    finish(true);
    return j.dump() + "\n";
  }

 private:
  void finish(bool dataUri) {
    nlohmann::json buffer = {{"byteLength", bin_.size()}};
    if (dataUri) buffer["uri"] = "data:application/octet-stream;base64," + base64(bin_);
    j["buffers"] = nlohmann::json::array({buffer});
  }
  static std::string base64(const std::string& in) {
    static const char* abc = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    std::string out;
    for (size_t i = 0; i < in.size(); i += 3) {
      uint32_t v = uint32_t(uint8_t(in[i])) << 16;
      if (i + 1 < in.size()) v |= uint32_t(uint8_t(in[i + 1])) << 8;
      if (i + 2 < in.size()) v |= uint32_t(uint8_t(in[i + 2]));
      out += abc[v >> 18 & 63], out += abc[v >> 12 & 63];
      out += i + 1 < in.size() ? abc[v >> 6 & 63] : '=';
      out += i + 2 < in.size() ? abc[v & 63] : '=';
    }
    return out;
  }
  std::string bin_;
};

constexpr int kByte = 5120, kUnsignedByte = 5121, kShort = 5122, kUnsignedShort = 5123, kFloat = 5126;

// A 3 x 3 grid of vertices, 8 cm across (metres, the face towards +z), 8
// triangles counter-clockwise from the front, and glTF's UVs (v down).
struct Grid {
  std::vector<float> positions, uvs;
  std::vector<uint16_t> triangles;
  Grid() {
    for (int r = 0; r < 3; ++r) {
      for (int c = 0; c < 3; ++c) {
        positions.insert(positions.end(), {0.04f * float(c - 1), 0.04f * float(1 - r), 0.05f});
        uvs.insert(uvs.end(), {0.5f * float(c), 0.5f * float(r)});
      }
    }
    for (int r = 0; r < 2; ++r) {
      for (int c = 0; c < 2; ++c) {
        const auto i = uint16_t(r * 3 + c), k = uint16_t(i + 3);
        triangles.insert(triangles.end(), {i, k, uint16_t(i + 1), uint16_t(i + 1), k, uint16_t(k + 1)});
      }
    }
  }
  // A morph target moving the vertices of row `row` (0 at the top) by d.
  std::vector<float> rowMoved(int row, float dx, float dy, float dz) const {
    std::vector<float> d(positions.size(), 0.0f);
    for (int c = 0; c < 3; ++c) d[size_t(3 * (row * 3 + c))] = dx, d[size_t(3 * (row * 3 + c) + 1)] = dy, d[size_t(3 * (row * 3 + c) + 2)] = dz;
    return d;
  }
};

// The grid as a mesh whose targets move its bottom row down (the jaw), its
// middle row up (the lips) and its top row down (a blink), named `names`.
nlohmann::json gridMesh(GltfBuilder& g, const Grid& grid, const std::string& name, const std::vector<std::string>& names, bool uvs) {
  nlohmann::json prim = {{"attributes", {{"POSITION", g.accessor(grid.positions, kFloat, "VEC3", 3, false, true)}}},
                         {"indices", g.accessor(grid.triangles, kUnsignedShort, "SCALAR", 1)}, {"mode", 4}};
  if (uvs) prim["attributes"]["TEXCOORD_0"] = g.accessor(grid.uvs, kFloat, "VEC2", 2);
  const std::vector<std::vector<float>> moves = {grid.rowMoved(2, 0, -0.012f, 0.002f), grid.rowMoved(1, 0, 0.003f, 0),
                                                 grid.rowMoved(0, 0, -0.004f, 0)};
  for (size_t k = 0; k < names.size(); ++k) prim["targets"].push_back({{"POSITION", g.accessor(moves[k], kFloat, "VEC3", 3, false, true)}});
  return {{"name", name}, {"primitives", nlohmann::json::array({prim})}, {"weights", std::vector<double>(names.size(), 0.0)}, {"extras", {{"targetNames", names}}}};
}

// A 2 x 2 RGB PNG (stb_image_write, as compiled into the fuzz build).
std::string tinyPng() {
  const uint8_t rgb[12] = {200, 150, 120, 190, 140, 110, 180, 130, 100, 210, 160, 130};
  std::string png;
  stbi_write_png_to_func([](void* out, void* data, int size) { static_cast<std::string*>(out)->append(static_cast<char*>(data), size_t(size)); },
                         &png, 2, 2, 3, rgb, 6);
  return png;
}

// The glTF seeds; the first byte of each is fuzz_targets.h's gltf() mode.
void writeGltfSeeds(const fs::path& dir) {
  const Grid grid;
  {  // A .glb as editors write it: TRS nodes under a parent, a texture in the buffer, three ARKit names.
    GltfBuilder g;
    g.j["meshes"] = nlohmann::json::array({gridMesh(g, grid, "Head", {"jawOpen", "MouthClose", "eyeBlink_L"}, true)});
    const std::string png = tinyPng();
    g.j["images"] = nlohmann::json::array({{{"bufferView", g.view(png.data(), png.size())}, {"mimeType", "image/png"}}});
    g.j["textures"] = nlohmann::json::array({{{"source", 0}}});
    g.j["materials"] = nlohmann::json::array({{{"name", "skin"}, {"pbrMetallicRoughness", {{"baseColorTexture", {{"index", 0}}}}}}});
    g.j["meshes"][0]["primitives"][0]["material"] = 0;
    g.j["nodes"] = {{{"name", "root"}, {"children", nlohmann::json::array({1})}, {"translation", {0.004, -0.012, 0.006}}},
                    {{"name", "head"}, {"mesh", 0}, {"rotation", {0.0, 0.17, 0.0, 0.985}}, {"scale", {1.1, 1.1, 1.1}}, {"translation", {-0.01, 0.02, 0}}}};
    g.j["scenes"] = nlohmann::json::array({{{"nodes", nlohmann::json::array({0})}}});
    g.j["scene"] = 0;
    writeText(dir / "textured.glb", "0" + g.glb());
  }
  {  // A .gltf (JSON, data: URI): a node matrix, vertex colours and a colour factor, and a
     // second mesh (teeth, a triangle strip) sharing the jawOpen mode.
    GltfBuilder g;
    g.j["meshes"] = nlohmann::json::array({gridMesh(g, grid, "Face", {"JawOpen", "mouthFunnel", "EyeBlinkRight"}, false)});
    std::vector<float> colours;
    for (int v = 0; v < 9; ++v) colours.insert(colours.end(), {0.8f, 0.6f - 0.02f * float(v), 0.5f});
    g.j["meshes"][0]["primitives"][0]["attributes"]["COLOR_0"] = g.accessor(colours, kFloat, "VEC3", 3);
    g.j["meshes"][0]["primitives"][0]["material"] = 0;
    const std::vector<float> teeth = {-0.01f, -0.03f, 0.04f, -0.01f, -0.035f, 0.04f, 0.01f, -0.03f, 0.04f, 0.01f, -0.035f, 0.04f};
    const std::vector<float> drop = {0, 0, 0, 0, -0.01f, 0, 0, 0, 0, 0, -0.01f, 0};
    g.j["meshes"].push_back({{"name", "Teeth"},
                             {"primitives", nlohmann::json::array({{{"attributes", {{"POSITION", g.accessor(teeth, kFloat, "VEC3", 3, false, true)}}},
                                              {"targets", nlohmann::json::array({{{"POSITION", g.accessor(drop, kFloat, "VEC3", 3, false, true)}}})},
                                              {"mode", 5}, {"material", 1}}})},
                             {"extras", {{"targetNames", nlohmann::json::array({"jawOpen"})}}}});
    g.j["materials"] = {{{"name", "skin"}, {"pbrMetallicRoughness", {{"baseColorFactor", {0.9, 0.8, 0.7, 1.0}}}}},
                        {{"name", "teeth"}, {"pbrMetallicRoughness", {{"baseColorFactor", {1.0, 1.0, 0.95, 1.0}}}}}};
    g.j["nodes"] = {{{"name", "head"}, {"mesh", 0}, {"children", nlohmann::json::array({1})},
                     {"matrix", {1, 0, 0, 0, 0, 0.98, -0.2, 0, 0, 0.2, 0.98, 0, 0.003, -0.01, 0.002, 1}}},
                    {{"name", "teeth"}, {"mesh", 1}}};
    g.j["scenes"] = nlohmann::json::array({{{"nodes", nlohmann::json::array({0})}}});
    writeText(dir / "colours.gltf", "1" + g.gltf());
  }
  {  // A blendshape map for targets not named as ARKit names them: a rename, weights, one left out.
    GltfBuilder g;
    g.j["meshes"] = nlohmann::json::array({gridMesh(g, grid, "Head", {"MouthOpen", "LipsTogether", "Blink_L"}, false)});
    g.j["nodes"] = nlohmann::json::array({{{"name", "head"}, {"mesh", 0}}});
    const std::string map = R"({"MouthOpen": "jawOpen", "Blink_L": {"eyeBlinkLeft": 1.0, "eyeSquint.L": 0.25}, "LipsTogether": null})";
    writeText(dir / "map.txt", "2" + map + "\n--\n" + g.glb());
  }
  {  // A skinned .glb (the mesh follows two joints, the node's transform ignored) with
     // KHR_mesh_quantization: positions as shorts in millimetres (the joints scale them), a
     // sparse target and a normalized-byte one; a triangle fan without indices.
    GltfBuilder g;
    // The centre, then the corners counter-clockwise from the front.
    const std::vector<int16_t> fan = {0, 0, 50, -30, 30, 50, -30, -30, 50, 30, -30, 50, 30, 30, 50};
    const std::vector<int8_t> close = {0, 0, 0, 0, -20, 0, 0, 20, 0, 0, 20, 0, 0, -20, 0};
    const std::vector<uint8_t> joints = {0, 1, 0, 0, 0, 0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 0, 0, 0, 0};
    const std::vector<uint8_t> weights = {128, 127, 0, 0, 255, 0, 0, 0, 255, 0, 0, 0, 255, 0, 0, 0, 255, 0, 0, 0};
    const std::vector<uint8_t> sparseIndices = {2, 3};  // the lower corners: the jaw
    const std::vector<float> sparseValues = {0, -12, 2, 0, -12, 2};  // millimetres, as the positions
    const std::vector<float> inverseBind = {1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 10, 0, 1};  // the jaw's: back to the neck
    g.j["extensionsUsed"] = g.j["extensionsRequired"] = nlohmann::json::array({"KHR_mesh_quantization"});
    nlohmann::json jaw = {{"componentType", kFloat}, {"count", 5}, {"type", "VEC3"},
                          {"sparse", {{"count", 2}, {"indices", {{"bufferView", g.view(sparseIndices.data(), 2)}, {"componentType", kUnsignedByte}}},
                                      {"values", {{"bufferView", g.view(sparseValues.data(), sparseValues.size() * 4)}}}}}};
    g.j["accessors"].push_back(jaw);
    const int jawAccessor = int(g.j["accessors"].size() - 1);
    nlohmann::json prim = {{"attributes", {{"POSITION", g.accessor(fan, kShort, "VEC3", 3, false, true)},
                                           {"JOINTS_0", g.accessor(joints, kUnsignedByte, "VEC4", 4)},
                                           {"WEIGHTS_0", g.accessor(weights, kUnsignedByte, "VEC4", 4, true)}}},
                           {"targets", {{{"POSITION", jawAccessor}}, {{"POSITION", g.accessor(close, kByte, "VEC3", 3, true)}}}},
                           {"mode", 6}};
    g.j["meshes"] = nlohmann::json::array({{{"name", "Head"}, {"primitives", nlohmann::json::array({prim})}, {"extras", {{"targetNames", {"jawOpen", "mouthClose"}}}}}});
    g.j["skins"] = nlohmann::json::array({{{"joints", {1, 2}}, {"inverseBindMatrices", g.accessor(inverseBind, kFloat, "MAT4", 16)}}});
    g.j["nodes"] = {{{"name", "head"}, {"mesh", 0}, {"skin", 0}, {"translation", {5, 5, 5}}},
                    {{"name", "neck"}, {"children", nlohmann::json::array({2})}, {"scale", {0.001, 0.001, 0.001}}},
                    {{"name", "jaw"}, {"translation", {0, -10, 0}}}};
    g.j["scenes"] = nlohmann::json::array({{{"nodes", {0, 1}}}});
    writeText(dir / "skinned-quantized.glb", "0" + g.glb());
  }
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: fuzz_make_seeds CORPUS_DIR (fuzz/corpus)\n");
    return 2;
  }
  const fs::path out = argv[1], source = fs::path(POSETALK_SOURCE_DIR);
  for (const char* t : {"npy", "pose_csv", "ptm", "model_header", "deep3d_mat", "scene", "gltf"}) fs::create_directories(out / t);

  const std::vector<float> values = {0.0f, 1.5f, -2.0f, 3.25f, 1e-3f, 7.0f};
  writeNpy((out / "npy" / "2x3.npy").string(), values.data(), {2, 3});
  writeNpy((out / "npy" / "6.npy").string(), values.data(), {6});

  std::vector<HeadPose> poses(3);
  for (size_t i = 0; i < poses.size(); ++i) poses[i].tz = 650, poses[i].yaw = 0.05f * float(i), poses[i].pitch = -0.02f;
  writeText(out / "pose_csv" / "three.csv", poseCsvText(poses, 30));
  writeText(out / "pose_csv" / "openface.csv",
            "frame, face_id, timestamp, confidence, success, pose_Tx, pose_Ty, pose_Tz, pose_Rx, pose_Ry, pose_Rz\n"
            "1, 0, 0.000, 0.98, 1, 10.5, -3.2, 640.0, 0.10, -0.05, 0.02\n"
            "2, 0, 0.033, 0.97, 1, 10.7, -3.1, 641.0, 0.11, -0.04, 0.02\n");

  saveModel(tinyModel(), (out / "ptm" / "tetrahedron.ptm").string());
  fs::copy_file(out / "ptm" / "tetrahedron.ptm", out / "model_header" / "tetrahedron.ptm", fs::copy_options::overwrite_existing);
  for (const char* m : {"posegan-ada.pose", "cnn.pose", "pgface.face", "vid2vid-ada.v2v"}) {
    writeText(out / "model_header" / m, headerOf(source / "models" / m));
  }

  writeDeep3dMat(out / "deep3d_mat" / "frame.mat");

  std::ifstream scene(source / "scenes" / "default.json");
  std::stringstream text;
  text << scene.rdbuf();
  writeText(out / "scene" / "default.json", text.str());
  writeText(out / "scene" / "overrides.txt",
            text.str() + "\n--\ncamera.width=64\nsamples=4\nlights.directional=[{\"direction\": [0, 0, 1]}]\n");
  writeText(out / "scene" / "minimal.json", "{\"camera\": {\"width\": 32, \"height\": 32, \"fov_deg\": 30}}\n--\nbackground=[0.1, 0.2, 0.3]\n");
  writeGltfSeeds(out / "gltf");
  std::printf("seeds written to %s\n", out.c_str());
  return 0;
}
