// A futex doorbell: how a consumer thread sleeps until its SPSC ring has input, with a timeout.
// ring() is wait-free and allocation-free (one atomic increment and, only when someone sleeps,
// one FUTEX_WAKE syscall that never blocks); wait() blocks in FUTEX_WAIT until rung or timed out.
// Any number of ringers (one per ring it guards) and one waiter.
#pragma once

#include <linux/futex.h>
#include <sys/syscall.h>
#include <unistd.h>

#include <atomic>
#include <cstdint>
#include <ctime>

namespace proxguard::daemon {

class Doorbell {
 public:
  /// Producer: call after try_push succeeded. Real-time safe.
  void ring() noexcept {
    // release: the pushed item is visible before the waiter sees the new count.
    count_.fetch_add(1, std::memory_order_release);
    if (sleeping_.load(std::memory_order_seq_cst)) {
      syscall(SYS_futex, reinterpret_cast<std::uint32_t*>(&count_), FUTEX_WAKE_PRIVATE, 1, nullptr, nullptr,
              0);
    }
  }

  /// Consumer: the value to pass to wait() (read before checking the ring).
  [[nodiscard]] std::uint32_t token() const noexcept { return count_.load(std::memory_order_acquire); }

  /// Consumer: sleep until ring() moved the count past `token` or `timeout_ns` elapsed.
  /// Returns false on timeout. Blocks (that is its purpose); never allocates.
  bool wait(std::uint32_t token, std::int64_t timeout_ns) noexcept {
    if (count_.load(std::memory_order_acquire) != token) return true;
    sleeping_.store(true, std::memory_order_seq_cst);
    timespec ts{static_cast<time_t>(timeout_ns / 1'000'000'000),
                static_cast<long>(timeout_ns % 1'000'000'000)};
    // FUTEX_WAIT returns at once when the count already differs from token (no lost wake-up).
    syscall(SYS_futex, reinterpret_cast<std::uint32_t*>(&count_), FUTEX_WAIT_PRIVATE, token, &ts, nullptr, 0);
    sleeping_.store(false, std::memory_order_relaxed);
    return count_.load(std::memory_order_acquire) != token;
  }

 private:
  static_assert(sizeof(std::atomic<std::uint32_t>) == sizeof(std::uint32_t));
  alignas(64) std::atomic<std::uint32_t> count_{0};
  std::atomic<bool> sleeping_{false};
};

}  // namespace proxguard::daemon
