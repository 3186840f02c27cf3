// PxiLink implementation: one Boost.Asio io_context driven by the link thread. See pxi_link.hpp.
#include "link/pxi_link.hpp"

#include <sys/eventfd.h>
#include <unistd.h>

#include <utility>  // before Boost.Asio 1.74: its awaitable.hpp uses std::exchange without including it

#include <boost/asio/connect.hpp>
#include <boost/asio/io_context.hpp>
#include <boost/asio/ip/tcp.hpp>
#include <boost/asio/posix/stream_descriptor.hpp>
#include <boost/asio/post.hpp>
#include <boost/asio/steady_timer.hpp>
#include <boost/asio/write.hpp>

#include <algorithm>
#include <array>
#include <cerrno>
#include <cstddef>
#include <cstring>
#include <span>
#include <stdexcept>
#include <system_error>
#include <type_traits>

#include <spdlog/spdlog.h>

#include "proxguard/core/error.hpp"
#include "proxguard/rt/repeat_limiter.hpp"

namespace proxguard {

namespace asio = boost::asio;
using asio::ip::tcp;
using boost::system::error_code;

namespace {

constexpr std::uint32_t kControllerSoftwareVersion = (0U << 16) | (1U << 8) | 0U;  // 0.1.0
constexpr std::size_t kTxBytes = 16 * 1024;
/// A failing or flapping link logs each kind of line at most once per this interval after the
/// first, with the number of repeats ("repeated 57 times in 6.0 s").
constexpr std::int64_t kRepeatLogIntervalNs = 5'000'000'000;

/// "controller" / "PXI" for a hello's role field, else the number.
std::string role_text(PxiRole role) {
  switch (role) {
    case PxiRole::kController:
      return "controller";
    case PxiRole::kPxi:
      return "PXI";
  }
  return "unknown (" + std::to_string(static_cast<int>(role)) + ")";
}

// Flood bound: at most kFrameBudget received frames per kBudgetWindowNs (about 25 times the
// normal 100 Hz state stream plus heartbeats); beyond it the next read waits for the next
// window, so a PXI sending faster cannot take the link thread's CPU. Flooding for
// kFloodSustainedNs makes the link report flooded() until kFloodClearNs without excess.
constexpr std::uint64_t kFrameBudget = 256;
constexpr std::uint64_t kBudgetWindowNs = 10'000'000;
constexpr std::uint64_t kFloodSustainedNs = 100'000'000;
constexpr std::uint64_t kFloodClearNs = 500'000'000;
// A session that delivered this many joint states resets the reconnect back-off; one that
// hangs up sooner (right after its hello) keeps doubling it.
constexpr std::uint64_t kStatesForBackoffReset = 100;

std::chrono::nanoseconds seconds_to_ns(double s) {
  return std::chrono::nanoseconds(static_cast<std::int64_t>(s * 1e9));
}

// Relaxed increment: counters are statistics, they order nothing.
void bump(std::atomic<std::uint64_t>& c) { c.fetch_add(1, std::memory_order_relaxed); }

// Fixed handler memory for one kind of asynchronous operation, plugged into Asio through the
// handler's associated allocator. Asio 1.74's own recycling keeps a single cached block per
// thread, which several concurrent operations (read, write, wake-up, heartbeat) keep evicting, so
// without this the link thread would allocate for nearly every frame. Two slots per kind: a
// re-armed timer can hold the old (cancelled) and the new wait at once. Link thread only.
class HandlerSlab {
 public:
  void* allocate(std::size_t n) {
    for (Slot& s : slots_) {
      if (!s.used && n <= kSlotBytes) {
        s.used = true;
        return s.bytes;
      }
    }
    return ::operator new(n);  // larger or more concurrent than planned: correct, just not free
  }
  void deallocate(void* p) noexcept {
    for (Slot& s : slots_) {
      if (p == s.bytes) {
        s.used = false;
        return;
      }
    }
    ::operator delete(p);
  }

