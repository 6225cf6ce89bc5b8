// A morphable face model, the paper's Eq. 2: S = S_mean + B_id a_id + B_exp a_exp.
//
// Geometry in millimetres in the head frame (+x the subject's left, +y up,
// the face looking down +z; see head_pose.h). Sizes come from the model:
// ICT-FaceKit has 100 identity and 53 expression modes, BFM 80/64, the
// built-in head its own. Attributes are per vertex (vertices are split along
// UV seams on import), so a renderer needs nothing but these arrays.
#pragma once

#include <Eigen/Core>

#include <cstdint>
#include <map>
#include <string>
#include <utility>
#include <vector>

namespace posetalk {

// What a triangle is made of; the renderer shades each kind as such.
enum class FaceMaterial : uint8_t {
  kSkin = 0,
  kSclera = 1,
  kIris = 2,
  kTeeth = 3,
  kMouthInterior = 4,  // gums, tongue, the mouth's walls
  kHair = 5,           // the scalp's: long strands, combed down and back
  kLash = 6,           // eyelashes and brows: short hairs, no strand highlight
};
constexpr int kFaceMaterialCount = 7;
const char* faceMaterialName(FaceMaterial m);

struct MorphableModel {
  std::string name;    // e.g. "ict-facekit"
  std::string source;  // where it came from and what made it (provenance)
  // The files it was imported from: names as in the imported folder (no
  // machine's paths) and their SHA-256 digests, as `sha256sum` prints them.
  struct SourceFile {
    std::string name, sha256;
  };
  std::vector<SourceFile> sourceFiles;
  // Materials of the source that posetalk does not know: they render as
  // skin in a fallback colour that shows (magenta), and `model info` names
  // them.
  std::vector<std::string> unknownMaterials;

  Eigen::VectorXf mean;             // 3V: x0 y0 z0 x1 ...
  Eigen::MatrixXf identityBasis;    // 3V x identity modes
  Eigen::MatrixXf expressionBasis;  // 3V x expression modes
  std::vector<std::string> identityNames, expressionNames;

  std::vector<uint32_t> triangles;          // 3F, counter-clockwise seen from outside
  std::vector<FaceMaterial> materials;      // F
  std::vector<float> uvs;                   // 2V in [0,1], v up; empty if none
  std::vector<float> albedo;                // 3V linear RGB; empty if textured
  // Optional, V: how glossy the skin is at each vertex, scaling the
  // material's highlight (1: as the material; the forehead and the nose
  // shine more, the cheeks less). Empty: 1 everywhere.
  std::vector<float> gloss;
  int textureWidth = 0, textureHeight = 0;  // optional sRGB texture
  std::vector<uint8_t> texture;             // RGB8, row 0 at the top (v = 1)

  // Named vertex sets: at least "lower_face" (weighted 10x by PGFace),
  // "lips", "eyes", "mouth_interior".
  std::map<std::string, std::vector<uint32_t>> regions;

  int vertexCount() const { return int(mean.size() / 3); }
  int triangleCount() const { return int(triangles.size() / 3); }
  int identityCount() const { return int(identityBasis.cols()); }
  int expressionCount() const { return int(expressionBasis.cols()); }

  // Vertices (3V) for the given coefficients; nullptr means all zero.
  void evaluate(const float* identity, const float* expression, float* vertices) const;
  Eigen::VectorXf evaluate(const Eigen::VectorXf& identity, const Eigen::VectorXf& expression) const;

  // The identity part alone (mean + B_id a_id): a person's neutral face.
  // Speakers keep their identity for a whole video, so callers compute it once
  // and add expressions each frame with evaluateExpression.
  void evaluateIdentity(const float* identity, float* neutral) const;
  void evaluateExpression(const float* neutral, const float* expression, float* vertices) const;

  // Expression modes are local (a smile moves the mouth corners, not the
  // ears): each mode's nonzero rows as [begin, end) row spans, so that
  // evaluateExpression touches only what a mode moves. Built by
  // buildExpressionSpans(); without it evaluation is dense.
  std::vector<std::vector<std::pair<int, int>>> expressionSpans;
  void buildExpressionSpans();

  // Throws Error (naming `what`) if sizes disagree or indices are out of range.
  void validate(const std::string& what) const;
};

}  // namespace posetalk
