// The reactive controller (Section 3, Section 4.2): one step per depth frame (~33 ms) from the
// proximity summary to a joint command for the PXI.
//
// Modes (Section 3.1):
//  * normal — follow the nominal motion: q = q_c + attraction_gain * (q_nominal - q_c), where
//    q_nominal is the initial pose (reset()) unless set_nominal() gave another one; the arm
//    therefore returns to its initial pose when the obstacle has left.
//  * cap (collision avoidance & preparation) — dq = dq_r + dq_p and q = q_c + dq (eq. 8), with
//    dq_r the sum over cylinders of the repulsive term (eqs. 2-3, repulsive.hpp) and dq_p the
//    preparatory term (eqs. 4-5, preparatory.hpp), passed through the clearance gate
//    (clearance_gate(), our addition): dq_p never moves a cylinder's force application point,
//    or its axis point nearest to the nearest obstacle point, towards that obstacle.
//  * hold — stay at the measured pose latched when hold was requested (set_hold(true)); the
//    runtime commands it on faults. No projection.
// Hysteresis: normal -> cap after cap_enter_frames consecutive frames with an obstacle (any
// cylinder with obstacle_points > 0, i.e. after the classifier's speckle rejection); cap ->
// normal after cap_leave_frames consecutive frames without one.
// Obstacle memory (our addition): Section 2.3 labels every point inside a cylinder's radius
// "manipulator", so an obstacle that gets inside the cylinder volume (the forearm cylinder's
// radius is 0.25 m, five times the forearm's), or that the arm occludes, disappears from the
// summary although it is still next to the arm; leaving cap mode then returns the arm into it.
// When the last frame with an obstacle had one closer than controller.obstacle_memory_distance_m
// to a cylinder surface, the frames without one that follow (up to
// controller.obstacle_memory_frames) run cap mode on that last summary, as if the obstacle stayed
// where it was last seen (flag kFlagObstacleRemembered), and count towards neither hysteresis
// counter; cap_leave_frames starts counting after them. The arm therefore goes on moving away
// (the remembered force, clamped to max_displacement_m per cycle, so at most
// obstacle_memory_frames * max_displacement_m) instead of returning into the obstacle. A new
// frame with an obstacle replaces the remembered summary. (Tried and not kept: pushing only
// until the cylinder is obstacle_memory_distance_m from the remembered point and holding there:
// the invisible obstacle kept coming and hit the held arm; docs/evaluation.md.)
//
// q_c (eq. 8) is the previous COMMAND (the trajectory the PXI is following), not the measured
// pose: feeding measurement noise back into the command would make it jitter.
//
// Task constraint (controller.task_constraint): in normal and cap mode the (limited) target is
// projected onto the manifold (constraint.hpp, full-rank Gauss-Newton, Table 3 corrected) with
// the joints after the last cylinder's link (the wrist; all joints if fewer than two, or if the
// wrist alone is singular), so the projection does not undo the repulsive and preparatory motion
// of the arm. If the projection does not converge, the target becomes the last feasible command
// q_c (the command brakes to it) and the status is kConstraintFallback.
//
// Limits (never violated by the command; tests/unit/control/controller_test.cpp checks it over seeded
// random inputs): with u_k = (q_k - q_{k-1}) / dt the mean velocity of a step and v_k the end
// (knot) velocity sent to the PXI with q_k (ControllerOutput::v_command), per joint
//   |u_k - v_{k-1}| <= a_lim dt, |v_k| <= v_lim, and q_k inside [min + margin, max - margin]
// whenever the previous command was (position limits use a braking bound: after the step the
// joint can still stop before the limit, which is recursively feasible).
// Without controller.interpolation_safe_limits: v_k = u_k, a_lim = a_max, v_lim = v_max (the
// PXI's own limiter may then have to deviate from the commands).
// With controller.interpolation_safe_limits (default) the knot velocity is blended,
// v_k = u_k + beta (u_k - v_{k-1}), beta = kKnotVelocityBlend, so that the cubic Hermite segment
// the PXI builds from (q_{k-1}, v_{k-1}) to (q_k, v_k) stays within the limits: with
// d = u_k - v_{k-1} its acceleration is linear in t from (4 - 2 beta) d / dt to (4 beta - 2) d / dt,
// so |a| <= a_max for a_lim = a_max / (4 - 2 beta); for beta >= 1/2 both ends have the sign of d,
// the velocity is monotone between v_{k-1} and v_k and |v| <= v_lim = v_max over the segment.
// beta = 0 (the knot velocity = the mean velocity) needs a_lim = a_max / 4, and the joint's
// velocity then changes by at most a_max / 4 per second; beta = 1/2 changes it by up to
// (1 + beta) a_lim = a_max / 2 (twice the escape acceleration) while the knot velocity still
// converges to the mean velocity (its deviation decays by the factor beta per step; beta = 1
// would be the exact constant-acceleration parabola, but its deviation never decays).
// Pipeline of one step: (1) the desired step is limited per joint: a velocity box is intersected
// from the three limits and each joint's desired velocity is clamped into its own box (so a
// joint the limits do not bind keeps its desired step while another runs at its acceleration
// limit: the direction of the joint step is not kept); with a blend factor f < 1 (the retries
// below) each joint gets only the fraction f of the way from the feasible fallback
// v_f = clamp(v_{k-1}) to its clamped desired velocity. ControllerOutput::limit_scale reports
// s = f * min over the limited joints of (clamped - v_{k-1}) / (desired - v_{k-1}), a diagnostic
// of how far beyond the limits the desired step was (it does not scale the step). In cap mode
// the wrist joints coast in (1), since (2) sets them. (2) The result is projected onto the
// constraint with the wrist joints; (3) each joint of the projected pose is clamped into its box
// (only the wrist moved in (2); a residual tilt left by the clamp is corrected in the next
// cycles and flagged kFlagConstraintDegraded). If (3) had to clamp, (1)-(3) are retried with the
// blend factor 0.5, 0.25, 0.1, 0 (coasting) and, in normal mode only, last with the arm joints
// braking (target = q_c).
//
// Construction validates the model and config (throws ConfigError); step(), reset(),
// set_params(), set_hold(), set_nominal() are real-time safe (no allocation, no exceptions).
#pragma once

