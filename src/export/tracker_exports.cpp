#include "src/export/tracker_exports.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>

#include "src/core/error.h"

namespace posetalk {
namespace {

constexpr int kId = 0, kExp = 80, kAngle = 224, kTrans = 254;
constexpr int kIdDims = 80, kExpDims = 64;
constexpr double kDeep3dUnitMetres = 0.1;  // BFM 2009's micrometres / 1e5 (bfm_importer.h)
constexpr double kDeep3dCameraDistance = 10;

// PLY's binary_little_endian is this machine's order.
static_assert(__BYTE_ORDER__ == __ORDER_LITTLE_ENDIAN__, "the PLY writer copies values as they are in memory");

template <typename T>
void put(std::string& out, T v) {
  out.append(reinterpret_cast<const char*>(&v), sizeof v);
}

}  // namespace

std::string openFaceCsvText(const ExportTake& take) {
  // OpenFace's own header and separators (", "), the columns it writes
  // first; the AUs, landmarks and gaze it writes after are not posetalk's.
  std::string out = "frame, face_id, timestamp, confidence, success, pose_Tx, pose_Ty, pose_Tz, pose_Rx, pose_Ry, pose_Rz\n";
  char row[256];
  for (int64_t i = 0; i < take.frames(); ++i) {
    const HeadPose& p = take.poses[size_t(i)];
    // Micrometres and microradians: finer than OpenFace's own 0.1 mm and
    // 0.001 rad, so that a take survives the file.
    std::snprintf(row, sizeof row, "%lld, 0, %.6f, 1.00, 1, %.4f, %.4f, %.4f, %.6f, %.6f, %.6f\n",
                  static_cast<long long>(i + 1), double(i) / take.fps, double(p.tx), double(p.ty), double(p.tz),
                  double(p.pitch), double(p.yaw), double(p.roll));
    out += row;
  }
  return out;
}

void requireDeep3dFit(const MorphableModel& model) {
  if (model.identityCount() > kIdDims || model.expressionCount() > kExpDims) {
    fail("model {}: its {} identity and {} expression modes do not fit Deep3DFaceRecon's 257-vector (80 and 64)",
         model.name, model.identityCount(), model.expressionCount());
  }
}

std::vector<float> deep3dVectors(const MorphableModel& model, const ExportTake& take) {
  requireDeep3dFit(model);
  const int ni = model.identityCount(), ne = model.expressionCount();
  std::vector<float> out(size_t(take.frames()) * kDeep3dVectorSize, 0.0f);
  for (int64_t i = 0; i < take.frames(); ++i) {
    float* v = &out[size_t(i) * kDeep3dVectorSize];
    for (int k = 0; k < ni; ++k) v[kId + k] = take.identity[k];
    const float* e = take.expression(i, ne);
    for (int k = 0; k < ne; ++k) v[kExp + k] = e[k];
    // Deep3DFaceRecon's world is the scene frame of take.h (y up, z towards
    // the camera) in its units, with the camera moved from the origin to
    // z = 10; its rotation is Rz(c) Ry(b) Rx(a) of angle = (a, b, c).
    const SceneTransform t = headToScene(take.poses[size_t(i)]);
    const Eigen::Matrix3d r = t.rotation.toRotationMatrix().cast<double>();
    v[kAngle + 0] = float(std::atan2(r(2, 1), r(2, 2)));
    v[kAngle + 1] = float(std::asin(std::clamp(-r(2, 0), -1.0, 1.0)));
    v[kAngle + 2] = float(std::atan2(r(1, 0), r(0, 0)));
    const Eigen::Vector3d trans = t.translation.cast<double>() / kDeep3dUnitMetres + Eigen::Vector3d(0, 0, kDeep3dCameraDistance);
    for (int c = 0; c < 3; ++c) v[kTrans + c] = float(trans[c]);
  }
  return out;
}

std::string plyBinary(const MorphableModel& model, const std::vector<float>& vertices, int64_t frame) {
  const bool uv = !model.uvs.empty();
  std::string out = "ply\nformat binary_little_endian 1.0\n";
  out += "comment posetalk: model " + model.name + ", frame " + std::to_string(frame) +
         "; metres, +y up, camera at the origin looking down -z\n";
  out += "element vertex " + std::to_string(model.vertexCount()) + "\n";
  out += "property float x\nproperty float y\nproperty float z\n";
  if (uv) out += "property float s\nproperty float t\n";  // Blender's and MeshLab's names; t up, as OBJ's v
  out += "element face " + std::to_string(model.triangleCount()) + "\n";
  out += "property list uchar uint vertex_indices\nend_header\n";
  out.reserve(out.size() + size_t(model.vertexCount()) * (uv ? 20 : 12) + size_t(model.triangleCount()) * 13);
  for (int v = 0; v < model.vertexCount(); ++v) {
    for (int c = 0; c < 3; ++c) put(out, vertices[size_t(3 * v + c)]);
    if (uv) put(out, model.uvs[size_t(2 * v)]), put(out, model.uvs[size_t(2 * v + 1)]);
  }
  for (size_t f = 0; f + 2 < model.triangles.size(); f += 3) {
    put(out, uint8_t(3));
    for (int c = 0; c < 3; ++c) put(out, model.triangles[f + size_t(c)]);
  }
  return out;
}

}  // namespace posetalk
