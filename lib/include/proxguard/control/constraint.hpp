// Task constraint (Section 4.2, eqs. 6-8, Table 3): project joint angles onto the manifold
// where the tool z axis V_cur equals the target axis V_tar (the glass held upright). The
// projection is full-rank Gauss-Newton on the two tilt components of V_cur (Table 3 with its
// loop condition corrected); the paper's scalar g of eq. 7 is kept for reporting and for the
// comparison function project_to_constraint_scalar().
// Real-time safety: every function is real-time safe (no allocation, no exceptions); the
// projections call forward_kinematics and joint_axis (robot.hpp) on caller-provided scratch
// frames. Nothing is retained between calls.
// Derivation: docs/control.md, "Eqs. 6-8 and Table 3: task constraint projection".
#pragma once

#include <array>

#include "proxguard/core/types.hpp"
#include "proxguard/model/robot.hpp"

namespace proxguard {

/// Eq. 7: g = 1 - V_tar . V_cur (0 on the manifold, 2 upside down). Real-time safe.
double constraint_g(const Vec3& v_tar, const Vec3& v_cur) noexcept;
/// Angle between V_cur and V_tar, radians (the glass tilt). Real-time safe.
double tilt_angle_rad(const Vec3& v_tar, const Vec3& v_cur) noexcept;

enum class ProjectionStatus {
  kConverged = 0,  ///< |e| <= epsilon and upright
  kNotConverged,   ///< iteration budget exhausted (q holds the last iterate)
  kSingular,       ///< the free joints cannot tilt the tool (rank-deficient J_e)
  kBadInput,       ///< wrong size or non-finite q; q unchanged
};

/// Name of a status ("converged", "not_converged", "singular", "bad_input"). Real-time safe.
const char* to_string(ProjectionStatus status) noexcept;

struct ConstraintParams {
  Vec3 target_axis = Vec3::UnitZ();  ///< V_tar in the base frame (unit)
  double epsilon = 1e-6;             ///< on |e| (full-rank: ~ tilt in rad; scalar: on g)
  int max_iterations = 10;
  double max_step_rad = 0.5;  ///< per-iteration |dq|_inf cap (robustness far from M)
  double damping = 1e-6;      ///< mu of the pseudo-inverse
};

struct ProjectionResult {
  ProjectionStatus status = ProjectionStatus::kBadInput;
  int iterations = 0;     ///< Newton updates performed
  double error = 0.0;     ///< final |e| (full-rank) or g (scalar)
  double tilt_rad = 0.0;  ///< final tilt of the tool axis from V_tar
};

/// Full-rank Gauss-Newton projection (corrected Table 3). Only joints with free[j] move.
/// `frames` is scratch (overwritten; holds the FK of the returned q). Real-time safe.
ProjectionResult project_to_constraint(const RobotModel& model, const ConstraintParams& params,
                                       const std::array<bool, kMaxJoints>& free, JointVec& q,
                                       LinkFrames& frames) noexcept;

/// The paper's scalar version for comparison (eq. 7 with Newton-Raphson, loop condition fixed):
/// q <- q - grad g^T g / |grad g|^2 while g > epsilon. Converges linearly (docs/control.md).
/// Real-time safe.
ProjectionResult project_to_constraint_scalar(const RobotModel& model, const ConstraintParams& params,
                                              const std::array<bool, kMaxJoints>& free, JointVec& q,
                                              LinkFrames& frames) noexcept;

}  // namespace proxguard
