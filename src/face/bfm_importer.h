// Import of Deep3DFaceRecon's BFM_model_front.mat (the Basel Face Model 2009
// front face with the expression basis of Guo et al.) into a MorphableModel,
// read with libmatio: meanshape [3N], idBase [3N, 80], exBase [3N, 64],
// meantex [3N] (0-255), tri [F, 3] and point_buf [N, 8] with 1-based indices.
//
// Units: BFM 2009 is in micrometres and Deep3DFaceRecon stores it divided by
// 1e5, so one stored unit is 100 mm; the importer multiplies by 100.
#pragma once

#include <string>

#include "src/face/morphable_model.h"

namespace posetalk {

constexpr float kBfmUnitMillimetres = 100.0f;

MorphableModel importBfm(const std::string& matPath);

}  // namespace posetalk
