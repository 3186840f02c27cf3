// Cubic joint trajectory generator: the PXI side of Section 4.1 of the paper. Between two
// joint targets (one per ~33 ms frame) each joint follows one cubic segment. Two modes
// (controller.trajectory): kHermite (default), C1 Hermite segments under a reference governor
// so that |v(t)| <= v_max and |a(t)| <= a_max for every t; kC2, the paper's literal scheme,
// which is unstable and kept only to reproduce that finding (no limits enforced). Past the end
// of a segment (a late target) sample() brakes to rest at a_max.
// Real-time safety: construction validates the limits (throws ConfigError, no allocation);
// reset(), set_target() and sample() are real-time safe (no allocation, no exceptions,
// fixed-size storage). The generator owns copies of the limits.
// Derivation: docs/control.md, "Section 4.1: cubic trajectory generator (the PXI side)".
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
  /// Same, switching exactly at the end of the current segment. Real-time safe.
  TrajectoryStatus set_target(const JointVec& q_target, const JointVec& v_target, double duration_s);
  /// Same without target velocities: the end velocity is the backward difference
  /// (q_target - previous q_target) / duration_s (Hermite mode; unused by c2). Real-time safe.
  TrajectoryStatus set_target(const JointVec& q_target, double duration_s);

  /// State at `t_since_segment_start_s` (clamped below at 0; past the duration: braking phase).
  /// Outputs are resized to num_joints (no allocation: inline storage). Real-time safe.
  void sample(double t_since_segment_start_s, JointVec& q, JointVec& v, JointVec& a) const;

  /// Accessors. Real-time safe.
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
