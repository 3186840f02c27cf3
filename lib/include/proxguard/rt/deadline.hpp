// The 33 ms deadline monitor's logic (the daemon's monitor thread drives it): per-frame stage
// timestamps, deadline misses and consecutive misses, frame gaps and sensor stalls, wake-up
// lateness of periodic threads, a fixed black-box ring of the last N cycles, the latency
// histogram, and the hold escalation with automatic resume. Pure: time comes in as arguments.
// The budget is the paper's ~33 ms frame period (Section 4.1).
// Real-time safety: construction allocates the black-box ring (not real-time safe); the
// per-cycle calls and the accessors are real-time safe (see each function).
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <vector>

#include "proxguard/rt/histogram.hpp"

namespace proxguard {

/// Why a cycle that should have written a command missed its deadline: either the command never
/// reached the socket (the link says why) or it was written after the budget (the hop that took
/// longest is named). Names: miss_cause_name().
enum class MissCause : std::uint8_t {
  kNone = 0,
  kNotSentRingFull,      ///< the control -> link command ring was full (submit failed)
  kNotSentDisconnected,  ///< the link had no connection when it took the command
  kNotSentStaleSession,  ///< computed from a joint state of an earlier PXI session
  kNotSentTooOld,        ///< older than one control cycle when the link took it
  kNotSentInvalid,       ///< wrong joint count for the connected PXI
  kNotSentNoOutcome,     ///< the link never reported the command (its outcome ring overflowed)
  kLateClassify,         ///< written late; receipt -> classified was the longest hop
  kLateControl,          ///< written late; classified -> controlled was the longest hop
  kLateSend,             ///< written late; controlled -> written was the longest hop
};
inline constexpr int kMissCauseCount = 10;
/// "not-sent:ring-full", "late:send", ... ("none" for kNone). Real-time safe.
const char* miss_cause_name(MissCause c) noexcept;

/// The hops of one cycle: receipt -> classified -> controlled -> written to the socket.
enum class Hop : std::uint8_t { kClassify = 0, kControl, kSend };
inline constexpr int kHopCount = 3;
/// "receipt_classified", "classified_controlled", "controlled_sent". Real-time safe.
const char* hop_name(Hop h) noexcept;

/// One frame's journey; host times are CLOCK_MONOTONIC nanoseconds, 0 = stage not reached.
struct CycleRecord {
  std::uint64_t frame = 0;             ///< host sequence number of the frame
  std::uint64_t device_timestamp = 0;  ///< the sensor's own timestamp
  std::int64_t receipt_ns = 0;         ///< capture thread got the frame
  std::int64_t classified_ns = 0;      ///< classify thread finished
  std::int64_t controlled_ns = 0;      ///< control thread produced the command
  std::int64_t sent_ns = 0;            ///< link thread wrote the command to the socket
  bool expect_send = true;             ///< false: held on purpose (no command), not a miss
  /// Set when the command is known not to have been written (by the control thread when submit
  /// failed, by CycleJoiner from the link's outcome); kNone otherwise.
  MissCause not_sent = MissCause::kNone;
  /// Filled by DeadlineMonitor::on_cycle for the black box: kNone, or why this cycle missed.
  MissCause miss = MissCause::kNone;
  std::uint8_t mode = 0;    ///< controller mode (ControllerMode value)
  std::uint8_t status = 0;  ///< controller status code
  std::int32_t obstacle_points = 0;
  float min_distance_m = 0.0F;
  std::uint8_t sensor = 0;  ///< the sensor whose frame started the cycle (0-based)
  std::uint8_t fused = 1;   ///< sensors whose summaries the cycle fused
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
  kSsm,               ///< protective stop of the speed-and-separation supervisor (control/ssm.hpp)
};
/// Number of HoldReason values (they are 0 .. kNumHoldReasons - 1).
inline constexpr int kNumHoldReasons = static_cast<int>(HoldReason::kSsm) + 1;
/// Name of a hold reason ("none", "link-down", "state-stale", ...). Real-time safe.
const char* hold_reason_name(HoldReason r) noexcept;

/// Most sensors one monitor watches (Config's kMaxSensors).
inline constexpr int kMaxMonitoredSensors = 4;

struct DeadlineParams {
  std::int64_t budget_ns = 33'000'000;        ///< receipt -> sent
  std::int64_t frame_period_ns = 33'333'333;  ///< of sensor 0 (and of every sensor without its own)
  int sensors = 1;                            ///< sensors watched, 1..kMaxMonitoredSensors
  /// Frame period of each sensor (0: frame_period_ns).
  std::array<std::int64_t, kMaxMonitoredSensors> sensor_period_ns{};
  /// Sensors that must deliver for the pipeline to run (0: all of them).
  int min_sensors = 0;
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

