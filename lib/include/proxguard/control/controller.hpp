// The reactive controller (Section 3.1 modes, eq. 8, Section 4.2): one step per depth frame
// (~33 ms) from the proximity summary (eq. 1) to a joint target and knot velocity for the PXI.
// Modes normal / cap / hold with hysteresis; in cap mode dq = dq_r (eqs. 2-3, repulsive.hpp) +
// dq_p (eqs. 4-5, preparatory.hpp, through the clearance gate) and q = q_c + dq, q_c being the
// previous command. Then the joint position, velocity and acceleration limits (never violated by
// the command) and, with controller.task_constraint, the projection onto the task constraint
// (eqs. 6-8, constraint.hpp) with the wrist joints.
// Real-time safety: construction validates and throws ConfigError (not real-time safe); step(),
// reset(), set_params(), set_hold(), set_nominal() are real-time safe (no allocation, no
// exceptions). Ownership: the controller keeps its own copies of the model and the config.
// Derivations: docs/control.md, "Section 3.1: modes and hysteresis", "Obstacle memory",
// "Joint limits and the Hermite knot-velocity blend", "Limiter retry ladder".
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

/// Knot-velocity blend beta of the interpolation-safe limits, in [1/2, 1) (docs/control.md,
/// "Joint limits and the Hermite knot-velocity blend").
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
  kFlagReturnOffManifold = 1U << 10,   ///< normal mode: the wrist cannot level the tool within its
                                       ///< range even with the arm braked; the arm returns anyway
  kFlagSsmScaled = 1U << 11,           ///< the speed-and-separation supervisor slowed the command
};

struct ControllerOutput {
  ControllerMode mode = ControllerMode::kNormal;
  ControllerStatus status = ControllerStatus::kOk;
  std::uint32_t flags = 0;
  bool obstacle = false;    ///< this frame had an obstacle (before hysteresis)
  JointVec q_command;       ///< joint target for this cycle, rad
  JointVec v_command;       ///< end (knot) velocity of the segment to q_command, rad/s
  JointVec dq_repulsive;    ///< dq_r (eq. 3, summed over cylinders), rad
  JointVec dq_preparatory;  ///< dq_p (eq. 5), rad
  double theta_rad = 0.0;   ///< eq. 4 (valid when preparatory_valid)
  bool preparatory_valid = false;
  Vec3 v_obs_projected = Vec3::Zero();  ///< V_obs' (unit, cylinder frame), when preparatory_valid
  ProjectionStatus projection = ProjectionStatus::kConverged;
  int constraint_iterations = 0;
  double g = 0.0;                                 ///< eq. 7 of q_command
  double tilt_rad = 0.0;                          ///< tool-axis tilt of q_command
  double limit_scale = 1.0;                       ///< s of the limiter (1 = unlimited; a diagnostic)
  std::array<double, kMaxCylinders> sigma_min{};  ///< smallest singular value per cylinder (cap mode)
  /// Factor of the velocity-aware repulsion per cylinder (1: static, or no obstacle)
  std::array<double, kMaxCylinders> repulsion_gain{1.0, 1.0, 1.0, 1.0};
};

class Controller {
 public:
  /// Validates the model (joint count, limits, cylinder joint subsets, VSJ indices) and the
  /// config; throws ConfigError naming the field and rule. Starts in normal mode at model.home
  /// (call reset() with the measured pose before the first step). Not real-time safe.
  Controller(const RobotModel& model, const ControlConfig& config);

  /// Start at pose q (rest): previous command = q (clamped into the position limits, not into
  /// their margin), velocity 0, mode normal, counters cleared. The nominal pose is kept (model.home
  /// or the last set_nominal()): after a reset normal mode returns there. Returns false (and
  /// changes nothing) for bad input. Callers pass a checked measured pose (state_check.hpp).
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
  /// Real-time safe.
  void set_hold(bool hold) noexcept;
  /// Nominal pose of normal mode (size must match; returns false otherwise). Real-time safe.
  bool set_nominal(const JointVec& q) noexcept;

