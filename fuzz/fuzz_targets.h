// What each fuzz target does with one input, shared by the libFuzzer mains
// (fuzz_<format>.cpp, clang with sanitizers) and by the regression test that
// replays the committed corpus through the normal build
// (tests/fuzz_corpus_test.cpp). Each reads the input the way the CLI reads
// that kind of file; only a posetalk::Error may come out.
#pragma once

#include <sstream>
#include <string>
#include <vector>

#include "fuzz/fuzz_common.h"
#include "renderer/scene.h"
#include "src/app/model_info.h"
#include "src/core/npy.h"
#include "src/data/pose_csv.h"
#include "src/data/tracker_import.h"
#include "src/face/gltf_importer.h"
#include "src/face/model_file.h"

namespace posetalk::fuzz {

// NPY arrays (coefficients, features): readNpy, as `render --coeffs` reads them.
inline void npy(const uint8_t* data, size_t size) {
  const std::string path = writeInput(data, size, "input.npy");
  expectOnlyPosetalkErrors([&] { readNpy(path); });
}

// Pose CSVs in OpenFace's columns (`render --motion`, `dataset import --openface`).
inline void poseCsv(const uint8_t* data, size_t size) {
  const std::string path = writeInput(data, size, "poses.csv");
  expectOnlyPosetalkErrors([&] { readPoseCsv(path); });
}

// posetalk's morphable-model files (.ptm), as `--model` loads them.
inline void ptm(const uint8_t* data, size_t size) {
  const std::string path = writeInput(data, size, "model.ptm");
  expectOnlyPosetalkErrors([&] { loadModel(path); });
}

// The headers of the learned models (.pose, .face, .v2v: a magic line and a
// JSON configuration) and .ptm files, as `posetalk model info` reads them
// (no torch: the weights after the header are not loaded).
inline void modelHeader(const uint8_t* data, size_t size) {
  const std::string path = writeInput(data, size, "model.pose");
  expectOnlyPosetalkErrors([&] { describeModelFile(path); });
}

// Deep3DFaceRecon's per-frame coefficient .mat files (MATLAB v5 or v7.3,
// libmatio), as `dataset import --coeffs DIR` reads a folder of them.
inline void deep3dMat(const uint8_t* data, size_t size) {
  static const std::string dir = [] {
    const std::string d = scratch() + "/coeffs";
    std::filesystem::create_directories(d);
    return d;
  }();
  writeInput(data, size, "coeffs/000001.mat");
  expectOnlyPosetalkErrors([&] { readDeep3dCoefficients(dir); });
}

// Scene files and -D overrides, as `render --scene F -D key=value` reads
// them: the input up to a line "--" is the scene JSON, each line after it
// one override.
inline void scene(const uint8_t* data, size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  const size_t split = text.find("\n--\n");
  const std::string json = text.substr(0, split);
  std::vector<std::string> overrides;
  if (split != std::string::npos) {
    std::istringstream rest(text.substr(split + 4));
    for (std::string line; std::getline(rest, line);) overrides.push_back(line);
  }
  const std::string path = writeInput(reinterpret_cast<const uint8_t*>(json.data()), json.size(), "scene.json");
  expectOnlyPosetalkErrors([&] { loadScene(path, overrides); });
}

// glTF 2.0 avatars, as `model import --gltf F [--blendshape-map M]` and
// `--model F` read them. The first byte says what the rest is, so one corpus
// covers tinygltf's binary and JSON loaders and the map reader:
//   0 (mod 3)  a .glb, through loadModelNamed (`--model head.glb`);
//   1          a .gltf (JSON; its buffers and images as data: URIs), the same;
//   2          a blendshape map (JSON) up to a line "--", then the .glb it is
//              applied to: readBlendshapeMap, then importGltf (`model import`).
// Each kind in a folder of its own: a .gltf naming a file beside it finds
// only itself, never another kind's last input (a report must replay alone).
// Returns the model, or throws what the readers throw.
inline MorphableModel importGltfInput(const uint8_t* data, size_t size) {
  static const std::string dir = [] {
    for (const char* d : {"glb", "gltf", "map"}) std::filesystem::create_directories(scratch() + "/" + d);
    return scratch();
  }();
  if (size == 0) fail("{}: an empty fuzz input (no mode byte)", dir);
  const uint8_t* rest = data + 1;
  const size_t n = size - 1;
  switch (data[0] % 3) {
    case 0: return loadModelNamed(writeInput(rest, n, "glb/head.glb"));
    case 1: return loadModelNamed(writeInput(rest, n, "gltf/head.gltf"));
    default: {
      const std::string text(reinterpret_cast<const char*>(rest), n);
      const size_t split = text.find("\n--\n");
      const std::string map = text.substr(0, split), glb = split == std::string::npos ? "" : text.substr(split + 4);
      const BlendshapeMap m = readBlendshapeMap(writeInput(reinterpret_cast<const uint8_t*>(map.data()), map.size(), "map/map.json"));
      return importGltf(writeInput(reinterpret_cast<const uint8_t*>(glb.data()), glb.size(), "map/head.glb"), &m);
    }
  }
}

inline void gltf(const uint8_t* data, size_t size) {
  expectOnlyPosetalkErrors([&] { importGltfInput(data, size); });
}

}  // namespace posetalk::fuzz
