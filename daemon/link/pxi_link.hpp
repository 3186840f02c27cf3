// PxiLink: the daemon's TCP client to the NI PXI (protocol docs/pxi-protocol.md): hello
// handshake, heartbeats, commands out, joint states in, reconnection with exponential back-off.
// Threads: run() is the link thread (a Boost.Asio io_context until stop()). ONE producer thread
// (the control thread) calls submit()/request_hold() (lock-free SpscRing + eventfd wake-up); any
// thread reads the measured joint state (a LatestValue seqlock) and the counters (atomics).
// Real-time safety: once connected, the link thread makes no heap allocation
// (tests/integration/pxi_link_alloc_test.cpp); connecting, failures and logging may allocate.
// Stale commands are never replayed: a command names the session id and joint-state sequence
// it was computed from, and the link drops commands of another session, older than
// Options::command_max_age_s, or queued at a disconnect (every drop counted by reason).
// Behaviour table and usage: docs/pxi-link.md.
#pragma once

#include <array>
#include <atomic>
#include <chrono>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>

#include "proxguard/config/config.hpp"
#include "proxguard/core/types.hpp"
#include "proxguard/protocol/pxi_protocol.hpp"
#include "proxguard/rt/deadline.hpp"
#include "proxguard/rt/latest_history.hpp"
#include "proxguard/rt/latest_value.hpp"
#include "proxguard/rt/spsc_ring.hpp"

