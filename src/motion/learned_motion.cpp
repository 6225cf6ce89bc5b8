#include "src/motion/learned_motion.h"

#include <algorithm>
#include <cmath>
#include <memory>

#include "src/audio/phonetic_features.h"
#include "src/audio/speech_features.h"
#include "src/core/error.h"
#include "src/core/random.h"
#include "src/face/arkit_blendshapes.h"
#include "src/face/model_file.h"
#include "src/motion/lip_closure.h"
#include "src/motion/pose_baselines.h"
#include "src/motion/pgface.h"
#include "src/motion/posegan.h"

namespace posetalk {
LearnedMotion::LearnedMotion(const LearnedMotionOptions& o, const MorphableModel& model) : LearnedMotion(o) { fitTo(model); }

LearnedMotion::~LearnedMotion() = default;

LearnedMotion::LearnedMotion(const LearnedMotionOptions& o) : options_(o) {
  // What the models hear, and at what rate: PGFace's, else (no face model:
  // the face is someone else's business) the pose model's or the dataset's.
  std::unique_ptr<PoseGenerator> pose;
  std::unique_ptr<DatasetInfo> data;
  std::string featureType, rateOf;
  int fpsNum = 30, fpsDen = 1;
  if (!o.faceModel.empty()) {
    face_ = std::make_unique<FaceGenerator>(o.faceModel);
    const FaceModelInfo& fi = face_->info();
    featureType = fi.featureType, fpsNum = fi.fpsNum, fpsDen = fi.fpsDen, rateOf = "--face-model " + o.faceModel;
  }
  if (o.poseBaseline == "random" || o.poseBaseline == "nn") {
    if (o.dataset.empty()) fail("--pose-model {}: needs --data, the dataset whose real poses it draws on", o.poseBaseline);
    data = std::make_unique<DatasetInfo>(readDataset(o.dataset));
    if (!face_) featureType = data->featureType, fpsNum = data->fpsNum, fpsDen = data->fpsDen, rateOf = "--data " + o.dataset;
  } else if (o.poseBaseline.empty() || o.poseBaseline == "mean") {
    pose = std::make_unique<PoseGenerator>(o.poseModel);
    const PoseModelInfo& pi = pose->info();
    if (!face_) featureType = pi.featureType, fpsNum = pi.fpsNum, fpsDen = pi.fpsDen, rateOf = "--pose-model " + o.poseModel;
  } else {
    fail("pose baseline {}: expected mean, random or nn", o.poseBaseline);
  }
  modelFps_ = double(fpsNum) / fpsDen;
  const NpyArray features = featuresOfType(featureType, o.audio, fpsNum, fpsDen, o.threads, &phones_);
  auto sameRate = [&](int num, int den, const std::string& what) {
    if (int64_t(num) * fpsDen != int64_t(fpsNum) * den) {
      fail("{}: made for {:.3f} fps, {} for {:.3f}", what, double(num) / den, rateOf, modelFps_);
    }
  };
  std::vector<HeadPose>& poses = heardPoses_;
  if (data) {
    sameRate(data->fpsNum, data->fpsDen, "--data " + o.dataset);
    const DatasetSpeaker* s = data->speaker(o.speaker);
    if (!s) fail("--speaker {}: not in --data {} (it has {})", o.speaker, o.dataset, fmt::join(data->speakerNames(), ", "));
    const PoseCorpus corpus = readPoseCorpus(o.dataset, *data, *s);
    const std::vector<float> v = baselineSequence(o.poseBaseline, corpus,
                                                  normalizeColumns(features, featureMean(*data), featureStd(*data)), 256,
                                                  hashString(o.speaker));
    for (size_t t = 0; t < features.rows(); ++t) {
      std::array<float, 6> p;
      std::copy_n(&v[t * 6], 6, p.begin());
      poses.push_back(s->poses.denormalize(p));
    }
  } else {
    const PoseModelInfo& pi = pose->info();
    sameRate(pi.fpsNum, pi.fpsDen, "--pose-model " + o.poseModel);
    if (pi.featureType != featureType) {
      fail("--pose-model {}: hears {} features, --face-model {} hears {}: train both on one dataset", o.poseModel,
           pi.featureType, o.faceModel, featureType);
    }
    const PoseModelSpeaker* speaker = pi.speaker(o.speaker);
    if (!speaker) {
      std::string known;
      for (const PoseModelSpeaker& k : pi.speakers) known += (known.empty() ? "" : ", ") + k.name;
      fail("--speaker {}: --pose-model {} knows {}", o.speaker, o.poseModel, known);
    }
    poses = o.poseBaseline == "mean" ? std::vector<HeadPose>(features.rows(), speaker->poses.denormalize({0, 0, 0, 0, 0, 0}))
                                     : pose->generate(features, o.speaker, nullptr, o.seed, o.postfilter);
  }
  // With a face model, the coefficients of PGFace's own model.
  if (face_) heardCoefficients_ = face_->generate(features, poses, o.speaker);
}

void LearnedMotion::fitTo(const MorphableModel& model) {
  const LearnedMotionOptions& o = options_;
  std::unique_ptr<ExpressionRetarget> retarget;
  std::vector<std::string> predictedNames = model.expressionNames;  // of the modes the coefficients are of
  if (face_) {
    const FaceModelInfo& fi = face_->info();
    if (fi.config.identityDims != model.identityCount() || fi.config.expressionDims != model.expressionCount()) {
      // Another head than PGFace's (an ICT-FaceKit head, a glTF avatar):
      // its expression modes are driven through the names they share with
      // the modes PGFace predicts (ARKit's), its identity is its own.
      auto cannot = [&](const std::string& why) {
        fail("--face-model {}: drives a model of {} identity + {} expression modes, the head {} has {} + {}{} (give "
             "--face-model loudness, or a PGFace trained on a dataset of this head: dataset synth --model, train pgface)",
             o.faceModel, fi.config.identityDims, fi.config.expressionDims, model.name, model.identityCount(),
             model.expressionCount(), why);
      };
      MorphableModel trainedOn;
      try {
        trainedOn = loadModelNamed(fi.morphableModel);
      } catch (const Error&) {
        cannot(fmt::format(", and its own model {} is not here to match names with", fi.morphableModel));
      }
      if (trainedOn.identityCount() != fi.config.identityDims || trainedOn.expressionCount() != fi.config.expressionDims) {
        cannot(fmt::format(", and its own model {} is another now", fi.morphableModel));
      }
      retarget = std::make_unique<ExpressionRetarget>(trainedOn.expressionNames, model.expressionNames);
      if (retarget->driven() == 0) cannot(", and none of the head's modes has a name of PGFace's (ARKit's: jawOpen, mouthClose, ...)");
      predictedNames = trainedOn.expressionNames;
    }
  }
  // No face model: the model's neutral face (identity and expression 0).
  // With a retarget, the coefficients are of PGFace's own model (ni, ne).
  const size_t headIdentity = size_t(model.identityCount()), headExpression = size_t(model.expressionCount());
  const size_t ni = face_ ? size_t(face_->info().config.identityDims) : headIdentity;
  const size_t ne = face_ ? size_t(face_->info().config.expressionDims) : headExpression, k = ni + ne;
  NpyArray coefficients = heardCoefficients_;
  if (!face_) {
    coefficients.shape = {heardPoses_.size(), k};
    coefficients.data.assign(heardPoses_.size() * k, 0.0f);
  }

  // To the video's rate.
  const NpyArray p = resampleFeatures(posesToNpy(heardPoses_), modelFps_, o.fps);
  const NpyArray c = resampleFeatures(coefficients, modelFps_, o.fps);
  poses_ = posesFromNpy(p);
  identity_ = Eigen::VectorXf::Zero(Eigen::Index(headIdentity));
  for (size_t i = 0; i < c.rows() && !retarget; ++i) {
    for (size_t d = 0; d < ni; ++d) identity_[Eigen::Index(d)] += c.data[i * k + d] / float(c.rows());
  }
  expression_.shape = {c.rows(), ne};
  for (size_t i = 0; i < c.rows(); ++i) {
    expression_.data.insert(expression_.data.end(), c.data.begin() + long(i * k + ni), c.data.begin() + long((i + 1) * k));
  }
  // On the video's frames, after the resampling that would smear a closure
  // one frame long; on PGFace's own modes, whose names the closures know.
  if (face_ && o.lipClosures && !phones_.empty()) {
    applyArticulation(phones_, o.fps, expression_.rows(), predictedNames, expression_.data.data(), ne, 0);
  }
  if (retarget) {
    NpyArray onHead;
    onHead.shape = {expression_.rows(), headExpression};
    onHead.data.resize(expression_.rows() * headExpression);
    for (size_t i = 0; i < expression_.rows(); ++i) retarget->apply(&expression_.data[i * ne], &onHead.data[i * headExpression]);
    expression_ = std::move(onHead);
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
