// Plain-text descriptions of the pipeline's latency per hop and of its deadline misses by cause,
// for the daemon's log lines (shutdown summary, periodic status). Not real-time safe: they
// build strings; call them from the main thread.
#pragma once

#include <string>

#include "pipeline/pipeline.hpp"

namespace proxguard::daemon {

/// "receipt->classified p50 180 us p99 400 us max 900 us, classified->controlled ..., controlled->sent ..."
/// (hops with no sample are left out). Not real-time safe.
std::string describe_hop_latency(const PipelineStats& s);

/// "0", or "3 (not-sent:stale-session 2, late:send 1)": the total and every cause that
/// occurred. Not real-time safe.
std::string describe_misses(const PipelineStats& s);

}  // namespace proxguard::daemon
