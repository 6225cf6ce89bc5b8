// Scene files (scenes/*.json): camera, resolution, samples, lights,
// background, backdrop, materials' look and the face model. The keys are
// documented in scene.cpp where they are parsed; `-D key=value` overrides any
// of them (`-D camera.width=256 -D lights.ambient_occlusion.samples=4`).
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "renderer/renderer.h"

namespace posetalk {

struct Scene {
  std::string path;              // the file it came from
  RenderSettings render;
  std::string model = "builtin";  // "builtin" or a .ptm path (relative to the scene file)
  float headDistance = 650.0f;    // mm: tz of the rest pose the camera frames
  std::optional<StaticMesh> backdrop;
  std::optional<StaticMesh> shoulders;
  // camera.orbit_deg [yaw, pitch]: the camera and its lights moved round the
  // person, about the head's rest position; in camera space that turns the
  // head (every frame's pose) and the shoulders by this rotation, R = Rx(pitch)
  // Ry(yaw) as a head pose's. The backdrop, a wall, stays. Identity: frontal.
  Eigen::Affine3f view = Eigen::Affine3f::Identity();
  // material.texture: an image (read with OpenImageIO) replacing the model's
  // skin texture, linear RGB, rows top first (v = 1).
  int textureWidth = 0, textureHeight = 0;
  std::vector<float> texture;
};

// Reads `path` (or the built-in default scene when path is empty) and applies
// `overrides` ("key=value", value as JSON or a bare string). Throws Error
// naming the file, the key and what was expected.
Scene loadScene(const std::string& path, const std::vector<std::string>& overrides = {});

// The default scene's JSON text, as scenes/default.json holds it.
const char* defaultSceneJson();

}  // namespace posetalk
