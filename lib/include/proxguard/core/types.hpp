// Common fixed-size types. Everything the real-time path touches is sized at compile time
// (kMaxJoints, kMaxCylinders) so that no Eigen object allocates.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstdint>

namespace proxguard {

/// Largest serial chain supported (joints). Real-time safe types below are bounded by it.
inline constexpr int kMaxJoints = 8;
/// Largest number of approximating cylinders (Section 2.2 of the paper uses 2 for SS-Arm I).
inline constexpr int kMaxCylinders = 4;

using Vec3 = Eigen::Vector3d;
using Vec3f = Eigen::Vector3f;
using Mat3 = Eigen::Matrix3d;
using Mat4 = Eigen::Matrix4d;
using Iso3 = Eigen::Isometry3d;

/// Joint-space vector with a run-time size <= kMaxJoints and inline storage (never allocates).
using JointVec = Eigen::Matrix<double, Eigen::Dynamic, 1, 0, kMaxJoints, 1>;
/// Geometric Jacobian, rows vx vy vz wx wy wz, columns = joints; inline storage.
using Jacobian6 = Eigen::Matrix<double, 6, Eigen::Dynamic, 0, 6, kMaxJoints>;
/// Translational Jacobian (3 x n), inline storage.
using Jacobian3 = Eigen::Matrix<double, 3, Eigen::Dynamic, 0, 3, kMaxJoints>;

}  // namespace proxguard
