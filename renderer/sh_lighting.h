// Second-order spherical-harmonics irradiance as Deep3DFaceRecon estimates
// it: 27 coefficients, 9 per colour channel (r0..r8, g0..g8, b0..b8), with
// Lambert's convolution constants folded into the basis (its compute_color).
// Deep3DFaceRecon adds 0.8 to each channel's first coefficient before use;
// the coefficients here are the ones used, after that addition.
#pragma once

#include <Eigen/Core>

#include <array>
#include <cmath>

namespace posetalk {

using ShCoefficients = std::array<float, 27>;

// Irradiance for a camera-space normal (OpenCV axes). Deep3DFaceRecon's
// camera has y up and z towards the viewer, so the normal is turned first.
inline Eigen::Vector3f shIrradiance(const ShCoefficients& sh, const Eigen::Vector3f& nCamera) {
  const float x = nCamera.x(), y = -nCamera.y(), z = -nCamera.z();
  const float pi = float(M_PI);
  const float a0 = pi, a1 = 2 * pi / std::sqrt(3.0f), a2 = 2 * pi / std::sqrt(8.0f);
  const float c0 = 1 / std::sqrt(4 * pi), c1 = std::sqrt(3.0f) / std::sqrt(4 * pi),
              c2 = 3 * std::sqrt(5.0f) / std::sqrt(12 * pi);
  const float basis[9] = {a0 * c0,
                          -a1 * c1 * y,
                          a1 * c1 * z,
                          -a1 * c1 * x,
                          a2 * c2 * x * y,
                          -a2 * c2 * y * z,
                          0.5f * a2 * c2 / std::sqrt(3.0f) * (3 * z * z - 1),
                          -a2 * c2 * x * z,
                          0.5f * a2 * c2 * (x * x - y * y)};
  Eigen::Vector3f e = Eigen::Vector3f::Zero();
  for (int c = 0; c < 3; ++c) {
    for (int k = 0; k < 9; ++k) e[c] += basis[k] * sh[size_t(c * 9 + k)];
  }
  return e.cwiseMax(0.0f);
}

}  // namespace posetalk
