// Repulsive term (Section 3.1, eqs. 2-3): per cylinder, the displacement dx_i = gain * f_i
// (f_i of eq. 1, clamped per cycle) is mapped to joint motion of the cylinder's joint subset by
// a damped least-squares pseudo-inverse of its translational Jacobian, dq_i = J_i^+ dx_i;
// dq_r = sum_i dq_i.
// Real-time safety: every function is real-time safe (fixed-size Eigen::JacobiSVD, no heap
// allocation, no exceptions; tests/unit/control/repulsive_test.cpp counts allocations). Pure
// functions: outputs go to caller-provided arguments.
// Derivation: docs/control.md, "Eqs. 2-3: repulsive term".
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

/// Largest gain sigma / (sigma^2 + lambda(sigma)^2) over all sigma >= 0 for the damping law:
/// the bound |dq| <= dls_gain_bound * |dx|. Real-time safe.
double dls_gain_bound(const DlsParams& params) noexcept;

/// dq = J^+ dx (damped least squares) using only the joints with mask[j] = true; the
/// other entries of dq are zero. `jacobian` is 3 x n (n = number of joints, columns of joints
/// outside the mask are ignored); dq is resized to n. Returns false (dq = 0) for empty masks or
/// non-finite input. Real-time safe (fixed-size JacobiSVD, no allocation).
bool damped_least_squares(const Jacobian3& jacobian, const std::array<bool, kMaxJoints>& mask, const Vec3& dx,
                          const DlsParams& params, JointVec& dq, DlsInfo* info = nullptr) noexcept;

}  // namespace proxguard
