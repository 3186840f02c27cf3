// The live view's frames from the running pipeline (see view_feed.hpp).
#include "pipeline/view_feed.hpp"

#include <string>

namespace proxguard::daemon {

ctl::Mode status_mode(const PipelineStats& s) noexcept {
  if (!s.running.load()) return ctl::Mode::kStarting;
  if (s.hold_reason.load() != static_cast<int>(HoldReason::kNone)) return ctl::Mode::kHold;
  return s.mode.load() == static_cast<int>(ControllerMode::kCap) ? ctl::Mode::kCap : ctl::Mode::kNormal;
}

bool fill_view_frame(Pipeline& p, Snapshot& scratch, ViewFrame& f) {
  const Config& cfg = p.config();
  if (f.width == 0) {
    set_view_sensor(cfg, f);
    f.source = p.source_name();
    f.task_constraint = cfg.control.task_constraint;
    f.width = cfg.perception.decimate ? cfg.sensor().width / 2 : cfg.sensor().width;
    f.height = cfg.perception.decimate ? cfg.sensor().height / 2 : cfg.sensor().height;
    pose_view_robot(p.robot(), p.robot().home, ProximitySummary{}, f);
  }
  if (p.take_snapshot(scratch, 100)) {
    f.width = scratch.width;
    f.height = scratch.height;
    f.xyz = scratch.xyz;
    f.labels = scratch.labels;
    f.cylinder = scratch.cylinder;
    f.frame = scratch.frame;
    f.have_state = scratch.have_state;
    pose_view_robot(p.robot(), scratch.q, scratch.summary, f);
  }
  const auto& s = p.stats();
  f.time_s = p.uptime_s();
  f.mode = std::string(ctl::mode_name(status_mode(s)));
  f.hold_reason = hold_reason_name(static_cast<HoldReason>(s.hold_reason.load()));
  f.min_distance_m = s.min_distance_m.load();
  const auto last = s.last_latency_us.load();
  f.latency_us = last >= 0 ? static_cast<double>(last) : -1.0;
  f.latency_p99_us = s.latency_count.load() > 0 ? static_cast<double>(s.p99_us.load()) : -1.0;
  f.fps = s.fps.load();
  f.deadline_misses = s.deadline_misses.load();
  f.kshp = s.kshp.load();
  f.sensing_range_m = s.sensing_range_m.load();
  return true;
}

}  // namespace proxguard::daemon