 private:
  static constexpr std::size_t kSlotBytes = 640;
  struct Slot {
    alignas(std::max_align_t) unsigned char bytes[kSlotBytes];
    bool used = false;
  };
  std::array<Slot, 2> slots_{};
};

template <typename T>
class SlabAllocator {
 public:
  using value_type = T;
  explicit SlabAllocator(HandlerSlab& slab) noexcept : slab_(&slab) {}
  template <typename U>
  SlabAllocator(const SlabAllocator<U>& other) noexcept : slab_(other.slab()) {}  // rebind
  T* allocate(std::size_t n) { return static_cast<T*>(slab_->allocate(sizeof(T) * n)); }
  void deallocate(T* p, std::size_t /*n*/) noexcept { slab_->deallocate(p); }
  [[nodiscard]] HandlerSlab* slab() const noexcept { return slab_; }
  friend bool operator==(const SlabAllocator& a, const SlabAllocator& b) noexcept {
    return a.slab_ == b.slab_;
  }
  friend bool operator!=(const SlabAllocator& a, const SlabAllocator& b) noexcept {
    return a.slab_ != b.slab_;
  }

 private:
  HandlerSlab* slab_;
};

template <typename Handler>
class SlabHandler {
 public:
  using allocator_type = SlabAllocator<Handler>;
  SlabHandler(HandlerSlab& slab, Handler h) : slab_(&slab), handler_(std::move(h)) {}
  [[nodiscard]] allocator_type get_allocator() const noexcept { return allocator_type(*slab_); }
  template <typename... Args>
  void operator()(Args&&... args) {
    handler_(std::forward<Args>(args)...);
  }

 private:
  HandlerSlab* slab_;
  Handler handler_;
};

template <typename Handler>
SlabHandler<std::decay_t<Handler>> with_slab(HandlerSlab& slab, Handler&& h) {
  return SlabHandler<std::decay_t<Handler>>(slab, std::forward<Handler>(h));
}

}  // namespace

struct PxiLink::Impl {
  enum class Phase { kIdle, kConnecting, kHandshake, kConnected, kBackoff, kStopped };

  Impl(PxiLink& owner, const LinkConfig& config, int num_joints, const Options& options)
      : link(owner),
        cfg(config),
        joints(num_joints),
        opts(options),
        socket(io),
        timer(io),
        heartbeat_timer(io),
        stop_timer(io),
        pause_timer(io),
        wake(io) {
    error_code ec;
    const std::string host = cfg.pxi_host == "localhost" ? std::string("127.0.0.1") : cfg.pxi_host;
    const auto address = asio::ip::make_address(host, ec);
    if (ec) {
      throw ConfigError("link.pxi.host = " + cfg.pxi_host +
                        ": must be an IP address or localhost (the link connects only to that peer, "
                        "no name resolution)");
    }
    peer = tcp::endpoint(address, static_cast<std::uint16_t>(cfg.pxi_port));
    peer_text = address.to_string() + ":" + std::to_string(cfg.pxi_port);
    backoff = seconds_to_ns(cfg.reconnect_min_s);
  }

  // ---- connection lifecycle ----

  void start_connect() {
    if (phase == Phase::kStopped) return;
    phase = Phase::kConnecting;
    ++generation;
    const std::uint64_t gen = generation;
    error_code ec;
    socket.close(ec);
    socket = tcp::socket(io);
    socket.async_connect(peer, [this, gen](const error_code& e) {
      if (gen != generation) return;
      timer.cancel();
      if (e) {
        bump(link.counters_.connect_failures);
        fail("connect", e.message(), false);
        return;
      }
      on_connected();
    });
    timer.expires_after(seconds_to_ns(cfg.connect_timeout_s));
    timer.async_wait(with_slab(timer_slab, [this, gen](const error_code& e) {
      if (e || gen != generation || phase != Phase::kConnecting) return;
      bump(link.counters_.connect_failures);
      fail("connect", "timed out", false);
    }));
  }

  void on_connected() {
    if (phase == Phase::kStopped) return;
    error_code ec;
    socket.set_option(tcp::no_delay(true), ec);
    if (ec) spdlog::warn("pxi link: TCP_NODELAY: {}", ec.message());
    phase = Phase::kHandshake;
    decoder.reset();
    tx_sequence = 0;
    last_rx_sequence = 0;
    have_state_order = false;
    session_states = 0;
    tx_pending_size = 0;
    writing = false;
    PxiHello hello;
    hello.role = PxiRole::kController;
    hello.joint_count = static_cast<std::uint16_t>(joints);
    hello.software_version = kControllerSoftwareVersion;
    std::memcpy(hello.name.data(), "proxguardd", 10);
    send(hello);
    start_read(generation);
    const std::uint64_t gen = generation;
    timer.expires_after(seconds_to_ns(cfg.connect_timeout_s));
    timer.async_wait(with_slab(timer_slab, [this, gen](const error_code& e) {
      if (e || gen != generation || phase != Phase::kHandshake) return;
      bump(link.counters_.handshake_failures);
      fail("handshake", "no hello from the PXI", false);
    }));
  }

