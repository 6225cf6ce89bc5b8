// A pinhole camera at the origin looking down +z, OpenCV axes (x right, y
// down), as the head pose convention assumes. Pixel (0,0) is the top-left
// corner of the top-left pixel; pixel centres are at +0.5.
#pragma once

#include <Eigen/Core>

#include <cmath>

namespace posetalk {

struct PinholeCamera {
  int width = 512, height = 512;
  float fx = 0, fy = 0, cx = 0, cy = 0;  // pixels

  // Vertical field of view in degrees, principal point at the centre.
  static PinholeCamera fromFieldOfView(int width, int height, float fovYDegrees) {
    PinholeCamera c;
    c.width = width;
    c.height = height;
    c.fy = 0.5f * float(height) / std::tan(0.5f * fovYDegrees * float(M_PI) / 180.0f);
    c.fx = c.fy;
    c.cx = 0.5f * float(width);
    c.cy = 0.5f * float(height);
    return c;
  }
  // Where a camera-space point lands in the image (pixels).
  Eigen::Vector2f project(const Eigen::Vector3f& p) const {
    return {fx * p.x() / p.z() + cx, fy * p.y() / p.z() + cy};
  }
  // The (unnormalized) direction through image position (px, py).
  Eigen::Vector3f direction(float px, float py) const {
    return {(px - cx) / fx, (py - cy) / fy, 1.0f};
  }
};

}  // namespace posetalk
