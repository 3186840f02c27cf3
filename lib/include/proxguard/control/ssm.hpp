// Speed and separation monitoring (ISO/TS 15066:2016, 5.5.4) per cylinder surface, and the
// motion of each cylinder's closest obstacle.
//
// ObstacleMotionFilter: per cylinder, the separation min_distance_m of the proximity summary
// (eq. 1's closest obstacle point to the cylinder surface) through an alpha-beta filter: the
// filtered separation, its rate, the closing speed (minus the rate) and a time to contact.
//
// SsmSupervisor: per cylinder k with an obstacle at separation d_k, the protective separation
// distance of ISO/TS 15066 eq. (1),
//   S_p = S_h + S_r + S_s + C + Z_d + Z_r,   S_h = v_h (T_r + T_s),   S_r = v_r T_r,
// v_h the human's speed towards the arm, v_r the directed speed of the cylinder's closest
// surface point towards the obstacle (negative moving away), T_r the reaction time, T_s and S_s
// the arm's stopping time and directed stopping travel towards the obstacle when every joint
// brakes at its acceleration limit, C the intrusion distance, Z_d and Z_r the position
// uncertainties. With the arm's joint velocities scaled by s, S_p(s) = A + B s + D s^2 (T_s and
// v_r scale with s, S_s with s^2):
//   A = v_h T_r + C + Z_d + Z_r          (S_p of the arm at rest)
//   B = v_h T_s(1) + v_r(1) T_r,  D = S_s(1).
// Speed scaling (scale_for()): the largest s in [0, 1] with S_p(s) <= d_k, the smallest over the
// cylinders; the Controller applies it inside its own limits (Controller::scale_command), so the
// supervisor only ever slows the command. Protective stop (update_stop()): when no s in [0, 1]
// keeps S_p(s) <= d_k for the arm's current motion (for an arm at rest: d_k < A), latched until
// every separation is at least its A + ssm.resume_margin_m.
// Retreat (ssm.retreat, default on): a cylinder whose motion moves its surface away from its
// closest obstacle (v_r < 0 and S_s <= 0) is not limited: its scale is 1 and it causes no stop.
// While a stop is latched, scale_for() lets a command go only when every cylinder holding the
// stop (d_k < A + ssm.resume_margin_m) retreats; otherwise the command is held (scale 0,
// SsmAssessment::hold). A contact with a retreating surface has a smaller relative normal speed
// than one with the arm at rest, the state the stop would give (docs/control.md, "Retreat").
// Every term with its source and unit: docs/control.md, "Speed and separation monitoring".
//
// Real-time safety: the constructors validate and are not real-time safe; every other member
// is real-time safe (fixed-size state, no allocation, no exceptions).
#pragma once

#include <array>
#include <limits>
#include <string>
#include <vector>

#include "proxguard/config/config.hpp"
#include "proxguard/core/types.hpp"
#include "proxguard/model/robot.hpp"
#include "proxguard/perception/proximity.hpp"

namespace proxguard {

/// ISO 13855 approach speed of a person, m/s, and the faster one closer than kHumanNearRangeM.
inline constexpr double kHumanSpeedStandard = 1.6;
inline constexpr double kHumanSpeedNear = 2.0;
inline constexpr double kHumanNearRangeM = 0.5;

/// Motion of one cylinder's closest obstacle point.
struct ObstacleMotion {
  bool valid = false;  ///< an obstacle this frame
  int frames = 0;      ///< consecutive frames with an obstacle; the rate needs 2
  double measured_m = std::numeric_limits<double>::infinity();  ///< this frame's separation
  double distance_m = std::numeric_limits<double>::infinity();  ///< filtered separation
  double closing_speed_m_s = 0.0;  ///< -d(separation)/dt, filtered; > 0 when approaching
  /// distance_m / closing_speed_m_s while closing, else +infinity.
  double time_to_contact_s = std::numeric_limits<double>::infinity();
  [[nodiscard]] bool has_rate() const noexcept { return frames >= 2; }
};

/// Alpha-beta filter of each cylinder's separation (ssm.motion_alpha, ssm.motion_beta):
/// predict x + v dt, correct x by alpha r and v by beta r / dt (r the residual). The first frame
/// of an obstacle sets x; the second sets v from the difference; from the third it filters. A
/// frame without an obstacle at a cylinder resets that cylinder. Lag (docs/control.md): none in
/// steady state for a constant closing speed; with the defaults (alpha 0.5, beta 1/6) a step of
/// the closing speed is followed to within 5% after 6 frames (0.2 s at 30 FPS), overshooting by
/// 4% at most.
class ObstacleMotionFilter {
 public:
  /// Requires 0 < alpha <= 1 and 0 < beta < 4 - 2 alpha (the config's rules; checked: throws
  /// ConfigError otherwise). Not real-time safe.
  ObstacleMotionFilter(double alpha, double beta);
  /// Forget every cylinder. Real-time safe.
  void reset() noexcept;
  /// One frame of the summary, `dt_s` after the previous one (> 0; otherwise the rate is kept
  /// and only the separation is updated). Real-time safe.
  void update(const ProximitySummary& summary, double dt_s) noexcept;
  /// Cylinder k (0 <= k < kMaxCylinders). Real-time safe.
  [[nodiscard]] const ObstacleMotion& cylinder(int k) const noexcept {
    return motion_[static_cast<std::size_t>(k)];
  }

