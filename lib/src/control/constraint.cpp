// Task constraint projection (eqs. 6-8, Table 3 corrected). See constraint.hpp.
#include "proxguard/control/constraint.hpp"

#include <Eigen/Cholesky>
#include <algorithm>
#include <cmath>

namespace proxguard {

namespace {

using ErrorJacobian = Eigen::Matrix<double, 2, Eigen::Dynamic, 0, 2, kMaxJoints>;

bool valid_input(const RobotModel& model, const JointVec& q) {
  return model.num_joints >= 1 && model.num_joints <= kMaxJoints && q.size() == model.num_joints &&
         q.allFinite();
}

void cap_step(JointVec& dq, double max_step) {
  const double peak = dq.cwiseAbs().maxCoeff();
  if (peak > max_step && peak > 0.0) dq *= max_step / peak;
}

}  // namespace

double constraint_g(const Vec3& v_tar, const Vec3& v_cur) noexcept {
  return 1.0 - v_tar.dot(v_cur);
}  // eq. 7

double tilt_angle_rad(const Vec3& v_tar, const Vec3& v_cur) noexcept {
  // atan2 of |cross| and dot: accurate near 0 (acos is not).
  return std::atan2(v_tar.cross(v_cur).norm(), v_tar.dot(v_cur));
}

const char* to_string(ProjectionStatus status) noexcept {
  switch (status) {
    case ProjectionStatus::kConverged:
      return "converged";
    case ProjectionStatus::kNotConverged:
      return "not_converged";
    case ProjectionStatus::kSingular:
      return "singular";
    case ProjectionStatus::kBadInput:
      return "bad_input";
  }
  return "unknown";
}

ProjectionResult project_to_constraint(const RobotModel& model, const ConstraintParams& params,
                                       const std::array<bool, kMaxJoints>& free, JointVec& q,
                                       LinkFrames& frames) noexcept {
  ProjectionResult r;
  if (!valid_input(model, q) || !params.target_axis.allFinite() || !(params.target_axis.norm() > 0.0))
    return r;
  const int n = model.num_joints;
  const Vec3 v_tar = params.target_axis.normalized();
  const Vec3 x_t = v_tar.unitOrthogonal();
  const Vec3 y_t = v_tar.cross(x_t);
  ErrorJacobian j(2, n);
  JointVec dq(n);
  for (int it = 0;; ++it) {
    forward_kinematics(model, q, frames);
    const Vec3 v_cur = frames.tool.linear().col(2);
    const Eigen::Vector2d e(x_t.dot(v_cur), y_t.dot(v_cur));  // full-rank error (eq. 6 replaced)
    r.iterations = it;
    r.error = e.norm();
    r.tilt_rad = tilt_angle_rad(v_tar, v_cur);
    // Table 3, corrected: iterate WHILE the error is above epsilon.
    if (r.error <= params.epsilon && v_tar.dot(v_cur) > 0.0) {
      r.status = ProjectionStatus::kConverged;
      return r;
    }
    if (it >= params.max_iterations) {
      r.status = ProjectionStatus::kNotConverged;
      return r;
    }
    // e = 0 also upside down, so beyond 90 deg of tilt a Gauss-Newton step on e would lead
    // there. Below the horizon the step instead rotates V_cur towards V_tar about
    // n = V_cur x V_tar by the tilt angle: e_rot = tilt n / |n| on the rows b_1, b_2 (a basis
    // of the plane perpendicular to V_cur; d V_cur / d q_k = w_k x V_cur sees only the
    // components of w_k in that plane). Defined for every tilt but exactly 180 deg (n = 0).
    // (Before, the projection gave up beyond 90 deg, and the controller then braked to its
    // last command every cycle: the arm stayed where it was, glass tilted, until a restart.)
    const bool below = v_tar.dot(v_cur) <= 0.0;
    Eigen::Vector2d e_step = e;
    if (below) {
      const Vec3 nrm = v_cur.cross(v_tar);
      if (!(nrm.norm() > 1e-9)) {
        r.status = ProjectionStatus::kNotConverged;
        return r;
      }
      const Vec3 b1 = v_cur.unitOrthogonal();
      const Vec3 b2 = v_cur.cross(b1);
      const Vec3 e_rot = r.tilt_rad * nrm.normalized();
      // The update below is dq = -J^T y with (J J^T) y = e_step: for these rows, e_step = -e_rot.
      e_step = Eigen::Vector2d(-b1.dot(e_rot), -b2.dot(e_rot));
      for (int k = 0; k < n; ++k) {
        const Vec3 w = free[static_cast<std::size_t>(k)] ? joint_axis(model, frames, k) : Vec3::Zero();
        j(0, k) = b1.dot(w);
        j(1, k) = b2.dot(w);
      }
    } else {
      const Vec3 r1 = v_cur.cross(x_t), r2 = v_cur.cross(y_t);
      for (int k = 0; k < n; ++k) {
        if (free[static_cast<std::size_t>(k)]) {
          const Vec3 w = joint_axis(model, frames, k);
          j(0, k) = r1.dot(w);
          j(1, k) = r2.dot(w);
        } else {
          j(0, k) = 0.0;
          j(1, k) = 0.0;
        }
      }
    }
    Eigen::Matrix2d a = j * j.transpose();
    if (!(a.trace() > 1e-12)) {
      r.status = ProjectionStatus::kSingular;
      return r;
    }
    a.diagonal().array() += params.damping * params.damping;
    const Eigen::Vector2d y = a.ldlt().solve(e_step);
    dq.noalias() = -(j.transpose() * y);
    cap_step(dq, params.max_step_rad);
    if (!dq.allFinite()) {
      r.status = ProjectionStatus::kSingular;
      return r;
    }
    q += dq;
  }
}

ProjectionResult project_to_constraint_scalar(const RobotModel& model, const ConstraintParams& params,
                                              const std::array<bool, kMaxJoints>& free, JointVec& q,
                                              LinkFrames& frames) noexcept {
  ProjectionResult r;
  if (!valid_input(model, q) || !params.target_axis.allFinite() || !(params.target_axis.norm() > 0.0))
    return r;
  const int n = model.num_joints;
  const Vec3 v_tar = params.target_axis.normalized();
  JointVec grad(n);
  for (int it = 0;; ++it) {
    forward_kinematics(model, q, frames);
    const Vec3 v_cur = frames.tool.linear().col(2);
    const double g = constraint_g(v_tar, v_cur);  // eqs. 6-7
    r.iterations = it;
    r.error = g;
    r.tilt_rad = tilt_angle_rad(v_tar, v_cur);
    if (g <= params.epsilon) {
      r.status = ProjectionStatus::kConverged;
      return r;
    }
    if (it >= params.max_iterations) {
      r.status = ProjectionStatus::kNotConverged;
      return r;
    }
    // grad g_k = -V_tar . (w_k x V_cur)
    for (int k = 0; k < n; ++k) {
      grad[k] =
          free[static_cast<std::size_t>(k)] ? -v_tar.dot(joint_axis(model, frames, k).cross(v_cur)) : 0.0;
    }
    const double g2 = grad.squaredNorm();
    if (!(g2 > 1e-300)) {
      r.status = ProjectionStatus::kSingular;
      return r;
    }
    JointVec dq = -(g / g2) * grad;  // Newton-Raphson on the scalar g: q <- q - J^+ e
    cap_step(dq, params.max_step_rad);
    q += dq;
  }
}

}  // namespace proxguard
