#include "src/export/live_link_csv.h"

#include <algorithm>
#include <cmath>
#include <cstdio>

namespace posetalk {

std::string liveLinkTimecode(int64_t frame, double fps) {
  const double nominal = std::max(1.0, std::round(fps));
  const double t = double(frame) / fps;
  // A hair above the exact value so that 3/30 s stays frame 3, not 2.999.
  double seconds = std::floor(t + 1e-9);
  double inSecond = std::max(0.0, (t - seconds) * nominal + 1e-6);
  double ff = std::floor(inSecond);
  int millis = int(std::floor((inSecond - ff) * 1000));
  if (ff >= nominal) ff = nominal - 1, millis = 999;
  const int64_t s = int64_t(seconds);
  char text[64];
  std::snprintf(text, sizeof text, "%02lld:%02lld:%02lld:%02d.%03d", static_cast<long long>(s / 3600),
                static_cast<long long>(s / 60 % 60), static_cast<long long>(s % 60), int(ff), millis);
  return text;
}

std::string liveLinkCsvText(const MorphableModel& model, const ExportTake& take) {
  const std::vector<std::vector<int>> sources = arkitCurveSources(model.expressionNames);
  static const char* kHeadAndEyes[] = {"HeadYaw",     "HeadPitch",    "HeadRoll",      "LeftEyeYaw", "LeftEyePitch",
                                       "LeftEyeRoll", "RightEyeYaw", "RightEyePitch", "RightEyeRoll"};
  std::string out = "Timecode,BlendShapeCount";
  for (const std::string& n : arkitCurveNames()) out += "," + n;
  for (const char* n : kHeadAndEyes) out += std::string(",") + n;
  out += "\n";
  const size_t count = arkitCurveNames().size() + std::size(kHeadAndEyes);
  char cell[32];
  // %.9g: a float survives the text unchanged.
  auto put = [&](float v) {
    std::snprintf(cell, sizeof cell, ",%.9g", double(v));
    out += cell;
  };
  for (int64_t i = 0; i < take.frames(); ++i) {
    out += liveLinkTimecode(i, take.fps) + "," + std::to_string(count);
    const float* e = take.expression(i, model.expressionCount());
    for (const std::vector<int>& s : sources) {
      float sum = 0;
      for (int j : s) sum += e[j];
      put(s.empty() ? 0.0f : sum / float(s.size()));
    }
    // The scene rotation F R F = Rx(pitch) Ry(-yaw) Rz(-roll) (take.h):
    // the same angles about the scene's axes, yaw and roll mirrored.
    const HeadPose& p = take.poses[size_t(i)];
    put(0.0f - p.yaw);  // (0 - x: no "-0" in the file)
    put(p.pitch);
    put(0.0f - p.roll);
    for (int k = 0; k < 6; ++k) put(0.0f);
    out += "\n";
  }
  return out;
}

}  // namespace posetalk
