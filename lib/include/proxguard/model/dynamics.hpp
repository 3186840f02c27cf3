// Rigid-body dynamics of the chain, as far as the contact-hardness estimate needs it: the
// joint-space inertia matrix M(q) and the effective (reflected) mass of the arm at a point
// along a direction, from the link inertias the robot description brings
// (RobotModel::inertias; URDF <inertial>, the YAML `inertia` of every joint).
//   M(q)  = sum_i  m_i Jv_i^T Jv_i + Jw_i^T R_i I_i R_i^T Jw_i     (Jv_i at link i's centre of mass)
//   m_u   = 1 / (u^T Jv(p) M^-1 Jv(p)^T u)                          (Khatib's operational-space mass)
// Real-time safety: every function here is real-time safe (fixed-size Eigen storage, no
// allocation, no exceptions). Derivation and sources: docs/evaluation.md, "Contact hardness".
#pragma once

#include <Eigen/Core>

#include "proxguard/model/robot.hpp"

namespace proxguard {

/// n x n joint-space matrix with inline storage (never allocates).
using JointMatrix = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, kMaxJoints, kMaxJoints>;

/// M(q) at `frames` (forward_kinematics of q): out becomes num_joints x num_joints, symmetric.
/// Without inertias (model.has_inertia false) it is all zero. Real-time safe.
void joint_space_inertia(const RobotModel& model, const LinkFrames& frames, JointMatrix& out);

/// Effective mass (kg) of the arm at `point_base` (a point rigidly attached to `link`, 0..n,
/// base frame) along the unit direction `direction`: the mass a force along `direction` at that
/// point meets when the joints move freely under it (no actuator torque; every joint stiff in
/// the sense that no spring in it yields). +infinity when no joint moves the point along
/// `direction` (the base holds it); NaN without inertias or when M(q) is not positive definite.
/// Real-time safe.
double effective_mass(const RobotModel& model, const LinkFrames& frames, int link, const Vec3& point_base,
                      const Vec3& direction);

}  // namespace proxguard
