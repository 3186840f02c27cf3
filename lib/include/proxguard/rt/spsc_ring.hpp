// SpscRing: a bounded, wait-free ring buffer for exactly ONE producer thread and ONE consumer
// thread, the hand-over between the daemon's real-time threads. Using it from two producers or
// two consumers at once is a data race.
// Real-time safety: the constructor is the only allocation (one aligned block of raw slots;
// not real-time safe); try_push, try_emplace and try_pop are wait-free and real-time safe (no
// loop, no lock, no system call; noexcept whenever T's copy/move and destructor are).
// Ownership: the ring owns the queued elements and destroys what is left in its destructor.
// Large frames travel as pool indices (frame-pool pattern); the release/acquire pair on the
// counters also publishes data written before the push.
// Design (cached counters, cache-line layout) and the frame-pool pattern: docs/realtime-rings.md.
#pragma once

#include <atomic>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <new>
#include <stdexcept>
#include <string>
#include <type_traits>
#include <utility>

namespace proxguard {

/// Cache-line size used for padding (64 bytes on the x86-64 and ARMv8 targets of proxguard;
/// std::hardware_destructive_interference_size is avoided because GCC warns it is ABI-unstable).
inline constexpr std::size_t kCacheLineBytes = 64;

template <typename T>
class SpscRing {
 public:
  using value_type = T;

  /// Creates a ring of `capacity` slots. Throws std::invalid_argument unless capacity is a power
  /// of two >= 1 and <= 2^31. Allocates; not real-time safe (call at start-up).
  explicit SpscRing(std::size_t capacity) : capacity_(checked_capacity(capacity)), mask_(capacity_ - 1) {
    slots_ = static_cast<Slot*>(::operator new (allocation_bytes(), std::align_val_t{kSlotAlign}));
  }

  ~SpscRing() {
    // Destroy whatever is still queued. Single-threaded by contract (no concurrent user).
    const std::uint64_t head = head_.value.load(std::memory_order_relaxed);  // no concurrency left
    for (std::uint64_t t = tail_.value.load(std::memory_order_relaxed); t != head; ++t) {
      slot_ptr(t)->~T();
    }
    // Unsized form: clang 14 declares sized deallocation only with -fsized-deallocation, so the
    // sized call does not compile in the clang sanitizer builds (build/asan, build/tsan).
    ::operator delete (slots_, std::align_val_t{kSlotAlign});
  }

  SpscRing(const SpscRing&) = delete;
  SpscRing& operator=(const SpscRing&) = delete;
  SpscRing(SpscRing&&) = delete;
  SpscRing& operator=(SpscRing&&) = delete;

  /// Producer only. Copies `value` into the ring; false (and no effect) when full. Wait-free,
  /// real-time safe.
  [[nodiscard]] bool try_push(const T& value) noexcept(std::is_nothrow_copy_constructible_v<T>) {
    return try_emplace(value);
  }

  /// Producer only. Moves `value` into the ring; false (value untouched) when full. Wait-free.
  [[nodiscard]] bool try_push(T&& value) noexcept(std::is_nothrow_move_constructible_v<T>) {
    return try_emplace(std::move(value));
  }

  /// Producer only. Constructs an element in place from `args`; false when full. Wait-free.
  template <typename... Args>
  [[nodiscard]] bool try_emplace(Args&&... args) noexcept(std::is_nothrow_constructible_v<T, Args&&...>) {
    // relaxed: head_ is written only by this (producer) thread, so we read our own last value.
    const std::uint64_t head = head_.value.load(std::memory_order_relaxed);
    if (head - producer_cache_.tail >= capacity_) {
      // acquire: pairs with the consumer's release store of tail_, so the consumer's destruction
      // of the slot we are about to reuse happens-before our construction into it.
      producer_cache_.tail = tail_.value.load(std::memory_order_acquire);
      if (head - producer_cache_.tail >= capacity_) return false;
    }
    ::new (static_cast<void*>(slot_ptr(head))) T(std::forward<Args>(args)...);
    // release: publishes the constructed element (and anything written before the push, e.g. a
    // pool frame) to the consumer's acquire load of head_.
    head_.value.store(head + 1, std::memory_order_release);
    return true;
  }

