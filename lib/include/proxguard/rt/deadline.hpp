// The 33 ms deadline monitor's logic (the daemon's monitor thread drives it): per-frame stage
// timestamps, deadline misses and consecutive misses, frame gaps and sensor stalls, wake-up
// lateness of periodic threads, a fixed black-box ring of the last N cycles, the latency
// histogram, and the hold escalation with automatic resume. Pure: time comes in as arguments.
// The budget is the paper's ~33 ms frame period (Section 4.1).
// Real-time safety: construction allocates the black-box ring (not real-time safe); the
// per-cycle calls and the accessors are real-time safe (see each function).
#pragma once

#include <cstdint>
#include <vector>

#include "proxguard/rt/histogram.hpp"

namespace proxguard {

/// One frame's journey; host times are CLOCK_MONOTONIC nanoseconds, 0 = stage not reached.
struct CycleRecord {
  std::uint64_t frame = 0;             ///< host sequence number of the frame
  std::uint64_t device_timestamp = 0;  ///< the sensor's own timestamp
  std::int64_t receipt_ns = 0;         ///< capture thread got the frame
  std::int64_t classified_ns = 0;      ///< classify thread finished
  std::int64_t controlled_ns = 0;      ///< control thread produced the command
  std::int64_t sent_ns = 0;            ///< link thread wrote the command to the socket
  bool expect_send = true;             ///< false: held on purpose (no command), not a miss
  std::uint8_t mode = 0;               ///< controller mode (ControllerMode value)
  std::uint8_t status = 0;             ///< controller status code
  std::int32_t obstacle_points = 0;
  float min_distance_m = 0.0F;
};

/// Why the controller is held (kNone = running).
enum class HoldReason : std::uint8_t {
  kNone = 0,
  kStarting,
  kSensorStall,
  kDeadlineMisses,
  kLinkDown,
  kOperator,
  kTracking,          ///< the arm does not follow the commands (tracking.hpp)
  kStateImplausible,  ///< the measured joint state is physically impossible (state_check.hpp)
  kStateStale,        ///< no fresh joint state: too old, sequence not advancing, or none of this session
  kStateJointCount,   ///< the PXI streams joint states with another joint count than the robot's
  kLinkFlood,         ///< the PXI sends more than the link thread may process per wake-up, sustained
  kLinkStaleSession,  ///< commands dropped by the link because they name another PXI session
  kSensorError,       ///< the sensor source reports errors (unreadable frames, device lost)
};
/// Number of HoldReason values (they are 0 .. kNumHoldReasons - 1).
inline constexpr int kNumHoldReasons = static_cast<int>(HoldReason::kSensorError) + 1;
/// Name of a hold reason ("none", "link-down", "state-stale", ...). Real-time safe.
const char* hold_reason_name(HoldReason r) noexcept;

struct DeadlineParams {
  std::int64_t budget_ns = 33'000'000;  ///< receipt -> sent
  std::int64_t frame_period_ns = 33'333'333;
  double stall_frames = 2.0;  ///< no frame for stall_frames periods = stall
  int hold_after_consecutive_misses = 3;
  int resume_after_good_cycles = 3;  ///< healthy cycles in a row before resuming
  int history = 256;                 ///< black-box ring size
};

class DeadlineMonitor {
 public:
  /// Allocates the black-box ring. Not real-time safe.
  explicit DeadlineMonitor(const DeadlineParams& params);

  /// Account one completed cycle (sent_ns set) or a cycle that never reached the socket
  /// (sent_ns == 0: counts as a miss unless expect_send is false, i.e. the controller held on
  /// purpose). A held cycle is never a miss; it counts as healthy toward resuming from a miss
  /// hold when receipt -> controlled is within the budget (while held, nothing is sent, so
  /// without this a miss hold would never end). Real-time safe.
  void on_cycle(const CycleRecord& record) noexcept;