  /// A frame of `sensor` (0-based) arrived at its capture thread at `receipt_ns` (used for gap
  /// and stall detection even when the frame is later dropped). Out-of-range sensors are
  /// ignored. Real-time safe.
  void on_frame_received(std::int64_t receipt_ns, int sensor = 0) noexcept;

  /// Periodic evaluation: stall detection, link state, hold escalation and resume. Returns the
  /// current hold reason; when several apply, the first of: operator, link-down, the link
  /// fault, the state fault, tracking, sensor-error (while frames do not flow), starting /
  /// sensor-stall, deadline-misses. A sensor stalls when it delivered nothing for stall_frames
  /// of its own periods; frames "do not flow" when fewer than the required sensors
  /// (min_sensors, 0 = all) are delivering; "starting" while fewer than that have ever
  /// delivered. Real-time safe.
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
  void set_sensor_error(bool error) noexcept { sensor_errors_ = error ? ~std::uint32_t{0} : 0U; }
  /// Per sensor (bit s): its source is in error. The hold reason is sensor-error when a sensor
  /// in error is among the stalled ones of the same tick. Real-time safe.
  void set_sensor_errors(std::uint32_t mask) noexcept { sensor_errors_ = mask; }
  /// The speed-and-separation supervisor's protective stop (reason ssm, below every fault).
  void set_ssm_stop(bool stop) noexcept { ssm_stop_ = stop; }

  [[nodiscard]] HoldReason hold_reason() const noexcept { return reason_; }
  [[nodiscard]] std::uint64_t cycles() const noexcept { return cycles_; }
  [[nodiscard]] std::uint64_t misses() const noexcept { return misses_; }
  [[nodiscard]] int consecutive_misses() const noexcept { return consecutive_misses_; }
  [[nodiscard]] std::uint64_t frame_gaps() const noexcept { return frame_gaps_; }
  [[nodiscard]] std::uint64_t stalls() const noexcept { return stalls_; }
  /// Bit s set: sensor s is stalled (as of the last on_tick). Real-time safe.
  [[nodiscard]] std::uint32_t stalled_sensors() const noexcept { return stalled_mask_; }
  /// Sensors delivering (not stalled) as of the last on_tick. Real-time safe.
  [[nodiscard]] int live_sensors() const noexcept { return live_; }
  /// The number of sensors that must deliver (min_sensors resolved). Real-time safe.
  [[nodiscard]] int required_sensors() const noexcept { return required_; }
  [[nodiscard]] std::uint64_t holds() const noexcept { return holds_; }
  [[nodiscard]] std::int64_t max_wakeup_lateness_ns() const noexcept { return max_lateness_ns_; }
  [[nodiscard]] std::uint64_t late_wakeups() const noexcept { return late_wakeups_; }
  [[nodiscard]] const LatencyHistogram& latency() const noexcept { return latency_; }
  /// Per-hop latency (every cycle that reached both ends of the hop, held ones included).
  [[nodiscard]] const LatencyHistogram& hop_latency(Hop h) const noexcept {
    return hop_latency_[static_cast<std::size_t>(h)];
  }
  /// Misses of one cause; the sum over all causes equals misses(). Real-time safe.
  [[nodiscard]] std::uint64_t misses_by_cause(MissCause c) const noexcept {
    return misses_by_cause_[static_cast<std::size_t>(c)];
  }
  /// The cause of a cycle that expected a send, as on_cycle classifies it (kNone: on time).
  /// Real-time safe.
  [[nodiscard]] MissCause classify_miss(const CycleRecord& record) const noexcept;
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
  std::array<LatencyHistogram, kHopCount> hop_latency_{};
  std::array<std::uint64_t, kMissCauseCount> misses_by_cause_{};
  std::uint64_t cycles_ = 0, misses_ = 0, frame_gaps_ = 0, stalls_ = 0, holds_ = 0, late_wakeups_ = 0;
  int consecutive_misses_ = 0;
  int good_streak_ = 0;
  std::array<std::int64_t, kMaxMonitoredSensors> last_receipt_ns_{};
  std::array<std::int64_t, kMaxMonitoredSensors> period_ns_{};
  std::uint32_t stalled_mask_ = 0;
  int live_ = 0;
  int required_ = 1;
  std::int64_t max_lateness_ns_ = 0;
  bool stalled_ = false;
  bool operator_hold_ = false;
  bool tracking_fault_ = false;
  std::uint32_t sensor_errors_ = 0;
  bool ssm_stop_ = false;
  HoldReason state_fault_ = HoldReason::kNone;
  HoldReason link_fault_ = HoldReason::kNone;
  bool miss_hold_ = false;
  HoldReason reason_ = HoldReason::kStarting;
};

/// What the link did with one command: written at sent_ns, or not written (not_sent says why).
struct SendOutcome {
  std::uint64_t source_timestamp_ns = 0;  ///< CycleRecord::receipt_ns of the command's frame
  std::int64_t sent_ns = 0;               ///< 0 when not written
  MissCause not_sent = MissCause::kNone;
};

/// Joins the control thread's cycle records with the link's send outcomes, which arrive on
/// another ring in either order: an outcome can come before its record (the link thread may
/// preempt the control thread between submit and the record push). Records complete in
/// arrival order once their outcome is known, or as kNotSentNoOutcome once older than
/// give_up_ns. Outcomes without a record are kept (bounded) until their record comes.
/// Construction allocates; everything else is real-time safe (fixed arrays, linear scans).
class CycleJoiner {
 public:
  CycleJoiner(std::size_t capacity, std::int64_t give_up_ns);

