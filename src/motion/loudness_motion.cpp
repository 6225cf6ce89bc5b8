#include "src/motion/loudness_motion.h"

#include <algorithm>
#include <cmath>

#include "src/core/error.h"

namespace posetalk {
namespace {

int findMode(const MorphableModel& m, const char* name) {
  for (int i = 0; i < m.expressionCount(); ++i) {
    if (m.expressionNames[size_t(i)] == name) return i;
  }
  return -1;
}

uint32_t mix(uint64_t x) {
  x ^= x >> 33;
  x *= 0xff51afd7ed558ccdull;
  x ^= x >> 33;
  x *= 0xc4ceb9fe1a85ec53ull;
  x ^= x >> 33;
  return uint32_t(x);
}

}  // namespace

LoudnessMotion::LoudnessMotion(const std::string& audioPath, const MorphableModel& model, HeadPose rest,
                               double fps, uint64_t seed)
    : audio_(audioPath, {kAnalysisSampleRate, 1}),
      rest_(rest),
      fps_(fps),
      seed_(seed),
      identityCount_(model.identityCount()),
      expressionCount_(model.expressionCount()) {
  jaw_ = findMode(model, "jawOpen");
  if (jaw_ < 0) fail("model {}: has no jawOpen expression, which the loudness motion drives", model.name);
  blinkL_ = findMode(model, "eyeBlink_L");
  blinkR_ = findMode(model, "eyeBlink_R");
}

FrameMotion LoudnessMotion::frame(int64_t i) {
  // A 40 ms window centred on the frame's time.
  const double t = double(i) / fps_;
  const int64_t centre = int64_t(std::llround(t * kAnalysisSampleRate));
  const int64_t half = kAnalysisSampleRate / 50;
  const int64_t from = std::max<int64_t>(0, centre - half), to = centre + half;
  float buf[1024];
  while (windowStart_ + int64_t(window_.size()) < to) {
    const size_t n = audio_.read(buf, 1024);
    if (n == 0) break;
    window_.insert(window_.end(), buf, buf + n);
  }
  while (windowStart_ < from && !window_.empty()) {
    window_.pop_front();
    ++windowStart_;
  }
  double energy = 0;
  int64_t count = 0;
  for (int64_t k = from; k < to && k - windowStart_ < int64_t(window_.size()); ++k) {
    const float s = window_[size_t(k - windowStart_)];
    energy += double(s) * s;
    ++count;
  }
  const double db = 10.0 * std::log10(energy / double(std::max<int64_t>(count, 1)) + 1e-12);
  // -50 dBFS (silence) closes the jaw, -15 dBFS (loud speech) opens it to 0.55.
  const float target = 0.55f * float(std::clamp((db + 50.0) / 35.0, 0.0, 1.0));
  // Jaws open faster than they close: a first-order follower, frame-rate aware.
  const float rate = target > jawSmoothed_ ? 0.75f : 0.45f;
  const float k = 1.0f - std::pow(1.0f - rate, float(30.0 / fps_));
  jawSmoothed_ += (target - jawSmoothed_) * k;

  FrameMotion m;
  m.pose = rest_;
  m.identity = Eigen::VectorXf::Zero(identityCount_);
  m.expression = Eigen::VectorXf::Zero(expressionCount_);
  m.expression[jaw_] = jawSmoothed_;
  // Blinks: one every 2.5-6 s (from the seed), each 150 ms, closing and opening.
  if (blinkL_ >= 0 && blinkR_ >= 0) {
    // Frames come in order: step past blinks that have ended.
    while (t >= blinkStart_ + 0.15) {
      blinkStart_ += 2.5 + 3.5 * double(mix(seed_ * 1000003u + blinkIndex_) % 1000) / 1000.0;
      ++blinkIndex_;
    }
    const double dt = t - blinkStart_;
    if (dt >= 0) m.expression[blinkL_] = m.expression[blinkR_] = float(std::sin(M_PI * dt / 0.15));
  }
  return m;
}

}  // namespace posetalk
