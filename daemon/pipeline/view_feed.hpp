// The live view's frames from the running pipeline (docs/view.md): what the view-feed thread
// reads. Only the snapshot path (Pipeline::take_snapshot) and the published stats atomics.
#pragma once

#include "ops/view_frame.hpp"
#include "pipeline/pipeline.hpp"
#include "proxguard/core/mode.hpp"

namespace proxguard::daemon {

/// The mode `proxguardctl status` shows: starting until the first command, hold while any hold
/// reason is set, else the controller's cap or normal. Any thread (atomics).
[[nodiscard]] ctl::Mode status_mode(const PipelineStats& stats) noexcept;

/// Fill `frame` for the view: the next snapshot of the classify thread into `scratch` (waits up
/// to 100 ms; without one the previous cloud stays), the cylinders posed at its joint state with
/// its forces, and the status (mode, hold reason, distance, latency, rate, Kshp, SR) from the
/// stats. The first call also sets the sensor pose and field of view. Always returns true. Not
/// real-time safe (the view-feed thread); one caller per `scratch` and `frame`.
bool fill_view_frame(Pipeline& pipeline, Snapshot& scratch, ViewFrame& frame);

}  // namespace proxguard::daemon
