// Import of an ICT-FaceKit folder (the ICT Face Model, MIT licensed) into a
// MorphableModel: generic_neutral_mesh.obj is the mean, identityNNN.obj and
// the ARKit-named expression OBJs are modes (that mesh minus the neutral).
// Quads are triangulated, vertices split along UV seams, centimetres turned
// into millimetres; the kit's transparent eye overlays are left out.
#pragma once

#include <string>

#include "src/face/morphable_model.h"

namespace posetalk {

MorphableModel importIctFaceKit(const std::string& folder);

}  // namespace posetalk
