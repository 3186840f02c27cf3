// Preparatory term (eqs. 4-5). See preparatory.hpp for the geometry and the generalisation.
#include "proxguard/control/preparatory.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>

namespace proxguard {

namespace {
/// |V_obs'| below this fraction of |V_obs|: the obstacle is on the axis line; no direction.
constexpr double kMinProjectedFraction = 1e-6;
}  // namespace

double fold_half_turn(double theta_prime_rad) noexcept {
  constexpr double kPi = std::numbers::pi;
  // Eq. 4: theta' + 180 deg on [-180, -90), theta' on [-90, 90), theta' - 180 deg on [90, 180).
  if (theta_prime_rad < -kPi / 2) return theta_prime_rad + kPi;
  if (theta_prime_rad >= kPi / 2) return theta_prime_rad - kPi;
  return theta_prime_rad;
}

PreparatoryAngle preparatory_angle(const Iso3& cylinder_frame, double cylinder_length_m,
                                   const Vec3& soft_axis, const Vec3& obstacle_point_base) noexcept {
  PreparatoryAngle out;
  const Mat3 r = cylinder_frame.linear();
  out.reference_point = cylinder_frame.translation() + r.col(2) * (0.5 * cylinder_length_m);
  const Vec3 v = r.transpose() * (obstacle_point_base - out.reference_point);  // V_obs, cylinder frame
  const Vec3 v_proj(v.x(), v.y(), 0.0);                                        // onto the x-y plane
  const Vec3 soft(soft_axis.x(), soft_axis.y(), 0.0);
  const double np = v_proj.norm();
  const double ns = soft.norm();
  if (!v.allFinite() || !(np > kMinProjectedFraction * v.norm()) || !(np > 0.0) || !(ns > 0.0)) return out;
  out.v_obs_projected = v_proj / np;
  const Vec3 s = soft / ns;
  // theta' = atan2(sin, cos) of the angle from V_soft to V_obs' about +z.
  out.theta_prime_rad = std::atan2(s.cross(out.v_obs_projected).z(), s.dot(out.v_obs_projected));
  if (out.theta_prime_rad >= std::numbers::pi) out.theta_prime_rad -= 2.0 * std::numbers::pi;
  out.theta_rad = fold_half_turn(out.theta_prime_rad);  // eq. 4
  out.valid = true;
  return out;
}

void preparatory_gradient(const Iso3& cylinder_frame, const PreparatoryAngle& angle,
                          const Vec3& obstacle_point_base, const Jacobian6& reference_point_jacobian,
                          JointVec& gradient) noexcept {
  const Eigen::Index n = reference_point_jacobian.cols();
  gradient.setZero(n);
  if (!angle.valid) return;
  const Mat3 rt = cylinder_frame.linear().transpose();
  const Vec3 v = rt * (obstacle_point_base - angle.reference_point);
  const double rho2 = v.x() * v.x() + v.y() * v.y();
  if (!(rho2 > 0.0)) return;
  for (Eigen::Index k = 0; k < n; ++k) {
    const Vec3 jv = reference_point_jacobian.template block<3, 1>(0, k);
    const Vec3 jw = reference_point_jacobian.template block<3, 1>(3, k);
    // The obstacle is fixed in the base frame; the cylinder frame rotates by w_k and its
    // reference point moves by Jv_k: v' = -(R^T w) x v - R^T Jv.
    const Vec3 dv = -(rt * jw).cross(v) - rt * jv;
    gradient[k] = (v.x() * dv.y() - v.y() * dv.x()) / rho2;
  }
}

bool preparatory_step(const PreparatoryAngle& angle, const JointVec& gradient,
                      const std::array<bool, kMaxJoints>& mask, const PreparatoryParams& params, double dt_s,
                      JointVec& dq) noexcept {
  const Eigen::Index n = gradient.size();
  dq.setZero(n);
  if (!angle.valid || !gradient.allFinite()) return false;
  dq = gradient;  // masked gradient g, scaled in place below
  for (Eigen::Index k = 0; k < n; ++k) {
    if (!mask[static_cast<std::size_t>(k)]) dq[k] = 0.0;
  }
  const double g2 = dq.squaredNorm();
  if (!(std::sqrt(g2) >= params.min_sensitivity)) {
    dq.setZero(n);
    return false;
  }
  // Minimum-norm step with g . dq = -gain * theta (eq. 5 generalised).
  dq *= -params.gain * angle.theta_rad / g2;
  const double cap = params.rate_max_rad_s * dt_s;
  const double peak = dq.cwiseAbs().maxCoeff();
  if (peak > cap) dq *= (cap > 0.0 ? cap / peak : 0.0);
  return dq.allFinite();
}

GateResult clearance_gate(const std::array<JointVec, kMaxGateConstraints>& normals, int count,
                          JointVec& dq) noexcept {
  const int m = std::clamp(count, 0, kMaxGateConstraints);
  if (!dq.allFinite()) {
    dq.setZero();
    return GateResult::kZeroed;
  }
  auto violated = [&](int k, double tol) {
    const JointVec& a = normals[static_cast<std::size_t>(k)];
    if (a.size() != dq.size()) return false;
    const double an = a.norm();
    return an > 0.0 && a.dot(dq) < -tol * an * dq.norm();
  };
  bool any = false;
  for (int k = 0; k < m; ++k) any |= violated(k, 0.0);
  if (!any) return GateResult::kUnchanged;
  constexpr int kSweeps = 8;
  for (int sweep = 0; sweep < kSweeps; ++sweep) {
    for (int k = 0; k < m; ++k) {
      const JointVec& a = normals[static_cast<std::size_t>(k)];
      if (a.size() != dq.size()) continue;
      const double a2 = a.squaredNorm();
      const double d = a.dot(dq);
      if (a2 > 0.0 && d < 0.0) dq -= (d / a2) * a;  // onto the plane a . dq = 0
    }
  }
  for (int k = 0; k < m; ++k) {
    if (violated(k, 1e-9) || !dq.allFinite()) {
      dq.setZero();
      return GateResult::kZeroed;
    }
  }
  return GateResult::kProjected;
}

}  // namespace proxguard