  /// Slow the command of the last step() by `scale` in [0, 1) (the speed-and-separation
  /// supervisor, ssm.hpp): each joint's step velocity u = (q_command - q_previous) / dt becomes
  /// the value closest to scale * u inside that step's admissible velocity interval (the
  /// acceleration, velocity and braking bounds step() obeyed) and between 0 and u, so no joint
  /// moves faster or reverses, and no limit is violated. With the task constraint the wrist
  /// joints are then re-levelled by step()'s projection, each kept in that same interval (a
  /// joint that cannot brake harder would otherwise turn the tool). The knot velocity, the tilt diagnostics
  /// and the next step's start follow the slowed command. `dt_s` must be the last step's. Sets
  /// kFlagSsmScaled. No effect for scale >= 1, non-finite scale, or before the first step.
  /// Real-time safe.
  void scale_command(double scale, double dt_s, ControllerOutput& out) noexcept;

  /// Accessors. Real-time safe.
  [[nodiscard]] ControllerMode mode() const noexcept { return mode_; }
  [[nodiscard]] const ControlConfig& params() const noexcept { return config_; }
  [[nodiscard]] const RobotModel& model() const noexcept { return model_; }
  [[nodiscard]] const JointVec& nominal() const noexcept { return nominal_; }
  [[nodiscard]] const JointVec& last_command() const noexcept { return q_prev_; }
  /// Closing speeds of the cylinders' obstacles (m/s, > 0 approaching; ObstacleMotionFilter,
  /// ssm.hpp) and the sensing range SR, for controller.repulsion velocity: from the next step
  /// on, cylinder i's repulsive step (eq. 3) and its clamp are multiplied by
  /// g_i = min(1 + max(0, v_i) repulsion_lookahead_s / SR, repulsion_max_gain). Non-finite
  /// speeds count as 0. Real-time safe.
  void set_closing_speeds(const std::array<double, kMaxCylinders>& speeds_m_s,
                          double sensing_range_m) noexcept;

  /// Knot (end) velocity of the last command: the arm's velocity when it reaches it, rad/s.
  [[nodiscard]] const JointVec& last_velocity() const noexcept { return v_prev_; }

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
  /// `s_max` caps the blend factor (it slows the arm when the wrist cannot follow).
  double limit(const JointVec& q_target, double dt_s, JointVec& q_out, std::uint32_t& flags,
               double s_max = 1.0) const noexcept;
  /// Per-joint clamp of the step from q_prev_ to `q` into the velocity boxes; returns flags.
  std::uint32_t clamp_to_box(const JointVec& q, double dt_s, JointVec& q_out) const noexcept;
  ConstraintParams constraint_params() const noexcept;
  void update_preparatory_mask() noexcept;
  /// g_i of the velocity-aware repulsion (1 in static mode).
  double repulsion_gain(int cylinder) const noexcept;

  RobotModel model_;
  ControlConfig config_;
  int n_;
  std::array<bool, kMaxJoints> all_joints_{};
  std::array<bool, kMaxJoints> preparatory_mask_{};
  std::array<bool, kMaxJoints> constraint_mask_{};  ///< joints the projection moves (the wrist)
  JointVec q_prev_, v_prev_, nominal_, hold_pose_, last_measured_;
  JointVec q_before_, v_before_;  ///< q_prev_, v_prev_ before the last commit (scale_command)
  bool have_step_ = false;        ///< a step() committed a command since the last reset()
  std::array<double, kMaxCylinders> closing_speed_{};  ///< set_closing_speeds()
  double sensing_range_m_ = 0.4;                       ///< SR of the velocity-aware repulsion
  ControllerMode mode_ = ControllerMode::kNormal;
  bool hold_requested_ = false;
  int obstacle_frames_ = 0;
  int clear_frames_ = 0;
  int memory_left_ = 0;            ///< remembered frames left (obstacle memory)
  ProximitySummary remembered_{};  ///< the last summary with an obstacle
  // Scratch (preallocated: fixed-size members).
  LinkFrames frames_;
  JointVec q_target_, q_desired_, q_limited_, q_reproj_, q_first_, dq_cyl_, gradient_;
  Jacobian3 jt_;
  std::array<JointVec, kMaxGateConstraints> gate_normals_{};  ///< clearance gate scratch (cap mode)
  Jacobian6 j6_;
};

}  // namespace proxguard
