// Preparatory term (Section 3.1, eqs. 4-5, Figure 10): turn the arm so that a collision would
// hit it along the direction a variable-stiffness joint (VSJ) can absorb. theta (eq. 4) is the
// folded angle from V_soft to V_obs'; eq. 5 is generalised to the minimum-norm joint step
// that turns V_obs' by -theta, from the exact sensitivity d theta'/dq. Also the clearance gate
// (our addition), which keeps dq_p from moving the arm towards an obstacle.
// Real-time safety: every function is real-time safe (no allocation, no exceptions). Pure
// functions: outputs go to caller-provided arguments, nothing is retained.
// Derivation: docs/control.md, "Eqs. 4-5: preparatory term" and "Clearance gate".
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

/// Eq. 5 generalised (docs/control.md): dq = -gain * theta * g / |g|^2 on the joints with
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

/// Clearance gate of the preparatory step (our addition). normals[0..count) are joint-space
/// normals a_k = J_k^T n_k (n_k: unit direction in which a point of a cylinder moves away from
/// its obstacle); dq is replaced by a point of the cone {a_k . dq >= 0 for all k} (8 sweeps of
/// cyclic projections), or by 0 when none is found. Normals with |a_k| = 0 are skipped.
/// Real-time safe. Derivation: docs/control.md, "Clearance gate".
GateResult clearance_gate(const std::array<JointVec, kMaxGateConstraints>& normals, int count,
                          JointVec& dq) noexcept;

}  // namespace proxguard