  void on_hello(const PxiHello& hello) {
    if (phase != Phase::kHandshake) return;  // a repeated hello changes nothing
    if (hello.role != PxiRole::kPxi || hello.joint_count != joints || hello.session_id == 0) {
      bump(link.counters_.handshake_failures);
      fail("handshake",
           "PXI hello with role " + role_text(hello.role) + ", " + std::to_string(hello.joint_count) +
               " joints, session " + std::to_string(hello.session_id) + " (expected role PXI, " +
               std::to_string(joints) + " joints, session != 0)",
           false);
      return;
    }
    timer.cancel();
    // Nothing queued before this connection may act on it (it names another session anyway).
    drop_queued(link.counters_.commands_dropped_disconnected);
    phase = Phase::kConnected;
    session = hello.session_id;
    link.counters_.peer_software_version.store(hello.software_version, std::memory_order_relaxed);
    const std::uint64_t n = link.counters_.connects.fetch_add(1, std::memory_order_relaxed) + 1;
    if (n > 1) bump(link.counters_.reconnects);
    // The back-off is reset only by a session that streams (fail()), not by a hello.
    last_rx_ns = PxiLink::now_ns();
    // release: a reader that sees the new session / connected also sees the counters above.
    link.session_id_.store(session, std::memory_order_release);
    link.connected_.store(true, std::memory_order_release);
    // A flapping link (connected, lost, connected...) logs one line per interval, not per cycle.
    const std::int64_t now = static_cast<std::int64_t>(PxiLink::now_ns());
    const RepeatLimiter::Decision failed = fail_log.take_pending();
    fail_log.reset();
    if (failed.log) {
      spdlog::warn("pxi link: {} {}{} before the link came up", peer_text, last_failure,
                   repeat_suffix(failed));
    }
    const RepeatLimiter::Decision d = connect_log.occurred(now);
    if (d.log) {
      spdlog::info("pxi link: connected to {} (session {}, PXI software {:#x}){}", peer_text, session,
                   hello.software_version, repeat_suffix(d));
    }
    schedule_heartbeat(generation);
  }

  // Closes the connection and schedules a reconnection after the back-off.
  void fail(const char* what, const std::string& why, bool io_error) {
    if (phase == Phase::kStopped) return;
    if (io_error) bump(link.counters_.io_errors);
    const bool was_connected = phase == Phase::kConnected;
    const std::int64_t now = static_cast<std::int64_t>(PxiLink::now_ns());
    if (was_connected) {
      bump(link.counters_.disconnects);
      const RepeatLimiter::Decision d = lost_log.occurred(now);
      if (d.log) spdlog::warn("pxi link: {} {}: {}; reconnecting{}", peer_text, what, why, repeat_suffix(d));
    } else {
      // Failed attempts while down: the first is a warning, repeats are summarised.
      last_failure = std::string(what) + ": " + why;
      const RepeatLimiter::Decision d = fail_log.occurred(now);
      if (d.log) {
        spdlog::warn("pxi link: {} {}: {}; retrying with back-off up to {} s{}", peer_text, what, why,
                     cfg.reconnect_max_s, repeat_suffix(d));
      }
    }
    if (was_connected && session_states >= kStatesForBackoffReset)
      backoff = seconds_to_ns(cfg.reconnect_min_s);
    session_states = 0;
    pause_timer.cancel();
    flood_start_ns = 0;
    // release: pairs with connected()/session_id() readers.
    link.connected_.store(false, std::memory_order_release);
    link.session_id_.store(0, std::memory_order_release);
    session = 0;
    ++generation;
    error_code ec;
    socket.close(ec);
    timer.cancel();
    heartbeat_timer.cancel();
    decoder.reset();
    tx_pending_size = 0;
    writing = false;  // the closed socket's write completes as aborted and is ignored (generation)
    drop_queued(link.counters_.commands_dropped_disconnected);
    phase = Phase::kBackoff;
    const std::uint64_t gen = generation;
    timer.expires_after(backoff);
    timer.async_wait(with_slab(timer_slab, [this, gen](const error_code& e) {
      if (e || gen != generation) return;
      start_connect();
    }));
    backoff = std::min(backoff * 2, seconds_to_ns(cfg.reconnect_max_s));
  }

