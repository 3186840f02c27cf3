// Joint-state plausibility and freshness. See state_check.hpp.
#include "proxguard/control/state_check.hpp"

#include <cmath>
#include <string>

#include "proxguard/core/error.hpp"

namespace proxguard {

const char* to_string(StateVerdict v) noexcept {
  switch (v) {
    case StateVerdict::kOk:
      return "ok";
    case StateVerdict::kWarmingUp:
      return "warming-up";
    case StateVerdict::kNone:
      return "none";
    case StateVerdict::kStale:
      return "stale";
    case StateVerdict::kNotAdvancing:
      return "not-advancing";
    case StateVerdict::kJointCount:
      return "joint-count";
    case StateVerdict::kOutsideLimits:
      return "outside-limits";
    case StateVerdict::kTooFast:
      return "too-fast";
    case StateVerdict::kTooMuchAcceleration:
      return "too-much-acceleration";
    case StateVerdict::kFarFromCommand:
      return "far-from-command";
  }
  return "unknown";
}

bool is_implausible(StateVerdict v) noexcept {
  return v == StateVerdict::kOutsideLimits || v == StateVerdict::kTooFast ||
         v == StateVerdict::kTooMuchAcceleration || v == StateVerdict::kFarFromCommand;
}

StateChecker::StateChecker(const RobotModel& model, const StateCheckParams& params)
    : params_(params), n_(model.num_joints) {
  auto positive = [](double v) { return std::isfinite(v) && v > 0.0; };
  auto non_negative = [](double v) { return std::isfinite(v) && v >= 0.0; };
  if (n_ < 1 || n_ > kMaxJoints) throw ConfigError("state check: joint count must be in [1, kMaxJoints]");
  if (!non_negative(params.position_margin_rad) || !positive(params.velocity_factor) ||
      !positive(params.acceleration_factor) || !non_negative(params.position_slack_rad) ||
      !non_negative(params.velocity_slack_rad_s) || !positive(params.max_command_error_rad)) {
    throw ConfigError("state check: margins must be >= 0 and factors > 0");
  }
  if (params.max_age_ns <= 0) throw ConfigError("monitor.max_state_age_ms: must be > 0");
  if (params.restart_after < 1) throw ConfigError("state check: restart_after must be >= 1");
  for (int j = 0; j < n_; ++j)
    limits_[static_cast<std::size_t>(j)] = model.limits[static_cast<std::size_t>(j)];
}

void StateChecker::reset() noexcept {
  have_accepted_ = false;
  have_last_ = false;
  run_ = 0;
}

StateVerdict StateChecker::evaluate(const JointStateSample& s, std::int64_t now_ns, std::uint32_t session_id,
                                    const JointVec* last_command) const noexcept {
  // Freshness first: a state of another session, an old one, a repeated or replayed one.
  if (s.session_id == 0 || session_id == 0 || s.session_id != session_id) return StateVerdict::kNone;
  if (now_ns - s.received_ns > params_.max_age_ns) return StateVerdict::kStale;
  if (have_last_ && last_session_ == s.session_id) {
    // Serial-number order (wrapping 32-bit sequence); the PXI clock must move forward too.
    const auto ahead = static_cast<std::int32_t>(s.sequence - last_sequence_);
    if (ahead < 0 || s.pxi_timestamp_ns < last_pxi_ns_) return StateVerdict::kNotAdvancing;
  }
  if (s.joint_count != n_) return StateVerdict::kJointCount;
  // Plausibility: the joint limits.
  for (int j = 0; j < n_; ++j) {
    const auto& l = limits_[static_cast<std::size_t>(j)];
    const double q = s.position_rad[static_cast<std::size_t>(j)];
    const double v = s.velocity_rad_s[static_cast<std::size_t>(j)];
    if (!std::isfinite(q) || !std::isfinite(v) || q < l.position_min_rad - params_.position_margin_rad ||
        q > l.position_max_rad + params_.position_margin_rad) {
      return StateVerdict::kOutsideLimits;
    }
    if (std::abs(v) > params_.velocity_factor * l.velocity_max_rad_s + params_.velocity_slack_rad_s)
      return StateVerdict::kTooFast;
  }
  // Reachable from the previous accepted state of this session (PXI clock: when measured).
  if (have_accepted_ && accepted_.session_id == s.session_id &&
      s.pxi_timestamp_ns >= accepted_.pxi_timestamp_ns) {
    const double dt = static_cast<double>(s.pxi_timestamp_ns - accepted_.pxi_timestamp_ns) * 1e-9;
    for (int j = 0; j < n_; ++j) {
      const auto& l = limits_[static_cast<std::size_t>(j)];
      const auto k = static_cast<std::size_t>(j);
      const double dq = std::abs(s.position_rad[k] - accepted_.position_rad[k]);
      if (dq > params_.velocity_factor * l.velocity_max_rad_s * dt + params_.position_slack_rad)
        return StateVerdict::kTooFast;
      const double dv = std::abs(s.velocity_rad_s[k] - accepted_.velocity_rad_s[k]);
      if (dv > params_.acceleration_factor * l.acceleration_max_rad_s2 * dt + params_.velocity_slack_rad_s)
        return StateVerdict::kTooMuchAcceleration;
    }
  }
  // Consistent with what the arm was told to do.
  if (last_command != nullptr && last_command->size() == n_) {
    for (int j = 0; j < n_; ++j) {
      if (std::abs(s.position_rad[static_cast<std::size_t>(j)] - (*last_command)[j]) >
          params_.max_command_error_rad) {
        return StateVerdict::kFarFromCommand;
      }
    }
  }
  return StateVerdict::kOk;
}

StateVerdict StateChecker::check(const JointStateSample& s, std::int64_t now_ns, std::uint32_t session_id,
                                 const JointVec* last_command) noexcept {
  if (s.session_id != last_session_) {
    // A new PXI session: nothing of the old one says anything about this one.
    have_last_ = false;
    have_accepted_ = false;
    run_ = 0;
  }
  const StateVerdict v = evaluate(s, now_ns, session_id, last_command);
  if (v != StateVerdict::kNone) {
    // Remember the newest sequence seen (also of a rejected state: a replay must not rewind it),
    // unless it went backwards.
    if (!have_last_ || static_cast<std::int32_t>(s.sequence - last_sequence_) > 0) {
      last_sequence_ = s.sequence;
      if (s.pxi_timestamp_ns > last_pxi_ns_ || !have_last_) last_pxi_ns_ = s.pxi_timestamp_ns;
    }
    last_session_ = s.session_id;
    have_last_ = true;
  }
  if (v != StateVerdict::kOk) {
    ++rejected_[static_cast<std::size_t>(v)];
    run_ = 0;
    return v;
  }
  // The same state seen again within max_age (two control cycles between two PXI states) is
  // fresh but adds nothing to the run.
  const bool repeat =
      have_accepted_ && accepted_.sequence == s.sequence && accepted_.session_id == s.session_id;
  accepted_ = s;
  have_accepted_ = true;
  if (!repeat && run_ < params_.restart_after) ++run_;
  if (run_ < params_.restart_after) return StateVerdict::kWarmingUp;
  return StateVerdict::kOk;
}

}  // namespace proxguard
