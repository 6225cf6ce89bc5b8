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
  // a_k c_k: Lambert's band factors times the SH normalization (compile-time constants).
  constexpr float kPi = 3.14159265358979f;
  constexpr float k0 = kPi * 0.28209479f;                    // pi / sqrt(4 pi)
  constexpr float k1 = (2 * kPi / 1.7320508f) * 0.48860251f;  // 2pi/sqrt(3) * sqrt(3)/sqrt(4pi)
  constexpr float k2 = (2 * kPi / 2.8284271f) * 1.09254843f;  // 2pi/sqrt(8) * 3 sqrt(5)/sqrt(12pi)
  const float basis[9] = {k0,
                          -k1 * y,
                          k1 * z,
                          -k1 * x,
                          k2 * x * y,
                          -k2 * y * z,
                          0.5f * k2 / 1.7320508f * (3 * z * z - 1),
                          -k2 * x * z,
                          0.5f * k2 * (x * x - y * y)};
  Eigen::Vector3f e = Eigen::Vector3f::Zero();
  for (int c = 0; c < 3; ++c) {
    for (int k = 0; k < 9; ++k) e[c] += basis[k] * sh[size_t(c * 9 + k)];
  }
  return e.cwiseMax(0.0f);
}

}  // namespace posetalk
