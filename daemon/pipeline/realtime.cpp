#include "pipeline/realtime.hpp"

#include <alloca.h>
#include <pthread.h>
#include <sched.h>
#include <sys/mman.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <fstream>
#include <iterator>
#include <set>
#include <sstream>

namespace proxguard::daemon {

RtResult lock_memory() {
  if (mlockall(MCL_CURRENT | MCL_FUTURE) != 0) {
    const int err = errno;  // mlockall reports through errno, read immediately
    return {false, std::string("mlockall(MCL_CURRENT | MCL_FUTURE) failed: ") + std::strerror(err) +
                       " (needs CAP_IPC_LOCK or LimitMEMLOCK=infinity)"};
  }
  return {};
}

void prefault_stack(std::size_t bytes) {
  // A volatile array the compiler cannot drop; writing one byte per page maps the pages.
  constexpr std::size_t kMax = 1024 * 1024;
  if (bytes > kMax) bytes = kMax;
  volatile unsigned char* stack = static_cast<volatile unsigned char*>(alloca(bytes));
  const auto page = static_cast<std::size_t>(sysconf(_SC_PAGESIZE));
  for (std::size_t i = 0; i < bytes; i += page) stack[i] = 0;
}

RtResult configure_current_thread(const std::string& name, const ThreadConfig& thread) {
  const std::string short_name = name.substr(0, 15);
  (void)pthread_setname_np(pthread_self(), short_name.c_str());
  if (thread.cpu >= 0) {
    if (thread.cpu >= CPU_SETSIZE || thread.cpu >= sysconf(_SC_NPROCESSORS_CONF)) {
      return {false, "realtime." + name + ".cpu = " + std::to_string(thread.cpu) +
                         ": no such CPU on this machine (" + std::to_string(sysconf(_SC_NPROCESSORS_CONF)) +
                         " CPUs)"};
    }
    cpu_set_t set;
    CPU_ZERO(&set);
    CPU_SET(static_cast<unsigned>(thread.cpu), &set);
    // pthread functions return the error number; errno is not set.
    if (const int rc = pthread_setaffinity_np(pthread_self(), sizeof(set), &set); rc != 0) {
      return {false, "realtime." + name + ".cpu = " + std::to_string(thread.cpu) +
                         ": pthread_setaffinity_np failed: " + std::strerror(rc)};
    }
  }
  sched_param param{};
  param.sched_priority = thread.priority;
  const int policy = thread.priority > 0 ? SCHED_FIFO : SCHED_OTHER;
  if (const int rc = pthread_setschedparam(pthread_self(), policy, &param); rc != 0) {
    return {false, "realtime." + name + ".priority = " + std::to_string(thread.priority) +
                       ": pthread_setschedparam(SCHED_FIFO) failed: " + std::strerror(rc) +
                       " (needs CAP_SYS_NICE or LimitRTPRIO)"};
  }
  return {};
}

ThreadReport describe_current_thread(const std::string& name) {
  ThreadReport r;
  r.name = name;
  cpu_set_t set;
  CPU_ZERO(&set);
  if (pthread_getaffinity_np(pthread_self(), sizeof(set), &set) == 0 && CPU_COUNT(&set) == 1) {
    for (int c = 0; c < CPU_SETSIZE; ++c) {
      if (CPU_ISSET(static_cast<unsigned>(c), &set)) {
        r.cpu = c;
        break;
      }
    }
  }
  int policy = SCHED_OTHER;
  sched_param param{};
  if (pthread_getschedparam(pthread_self(), &policy, &param) == 0) {
    r.policy = policy == SCHED_FIFO ? "SCHED_FIFO" : policy == SCHED_RR ? "SCHED_RR" : "SCHED_OTHER";
    r.priority = param.sched_priority;
  }
  return r;
}

namespace {

/// First line of a file, trailing blanks removed; nullopt-like empty flag when unreadable.
bool read_line(const std::filesystem::path& file, std::string& out) {
  std::ifstream in(file);
  if (!in) return false;
  std::getline(in, out);
  while (!out.empty() && (out.back() == ' ' || out.back() == '\n')) out.pop_back();
  return true;
}

/// A kernel CPU list ("0-2,5") as a set; malformed parts are skipped.
std::set<int> parse_cpu_list(const std::string& list) {
  std::set<int> cpus;
  std::stringstream ss(list);
  for (std::string part; std::getline(ss, part, ',');) {
    if (part.empty()) continue;
    const auto dash = part.find('-');
    try {
      const int lo = std::stoi(part.substr(0, dash));
      const int hi = dash == std::string::npos ? lo : std::stoi(part.substr(dash + 1));
      for (int c = lo; c <= hi && c - lo < 4096; ++c) cpus.insert(c);
    } catch (const std::exception&) {
    }
  }
  return cpus;
}

std::string join_cpus(const std::set<int>& cpus) {
  std::string s;
  for (int c : cpus) s += (s.empty() ? "" : ",") + std::to_string(c);
  return s;
}

}  // namespace

std::vector<std::string> kernel_realtime_notes(const RealtimeConfig& rt, const std::filesystem::path& root) {
  std::vector<std::string> notes;
  const std::filesystem::path sys = root / "sys", proc = root / "proc";
  std::string line;
  if (!read_line(sys / "kernel/realtime", line) || line != "1") {
    notes.push_back("the kernel is not PREEMPT_RT (/sys/kernel/realtime " +
                    std::string(line.empty() ? "absent" : "= " + line) +
                    "): wake-ups can be late by milliseconds under load");
  }
  std::set<int> pinned;
  for (const ThreadConfig* t : {&rt.capture, &rt.classify, &rt.control, &rt.link, &rt.monitor}) {
    if (t->cpu >= 0) pinned.insert(t->cpu);
  }
  if (!pinned.empty()) {
    for (const char* what : {"isolated", "nohz_full"}) {
      std::string list;
      (void)read_line(sys / "devices/system/cpu" / what, list);
      const std::set<int> have = parse_cpu_list(list);
      std::set<int> missing;
      std::set_difference(pinned.begin(), pinned.end(), have.begin(), have.end(),
                          std::inserter(missing, missing.begin()));
      if (!missing.empty()) {
        notes.push_back("pinned CPU(s) " + join_cpus(missing) + " not in " +
                        (std::string(what) == "isolated" ? "isolcpus=" : "nohz_full=") +
                        " (/sys/devices/system/cpu/" + what + ": " + (list.empty() ? "none" : list) + ")");
      }
    }
    for (int c : pinned) {
      std::string governor;
      if (read_line(sys / ("devices/system/cpu/cpu" + std::to_string(c)) / "cpufreq/scaling_governor",
                    governor) &&
          governor != "performance") {
        notes.push_back("CPU " + std::to_string(c) + " frequency governor is " + governor +
                        ", not performance");
      }
    }
  }
  std::string runtime, period;
  if (read_line(proc / "sys/kernel/sched_rt_runtime_us", runtime) &&
      read_line(proc / "sys/kernel/sched_rt_period_us", period)) {
    if (runtime == "-1") {
      notes.push_back(
          "RT throttling is off (sched_rt_runtime_us = -1): a runaway real-time thread can stall the "
          "machine");
    } else if (runtime != "950000" || period != "1000000") {
      notes.push_back("RT throttling: real-time threads may run " + runtime + " of every " + period +
                      " us (kernel default 950000 of 1000000)");
    }
  }
  return notes;
}

}  // namespace proxguard::daemon