  /// A frame arrived at the capture thread at `receipt_ns` (used for gap and stall detection
  /// even when the frame is later dropped). Real-time safe.
  void on_frame_received(std::int64_t receipt_ns) noexcept;

  /// Periodic evaluation: stall detection, link state, hold escalation and resume. Returns the
  /// current hold reason; when several apply, the first of: operator, link-down, the link
  /// fault, the state fault, tracking, sensor-error (while frames do not flow), starting /
  /// sensor-stall, deadline-misses. Real-time safe.
  HoldReason on_tick(std::int64_t now_ns, bool link_up) noexcept;

  /// A periodic thread woke `lateness_ns` after its deadline. Real-time safe.
  void on_wakeup(std::int64_t lateness_ns) noexcept;

  /// Operator hold/resume (proxguardctl hold / resume). Real-time safe.
  void set_operator_hold(bool hold) noexcept { operator_hold_ = hold; }

  /// The control thread's tracking supervisor faulted / cleared (tracking.hpp). Real-time safe.
  void set_tracking_fault(bool fault) noexcept { tracking_fault_ = fault; }

  /// The control thread's joint-state check (state_check.hpp): kNone, kStateImplausible,
  /// kStateStale or kStateJointCount. Real-time safe.
  void set_state_fault(HoldReason reason) noexcept { state_fault_ = reason; }

  /// A fault of the PXI link while it is connected: kNone, kLinkFlood or kLinkStaleSession.
  /// Real-time safe.
  void set_link_fault(HoldReason reason) noexcept { link_fault_ = reason; }

  /// The sensor source is in error (unreadable frames, device lost). Real-time safe.
  void set_sensor_error(bool error) noexcept { sensor_error_ = error; }

  [[nodiscard]] HoldReason hold_reason() const noexcept { return reason_; }
  [[nodiscard]] std::uint64_t cycles() const noexcept { return cycles_; }
  [[nodiscard]] std::uint64_t misses() const noexcept { return misses_; }
  [[nodiscard]] int consecutive_misses() const noexcept { return consecutive_misses_; }
  [[nodiscard]] std::uint64_t frame_gaps() const noexcept { return frame_gaps_; }
  [[nodiscard]] std::uint64_t stalls() const noexcept { return stalls_; }
  [[nodiscard]] std::uint64_t holds() const noexcept { return holds_; }
  [[nodiscard]] std::int64_t max_wakeup_lateness_ns() const noexcept { return max_lateness_ns_; }
  [[nodiscard]] std::uint64_t late_wakeups() const noexcept { return late_wakeups_; }
  [[nodiscard]] const LatencyHistogram& latency() const noexcept { return latency_; }
  [[nodiscard]] const DeadlineParams& params() const noexcept { return params_; }

  /// Copy the last min(n, history) records, oldest first, into out; returns how many. Not
  /// real-time safe when `out` must grow.
  std::size_t copy_history(std::vector<CycleRecord>& out, std::size_t n) const;

 private:
  DeadlineParams params_;
  std::vector<CycleRecord> ring_;
  std::size_t ring_next_ = 0;
  std::size_t ring_count_ = 0;
  LatencyHistogram latency_;
  std::uint64_t cycles_ = 0, misses_ = 0, frame_gaps_ = 0, stalls_ = 0, holds_ = 0, late_wakeups_ = 0;
  int consecutive_misses_ = 0;
  int good_streak_ = 0;
  std::int64_t last_receipt_ns_ = 0;
  std::int64_t max_lateness_ns_ = 0;
  bool stalled_ = false;
  bool operator_hold_ = false;
  bool tracking_fault_ = false;
  bool sensor_error_ = false;
  HoldReason state_fault_ = HoldReason::kNone;
  HoldReason link_fault_ = HoldReason::kNone;
  bool miss_hold_ = false;
  HoldReason reason_ = HoldReason::kStarting;
};

}  // namespace proxguard
