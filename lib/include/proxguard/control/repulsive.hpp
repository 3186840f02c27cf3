// Repulsive term of the reactive controller (Section 3.1, eqs. 2-3).
//
// Per cylinder i: the force sum f_i of eq. 1 (ProximitySummary, proximity.hpp) gives the
// displacement dx_i = gain * f_i, clamped to |dx_i| <= max_displacement_m per cycle; the joints of
// the cylinder's subset (CylinderSpec::repulsive_joints; SS-Arm I: cylinder 1 -> joints 1-2,
// cylinder 2 -> joints 3-4) move its force application point by dx_i through
//   dq_i = J_i^+ dx_i                                                          (eq. 3)
// where J_i is the translational Jacobian of the application point restricted to the subset
// (x_i = F_i(q), eq. 2) and J^+ is a damped least-squares pseudo-inverse:
//   J^+ = sum_k  sigma_k / (sigma_k^2 + lambda^2)  v_k u_k^T      (SVD J = U S V^T)
// with damping that grows near singularities (Nakamura & Hanafusa 1986, Maciejewski & Klein 1988):
//   lambda^2 = (1 - (sigma_min / eps)^2) lambda_max^2   if sigma_min < eps,   0 otherwise.
// Then sigma / (sigma^2 + lambda^2) is bounded for every sigma (no blow-up at a stretched arm),
// and the solution is the exact pseudo-inverse away from singularities. dq_r = sum_i dq_i.
//
// The SVD is Eigen::JacobiSVD on a matrix with fixed maximum size 3 x kMaxJoints: no heap
// allocation (tests/unit/control/repulsive_test.cpp checks it with a malloc counter).
#pragma once

#include <array>

#include "proxguard/core/types.hpp"

namespace proxguard {

/// Parameters of the damped least-squares pseudo-inverse (controller.dls_damping_max,
/// controller.dls_sigma_threshold).
struct DlsParams {
  double damping_max = 0.05;      ///< lambda_max: damping at sigma_min = 0
  double sigma_threshold = 0.05;  ///< eps: damping starts below this singular value
};

/// Diagnostics of one damped least-squares solve.
struct DlsInfo {
  double sigma_min = 0.0;  ///< smallest of the min(3, k) singular values of the (sub-)Jacobian
  double lambda = 0.0;     ///< damping used
  int columns = 0;         ///< k, the number of joints in the subset
};

/// Displacement of eq. 3's right-hand side: gain * force, clamped to |dx| <= max_displacement_m
/// (direction kept). Non-finite input gives zero. Real-time safe.
Vec3 repulsive_displacement(const Vec3& force, double gain_m_per_n, double max_displacement_m) noexcept;

/// Largest gain sigma / (sigma^2 + lambda(sigma)^2) over all sigma >= 0 for the damping law above:
/// the bound |dq| <= dls_gain_bound * |dx|. Real-time safe.
double dls_gain_bound(const DlsParams& params) noexcept;

/// dq = J^+ dx (damped least squares, law above) using only the joints with mask[j] = true; the
/// other entries of dq are zero. `jacobian` is 3 x n (n = number of joints, columns of joints
/// outside the mask are ignored); dq is resized to n. Returns false (dq = 0) for empty masks or
/// non-finite input. Real-time safe (fixed-size JacobiSVD, no allocation).
bool damped_least_squares(const Jacobian3& jacobian, const std::array<bool, kMaxJoints>& mask, const Vec3& dx,
                          const DlsParams& params, JointVec& dq, DlsInfo* info = nullptr) noexcept;

}  // namespace proxguard
