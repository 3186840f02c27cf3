// Pose -> isometry: fixed-axis roll-pitch-yaw (about x, then y, then z of the fixed frame),
// R = Rz(yaw) * Ry(pitch) * Rx(roll).
#include <Eigen/Geometry>

#include "proxguard/config.hpp"

namespace proxguard {

Iso3 Pose::isometry() const {
  Iso3 t = Iso3::Identity();
  t.linear() = (Eigen::AngleAxisd(rpy.z(), Vec3::UnitZ()) * Eigen::AngleAxisd(rpy.y(), Vec3::UnitY()) *
                Eigen::AngleAxisd(rpy.x(), Vec3::UnitX()))
                   .toRotationMatrix();
  t.translation() = xyz;
  return t;
}

}  // namespace proxguard
