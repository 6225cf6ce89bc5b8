// `posetalk eval video`: lip sync and head motion measured on any MP4 with
// sound, from the pixels and the sound track alone (never from posetalk's
// own coefficients), as SyncNet measures the paper's Table 5 on video.
//
// Per frame: dlib's HOG face detector (on a grey copy scaled so the face is
// about 100 px wide) and its 68-point shape predictor (iBUG 300-W numbering,
// 0-based; run to sub-pixel points on the face resampled to 100 px and
// smoothed, so the figures do not depend on the video's resolution or on
// its pixel noise) give the landmarks; a frame the detector misses within 5
// frames of a detection keeps the landmarks in that detection's box. From
// the landmarks
//   mouth opening = mean inner-lip gap |61-67|, |62-66|, |63-65| divided by
//                   the interocular distance (eye centres: mean of 36-41 and
//                   of 42-47), so it does not depend on the face's size;
//   head pose     = a perspective rigid fit (Levenberg-Marquardt) of the
//                   brow, nose and eye points to the built-in head's 3D
//                   landmarks, as yaw/pitch/roll in posetalk's convention
//                   (head_pose.h).
// Speech energy per frame: RMS in dB of the 16 kHz mono sound over the
// frame's 1/fps span centred on i/fps.
//
// A/V offset convention: offset k pairs mouth[i + k] with energy[i], so a
// POSITIVE offset means the MOUTH LAGS THE SOUND by k frames (a video
// delayed against its audio by 5 frames reads +5). The offset is the k in
// [-maxOffset, maxOffset] with the highest Pearson correlation; the
// SyncNet-style confidence is that correlation minus the median over all k.
//
// Bilabial closure: for each P, B, M phone PocketSphinx finds in the sound
// (recognizePhones), the lips must close: the smallest mouth opening over the
// phone's frames (lag 0) has to fall into the lowest fifth of the clip's
// range, min + 0.2 (max - min) over the frames with a face.
//
// Deterministic: the same file gives the same figures for any thread count
// (frames are measured independently and in order).
//
// What the landmarks can and cannot see: on the built-in head's full lips
// dlib puts the inner-lip points inside the lips rather than on the gap, so
// a closed mouth reads about 0.20 and a wide open one 0.30, and tilting the
// head moves the points too (a closed mouth pitching by +-8 degrees spans
// 0.15-0.21). Still frames of a still head read a std of about 0.004.
#pragma once

#include <array>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "src/audio/phone_recognizer.h"

namespace posetalk {

// The 68-point predictor's file: $POSETALK_DLIB_LANDMARKS, else Debian's
// /usr/share/dlib/shape_predictor_68_face_landmarks.dat (libdlib-data).
std::string dlibLandmarkModelPath();

using FaceLandmarks = std::array<Eigen::Vector2f, 68>;  // pixels, sub-pixel

// The detector and the shape predictor, loaded once (the predictor is a
// 100 MB file) and shared by every frame and thread.
class FaceLandmarker {
 public:
  // Throws Error naming the file (and $POSETALK_DLIB_LANDMARKS) if it is
  // missing or not a dlib shape predictor with 68 points.
  explicit FaceLandmarker(const std::string& modelPath = dlibLandmarkModelPath());
  ~FaceLandmarker();
  FaceLandmarker(const FaceLandmarker&) = delete;
  FaceLandmarker& operator=(const FaceLandmarker&) = delete;

  const std::string& modelPath() const;

