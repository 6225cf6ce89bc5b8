// Wiring between the face model and the renderer: a MorphableModel becomes
// the renderer's plain mesh (per-material shading, linear texture), and a
// face's pose becomes the transform the renderer takes.
#pragma once

#include "renderer/renderer.h"
#include "src/face/morphable_model.h"

namespace posetalk {

// The renderer's mesh for `model`: triangles, per-triangle materials with
// skin/eye/teeth/mouth shading, UVs and the texture decoded to linear RGB
// (or per-vertex albedo).
RenderMesh renderMeshFor(const MorphableModel& model);

}  // namespace posetalk