  // ---- receiving ----

  void start_read(std::uint64_t gen) {
    socket.async_read_some(
        asio::buffer(rx), with_slab(read_slab, [this, gen](const error_code& e, std::size_t n) {
          if (gen != generation || phase == Phase::kStopped) return;
          if (e) {
            fail("read", e == asio::error::eof ? std::string("peer closed the connection") : e.message(),
                 true);
            return;
          }
          on_bytes(std::span<const std::uint8_t>(rx.data(), n), gen);
          if (gen != generation) return;
          if (over_budget()) {
            // Flood: wait for the next budget window before reading on (yields the CPU).
            bump(link.counters_.flood_pauses);
            pause_timer.expires_at(std::chrono::steady_clock::time_point(
                std::chrono::nanoseconds(static_cast<std::int64_t>(window_start_ns + kBudgetWindowNs))));
            pause_timer.async_wait(with_slab(pause_slab, [this, gen](const error_code& pe) {
              if (pe || gen != generation || phase == Phase::kStopped) return;
              start_read(gen);
            }));
            return;
          }
          start_read(gen);
        }));
  }

  // Frame budget of the current window; updates the flood state. True: pause reading.
  bool over_budget() {
    const std::uint64_t now = PxiLink::now_ns();
    if (now - window_start_ns >= kBudgetWindowNs) {
      window_start_ns = now;
      window_frames = 0;
    }
    const bool over = window_frames >= kFrameBudget;
    if (over) {
      if (flood_start_ns == 0 || now - last_flood_ns > 2 * kBudgetWindowNs) flood_start_ns = now;
      last_flood_ns = now;
      if (now - flood_start_ns >= kFloodSustainedNs) link.flooded_.store(true, std::memory_order_release);
    }
    update_flood(now);
    return over;
  }

  void update_flood(std::uint64_t now) {
    if (link.flooded_.load(std::memory_order_relaxed) && now - last_flood_ns > kFloodClearNs) {
      link.flooded_.store(false, std::memory_order_release);
      flood_start_ns = 0;
    }
  }

  void on_bytes(std::span<const std::uint8_t> chunk, std::uint64_t gen) {
    while (!chunk.empty()) {
      chunk = chunk.subspan(decoder.feed(chunk));
      PxiDecodeStatus s;
      while ((s = decoder.poll(msg)) != PxiDecodeStatus::kNeedMore) {
        if (s != PxiDecodeStatus::kOk) {
          bump(link.counters_.decode_errors[static_cast<std::size_t>(s)]);
          if (s == PxiDecodeStatus::kBadVersion) {
            fail("protocol", "PXI speaks another protocol version", false);
            return;
          }
          continue;
        }
        on_message(msg);
        if (gen != generation) return;  // the message failed the connection
      }
    }
  }