  /// Consumer only. Moves the oldest element into `out` and destroys the slot; false (out
  /// untouched) when empty. Wait-free, real-time safe.
  [[nodiscard]] bool try_pop(T& out) noexcept(
      std::is_nothrow_move_assignable_v<T>&& std::is_nothrow_destructible_v<T>) {
    // relaxed: tail_ is written only by this (consumer) thread.
    const std::uint64_t tail = tail_.value.load(std::memory_order_relaxed);
    if (tail == consumer_cache_.head) {
      // acquire: pairs with the producer's release store of head_, making the element's
      // construction visible before we read it.
      consumer_cache_.head = head_.value.load(std::memory_order_acquire);
      if (tail == consumer_cache_.head) return false;
    }
    T* slot = slot_ptr(tail);
    out = std::move(*slot);
    slot->~T();
    // release: our reads and the destruction of the slot happen-before the producer reuses it.
    tail_.value.store(tail + 1, std::memory_order_release);
    return true;
  }

  /// Number of slots (a power of two). Any thread.
  [[nodiscard]] std::size_t capacity() const noexcept { return capacity_; }

  /// Approximate number of queued elements (exact when called by either side with the other
  /// side idle). Any thread; real-time safe.
  [[nodiscard]] std::size_t size_approx() const noexcept {
    // acquire (tail first): keeps the head load after the tail load, so head >= tail holds.
    // acquire (head): only a monitoring read; acquire is free on x86 and keeps it simple.
    const std::uint64_t tail = tail_.value.load(std::memory_order_acquire);
    const std::uint64_t head = head_.value.load(std::memory_order_acquire);
    return head >= tail ? static_cast<std::size_t>(head - tail) : 0;
  }

  [[nodiscard]] bool empty_approx() const noexcept { return size_approx() == 0; }

 private:
  static constexpr std::size_t kSlotAlign = alignof(T) > kCacheLineBytes ? alignof(T) : kCacheLineBytes;

  struct Slot {
    alignas(T) unsigned char bytes[sizeof(T)];
  };

  struct alignas(kCacheLineBytes) PaddedCounter {
    std::atomic<std::uint64_t> value{0};
  };
  struct alignas(kCacheLineBytes) ProducerCache {
    std::uint64_t tail = 0;  ///< producer's last view of tail_
  };
  struct alignas(kCacheLineBytes) ConsumerCache {
    std::uint64_t head = 0;  ///< consumer's last view of head_
  };

  static std::size_t checked_capacity(std::size_t capacity) {
    if (capacity == 0 || (capacity & (capacity - 1)) != 0 || capacity > (std::size_t{1} << 31)) {
      throw std::invalid_argument("SpscRing capacity " + std::to_string(capacity) +
                                  ": must be a power of two between 1 and 2^31");
    }
    return capacity;
  }

  // Rounded up to whole cache lines so the last slot shares no line with another allocation.
  [[nodiscard]] std::size_t allocation_bytes() const noexcept {
    const std::size_t bytes = capacity_ * sizeof(Slot);
    return (bytes + kSlotAlign - 1) / kSlotAlign * kSlotAlign;
  }

  T* slot_ptr(std::uint64_t counter) noexcept {
    return std::launder(reinterpret_cast<T*>(slots_[counter & mask_].bytes));
  }

  // Read-only after construction (shared by both sides, never written again).
  alignas(kCacheLineBytes) const std::size_t capacity_;
  const std::uint64_t mask_;
  Slot* slots_ = nullptr;

  PaddedCounter head_;            ///< written by the producer
  ProducerCache producer_cache_;  ///< producer-private
  PaddedCounter tail_;            ///< written by the consumer
  ConsumerCache consumer_cache_;  ///< consumer-private
};

}  // namespace proxguard
