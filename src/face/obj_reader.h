// A Wavefront OBJ reader for face-model meshes: positions, texture
// coordinates, polygon faces (any size; v, v/vt, v//vn, v/vt/vn; negative
// indices) and material groups (usemtl). Normals are ignored: the renderer
// interpolates its own.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

namespace posetalk {

struct ObjMesh {
  std::vector<float> positions;  // 3 per vertex
  std::vector<float> uvs;        // 2 per texture coordinate
  // Faces as corners: face f has corners [faceStart[f], faceStart[f+1]).
  std::vector<uint32_t> faceStart{0};
  std::vector<int32_t> cornerVertex, cornerUv;  // 0-based; uv -1 if none
  std::vector<uint16_t> faceMaterial;          // index into materials
  std::vector<std::string> materials;          // "" for faces before any usemtl

  size_t faceCount() const { return faceStart.size() - 1; }
};

// Reads `path`; with positionsOnly, skips everything but "v" lines (for
// blendshape OBJs that share a topology). Throws Error naming file and line.
ObjMesh readObj(const std::string& path, bool positionsOnly = false);

}  // namespace posetalk
