// Speed and separation monitoring. See ssm.hpp; derivation and sources: docs/control.md,
// "Speed and separation monitoring".
#include "proxguard/control/ssm.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>

#include "proxguard/core/error.hpp"

namespace proxguard {

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

void require(bool ok, const std::string& key, const std::string& rule) {
  if (!ok) throw ConfigError(key + ": " + rule);
}

/// Largest s in [0, 1] with f(s) = D s^2 + B s + (A - d) <= 0, given f(1) > 0; -1 when there is
/// none (no speed of this motion keeps the separation: the protective stop).
double largest_scale(double a, double b, double d2, double d) {
  const double c = a - d;
  if (d2 == 0.0) {
    if (b <= 0.0) return -1.0;  // f decreasing (or constant) with f(1) > 0: positive on [0, 1]
    const double s = -c / b;
    return s >= 0.0 ? s : -1.0;
  }
  const double disc = b * b - 4.0 * d2 * c;
  if (disc < 0.0) return -1.0;  // (d2 > 0: f > 0 everywhere; d2 < 0 cannot give f(1) > 0)
  // Both roots without cancellation.
  const double q = -0.5 * (b + std::copysign(std::sqrt(disc), b));
  double r1 = q / d2;
  double r2 = q != 0.0 ? c / q : r1;
  if (r1 > r2) std::swap(r1, r2);
  // d2 > 0: f <= 0 on [r1, r2], which lies below 1; d2 < 0: f <= 0 outside (r1, r2), and 1 is inside.
  const double s = d2 > 0.0 ? r2 : r1;
  return s >= 0.0 ? std::min(s, 1.0) : -1.0;
}

}  // namespace

ObstacleMotionFilter::ObstacleMotionFilter(double alpha, double beta) : alpha_(alpha), beta_(beta) {
  require(alpha > 0.0 && alpha <= 1.0, "ssm.motion_alpha", "must be > 0.0 and <= 1.0");
  require(beta > 0.0 && beta < 4.0 - 2.0 * alpha, "ssm.motion_beta",
          "must be > 0 and < 4 - 2 * ssm.motion_alpha");
}

void ObstacleMotionFilter::reset() noexcept {
  motion_.fill(ObstacleMotion{});
  rate_.fill(0.0);
}

void ObstacleMotionFilter::update(const ProximitySummary& summary, double dt_s) noexcept {
  const bool dt_ok = dt_s > 0.0 && std::isfinite(dt_s);
  for (int k = 0; k < kMaxCylinders; ++k) {
    const auto ku = static_cast<std::size_t>(k);
    ObstacleMotion& m = motion_[ku];
    double& rate = rate_[ku];
    const double d = k < summary.num_cylinders ? summary.cylinders[ku].min_distance_m : kInf;
    if (!std::isfinite(d)) {
      m = ObstacleMotion{};
      rate = 0.0;
      continue;
    }
    m.valid = true;
    m.measured_m = d;
    if (m.frames == 0) {
      m.distance_m = d;
      rate = 0.0;
    } else if (!dt_ok) {
      m.distance_m = d;
    } else if (m.frames == 1) {
      rate = (d - m.distance_m) / dt_s;
      m.distance_m = d;
    } else {
      const double predicted = m.distance_m + rate * dt_s;
      const double residual = d - predicted;
      m.distance_m = predicted + alpha_ * residual;
      rate += beta_ * residual / dt_s;
    }
    if (m.frames < 1000000) ++m.frames;
    m.closing_speed_m_s = m.has_rate() ? -rate : 0.0;
    m.time_to_contact_s =
        m.closing_speed_m_s > 0.0 ? std::max(0.0, m.distance_m) / m.closing_speed_m_s : kInf;
  }
}

std::vector<std::string> ssm_sensing_shortfalls(const RobotModel& model, const SsmConfig& ssm,
                                                double sensing_range_m, double fps) {
  std::vector<std::string> out;
  if (!ssm.enabled || !(fps > 0.0)) return out;
  const double t_r = ssm.sensor_latency_s + ssm.min_processing_s + 1.0 / fps;
  const double at_rest =
      kHumanSpeedNear * t_r + ssm.intrusion_distance_m + ssm.sensor_uncertainty_m + ssm.robot_uncertainty_m;
  for (int k = 0; k < model.num_cylinders; ++k) {
    const CylinderSpec& c = model.cylinders[static_cast<std::size_t>(k)];
    const double band = sensing_range_m - c.radius_m;
    if (band >= at_rest) continue;
    char buf[512];
    std::snprintf(
        buf, sizeof(buf),
        "ssm: cylinder %s sees obstacles only within %.3f m of its surface (perception.sensing_range_m "
        "%.3f - radius %.3f), less than the protective separation distance of the arm at rest "
        "(%.3f m at 2.0 m/s): a fast obstacle is first seen inside it and the arm stops without "
        "slowing first; perception.sensing_range_m >= %.3f avoids that",
        c.name.c_str(), band, sensing_range_m, c.radius_m, at_rest, c.radius_m + at_rest);
    out.emplace_back(buf);
  }
  return out;
}

