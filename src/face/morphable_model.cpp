#include "src/face/morphable_model.h"

#include <cmath>

#include "src/core/error.h"

namespace posetalk {

const char* faceMaterialName(FaceMaterial m) {
  switch (m) {
    case FaceMaterial::kSkin: return "skin";
    case FaceMaterial::kSclera: return "sclera";
    case FaceMaterial::kIris: return "iris";
    case FaceMaterial::kTeeth: return "teeth";
    case FaceMaterial::kMouthInterior: return "mouth_interior";
    case FaceMaterial::kHair: return "hair";
    case FaceMaterial::kLash: return "lashes";
  }
  return "unknown";
}

void MorphableModel::evaluate(const float* identity, const float* expression,
                              float* vertices) const {
  Eigen::Map<Eigen::VectorXf> out(vertices, mean.size());
  out = mean;
  if (identity && identityCount() > 0) {
    out.noalias() += identityBasis * Eigen::Map<const Eigen::VectorXf>(identity, identityCount());
  }
  if (expression && expressionCount() > 0) {
    out.noalias() +=
        expressionBasis * Eigen::Map<const Eigen::VectorXf>(expression, expressionCount());
  }
}

void MorphableModel::evaluateIdentity(const float* identity, float* neutral) const {
  evaluate(identity, nullptr, neutral);
}

void MorphableModel::evaluateExpression(const float* neutral, const float* expression, float* vertices) const {
  Eigen::Map<Eigen::VectorXf> out(vertices, mean.size());
  out = Eigen::Map<const Eigen::VectorXf>(neutral, mean.size());
  if (!expression || expressionCount() == 0) return;
  if (expressionSpans.size() != size_t(expressionCount())) {
    out.noalias() += expressionBasis * Eigen::Map<const Eigen::VectorXf>(expression, expressionCount());
    return;
  }
  // Mode by mode, span by span: each row sums its modes in mode order, so the
  // result does not depend on how the spans fall.
  for (int c = 0; c < expressionCount(); ++c) {
    const float w = expression[c];
    if (w == 0.0f) continue;
    for (const auto& [begin, end] : expressionSpans[size_t(c)]) {
      out.segment(begin, end - begin) += w * expressionBasis.col(c).segment(begin, end - begin);
    }
  }
}

void MorphableModel::buildExpressionSpans() {
  expressionSpans.assign(size_t(expressionCount()), {});
  const int vertices = vertexCount();
  constexpr int kGap = 8;  // vertices: closer spans are merged (fewer, longer loops)
  for (int c = 0; c < expressionCount(); ++c) {
    auto& spans = expressionSpans[size_t(c)];
    const auto col = expressionBasis.col(c);
    for (int v = 0; v < vertices; ++v) {
      if (col[3 * v] == 0.0f && col[3 * v + 1] == 0.0f && col[3 * v + 2] == 0.0f) continue;
      if (!spans.empty() && 3 * v - spans.back().second <= 3 * kGap) {
        spans.back().second = 3 * v + 3;
      } else {
        spans.emplace_back(3 * v, 3 * v + 3);
      }
    }
  }
}

Eigen::VectorXf MorphableModel::evaluate(const Eigen::VectorXf& identity,
                                         const Eigen::VectorXf& expression) const {
  POSETALK_CHECK(identity.size() == identityCount() && expression.size() == expressionCount());
  Eigen::VectorXf v(mean.size());
  evaluate(identity.data(), expression.data(), v.data());
  return v;
}

void MorphableModel::validate(const std::string& what) const {
  const auto n = mean.size();
  if (n == 0 || n % 3 != 0) fail("{}: the mean shape has {} values, not 3 per vertex", what, n);
  // Finite and within a few metres (millimetres): a NaN here renders a video with no head.
  auto sane = [](const auto& a) { return a.allFinite() && (a.size() == 0 || a.cwiseAbs().maxCoeff() < 1e5f); };
  if (!sane(mean)) fail("{}: the mean shape holds NaN, infinite or absurd (over 100 m) values", what);
  if (!sane(identityBasis) || !sane(expressionBasis)) fail("{}: a shape basis holds NaN, infinite or absurd values", what);
  const auto v = uint32_t(n / 3);
  if (identityBasis.rows() != n && identityBasis.cols() > 0) fail("{}: identity basis has {} rows, expected {}", what, identityBasis.rows(), n);
  if (expressionBasis.rows() != n && expressionBasis.cols() > 0) fail("{}: expression basis has {} rows, expected {}", what, expressionBasis.rows(), n);
  if (identityNames.size() != size_t(identityCount())) fail("{}: {} identity names for {} modes", what, identityNames.size(), identityCount());
  if (expressionNames.size() != size_t(expressionCount())) fail("{}: {} expression names for {} modes", what, expressionNames.size(), expressionCount());
  if (triangles.empty() || triangles.size() % 3 != 0) fail("{}: no triangles", what);
  for (uint32_t i : triangles) {
    if (i >= v) fail("{}: a triangle uses vertex {} of {}", what, i, v);
  }
  if (materials.size() != triangles.size() / 3) fail("{}: {} materials for {} triangles", what, materials.size(), triangles.size() / 3);
  if (!uvs.empty() && uvs.size() != size_t(v) * 2) fail("{}: {} UVs for {} vertices", what, uvs.size() / 2, v);
  if (!albedo.empty() && albedo.size() != size_t(v) * 3) fail("{}: {} albedo values for {} vertices", what, albedo.size() / 3, v);
  if (!gloss.empty() && gloss.size() != size_t(v)) fail("{}: {} gloss values for {} vertices", what, gloss.size(), v);
  for (float g : gloss) {
    if (!(g >= 0 && g <= 100)) fail("{}: a gloss value of {} (expected 0 to 100)", what, g);
  }
  if (albedo.empty() && texture.empty()) fail("{}: neither per-vertex albedo nor a texture", what);
  for (const std::vector<float>* a : {&uvs, &albedo}) {
    for (float x : *a) {
      if (!std::isfinite(x)) fail("{}: its {} hold NaN or infinite values", what, a == &uvs ? "UVs" : "albedo values");
    }
  }
  if (!texture.empty() && (uvs.empty() || texture.size() != size_t(textureWidth) * size_t(textureHeight) * 3)) {
    fail("{}: a texture needs UVs and {}x{}x3 bytes", what, textureWidth, textureHeight);
  }
  for (const auto& [regionName, ids] : regions) {
    for (uint32_t i : ids) {
      if (i >= v) fail("{}: region {} uses vertex {} of {}", what, regionName, i, v);
    }
  }
}

}  // namespace posetalk
