// Preparatory term of the reactive controller (Section 3.1, eqs. 4-5): turn the arm so that a
// collision would hit it along the direction a variable-stiffness joint (VSJ) can absorb.
//
// Geometry (Figure 10): V_obs = the vector from the cylinder (the centre of its axis segment,
// origin + length/2 along z) to the obstacle (the proximity-weighted obstacle centroid of the
// ProximitySummary); V_obs' = its projection onto the x-y plane of the cylinder frame; V_soft =
// the soft direction (RobotModel::vsj_soft_axis, in the cylinder frame, perpendicular to the VSJ
// axis). Because the projection removes the axial component, any reference point on the axis
// (the centre, the force application point, the axis start) gives the same V_obs'.
//   theta' = atan2((V_soft x V_obs') . z, V_soft . V_obs')   signed angle about the cylinder z axis
//   theta  = theta' folded into [-90, 90) deg                                            (eq. 4)
// (+V_soft and -V_soft are equally soft, hence the fold.)
//
// Eq. 5 puts theta on one joint: dq_p = (0, theta, 0, 0, 0, 0, 0) for SS-Arm I's joint 2. That
// works only if turning that joint turns the cylinder about its own axis by the same angle, which
// depends on the kinematic structure (the paper says so). We therefore compute the sensitivity of
// theta' to each joint, g_k = d theta' / d q_k, exactly from the point Jacobian of the reference
// point (rotation and translation of the cylinder frame):
//   v = R^T (p_obs - c),  dv/dq_k = -(R^T w_k) x v - R^T Jv_k(c),
//   d theta'/dq_k = (v_x dv_y - v_y dv_x) / (v_x^2 + v_y^2),
// and take the minimum-norm joint step that makes theta' move by -theta:
//   dq_p = -gain * theta * g / |g|^2            over the allowed joints,
// then the rate limit |dq_p|_inf <= preparatory_rate_max_rad_s * dt (uniform scaling). With
// PreparatoryJoints::kVsj the only allowed joint is the VSJ (the literal eq. 5, which reduces to
// dq_vsj = gain * theta when that joint turns the cylinder about its axis, g = -1); with kCylinder
// (default) all joints that move the cylinder frame are allowed.
//
// All functions are real-time safe (no allocation, no exceptions).
#pragma once

#include <array>
#include <cstdint>

#include "proxguard/core/types.hpp"

namespace proxguard {

/// Eq. 4: fold an angle in [-pi, pi) into [-pi/2, pi/2) (adds or subtracts pi). Real-time safe.
double fold_half_turn(double theta_prime_rad) noexcept;

/// V_obs' and theta of eqs. 4-5 for one cylinder and obstacle point.
struct PreparatoryAngle {
  bool valid = false;                   ///< false when the obstacle lies (nearly) on the cylinder axis line
  Vec3 reference_point = Vec3::Zero();  ///< centre of the axis segment, base frame
  Vec3 v_obs_projected = Vec3::Zero();  ///< unit V_obs' in the cylinder frame (z = 0)
  double theta_prime_rad = 0.0;         ///< signed angle from V_soft to V_obs' about the cylinder z axis
  double theta_rad = 0.0;               ///< eq. 4, in [-pi/2, pi/2)
};

/// Computes V_obs', theta' and theta. `cylinder_frame` is the cylinder frame in the base frame,
/// `soft_axis` V_soft in the cylinder frame (its z component is ignored). Real-time safe.
PreparatoryAngle preparatory_angle(const Iso3& cylinder_frame, double cylinder_length_m,
                                   const Vec3& soft_axis, const Vec3& obstacle_point_base) noexcept;

/// d theta' / dq (n-vector) from the geometric Jacobian (rows vx vy vz wx wy wz, base frame) of
/// the reference point, a point rigidly attached to the cylinder. Zero when !angle.valid.
/// Real-time safe.
void preparatory_gradient(const Iso3& cylinder_frame, const PreparatoryAngle& angle,
                          const Vec3& obstacle_point_base, const Jacobian6& reference_point_jacobian,
                          JointVec& gradient) noexcept;

/// Parameters of the joint step (controller.preparatory_gain, controller.preparatory_rate_max_rad_s).
struct PreparatoryParams {
  double gain = 0.3;              ///< fraction of theta corrected per cycle
  double rate_max_rad_s = 0.5;    ///< |dq_p|_inf <= rate_max * dt
  double min_sensitivity = 0.05;  ///< |g| below this (rad/rad): the joints cannot turn V_obs'; no step
};

/// Eq. 5 generalised (see the file comment): dq = -gain * theta * g / |g|^2 on the joints with
/// mask[k], rate-limited. Returns false (dq = 0) when the angle is invalid or |g| is below
/// min_sensitivity. dq is resized to gradient.size(). Real-time safe.
bool preparatory_step(const PreparatoryAngle& angle, const JointVec& gradient,
                      const std::array<bool, kMaxJoints>& mask, const PreparatoryParams& params, double dt_s,
                      JointVec& dq) noexcept;

/// Outcome of clearance_gate().
enum class GateResult : std::uint8_t {
  kUnchanged = 0,  ///< dq already satisfied every constraint
  kProjected,      ///< dq was projected onto the feasible cone
  kZeroed,         ///< no feasible projection found in the fixed number of sweeps: dq = 0
};

/// Upper bound on the constraints of clearance_gate() (two per cylinder).
inline constexpr int kMaxGateConstraints = 2 * kMaxCylinders;

/// Clearance gate of the preparatory step (our addition; the paper's eq. 8 adds dq_p
/// unconditionally). Each constraint k is a joint-space normal a_k = J_k^T n_k, with n_k the
/// unit direction in which a point of a cylinder moves AWAY from its obstacle and J_k that
/// point's translational Jacobian: a_k . dq >= 0 means dq does not move the point towards the
/// obstacle (to first order). The preparatory step only turns the VSJ; it must never trade
/// clearance for alignment, so dq is replaced by a point of the cone {a_k . dq >= 0 for all k}:
/// cyclic projections onto the violated half-spaces (8 sweeps; exact for one constraint, and
/// for several it returns a feasible point close to the projection), and dq = 0 if a constraint
/// is still violated by more than 1e-9 |a_k| |dq| after them (dq = 0 always satisfies the cone).
/// Normals with |a_k| = 0 (the point cannot move) are skipped. Real-time safe.
GateResult clearance_gate(const std::array<JointVec, kMaxGateConstraints>& normals, int count,
                          JointVec& dq) noexcept;

}  // namespace proxguard