SsmSupervisor::SsmSupervisor(const RobotModel& model, const SsmConfig& config)
    : model_(model), config_(config) {
  require(model.num_joints >= 1 && model.num_joints <= kMaxJoints, "robot", "needs 1 to 16 joints");
  for (int j = 0; j < model.num_joints; ++j) {
    require(model.limits[static_cast<std::size_t>(j)].acceleration_max_rad_s2 > 0.0,
            "robot: joint " + std::to_string(j + 1) + ": acceleration_max",
            "must be > 0 (the stopping time)");
  }
  const auto in01 = [](double v) { return std::isfinite(v) && v >= 0.0 && v <= 1.0; };
  require(in01(config.intrusion_distance_m), "ssm.intrusion_distance_m", "must be >= 0.0 and <= 1.0");
  require(in01(config.sensor_uncertainty_m), "ssm.sensor_uncertainty_m", "must be >= 0.0 and <= 1.0");
  require(in01(config.robot_uncertainty_m), "ssm.robot_uncertainty_m", "must be >= 0.0 and <= 1.0");
  require(in01(config.sensor_latency_s), "ssm.sensor_latency_s", "must be >= 0.0 and <= 1.0");
  require(in01(config.min_processing_s), "ssm.min_processing_s", "must be >= 0.0 and <= 1.0");
  require(in01(config.resume_margin_m), "ssm.resume_margin_m", "must be >= 0.0 and <= 1.0");
  u_.setZero(model.num_joints);
}

void SsmSupervisor::assess(const ProximitySummary& summary, const ObstacleMotionFilter& motion,
                           const JointVec& q, const JointVec& u, const JointVec& v_arm,
                           double reaction_time_s, SsmAssessment& out) noexcept {
  const int n = model_.num_joints;
  out = SsmAssessment{};
  out.reaction_time_s = std::isfinite(reaction_time_s) ? std::max(0.0, reaction_time_s) : 0.0;
  out.num_cylinders = std::min(summary.num_cylinders, model_.num_cylinders);
  if (q.size() != n || u.size() != n || v_arm.size() != n) return;
  const double t_r = out.reaction_time_s;
  const double fixed =
      config_.intrusion_distance_m + config_.sensor_uncertainty_m + config_.robot_uncertainty_m;
  bool have_frames = false;
  // T_s: every joint brakes at its acceleration limit; the arm has stopped when the slowest has.
  double t_s = 0.0;
  for (int j = 0; j < n; ++j) {
    const double a = model_.limits[static_cast<std::size_t>(j)].acceleration_max_rad_s2;
    const double uj = std::isfinite(u[j]) ? u[j] : 0.0;
    t_s = std::max(t_s, std::abs(uj) / a);
  }
  for (int k = 0; k < out.num_cylinders; ++k) {
    const auto ku = static_cast<std::size_t>(k);
    const CylinderProximity& cp = summary.cylinders[ku];
    SsmCylinder& c = out.cylinders[ku];
    if (!std::isfinite(cp.min_distance_m)) continue;
    if (!have_frames) {
      forward_kinematics(model_, q, frames_);
      have_frames = true;
    }
    c.active = true;
    c.separation_m = cp.min_distance_m;
    // The closest obstacle point's direction from the cylinder axis (the force law's radial
    // direction) and the axis point it is measured from.
    const CylinderSpec& spec = model_.cylinders[ku];
    const Iso3 f = cylinder_frame(model_, frames_, k);
    const Vec3 axis = f.linear().col(2);
    const double along =
        std::clamp(axis.dot(cp.min_point - f.translation()), 0.0, std::max(0.0, spec.length_m));
    const Vec3 p_axis = f.translation() + along * axis;
    Vec3 dir = cp.min_point - p_axis;
    const double norm = dir.norm();
    point_jacobian_translational(model_, frames_, spec.attached_link, p_axis, jt_);
    double v_r = 0.0;
    double v_arm_toward = 0.0;
    double s_s = 0.0;
    if (norm > 1e-9) {
      dir /= norm;
      for (int j = 0; j < n; ++j) {
        const double a = model_.limits[static_cast<std::size_t>(j)].acceleration_max_rad_s2;
        const double g = dir.dot(jt_.col(j));  // m/rad of joint j towards the obstacle
        const double uj = std::isfinite(u[j]) ? u[j] : 0.0;
        v_r += g * uj;
        v_arm_toward += g * (std::isfinite(v_arm[j]) ? v_arm[j] : 0.0);
        // Braking travel of joint j, u |u| / (2 a), and its part towards the obstacle (first
        // order in the joint travel; directed: negative for a joint that moves the surface away).
        s_s += g * uj * std::abs(uj) / (2.0 * a);
      }
    } else {
      // The obstacle point on the axis (cannot happen for an obstacle label): every direction
      // counts, with the point's whole speed.
      Vec3 vel = Vec3::Zero();
      for (int j = 0; j < n; ++j) vel += jt_.col(j) * (std::isfinite(u[j]) ? u[j] : 0.0);
      v_r = vel.norm();
      for (int j = 0; j < n; ++j) {
        const double a = model_.limits[static_cast<std::size_t>(j)].acceleration_max_rad_s2;
        const double uj = std::isfinite(u[j]) ? u[j] : 0.0;
        s_s += jt_.col(j).norm() * uj * uj / (2.0 * a);
      }
    }
    c.robot_speed_m_s = v_r;
    c.stopping_time_s = t_s;
    c.stopping_distance_m = s_s;
    // v_h: ISO 13855's speeds, or the measured closing speed without the arm's own part of it.
    const double standard = c.separation_m < kHumanNearRangeM ? kHumanSpeedNear : kHumanSpeedStandard;
    const ObstacleMotion& m = motion.cylinder(k);
    if (config_.human_speed == HumanSpeed::kStandard || !m.has_rate()) {
      c.human_speed_m_s = standard;  // measured: until a rate exists, the standard's
    } else {
      c.human_speed_m_s = std::max(0.0, m.closing_speed_m_s - v_arm_toward);
    }
    const double a_term = c.human_speed_m_s * t_r + fixed;
    const double b_term = c.human_speed_m_s * t_s + c.robot_speed_m_s * t_r;
    c.stop_distance_m = a_term;
    c.protective_m = a_term + b_term + s_s;
    // Retreat: the surface point does not move towards the obstacle, nor brake towards it.
    c.retreating = t_s > 0.0 && c.robot_speed_m_s <= 0.0 && s_s <= 0.0;
    if (config_.retreat && c.retreating) {
      c.scale = 1.0;
    } else if (c.separation_m >= c.protective_m) {
      c.scale = 1.0;
    } else {
      const double s = largest_scale(a_term, b_term, s_s, c.separation_m);
      c.scale = std::max(0.0, s);
      if (s < 0.0) out.inside_stop = true;  // no speed of this motion keeps S_p <= d
    }
    if (c.scale < out.scale) {
      out.scale = c.scale;
      out.limiting = k;
    }
  }
}

