// src/data: the paper's pose preprocessing.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "src/data/pose_preprocessing.h"

namespace posetalk {
namespace {

std::vector<HeadPose> nod(size_t n, double jitter, unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> noise(0.0, jitter);
  std::vector<HeadPose> poses(n);
  for (size_t i = 0; i < n; ++i) {
    poses[i].pitch = float(0.2 * std::sin(2 * M_PI * double(i) / 60.0) + noise(rng));  // a 2 s nod at 30 fps
    poses[i].tz = float(600 + noise(rng) * 100);
  }
  return poses;
}

TEST(GaussianPoseFilter, RemovesJitterWithoutLag) {
  const auto clean = nod(300, 0.0, 1), noisy = nod(300, 0.02, 2);
  const auto filtered = gaussianFilterPoses(noisy, 6, 2.0);
  double before = 0, after = 0;
  for (size_t i = 10; i < 290; ++i) {
    before += std::pow(noisy[i].pitch - clean[i].pitch, 2);
    after += std::pow(filtered[i].pitch - clean[i].pitch, 2);
  }
  EXPECT_LT(after, 0.25 * before);  // most of the jitter is gone
  // No lag: the filtered nod peaks where the clean one does.
  size_t peakClean = 0, peakFiltered = 0;
  for (size_t i = 0; i < 60; ++i) {
    if (clean[i].pitch > clean[peakClean].pitch) peakClean = i;
    if (filtered[i].pitch > filtered[peakFiltered].pitch) peakFiltered = i;
  }
  EXPECT_LE(std::abs(long(peakClean) - long(peakFiltered)), 1);
  // A constant stays constant, up to the ends (renormalized, no pull to zero).
  std::vector<HeadPose> still(50);
  for (auto& p : still) p.tz = 650;
  for (const auto& p : gaussianFilterPoses(still, 6, 2.0)) EXPECT_NEAR(p.tz, 650.0f, 1e-3f);
}

TEST(ClipCutting, CutsAtGapsAndJumps) {
  std::vector<HeadPose> poses(10);
  for (size_t i = 0; i < 10; ++i) poses[i].yaw = 0.01f * float(i);
  poses[6].yaw = 0.5f;  // a tracker jump into frame 6
  for (size_t i = 7; i < 10; ++i) poses[i].yaw = 0.5f;
  std::vector<long> frames = {1, 2, 3, 5, 6, 7, 8, 9, 10, 11};  // frame 4 is missing
  const auto clips = cutAtDiscontinuities(poses, frames, 0.2f, 50.0f);
  ASSERT_EQ(clips.size(), 3u);
  EXPECT_EQ(clips[0].begin, 0u);
  EXPECT_EQ(clips[0].end, 3u);
  EXPECT_EQ(clips[1].begin, 3u);
  EXPECT_EQ(clips[1].end, 6u);
  EXPECT_EQ(clips[2].end, 10u);
}

TEST(PoseNormalization, CentralizesAndUndoes) {
  const auto a = nod(100, 0.01, 3), b = nod(80, 0.01, 4);
  const PoseNormalization n = PoseNormalization::fit({a, b});
  double mean = 0, var = 0;
  for (const auto& clip : {a, b}) {
    for (const auto& p : clip) mean += n.normalize(p)[0];
  }
  mean /= 180;
  for (const auto& clip : {a, b}) {
    for (const auto& p : clip) var += std::pow(n.normalize(p)[0] - mean, 2);
  }
  EXPECT_NEAR(mean, 0.0, 1e-5);
  EXPECT_NEAR(var / 180, 1.0, 1e-3);
  const HeadPose back = n.denormalize(n.normalize(a[17]));
  EXPECT_NEAR(back.pitch, a[17].pitch, 1e-5);
  EXPECT_NEAR(back.tz, a[17].tz, 1e-3);
}

}  // namespace
}  // namespace posetalk

namespace posetalk {
namespace {

TEST(Windows, NeverStraddleClips) {
  const std::vector<ClipRange> clips = {{0, 300}, {300, 560}, {560, 700}};
  const auto starts = slidingWindowStarts(clips, 256, 5);
  for (size_t s : starts) {
    bool inside = false;
    for (const auto& c : clips) inside = inside || (s >= c.begin && s + 256 <= c.end);
    EXPECT_TRUE(inside) << s;
  }
  // (300-256)/5+1 = 9 windows in the first clip, (260-256)/5+1 = 1 in the second, none in the third.
  EXPECT_EQ(starts.size(), 10u);
  const auto w = centredWindow(clips[1], 400);
  ASSERT_EQ(w.size(), 16u);
  EXPECT_EQ(w[7], 400u);  // the target is the 8th frame
  EXPECT_EQ(w[0], 393u);
  EXPECT_EQ(w[15], 408u);
  const auto edge = centredWindow(clips[1], 301);
  EXPECT_EQ(edge[0], 300u);  // clamped at the clip's start, not reaching into clip 0
  EXPECT_EQ(edge[7], 301u);
}

}  // namespace
}  // namespace posetalk