namespace proxguard {

/// The measured state as published by the link (trivially copyable: travels in a LatestValue).
struct MeasuredJointState {
  std::uint32_t session_id = 0;  ///< PXI session it belongs to (0 = none received yet)
  std::uint32_t sequence = 0;    ///< sequence of the PXI joint-state frame -> PxiLinkCommand::state_sequence
  std::uint64_t pxi_timestamp_ns = 0;       ///< PXI clock at measurement
  std::uint64_t received_ns = 0;            ///< PxiLink::now_ns() when the link decoded it
  std::uint32_t last_command_sequence = 0;  ///< sequence of the last command the PXI applied
  std::uint16_t status = 0;                 ///< pxi_status bits
  std::int32_t joint_count = 0;
  std::array<double, kMaxJoints> position_rad{};
  std::array<double, kMaxJoints> velocity_rad_s{};
};

enum class PxiLinkRequest : std::uint8_t { kCommand, kHold };

/// One request from the control thread.
struct PxiLinkCommand {
  PxiLinkRequest kind = PxiLinkRequest::kCommand;
  PxiMode mode = PxiMode::kTrack;                        ///< kCommand: track or hold mode
  PxiHoldReason hold_reason = PxiHoldReason::kOperator;  ///< kHold
  std::int32_t joint_count = 0;
  std::uint32_t session_id = 0;      ///< MeasuredJointState::session_id the command was computed from
  std::uint32_t state_sequence = 0;  ///< MeasuredJointState::sequence the command was computed from
  double segment_duration_s = 0.0;
  std::uint64_t created_ns = 0;           ///< PxiLink::now_ns() when the controller made it
  std::uint64_t source_timestamp_ns = 0;  ///< host receipt time of the sensor frame behind it
  std::array<double, kMaxJoints> position_rad{};
  std::array<double, kMaxJoints> velocity_rad_s{};
};

/// What became of one command (PxiLink::pop_sent), for the deadline monitor: host receipt of the
/// sensor frame (source_timestamp_ns) -> command written (sent_ns), all PxiLink::now_ns(); or, for
/// a command the link dropped, sent_ns = 0 and not_sent = why.
struct PxiSentRecord {
  std::uint32_t command_sequence = 0;  ///< header sequence of the command frame
  std::uint32_t state_sequence = 0;    ///< PXI joint state it was computed from
  std::uint64_t created_ns = 0;
  std::uint64_t source_timestamp_ns = 0;
  std::uint64_t sent_ns = 0;
  MissCause not_sent = MissCause::kNone;  ///< kNone: written at sent_ns
};

/// Plain copy of the counters (PxiLink::counters()).
struct PxiLinkCounters {
  bool connected = false;
  std::uint32_t session_id = 0;             ///< current PXI session, 0 when down
  std::uint32_t peer_software_version = 0;  ///< from the PXI hello
  std::uint64_t connects = 0;               ///< completed handshakes
  std::uint64_t reconnects = 0;             ///< completed handshakes after the first
  std::uint64_t disconnects = 0;            ///< established connections lost
  std::uint64_t connect_failures = 0;       ///< TCP connect refused / timed out
  std::uint64_t handshake_failures = 0;     ///< no/invalid hello, wrong joint count or role
  std::uint64_t heartbeat_timeouts = 0;     ///< PXI silent for heartbeat_timeout_s
  std::uint64_t rtt_timeouts = 0;           ///< heartbeat round trip > heartbeat_timeout_s (delayed PXI)
  std::uint64_t last_rtt_ns = 0;            ///< last heartbeat round trip
  std::uint64_t max_rtt_ns = 0;             ///< largest heartbeat round trip
  std::uint64_t io_errors = 0;              ///< read/write errors, EOF, send buffer overflow
  std::uint64_t frames_rx = 0;
  std::uint64_t frames_tx = 0;
  std::uint64_t states_rx = 0;
  std::uint64_t states_wrong_session = 0;
  std::uint64_t states_wrong_joint_count = 0;  ///< published (the control thread holds on them)
  std::uint64_t states_replayed = 0;           ///< sequence or PXI timestamp not after the previous state's
  std::uint64_t flood_pauses = 0;   ///< reads deferred: more than the frame budget per 10 ms window
  bool flooded = false;             ///< over the budget for 100 ms or more, within the last 0.5 s
  std::uint64_t sequence_gaps = 0;  ///< received sequence != previous + 1
  std::uint64_t commands_submitted = 0;
  std::uint64_t commands_sent = 0;
  std::uint64_t commands_dropped_ring_full = 0;
  std::uint64_t commands_dropped_disconnected = 0;
  std::uint64_t commands_dropped_stale_session = 0;
  std::uint64_t commands_dropped_too_old = 0;
  std::uint64_t commands_dropped_invalid = 0;  ///< wrong joint count
  std::uint64_t holds_sent = 0;
  std::uint32_t last_command_sequence = 0;  ///< header sequence of the last command sent
  std::uint64_t sent_records_dropped = 0;   ///< PxiSentRecord ring full (nobody pops it)
  std::array<std::uint64_t, kPxiDecodeStatusCount> decode_errors{};  ///< indexed by PxiDecodeStatus
  std::string
      last_peer;  ///< "address:port" of the last connected peer (always the configured one), empty if none
};

class PxiLink {
 public:
  struct Options {
    double command_max_age_s = 1.0 / 30.0;   ///< drop commands older than one control cycle
    std::size_t command_ring_capacity = 16;  ///< power of two
    std::size_t sent_ring_capacity = 64;     ///< power of two (PxiSentRecord ring)
  };

  /// Validates the peer address (throws ConfigError naming link.pxi.host) and preallocates
  /// everything. Not real-time safe. num_joints must be 1..kMaxJoints.
  PxiLink(const LinkConfig& config, int num_joints, Options options);
  PxiLink(const LinkConfig& config, int num_joints);
  ~PxiLink();
  PxiLink(const PxiLink&) = delete;
  PxiLink& operator=(const PxiLink&) = delete;

  /// The link thread's body: connects, reconnects, serves until stop(). Call once, from one thread.
  void run();
  /// Any thread: sends a hold (shutdown) if connected, then makes run() return (within ~0.2 s).
  /// Not real-time safe (posts to the io_context).
  void stop();

  /// Control thread only (single producer). Queues a command for sending; false when the ring is
  /// full (counted). Real-time safe: lock-free push plus one non-blocking eventfd write.
  bool submit(const PxiLinkCommand& command) noexcept;
  /// Control thread only (same producer as submit). Queues a hold message. Real-time safe.
  bool request_hold(PxiHoldReason reason) noexcept;

