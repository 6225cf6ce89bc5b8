#include "src/face/arkit_blendshapes.h"

#include <algorithm>
#include <cctype>

namespace posetalk {
namespace {

std::string lower(std::string s) {
  for (char& c : s) c = char(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

bool endsWith(const std::string& s, const std::string& tail) {
  return s.size() >= tail.size() && s.compare(s.size() - tail.size(), tail.size(), tail) == 0;
}

// Modes that are another ARKit curve under another name.
const std::vector<std::pair<std::string, std::vector<std::string>>>& aliases() {
  static const std::vector<std::pair<std::string, std::vector<std::string>>> kAliases = {
      {"mouthrollin", {"mouthrolllower", "mouthrollupper"}},
  };
  return kAliases;
}

// ARKit's curves that end in Left/Right without being one side of a pair:
// the jaw and the mouth moving sideways.
bool sideways(const std::string& curve) {
  return curve == "JawLeft" || curve == "JawRight" || curve == "MouthLeft" || curve == "MouthRight";
}

}  // namespace

const std::vector<std::string>& arkitCurveNames() {
  static const std::vector<std::string> kNames = {
      "EyeBlinkLeft",     "EyeLookDownLeft",   "EyeLookInLeft",      "EyeLookOutLeft",      "EyeLookUpLeft",
      "EyeSquintLeft",    "EyeWideLeft",       "EyeBlinkRight",      "EyeLookDownRight",    "EyeLookInRight",
      "EyeLookOutRight",  "EyeLookUpRight",    "EyeSquintRight",     "EyeWideRight",        "JawForward",
      "JawRight",         "JawLeft",           "JawOpen",            "MouthClose",          "MouthFunnel",
      "MouthPucker",      "MouthRight",        "MouthLeft",          "MouthSmileLeft",      "MouthSmileRight",
      "MouthFrownLeft",   "MouthFrownRight",   "MouthDimpleLeft",    "MouthDimpleRight",    "MouthStretchLeft",
      "MouthStretchRight", "MouthRollLower",   "MouthRollUpper",     "MouthShrugLower",     "MouthShrugUpper",
      "MouthPressLeft",   "MouthPressRight",   "MouthLowerDownLeft", "MouthLowerDownRight", "MouthUpperUpLeft",
      "MouthUpperUpRight", "BrowDownLeft",     "BrowDownRight",      "BrowInnerUp",         "BrowOuterUpLeft",
      "BrowOuterUpRight", "CheekPuff",         "CheekSquintLeft",    "CheekSquintRight",    "NoseSneerLeft",
      "NoseSneerRight",   "TongueOut"};
  return kNames;
}

std::string canonicalBlendshapeName(const std::string& name) {
  const std::string n = lower(name);
  for (const char* side : {"left", "right"}) {
    const std::string s = side;
    for (const std::string& tail : {"_" + s, "." + s, "_" + s.substr(0, 1), "." + s.substr(0, 1)}) {
      if (endsWith(n, tail) && n.size() > tail.size()) return n.substr(0, n.size() - tail.size()) + s;
    }
  }
  return n;
}

std::string arkitBlendshapeName(const std::string& name) {
  const std::string c = canonicalBlendshapeName(name);
  for (const std::string& curve : arkitCurveNames()) {
    if (lower(curve) != c) continue;
    std::string raw = curve;
    raw[0] = char(std::tolower(static_cast<unsigned char>(raw[0])));
    if (!sideways(curve)) {
      if (endsWith(raw, "Left")) raw = raw.substr(0, raw.size() - 4) + "_L";
      if (endsWith(raw, "Right")) raw = raw.substr(0, raw.size() - 5) + "_R";
    }
    return raw;
  }
  return "";
}

bool drivenThroughArkit(const std::string& name) {
  const std::string c = canonicalBlendshapeName(name);
  for (const std::string& curve : arkitCurveNames()) {
    const std::string k = lower(curve);
    if (k == c || (!sideways(curve) && (k == c + "left" || k == c + "right"))) return true;
  }
  for (const auto& alias : aliases()) {
    if (alias.first == c) return true;
  }
  return false;
}

std::vector<std::vector<int>> arkitCurveSources(const std::vector<std::string>& expressionNames) {
  std::vector<std::string> names;
  for (const std::string& n : expressionNames) names.push_back(canonicalBlendshapeName(n));
  auto find = [&](const std::string& wanted) {
    std::vector<int> found;
    for (size_t j = 0; j < names.size(); ++j) {
      if (names[j] == wanted) found.push_back(int(j));
    }
    return found;
  };
  std::vector<std::vector<int>> sources;
  for (const std::string& curve : arkitCurveNames()) {
    const std::string c = lower(curve);
    std::vector<int> s = find(c);
    const bool left = endsWith(c, "left"), right = endsWith(c, "right");
    if (s.empty() && (left || right)) s = find(c.substr(0, c.size() - (left ? 4 : 5)));  // one mode for both sides
    if (s.empty() && !left && !right) {  // both sides' modes for one curve
      for (const char* side : {"left", "right"}) {
        for (int j : find(c + side)) s.push_back(j);
      }
    }
    if (s.empty()) {
      for (const auto& [mode, curves] : aliases()) {
        if (std::find(curves.begin(), curves.end(), c) != curves.end()) s = find(mode);
      }
    }
    sources.push_back(s);
  }
  return sources;
}

ExpressionRetarget::ExpressionRetarget(const std::vector<std::string>& from, const std::vector<std::string>& to) {
  const std::vector<std::vector<int>> fromCurves = arkitCurveSources(from), toCurves = arkitCurveSources(to);
  sources_.resize(to.size());
  for (size_t k = 0; k < to.size(); ++k) {
    const std::string name = canonicalBlendshapeName(to[k]);
    std::vector<std::pair<int, float>>& s = sources_[k];
    for (size_t j = 0; j < from.size() && s.empty(); ++j) {
      if (canonicalBlendshapeName(from[j]) == name) s.push_back({int(j), 1.0f});
    }
    if (!s.empty()) continue;
    // The curves this mode helps make, each read back from `from`'s modes:
    // ICT's browInnerUp_L is half of BrowInnerUp, which the built-in head's
    // browInnerUp drives whole.
    std::vector<size_t> curves;
    for (size_t c = 0; c < toCurves.size(); ++c) {
      if (!fromCurves[c].empty() && std::find(toCurves[c].begin(), toCurves[c].end(), int(k)) != toCurves[c].end()) {
        curves.push_back(c);
      }
    }
    for (size_t c : curves) {
      for (int j : fromCurves[c]) {
        const float w = 1.0f / float(curves.size() * fromCurves[c].size());
        auto it = std::find_if(s.begin(), s.end(), [&](const auto& p) { return p.first == j; });
        if (it == s.end()) s.push_back({j, w});
        else it->second += w;
      }
    }
  }
}

int ExpressionRetarget::driven() const {
  return int(std::count_if(sources_.begin(), sources_.end(), [](const auto& s) { return !s.empty(); }));
}

void ExpressionRetarget::apply(const float* from, float* to) const {
  for (size_t k = 0; k < sources_.size(); ++k) {
    float v = 0;
    for (const auto& [j, w] : sources_[k]) v += w * from[j];
    to[k] = v;
  }
}

}  // namespace posetalk
