// Import of a glTF 2.0 avatar (.glb, or .gltf with its buffers and images)
// into a MorphableModel, read with tinygltf: the meshes its default scene
// shows, their morph targets as expression modes, their base-colour
// textures; no identity modes (the avatar is its own person).
//
// Units and axes: glTF is metres, +y up, an asset's front facing +z; a
// posetalk model is millimetres in the same axes (+y up, the face looking
// down +z: head_pose.h), so model = 1000 * the vertex in the scene, after
// the node's world transform (its parents' too) or, for a skinned mesh, the
// joints' transforms of the scene's rest pose (glTF ignores a skinned
// mesh's own node transform). The head's origin is the point PoseGAN's
// head turns about and the camera frames; an avatar that stands on its
// feet at the origin needs moving in an editor first (docs/exports.md).
//
// Names: a morph target named as ARKit names a blendshape (in any case,
// eyeBlink_L, eyeBlinkLeft or eyeBlink.L) becomes the mode of ARKit's name
// ("eyeBlink_L"), which PGFace drives through the built-in head's modes of
// the same names (arkit_blendshapes.h). A blendshape map renames others;
// names neither knows stay modes of their own names, driven by nothing.
// The same name in several meshes (a head, its teeth, its eyes) is one mode.
//
// A file with no mesh, no morph targets, only a skinned rig, a required
// extension posetalk does not read, a truncated .glb or morph targets that
// do not match their mesh is an Error naming the file and what is wrong.
#pragma once

#include <string>
#include <utility>
#include <vector>

#include "src/face/morphable_model.h"

namespace posetalk {

// --blendshape-map map.json: {"theirName": "arkitName", ...}, or with
// weights {"theirName": {"jawOpen": 1.0, "mouthClose": 0.3}} (the target
// moves by the sum of the weighted curves), or null (left out: the target
// stays at rest). Names on the right are ARKit's (any spelling above) or the
// built-in head's unsided ones (browDown, mouthRollIn).
struct BlendshapeMap {
  std::string path;
  std::vector<std::pair<std::string, std::vector<std::pair<std::string, float>>>> entries;
};
BlendshapeMap readBlendshapeMap(const std::string& path);

// Whether `path` names a glTF file by its extension (.glb or .gltf, any case).
bool isGltfPath(const std::string& path);

MorphableModel importGltf(const std::string& path, const BlendshapeMap* map = nullptr);

}  // namespace posetalk