#include <array>
#include <cstdint>

#include "proxguard/config/config.hpp"
#include "proxguard/control/constraint.hpp"
#include "proxguard/control/preparatory.hpp"
#include "proxguard/control/repulsive.hpp"
#include "proxguard/core/types.hpp"
#include "proxguard/model/robot.hpp"
#include "proxguard/perception/proximity.hpp"

namespace proxguard {

/// Knot-velocity blend beta of the interpolation-safe limits (see above; in [1/2, 1)).
inline constexpr double kKnotVelocityBlend = 0.5;

enum class ControllerMode : std::uint8_t { kNormal = 0, kCap = 1, kHold = 2 };
inline constexpr int kNumControllerModes = 3;
/// Names for the status client and logs, indexed by the enum value.
inline constexpr std::array<const char*, kNumControllerModes> kControllerModeNames = {"normal", "cap",
                                                                                      "hold"};
/// Name of a mode. Real-time safe.
const char* to_string(ControllerMode mode) noexcept;

enum class ControllerStatus : std::uint8_t {
  kOk = 0,              ///< command computed, no limit engaged
  kLimited,             ///< a position/velocity/acceleration limit changed the command
  kConstraintFallback,  ///< projection failed; the target was the last feasible command
  kBadInput,            ///< wrong size / non-finite input or dt <= 0; the command continues braking
};
inline constexpr int kNumControllerStatus = 4;
inline constexpr std::array<const char*, kNumControllerStatus> kControllerStatusNames = {
    "ok", "limited", "constraint_fallback", "bad_input"};
/// Name of a status. Real-time safe.
const char* to_string(ControllerStatus status) noexcept;

/// Detail flags of a step (bit mask in ControllerOutput::flags).
enum ControllerFlag : std::uint32_t {
  kFlagPositionLimited = 1U << 0,  ///< a braking/position bound was active
  kFlagVelocityLimited = 1U << 1,
  kFlagAccelerationLimited = 1U << 2,
  kFlagLimitConflict = 1U << 3,  ///< position bound infeasible under the acceleration limit
  kFlagConstraintNotConverged = 1U << 4,
  kFlagConstraintDegraded = 1U << 5,   ///< limits moved the command off the manifold (tilt > eps)
  kFlagPreparatoryInactive = 1U << 6,  ///< in cap mode, no preparatory step (no direction/sensitivity)
  kFlagDlsDamped = 1U << 7,            ///< some repulsive pseudo-inverse was damped (near-singular)
  kFlagPreparatoryGated = 1U << 8,     ///< the clearance gate changed (or zeroed) dq_p
  kFlagObstacleRemembered = 1U << 9,   ///< cap mode used the remembered summary (obstacle memory)
};

struct ControllerOutput {
  ControllerMode mode = ControllerMode::kNormal;
  ControllerStatus status = ControllerStatus::kOk;
  std::uint32_t flags = 0;
  bool obstacle = false;    ///< this frame had an obstacle (before hysteresis)
  JointVec q_command;       ///< joint target for this cycle, rad
  JointVec v_command;       ///< end (knot) velocity of the segment to q_command, rad/s (see above)
  JointVec dq_repulsive;    ///< dq_r (eq. 3, summed over cylinders), rad
  JointVec dq_preparatory;  ///< dq_p (eq. 5), rad
  double theta_rad = 0.0;   ///< eq. 4 (valid when preparatory_valid)
  bool preparatory_valid = false;
  Vec3 v_obs_projected = Vec3::Zero();  ///< V_obs' (unit, cylinder frame), when preparatory_valid
  ProjectionStatus projection = ProjectionStatus::kConverged;
  int constraint_iterations = 0;
  double g = 0.0;                                 ///< eq. 7 of q_command
  double tilt_rad = 0.0;                          ///< tool-axis tilt of q_command
  double limit_scale = 1.0;                       ///< s of the limiter (1 = unlimited; see above)
  std::array<double, kMaxCylinders> sigma_min{};  ///< smallest singular value per cylinder (cap mode)
};

class Controller {
 public:
  /// Validates the model (joint count, limits, cylinder joint subsets, VSJ indices) and the
  /// config; throws ConfigError naming the field and rule. Starts in normal mode at model.home
  /// (call reset() with the measured pose before the first step). Not real-time safe.
  Controller(const RobotModel& model, const ControlConfig& config);

