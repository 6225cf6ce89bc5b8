// A take as the trackers that research code downstream already reads would
// have written it, and as a PLY mesh sequence:
//
//   OpenFace 2.0 FeatureExtraction CSV (take.openface.csv): frame, face_id,
//     timestamp, confidence, success, pose_Tx..pose_Tz (mm), pose_Rx..pose_Rz
//     (radians), in OpenFace's camera frame (x right, y down, z forward) and
//     its ", " separators; no AUs, landmarks or gaze. What `dataset import
//     --openface` reads (src/data/pose_csv.h).
//   Deep3DFaceRecon 257-vectors ([frames, 257] .npy, float32): id 0:80,
//     exp 80:144, tex 144:224 (0), angle 224:227, gamma 227:254 (0),
//     trans 254:257, the layout `dataset import --coeffs` reads. id and exp
//     hold the model's coefficients (its first modes, the rest 0): a BFM
//     model's are Deep3DFaceRecon's own; a model with more than 80 identity
//     or 64 expression modes is an Error. angle and trans are in
//     Deep3DFaceRecon's convention: world = Rz Ry Rx * shape + trans, in its
//     units of 100 mm, y up, the camera at z = 10 looking down -z.
//   PLY per frame (frame.####.ply): binary little endian, float x y z in the
//     scene frame of take.h (metres, +y up) plus s t texture coordinates,
//     and the triangles.
#pragma once

#include <string>
#include <vector>

#include "src/export/take.h"

namespace posetalk {

constexpr int kDeep3dVectorSize = 257;

std::string openFaceCsvText(const ExportTake& take);

// Throws Error naming the model if its modes do not fit the 257-vector.
void requireDeep3dFit(const MorphableModel& model);
// [frames, 257], row-major.
std::vector<float> deep3dVectors(const MorphableModel& model, const ExportTake& take);

// The PLY bytes of one frame whose scene vertices (3V, metres) are `vertices`.
std::string plyBinary(const MorphableModel& model, const std::vector<float>& vertices, int64_t frame);

}  // namespace posetalk
