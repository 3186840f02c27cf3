// Reactive controller: modes, eq. 8, projection, limits. See controller.hpp.
#include "proxguard/control/controller.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

#include "proxguard/core/error.hpp"

namespace proxguard {

namespace {

bool finite_vec(const JointVec& v) { return v.allFinite(); }

/// The flags of the three joint limits (the position limit acts through the braking bound).
constexpr std::uint32_t kJointLimitFlags =
    kFlagPositionLimited | kFlagVelocityLimited | kFlagAccelerationLimited;

}  // namespace

const char* to_string(ControllerMode mode) noexcept {
  const auto i = static_cast<std::size_t>(mode);
  return i < kControllerModeNames.size() ? kControllerModeNames[i] : "unknown";
}

const char* to_string(ControllerStatus status) noexcept {
  const auto i = static_cast<std::size_t>(status);
  return i < kControllerStatusNames.size() ? kControllerStatusNames[i] : "unknown";
}

const char* Controller::check(const ControlConfig& c) noexcept {
  auto finite_ge = [](double v, double lo) { return std::isfinite(v) && v >= lo; };
  auto finite_gt = [](double v, double lo) { return std::isfinite(v) && v > lo; };
  if (!finite_ge(c.repulsive_gain_m_per_n, 0.0)) return "controller.repulsive_gain_m_per_n: must be >= 0";
  if (!finite_gt(c.max_displacement_m, 0.0)) return "controller.max_displacement_m: must be > 0";
  if (!finite_ge(c.repulsive_min_area_m2, 0.0)) return "controller.repulsive_min_area_m2: must be >= 0";
  if (!finite_ge(c.repulsion_lookahead_s, 0.0) || c.repulsion_lookahead_s > 5.0)
    return "controller.repulsion_lookahead_s: must be in [0, 5]";
  if (!finite_ge(c.repulsion_max_gain, 1.0) || c.repulsion_max_gain > 10.0)
    return "controller.repulsion_max_gain: must be in [1, 10]";
  if (!finite_ge(c.dls_damping_max, 0.0)) return "controller.dls_damping_max: must be >= 0";
  if (!finite_gt(c.dls_sigma_threshold, 0.0)) return "controller.dls_sigma_threshold: must be > 0";
  if (!finite_ge(c.preparatory_gain, 0.0) || c.preparatory_gain > 1.0) {
    return "controller.preparatory_gain: must be in [0, 1]";
  }
  if (!finite_gt(c.preparatory_rate_max_rad_s, 0.0))
    return "controller.preparatory_rate_max_rad_s: must be > 0";
  if (!finite_ge(c.preparatory_min_sensitivity, 0.0))
    return "controller.preparatory_min_sensitivity: must be >= 0";
  if (!finite_gt(c.constraint_epsilon, 0.0)) return "controller.constraint_epsilon: must be > 0";
  if (c.constraint_max_iterations < 1 || c.constraint_max_iterations > 100) {
    return "controller.constraint_max_iterations: must be in [1, 100]";
  }
  if (!finite_ge(c.attraction_gain, 0.0) || c.attraction_gain > 1.0)
    return "controller.attraction_gain: must be in [0, 1]";
  if (c.cap_enter_frames < 1) return "controller.cap_enter_frames: must be >= 1";
  if (c.cap_leave_frames < 1) return "controller.cap_leave_frames: must be >= 1";
  if (!finite_ge(c.position_margin_rad, 0.0)) return "controller.position_margin_rad: must be >= 0";
  if (!finite_ge(c.obstacle_memory_distance_m, 0.0))
    return "controller.obstacle_memory_distance_m: must be >= 0";
  if (c.obstacle_memory_frames < 0 || c.obstacle_memory_frames > 10000)
    return "controller.obstacle_memory_frames: must be in [0, 10000]";
  return "";
}

Controller::Controller(const RobotModel& model, const ControlConfig& config)
    : model_(model), config_(config), n_(model.num_joints) {
  const std::string where =
      model.source.empty() ? std::string("robot '") + model.name + "'" : model.source.string();
  if (n_ < 1 || n_ > kMaxJoints) {
    throw ConfigError(where + ": num_joints = " + std::to_string(n_) + ": must be in [1, " +
                      std::to_string(kMaxJoints) + "]");
  }
  if (const char* why = check(config); *why != '\0') throw ConfigError(std::string("controller: ") + why);
  for (int j = 0; j < n_; ++j) {
    const auto& l = model.limits[static_cast<std::size_t>(j)];
    const std::string jn = where + ": joint " + std::to_string(j + 1) + ": ";
    if (!(l.velocity_max_rad_s > 0.0) || !(l.acceleration_max_rad_s2 > 0.0)) {
      throw ConfigError(jn + "velocity and acceleration limits must be > 0");
    }
    if (!(l.position_min_rad + 2.0 * config.position_margin_rad < l.position_max_rad)) {
      throw ConfigError(jn + "position range must exceed 2 * controller.position_margin_rad = " +
                        std::to_string(2.0 * config.position_margin_rad));
    }
    all_joints_[static_cast<std::size_t>(j)] = true;
  }
  if (model.home.size() != n_) throw ConfigError(where + ": home must have one angle per joint");
  if (model.num_cylinders < 0 || model.num_cylinders > kMaxCylinders) {
    throw ConfigError(where + ": number of cylinders must be in [0, " + std::to_string(kMaxCylinders) + "]");
  }
  int last_attached = 0;
  for (int c = 0; c < model.num_cylinders; ++c) {
    const auto& cyl = model.cylinders[static_cast<std::size_t>(c)];
    if (cyl.attached_link < 1 || cyl.attached_link > n_) {
      throw ConfigError(where + ": cylinder " + cyl.name + ": attached_link must be in [1, " +
                        std::to_string(n_) + "]");
    }
    for (int j = n_; j < kMaxJoints; ++j) {
      if (cyl.repulsive_joints[static_cast<std::size_t>(j)]) {
        throw ConfigError(where + ": cylinder " + cyl.name + ": repulsive joint " + std::to_string(j + 1) +
                          " does not exist");
      }
    }
    last_attached = std::max(last_attached, cyl.attached_link);
  }
  if (model.vsj_joint >= n_ || model.vsj_cylinder >= model.num_cylinders) {
    throw ConfigError(where + ": preparatory: vsj_joint / vsj_cylinder out of range");
  }
  if (model.vsj_joint >= 0 && model.vsj_cylinder >= 0 &&
      model.vsj_joint >= model.cylinders[static_cast<std::size_t>(model.vsj_cylinder)].attached_link) {
    throw ConfigError(where + ": preparatory: vsj_joint " + std::to_string(model.vsj_joint + 1) +
                      " does not move cylinder " +
                      model.cylinders[static_cast<std::size_t>(model.vsj_cylinder)].name);
  }
  // Projection joints: those after the last cylinder's link (the wrist), so the projection does
  // not undo the repulsive and preparatory motion of the arm; all joints if fewer than two.
  int wrist = 0;
  for (int j = last_attached; j < n_; ++j) {
    constraint_mask_[static_cast<std::size_t>(j)] = true;
    ++wrist;
  }
  if (wrist < 2) constraint_mask_ = all_joints_;
  update_preparatory_mask();
  q_prev_ = model.home;
  v_prev_ = JointVec::Zero(n_);
  nominal_ = model.home;
  hold_pose_ = model.home;
  last_measured_ = model.home;
  q_target_ = JointVec::Zero(n_);
  q_limited_ = JointVec::Zero(n_);
  q_reproj_ = JointVec::Zero(n_);
  q_first_ = JointVec::Zero(n_);
  q_desired_ = JointVec::Zero(n_);
  dq_cyl_ = JointVec::Zero(n_);
  gradient_ = JointVec::Zero(n_);
  for (auto& a : gate_normals_) a = JointVec::Zero(n_);
  jt_ = Jacobian3::Zero(3, n_);
  j6_ = Jacobian6::Zero(6, n_);
  reset(model.home);
}

ConstraintParams Controller::constraint_params() const noexcept {
  ConstraintParams cp;
  cp.target_axis = Vec3::UnitZ();
  cp.epsilon = config_.constraint_epsilon;
  cp.max_iterations = config_.constraint_max_iterations;
  return cp;
}

void Controller::update_preparatory_mask() noexcept {
  preparatory_mask_ = {};
  if (model_.vsj_joint < 0 || model_.vsj_cylinder < 0) return;
  if (config_.preparatory_joints == PreparatoryJoints::kVsj) {
    preparatory_mask_[static_cast<std::size_t>(model_.vsj_joint)] = true;
  } else {
    const int link = model_.cylinders[static_cast<std::size_t>(model_.vsj_cylinder)].attached_link;
    for (int j = 0; j < link && j < n_; ++j) preparatory_mask_[static_cast<std::size_t>(j)] = true;
  }
}

bool Controller::reset(const JointVec& q_measured) noexcept {
  if (q_measured.size() != n_ || !finite_vec(q_measured)) return false;
  // Into the joint limits only (not their margin): a pose in the margin band stays where it is
  // and the braking bounds of the limiter take it inside, so the first command is one limited
  // step from the arm. The nominal (home) pose is the operator's and is not touched.
  for (int j = 0; j < n_; ++j) {
    const auto& l = model_.limits[static_cast<std::size_t>(j)];
    q_prev_[j] = std::clamp(q_measured[j], l.position_min_rad, l.position_max_rad);
  }
  v_prev_.setZero(n_);
  hold_pose_ = q_prev_;
  last_measured_ = q_measured;
  mode_ = hold_requested_ ? ControllerMode::kHold : ControllerMode::kNormal;
  obstacle_frames_ = 0;
  clear_frames_ = 0;
  memory_left_ = 0;
  have_step_ = false;
  return true;
}

bool Controller::set_params(const ControlConfig& config) noexcept {
  if (*check(config) != '\0') return false;
  for (int j = 0; j < n_; ++j) {
    const auto& l = model_.limits[static_cast<std::size_t>(j)];
    if (!(l.position_min_rad + 2.0 * config.position_margin_rad < l.position_max_rad)) return false;
  }
  config_ = config;
  update_preparatory_mask();
  return true;
}

void Controller::set_hold(bool hold) noexcept {
  if (hold && !hold_requested_) hold_pose_ = last_measured_;
  hold_requested_ = hold;
}

bool Controller::set_nominal(const JointVec& q) noexcept {
  if (q.size() != n_ || !finite_vec(q)) return false;
  nominal_ = q;
  return true;
}

Controller::Box Controller::velocity_box(int j, double dt_s) const noexcept {
  // The box is on u = (q_k - q_{k-1}) / dt, the mean velocity of the step; the end velocity the
  // PXI receives is v_k = u + beta (u - v_{k-1}) (knot_velocity(); beta = 0 without
  // interpolation-safe limits). See controller.hpp for why this keeps the Hermite segment within
  // the limits with |u - v_{k-1}| <= a_max dt / (4 - 2 beta).
  const auto& l = model_.limits[static_cast<std::size_t>(j)];
  const bool safe = config_.interpolation_safe_limits;
  const double beta = safe ? kKnotVelocityBlend : 0.0;
  // kRound keeps the Hermite peaks of interpolation-safe commands strictly inside the limits.
  constexpr double kRound = 1.0 - 1e-6;
  const double a = safe ? kRound * l.acceleration_max_rad_s2 / (4.0 - 2.0 * beta) : l.acceleration_max_rad_s2;
  const double v_lim = safe ? kRound * l.velocity_max_rad_s : l.velocity_max_rad_s;
  const double vp = v_prev_[j];
  Box b;
  // Velocity box: |v_k| = |(1 + beta) u - beta v_{k-1}| <= v_lim (for beta >= 1/2 the Hermite
  // velocity is monotone between v_{k-1} and v_k, so this bounds it over the whole segment).
  b.vel_lo = (-v_lim + beta * vp) / (1.0 + beta);
  b.vel_hi = (v_lim + beta * vp) / (1.0 + beta);
  // Acceleration box around the previous end velocity.
  b.acc_lo = vp - a * dt_s;
  b.acc_hi = vp + a * dt_s;
  double lo = std::max(b.vel_lo, b.acc_lo);
  double hi = std::min(b.vel_hi, b.acc_hi);
  if (lo > hi) {  // only after a change of dt or limits: the velocity limit first
    lo = hi = std::clamp(vp, b.vel_lo, b.vel_hi);
    b.flags |= kFlagLimitConflict;
  }
  // Braking bound: after this step the joint must still be able to stop before the limit,
  // braking at u = v - a dt per step, which changes the end velocity by A dt, A = (1 + beta) a:
  // q_k + max(v_k, 0)^2 / (2 A) <= q_max, with q_k = q_prev + u dt, v_k = (1 + beta) u - beta vp.
  // With w = v_k >= 0: w^2 / (2 A) + c w + (c beta vp - D) = 0, c = dt / (1 + beta), D = q_max - q_prev;
  // if even w = 0 overshoots (D < c beta vp), the bound is u = D / dt (then v_k <= 0). Braking
  // keeps q + max(v, 0)^2 / (2 A) from growing, so the bound is recursively feasible.
  const double acc_brake = (1.0 + beta) * a;
  const double c = dt_s / (1.0 + beta);
  auto brake_bound = [&](double d, double v0) {
    const double rest = d - c * beta * v0;
    if (rest < 0.0) return d / dt_s;
    const double w = acc_brake * (-c + std::sqrt(c * c + 2.0 * rest / acc_brake));
    return (w + beta * v0) / (1.0 + beta);
  };
  const double q = q_prev_[j];
  const double d_hi = (l.position_max_rad - config_.position_margin_rad) - q;
  const double d_lo = q - (l.position_min_rad + config_.position_margin_rad);
  b.brake_hi = brake_bound(d_hi, vp);
  b.brake_lo = -brake_bound(d_lo, -vp);
  b.lo = std::max(lo, b.brake_lo);
  b.hi = std::min(hi, b.brake_hi);
  if (b.lo > b.hi) {
    // The braking bound cannot be met within the acceleration limit (a start outside the
    // admissible set): obey velocity and acceleration, get as close as they allow.
    b.lo = b.hi = lo > b.brake_hi ? lo : hi;
    b.flags |= kFlagLimitConflict;
  }
  return b;
}

std::uint32_t Controller::Box::limit_flag(bool upper) const noexcept {
  const double bound = upper ? hi : lo;
  if (bound == (upper ? brake_hi : brake_lo)) return kFlagPositionLimited;
  if (bound == (upper ? vel_hi : vel_lo)) return kFlagVelocityLimited;
  return kFlagAccelerationLimited;
}

double Controller::limit(const JointVec& q_target, double dt_s, JointVec& q_out, std::uint32_t& flags,
                         double s_max) const noexcept {
  const double f = std::clamp(s_max, 0.0, 1.0);
  double s = f;
  q_out.resize(n_);
  for (int j = 0; j < n_; ++j) {
    const Box b = velocity_box(j, dt_s);
    flags |= b.flags;
    const double vd = (q_target[j] - q_prev_[j]) / dt_s;
    const double vc = std::clamp(vd, b.lo, b.hi);  // per joint: as close to the desired as allowed
    if (vc != vd) {
      flags |= b.limit_flag(vd > b.hi);
      const double want = vd - v_prev_[j];
      if (want != 0.0) s = std::min(s, f * std::clamp((vc - v_prev_[j]) / want, 0.0, 1.0));
    }
    // f < 1 (retries): only the fraction f of the velocity change, from coasting (v_prev clamped).
    const double vf = std::clamp(v_prev_[j], b.lo, b.hi);
    const double v = std::clamp(vf + f * (vc - vf), b.lo, b.hi);
    q_out[j] = q_prev_[j] + v * dt_s;
  }
  return s;
}

std::uint32_t Controller::clamp_to_box(const JointVec& q, double dt_s, JointVec& q_out) const noexcept {
  std::uint32_t flags = 0;
  q_out.resize(n_);
  for (int j = 0; j < n_; ++j) {
    const Box b = velocity_box(j, dt_s);
    flags |= b.flags;
    const double v = (q[j] - q_prev_[j]) / dt_s;
    const double vc = std::clamp(v, b.lo, b.hi);
    if (std::abs(vc - v) > 1e-9 * (1.0 + std::abs(v))) {  // beyond rounding of q -> v
      flags |= b.limit_flag(v > b.hi);
    }
    q_out[j] = q_prev_[j] + vc * dt_s;
  }
  return flags;
}

void Controller::set_closing_speeds(const std::array<double, kMaxCylinders>& speeds_m_s,
                                    double sensing_range_m) noexcept {
  for (std::size_t k = 0; k < speeds_m_s.size(); ++k)
    closing_speed_[k] = std::isfinite(speeds_m_s[k]) ? speeds_m_s[k] : 0.0;
  if (std::isfinite(sensing_range_m) && sensing_range_m > 0.0) sensing_range_m_ = sensing_range_m;
}

double Controller::repulsion_gain(int cylinder) const noexcept {
  if (config_.repulsion != RepulsionMode::kVelocity) return 1.0;
  const double v = std::max(0.0, closing_speed_[static_cast<std::size_t>(cylinder)]);
  return std::min(1.0 + v * config_.repulsion_lookahead_s / sensing_range_m_, config_.repulsion_max_gain);
}

void Controller::compute_cap(const ProximitySummary& summary, double dt_s, ControllerOutput& out) noexcept {
  forward_kinematics(model_, q_prev_, frames_);
  const DlsParams dls{config_.dls_damping_max, config_.dls_sigma_threshold};
  const int nc = std::min(summary.num_cylinders, model_.num_cylinders);
  // Repulsive term: dq_r = sum_i J_i^+ dx_i (eqs. 2-3).
  Vec3 centroid_sum = Vec3::Zero();
  double weight_sum = 0.0;
  for (int c = 0; c < nc; ++c) {
    const auto& cp = summary.cylinders[static_cast<std::size_t>(c)];
    if (cp.obstacle_points <= 0 || !cp.force.allFinite() || !cp.application_point.allFinite()) continue;
    const auto& cyl = model_.cylinders[static_cast<std::size_t>(c)];
    if (cp.force_magnitude_sum > 0.0 && cp.obstacle_centroid.allFinite()) {
      centroid_sum += cp.force_magnitude_sum * cp.obstacle_centroid;
      weight_sum += cp.force_magnitude_sum;
    }
    // Area floor (our addition; controller.repulsive_min_area_m2): f_i sums eq. 1 over the
    // obstacle's pixels, so a small or partly visible obstacle pushes the arm less than a large
    // one at the same distance; below the floor area the force is scaled up to that of an
    // obstacle of the floor area with the same mean force per area (the same proximity).
    double area_scale = 1.0;
    if (config_.repulsive_min_area_m2 > 0.0 && cp.obstacle_area_m2 > 0.0 &&
        cp.obstacle_area_m2 < config_.repulsive_min_area_m2) {
      area_scale = config_.repulsive_min_area_m2 / cp.obstacle_area_m2;
    }
    // Velocity-aware repulsion (our addition; controller.repulsion velocity): the step and its
    // clamp grow with the closing speed v_i: g_i = min(1 + max(0, v_i) T / SR, g_max).
    const double g = repulsion_gain(c);
    out.repulsion_gain[static_cast<std::size_t>(c)] = g;
    const Vec3 dx = repulsive_displacement(g * area_scale * cp.force, config_.repulsive_gain_m_per_n,
                                           g * config_.max_displacement_m);
    if (dx.squaredNorm() == 0.0) continue;
    point_jacobian_translational(model_, frames_, cyl.attached_link, cp.application_point, jt_);
    DlsInfo info;
    if (damped_least_squares(jt_, cyl.repulsive_joints, dx, dls, dq_cyl_, &info)) {
      out.dq_repulsive += dq_cyl_;
      out.sigma_min[static_cast<std::size_t>(c)] = info.sigma_min;
      if (info.lambda > 0.0) out.flags |= kFlagDlsDamped;
    }
  }
  // Preparatory term (eqs. 4-5) on the VSJ cylinder; obstacle = |f|-weighted mean of the
  // per-cylinder obstacle centroids.
  bool prepared = false;
  if (model_.vsj_joint >= 0 && model_.vsj_cylinder >= 0 && weight_sum > 0.0) {
    const Vec3 obstacle = centroid_sum / weight_sum;
    const auto& cyl = model_.cylinders[static_cast<std::size_t>(model_.vsj_cylinder)];
    const Iso3 frame = cylinder_frame(model_, frames_, model_.vsj_cylinder);
    const PreparatoryAngle angle = preparatory_angle(frame, cyl.length_m, model_.vsj_soft_axis, obstacle);
    out.preparatory_valid = angle.valid;
    out.theta_rad = angle.theta_rad;
    out.v_obs_projected = angle.v_obs_projected;
    if (angle.valid) {
      point_jacobian(model_, frames_, cyl.attached_link, angle.reference_point, j6_);
      preparatory_gradient(frame, angle, obstacle, j6_, gradient_);
      const PreparatoryParams pp{config_.preparatory_gain, config_.preparatory_rate_max_rad_s,
                                 config_.preparatory_min_sensitivity};
      prepared = config_.preparatory_gain > 0.0 &&
                 preparatory_step(angle, gradient_, preparatory_mask_, pp, dt_s, out.dq_preparatory);
    }
  }
  if (prepared) {
    // Clearance gate (preparatory.hpp): per cylinder with obstacle points, neither its force
    // application point (direction: the repulsive force) nor its axis point nearest to the
    // nearest obstacle point (direction: away from that point) may move towards the obstacle.
    int m = 0;
    for (int c = 0; c < nc; ++c) {
      const auto& cp = summary.cylinders[static_cast<std::size_t>(c)];
      if (cp.obstacle_points <= 0) continue;
      const auto& cyl = model_.cylinders[static_cast<std::size_t>(c)];
      const Iso3 frame = cylinder_frame(model_, frames_, c);
      const Vec3 axis = frame.linear().col(2);
      auto add = [&](const Vec3& point, const Vec3& away) {
        const double n = away.norm();
        if (!(n > 0.0) || !point.allFinite() || !away.allFinite() || m >= kMaxGateConstraints) return;
        point_jacobian_translational(model_, frames_, cyl.attached_link, point, jt_);
        JointVec& a = gate_normals_[static_cast<std::size_t>(m++)];
        a.noalias() = jt_.transpose() * (away / n);
        for (int j = 0; j < n_; ++j) {
          if (!preparatory_mask_[static_cast<std::size_t>(j)]) a[j] = 0.0;
        }
      };
      add(cp.application_point, cp.force);
      if (std::isfinite(cp.min_distance_m) && cp.min_point.allFinite()) {
        const double u = std::clamp(axis.dot(cp.min_point - frame.translation()), 0.0, cyl.length_m);
        const Vec3 c_axis = frame.translation() + u * axis;
        add(c_axis, c_axis - cp.min_point);
      }
    }
    const GateResult gate = clearance_gate(gate_normals_, m, out.dq_preparatory);
    if (gate != GateResult::kUnchanged) out.flags |= kFlagPreparatoryGated;
  }
  if (!prepared) {
    out.dq_preparatory.setZero(n_);
    if (config_.preparatory_gain > 0.0) out.flags |= kFlagPreparatoryInactive;
  }
}

ControllerStatus Controller::step(const ProximitySummary& summary, const JointVec& q_measured, double dt_s,
                                  ControllerOutput& out) noexcept {
  clear_output(out);
  const bool dt_ok = std::isfinite(dt_s) && dt_s > 0.0;
  const bool input_ok = dt_ok && q_measured.size() == n_ && finite_vec(q_measured) &&
                        summary.num_cylinders >= 0 && summary.num_cylinders <= kMaxCylinders;
  const double dt = dt_ok ? dt_s : 1.0 / 30.0;
  ControllerStatus status = ControllerStatus::kOk;

  if (!input_ok) {
    status = ControllerStatus::kBadInput;
    q_target_ = q_prev_;  // brake towards the last command
  } else {
    last_measured_ = q_measured;
    const ProximitySummary& cap_summary = observe(summary, out);
    update_mode();
    compute_target(cap_summary, dt, out);
  }

  const std::uint32_t limit_flags = limit_and_project(input_ok, dt, out, status);
  out.flags |= limit_flags;
  const bool limited = out.limit_scale < 1.0 || (limit_flags & kJointLimitFlags) != 0;
  if (limited && status == ControllerStatus::kOk) status = ControllerStatus::kLimited;

  commit_command(dt, out);
  out.mode = mode_;
  out.status = status;
  return status;
}

void Controller::clear_output(ControllerOutput& out) const noexcept {
  out.flags = 0;
  out.dq_repulsive.setZero(n_);
  out.dq_preparatory.setZero(n_);
  out.preparatory_valid = false;
  out.theta_rad = 0.0;
  out.v_obs_projected.setZero();
  out.projection = ProjectionStatus::kConverged;
  out.constraint_iterations = 0;
  out.sigma_min.fill(0.0);
  out.repulsion_gain.fill(1.0);
  out.obstacle = false;
}

const ProximitySummary& Controller::observe(const ProximitySummary& summary, ControllerOutput& out) noexcept {
  double nearest_m = std::numeric_limits<double>::infinity();
  for (int c = 0; c < std::min(summary.num_cylinders, model_.num_cylinders); ++c) {
    const auto& cp = summary.cylinders[static_cast<std::size_t>(c)];
    if (cp.obstacle_points > 0) {
      out.obstacle = true;
      nearest_m = std::min(nearest_m, cp.min_distance_m);
    }
  }
  // Obstacle memory: a close obstacle that disappears is assumed to be where it was last seen.
  const ProximitySummary* cap_summary = &summary;
  bool remembered = false;
  if (out.obstacle) {
    remembered_ = summary;
    memory_left_ = nearest_m < config_.obstacle_memory_distance_m ? config_.obstacle_memory_frames : 0;
  } else if (memory_left_ > 0 && mode_ == ControllerMode::kCap) {
    --memory_left_;
    cap_summary = &remembered_;
    remembered = true;
    out.flags |= kFlagObstacleRemembered;
  } else {
    memory_left_ = 0;
  }
  // Hysteresis counters (a remembered frame counts as neither).
  if (remembered) {
    // unchanged counters: cap mode goes on
  } else if (out.obstacle) {
    ++obstacle_frames_;
    clear_frames_ = 0;
  } else {
    ++clear_frames_;
    obstacle_frames_ = 0;
  }
  return *cap_summary;
}

void Controller::update_mode() noexcept {
  if (hold_requested_) {
    mode_ = ControllerMode::kHold;
  } else if (mode_ == ControllerMode::kHold) {
    mode_ = ControllerMode::kNormal;
  }
  if (mode_ == ControllerMode::kNormal && obstacle_frames_ >= config_.cap_enter_frames)
    mode_ = ControllerMode::kCap;
  if (mode_ == ControllerMode::kCap && clear_frames_ >= config_.cap_leave_frames)
    mode_ = ControllerMode::kNormal;
}

void Controller::compute_target(const ProximitySummary& cap_summary, double dt_s,
                                ControllerOutput& out) noexcept {
  switch (mode_) {
    case ControllerMode::kHold:
      q_target_ = hold_pose_;
      break;
    case ControllerMode::kNormal:
      // Attraction, per joint no faster than the speed from which the joint can still stop
      // at the commanded acceleration limit: sqrt(2 a |e|), so the return does not overshoot.
      for (int j = 0; j < n_; ++j) {
        const double e = nominal_[j] - q_prev_[j];
        const double a = (config_.interpolation_safe_limits ? 0.25 : 1.0) *
                         model_.limits[static_cast<std::size_t>(j)].acceleration_max_rad_s2;
        const double step_max = 0.5 * std::sqrt(2.0 * a * std::abs(e)) * dt_s;
        const double step = config_.attraction_gain * e;
        q_target_[j] = q_prev_[j] + std::clamp(step, -step_max, step_max);
      }
      break;
    case ControllerMode::kCap:
      compute_cap(cap_summary, dt_s, out);
      q_target_ = q_prev_ + out.dq_repulsive + out.dq_preparatory;  // eq. 8
      break;
  }
}

std::uint32_t Controller::limit_and_project(bool input_ok, double dt_s, ControllerOutput& out,
                                            ControllerStatus& status) noexcept {
  // Limits and projection. With the task constraint: (1) the desired step is limited per joint
  // (each joint clamped into its own box), (2) the limited pose is projected onto the manifold with
  // the wrist joints, (3) each joint of the projected pose is clamped into its velocity box
  // (only the wrist moved in (2), and a residual tilt is corrected in the next cycles).
  std::uint32_t limit_flags = 0;
  const bool project = input_ok && config_.task_constraint && mode_ != ControllerMode::kHold;
  if (project && mode_ == ControllerMode::kCap) {
    // The projection sets the wrist joints: let them coast in (1) so they do not limit the arm.
    // (In normal mode they keep their attraction target, so the wrist returns home too.)
    for (int j = 0; j < n_; ++j) {
      if (constraint_mask_[static_cast<std::size_t>(j)]) q_target_[j] = q_prev_[j] + v_prev_[j] * dt_s;
    }
  }
  out.limit_scale = limit(q_target_, dt_s, q_limited_, limit_flags);
  if (project) project_with_retries(dt_s, out, status, limit_flags);
  return limit_flags;
}

void Controller::project_with_retries(double dt_s, ControllerOutput& out, ControllerStatus& status,
                                      std::uint32_t& limit_flags) noexcept {
  // If the wrist cannot follow within its limits (step 3 clamps it), slow the arm down:
  // retry with the blend factor halved, down to coasting (s = 0); in normal mode, last, the
  // arm joints brake (target = the previous command): coasting keeps the arm's velocity, and
  // with it the tilt rate the wrist could not follow. (In cap mode the escape is not braked
  // for the glass; the Monte Carlo study showed that letting the repulsive step through
  // instead costs the glass several degrees of tilt in the paper demo, so cap mode keeps
  // the ladder down to coasting.)
  // If even the braked arm leaves a wrist joint at its position limit, the level tool is out of
  // the wrist's range at this pose: braking cannot help the glass and, repeated every cycle,
  // would keep the arm where the escape left it for good. The arm then returns (the first,
  // full-speed attempt) with the wrist as level as its range allows; home is on the manifold.
  const ConstraintParams cp = constraint_params();
  constexpr std::array<double, 6> kRetry = {1.0, 0.5, 0.25, 0.1, 0.0, -1.0};  // -1: brake
  const std::size_t attempts = mode_ == ControllerMode::kCap ? kRetry.size() - 1 : kRetry.size();
  std::uint32_t first_flags = 0;
  double first_scale = out.limit_scale;
  ProjectionResult first_result{};
  for (std::size_t attempt = 0; attempt < attempts; ++attempt) {
    std::uint32_t attempt_flags = 0;
    if (attempt > 0 && kRetry[attempt] < 0.0) {
      q_desired_ = q_target_;
      for (int j = 0; j < n_; ++j) {
        if (!constraint_mask_[static_cast<std::size_t>(j)]) q_desired_[j] = q_prev_[j];
      }
      out.limit_scale = limit(q_desired_, dt_s, q_limited_, attempt_flags);
    } else if (attempt > 0) {
      out.limit_scale = limit(q_target_, dt_s, q_limited_, attempt_flags, kRetry[attempt]);
    }
    q_reproj_ = q_limited_;
    ProjectionResult r = project_to_constraint(model_, cp, constraint_mask_, q_reproj_, frames_);
    if (r.status == ProjectionStatus::kSingular && constraint_mask_ != all_joints_) {
      q_reproj_ = q_limited_;  // the wrist alone cannot level the tool: use every joint
      r = project_to_constraint(model_, cp, all_joints_, q_reproj_, frames_);
    }
    out.projection = r.status;
    out.constraint_iterations = r.iterations;
    if (r.status != ProjectionStatus::kConverged) {
      out.flags |= kFlagConstraintNotConverged;
      status = ControllerStatus::kConstraintFallback;
      // Keep the last feasible command: brake towards it within the limits.
      out.limit_scale = limit(q_prev_, dt_s, q_limited_, limit_flags);
      return;
    }
    const std::uint32_t clamp_flags = clamp_to_box(q_reproj_, dt_s, q_limited_);
    if ((clamp_flags & kJointLimitFlags) == 0) {
      limit_flags |= attempt_flags | clamp_flags;
      return;
    }
    if (attempt == 0) {
      q_first_ = q_limited_;
      first_flags = clamp_flags;
      first_scale = out.limit_scale;
      first_result = r;
    }
    if (kRetry[attempt] < 0.0 && (clamp_flags & kFlagPositionLimited) != 0) {
      q_limited_ = q_first_;
      out.limit_scale = first_scale;
      out.projection = first_result.status;
      out.constraint_iterations = first_result.iterations;
      out.flags |= kFlagReturnOffManifold;
      limit_flags |= first_flags;
      return;
    }
    limit_flags |= attempt_flags | clamp_flags;
  }
}

void Controller::commit_command(double dt_s, ControllerOutput& out) noexcept {
  forward_kinematics(model_, q_limited_, frames_);
  const Vec3 v_cur = frames_.tool.linear().col(2);
  out.g = constraint_g(Vec3::UnitZ(), v_cur);
  out.tilt_rad = tilt_angle_rad(Vec3::UnitZ(), v_cur);
  if (config_.task_constraint && mode_ != ControllerMode::kHold &&
      std::sin(out.tilt_rad) > config_.constraint_epsilon * (1.0 + 1e-6)) {
    out.flags |= kFlagConstraintDegraded;
  }
  // End (knot) velocity of the segment the PXI interpolates: v_k = u + beta (u - v_{k-1}).
  const double beta = config_.interpolation_safe_limits ? kKnotVelocityBlend : 0.0;
  out.v_command.resize(n_);
  for (int j = 0; j < n_; ++j) {
    const double u = (q_limited_[j] - q_prev_[j]) / dt_s;
    out.v_command[j] = u + beta * (u - v_prev_[j]);
  }
  q_before_ = q_prev_;
  v_before_ = v_prev_;
  have_step_ = true;
  v_prev_ = out.v_command;
  q_prev_ = q_limited_;
  out.q_command = q_limited_;
}

void Controller::scale_command(double scale, double dt_s, ControllerOutput& out) noexcept {
  if (!have_step_ || !std::isfinite(scale) || !(scale < 1.0) || !(dt_s > 0.0) || out.q_command.size() != n_)
    return;
  const double s = std::max(0.0, scale);
  // Redo the last commit from the state before it, with each joint's step velocity slowed.
  q_prev_ = q_before_;
  v_prev_ = v_before_;
  q_limited_.resize(n_);
  for (int j = 0; j < n_; ++j) {
    const Box b = velocity_box(j, dt_s);
    const double u = (out.q_command[j] - q_prev_[j]) / dt_s;
    const double lo = std::max(b.lo, std::min(0.0, u));
    const double hi = std::min(b.hi, std::max(0.0, u));
    const double u_new = lo <= hi ? std::clamp(s * u, lo, hi) : u;  // u outside its box: keep it
    q_limited_[j] = q_prev_[j] + u_new * dt_s;
  }
  // A joint that cannot brake harder keeps more of its step than the others, which turns the
  // tool: re-level it with the wrist joints (the projection of step()), each kept inside its
  // admissible interval and between 0 and its own unscaled step, so the wrist too is never
  // faster nor reversed. The arm joints keep their scaled steps.
  if (config_.task_constraint && mode_ != ControllerMode::kHold) {
    q_reproj_ = q_limited_;
    const ProjectionResult r =
        project_to_constraint(model_, constraint_params(), constraint_mask_, q_reproj_, frames_);
    if (r.status == ProjectionStatus::kConverged) {
      for (int j = 0; j < n_; ++j) {
        if (!constraint_mask_[static_cast<std::size_t>(j)]) continue;
        const Box b = velocity_box(j, dt_s);
        const double u = (out.q_command[j] - q_prev_[j]) / dt_s;
        const double lo = std::max(b.lo, std::min(0.0, u));
        const double hi = std::min(b.hi, std::max(0.0, u));
        if (lo > hi) continue;
        q_limited_[j] = q_prev_[j] + std::clamp((q_reproj_[j] - q_prev_[j]) / dt_s, lo, hi) * dt_s;
      }
    }
  }
  out.flags |= kFlagSsmScaled;
  commit_command(dt_s, out);
}

}  // namespace proxguard
