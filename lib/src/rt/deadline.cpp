#include "proxguard/rt/deadline.hpp"

#include <stdexcept>

namespace proxguard {

const char* hold_reason_name(HoldReason r) noexcept {
  switch (r) {
    case HoldReason::kNone:
      return "none";
    case HoldReason::kStarting:
      return "starting";
    case HoldReason::kSensorStall:
      return "sensor-stall";
    case HoldReason::kDeadlineMisses:
      return "deadline-misses";
    case HoldReason::kLinkDown:
      return "link-down";
    case HoldReason::kTracking:
      return "tracking";
    case HoldReason::kOperator:
      return "operator";
    case HoldReason::kStateImplausible:
      return "state-implausible";
    case HoldReason::kStateStale:
      return "state-stale";
    case HoldReason::kStateJointCount:
      return "state-joint-count";
    case HoldReason::kLinkFlood:
      return "link-flood";
    case HoldReason::kLinkStaleSession:
      return "link-stale-session";
    case HoldReason::kSensorError:
      return "sensor-error";
  }
  return "unknown";
}

DeadlineMonitor::DeadlineMonitor(const DeadlineParams& params) : params_(params) {
  if (params.history < 1) throw std::invalid_argument("DeadlineMonitor: history must be >= 1");
  ring_.resize(static_cast<std::size_t>(params.history));
}

void DeadlineMonitor::on_frame_received(std::int64_t receipt_ns) noexcept {
  // A gap: more than 1.5 frame periods since the previous frame (a dropped or late frame).
  if (last_receipt_ns_ != 0 && receipt_ns - last_receipt_ns_ > params_.frame_period_ns * 3 / 2) ++frame_gaps_;
  last_receipt_ns_ = receipt_ns;
}

void DeadlineMonitor::on_cycle(const CycleRecord& record) noexcept {
  ring_[ring_next_] = record;
  ring_next_ = (ring_next_ + 1) % ring_.size();
  if (ring_count_ < ring_.size()) ++ring_count_;
  ++cycles_;
  if (!record.expect_send) {
    // Held on purpose: no command, so no deadline and no miss. But while the controller holds
    // (for instance because of the misses), every cycle is held: the pipeline's health is then
    // judged by receipt -> controlled within the budget, else a miss hold would never end.
    const bool timely = record.receipt_ns != 0 && record.controlled_ns != 0 &&
                        record.controlled_ns - record.receipt_ns <= params_.budget_ns;
    if (!timely) {
      good_streak_ = 0;
      return;
    }
    ++good_streak_;
    if (miss_hold_ && good_streak_ >= params_.resume_after_good_cycles) {
      miss_hold_ = false;
      consecutive_misses_ = 0;
    }
    return;
  }
  const bool sent = record.sent_ns != 0 && record.receipt_ns != 0;
  const std::int64_t latency_ns = sent ? record.sent_ns - record.receipt_ns : 0;
  if (sent) latency_.add(latency_ns / 1000);
  if (!sent || latency_ns > params_.budget_ns) {
    ++misses_;
    ++consecutive_misses_;
    good_streak_ = 0;
    if (consecutive_misses_ >= params_.hold_after_consecutive_misses) miss_hold_ = true;
  } else {
    consecutive_misses_ = 0;
    ++good_streak_;
    if (miss_hold_ && good_streak_ >= params_.resume_after_good_cycles) miss_hold_ = false;
  }
}

void DeadlineMonitor::on_wakeup(std::int64_t lateness_ns) noexcept {
  if (lateness_ns > max_lateness_ns_) max_lateness_ns_ = lateness_ns;
  if (lateness_ns > params_.frame_period_ns / 10) ++late_wakeups_;
}

HoldReason DeadlineMonitor::on_tick(std::int64_t now_ns, bool link_up) noexcept {
  const auto stall_ns =
      static_cast<std::int64_t>(params_.stall_frames * static_cast<double>(params_.frame_period_ns));
  const bool stalled = last_receipt_ns_ == 0 || now_ns - last_receipt_ns_ > stall_ns;
  if (stalled && !stalled_ && last_receipt_ns_ != 0) ++stalls_;
  if (!stalled && stalled_) good_streak_ = 0;  // after a stall, wait for fresh healthy cycles
  stalled_ = stalled;

  HoldReason next = HoldReason::kNone;
  if (operator_hold_) {
    next = HoldReason::kOperator;
  } else if (!link_up) {
    next = HoldReason::kLinkDown;
  } else if (link_fault_ != HoldReason::kNone) {
    next = link_fault_;
  } else if (state_fault_ != HoldReason::kNone) {
    next = state_fault_;
  } else if (tracking_fault_) {
    next = HoldReason::kTracking;
  } else if (stalled && sensor_error_) {
    next = HoldReason::kSensorError;
  } else if (stalled) {
    next = last_receipt_ns_ == 0 ? HoldReason::kStarting : HoldReason::kSensorStall;
  } else if (miss_hold_) {
    next = HoldReason::kDeadlineMisses;
  }
  if (next != HoldReason::kNone && reason_ == HoldReason::kNone) ++holds_;
  reason_ = next;
  return reason_;
}

std::size_t DeadlineMonitor::copy_history(std::vector<CycleRecord>& out, std::size_t n) const {
  const std::size_t count = n < ring_count_ ? n : ring_count_;
  out.resize(count);
  const std::size_t start = (ring_next_ + ring_.size() - count) % ring_.size();
  for (std::size_t i = 0; i < count; ++i) out[i] = ring_[(start + i) % ring_.size()];
  return count;
}

}  // namespace proxguard