  struct Result {
    bool detected = false;  // the HOG detector found a face
    bool hasLandmarks = false;
    std::array<float, 4> box{};  // left, top, right, bottom (pixels)
    FaceLandmarks points{};
  };
  // One grey image (rows top first): the largest face the detector finds
  // with the image scaled by `detectScale` (<= 0: 1), its landmarks on the
  // full-resolution image. Thread-safe.
  Result find(const uint8_t* grey, int width, int height, float detectScale) const;
  // The landmarks in a given face box (a detection of a nearby frame).
  FaceLandmarks landmarksIn(const uint8_t* grey, int width, int height, const std::array<float, 4>& box) const;
  // An RGB image at full resolution (and at twice it if the image is small
  // and nothing is found).
  Result findRgb(const uint8_t* rgb, int width, int height) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// The points of the rigid fit (brows 17-26, nose 27-35, eyes 36-47: they
// move with the skull, unlike the jaw line, which slides along the
// silhouette as the head turns, and the mouth, which moves with speech).
constexpr int kPoseLandmarkFirst = 17;
constexpr int kPoseLandmarkCount = 31;
// Their 3D positions on the built-in head's neutral face (head frame, mm):
// where dlib places them on renders of it from seven directions,
// triangulated. video_eval_test regenerates them and checks this table.
const std::array<Eigen::Vector3f, kPoseLandmarkCount>& builtinHeadLandmarks();

// The camera the head pose is measured in: a pinhole at the image centre
// with this vertical field of view. A video does not say its camera's; the
// default is posetalk's own default camera's (scenes/default.json: 390 mm
// of view at 650 mm). Perspective matters at a talking head's distance: the
// head turns about the neck, so its face swings sideways, and a
// scaled-orthographic fit of a built-in-head video read 10 degrees of yaw
// as 13.5.
constexpr double kDefaultFovDegrees = 33.398;

struct LandmarkPose {
  float pitch = 0, yaw = 0, roll = 0;  // radians, head_pose.h's convention (camera frame)
  float tx = 0, ty = 0, tz = 0;        // mm, of the built-in head's origin
  float rmsError = 0;                  // pixels
};
// The perspective fit (Levenberg-Marquardt, started from the
// scaled-orthographic solution) of `points` in a width x height image to
// builtinHeadLandmarks().
LandmarkPose fitHeadPose(const FaceLandmarks& points, int width, int height,
                         double fovDegrees = kDefaultFovDegrees);

// The mouth opening of one face (see the top of this file).
float mouthOpening(const FaceLandmarks& points);

struct VideoFrameMeasure {
  bool detected = false;      // by the HOG detector
  bool hasLandmarks = false;  // detected, or tracked from the last detection (<= 5 frames back)
  float mouth = 0;            // mouth opening (valid with hasLandmarks)
  float yaw = 0, pitch = 0, roll = 0;  // degrees (valid with hasLandmarks)
  float energyDb = 0;         // speech energy
};

struct AvSync {
  int offset = 0;           // frames; positive: the mouth lags the sound
  double correlation = 0;   // at `offset`
  double correlationLag0 = 0;
  double confidence = 0;    // correlation - median over all offsets
  std::vector<double> byOffset;  // -maxOffset .. maxOffset
};
// The A/V offset of mouth opening against speech energy over the frames
// with a face (`valid`). Correlations that cannot be computed (too few
// frames, a constant signal) are 0.
AvSync avSync(const std::vector<float>& mouth, const std::vector<float>& energyDb,
              const std::vector<bool>& valid, int maxOffset = 15);

struct BilabialClosure {
  int phones = 0;  // P, B, M phones with at least one face frame
  int closed = 0;
  double fraction() const { return phones > 0 ? double(closed) / phones : 0.0; }
};
BilabialClosure bilabialClosure(const std::vector<VideoFrameMeasure>& frames, double fps,
                                const std::vector<PhoneSegment>& phones);

struct VideoEvalOptions {
  int threads = 0;     // <= 0: all cores
  int maxOffset = 15;  // frames
  double fovDegrees = kDefaultFovDegrees;  // the video camera's vertical field of view
  bool bilabials = true;  // run PocketSphinx for the lip-closure figure
  bool quiet = false;     // no progress bar
};

struct VideoEval {
  std::string path;
  int width = 0, height = 0;
  double fps = 0;
  int frames = 0;
  double faceFraction = 0;      // frames where the detector found a face
  double landmarkFraction = 0;  // + frames tracked from a recent detection
  double mouthAmplitude = 0;    // std of mouth opening over frames with landmarks
  double mouthMean = 0;
  AvSync sync;
  double yawStd = 0, pitchStd = 0, rollStd = 0;  // degrees
  bool hasBilabials = false;  // PocketSphinx ran
  BilabialClosure bilabials;
  double seconds = 0;  // wall time of the whole measure
  std::vector<VideoFrameMeasure> perFrame;
  std::vector<PhoneSegment> phones;  // PocketSphinx's, when it ran
};

// Measures one video. Throws Error naming the file if it is missing, not a
// video, has no sound track, or no face is found in any frame.
VideoEval evaluateVideo(const std::string& path, const FaceLandmarker& landmarker,
                        const VideoEvalOptions& options = {});

// One row per video.
std::string videoEvalMarkdown(const std::vector<VideoEval>& rows);
std::string videoEvalCsv(const std::vector<VideoEval>& rows);
// One row per frame of one video: time, face, mouth opening, energy, head
// angles, and the phone PocketSphinx hears there (bilabials marked with
// whether the lips closed), for plotting a clip or finding its misses.
std::string videoFramesCsv(const VideoEval& video);

}  // namespace posetalk
