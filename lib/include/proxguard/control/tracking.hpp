// Tracking supervision: the arm must follow the commands the controller integrates (Section 3,
// q_{k+1} = q_k + dq). Compares the last command with the measured joint state every control
// cycle, faults after fault_frames cycles in a row beyond max_error_rad (the daemon then holds
// with reason `tracking`) and clears once the held arm has come to rest.
// Real-time safety: every member is real-time safe (no allocation). Pure: no clock, no threads;
// the supervisor owns only its counters and a copy of the last measured pose.
// Rationale: docs/control.md, "Tracking supervision".
#pragma once

#include <cstdint>

#include "proxguard/core/types.hpp"

namespace proxguard {

struct TrackingParams {
  double max_error_rad = 0.25;  ///< max_j |q_commanded_j - q_measured_j| allowed
  int fault_frames = 2;         ///< consecutive cycles beyond the bound before the fault
  double settle_rad = 0.002;    ///< per-cycle motion below which the held arm is at rest
  int settle_frames = 3;        ///< consecutive cycles at rest before the fault clears
};

class TrackingSupervisor {
 public:
  /// Real-time safe (no allocation).
  explicit TrackingSupervisor(const TrackingParams& params) noexcept : params_(params) {}

  /// One control cycle. `commanding`: the previous cycle sent `q_commanded` to the PXI (false
  /// while holding, before the first command and right after a resynchronisation).
  /// Non-finite or size-mismatched inputs count as beyond the bound. Returns faulted().
  /// Real-time safe.
  bool update(const JointVec& q_commanded, const JointVec& q_measured, bool commanding) noexcept;

  /// Forget the history (new PXI session, controller reset): no fault, nothing counted.
  /// Faults counted so far are kept. Real-time safe.
  void reset() noexcept;

  [[nodiscard]] bool faulted() const noexcept { return faulted_; }
  /// Error of the last cycle that compared (rad; +inf for invalid inputs).
  [[nodiscard]] double error_rad() const noexcept { return error_rad_; }
  /// Largest error compared since construction (rad).
  [[nodiscard]] double max_error_rad() const noexcept { return max_error_seen_rad_; }
  [[nodiscard]] std::uint64_t faults() const noexcept { return faults_; }
  [[nodiscard]] const TrackingParams& params() const noexcept { return params_; }

 private:
  TrackingParams params_;
  bool faulted_ = false;
  int over_ = 0;
  int still_ = 0;
  bool have_previous_ = false;
  JointVec previous_measured_;
  double error_rad_ = 0.0;
  double max_error_seen_rad_ = 0.0;
  std::uint64_t faults_ = 0;
};

}  // namespace proxguard
