// The paper's pose preprocessing (Sec. 3): Gaussian temporal filtering of the
// tracked poses (Eq. 1), cutting clips at discontinuities, and centralizing
// and normalizing poses per video set with the statistics kept to undo it.
#pragma once

#include <array>
#include <vector>

#include "src/core/npy.h"
#include "src/face/head_pose.h"

namespace posetalk {

// Eq. 1: p(i) = sum_{k=i-m}^{i+m} p(k) F(k - i), F a normalized Gaussian of
// standard deviation sigma (frames). Symmetric, so it smooths tracker jitter
// without delaying the motion; at the clip's ends the kernel is renormalized
// over the frames that exist (no zero padding pulling poses towards 0).
std::vector<HeadPose> gaussianFilterPoses(const std::vector<HeadPose>& poses, int m, double sigma);

// Where a clip must be cut: before frame i when frames are missing
// (frameNumbers jump) or the pose jumps by more than maxAngle (radians) or
// maxTranslation (mm) in one frame. Returns [begin, end) ranges.
struct ClipRange {
  size_t begin, end;
};
std::vector<ClipRange> cutAtDiscontinuities(const std::vector<HeadPose>& poses, const std::vector<long>& frameNumbers,
                                            float maxAngle, float maxTranslation);

// Per-dimension mean and standard deviation over a video set, to centralize
// and normalize poses (and to undo it on the model's output).
struct PoseNormalization {
  std::array<double, 6> mean{}, std{1, 1, 1, 1, 1, 1};
  static PoseNormalization fit(const std::vector<std::vector<HeadPose>>& clips);
  std::array<float, 6> normalize(const HeadPose& p) const;
  HeadPose denormalize(const std::array<float, 6>& v) const;
};

std::array<float, 6> toArray(const HeadPose& p);  // (pitch, yaw, roll, tx, ty, tz)
HeadPose fromArray(const std::array<float, 6>& v);
// A pose sequence as the datasets store it, [T, 6] in toArray's order, and back.
NpyArray posesToNpy(const std::vector<HeadPose>& poses);
std::vector<HeadPose> posesFromNpy(const NpyArray& a);

}  // namespace posetalk

namespace posetalk {

// Training windows that never straddle a clip: PoseGAN's 256-frame windows
// with stride 5 (start frames), and PGFace's 16-frame audio windows around a
// target frame (frames t-7 .. t+8, the target the window's 8th frame),
// clamped at the clip's ends by repeating the edge frame.
std::vector<size_t> slidingWindowStarts(const std::vector<ClipRange>& clips, size_t length, size_t stride);
std::vector<size_t> centredWindow(const ClipRange& clip, size_t target, size_t length = 16);

}  // namespace posetalk
