// Cubic trajectory generator (Section 4.1). See trajectory.hpp for the two modes and the governor.
#include "proxguard/sim/trajectory.hpp"

#include <algorithm>
#include <cmath>
#include <string>

#include "proxguard/core/error.hpp"

namespace proxguard {

namespace {

/// Margin of the tracker segment below the limits so that rounding never pushes it over.
constexpr double kTrackerMargin = 0.999;
/// Braking curve of the tracker uses this fraction of a_max (the rest absorbs the discretisation).
constexpr double kBrakingFraction = 0.5;
constexpr int kBisectionSteps = 24;

/// Hermite coefficients of the segment (p0, v0) -> (p0 + delta, v1) over T.
CubicCoefficients hermite(double p0, double v0, double delta, double v1, double t_s) {
  const double t2 = t_s * t_s;
  return {p0, v0, (3.0 * delta - t_s * (2.0 * v0 + v1)) / t2, (-2.0 * delta + t_s * (v0 + v1)) / (t2 * t_s)};
}

/// True when |v(t)| <= v_max and |a(t)| <= a_max for all t in [0, T] of the cubic `c`.
bool within_limits(const CubicCoefficients& c, double t_s, double v_max, double a_max) {
  const double v0 = c[1];
  const double v1 = c[1] + 2.0 * c[2] * t_s + 3.0 * c[3] * t_s * t_s;
  const double a0 = 2.0 * c[2];
  const double a1 = 2.0 * c[2] + 6.0 * c[3] * t_s;
  if (!(std::abs(v0) <= v_max && std::abs(v1) <= v_max)) return false;
  if (!(std::abs(a0) <= a_max && std::abs(a1) <= a_max)) return false;
  if (c[3] != 0.0) {
    // v(t) = c1 + 2 c2 t + 3 c3 t^2 has its extremum at t* = -c2 / (3 c3).
    const double t_star = -c[2] / (3.0 * c[3]);
    if (t_star > 0.0 && t_star < t_s) {
      const double v_star = c[1] - c[2] * c[2] / (3.0 * c[3]);
      if (!(std::abs(v_star) <= v_max)) return false;
    }
  }
  return true;
}

bool finite(const JointVec& v) { return v.allFinite(); }

}  // namespace

const char* to_string(TrajectoryStatus status) noexcept {
  switch (status) {
    case TrajectoryStatus::kOk:
      return "ok";
    case TrajectoryStatus::kLimited:
      return "limited";
    case TrajectoryStatus::kStartOutsideLimits:
      return "start_outside_limits";
    case TrajectoryStatus::kBadInput:
      return "bad_input";
  }
  return "unknown";
}

CubicTrajectory::CubicTrajectory(int num_joints, const std::array<JointLimits, kMaxJoints>& limits,
                                 TrajectoryMode mode)
    : num_joints_(num_joints), limits_(limits), mode_(mode) {
  if (num_joints < 1 || num_joints > kMaxJoints) {
    throw ConfigError("trajectory: num_joints = " + std::to_string(num_joints) + ": must be in [1, " +
                      std::to_string(kMaxJoints) + "]");
  }
  for (int j = 0; j < num_joints; ++j) {
    const auto& l = limits[static_cast<std::size_t>(j)];
    const std::string where = "trajectory: joint " + std::to_string(j + 1) + ": ";
    if (!(l.velocity_max_rad_s > 0.0) || !std::isfinite(l.velocity_max_rad_s)) {
      throw ConfigError(where + "velocity_max_rad_s = " + std::to_string(l.velocity_max_rad_s) +
                        ": must be finite and > 0");
    }
    if (!(l.acceleration_max_rad_s2 > 0.0) || !std::isfinite(l.acceleration_max_rad_s2)) {
      throw ConfigError(where + "acceleration_max_rad_s2 = " + std::to_string(l.acceleration_max_rad_s2) +
                        ": must be finite and > 0");
    }
    if (!(l.position_min_rad <= l.position_max_rad)) {
      throw ConfigError(where + "position_min_rad must be <= position_max_rad");
    }
  }
  target_ = JointVec::Zero(num_joints);
  JointVec zero = JointVec::Zero(num_joints);
  reset(zero, zero);
}

bool CubicTrajectory::reset(const JointVec& q, const JointVec& v) {
  if (q.size() != num_joints_ || v.size() != num_joints_ || !finite(q) || !finite(v)) return false;
  for (int j = 0; j < num_joints_; ++j) {
    const auto js = static_cast<std::size_t>(j);
    double vj = v[j];
    if (mode_ == TrajectoryMode::kHermite) {
      const double v_max = limits_[js].velocity_max_rad_s;
      vj = std::clamp(vj, -v_max, v_max);
    }
    coeff_[js] = {q[j], vj, 0.0, 0.0};
  }
  duration_s_ = 0.0;
  target_ = q;
  limited_mask_ = 0;
  return true;
}

void CubicTrajectory::sample_joint(int j, double t, double& q, double& v, double& a) const {
  const auto& c = coeff_[static_cast<std::size_t>(j)];
  if (t <= duration_s_) {
    q = c[0] + t * (c[1] + t * (c[2] + t * c[3]));
    v = c[1] + t * (2.0 * c[2] + 3.0 * t * c[3]);
    a = 2.0 * c[2] + 6.0 * c[3] * t;
    return;
  }
  // Braking phase past the end of the segment: decelerate at a_max to rest, then hold.
  const double T = duration_s_;
  const double q1 = c[0] + T * (c[1] + T * (c[2] + T * c[3]));
  const double v1 = c[1] + T * (2.0 * c[2] + 3.0 * T * c[3]);
  const double a_max = limits_[static_cast<std::size_t>(j)].acceleration_max_rad_s2;
  const double dir = v1 > 0.0 ? 1.0 : (v1 < 0.0 ? -1.0 : 0.0);
  const double t_stop = std::abs(v1) / a_max;
  const double tau = std::min(t - T, t_stop);
  q = q1 + v1 * tau - 0.5 * dir * a_max * tau * tau;
  if (t - T < t_stop) {
    v = v1 - dir * a_max * tau;
    a = -dir * a_max;
  } else {
    v = 0.0;
    a = 0.0;
  }
}

void CubicTrajectory::sample(double t_since_segment_start_s, JointVec& q, JointVec& v, JointVec& a) const {
  const double t = std::max(0.0, t_since_segment_start_s);
  q.resize(num_joints_);
  v.resize(num_joints_);
  a.resize(num_joints_);
  for (int j = 0; j < num_joints_; ++j) sample_joint(j, t, q[j], v[j], a[j]);
}

TrajectoryStatus CubicTrajectory::set_target(const JointVec& q_target, const JointVec& v_target,
                                             double duration_s, double t_switch_s) {
  if (q_target.size() != num_joints_ || v_target.size() != num_joints_ || !finite(q_target) ||
      !finite(v_target) || !(duration_s > 0.0) || !std::isfinite(duration_s) || !std::isfinite(t_switch_s)) {
    return TrajectoryStatus::kBadInput;
  }
  const double T = duration_s;
  const double t_sw = std::max(0.0, t_switch_s);
  TrajectoryStatus status = TrajectoryStatus::kOk;
  unsigned limited = 0;
  std::array<CubicCoefficients, kMaxJoints> next{};
  for (int j = 0; j < num_joints_; ++j) {
    const auto js = static_cast<std::size_t>(j);
    const auto& lim = limits_[js];
    double p0 = 0.0, v0 = 0.0, a0 = 0.0;
    sample_joint(j, t_sw, p0, v0, a0);
    const double target = std::clamp(q_target[j], lim.position_min_rad, lim.position_max_rad);
    target_[j] = target;
    const double delta_d = target - p0;

    if (mode_ == TrajectoryMode::kC2) {
      // The paper's scheme: p, v, a continuous at the start, p(T) = target. Unstable (docs/control.md).
      const double c3 = (delta_d - v0 * T - 0.5 * a0 * T * T) / (T * T * T);
      next[js] = {p0, v0, 0.5 * a0, c3};
      continue;
    }

    const double v_max = lim.velocity_max_rad_s;
    const double a_max = lim.acceleration_max_rad_s2;
    const double v1_d = std::clamp(v_target[j], -v_max, v_max);
    const CubicCoefficients desired = hermite(p0, v0, delta_d, v1_d, T);
    if (within_limits(desired, T, v_max, a_max)) {
      next[js] = desired;
      continue;
    }

    // Tracker: constant acceleration, end velocity on the braking curve towards the target, in
    // the frame of the target moving at v1_d. Remaining error at the end of the segment:
    // e = delta_d - T (v0 + v1) / 2; with the relative velocity w1 = v1 - v1_d,
    // e = D - T w1 / 2, D = delta_d - T (v0 + v1_d) / 2, and the braking curve
    // w1 = sign(e) sqrt(2 a_b |e|)  <=>  w1^2 + a_b T w1 - 2 a_b D = 0 (for D >= 0; mirrored).
    const double a_b = kBrakingFraction * a_max;
    const double d_rem = delta_d - 0.5 * T * (v0 + v1_d);
    const double root = std::sqrt(a_b * a_b * T * T + 8.0 * a_b * std::abs(d_rem));
    double v1_t = v1_d + (d_rem >= 0.0 ? 1.0 : -1.0) * 0.5 * (root - a_b * T);
    v1_t = std::clamp(v1_t, -kTrackerMargin * v_max, kTrackerMargin * v_max);
    v1_t = std::clamp(v1_t, v0 - kTrackerMargin * a_max * T, v0 + kTrackerMargin * a_max * T);
    const double delta_t = 0.5 * T * (v0 + v1_t);
    const CubicCoefficients tracker = {p0, v0, 0.5 * (v1_t - v0) / T, 0.0};
    limited |= 1U << static_cast<unsigned>(j);
    if (!within_limits(tracker, T, v_max, a_max)) {
      // Only possible when the start velocity itself is outside the limits: decelerate at a_max.
      status = TrajectoryStatus::kStartOutsideLimits;
      next[js] = tracker;
      continue;
    }
    if (status == TrajectoryStatus::kOk) status = TrajectoryStatus::kLimited;
    // Largest lambda in [0, 1] such that tracker + lambda (desired - tracker) is feasible.
    double lo = 0.0, hi = 1.0;
    for (int it = 0; it < kBisectionSteps; ++it) {
      const double mid = 0.5 * (lo + hi);
      const CubicCoefficients c =
          hermite(p0, v0, delta_t + mid * (delta_d - delta_t), v1_t + mid * (v1_d - v1_t), T);
      if (within_limits(c, T, v_max, a_max)) {
        lo = mid;
      } else {
        hi = mid;
      }
    }
    next[js] = lo > 0.0 ? hermite(p0, v0, delta_t + lo * (delta_d - delta_t), v1_t + lo * (v1_d - v1_t), T)
                        : tracker;
  }
  coeff_ = next;
  duration_s_ = T;
  limited_mask_ = limited;
  return status;
}

TrajectoryStatus CubicTrajectory::set_target(const JointVec& q_target, const JointVec& v_target,
                                             double duration_s) {
  return set_target(q_target, v_target, duration_s, duration_s_);
}

TrajectoryStatus CubicTrajectory::set_target(const JointVec& q_target, double duration_s) {
  if (q_target.size() != num_joints_ || !finite(q_target) || !(duration_s > 0.0) ||
      !std::isfinite(duration_s)) {
    return TrajectoryStatus::kBadInput;
  }
  JointVec v_est(num_joints_);
  for (int j = 0; j < num_joints_; ++j) {
    const auto& lim = limits_[static_cast<std::size_t>(j)];
    const double target = std::clamp(q_target[j], lim.position_min_rad, lim.position_max_rad);
    v_est[j] = (target - target_[j]) / duration_s;
  }
  return set_target(q_target, v_est, duration_s, duration_s_);
}

}  // namespace proxguard
