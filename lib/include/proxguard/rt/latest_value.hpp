// LatestValue<T>: a single-writer, multi-reader "latest value" channel (a seqlock), used for
// the measured joint state (the link thread writes, the classify and control threads read).
// ONE writer thread (two concurrent writers are a data race); any number of readers. Every
// snapshot a reader returns is exactly one written value, never a mix of two writes.
// Real-time safety: every member is real-time safe (no allocation, no system call, no
// exception). write() and try_read() are wait-free; read() retries a bounded number of times.
// T must be trivially copyable; the channel holds its own copy of the value.
// Protocol and memory orders: docs/realtime-rings.md, "LatestValue<T>".
#pragma once

#include <array>
#include <atomic>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <type_traits>

namespace proxguard {

template <typename T>
class LatestValue {
  static_assert(std::is_trivially_copyable_v<T>, "LatestValue<T> needs a trivially copyable T");
  static_assert(std::is_default_constructible_v<T>, "LatestValue<T> needs a default-constructible T");

 public:
  /// Starts with `initial` (sequence 0: "never written"). Real-time safe.
  explicit LatestValue(const T& initial = T{}) noexcept { store_words(initial); }

  LatestValue(const LatestValue&) = delete;
  LatestValue& operator=(const LatestValue&) = delete;

  /// Writer only. Publishes `value`. Wait-free, real-time safe.
  void write(const T& value) noexcept {
    // relaxed: seq_ is written only by this thread.
    const std::uint64_t s = seq_.load(std::memory_order_relaxed);
    // relaxed: the odd value must become visible before any payload word; that order is given
    // by the release stores of the words below (a reader acquiring a new word also sees s+1).
    seq_.store(s + 1, std::memory_order_relaxed);
    store_words(value);
    // release: the payload stores happen-before a reader's acquire load that sees s+2.
    seq_.store(s + 2, std::memory_order_release);
  }

  /// Any thread. One attempt: copies a consistent snapshot into `out` and returns true, or
  /// returns false (out unspecified) when a write overlapped. Wait-free, real-time safe.
  /// `version`, when non-null, receives the number of completed writes of that snapshot
  /// (0 = still the initial value), so a reader can tell a fresh value from one it already saw.
  [[nodiscard]] bool try_read(T& out, std::uint64_t* version = nullptr) const noexcept {
    // acquire: pairs with the writer's final release store, so the words of that write are
    // visible to the loads below.
    const std::uint64_t s1 = seq_.load(std::memory_order_acquire);
    if ((s1 & 1U) != 0) return false;
    std::array<std::uint64_t, kWords> buf;
    for (std::size_t i = 0; i < kWords; ++i) {
      // acquire: (a) the seq_ re-read below cannot move above these loads; (b) if a load sees a
      // word of a newer write, it synchronises with that word's release store, so the writer's
      // earlier odd store of seq_ is visible to the re-read and the snapshot is rejected.
      buf[i] = words_[i].load(std::memory_order_acquire);
    }
    // relaxed: ordered after the word loads by their acquire semantics (see above).
    const std::uint64_t s2 = seq_.load(std::memory_order_relaxed);
    if (s1 != s2) return false;
    std::memcpy(static_cast<void*>(&out), buf.data(), sizeof(T));
    if (version != nullptr) *version = s1 / 2;
    return true;
  }

  /// Any thread. Retries try_read up to `max_attempts` times; false only when a writer kept
  /// overlapping every attempt (the writer then writes continuously). Real-time safe (bounded).
  [[nodiscard]] bool read(T& out, std::uint64_t* version = nullptr, int max_attempts = 1024) const noexcept {
    for (int i = 0; i < max_attempts; ++i) {
      if (try_read(out, version)) return true;
    }
    return false;
  }

  /// Number of completed writes (any thread; acquire so a later try_read sees at least it).
  [[nodiscard]] std::uint64_t version() const noexcept { return seq_.load(std::memory_order_acquire) / 2; }

 private:
  static constexpr std::size_t kWords = (sizeof(T) + sizeof(std::uint64_t) - 1) / sizeof(std::uint64_t);

  void store_words(const T& value) noexcept {
    std::array<std::uint64_t, kWords> buf{};
    std::memcpy(buf.data(), &value, sizeof(T));
    for (std::size_t i = 0; i < kWords; ++i) {
      // release: orders the preceding odd seq_ store before this word (see write()).
      words_[i].store(buf[i], std::memory_order_release);
    }
  }

  alignas(64) std::atomic<std::uint64_t> seq_{0};
  alignas(64) std::array<std::atomic<std::uint64_t>, kWords> words_{};
};

}  // namespace proxguard