bool SsmSupervisor::update_stop(const ProximitySummary& summary, const ObstacleMotionFilter& motion,
                                const JointVec& q_arm, const JointVec& v_arm, double reaction_time_s,
                                SsmAssessment& out) noexcept {
  assess(summary, motion, q_arm, v_arm, v_arm, reaction_time_s, out);
  if (!config_.enabled) {
    stopped_ = false;
    return false;
  }
  if (out.inside_stop) {
    stopped_ = true;
  } else if (stopped_) {
    bool clear = true;
    for (int k = 0; k < out.num_cylinders; ++k) {
      const SsmCylinder& c = out.cylinders[static_cast<std::size_t>(k)];
      if (c.active && c.separation_m < c.stop_distance_m + config_.resume_margin_m) clear = false;
    }
    if (clear) stopped_ = false;
  }
  return stopped_;
}

double SsmSupervisor::scale_for(const ProximitySummary& summary, const ObstacleMotionFilter& motion,
                                const JointVec& q_prev, const JointVec& v_prev, const JointVec& q_command,
                                double dt_s, double reaction_time_s, SsmAssessment& out) noexcept {
  const int n = model_.num_joints;
  if (!config_.enabled || !(dt_s > 0.0) || q_prev.size() != n || q_command.size() != n) {
    out = SsmAssessment{};
    if (config_.enabled && stopped_) {  // a command that cannot be judged does not leave a stop
      out.hold = true;
      out.scale = 0.0;
      return 0.0;
    }
    return 1.0;
  }
  u_ = (q_command - q_prev) / dt_s;
  assess(summary, motion, q_prev, u_, v_prev, reaction_time_s, out);
  if (!stopped_) return out.scale;
  // A latched stop: the command goes only as a retreat from every cylinder that holds the stop.
  bool retreat = config_.retreat;
  for (int k = 0; k < out.num_cylinders && retreat; ++k) {
    const SsmCylinder& c = out.cylinders[static_cast<std::size_t>(k)];
    if (c.active && c.separation_m < c.stop_distance_m + config_.resume_margin_m && !c.retreating) {
      retreat = false;
      out.limiting = k;
    }
  }
  if (!retreat || !(out.scale > 0.0)) {
    out.hold = true;
    out.scale = 0.0;
    return 0.0;
  }
  out.retreat = true;
  return out.scale;
}

}  // namespace proxguard
