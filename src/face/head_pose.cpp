#include "src/face/head_pose.h"

namespace posetalk {

Eigen::Affine3f poseToTransform(const HeadPose& p) {
  const Eigen::Matrix3f r = (Eigen::AngleAxisf(p.pitch, Eigen::Vector3f::UnitX()) *
                             Eigen::AngleAxisf(p.yaw, Eigen::Vector3f::UnitY()) *
                             Eigen::AngleAxisf(p.roll, Eigen::Vector3f::UnitZ()))
                                .toRotationMatrix();
  const Eigen::Matrix3f headToOpenFace = Eigen::Vector3f(1, -1, -1).asDiagonal();
  Eigen::Affine3f t = Eigen::Affine3f::Identity();
  t.linear() = r * headToOpenFace;
  t.translation() = Eigen::Vector3f(p.tx, p.ty, p.tz);
  return t;
}

}  // namespace posetalk
