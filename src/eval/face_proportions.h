// A face's proportions and shape from dlib's 68 landmarks, the measure of
// issue 17 (a built-in head that looks like a person): lengths in
// interocular distances (between the eyes' centres, each the mean of its six
// points), so a face's size and distance from the camera drop out, and a
// landmark set's distance from a reference's after the similarity transform
// (rotation, uniform scale, translation) that best maps one onto the other.
#pragma once

#include "src/eval/video_eval.h"

namespace posetalk {

struct FaceProportions {
  float interocular = 0;  // pixels
  float width = 0;        // the jaw's ends (points 0 and 16), in interoculars
  float height = 0;       // the top of the nose bridge (27) to the chin (8)
  float mouth = 0;        // the mouth's corners (48 and 54)
};
FaceProportions faceProportions(const FaceLandmarks& points);

// The mean distance of `face`'s points from `reference`'s once aligned, in
// the reference's interocular distances: all 68, and by region.
struct LandmarkDistance {
  float all = 0, jaw = 0, brows = 0, nose = 0, eyes = 0, mouth = 0;
};
LandmarkDistance alignedLandmarkDistance(const FaceLandmarks& face, const FaceLandmarks& reference);

}  // namespace posetalk
