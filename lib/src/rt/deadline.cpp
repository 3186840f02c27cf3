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
    case HoldReason::kSsm:
      return "ssm";
  }
  return "unknown";
}

const char* miss_cause_name(MissCause c) noexcept {
  switch (c) {
    case MissCause::kNone:
      return "none";
    case MissCause::kNotSentRingFull:
      return "not-sent:ring-full";
    case MissCause::kNotSentDisconnected:
      return "not-sent:disconnected";
    case MissCause::kNotSentStaleSession:
      return "not-sent:stale-session";
    case MissCause::kNotSentTooOld:
      return "not-sent:too-old";
    case MissCause::kNotSentInvalid:
      return "not-sent:invalid";
    case MissCause::kNotSentNoOutcome:
      return "not-sent:no-outcome";
    case MissCause::kLateClassify:
      return "late:classify";
    case MissCause::kLateControl:
      return "late:control";
    case MissCause::kLateSend:
      return "late:send";
  }
  return "unknown";
}

const char* hop_name(Hop h) noexcept {
  switch (h) {
    case Hop::kClassify:
      return "receipt_classified";
    case Hop::kControl:
      return "classified_controlled";
    case Hop::kSend:
      return "controlled_sent";
  }
  return "unknown";
}

DeadlineMonitor::DeadlineMonitor(const DeadlineParams& params) : params_(params) {
  if (params.history < 1) throw std::invalid_argument("DeadlineMonitor: history must be >= 1");
  if (params.sensors < 1 || params.sensors > kMaxMonitoredSensors)
    throw std::invalid_argument("DeadlineMonitor: sensors must be 1..4");
  if (params.min_sensors < 0 || params.min_sensors > params.sensors)
    throw std::invalid_argument("DeadlineMonitor: min_sensors must be 0..sensors");
  for (int s = 0; s < params.sensors; ++s) {
    const std::int64_t p = params.sensor_period_ns[static_cast<std::size_t>(s)];
    period_ns_[static_cast<std::size_t>(s)] = p > 0 ? p : params.frame_period_ns;
  }
  required_ = params.min_sensors == 0 ? params.sensors : params.min_sensors;
  stalled_mask_ = (1U << static_cast<unsigned>(params.sensors)) - 1U;
  ring_.resize(static_cast<std::size_t>(params.history));
}

void DeadlineMonitor::on_frame_received(std::int64_t receipt_ns, int sensor) noexcept {
  if (sensor < 0 || sensor >= params_.sensors) return;
  const auto s = static_cast<std::size_t>(sensor);
  // A gap: more than 1.5 of the sensor's frame periods since its previous frame (a dropped or
  // late frame).
  std::int64_t& last = last_receipt_ns_[s];
  if (last != 0 && receipt_ns - last > period_ns_[s] * 3 / 2) ++frame_gaps_;
  last = receipt_ns;
}

MissCause DeadlineMonitor::classify_miss(const CycleRecord& r) const noexcept {
  if (r.not_sent != MissCause::kNone) return r.not_sent;
  if (r.sent_ns == 0 || r.receipt_ns == 0) return MissCause::kNotSentNoOutcome;
  if (r.sent_ns - r.receipt_ns <= params_.budget_ns) return MissCause::kNone;
  // Late: name the longest hop (a stage not reached counts from the previous one reached).
  const std::int64_t classified = r.classified_ns != 0 ? r.classified_ns : r.receipt_ns;
  const std::int64_t controlled = r.controlled_ns != 0 ? r.controlled_ns : classified;
  const std::int64_t classify = classified - r.receipt_ns;
  const std::int64_t control = controlled - classified;
  const std::int64_t send = r.sent_ns - controlled;
  if (classify >= control && classify >= send) return MissCause::kLateClassify;
  if (control >= send) return MissCause::kLateControl;
  return MissCause::kLateSend;
}

