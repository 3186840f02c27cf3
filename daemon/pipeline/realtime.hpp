// Real-time set-up of the daemon's threads: memory locking, stack prefaulting, CPU affinity and
// SCHED_FIFO priority, in that order, with the enforce/warn policy of `realtime.policy`.
// None of these functions is real-time safe: call them at start-up only.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "proxguard/config/config.hpp"

namespace proxguard::daemon {

/// Outcome of one set-up step. `ok == false` carries a message naming the step, the value and
/// the OS error text (taken from the pthread return value, not from errno).
struct RtResult {
  bool ok = true;
  std::string message;
};

/// mlockall(MCL_CURRENT | MCL_FUTURE).
RtResult lock_memory();

/// Touch `bytes` of the calling thread's stack so later growth does not page-fault.
void prefault_stack(std::size_t bytes = 256 * 1024);

/// Pin the calling thread to `cpu` (no-op when cpu < 0) and give it SCHED_FIFO `priority`
/// (SCHED_OTHER when priority == 0). `name` names the thread in messages and in /proc.
RtResult configure_current_thread(const std::string& name, const ThreadConfig& thread);

/// What a thread ended up with, for the status client.
struct ThreadReport {
  std::string name;
  int cpu = -1;
  std::string policy;  ///< "SCHED_FIFO" or "SCHED_OTHER"
  int priority = 0;
};

/// The current thread's affinity (first CPU of its mask when it is a single CPU, else -1) and policy.
ThreadReport describe_current_thread(const std::string& name);

/// What the kernel gives the pinned threads, as notes for the start-up log (one line each; empty
/// when it is as docs/operations.md "Real-time tuning" recommends): the kernel is not PREEMPT_RT
/// (/sys/kernel/realtime), pinned CPUs (realtime.*.cpu) are not in isolcpus= or nohz_full=
/// (/sys/devices/system/cpu/isolated, nohz_full), a pinned CPU's frequency governor is not
/// "performance" (cpufreq; skipped when absent, e.g. in a VM), RT throttling is off or not the
/// default 950000 of 1000000 us (/proc/sys/kernel/sched_rt_*). `root` replaces "/" (tests).
/// Reads files; not real-time safe.
std::vector<std::string> kernel_realtime_notes(const RealtimeConfig& rt,
                                               const std::filesystem::path& root = "/");

/// Apply the policy: with kEnforce a failed step throws ConfigError-like RtError (exit non-zero);
/// with kWarn it returns the message so the caller logs it once.
class RtError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

}  // namespace proxguard::daemon
