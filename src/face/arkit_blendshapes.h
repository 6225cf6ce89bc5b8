// ARKit's 52 blendshapes and the ways face models spell them: the shared
// vocabulary through which PGFace (trained on the built-in head's modes)
// drives any head whose modes carry these names (ICT-FaceKit, a glTF
// avatar), and through which the Live Link Face CSV is written.
//
// Names match without regard to case, with _L/_R, Left/Right, _Left/_Right
// and .L/.R alike (ICT-FaceKit's eyeBlink_L is Apple's eyeBlinkLeft, whose
// ARKit raw value is "eyeBlink_L"; Blender's eyeBlink.L the same).
#pragma once

#include <string>
#include <utility>
#include <vector>

namespace posetalk {

// The 52 curves as Live Link Face names its columns (EyeBlinkLeft ...
// TongueOut), in its order.
const std::vector<std::string>& arkitCurveNames();

// A name in one spelling: lower case, the side as a "left"/"right" suffix.
std::string canonicalBlendshapeName(const std::string& name);

// The ARKit blendshape `name` is, in ARKit's own spelling (the raw value of
// ARFaceAnchor.BlendShapeLocation: "jawOpen", "eyeBlink_L"); "" if none.
std::string arkitBlendshapeName(const std::string& name);

// Whether `name` is a name a mode may take to be driven through ARKit's
// curves: one of the 52, or one without its side (the built-in head's
// browDown, for both), or mouthRollIn (both lips).
bool drivenThroughArkit(const std::string& name);

// For each of the 52 curves, the expression modes of a model (by index into
// `expressionNames`) whose mean drives it; empty if the model has none.
// A mode without a side drives both sides (the built-in head's browDown:
// BrowDownLeft and BrowDownRight); a curve without a side takes the mean of
// the model's two sides (ICT-FaceKit's browInnerUp_L and _R: BrowInnerUp);
// the built-in head's mouthRollIn rolls both lips in: MouthRollLower and
// MouthRollUpper.
std::vector<std::vector<int>> arkitCurveSources(const std::vector<std::string>& expressionNames);

// Coefficients of one model's expression modes (`from`, e.g. the built-in
// head's, which PGFace predicts) carried over to another's (`to`, an
// avatar's) through the names they share: a mode of `to` takes the mode of
// `from` of the same name, else the ARKit curves it stands for, each the
// mean of the `from` modes that drive it (arkitCurveSources). A mode no name
// reaches stays 0.
class ExpressionRetarget {
 public:
  ExpressionRetarget(const std::vector<std::string>& from, const std::vector<std::string>& to);
  // How many modes of `to` some mode of `from` drives.
  int driven() const;
  // to[k] = sum of weight * from[j] over the pairs of mode k.
  void apply(const float* from, float* to) const;
  const std::vector<std::vector<std::pair<int, float>>>& sources() const { return sources_; }

 private:
  std::vector<std::vector<std::pair<int, float>>> sources_;  // per mode of `to`
};

}  // namespace posetalk
