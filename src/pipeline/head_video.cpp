#include "src/pipeline/head_video.h"

#include <algorithm>
#include <cmath>

#include "renderer/image_output.h"
#include "src/pipeline/head_rendering.h"
#include "src/core/error.h"
#include "src/face/builtin_head.h"
#include "src/face/model_file.h"

namespace posetalk {

HeadVideo::HeadVideo(const HeadVideoOptions& options) : scene_(loadScene(options.scene, options.overrides)) {
  if (!options.model.empty()) scene_.model = options.model;
  model_ = loadModelNamed(scene_.model);
  scene_.render.threads = options.threads;
  if (options.seed) scene_.render.seed = *options.seed;
  std::vector<StaticMesh> props;
  if (scene_.backdrop) props.push_back(*scene_.backdrop);
  if (scene_.shoulders) props.push_back(*scene_.shoulders);
  RenderMesh mesh = renderMeshFor(model_);
  if (!scene_.texture.empty()) {
    if (model_.uvs.empty()) fail("{}: material.texture: model {} has no UVs to map a texture with", scene_.path, model_.name);
    mesh.albedo.clear();
    mesh.texture = scene_.texture;
    mesh.textureSrgb8.clear();
    mesh.textureWidth = scene_.textureWidth;
    mesh.textureHeight = scene_.textureHeight;
  }
  renderer_ = std::make_unique<Renderer>(scene_.render, std::move(mesh), props);
  vertices_.resize(model_.mean.size());
  // The renderer builds the head's BVH at its first setHead and refits it
  // after. Building it from the same shape in every process (the mean face at
  // the rest pose), not from whichever frame a process renders first, makes a
  // chunk's frames (synth --frames) the one run's bit for bit: a hierarchy
  // built elsewhere breaks a ray's tie between two triangles the other way.
  renderer_->setHead(model_.mean.data(), toCamera(restPose()));
}

// The pose's transform, seen from the scene's camera orbit (scene.h).
Eigen::Affine3f HeadVideo::toCamera(const HeadPose& pose) const {
  const Eigen::Affine3f t = poseToTransform(pose);
  return scene_.view.matrix().isIdentity(0) ? t : scene_.view * t;
}

HeadPose HeadVideo::restPose() const {
  HeadPose p;
  p.tz = scene_.headDistance;
  return p;
}

const Framebuffer& HeadVideo::render(int64_t index, const HeadPose& pose, const Eigen::VectorXf& identity,
                                     const Eigen::VectorXf& expression, uint32_t aovs) {
  POSETALK_CHECK(identity.size() == model_.identityCount() && expression.size() == model_.expressionCount());
  if (neutral_.size() == 0 || identity != identity_) {
    identity_ = identity;
    neutral_.resize(model_.mean.size());
    model_.evaluateIdentity(identity.data(), neutral_.data());
  }
  model_.evaluateExpression(neutral_.data(), expression.data(), vertices_.data());
  renderer_->setHead(vertices_.data(), toCamera(pose));
  pose_ = pose;
  renderer_->render(uint32_t(index), frame_, aovs);
  return frame_;
}

std::array<int, 4> HeadVideo::regionBox(const std::string& region, float margin) const {
  const auto it = model_.regions.find(region);
  if (it == model_.regions.end() || it->second.empty() || vertices_.size() == 0) return {0, 0, 0, 0};
  const Eigen::Affine3f headToCamera = toCamera(pose_);
  const PinholeCamera& camera = scene_.render.camera;
  float x0 = 1e30f, y0 = 1e30f, x1 = -1e30f, y1 = -1e30f;
  for (uint32_t v : it->second) {
    const Eigen::Vector3f p = headToCamera * Eigen::Vector3f(vertices_[3 * v], vertices_[3 * v + 1], vertices_[3 * v + 2]);
    if (p.z() <= 0) continue;
    const Eigen::Vector2f q = camera.project(p);
    x0 = std::min(x0, q.x()), y0 = std::min(y0, q.y()), x1 = std::max(x1, q.x()), y1 = std::max(y1, q.y());
  }
  if (x1 < x0) return {0, 0, 0, 0};
  const float mx = margin * (x1 - x0), my = margin * (y1 - y0);
  auto clampTo = [](float v, int hi) { return std::clamp(int(std::lround(v)), 0, hi); };
  return {clampTo(x0 - mx, camera.width), clampTo(y0 - my, camera.height), clampTo(x1 + mx, camera.width),
          clampTo(y1 + my, camera.height)};
}

const uint8_t* HeadVideo::renderRgb8(int64_t index, const HeadPose& pose, const Eigen::VectorXf& identity,
                                     const Eigen::VectorXf& expression) {
  toSrgb8(render(index, pose, identity, expression), rgb_);
  return rgb_.data();
}

}  // namespace posetalk