  /// A record of a cycle that expects a send. When the pending table is full the oldest record
  /// completes first (as not reported). Real-time safe.
  template <typename Complete>
  void add_record(const CycleRecord& record, Complete&& complete) {
    if (pending_count_ == pending_.size()) {
      CycleRecord oldest = pending_[0];
      if (oldest.sent_ns == 0 && oldest.not_sent == MissCause::kNone)
        oldest.not_sent = MissCause::kNotSentNoOutcome;
      complete(oldest);
      erase_front(pending_, pending_count_, 1);
    }
    CycleRecord r = record;
    take_orphan(r);
    pending_[pending_count_++] = r;
  }

  /// An outcome from the link: completes the matching pending record's fields, or is kept
  /// until its record arrives (the oldest kept one is dropped when full). Real-time safe.
  void add_outcome(const SendOutcome& outcome) noexcept;

  /// Completes, in order, every leading record whose outcome is known or that is older than
  /// give_up_ns at now_ns; forgets kept outcomes older than that. Real-time safe.
  template <typename Complete>
  void flush(std::int64_t now_ns, Complete&& complete) {
    std::size_t done = 0;
    while (done < pending_count_) {
      CycleRecord& r = pending_[done];
      const bool known = r.sent_ns != 0 || r.not_sent != MissCause::kNone;
      if (!known && now_ns - r.receipt_ns <= give_up_ns_) break;
      if (!known) r.not_sent = MissCause::kNotSentNoOutcome;
      complete(r);
      ++done;
    }
    erase_front(pending_, pending_count_, done);
    std::size_t keep = 0;
    for (std::size_t i = 0; i < orphan_count_; ++i) {
      if (now_ns - static_cast<std::int64_t>(orphans_[i].source_timestamp_ns) <= give_up_ns_)
        orphans_[keep++] = orphans_[i];
    }
    orphan_count_ = keep;
  }

  [[nodiscard]] std::size_t pending() const noexcept { return pending_count_; }
  [[nodiscard]] std::size_t orphans() const noexcept { return orphan_count_; }
  /// Outcomes dropped because the orphan table was full (their records then complete as
  /// kNotSentNoOutcome). Real-time safe.
  [[nodiscard]] std::uint64_t orphans_dropped() const noexcept { return orphans_dropped_; }

 private:
  static void apply(CycleRecord& r, const SendOutcome& o) noexcept;
  void take_orphan(CycleRecord& r) noexcept;
  template <typename T>
  static void erase_front(std::vector<T>& v, std::size_t& count, std::size_t n) noexcept {
    if (n == 0) return;
    for (std::size_t i = n; i < count; ++i) v[i - n] = v[i];
    count -= n;
  }

  std::vector<CycleRecord> pending_;
  std::size_t pending_count_ = 0;
  std::vector<SendOutcome> orphans_;
  std::size_t orphan_count_ = 0;
  std::uint64_t orphans_dropped_ = 0;
  std::int64_t give_up_ns_;
};

}  // namespace proxguard