void DeadlineMonitor::on_cycle(const CycleRecord& in) noexcept {
  CycleRecord record = in;
  record.miss = record.expect_send ? classify_miss(record) : MissCause::kNone;
  ring_[ring_next_] = record;
  ring_next_ = (ring_next_ + 1) % ring_.size();
  if (ring_count_ < ring_.size()) ++ring_count_;
  ++cycles_;
  const auto hop = [this](Hop h, std::int64_t from_ns, std::int64_t to_ns) {
    if (from_ns != 0 && to_ns != 0) hop_latency_[static_cast<std::size_t>(h)].add((to_ns - from_ns) / 1000);
  };
  hop(Hop::kClassify, record.receipt_ns, record.classified_ns);
  hop(Hop::kControl, record.classified_ns, record.controlled_ns);
  if (record.expect_send) hop(Hop::kSend, record.controlled_ns, record.sent_ns);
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
  const bool sent = record.not_sent == MissCause::kNone && record.sent_ns != 0 && record.receipt_ns != 0;
  if (sent) latency_.add((record.sent_ns - record.receipt_ns) / 1000);
  if (record.miss != MissCause::kNone) {
    ++misses_;
    ++misses_by_cause_[static_cast<std::size_t>(record.miss)];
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
  // Per sensor: stalled after stall_frames of its own periods without a frame (or none yet).
  std::uint32_t mask = 0;
  int live = 0, ever = 0;
  for (int i = 0; i < params_.sensors; ++i) {
    const auto s = static_cast<std::size_t>(i);
    const auto stall_ns =
        static_cast<std::int64_t>(params_.stall_frames * static_cast<double>(period_ns_[s]));
    const bool sensor_stalled = last_receipt_ns_[s] == 0 || now_ns - last_receipt_ns_[s] > stall_ns;
    if (sensor_stalled) {
      mask |= 1U << static_cast<unsigned>(i);
    } else {
      ++live;
    }
    if (last_receipt_ns_[s] != 0) ++ever;
  }
  stalled_mask_ = mask;
  live_ = live;
  const bool stalled = live < required_;
  const bool never = ever < required_;
  if (stalled && !stalled_ && !never) ++stalls_;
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
  } else if (stalled && (sensor_errors_ & mask) != 0U) {
    next = HoldReason::kSensorError;
  } else if (stalled) {
    next = never ? HoldReason::kStarting : HoldReason::kSensorStall;
  } else if (miss_hold_) {
    next = HoldReason::kDeadlineMisses;
  } else if (ssm_stop_) {
    next = HoldReason::kSsm;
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

CycleJoiner::CycleJoiner(std::size_t capacity, std::int64_t give_up_ns)
    : pending_(capacity), orphans_(capacity), give_up_ns_(give_up_ns) {
  if (capacity == 0) throw std::invalid_argument("CycleJoiner: capacity must be >= 1");
}

void CycleJoiner::apply(CycleRecord& r, const SendOutcome& o) noexcept {
  if (o.not_sent != MissCause::kNone) {
    r.not_sent = o.not_sent;
  } else {
    r.sent_ns = o.sent_ns;
  }
}

void CycleJoiner::add_outcome(const SendOutcome& o) noexcept {
  for (std::size_t i = 0; i < pending_count_; ++i) {
    CycleRecord& r = pending_[i];
    if (static_cast<std::uint64_t>(r.receipt_ns) == o.source_timestamp_ns && r.sent_ns == 0 &&
        r.not_sent == MissCause::kNone) {
      apply(r, o);
      return;
    }
  }
  if (orphan_count_ == orphans_.size()) {
    erase_front(orphans_, orphan_count_, 1);
    ++orphans_dropped_;
  }
  orphans_[orphan_count_++] = o;
}

void CycleJoiner::take_orphan(CycleRecord& r) noexcept {
  for (std::size_t i = 0; i < orphan_count_; ++i) {
    if (orphans_[i].source_timestamp_ns == static_cast<std::uint64_t>(r.receipt_ns)) {
      apply(r, orphans_[i]);
      for (std::size_t j = i + 1; j < orphan_count_; ++j) orphans_[j - 1] = orphans_[j];
      --orphan_count_;
      return;
    }
  }
}

}  // namespace proxguard