 private:
  double alpha_;
  double beta_;
  std::array<ObstacleMotion, kMaxCylinders> motion_{};
  std::array<double, kMaxCylinders> rate_{};  ///< d(separation)/dt
};

/// The terms of one cylinder, metres, seconds, metres per second.
struct SsmCylinder {
  bool active = false;  ///< an obstacle at this cylinder (finite separation)
  double separation_m = std::numeric_limits<double>::infinity();  ///< d_k
  double human_speed_m_s = 0.0;                                   ///< v_h
  double robot_speed_m_s = 0.0;      ///< v_r at s = 1 (directed: < 0 moving away)
  double stopping_time_s = 0.0;      ///< T_s at s = 1
  double stopping_distance_m = 0.0;  ///< S_s at s = 1 (directed)
  double stop_distance_m = 0.0;      ///< A: S_p at rest (the stop threshold of an arm at rest)
  double protective_m = 0.0;         ///< S_p at s = 1
  double scale = 1.0;                ///< largest s in [0, 1] with S_p(s) <= d_k (0: none)
  bool retreating = false;           ///< v_r < 0 and S_s <= 0 (with ssm.retreat: not limited)
};

/// What the supervisor found for one motion of the arm.
struct SsmAssessment {
  double reaction_time_s = 0.0;  ///< T_r used
  double scale = 1.0;            ///< smallest cylinder scale (1: no cylinder limits the motion)
  int limiting = -1;             ///< the cylinder that sets `scale` (-1: none)
  bool inside_stop = false;      ///< for some cylinder no s in [0, 1] keeps S_p(s) <= d_k
  /// scale_for() during a latched stop: the command must not go (scale 0; the caller holds).
  bool hold = false;
  /// scale_for() during a latched stop: the command retreats from every cylinder holding the stop
  /// and goes (scaled by `scale` for the other cylinders).
  bool retreat = false;
  int num_cylinders = 0;
  std::array<SsmCylinder, kMaxCylinders> cylinders{};
};

/// The cylinders whose sensing band is too thin for the supervisor: cylinder k sees obstacles
/// only within sensing_range_m - radius_k of its surface, and an obstacle first seen inside the
/// protective separation distance of the arm at rest (with ISO 13855's 2.0 m/s and the smallest
/// reaction time, ssm.sensor_latency_s + ssm.min_processing_s + 1 / fps) stops the arm at once,
/// with no chance to slow it first. One message per such cylinder, naming the keys; empty when
/// the supervisor is off. Not real-time safe.
std::vector<std::string> ssm_sensing_shortfalls(const RobotModel& model, const SsmConfig& ssm,
                                                double sensing_range_m, double fps);

class SsmSupervisor {
 public:
  /// Validates the config (same rules as the config schema) and the model (joint count,
  /// positive acceleration limits); throws ConfigError naming the field. Not real-time safe.
  SsmSupervisor(const RobotModel& model, const SsmConfig& config);

  /// S_p terms of every cylinder for the arm at joint pose `q` moving with joint velocities
  /// `u` (rad/s) and last known to move with `v_arm` (the velocity the measured closing speed
  /// contains, for ssm.human_speed measured), with reaction time `reaction_time_s`.
  /// Real-time safe.
  void assess(const ProximitySummary& summary, const ObstacleMotionFilter& motion, const JointVec& q,
              const JointVec& u, const JointVec& v_arm, double reaction_time_s, SsmAssessment& out) noexcept;

  /// The protective stop of this frame: assess() of the arm's current motion (pose q_arm,
  /// velocity v_arm), then stop when for some cylinder no scale of that motion keeps
  /// S_p(s) <= d_k; a stop lasts until every separation is at least its A + ssm.resume_margin_m.
  /// Returns whether the arm is stopped.
  /// Real-time safe.
  bool update_stop(const ProximitySummary& summary, const ObstacleMotionFilter& motion, const JointVec& q_arm,
                   const JointVec& v_arm, double reaction_time_s, SsmAssessment& out) noexcept;

  /// Speed scaling of a command: assess() of the step from (q_prev, v_prev) to q_command over
  /// dt_s; returns its scale (1: the command may go as it is). While a protective stop is
  /// latched (stopped()), returns 0 and sets out.hold unless ssm.retreat is on and every
  /// cylinder with d_k < A + ssm.resume_margin_m retreats (then out.retreat). Real-time safe.
  double scale_for(const ProximitySummary& summary, const ObstacleMotionFilter& motion,
                   const JointVec& q_prev, const JointVec& v_prev, const JointVec& q_command, double dt_s,
                   double reaction_time_s, SsmAssessment& out) noexcept;

  /// Clears the protective stop. Real-time safe.
  void reset() noexcept { stopped_ = false; }
  [[nodiscard]] bool stopped() const noexcept { return stopped_; }
  [[nodiscard]] const SsmConfig& config() const noexcept { return config_; }

 private:
  RobotModel model_;
  SsmConfig config_;
  bool stopped_ = false;
  // Scratch (fixed-size).
  LinkFrames frames_;
  Jacobian3 jt_;
  JointVec u_;
};

}  // namespace proxguard