  /// One consumer thread (the deadline monitor): the next record of a command handed to the
  /// socket, false when none. Records are dropped (counted) while nobody pops. Real-time safe.
  bool pop_sent(PxiSentRecord& out) noexcept { return sent_.try_pop(out); }

  /// Latest measured joint state (any thread; LatestValue::read for a consistent snapshot).
  [[nodiscard]] const LatestValue<MeasuredJointState>& joint_state() const noexcept { return state_; }
  /// The last kJointStateHistory measured joint states (any thread; LatestHistory::newest): the
  /// classify thread interpolates the body model to a depth frame's time from them.
  static constexpr std::size_t kJointStateHistory = 16;  // 160 ms at the PXI's 100 Hz
  [[nodiscard]] const LatestHistory<MeasuredJointState, kJointStateHistory>& joint_state_history()
      const noexcept {
    return history_;
  }
  /// True between a completed handshake and the next failure. Any thread, real-time safe.
  [[nodiscard]] bool connected() const noexcept { return connected_.load(std::memory_order_acquire); }
  /// True while the PXI floods the link (more frames than the link thread's budget, sustained).
  /// Any thread, real-time safe.
  [[nodiscard]] bool flooded() const noexcept { return flooded_.load(std::memory_order_acquire); }
  /// Commands dropped because they named another PXI session, so far. Any thread, real-time safe.
  [[nodiscard]] std::uint64_t stale_session_drops() const noexcept {
    return counters_.commands_dropped_stale_session.load(std::memory_order_relaxed);
  }
  /// Current PXI session id (0 when down). Any thread, real-time safe.
  [[nodiscard]] std::uint32_t session_id() const noexcept {
    return session_id_.load(std::memory_order_acquire);
  }
  /// Copy of the counters (each read individually; not one atomic snapshot). Not real-time safe
  /// (formats last_peer).
  [[nodiscard]] PxiLinkCounters counters() const;

  /// The clock of created_ns / received_ns (steady clock, nanoseconds). Real-time safe.
  static std::uint64_t now_ns() noexcept {
    return static_cast<std::uint64_t>(std::chrono::duration_cast<std::chrono::nanoseconds>(
                                          std::chrono::steady_clock::now().time_since_epoch())
                                          .count());
  }

 private:
  struct Impl;
  friend struct Impl;

  LatestValue<MeasuredJointState> state_;
  LatestHistory<MeasuredJointState, kJointStateHistory> history_;
  std::atomic<bool> connected_{false};
  std::atomic<bool> flooded_{false};
  std::atomic<std::uint32_t> session_id_{0};
  SpscRing<PxiLinkCommand> commands_;
  SpscRing<PxiSentRecord> sent_;  ///< link thread -> monitor thread
  int wake_fd_ = -1;              ///< eventfd: submit() -> link thread

  // Counters: written by the link thread (relaxed increments: they are statistics, nothing is
  // ordered by them), except commands_submitted / dropped_ring_full (producer thread).
  struct AtomicCounters {
    std::atomic<std::uint32_t> peer_software_version{0};
    std::atomic<std::uint64_t> connects{0}, reconnects{0}, disconnects{0}, connect_failures{0},
        handshake_failures{0}, heartbeat_timeouts{0}, rtt_timeouts{0}, last_rtt_ns{0}, max_rtt_ns{0},
        io_errors{0}, frames_rx{0}, frames_tx{0}, states_rx{0}, states_wrong_session{0}, sequence_gaps{0},
        states_wrong_joint_count{0}, states_replayed{0}, flood_pauses{0}, commands_submitted{0},
        commands_sent{0}, commands_dropped_ring_full{0}, commands_dropped_disconnected{0},
        commands_dropped_stale_session{0}, commands_dropped_too_old{0}, commands_dropped_invalid{0},
        holds_sent{0}, sent_records_dropped{0};
    std::atomic<std::uint32_t> last_command_sequence{0};
    std::array<std::atomic<std::uint64_t>, kPxiDecodeStatusCount> decode_errors{};
  };
  AtomicCounters counters_;

  std::unique_ptr<Impl> impl_;
};

}  // namespace proxguard
