#include "src/motion/learned_motion.h"

#include <algorithm>
#include <cmath>

#include "src/audio/speech_features.h"
#include "src/core/error.h"
#include "src/motion/pgface.h"
#include "src/motion/posegan.h"

namespace posetalk {
namespace {


}  // namespace

LearnedMotion::LearnedMotion(const LearnedMotionOptions& o, const MorphableModel& model) {
  const PoseGenerator pose(o.poseModel);
  const FaceGenerator face(o.faceModel);
  const PoseModelInfo& pi = pose.info();
  const FaceModelInfo& fi = face.info();
  if (int64_t(pi.fpsNum) * fi.fpsDen != int64_t(fi.fpsNum) * pi.fpsDen) {
    fail("--face-model {}: made for another frame rate than --pose-model {}", o.faceModel, o.poseModel);
  }
  if (fi.config.identityDims != model.identityCount() || fi.config.expressionDims != model.expressionCount()) {
    fail("--face-model {}: drives a model of {} identity + {} expression modes, the head has {} + {}", o.faceModel,
         fi.config.identityDims, fi.config.expressionDims, model.identityCount(), model.expressionCount());
  }
  const PoseModelSpeaker* speaker = pi.speaker(o.speaker);
  if (!speaker) {
    std::string known;
    for (const PoseModelSpeaker& k : pi.speakers) known += (known.empty() ? "" : ", ") + k.name;
    fail("--speaker {}: --pose-model {} knows {}", o.speaker, o.poseModel, known);
  }
  const NpyArray features = speechFeatures(o.audio, pi.fpsNum, pi.fpsDen);
  std::vector<HeadPose> poses;
  if (o.meanPose) {
    poses.assign(features.rows(), speaker->poses.denormalize({0, 0, 0, 0, 0, 0}));
  } else {
    poses = pose.generate(features, o.speaker);
  }
  const NpyArray coefficients = face.generate(features, poses, o.speaker);

  // To the video's rate.
  const double modelFps = double(pi.fpsNum) / pi.fpsDen;
  const NpyArray p = resampleFeatures(posesToNpy(poses), modelFps, o.fps);
  const NpyArray c = resampleFeatures(coefficients, modelFps, o.fps);
  poses_ = posesFromNpy(p);
  const size_t ni = size_t(fi.config.identityDims), ne = size_t(fi.config.expressionDims), k = ni + ne;
  identity_ = Eigen::VectorXf::Zero(Eigen::Index(ni));
  for (size_t i = 0; i < c.rows(); ++i) {
    for (size_t d = 0; d < ni; ++d) identity_[Eigen::Index(d)] += c.data[i * k + d] / float(c.rows());
  }
  expression_.shape = {c.rows(), ne};
  for (size_t i = 0; i < c.rows(); ++i) {
    expression_.data.insert(expression_.data.end(), c.data.begin() + long(i * k + ni), c.data.begin() + long((i + 1) * k));
  }
}

FrameMotion LearnedMotion::frame(int64_t i) const {
  FrameMotion m;
  if (poses_.empty()) return m;
  const size_t at = std::min(size_t(std::max<int64_t>(0, i)), poses_.size() - 1);  // the audio may end a frame later
  m.pose = poses_[at];
  m.identity = identity_;
  m.expression = Eigen::Map<const Eigen::VectorXf>(&expression_.data[at * expression_.cols()], Eigen::Index(expression_.cols()));
  return m;
}

}  // namespace posetalk
