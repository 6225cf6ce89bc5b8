// Head pose and the one function that turns it into a rigid transform.
//
// Convention (DESIGN.md, as OpenFace writes it): p = (pitch, yaw, roll, tx,
// ty, tz), Euler angles in radians and a translation in millimetres, in the
// camera frame: x right, y down, the camera looking down +z (OpenCV axes).
// R = Rx(pitch) * Ry(yaw) * Rz(roll).
//
// Morphable models are stored in the head frame of the face-model world:
// +x the subject's left, +y up, the face looking down +z, millimetres. At
// pose 0 a head faces the camera, so the head frame is first turned into
// OpenFace's (y down, face towards -z): camera = T(t) * R * F * model with
// F = diag(1, -1, -1).
#pragma once

#include <Eigen/Geometry>

namespace posetalk {

struct HeadPose {
  float pitch = 0, yaw = 0, roll = 0;  // radians
  float tx = 0, ty = 0, tz = 0;        // millimetres
};

// Model (head frame, mm) to camera (OpenCV axes, mm).
Eigen::Affine3f poseToTransform(const HeadPose& pose);

}  // namespace posetalk