  /// Start at pose q (rest): previous command = q (clamped into the limits with margin),
  /// velocity 0, mode normal, nominal pose = q, counters cleared. Returns false for bad input.
  /// Real-time safe.
  bool reset(const JointVec& q_measured) noexcept;

  /// One control cycle. `dt_s` is the cycle period (33 ms nominal). Never throws; on bad input
  /// the command brakes at the acceleration limit. Real-time safe, allocation-free.
  ControllerStatus step(const ProximitySummary& summary, const JointVec& q_measured, double dt_s,
                        ControllerOutput& out) noexcept;

  /// Live parameter change, applied from the next step. Returns false (and changes nothing)
  /// when a value is out of range (same rules as the config schema). Real-time safe.
  bool set_params(const ControlConfig& config) noexcept;
  /// Enter (true) or leave (false) hold mode; entering latches the last measured pose.
  void set_hold(bool hold) noexcept;
  /// Nominal pose of normal mode (size must match; returns false otherwise). Real-time safe.
  bool set_nominal(const JointVec& q) noexcept;

  [[nodiscard]] ControllerMode mode() const noexcept { return mode_; }
  [[nodiscard]] const ControlConfig& params() const noexcept { return config_; }
  [[nodiscard]] const RobotModel& model() const noexcept { return model_; }
  [[nodiscard]] const JointVec& nominal() const noexcept { return nominal_; }
  [[nodiscard]] const JointVec& last_command() const noexcept { return q_prev_; }

  /// Validation used by the constructor and set_params(): empty string when valid, else the
  /// first violated rule (static storage). Real-time safe.
  static const char* check(const ControlConfig& config) noexcept;