  void on_message(const PxiMessage& m) {
    bump(link.counters_.frames_rx);
    ++window_frames;
    const std::uint64_t now = PxiLink::now_ns();
    last_rx_ns = now;
    if (last_rx_sequence != 0 && m.header.sequence != last_rx_sequence + 1)
      bump(link.counters_.sequence_gaps);
    last_rx_sequence = m.header.sequence;
    last_rx_timestamp_ns = m.header.timestamp_ns;
    switch (m.header.type) {
      case PxiMessageType::kHello:
        on_hello(m.hello);
        break;
      case PxiMessageType::kJointState: {
        if (phase != Phase::kConnected || m.joint_state.session_id != session) {
          bump(link.counters_.states_wrong_session);
          break;
        }
        // A re-sent old state (its sequence or PXI time not after the previous state's) is
        // never published: the newest state stays the newest, and goes stale if nothing follows.
        if (have_state_order && (static_cast<std::int32_t>(m.header.sequence - last_state_sequence) <= 0 ||
                                 m.joint_state.measured_timestamp_ns <= last_state_pxi_ns)) {
          bump(link.counters_.states_replayed);
          break;
        }
        have_state_order = true;
        last_state_sequence = m.header.sequence;
        last_state_pxi_ns = m.joint_state.measured_timestamp_ns;
        // Another joint count than the hello's is published (counted): the control thread
        // holds on it with a clear reason instead of seeing the state stream stop.
        if (m.joint_state.joint_count != joints) bump(link.counters_.states_wrong_joint_count);
        ++session_states;
        MeasuredJointState st;
        st.session_id = m.joint_state.session_id;
        st.sequence = m.header.sequence;
        st.pxi_timestamp_ns = m.joint_state.measured_timestamp_ns;
        st.received_ns = now;
        st.last_command_sequence = m.joint_state.last_command_sequence;
        st.status = m.joint_state.status;
        st.joint_count = m.joint_state.joint_count;
        st.position_rad = m.joint_state.position_rad;
        st.velocity_rad_s = m.joint_state.velocity_rad_s;
        link.state_.write(st);
        link.history_.push(st);
        bump(link.counters_.states_rx);
        break;
      }
      case PxiMessageType::kHeartbeat: {
        // The PXI echoes the header timestamp of our heartbeat (our clock): a round trip.
        if (m.heartbeat.session_id != session || m.heartbeat.echo_timestamp_ns == 0 ||
            m.heartbeat.echo_timestamp_ns > now) {
          break;
        }
        const std::uint64_t rtt = now - m.heartbeat.echo_timestamp_ns;
        link.counters_.last_rtt_ns.store(rtt, std::memory_order_relaxed);
        if (rtt > link.counters_.max_rtt_ns.load(std::memory_order_relaxed)) {
          link.counters_.max_rtt_ns.store(rtt, std::memory_order_relaxed);  // single writer
        }
        if (rtt > static_cast<std::uint64_t>(cfg.heartbeat_timeout_s * 1e9)) {
          bump(link.counters_.rtt_timeouts);
          fail("heartbeat",
               "round trip " + std::to_string(rtt / 1'000'000) + " ms > link.heartbeat_timeout_s", false);
        }
        break;
      }
      case PxiMessageType::kCommand:
      case PxiMessageType::kHold:
        break;  // not for the controller
    }
  }

  // ---- heartbeat and watchdog ----

  void schedule_heartbeat(std::uint64_t gen) {
    heartbeat_timer.expires_after(seconds_to_ns(cfg.heartbeat_period_s));
    heartbeat_timer.async_wait(with_slab(heartbeat_slab, [this, gen](const error_code& e) {
      if (e || gen != generation || phase != Phase::kConnected) return;
      const std::uint64_t now = PxiLink::now_ns();
      update_flood(now);
      if (now - last_rx_ns > static_cast<std::uint64_t>(cfg.heartbeat_timeout_s * 1e9)) {
        bump(link.counters_.heartbeat_timeouts);
        fail("heartbeat", "PXI silent for more than link.heartbeat_timeout_s", false);
        return;
      }
      PxiHeartbeat hb;
      hb.session_id = session;
      hb.echo_timestamp_ns = last_rx_timestamp_ns;
      send(hb);
      schedule_heartbeat(gen);
    }));
  }

  // ---- commands from the control thread ----

  void start_wake_wait() {
    wake.async_read_some(asio::buffer(&wake_value, sizeof(wake_value)),
                         with_slab(wake_slab, [this](const error_code& e, std::size_t) {
                           if (e) {
                             if (e != asio::error::operation_aborted && phase != Phase::kStopped) {
                               spdlog::error("pxi link: eventfd read: {}", e.message());
                             }
                             return;
                           }
                           drain_commands();
                           start_wake_wait();
                         }));
  }

  // A command that will not be written: counted, and reported to the deadline monitor with the
  // reason (a hold request has no deadline and is only counted).
  void drop(const PxiLinkCommand& c, std::atomic<std::uint64_t>& counter, MissCause why) {
    bump(counter);
    if (c.kind != PxiLinkRequest::kCommand) return;
    PxiSentRecord rec;
    rec.state_sequence = c.state_sequence;
    rec.created_ns = c.created_ns;
    rec.source_timestamp_ns = c.source_timestamp_ns;
    rec.not_sent = why;
    if (!link.sent_.try_push(rec)) bump(link.counters_.sent_records_dropped);
  }

