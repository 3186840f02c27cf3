// Task constraint (Section 4.2, eqs. 6-8, Table 3): hold the glass upright, i.e. keep the tool z
// axis V_cur equal to the target axis V_tar (default +z of the base frame).
//
// The paper defines the scalar error  g(q) = 1 - V_tar . V_cur  (eq. 7), e = g(q) (eq. 6), and
// projects q = q_c + dq_r + dq_p (eq. 8) onto g = 0 by Newton-Raphson (Table 3). Two defects:
//  1. Table 3's loop condition is inverted: "while (|e| < eps) do q <- q - J^+ e" iterates only
//     when already converged and returns an off-manifold q unchanged. It must iterate WHILE
//     |e| > eps (bounded by a maximum iteration count).
//  2. The scalar g has zero gradient at its solution: g = 1 - cos(tilt) ~ tilt^2 / 2 and
//     |grad g| ~ sin(tilt), so the Newton step g / |grad g| ~ tilt / 2 only halves the tilt per
//     iteration (linear convergence, ~17 iterations from 0.1 rad to 1e-6 rad) and the
//     pseudo-inverse of a vanishing gradient is ill-conditioned near the manifold.
// We keep g for reporting (constraint_g) and project with a FULL-RANK error instead: the two
// tilt components of V_cur in a frame whose z axis is V_tar,
//   e = [x_t . V_cur, y_t . V_cur]   (x_t, y_t orthonormal, perpendicular to V_tar),
// whose Jacobian (rotational Jacobian of the tool, dV_cur/dq_k = w_k x V_cur)
//   J_e = [ (V_cur x x_t)^T W ; (V_cur x y_t)^T W ]   (W = [w_1 .. w_n], x_t . (w x V) = w . (V x x_t)),
// has rank 2 at the solution. Gauss-Newton with the minimum-norm (slightly damped) pseudo-inverse
//   q <- q - J_e^T (J_e J_e^T + mu^2 I)^-1 e
// converges quadratically: 2-4 iterations from a few degrees. |e| = sin(tilt) for V_cur . V_tar > 0;
// e = 0 also holds upside down, so convergence also requires V_cur . V_tar > 0. While the tool
// is tilted by 90 deg or more, an iteration instead rotates V_cur towards V_tar about
// V_cur x V_tar by the whole tilt (rows: a basis of the plane perpendicular to V_cur), so any
// start but exactly upside down (kNotConverged) comes back above the horizon and then
// converges as above. (Earlier versions returned kNotConverged beyond 90 deg.)
//
// All projection functions are real-time safe: they call forward_kinematics and joint_axis
// (robot.hpp) on caller-provided scratch frames; no allocation, no exceptions.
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
/// q <- q - grad g^T g / |grad g|^2 while g > epsilon. Converges linearly (see above).
/// Real-time safe.
ProjectionResult project_to_constraint_scalar(const RobotModel& model, const ConstraintParams& params,
                                              const std::array<bool, kMaxJoints>& free, JointVec& q,
                                              LinkFrames& frames) noexcept;

}  // namespace proxguard