 private:
  /// Admissible velocity interval of one joint for this step, with its components.
  struct Box {
    double lo = 0.0, hi = 0.0;              ///< the intersection (what the command obeys)
    double vel_lo = 0.0, vel_hi = 0.0;      ///< velocity limit
    double acc_lo = 0.0, acc_hi = 0.0;      ///< acceleration limit around the previous velocity
    double brake_lo = 0.0, brake_hi = 0.0;  ///< braking bounds of the position limits
    std::uint32_t flags = 0;
    /// The flag of the limit that sets the bound a clamp hit: hi when `upper`, else lo
    /// (kFlagPositionLimited for the braking bound, then velocity, else acceleration).
    [[nodiscard]] std::uint32_t limit_flag(bool upper) const noexcept;
  };
  /// Resets the per-step fields of `out` before a step fills them.
  void clear_output(ControllerOutput& out) const noexcept;
  /// Obstacle test, obstacle memory and hysteresis counters of a frame; returns the summary cap mode uses.
  const ProximitySummary& observe(const ProximitySummary& summary, ControllerOutput& out) noexcept;
  /// Mode machine: the hold request, then the cap enter/leave hysteresis.
  void update_mode() noexcept;
  /// q_target_ of the current mode: the hold pose, the attraction (normal) or eq. 8 (cap).
  void compute_target(const ProximitySummary& cap_summary, double dt_s, ControllerOutput& out) noexcept;
  /// Limits q_target_ into q_limited_ and, with the task constraint, projects it; returns the limit flags.
  std::uint32_t limit_and_project(bool input_ok, double dt_s, ControllerOutput& out,
                                  ControllerStatus& status) noexcept;
  /// Projection of q_limited_ with the retry ladder (slower blend factors, then braking); ORs limit flags.
  void project_with_retries(double dt_s, ControllerOutput& out, ControllerStatus& status,
                            std::uint32_t& limit_flags) noexcept;
  /// Tilt diagnostics and knot velocity of q_limited_, which becomes the previous command.
  void commit_command(double dt_s, ControllerOutput& out) noexcept;
  void compute_cap(const ProximitySummary& summary, double dt_s, ControllerOutput& out) noexcept;
  Box velocity_box(int j, double dt_s) const noexcept;
  /// Limits the step from q_prev_ to `q_target`; returns the blend factor s and ORs flags.
  /// `s_max` caps the blend factor (used to slow the arm when the wrist cannot follow).
  double limit(const JointVec& q_target, double dt_s, JointVec& q_out, std::uint32_t& flags,
               double s_max = 1.0) const noexcept;
  /// Per-joint clamp of the step from q_prev_ to `q` into the velocity boxes; returns flags.
  std::uint32_t clamp_to_box(const JointVec& q, double dt_s, JointVec& q_out) const noexcept;
  ConstraintParams constraint_params() const noexcept;
  void update_preparatory_mask() noexcept;

  RobotModel model_;
  ControlConfig config_;
  int n_;
  std::array<bool, kMaxJoints> all_joints_{};
  std::array<bool, kMaxJoints> preparatory_mask_{};
  std::array<bool, kMaxJoints> constraint_mask_{};  ///< joints the projection moves (the wrist)
  JointVec q_prev_, v_prev_, nominal_, hold_pose_, last_measured_;
  ControllerMode mode_ = ControllerMode::kNormal;
  bool hold_requested_ = false;
  int obstacle_frames_ = 0;
  int clear_frames_ = 0;
  int memory_left_ = 0;            ///< remembered frames left (obstacle memory)
  ProximitySummary remembered_{};  ///< the last summary with an obstacle
  // Scratch (preallocated: fixed-size members).
  LinkFrames frames_;
  JointVec q_target_, q_desired_, q_limited_, q_reproj_, dq_cyl_, gradient_;
  Jacobian3 jt_;
  std::array<JointVec, kMaxGateConstraints> gate_normals_{};  ///< clearance gate scratch (cap mode)
  Jacobian6 j6_;
};

}  // namespace proxguard