  void drop_queued(std::atomic<std::uint64_t>& counter) {
    PxiLinkCommand c;
    while (link.commands_.try_pop(c)) drop(c, counter, MissCause::kNotSentDisconnected);
  }

  void drain_commands() {
    PxiLinkCommand c;
    while (link.commands_.try_pop(c)) {
      if (phase != Phase::kConnected) {
        drop(c, link.counters_.commands_dropped_disconnected, MissCause::kNotSentDisconnected);
        continue;
      }
      if (c.kind == PxiLinkRequest::kHold) {
        PxiHold h;
        h.reason = static_cast<std::uint16_t>(c.hold_reason);
        h.session_id = session;
        send(h);
        bump(link.counters_.holds_sent);
        continue;
      }
      if (c.session_id != session) {
        drop(c, link.counters_.commands_dropped_stale_session, MissCause::kNotSentStaleSession);
        continue;
      }
      const std::uint64_t now = PxiLink::now_ns();
      if (now > c.created_ns &&
          now - c.created_ns > static_cast<std::uint64_t>(opts.command_max_age_s * 1e9)) {
        drop(c, link.counters_.commands_dropped_too_old, MissCause::kNotSentTooOld);
        continue;
      }
      if (c.joint_count != joints) {
        drop(c, link.counters_.commands_dropped_invalid, MissCause::kNotSentInvalid);
        continue;
      }
      PxiCommand pc;
      pc.mode = c.mode;
      pc.joint_count = static_cast<std::uint8_t>(c.joint_count);
      pc.session_id = session;
      pc.state_sequence = c.state_sequence;
      pc.segment_duration_s = c.segment_duration_s;
      pc.source_timestamp_ns = c.source_timestamp_ns;
      pc.position_rad = c.position_rad;
      pc.velocity_rad_s = c.velocity_rad_s;
      const std::uint32_t seq = send(pc);
      if (seq != 0) {
        bump(link.counters_.commands_sent);
        link.counters_.last_command_sequence.store(seq, std::memory_order_relaxed);
        // The write was started (Asio writes speculatively at once when no write is in
        // flight): record the send time for the deadline monitor.
        PxiSentRecord rec;
        rec.command_sequence = seq;
        rec.state_sequence = c.state_sequence;
        rec.created_ns = c.created_ns;
        rec.source_timestamp_ns = c.source_timestamp_ns;
        rec.sent_ns = PxiLink::now_ns();
        if (!link.sent_.try_push(rec)) bump(link.counters_.sent_records_dropped);
      }
    }
  }

  // ---- sending ----

  // Encodes into the pending buffer and starts a write if none is in flight. Returns the frame's
  // sequence number, 0 when it could not be queued (the connection then fails).
  template <typename Payload>
  std::uint32_t send(const Payload& payload) {
    if (phase != Phase::kHandshake && phase != Phase::kConnected) return 0;
    PxiHeader h;
    h.sequence = ++tx_sequence;
    h.timestamp_ns = PxiLink::now_ns();
    const std::size_t n =
        encode_pxi(h, payload, std::span<std::uint8_t>(tx_pending).subspan(tx_pending_size));
    if (n == 0) {
      fail("send", "send buffer full (PXI not reading)", true);
      return 0;
    }
    tx_pending_size += n;
    bump(link.counters_.frames_tx);
    if (!writing) start_write();
    return h.sequence;
  }

  void start_write() {
    if (tx_pending_size == 0) {
      if (phase == Phase::kStopped) finish_stop();
      return;
    }
    std::swap(tx_pending, tx_inflight);
    const std::size_t n = tx_pending_size;
    tx_pending_size = 0;
    writing = true;
    const std::uint64_t gen = generation;
    asio::async_write(socket, asio::buffer(tx_inflight.data(), n),
                      with_slab(write_slab, [this, gen](const error_code& e, std::size_t) {
                        if (gen != generation) return;  // a write of a closed connection: touch nothing
                        writing = false;
                        if (e) {
                          fail("write", e.message(), true);
                          return;
                        }
                        start_write();
                      }));
  }

