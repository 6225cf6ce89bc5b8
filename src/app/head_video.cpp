#include "src/app/head_video.h"

#include "renderer/image_output.h"
#include "src/app/commands.h"
#include "src/app/head_rendering.h"
#include "src/core/error.h"
#include "src/face/builtin_head.h"
#include "src/face/model_file.h"

namespace posetalk {

void addSceneOptions(CLI::App& cmd, HeadVideoOptions& o) {
  cmd.add_option("--scene", o.scene, "A scene file (scenes/*.json); default: the built-in scene");
  cmd.add_option("-D", o.overrides, "Override a scene key: -D camera.width=256 -D samples=8");
  cmd.add_option("--model", o.model, "A face model (.ptm) instead of the scene's; 'builtin' for the built-in head");
}

HeadVideo::HeadVideo(const HeadVideoOptions& options) : scene_(loadScene(options.scene, options.overrides)) {
  if (!options.model.empty()) scene_.model = options.model;
  model_ = loadModelNamed(scene_.model);
  const GlobalOptions& g = globalOptions();
  scene_.render.threads = g.threads;
  if (g.seedGiven) scene_.render.seed = g.seed;
  std::vector<StaticMesh> props;
  if (scene_.backdrop) props.push_back(*scene_.backdrop);
  if (scene_.shoulders) props.push_back(*scene_.shoulders);
  RenderMesh mesh = renderMeshFor(model_);
  if (!scene_.texture.empty()) {
    if (model_.uvs.empty()) fail("{}: material.texture: model {} has no UVs to map a texture with", scene_.path, model_.name);
    mesh.albedo.clear();
    mesh.texture = scene_.texture;
    mesh.textureWidth = scene_.textureWidth;
    mesh.textureHeight = scene_.textureHeight;
  }
  renderer_ = std::make_unique<Renderer>(scene_.render, std::move(mesh), props);
  vertices_.resize(model_.mean.size());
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
  renderer_->setHead(vertices_.data(), poseToTransform(pose));
  renderer_->render(uint32_t(index), frame_, aovs);
  return frame_;
}

const uint8_t* HeadVideo::renderRgb8(int64_t index, const HeadPose& pose, const Eigen::VectorXf& identity,
                                     const Eigen::VectorXf& expression) {
  toSrgb8(render(index, pose, identity, expression), rgb_);
  return rgb_.data();
}

}  // namespace posetalk
