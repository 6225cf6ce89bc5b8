#include "src/face/obj_reader.h"

#include <cstdlib>
#include <cstring>
#include <fstream>
#include <sstream>

#include "src/core/error.h"
#include "src/core/input_file.h"

namespace posetalk {

ObjMesh readObj(const std::string& path, bool positionsOnly) {
  requireRegularFile(path, "OBJ file");
  std::ifstream f(path, std::ios::binary);
  if (!f) fail("{}: cannot be opened", path);
  std::string text((std::istreambuf_iterator<char>(f)), {});
  ObjMesh mesh;
  mesh.materials.push_back("");
  uint16_t material = 0;
  size_t lineNo = 0;
  const char* p = text.c_str();
  const char* end = p + text.size();
  while (p < end) {
    const char* eol = static_cast<const char*>(std::memchr(p, '\n', size_t(end - p)));
    if (!eol) eol = end;
    ++lineNo;
    auto bad = [&](const char* what) { fail("{}:{}: {}", path, lineNo, what); };
    while (p < eol && (*p == ' ' || *p == '\t')) ++p;
    if (eol - p >= 2 && p[0] == 'v' && p[1] == ' ') {
      char* q = const_cast<char*>(p + 2);
      for (int k = 0; k < 3; ++k) {
        char* next = nullptr;
        float x = std::strtof(q, &next);
        if (next == q || next > eol) bad("expected 3 numbers after v");
        mesh.positions.push_back(x);
        q = next;
      }
    } else if (!positionsOnly && eol - p >= 3 && p[0] == 'v' && p[1] == 't' && p[2] == ' ') {
      char* q = const_cast<char*>(p + 3);
      for (int k = 0; k < 2; ++k) {
        char* next = nullptr;
        float x = std::strtof(q, &next);
        if (next == q || next > eol) bad("expected 2 numbers after vt");
        mesh.uvs.push_back(x);
        q = next;
      }
    } else if (!positionsOnly && eol - p >= 2 && p[0] == 'f' && p[1] == ' ') {
      const char* q = p + 2;
      int corners = 0;
      while (q < eol) {
        while (q < eol && (*q == ' ' || *q == '\t' || *q == '\r')) ++q;
        if (q >= eol) break;
        char* next = nullptr;
        long v = std::strtol(q, &next, 10);
        if (next == q) bad("expected a vertex index in f");
        long vt = 0;
        q = next;
        if (q < eol && *q == '/') {
          ++q;
          if (q < eol && *q != '/') {
            vt = std::strtol(q, &next, 10);
            q = next;
          }
          if (q < eol && *q == '/') {  // skip the normal index
            ++q;
            std::strtol(q, &next, 10);
            q = next;
          }
        }
        const long nv = long(mesh.positions.size() / 3), nt = long(mesh.uvs.size() / 2);
        long vi = v > 0 ? v - 1 : nv + v;
        long ti = vt > 0 ? vt - 1 : (vt < 0 ? nt + vt : -1);
        if (vi < 0 || vi >= nv) bad("a face uses a vertex that is not defined");
        if (vt != 0 && (ti < 0 || ti >= nt)) bad("a face uses a texture coordinate that is not defined");
        mesh.cornerVertex.push_back(int32_t(vi));
        mesh.cornerUv.push_back(int32_t(ti));
        ++corners;
      }
      if (corners < 3) bad("a face needs at least 3 corners");
      mesh.faceStart.push_back(uint32_t(mesh.cornerVertex.size()));
      mesh.faceMaterial.push_back(material);
    } else if (!positionsOnly && eol - p > 7 && std::strncmp(p, "usemtl ", 7) == 0) {
      std::string name(p + 7, eol);
      while (!name.empty() && (name.back() == '\r' || name.back() == ' ')) name.pop_back();
      material = 0;
      for (size_t i = 0; i < mesh.materials.size(); ++i) {
        if (mesh.materials[i] == name) material = uint16_t(i);
      }
      if (mesh.materials[material] != name) {
        mesh.materials.push_back(name);
        material = uint16_t(mesh.materials.size() - 1);
      }
    }
    p = eol + 1;
  }
  if (mesh.positions.empty()) fail("{}: no vertices (not an OBJ mesh?)", path);
  return mesh;
}

}  // namespace posetalk
