// Plausibility and freshness of the measured joint state (the PXI's joint-state stream), checked
// by the control thread once per cycle before the state may reach the controller or the
// tracking supervision. A state is used only when it is fresh (received within max_age_ns, of the
// current PXI session, its sequence and PXI timestamp advancing, the robot's joint count) and
// plausible (finite, within the joint limits plus position_margin_rad, reachable from the
// previous accepted state under the velocity and acceleration limits times their factors, and,
// while commands are being sent, within max_command_error_rad of the last command). After any
// rejected state the check reports ok again only after `restart_after` accepted states in a row.
// Real-time safety: construction copies the limits (not real-time safe only in that it may
// throw ConfigError); check(), reset() and the accessors are real-time safe (no allocation, no
// exceptions). Pure: time comes in as arguments. Rationale: docs/control.md, "Joint-state
// plausibility and freshness".
#pragma once

#include <array>
#include <cstdint>

#include "proxguard/core/types.hpp"
#include "proxguard/model/robot.hpp"

namespace proxguard {

struct StateCheckParams {
  double position_margin_rad = 0.02;     ///< accepted beyond the joint position limits
  double velocity_factor = 1.5;          ///< accepted |dq/dt| and |v| up to this x velocity_max_rad_s
  double acceleration_factor = 2.0;      ///< accepted |dv/dt| up to this x acceleration_max_rad_s2
  double position_slack_rad = 0.005;     ///< added to the reachable distance (timestamp quantisation)
  double velocity_slack_rad_s = 0.2;     ///< added to the reachable velocity change
  double max_command_error_rad = 0.5;    ///< accepted |q - last command| while commanding
  std::int64_t max_age_ns = 50'000'000;  ///< monitor.max_state_age_ms
  int restart_after = 5;                 ///< accepted states in a row before ok again
};

/// One joint state as the link decoded it (the fields the check needs; trivially copyable).
struct JointStateSample {
  std::uint32_t session_id = 0;  ///< 0: none received yet
  std::uint32_t sequence = 0;    ///< header sequence of the PXI frame
  std::uint64_t pxi_timestamp_ns = 0;
  std::int64_t received_ns = 0;  ///< host clock when the link decoded it
  int joint_count = 0;
  std::array<double, kMaxJoints> position_rad{};
  std::array<double, kMaxJoints> velocity_rad_s{};
};

enum class StateVerdict : std::uint8_t {
  kOk = 0,
  kWarmingUp,            ///< plausible, but fewer than restart_after in a row since a rejection
  kNone,                 ///< no state of the current PXI session yet
  kStale,                ///< older than max_age_ns (the stream stopped)
  kNotAdvancing,         ///< sequence or PXI timestamp not after the previous state's (a replay)
  kJointCount,           ///< another joint count than the robot's
  kOutsideLimits,        ///< non-finite or beyond the position limits + margin
  kTooFast,              ///< not reachable from the previous state under the velocity limit
  kTooMuchAcceleration,  ///< reported velocity changed faster than the acceleration limit
  kFarFromCommand,       ///< further than max_command_error_rad from the last command
};
inline constexpr int kNumStateVerdicts = static_cast<int>(StateVerdict::kFarFromCommand) + 1;
/// "ok", "warming-up", "none", "stale", ... Real-time safe.
const char* to_string(StateVerdict v) noexcept;
/// True for the verdicts of a fresh state that is physically impossible (hold state-implausible).
bool is_implausible(StateVerdict v) noexcept;

class StateChecker {
 public:
  /// Copies the joint limits of `model`; throws ConfigError for non-positive factors, margins or
  /// ages, or restart_after < 1. Not real-time safe.
  StateChecker(const RobotModel& model, const StateCheckParams& params);

  /// Check the newest state at host time `now_ns` against the link's current session
  /// (`session_id`, 0 = link down) and, when `last_command` is not null, the last command sent
  /// in this session. Returns kOk only when the state may be used. Real-time safe.
  StateVerdict check(const JointStateSample& s, std::int64_t now_ns, std::uint32_t session_id,
                     const JointVec* last_command) noexcept;

  /// Forget the accepted history (the next state starts a new run). Real-time safe.
  void reset() noexcept;

  /// The last accepted state (valid when has_accepted()). Real-time safe.
  [[nodiscard]] bool has_accepted() const noexcept { return have_accepted_; }
  [[nodiscard]] const JointStateSample& accepted() const noexcept { return accepted_; }
  /// Accepted states in a row. Real-time safe.
  [[nodiscard]] int run() const noexcept { return run_; }
  /// Rejected states so far, per verdict. Real-time safe.
  [[nodiscard]] std::uint64_t rejected(StateVerdict v) const noexcept {
    return rejected_[static_cast<std::size_t>(v)];
  }
  [[nodiscard]] const StateCheckParams& params() const noexcept { return params_; }

 private:
  StateVerdict evaluate(const JointStateSample& s, std::int64_t now_ns, std::uint32_t session_id,
                        const JointVec* last_command) const noexcept;

  StateCheckParams params_;
  int n_;
  std::array<JointLimits, kMaxJoints> limits_{};
  JointStateSample accepted_{};
  bool have_accepted_ = false;
  std::uint32_t last_sequence_ = 0;  ///< newest sequence seen in the session of accepted_
  std::uint64_t last_pxi_ns_ = 0;
  std::uint32_t last_session_ = 0;
  bool have_last_ = false;
  int run_ = 0;
  std::array<std::uint64_t, kNumStateVerdicts> rejected_{};
};

}  // namespace proxguard
