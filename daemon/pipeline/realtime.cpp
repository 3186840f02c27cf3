#include "pipeline/realtime.hpp"

#include <alloca.h>
#include <pthread.h>
#include <sched.h>
#include <sys/mman.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>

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

}  // namespace proxguard::daemon
