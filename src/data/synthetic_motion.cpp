#include "src/data/synthetic_motion.h"

#include <Eigen/Geometry>

#include <algorithm>
#include <cmath>

#include "src/data/visemes.h"

namespace posetalk {
namespace {

constexpr double kDeg = M_PI / 180.0;
constexpr int kEnergy = 26, kF0 = 27, kVoicing = 28;  // speech feature columns

// Intervals of speech: phonemes that are not pauses, with gaps under
// 150 ms bridged (a stop's closure is not a pause).
std::vector<std::pair<double, double>> speechIntervals(const std::vector<SpeechEvent>& events) {
  std::vector<std::pair<double, double>> out;
  for (size_t i = 0; i < events.size(); ++i) {
    if (events[i].kind != SpeechEvent::Phoneme || isPausePhoneme(events[i].phoneme)) continue;
    const double until = phonemeEnd(events, i, events[i].seconds + 0.08);
    if (!out.empty() && events[i].seconds - out.back().second < 0.15) {
      out.back().second = std::max(out.back().second, until);
    } else {
      out.push_back({events[i].seconds, until});
    }
  }
  return out;
}

// To zero mean and unit deviation (left as is when it has no spread).
void standardize(std::vector<double>& x) {
  if (x.size() < 2) return;
  double mean = 0, sq = 0;
  for (double v : x) mean += v;
  mean /= double(x.size());
  for (double v : x) sq += (v - mean) * (v - mean);
  const double sd = std::sqrt(sq / double(x.size() - 1));
  if (sd <= 0) return;
  for (double& v : x) v = (v - mean) / sd;
}

// The standard normal's quantile: bisection on erfc (a few dozen per clip).
double normalQuantile(double p) {
  p = std::clamp(p, 1e-12, 1 - 1e-12);
  double lo = -8, hi = 8;
  for (int k = 0; k < 60; ++k) {
    const double mid = 0.5 * (lo + hi);
    (0.5 * std::erfc(-mid / std::sqrt(2.0)) < p ? lo : hi) = mid;
  }
  return 0.5 * (lo + hi);
}

}  // namespace

SyntheticMotion speechDrivenMotion(const SpeakerStyle& st, const std::vector<SpeechEvent>& events,
                                   const NpyArray& features, double fps, Random& random) {
  const size_t frames = features.rows();
  const size_t dims = features.cols();
  const double dt = 1.0 / fps;
  auto feature = [&](size_t i, int k) { return features.data[std::min(i, frames - 1) * dims + size_t(k)]; };
  auto frameAt = [&](double t) { return size_t(std::clamp(std::lround(t * fps), 0L, long(frames) - 1)); };
  SyntheticMotion m;

  // Speaking, per frame.
  const auto spans = speechIntervals(events);
  std::vector<float> speaking(frames, 0.0f);
  std::vector<bool> phraseStart(frames, false);
  for (const auto& [a, b] : spans) {
    for (size_t i = frameAt(a); i <= frameAt(b) && i < frames; ++i) speaking[i] = 1;
    phraseStart[frameAt(a)] = true;
  }
  for (const SpeechEvent& e : events) {  // clause ends inside speech turn the head too
    if (e.kind == SpeechEvent::ClauseEnd && speaking[frameAt(e.seconds)] > 0) phraseStart[frameAt(e.seconds)] = true;
  }

  // F0 in semitones from the speaker's median: a 5-frame median over the
  // voiced frames (YIN's octave slips), held through unvoiced stretches
  // inside speech, then two cascaded 100 ms low-passes: a head follows a
  // pitch contour, not every frame's estimate.
  std::vector<float> voiced;
  std::vector<float> raw(frames, std::nanf(""));
  for (size_t i = 0; i < frames; ++i) {
    if (feature(i, kVoicing) > 0.5f && feature(i, kF0) != 0.0f) voiced.push_back(raw[i] = feature(i, kF0));
  }
  float median = 0;
  if (!voiced.empty()) {
    std::nth_element(voiced.begin(), voiced.begin() + long(voiced.size() / 2), voiced.end());
    median = voiced[voiced.size() / 2];
  }
  std::vector<double> f0(frames, 0.0);
  {
    double held = 0, s1 = 0, s2 = 0;
    const double hold = std::exp(-dt / 0.15), a = std::exp(-dt / 0.1);
    for (size_t i = 0; i < frames; ++i) {
      if (!std::isnan(raw[i])) {
        float near[5];
        int n = 0;
        for (size_t k = i >= 2 ? i - 2 : 0; k <= i + 2 && k < frames; ++k) {
          if (!std::isnan(raw[k])) near[n++] = raw[k];
        }
        std::nth_element(near, near + n / 2, near + n);
        held = std::clamp(double(near[n / 2] - median), -8.0, 8.0);
      } else {
        held *= hold;
      }
      if (speaking[i] == 0) held = 0;
      s1 = a * s1 + (1 - a) * held;
      s2 = a * s2 + (1 - a) * s1;
      f0[i] = s2;
    }
  }

  std::vector<double> prominence;  // per stressed syllable, standardized over the clip below
  // Phrase onsets in the pitch axis: a raised-cosine rise over the lead
  // before the voice, then an exponential return; onsets close together
  // take the larger.
  std::vector<double> onset(frames, 0.0);
  if (st.phraseLift != 0 || st.phraseSwingYaw != 0 || st.phraseSwingRoll != 0) {
    for (size_t k = 0; k < frames; ++k) {
      if (!phraseStart[k]) continue;
      const double t0 = double(k) * dt;
      for (size_t i = frameAt(t0 - st.phraseLiftLead); i < frames; ++i) {
        const double u = double(i) * dt - t0;
        if (u < -st.phraseLiftLead) continue;
        const double g = u < 0 ? 0.5 * (1 + std::cos(M_PI * u / st.phraseLiftLead)) : std::exp(-u / st.phraseLiftDecay);
        if (u > 0 && g < 1e-3) break;
        onset[i] = std::max(onset[i], g);
      }
    }
  }

  // Stressed syllables: in each word, the vowel with the largest
  // duration x loudness, if it is long enough to carry stress.
  {
    double bestScore = 0, bestTime = -1;
    auto closeWord = [&] {
      if (bestTime >= 0) {
        m.stressTimes.push_back(bestTime);
        // Prominence: louder and longer, and higher in the voice (a pitch accent).
        prominence.push_back(std::log(bestScore) + 0.5 * f0[frameAt(bestTime + 0.05)]);
      }
      bestScore = 0, bestTime = -1;
    };
    for (size_t i = 0; i < events.size(); ++i) {
      const SpeechEvent& e = events[i];
      if (e.kind == SpeechEvent::WordStart || e.kind == SpeechEvent::ClauseEnd) closeWord();
      if (e.kind != SpeechEvent::Phoneme || !isVowelPhoneme(e.phoneme)) continue;
      const double until = phonemeEnd(events, i, e.seconds + 0.05);
      const double duration = until - e.seconds;
      const double loudness = std::pow(10.0, feature(frameAt(0.5 * (e.seconds + until)), kEnergy) / 20.0);
      if (duration >= 0.07 && duration * loudness > bestScore) bestScore = duration * loudness, bestTime = e.seconds;
    }
    closeWord();
  }

  standardize(prominence);

  // Nods: a raised-cosine bump of the style's duration at a stressed onset.
  // With nod.prosody > 0 the stresses that get one, and how deep, follow
  // their prominence: a score mixing it with chance, over the threshold
  // that passes the style's share of stresses.
  std::vector<double> nod(frames, 0.0);
  double lastNod = -1e9;
  const double rho = st.nodProsody, threshold = rho > 0 ? normalQuantile(1 - st.nodProbability) : 0;
  for (size_t k = 0; k < m.stressTimes.size(); ++k) {
    const double s = m.stressTimes[k];
    const double draw = random.uniform();
    double size = random.uniform(0.7, 1.3);
    bool take = draw < st.nodProbability;
    if (rho > 0) {
      take = rho * prominence[k] + std::sqrt(1 - rho * rho) * normalQuantile(1 - draw) >= threshold;
      size = 1 + rho * 0.3 * std::tanh(prominence[k]) + (1 - rho) * (size - 1);
    }
    if (!take || s - lastNod < st.nodMinInterval) continue;
    lastNod = s;
    m.nodTimes.push_back(s);
    for (size_t i = frameAt(s); i < frames && double(i) * dt <= s + st.nodDuration; ++i) {
      const double tau = (double(i) * dt - s) / st.nodDuration;
      if (tau < 0) continue;
      nod[i] = std::max(nod[i], size * std::pow(std::sin(M_PI * tau), 2));
    }
  }

  // Sway: three angles and three translations, each an Ornstein-Uhlenbeck
  // process with the style's time constant and stationary deviation.
  const double ou = std::exp(-dt / st.swayTimeConstant), ouNoise = std::sqrt(1 - ou * ou);
  // The OU process is rough frame to frame (white-noise driven); a 150 ms
  // low-pass after it makes it a body's sway rather than tracker noise.
  double ouState[6], sway[6];
  const double swaySmooth = std::exp(-dt / 0.15);
  for (int k = 0; k < 6; ++k) sway[k] = ouState[k] = random.normal() * (k < 3 ? st.swayAngle : st.swayTranslation);

  const double rise = std::exp(-dt / 0.15), fall = std::exp(-dt / st.restTimeConstant);
  const double turnOmega = 1.0 / st.turnTimeConstant;
  double talk = 0, yawTarget = 0, yaw = 0, yawVelocity = 0;
  m.poses.resize(frames);
  m.nod.resize(frames);
  for (size_t i = 0; i < frames; ++i) {
    const double a = speaking[i] > talk ? rise : fall;
    talk = a * talk + (1 - a) * speaking[i];
    if (phraseStart[i]) {
      const double z = std::clamp(random.normal(), -2.5, 2.5);
      if (st.turnAlternation == 0.5) {
        yawTarget = st.turnBias + st.turnAmplitude * z;
      } else {  // the other side of the bias from the last target, at the style's odds
        const double side = (random.uniform() < st.turnAlternation ? -1 : 1) * (yawTarget - st.turnBias >= 0 ? 1 : -1);
        yawTarget = st.turnBias + side * st.turnAmplitude * std::abs(z);
      }
    }
    // Critically damped spring towards the target, which fades with speech.
    const double goal = talk * yawTarget;
    const double accel = turnOmega * turnOmega * (goal - yaw) - 2 * turnOmega * yawVelocity;
    yawVelocity += accel * dt;
    yaw += yawVelocity * dt;
    for (int k = 0; k < 6; ++k) {
      ouState[k] = ou * ouState[k] + ouNoise * random.normal() * (k < 3 ? st.swayAngle : st.swayTranslation);
      sway[k] = swaySmooth * sway[k] + (1 - swaySmooth) * ouState[k];
    }

    const double A = st.amplitude;
    const double dPitch =
        A * (talk * (st.speakPitch + st.pitchPerSemitone * f0[i]) + st.nodAmplitude * nod[i] + st.phraseLift * onset[i]) +
        sway[0];
    const double dYaw = A * (talk * (st.speakYaw + st.yawPerSemitone * f0[i]) + yaw + st.phraseSwingYaw * onset[i]) + sway[1];
    const double dRoll =
        A * (talk * (st.speakRoll + st.rollPerSemitone * f0[i]) + st.rollPerYaw * yaw + st.phraseSwingRoll * onset[i]) +
        sway[2];
    // Rotating about the neck moves the head: origin at (0, -L, 0) from the
    // pivot in the camera frame (y down).
    const Eigen::Matrix3d R = (Eigen::AngleAxisd(dPitch * kDeg, Eigen::Vector3d::UnitX()) *
                               Eigen::AngleAxisd(dYaw * kDeg, Eigen::Vector3d::UnitY()) *
                               Eigen::AngleAxisd(dRoll * kDeg, Eigen::Vector3d::UnitZ()))
                                  .toRotationMatrix();
    const Eigen::Vector3d v(0, -st.neckPivot, 0);
    const Eigen::Vector3d shift = R * v - v;
    HeadPose& p = m.poses[i];
    p.pitch = float((st.restPitch + dPitch) * kDeg);
    p.yaw = float((st.restYaw + dYaw) * kDeg);
    p.roll = float((st.restRoll + dRoll) * kDeg);
    p.tx = float(st.restTx + shift.x() + sway[3]);
    p.ty = float(st.restTy + shift.y() + sway[4]);
    p.tz = float(st.restTz + shift.z() + sway[5]);
    m.nod[i] = float(std::min(1.0, nod[i]));
  }

  // Blinks at the style's rate (not driven by speech): 70 ms closing, 130 ms opening.
  m.blink.assign(frames, 0.0f);
  if (st.blinkRate > 0) {
    double t = random.uniform(0.3, 2.0);
    while (t < double(frames) * dt) {
      for (size_t i = frameAt(t); i < frames && double(i) * dt < t + 0.2; ++i) {
        const double u = double(i) * dt - t;
        if (u < 0) continue;
        m.blink[i] = float(u < 0.07 ? u / 0.07 : std::max(0.0, 1 - (u - 0.07) / 0.13));
      }
      t += std::max(1.2, -std::log(1 - random.uniform()) / st.blinkRate);
    }
  }
  return m;
}

std::vector<HeadPose> addTrackerJitter(const std::vector<HeadPose>& poses, const SpeakerStyle& st, Random& random) {
  std::vector<HeadPose> out = poses;
  const auto a = float(st.jitterAngle * kDeg), t = float(st.jitterTranslation);
  for (HeadPose& p : out) {
    p.pitch += a * float(random.normal());
    p.yaw += a * float(random.normal());
    p.roll += a * float(random.normal());
    p.tx += t * float(random.normal());
    p.ty += t * float(random.normal());
    p.tz += t * float(random.normal());
  }
  return out;
}

}  // namespace posetalk
