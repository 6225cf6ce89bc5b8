// The rendering half of synth and render: a scene, a face model and a
// renderer, turning per-frame motion (pose + coefficients) into RGB frames.
#pragma once

#include <array>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "renderer/renderer.h"
#include "renderer/scene.h"
#include "src/face/head_pose.h"
#include "src/face/morphable_model.h"

namespace posetalk {

struct HeadVideoOptions {
  std::string scene;                   // a scene file, or "" for the default
  std::vector<std::string> overrides;  // -D key=value
  std::string model;                   // overrides the scene's model if not empty
  int threads = 0;                     // the renderer's; 0: all cores (the image does not depend on it)
  std::optional<uint64_t> seed;        // overrides the scene's sample seed if given
};

class HeadVideo {
 public:
  explicit HeadVideo(const HeadVideoOptions& options);
  const MorphableModel& model() const { return model_; }
  const Scene& scene() const { return scene_; }
  // The rest pose the default camera frames: frontal, at the scene's distance.
  HeadPose restPose() const;
  // Renders frame `index` of a face with these coefficients in this pose.
  const Framebuffer& render(int64_t index, const HeadPose& pose, const Eigen::VectorXf& identity,
                            const Eigen::VectorXf& expression, uint32_t aovs = kAovNone);
  // The image box (x0, y0, x1, y1; pixels, clamped to the frame) around a
  // region of the model ("lips", "lower_face", ...) as last rendered,
  // grown by `margin` of its size on each side; all zero if the model has
  // no such region or it is off screen.
  std::array<int, 4> regionBox(const std::string& region, float margin = 0.25f) const;
  // The same, as 8-bit sRGB for the MP4 writer.
  const uint8_t* renderRgb8(int64_t index, const HeadPose& pose, const Eigen::VectorXf& identity,
                            const Eigen::VectorXf& expression);

 private:
  Eigen::Affine3f toCamera(const HeadPose& pose) const;
  Scene scene_;
  MorphableModel model_;
  std::unique_ptr<Renderer> renderer_;
  Eigen::VectorXf vertices_;
  Eigen::VectorXf identity_, neutral_;  // the last identity and its neutral face
  Framebuffer frame_;
  HeadPose pose_;  // of the last render
  std::vector<uint8_t> rgb_;
};

}  // namespace posetalk
