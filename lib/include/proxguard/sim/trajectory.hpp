// Cubic joint trajectory generator: the PXI side of Section 4.1 of the paper.
//
// A joint target arrives every ~33 ms (one Kinect frame); between targets each joint follows one
// cubic polynomial segment  q(t) = c0 + c1 t + c2 t^2 + c3 t^3,  t in [0, T].
//
// Two modes (config key controller.trajectory):
//
// * TrajectoryMode::kC2 — the paper's literal scheme ("4 boundary conditions: the position,
//   velocity, acceleration, and the corresponding value in the dq"): start position, velocity and
//   acceleration continuous, end position = target. It is UNSTABLE. With a held target the state
//   (v, a T) at the segment boundary maps through [[-2, -1/2], [-6, -2]], whose dominant eigenvalue
//   is -2 - sqrt(3) ~= -3.73: every segment multiplies the velocity by about -3.73 and within ten
//   cycles the velocities explode. Kept only to reproduce that finding; no limits are enforced in
//   this mode (enforcing them would hide the divergence).
//
// * TrajectoryMode::kHermite (default) — a cubic Hermite segment: start position and velocity
//   continuous (C1 at every boundary), end position = target and end velocity = the target velocity
//   the command carries (or, with the set_target() overload without velocities, the backward
//   difference of successive targets). The segment is then made to respect the joint velocity and
//   acceleration limits, per joint, by a reference governor:
//     1. "tracker" segment: constant acceleration (c3 = 0) whose end velocity follows the braking
//        curve v1 = v_target + sign(e) sqrt(2 (a_max/2) |e|) towards the target (e = remaining
//        error at the end of the segment, in the frame of the target moving at v_target),
//        clamped to 0.999 v_max and to |v1 - v0| <= 0.999 a_max T. It always
//        satisfies the limits when the start velocity does (|v| is monotone between |v0| and |v1|,
//        |a| = |v1 - v0| / T), so a feasible segment always exists.
//     2. "desired" segment: the exact Hermite segment to (target, target velocity clamped to v_max).
//     3. The feasible set of end states (q1, v1) is convex (v(t) and a(t) are linear in (q1, v1)
//        for each t, and the limits are slabs), so the points on the line from tracker to desired
//        that satisfy the limits form an interval [0, lambda*]. lambda* is found exactly for
//        lambda = 1 (common case: the desired segment is feasible and used unchanged) or by
//        bisection (24 steps) otherwise, and the segment to tracker + lambda* (desired - tracker)
//        is used. Checks are exact: |a| at both ends (a is linear in t), |v| at both ends and at
//        the interior extremum of the quadratic v(t).
//   Consequence: |v(t)| <= v_max and |a(t)| <= a_max hold for every t of every segment, provided the
//   state given to reset() is within the velocity limit (reset() clamps it). A far target is
//   approached near time-optimally (bang-bang with a braking curve), a near one exactly. Targets
//   are clamped to the joint position limits; the position limits themselves are otherwise the
//   controller's job (the generator only tracks targets that are inside them).
//
// Past the end of a segment (t > T, a late target), sample() continues with a braking phase: the
// end velocity is brought to zero at a_max and the joint then holds, so the motion stays C1 and
// within limits even when a command is lost.
//
// Construction validates the limits (throws ConfigError); reset/set_target/sample are real-time
// safe: no allocation, no exceptions, fixed-size storage.
#pragma once

#include <array>

#include "proxguard/config/config.hpp"
#include "proxguard/core/types.hpp"
#include "proxguard/model/robot.hpp"

namespace proxguard {

/// Outcome of CubicTrajectory::set_target().
enum class TrajectoryStatus {
  kOk = 0,              ///< every joint follows the exact segment to its target
  kLimited,             ///< at least one joint was slowed down by the velocity/acceleration limits
  kStartOutsideLimits,  ///< the start velocity exceeded a limit; the joint decelerates at a_max
  kBadInput,            ///< wrong vector size, non-finite value or duration <= 0; segment unchanged
};

/// Name of a status ("ok", "limited", ...), for logs and the status client. Real-time safe.
const char* to_string(TrajectoryStatus status) noexcept;

/// Per-joint cubic coefficients of the current segment: q(t) = c[0] + c[1] t + c[2] t^2 + c[3] t^3.
using CubicCoefficients = std::array<double, 4>;

class CubicTrajectory {
 public:
  /// `limits[0..num_joints)` must have velocity_max_rad_s > 0, acceleration_max_rad_s2 > 0 and
  /// position_min_rad <= position_max_rad. Throws ConfigError naming the joint and field.
  /// Not real-time safe (validation only; it does not allocate).
  CubicTrajectory(int num_joints, const std::array<JointLimits, kMaxJoints>& limits, TrajectoryMode mode);

  /// Start at rest-or-moving state (q, v): the current segment becomes "stay at q with velocity v
  /// for zero time", so sample() returns the braking phase from (q, v). |v| is clamped to v_max
  /// (Hermite mode). Wrong sizes are ignored (returns false). Real-time safe.
  bool reset(const JointVec& q, const JointVec& v);

  /// Start a new segment of `duration_s` towards `q_target` with end velocity `v_target`.
  /// The segment starts from the state of the current segment at `t_switch_s` (time since the
  /// current segment started; pass the previous duration for a target that arrives on time).
  /// Real-time safe.
  TrajectoryStatus set_target(const JointVec& q_target, const JointVec& v_target, double duration_s,
                              double t_switch_s);
  /// Same, switching exactly at the end of the current segment.
  TrajectoryStatus set_target(const JointVec& q_target, const JointVec& v_target, double duration_s);
  /// Same without target velocities: the end velocity is the backward difference
  /// (q_target - previous q_target) / duration_s (Hermite mode; unused by c2). Real-time safe.
  TrajectoryStatus set_target(const JointVec& q_target, double duration_s);

  /// State at `t_since_segment_start_s` (clamped below at 0; past the duration: braking phase).
  /// Outputs are resized to num_joints (no allocation: inline storage). Real-time safe.
  void sample(double t_since_segment_start_s, JointVec& q, JointVec& v, JointVec& a) const;

  [[nodiscard]] int num_joints() const noexcept { return num_joints_; }
  [[nodiscard]] TrajectoryMode mode() const noexcept { return mode_; }
  [[nodiscard]] double duration_s() const noexcept { return duration_s_; }
  /// Coefficients of joint `joint` of the current segment (t measured from the segment start).
  [[nodiscard]] const CubicCoefficients& coefficients(int joint) const noexcept {
    return coeff_[static_cast<std::size_t>(joint)];
  }
  /// Bitmask of joints that the governor limited in the last set_target() (bit j = joint j).
  [[nodiscard]] unsigned limited_mask() const noexcept { return limited_mask_; }
  /// The (clamped) target of the current segment.
  [[nodiscard]] const JointVec& target() const noexcept { return target_; }

 private:
  void sample_joint(int j, double t, double& q, double& v, double& a) const;

  int num_joints_;
  std::array<JointLimits, kMaxJoints> limits_;
  TrajectoryMode mode_;
  double duration_s_ = 0.0;
  std::array<CubicCoefficients, kMaxJoints> coeff_{};
  JointVec target_;
  unsigned limited_mask_ = 0;
};

}  // namespace proxguard