  // ---- stop ----

  void begin_stop() {
    if (phase == Phase::kStopped) return;
    const bool was_connected = phase == Phase::kConnected;
    if (was_connected) {
      PxiHold h;
      h.reason = static_cast<std::uint16_t>(PxiHoldReason::kShutdown);
      h.session_id = session;
      send(h);
      bump(link.counters_.holds_sent);
    }
    phase = Phase::kStopped;
    link.connected_.store(false, std::memory_order_release);
    link.session_id_.store(0, std::memory_order_release);
    timer.cancel();
    heartbeat_timer.cancel();
    pause_timer.cancel();
    stop_timer.expires_after(std::chrono::milliseconds(200));  // bound on flushing the hold
    stop_timer.async_wait(with_slab(stop_slab, [this](const error_code&) { finish_stop(); }));
    if (!writing) finish_stop();
  }

  void finish_stop() {
    error_code ec;
    socket.shutdown(tcp::socket::shutdown_both, ec);
    socket.close(ec);
    wake.cancel(ec);
    stop_timer.cancel();
    io.stop();
  }

  PxiLink& link;
  LinkConfig cfg;
  int joints;
  Options opts;
  // Declared before io: the io_context's destructor returns pending handlers' memory to them.
  HandlerSlab read_slab, write_slab, wake_slab, heartbeat_slab, timer_slab, stop_slab, pause_slab;
  asio::io_context io;
  tcp::socket socket;
  asio::steady_timer timer;            ///< connect / handshake timeout, back-off
  asio::steady_timer heartbeat_timer;  ///< heartbeat period and PXI-silence watchdog
  asio::steady_timer stop_timer;
  asio::steady_timer pause_timer;  ///< flood: resumes reading at the next budget window
  asio::posix::stream_descriptor wake;
  std::uint64_t wake_value = 0;
  tcp::endpoint peer;
  std::string peer_text;
  RepeatLimiter connect_log{kRepeatLogIntervalNs};  ///< "connected" lines
  RepeatLimiter lost_log{kRepeatLogIntervalNs};     ///< "connection lost" lines
  RepeatLimiter fail_log{kRepeatLogIntervalNs};     ///< failed attempts while down
  std::string last_failure;                         ///< the latest failed attempt, for the summary
  Phase phase = Phase::kIdle;
  std::uint64_t generation = 0;  ///< bumps on every (re)connection: stale handlers ignore themselves
  std::chrono::nanoseconds backoff{};
  std::uint32_t session = 0;
  std::uint32_t tx_sequence = 0;
  std::uint32_t last_rx_sequence = 0;
  std::uint64_t last_rx_timestamp_ns = 0;
  std::uint64_t last_rx_ns = 0;
  bool have_state_order = false;  ///< a state of this session was published
  std::uint32_t last_state_sequence = 0;
  std::uint64_t last_state_pxi_ns = 0;
  std::uint64_t session_states = 0;  ///< states published in this session
  std::uint64_t window_start_ns = 0;
  std::uint64_t window_frames = 0;
  std::uint64_t flood_start_ns = 0;
  std::uint64_t last_flood_ns = 0;
  PxiStreamDecoder decoder;
  PxiMessage msg;
  std::array<std::uint8_t, 4096> rx{};
  std::array<std::uint8_t, kTxBytes> tx_pending{};
  std::array<std::uint8_t, kTxBytes> tx_inflight{};
  std::size_t tx_pending_size = 0;
  bool writing = false;
};

PxiLink::PxiLink(const LinkConfig& config, int num_joints) : PxiLink(config, num_joints, Options{}) {}

PxiLink::PxiLink(const LinkConfig& config, int num_joints, Options options)
    : commands_(options.command_ring_capacity), sent_(options.sent_ring_capacity) {
  if (num_joints < 1 || num_joints > kMaxJoints) {
    throw ConfigError("PxiLink: " + std::to_string(num_joints) + " joints: must be 1.." +
                      std::to_string(kMaxJoints));
  }
  if (!(options.command_max_age_s > 0.0)) throw ConfigError("PxiLink: command_max_age_s must be > 0");
  wake_fd_ = ::eventfd(0, EFD_NONBLOCK | EFD_CLOEXEC);
  if (wake_fd_ < 0) throw std::system_error(errno, std::generic_category(), "PxiLink: eventfd");
  try {
    impl_ = std::make_unique<Impl>(*this, config, num_joints, options);
    impl_->wake.assign(::dup(wake_fd_));
  } catch (...) {
    ::close(wake_fd_);
    throw;
  }
}

PxiLink::~PxiLink() {
  impl_.reset();
  if (wake_fd_ >= 0) ::close(wake_fd_);
}

void PxiLink::run() {
  Impl& i = *impl_;
  asio::post(i.io, [&i] {
    i.start_wake_wait();
    i.start_connect();
  });
  i.io.run();
}

void PxiLink::stop() {
  Impl& i = *impl_;
  asio::post(i.io, [&i] { i.begin_stop(); });
}

bool PxiLink::submit(const PxiLinkCommand& command) noexcept {
  counters_.commands_submitted.fetch_add(1, std::memory_order_relaxed);
  if (!commands_.try_push(command)) {
    counters_.commands_dropped_ring_full.fetch_add(1, std::memory_order_relaxed);
    return false;
  }
  const std::uint64_t one = 1;
  // Non-blocking (EFD_NONBLOCK); it can only fail when the counter would overflow, in which case
  // the link thread is already woken.
  [[maybe_unused]] const ssize_t w = ::write(wake_fd_, &one, sizeof(one));
  return true;
}

bool PxiLink::request_hold(PxiHoldReason reason) noexcept {
  PxiLinkCommand c;
  c.kind = PxiLinkRequest::kHold;
  c.hold_reason = reason;
  c.created_ns = now_ns();
  return submit(c);
}

PxiLinkCounters PxiLink::counters() const {
  constexpr auto r = std::memory_order_relaxed;
  PxiLinkCounters c;
  c.connected = connected();
  c.session_id = session_id();
  c.peer_software_version = counters_.peer_software_version.load(r);
  c.connects = counters_.connects.load(r);
  c.reconnects = counters_.reconnects.load(r);
  c.disconnects = counters_.disconnects.load(r);
  c.connect_failures = counters_.connect_failures.load(r);
  c.handshake_failures = counters_.handshake_failures.load(r);
  c.heartbeat_timeouts = counters_.heartbeat_timeouts.load(r);
  c.rtt_timeouts = counters_.rtt_timeouts.load(r);
  c.last_rtt_ns = counters_.last_rtt_ns.load(r);
  c.max_rtt_ns = counters_.max_rtt_ns.load(r);
  c.io_errors = counters_.io_errors.load(r);
  c.frames_rx = counters_.frames_rx.load(r);
  c.frames_tx = counters_.frames_tx.load(r);
  c.states_rx = counters_.states_rx.load(r);
  c.states_wrong_session = counters_.states_wrong_session.load(r);
  c.states_wrong_joint_count = counters_.states_wrong_joint_count.load(r);
  c.states_replayed = counters_.states_replayed.load(r);
  c.flood_pauses = counters_.flood_pauses.load(r);
  c.flooded = flooded();
  c.sequence_gaps = counters_.sequence_gaps.load(r);
  c.commands_submitted = counters_.commands_submitted.load(r);
  c.commands_sent = counters_.commands_sent.load(r);
  c.commands_dropped_ring_full = counters_.commands_dropped_ring_full.load(r);
  c.commands_dropped_disconnected = counters_.commands_dropped_disconnected.load(r);
  c.commands_dropped_stale_session = counters_.commands_dropped_stale_session.load(r);
  c.commands_dropped_too_old = counters_.commands_dropped_too_old.load(r);
  c.commands_dropped_invalid = counters_.commands_dropped_invalid.load(r);
  c.holds_sent = counters_.holds_sent.load(r);
  c.last_command_sequence = counters_.last_command_sequence.load(r);
  c.sent_records_dropped = counters_.sent_records_dropped.load(r);
  for (std::size_t k = 0; k < c.decode_errors.size(); ++k)
    c.decode_errors[k] = counters_.decode_errors[k].load(r);
  if (c.connects > 0) c.last_peer = impl_->peer_text;
  return c;
}

}  // namespace proxguard
