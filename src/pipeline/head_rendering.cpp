#include "src/pipeline/head_rendering.h"

#include <cmath>

namespace posetalk {

RenderMesh renderMeshFor(const MorphableModel& model) {
  RenderMesh mesh;
  mesh.vertexCount = model.vertexCount();
  mesh.triangles = model.triangles;
  mesh.uvs = model.uvs;
  mesh.albedo = model.albedo;
  mesh.gloss = model.gloss;
  // One SurfaceMaterial per FaceMaterial, in enum order: skin has a broad,
  // faint highlight and lets red light further round than green and blue
  // (scattered under the skin); eyes a tight bright highlight (the catch
  // light that makes eyes read as wet); teeth a little; the mouth's inside
  // is darker and matte; hair has its anisotropic highlights along the strands.
  mesh.materials.resize(kFaceMaterialCount);
  mesh.materials[size_t(FaceMaterial::kSkin)] = {{0.95f, 0.97f, 0.98f}, 0.05f, 14.0f, {0.75f, 0.9f, 0.93f}};
  mesh.materials[size_t(FaceMaterial::kSclera)] = {Eigen::Vector3f::Ones(), 0.35f, 300.0f};
  mesh.materials[size_t(FaceMaterial::kIris)] = {Eigen::Vector3f::Ones(), 0.45f, 400.0f};
  mesh.materials[size_t(FaceMaterial::kTeeth)] = {Eigen::Vector3f::Ones(), 0.12f, 40.0f};
  mesh.materials[size_t(FaceMaterial::kMouthInterior)] = {Eigen::Vector3f::Constant(0.7f), 0.02f, 10.0f};
  mesh.materials[size_t(FaceMaterial::kHair)] = {Eigen::Vector3f::Ones(), 0.015f, 30.0f, Eigen::Vector3f::Ones(), true, 0.1f};
  // Lashes and brows: hairs too short and too many ways for a strand lobe
  // (the scalp's strands run down and back; a brow's run sideways).
  mesh.materials[size_t(FaceMaterial::kLash)] = {Eigen::Vector3f::Ones(), 0.02f, 20.0f};
  mesh.triangleMaterial.reserve(model.materials.size());
  for (FaceMaterial m : model.materials) mesh.triangleMaterial.push_back(uint16_t(m));
  if (!model.texture.empty()) {
    mesh.textureWidth = model.textureWidth;
    mesh.textureHeight = model.textureHeight;
    mesh.textureSrgb8 = model.texture;
  }
  return mesh;
}

}  // namespace posetalk
