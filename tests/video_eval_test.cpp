// eval video (src/eval/video_eval.h): the lip-sync and head-motion measure on
// videos posetalk makes itself, whose truth is known: synth's own output, the
// same delayed against its sound, a head that never moves, a head turning by
// known angles; and the bad inputs, through the CLI.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>

#include "renderer/image_output.h"
#include "src/pipeline/head_video.h"
#include "src/audio/audio_decoder.h"
#include "src/core/error.h"
#include "src/eval/face_proportions.h"
#include "src/eval/video_eval.h"
#include "src/face/head_pose.h"
#include "src/face/ict_importer.h"
#include "src/face/model_file.h"
#include "src/video/av_sync.h"
#include "src/video/mp4_writer.h"
#include "src/video/video_reader.h"
#include "tests/test_support.h"

namespace posetalk {
namespace {

namespace fs = std::filesystem;
using test::quote;
using test::ScratchDir;

constexpr float kDeg = float(M_PI / 180.0);

// One scratch folder and one loaded predictor for the whole binary: the
// videos below are made once and the predictor is a 100 MB file.
ScratchDir& scratch() {
  static ScratchDir dir;
  return dir;
}
const FaceLandmarker& landmarker() {
  static FaceLandmarker l;
  return l;
}

VideoEvalOptions noPhones() {
  VideoEvalOptions o;
  o.bilabials = false;
  o.quiet = true;
  return o;
}

// synth's own output: 256x256, about 5 s of speech with pauses and bilabials.
const std::string& synthVideo() {
  static const std::string path = [] {
    const std::string out = scratch() / "synth.mp4";
    test::CommandResult r = test::posetalk(
        "-q synth --text 'Maybe a bit more. Please open the big map, Bob.' --width 256 --height 256 -o " + quote(out));
    if (r.exitCode != 0) ADD_FAILURE() << r.err;
    return out;
  }();
  return path;
}

const VideoEval& synthEval() {
  static const VideoEval v = evaluateVideo(synthVideo(), landmarker(), noPhones());
  return v;
}

// Re-encodes `source` with frame i replaced by frameAt(i, original frames)
// and the source's own sound.
void rewriteVideo(const std::string& source, const std::string& out,
                  const std::function<const uint8_t*(int64_t, const std::vector<std::vector<uint8_t>>&)>& frameAt) {
  VideoReader reader(source);
  std::vector<std::vector<uint8_t>> frames;
  for (std::vector<uint8_t> f; reader.next(f);) frames.push_back(f);
  AudioDecoder audio(source, kMp4SoundTrack);
  Mp4WriterSettings s;
  s.width = reader.width(), s.height = reader.height();
  s.fps = {30, 1};
  s.crf = 12, s.preset = "veryfast";
  s.audioSampleRate = audio.outputFormat().sampleRate;
  s.audioChannels = audio.outputFormat().channels;
  Mp4Writer writer(out, s);
  writeSynchronized(
      writer, [&](float* buffer, size_t n) { return audio.read(buffer, n); },
      [&](int64_t i) { return frameAt(i, frames); });
  writer.finish();
}

// `frames` frames of the built-in head, neutral, rendered by posetalk's
// renderer in the pose `pose(i)` gives, with the start of `source`'s sound.
void renderVideo(const std::string& source, const std::string& out, int size, int frames,
                 const std::function<HeadPose(int64_t, const HeadPose& rest)>& pose) {
  HeadVideoOptions o;
  o.overrides = {"camera.width=" + std::to_string(size), "camera.height=" + std::to_string(size)};
  HeadVideo head(o);
  const Eigen::VectorXf identity = Eigen::VectorXf::Zero(head.model().identityCount());
  const Eigen::VectorXf expression = Eigen::VectorXf::Zero(head.model().expressionCount());
  AudioDecoder audio(source, kMp4SoundTrack);
  Mp4WriterSettings s;
  s.width = size, s.height = size;
  s.fps = {30, 1};
  s.crf = 12, s.preset = "veryfast";
  s.audioSampleRate = audio.outputFormat().sampleRate;
  s.audioChannels = audio.outputFormat().channels;
  Mp4Writer writer(out, s);
  const int64_t samples = int64_t(frames) * s.audioSampleRate / 30;
  writeSynchronized(
      writer,
      [&](float* buffer, size_t n) {
        n = size_t(std::min<int64_t>(int64_t(n), samples - audio.framesRead()));
        return n > 0 ? audio.read(buffer, n) : 0;
      },
      [&](int64_t i) { return head.renderRgb8(i, pose(i, head.restPose()), identity, expression); });
  writer.finish();
}

// --- The measure's parts ---------------------------------------------------

TEST(VideoEval, OffsetFollowsADelayedMouth) {
  // Energy: bursts of speech; the mouth: the same, 3 frames later.
  std::vector<float> energy(300), mouth(300);
  for (size_t i = 0; i < energy.size(); ++i) energy[i] = float(-40 + 20 * std::sin(0.21 * i) + 8 * std::sin(0.73 * i));
  for (size_t i = 0; i < mouth.size(); ++i) mouth[i] = i >= 3 ? 0.1f + 0.002f * (energy[i - 3] + 40) : 0.1f;
  const std::vector<bool> valid(300, true);
  const AvSync s = avSync(mouth, energy, valid, 15);
  EXPECT_EQ(s.offset, 3);  // positive: the mouth lags the sound
  EXPECT_GT(s.correlation, 0.99);
  EXPECT_LT(s.correlationLag0, s.correlation);
  EXPECT_GT(s.confidence, 0.5);
  ASSERT_EQ(s.byOffset.size(), 31u);
  EXPECT_DOUBLE_EQ(s.byOffset[15], s.correlationLag0);
}

TEST(VideoEval, BilabialClosureLooksAtThePhonesFrames) {
  // 30 fps; the mouth closes (0.1) over frames 10-12 and is open (0.5) elsewhere.
  std::vector<VideoFrameMeasure> frames(60);
  for (size_t i = 0; i < frames.size(); ++i) {
    frames[i].hasLandmarks = true;
    frames[i].mouth = (i >= 10 && i <= 12) ? 0.1f : 0.5f;
  }
  frames[40].hasLandmarks = false;  // frames without a face do not count
  const std::vector<PhoneSegment> phones = {
      {phoneIndex("M"), 0.30, 0.42, 0},   // frames 9-12: closed
      {phoneIndex("AA"), 0.42, 0.60, 0},  // not a bilabial
      {phoneIndex("B"), 0.60, 0.70, 0},   // frames 18-20: open
      {phoneIndex("P"), 1.334, 1.336, 0}, // shorter than a frame: frame 40, no face
  };
  const BilabialClosure c = bilabialClosure(frames, 30.0, phones);
  EXPECT_EQ(c.phones, 2);
  EXPECT_EQ(c.closed, 1);
  EXPECT_DOUBLE_EQ(c.fraction(), 0.5);
}

// --- The 3D landmarks of the built-in head ------------------------------------

// The built-in head in the default scene at 512x512, made once.
HeadVideo& builtinHead512() {
  static HeadVideo head([] {
    HeadVideoOptions o;
    o.overrides = {"camera.width=512", "camera.height=512"};
    return o;
  }());
  return head;
}

// Renders the built-in head as the table in video_eval.cpp says it was made
// (seven views), finds the landmarks in each and triangulates them; the
// table must match (POSETALK_PRINT_TEMPLATE=1 prints a new one).
TEST(VideoEval, TemplateMatchesTheBuiltinHead) {
  HeadVideo& head = builtinHead512();
  const Eigen::VectorXf identity = Eigen::VectorXf::Zero(head.model().identityCount());
  const Eigen::VectorXf expression = Eigen::VectorXf::Zero(head.model().expressionCount());
  const PinholeCamera& camera = head.scene().render.camera;
  // Per landmark, two rows of A X = b per view: (fx R1 - (u - cx) R3) . X = (u - cx) t3 - fx t1, and for y.
  std::vector<Eigen::MatrixXf> A(kPoseLandmarkCount, Eigen::MatrixXf(0, 3));
  std::vector<Eigen::VectorXf> b(kPoseLandmarkCount, Eigen::VectorXf(0));
  const float views[][2] = {{0, 0}, {0, -20}, {0, -10}, {0, 10}, {0, 20}, {-10, 0}, {10, 0}};  // pitch, yaw (degrees)
  for (const auto& view : views) {
    HeadPose pose = head.restPose();
    pose.pitch = view[0] * kDeg, pose.yaw = view[1] * kDeg;
    std::vector<uint8_t> rgb;
    toSrgb8(head.render(0, pose, identity, expression), rgb);
    const FaceLandmarker::Result face = landmarker().findRgb(rgb.data(), camera.width, camera.height);
    ASSERT_TRUE(face.detected) << "pitch " << view[0] << ", yaw " << view[1];
    const Eigen::Affine3f T = poseToTransform(pose);
    const Eigen::Matrix3f R = T.linear();
    const Eigen::Vector3f t = T.translation();
    for (int j = 0; j < kPoseLandmarkCount; ++j) {
      // dlib's coordinates are pixel centres; the camera's are pixel corners.
      const Eigen::Vector2f p = face.points[size_t(kPoseLandmarkFirst + j)] + Eigen::Vector2f(0.5f, 0.5f);
      const float u = p.x() - camera.cx, v = p.y() - camera.cy;
      Eigen::MatrixXf& a = A[size_t(j)];
      Eigen::VectorXf& rhs = b[size_t(j)];
      a.conservativeResize(a.rows() + 2, 3);
      rhs.conservativeResize(rhs.size() + 2);
      a.row(a.rows() - 2) = camera.fx * R.row(0) - u * R.row(2);
      a.row(a.rows() - 1) = camera.fy * R.row(1) - v * R.row(2);
      rhs(rhs.size() - 2) = u * t.z() - camera.fx * t.x();
      rhs(rhs.size() - 1) = v * t.z() - camera.fy * t.y();
    }
  }
  std::string table;
  const auto& expected = builtinHeadLandmarks();
  for (int j = 0; j < kPoseLandmarkCount; ++j) {
    const Eigen::Vector3f X = A[size_t(j)].colPivHouseholderQr().solve(b[size_t(j)]);
    table += fmt::format("      {{{:.2f}f, {:.2f}f, {:.2f}f}},  // {}\n", X.x(), X.y(), X.z(), kPoseLandmarkFirst + j);
    EXPECT_LT((X - expected[size_t(j)]).norm(), 1.0f) << "landmark " << kPoseLandmarkFirst + j << " at " << X.transpose();
  }
  if (std::getenv("POSETALK_PRINT_TEMPLATE")) std::printf("%s", table.c_str());
}

// --- A head's proportions (eval head) -----------------------------------------

// dlib's landmarks on the built-in head's neutral frontal render (512x512).
FaceLandmarker::Result builtinFrontalLandmarks() {
  HeadVideo& head = builtinHead512();
  const Eigen::VectorXf identity = Eigen::VectorXf::Zero(head.model().identityCount());
  const Eigen::VectorXf expression = Eigen::VectorXf::Zero(head.model().expressionCount());
  const PinholeCamera& camera = head.scene().render.camera;
  return landmarker().findRgb(head.renderRgb8(0, head.restPose(), identity, expression), camera.width, camera.height);
}

// The built-in head's frontal landmarks: its proportions are a face's, and
// the aligned distance ignores where the face is, how big and how turned in
// the image, but not a change of shape (the jaw widened).
TEST(FaceProportions, MeasuresShapeNotPlacement) {
  const FaceLandmarker::Result face = builtinFrontalLandmarks();
  ASSERT_TRUE(face.hasLandmarks);
  const FaceProportions p = faceProportions(face.points);
  EXPECT_GT(p.interocular, 40.0f);
  for (float ratio : {p.width, p.height, p.mouth}) EXPECT_TRUE(ratio > 0.5f && ratio < 3.0f) << ratio;
  EXPECT_GT(p.width, p.height);
  EXPECT_GT(p.height, p.mouth);
  EXPECT_GT(p.mouth, p.lips);
  EXPECT_GT(p.lips, 0.1f);  // closed lips: their vermilion, about a quarter of the eyes' distance
  // Turned by 20 degrees, halved and moved: the same shape.
  FaceLandmarks moved;
  const Eigen::Rotation2Df turn(0.35f);
  for (size_t k = 0; k < 68; ++k) moved[k] = 0.5f * (turn * face.points[k]) + Eigen::Vector2f(30, -12);
  const LandmarkDistance same = alignedLandmarkDistance(moved, face.points);
  EXPECT_LT(same.all, 1e-4f);
  const FaceProportions q = faceProportions(moved);
  EXPECT_NEAR(q.width, p.width, 1e-4f);
  EXPECT_NEAR(q.mouth, p.mouth, 1e-4f);
  EXPECT_NEAR(q.lips, p.lips, 1e-4f);
  // The jaw's points pushed out by a tenth of the interocular distance.
  FaceLandmarks wide = face.points;
  const Eigen::Vector2f centre = 0.5f * (face.points[0] + face.points[16]);
  for (size_t k = 0; k < 17; ++k) wide[k] += 0.1f * p.interocular * (wide[k] - centre).normalized();
  const LandmarkDistance jaw = alignedLandmarkDistance(wide, face.points);
  EXPECT_GT(jaw.jaw, 0.03f);
  // The fit over all 68 points spreads some of it (the face is scaled up a little), the jaw keeps the most.
  for (float other : {jaw.brows, jaw.nose, jaw.eyes, jaw.mouth}) EXPECT_GT(jaw.jaw, other);
  EXPECT_GT(faceProportions(wide).width, p.width + 0.15f);
  // eval head's table: a head not found, the reference, and identities of which one was found.
  HeadLandmarks found;
  found.name = "a", found.referenceName = "b";
  found.reference = face.points;
  found.identitiesDrawn = 2, found.identityModes = 5;
  found.identities = {moved};
  const std::string md = headProportionsMarkdown(found);
  EXPECT_NE(md.find("| a, mean identity | no |"), std::string::npos) << md;
  EXPECT_NE(md.find(fmt::format("| reference b | yes | {:.3f} |", p.width)), std::string::npos) << md;
  EXPECT_NE(md.find("2 random identities of a (N(0,1) in each of its 5 identity modes): the face found in 1"), std::string::npos) << md;
  EXPECT_NE(md.find(fmt::format("| mean +- std | {:.3f} +- 0.000 |", q.width)), std::string::npos) << md;
}

// Issue 17's floor: the built-in head's proportions, as dlib reads its
// frontal render, within 5% of the published adult norms
// (docs/look-development.md: the 3D Facial Norms and Farkas's, men and women
// averaged, in the eyes' centres' distance). A change to the head that
// breaks this should say so.
TEST(FaceProportions, TheBuiltinHeadIsWithinFivePercentOfTheAdultNorms) {
  const FaceLandmarker::Result face = builtinFrontalLandmarks();
  ASSERT_TRUE(face.hasLandmarks);
  const FaceProportions p = faceProportions(face.points);
  struct Norm {
    const char* what;
    float measured, facialNorms3d, farkas;
  };
  for (const Norm& n : {Norm{"width (zy-zy)", p.width, 2.24f, 2.19f}, Norm{"height (n-gn)", p.height, 2.06f, 2.01f},
                        Norm{"mouth (ch-ch)", p.mouth, 0.83f, 0.81f}, Norm{"lips (ls-li)", p.lips, 0.27f, 0.27f}}) {
    EXPECT_NEAR(n.measured / n.facialNorms3d, 1.0f, 0.05f) << n.what << " " << n.measured << ", the 3D Facial Norms " << n.facialNorms3d;
    EXPECT_NEAR(n.measured / n.farkas, 1.0f, 0.05f) << n.what << " " << n.measured << ", Farkas " << n.farkas;
  }
}

// Issue 17's floor beside the norms: the built-in neutral face's 68 points
// lie within 0.03 interocular distances, on average, of the ICT-FaceKit
// neutral's (a scanned average face) rendered alike, after the similarity
// alignment `eval head --reference` does. (0.063 when the issue was filed.)
TEST(FaceProportions, TheBuiltinHeadsLandmarksAreWithinAThirtiethOfTheIctNeutrals) {
  POSETALK_NEED_ICT_FACEKIT(folder, POSETALK_SOURCE_DIR);
  test::ScratchDir scratch;
  const std::string model = scratch / "ict.ptm";
  saveModel(importIctFaceKit(folder), model);
  HeadVideoOptions o;
  o.overrides = {"camera.width=512", "camera.height=512"};
  o.model = model;
  HeadVideo ict(o);
  const PinholeCamera& camera = ict.scene().render.camera;
  const Eigen::VectorXf identity = Eigen::VectorXf::Zero(ict.model().identityCount());
  const Eigen::VectorXf expression = Eigen::VectorXf::Zero(ict.model().expressionCount());
  const FaceLandmarker::Result reference =
      landmarker().findRgb(ict.renderRgb8(0, ict.restPose(), identity, expression), camera.width, camera.height);
  const FaceLandmarker::Result face = builtinFrontalLandmarks();
  ASSERT_TRUE(reference.hasLandmarks);
  ASSERT_TRUE(face.hasLandmarks);
  const LandmarkDistance d = alignedLandmarkDistance(face.points, reference.points);
  EXPECT_LT(d.all, 0.03f) << "jaw " << d.jaw << ", brows " << d.brows << ", nose " << d.nose << ", eyes " << d.eyes
                          << ", mouth " << d.mouth;
}

// --- Videos -----------------------------------------------------------------

TEST(VideoEval, SynthVideoIsInSync) {
  const VideoEval& v = synthEval();
  EXPECT_EQ(v.width, 256);
  EXPECT_GE(v.faceFraction, 0.95);
  EXPECT_GE(v.landmarkFraction, v.faceFraction);
  EXPECT_NEAR(v.sync.offset, 0, 1);
  EXPECT_GT(v.sync.correlation, 0.2);
  EXPECT_GT(v.mouthAmplitude, 0.005);
  EXPECT_EQ(v.perFrame.size(), size_t(v.frames));
}

// Recorded human speech (Asterisk's prompts; scripts/install-deps.sh): synth
// closes the lips at the /p b m/ PocketSphinx hears in the video's own sound
// ("The mailbox of the person you are calling is full"), and without its
// lip-closure constraint (src/motion/lip_closure.h) far fewer of them.
TEST(VideoEval, SynthClosesTheLipsAtTheBilabialsOfHumanSpeech) {
  const std::string speech = "/usr/share/asterisk/sounds/en_US_f_Allison/vm-mailboxfull.g722";
  ASSERT_TRUE(fs::exists(speech)) << speech << " is missing: run scripts/install-deps.sh";
  VideoEvalOptions withPhones = noPhones();
  withPhones.bilabials = true;
  auto closed = [&](const std::string& name, const std::string& options) {
    const std::string out = scratch() / name;
    const test::CommandResult r = test::posetalk("-q synth --audio " + quote(speech) +
                                                 " --width 256 --height 256 -o " + quote(out) + options);
    EXPECT_EQ(r.exitCode, 0) << r.err;
    return evaluateVideo(out, landmarker(), withPhones).bilabials;
  };
  const BilabialClosure with = closed("closures.mp4", "");
  const BilabialClosure without = closed("no-closures.mp4", " --no-lip-closures");
  ASSERT_GE(with.phones, 4);
  EXPECT_GE(with.fraction(), 0.75) << with.closed << " of " << with.phones;
  EXPECT_LT(without.fraction(), with.fraction()) << without.closed << " of " << without.phones;
}

TEST(VideoEval, DelayingTheFramesMovesTheOffset) {
  const std::string delayed = scratch() / "delayed.mp4";
  rewriteVideo(synthVideo(), delayed, [](int64_t i, const std::vector<std::vector<uint8_t>>& f) {
    return f[size_t(std::clamp<int64_t>(i - 5, 0, int64_t(f.size()) - 1))].data();
  });
  const VideoEval& original = synthEval();
  const VideoEval late = evaluateVideo(delayed, landmarker(), noPhones());
  EXPECT_NEAR(late.sync.offset - original.sync.offset, 5, 1)
      << "offsets " << original.sync.offset << " and " << late.sync.offset;
}

TEST(VideoEval, StillHeadHasNoMouthMotion) {
  const std::string still = scratch() / "still.mp4";
  renderVideo(synthVideo(), still, 256, 60, [](int64_t, const HeadPose& rest) { return rest; });
  const VideoEval v = evaluateVideo(still, landmarker(), noPhones());
  EXPECT_EQ(v.frames, 60);
  EXPECT_GE(v.faceFraction, 0.95);
  // What is left is the measure's own noise floor (the renderer's sampling
  // noise changes every frame), well under a speaking mouth's amplitude.
  EXPECT_LT(v.mouthAmplitude, 0.006);
  EXPECT_LT(v.mouthAmplitude, 0.5 * synthEval().mouthAmplitude);
  EXPECT_LT(v.yawStd, 0.5);
  EXPECT_LT(v.pitchStd, 0.5);
  EXPECT_LT(v.rollStd, 0.5);
  // A neutral frontal head reads as frontal.
  EXPECT_NEAR(v.perFrame[0].yaw, 0, 2);
  EXPECT_NEAR(v.perFrame[0].pitch, 0, 3);
  EXPECT_NEAR(v.perFrame[0].roll, 0, 1);
}

TEST(VideoEval, HeadAnglesFollowTheRenderedPose) {
  const std::string turning = scratch() / "turning.mp4";
  auto truth = [](int64_t i, const HeadPose& rest) {
    HeadPose p = rest;
    const double t = double(i) / 30;
    p.yaw = float(15 * kDeg * std::sin(2 * M_PI * t / 2.0));
    p.pitch = float(8 * kDeg * std::sin(2 * M_PI * t / 1.5 + 1));
    p.roll = float(6 * kDeg * std::sin(2 * M_PI * t / 2.5 + 2));
    return p;
  };
  const std::string tone = scratch() / "tone.wav";
  test::ffmpeg("-f lavfi -i sine=frequency=300:sample_rate=16000:duration=3 " + quote(tone));
  renderVideo(tone, turning, 256, 90, truth);
  const VideoEval v = evaluateVideo(turning, landmarker(), noPhones());
  EXPECT_GE(v.faceFraction, 0.95);
  double yawError = 0, pitchError = 0, rollError = 0, yawSum = 0, yawSquares = 0;
  int n = 0;
  for (int i = 0; i < v.frames; ++i) {
    const VideoFrameMeasure& f = v.perFrame[size_t(i)];
    if (!f.hasLandmarks) continue;
    const HeadPose p = truth(i, HeadPose{});
    yawError += std::pow(f.yaw - p.yaw / kDeg, 2);
    pitchError += std::pow(f.pitch - p.pitch / kDeg, 2);
    rollError += std::pow(f.roll - p.roll / kDeg, 2);
    yawSum += p.yaw / kDeg, yawSquares += std::pow(p.yaw / kDeg, 2);
    ++n;
  }
  ASSERT_GT(n, 80);
  // RMS errors well under the motion's own amplitude (15, 8, 6 degrees).
  EXPECT_LT(std::sqrt(yawError / n), 3.0);
  EXPECT_LT(std::sqrt(pitchError / n), 3.0);
  EXPECT_LT(std::sqrt(rollError / n), 1.5);
  const double yawStd = std::sqrt(yawSquares / n - std::pow(yawSum / n, 2));
  EXPECT_NEAR(v.yawStd, yawStd, 0.15 * yawStd);
}

// --- The command line -------------------------------------------------------

TEST(VideoEvalCli, WritesOneRowPerVideo) {
  ScratchDir out;
  test::CommandResult r = test::posetalk("-q eval video " + quote(synthVideo()) + " " + quote(synthVideo()) +
                                         " --out " + quote(out.path()));
  ASSERT_EQ(r.exitCode, 0) << r.err;
  EXPECT_NE(r.out.find("| synth.mp4 |"), std::string::npos) << r.out;
  const std::string csv = test::readFile(out / "video.csv");
  EXPECT_EQ(std::count(csv.begin(), csv.end(), '\n'), 3) << csv;
  EXPECT_EQ(csv.rfind("video,frames,fps,face_fraction", 0), 0u) << csv;
  EXPECT_TRUE(fs::exists(out / "video.md"));
  // Each video's frames, the second of the same name numbered.
  for (const char* name : {"frames-synth.csv", "frames-synth-2.csv"}) {
    const std::string frames = test::readFile(out / name);
    EXPECT_EQ(frames.rfind("frame,time,face,landmarks,mouth,energy_db,", 0), 0u) << name;
    EXPECT_EQ(std::count(frames.begin(), frames.end(), '\n'), long(synthEval().frames) + 1) << name;
  }
}

struct BadVideo {
  std::string args;     // after "eval video"
  std::string culprit;  // what the one error line must name
  std::string env = "";  // e.g. "POSETALK_DLIB_LANDMARKS=..."
};

void expectCleanFailure(const BadVideo& bad) {
  ScratchDir out;
  const std::string outDir = out / "results";
  test::CommandResult r = test::run(bad.env + " " + quote(POSETALK_BIN) + " -q eval video " + bad.args + " --out " +
                                    quote(outDir));
  EXPECT_NE(r.exitCode, 0) << bad.args;
  const std::vector<std::string> lines = r.errLines();
  ASSERT_EQ(lines.size(), 1u) << bad.args << "\nstderr:\n" << r.err;
  EXPECT_NE(lines[0].find("error"), std::string::npos) << lines[0];
  EXPECT_NE(lines[0].find(bad.culprit), std::string::npos) << lines[0];
  EXPECT_FALSE(fs::exists(outDir + "/video.csv")) << bad.args;
  EXPECT_FALSE(fs::exists(outDir + "/video.md")) << bad.args;
}

TEST(VideoEvalCli, BadInputIsOneLineAndNothingWritten) {
  ScratchDir in;
  const std::string missing = in / "missing.mp4";
  const std::string text = in / "notes.mp4";
  std::ofstream(text) << "not a video\n";
  const std::string wav = in / "speech.wav";
  test::ffmpeg("-f lavfi -i sine=frequency=300:sample_rate=16000:duration=1 " + quote(wav));
  const std::string silent = in / "silent.mp4";
  test::ffmpeg("-f lavfi -i color=gray:s=256x256:d=1:r=30 -c:v libx264 -pix_fmt yuv420p " + quote(silent));
  const std::string faceless = in / "faceless.mp4";
  test::ffmpeg("-f lavfi -i color=gray:s=256x256:d=1:r=30 -f lavfi -i sine=frequency=300:duration=1 -c:v libx264 "
               "-pix_fmt yuv420p -c:a aac -shortest " + quote(faceless));
  const std::string corrupt = in / "corrupt.dat";
  std::ofstream(corrupt) << std::string(4096, 'x');

  expectCleanFailure({quote(missing), missing});
  expectCleanFailure({quote(text), text});
  expectCleanFailure({quote(wav), "no video"});
  expectCleanFailure({quote(silent), "no audio"});
  expectCleanFailure({quote(faceless), "no face"});
  // A bad file among good ones: still nothing written.
  const std::string good = scratch() / "good.mp4";  // any video with sound; the model fails first
  renderVideo(wav, good, 192, 10, [](int64_t, const HeadPose& rest) { return rest; });
  expectCleanFailure({quote(good) + " " + quote(faceless), faceless});
  expectCleanFailure({quote(good), "POSETALK_DLIB_LANDMARKS", "POSETALK_DLIB_LANDMARKS=" + quote(in / "none.dat")});
  expectCleanFailure({quote(good), corrupt, "POSETALK_DLIB_LANDMARKS=" + quote(corrupt)});
}

}  // namespace
}  // namespace posetalk
