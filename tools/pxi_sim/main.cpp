// proxguard-pxi-sim: the PXI side of the link, for running the whole loop on
// one machine and for the reliability tests.
//
// A single-threaded Boost.Asio TCP server on link.pxi.host:link.pxi.port. It starts at
// robot.home, runs the cubic trajectory generator (Section 4.1, proxguard/sim/trajectory.hpp) at
// link.pxi_rate_hz, clamps to the joint limits, streams joint state at link.pxi_state_rate_hz,
// answers a hello with its own (carrying a new session id), rejects stale commands (wrong
// session or a state sequence it never sent) and holds position on its own when heartbeats stop
// for link.heartbeat_timeout_s. The protocol is docs/pxi-protocol.md.
#include <utility>  // before Boost.Asio 1.74: its awaitable.hpp uses std::exchange without including it

#include <boost/asio.hpp>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <deque>
#include <exception>
#include <filesystem>
#include <fstream>
#include <limits>
#include <memory>
#include <optional>
#include <random>
#include <string>
#include <vector>

#include "cli.hpp"
#include "proxguard/config/config.hpp"
#include "proxguard/core/error.hpp"
#include "proxguard/model/robot.hpp"
#include "proxguard/protocol/pxi_protocol.hpp"
#include "proxguard/sim/effective_config.hpp"
#include "proxguard/sim/trajectory.hpp"

namespace asio = boost::asio;
using asio::ip::tcp;

namespace proxguard {
namespace {

constexpr std::uint32_t kSimSoftwareVersion = (0U << 16) | (1U << 8) | 0U;  // 0.1.0

const char* const kDescription =
    "proxguard-pxi-sim: simulates the NI PXI trajectory generator: TCP server on\n"
    "link.pxi.host:link.pxi.port, cubic interpolation at link.pxi_rate_hz, joint state at\n"
    "link.pxi_state_rate_hz, hold on heartbeat loss (link.heartbeat_timeout_s).\n"
    "Protocol: docs/pxi-protocol.md.";

const char* const kFaultHelp =
    "--fault SPEC is one of:\n"
    "  drop-after=N      close each connection after sending N frames\n"
    "  silent-after=N    stop sending after N frames per connection, keep the socket open\n"
    "  delay-ms=N        send every frame N milliseconds late\n"
    "  corrupt-every=N   flip one bit of every N-th frame sent\n"
    "  truncate-every=N  send only the first half of every N-th frame\n"
    "  version=N         put protocol version N in every frame header\n"
    "  nan-every=N       put NaN in joint 0 of every N-th joint state\n"
    "  freeze-after=N    a stuck drive: after N accepted commands, ignore every command\n"
    "                    (joint state and heartbeats go on; the arm stays where it is)\n"
    "  freeze-for-ms=N   end the freeze N milliseconds after it began (0: never, default)\n"
    "  glitch-after=N    after N joint states per connection, put glitch-value into joint\n"
    "                    glitch-joint of the next glitch-count states (the arm does not move)\n"
    "  glitch-joint=J    joint index of the glitch (default 0)\n"
    "  glitch-value=X    the glitched position, rad (a real number, e.g. 6.283185 or 1e300)\n"
    "  glitch-count=N    glitched states (default 25)\n"
    "  stop-states-after=N    send no joint state after N per connection; heartbeats go on\n"
    "  replay-states-after=N  after N joint states per connection, re-send the last 10 state\n"
    "                    frames byte for byte, over and over, instead of new ones\n"
    "  joint-count-after=N    after N joint states per connection, report joint-count joints\n"
    "  joint-count=K     the changed joint count (1..8, default: one fewer than the robot's)\n"
    "  flood-after=N     after N joint states per connection, send flood valid joint states\n"
    "                    every interpolation tick (1 ms)\n"
    "  flood=K           joint states per tick of the flood (default 200)\n"
    "  close-after-hello=1    close each connection right after its hello and first state\n"
    "  displace-on-reconnect=X  at the first reconnection, the arm has moved X rad on joint\n"
    "                    displace-joint while disconnected\n"
    "  mute-after-reconnect=1   connections after the first get a hello but no joint state\n"
    "  displace-joint=J  joint index of the displacement (default 0)\n"
    "  seed=N            random seed of the corruption positions (default 1)\n"
    "\n"
    "SIGTERM / SIGINT: clean exit with status 0.";

struct Faults {
  std::uint64_t drop_after = 0;
  std::uint64_t silent_after = 0;
  int delay_ms = 0;
  std::uint64_t corrupt_every = 0;
  std::uint64_t truncate_every = 0;
  std::optional<std::uint16_t> version;
  std::uint64_t nan_every = 0;
  std::optional<std::uint64_t> freeze_after;
  std::uint64_t freeze_for_ms = 0;
  std::uint64_t seed = 1;
  std::uint64_t glitch_after = 0;
  bool glitch = false;
  int glitch_joint = 0;
  double glitch_value = 0.0;
  std::uint64_t glitch_count = 25;
  std::uint64_t stop_states_after = 0;
  std::uint64_t replay_states_after = 0;
  std::uint64_t joint_count_after = 0;
  int joint_count = 0;  ///< 0: the robot's minus one
  std::uint64_t flood_after = 0;
  std::uint64_t flood = 200;
  bool close_after_hello = false;
  bool mute_after_reconnect = false;
  double displace_on_reconnect = 0.0;
  int displace_joint = 0;
};

double parse_real(const std::string& spec, const std::string& value) {
  std::size_t used = 0;
  double v = 0.0;
  try {
    v = std::stod(value, &used);
  } catch (const std::exception&) {
    used = 0;
  }
  if (used != value.size() || value.empty() || !std::isfinite(v)) {
    throw InputError("--fault " + spec + ": '" + value + "' is not a finite real number");
  }
  return v;
}

std::uint64_t parse_count(const std::string& spec, const std::string& value) {
  std::size_t used = 0;
  unsigned long long v = 0;
  try {
    v = std::stoull(value, &used);
  } catch (const std::exception&) {
    used = 0;
  }
  if (used != value.size() || value.empty() || value[0] == '-') {
    throw InputError("--fault " + spec + ": '" + value + "' is not a non-negative integer");
  }
  return v;
}

void parse_fault(const std::string& spec, Faults& f) {
  const auto eq = spec.find('=');
  if (eq == std::string::npos) throw InputError("--fault " + spec + ": expected NAME=VALUE (see --help)");
  const std::string name = spec.substr(0, eq);
  if (name == "glitch-value" || name == "displace-on-reconnect") {
    const double x = parse_real(spec, spec.substr(eq + 1));
    if (name == "glitch-value") {
      f.glitch_value = x;
    } else {
      f.displace_on_reconnect = x;
    }
    return;
  }
  const std::uint64_t v = parse_count(spec, spec.substr(eq + 1));
  if (name == "drop-after") {
    f.drop_after = v;
  } else if (name == "silent-after") {
    f.silent_after = v;
  } else if (name == "delay-ms") {
    if (v > 60000) throw InputError("--fault " + spec + ": delay must be <= 60000 ms");
    f.delay_ms = static_cast<int>(v);
  } else if (name == "corrupt-every") {
    f.corrupt_every = v;
  } else if (name == "truncate-every") {
    f.truncate_every = v;
  } else if (name == "version") {
    if (v > 65535) throw InputError("--fault " + spec + ": version must be <= 65535");
    f.version = static_cast<std::uint16_t>(v);
  } else if (name == "nan-every") {
    f.nan_every = v;
  } else if (name == "freeze-after") {
    f.freeze_after = v;
  } else if (name == "freeze-for-ms") {
    f.freeze_for_ms = v;
  } else if (name == "seed") {
    f.seed = v;
  } else if (name == "glitch-after") {
    f.glitch_after = v;
    f.glitch = true;
  } else if (name == "glitch-joint" || name == "displace-joint") {
    if (v >= static_cast<std::uint64_t>(kMaxJoints))
      throw InputError("--fault " + spec + ": joint index must be < 8");
    (name == "glitch-joint" ? f.glitch_joint : f.displace_joint) = static_cast<int>(v);
  } else if (name == "glitch-count") {
    f.glitch_count = v;
  } else if (name == "stop-states-after") {
    f.stop_states_after = v;
  } else if (name == "replay-states-after") {
    f.replay_states_after = v;
  } else if (name == "joint-count-after") {
    f.joint_count_after = v;
  } else if (name == "joint-count") {
    if (v < 1 || v > static_cast<std::uint64_t>(kMaxJoints))
      throw InputError("--fault " + spec + ": must be in [1, 8]");
    f.joint_count = static_cast<int>(v);
  } else if (name == "flood-after") {
    f.flood_after = v;
  } else if (name == "flood") {
    if (v < 1 || v > 100000) throw InputError("--fault " + spec + ": must be in [1, 100000]");
    f.flood = v;
  } else if (name == "close-after-hello") {
    f.close_after_hello = v != 0;
  } else if (name == "mute-after-reconnect") {
    f.mute_after_reconnect = v != 0;
  } else {
    throw InputError("--fault " + spec + ": unknown fault '" + name + "' (see --help)");
  }
}

std::uint64_t now_ns() {
  return static_cast<std::uint64_t>(std::chrono::duration_cast<std::chrono::nanoseconds>(
                                        std::chrono::steady_clock::now().time_since_epoch())
                                        .count());
}

class Simulator {
 public:
  Simulator(asio::io_context& io, const Config& cfg, const RobotModel& robot, const JointVec& home,
            const tcp::endpoint& endpoint, const Faults& faults, std::FILE* command_log)
      : io_(io),
        command_log_(command_log),
        robot_(robot),
        faults_(faults),
        acceptor_(io, endpoint),  // reuse_address is set by this constructor
        tick_timer_(io),
        traj_(robot.num_joints, robot.limits, cfg.control.trajectory),
        rng_(faults.seed),
        next_session_id_(static_cast<std::uint32_t>(now_ns() & 0xFFFFU) * 65536U + 1U) {
    q_ = home;
    v_ = JointVec::Zero(robot.num_joints);
    a_ = JointVec::Zero(robot.num_joints);
    traj_.reset(q_, v_);
    segment_start_ns_ = now_ns();
    holding_ = true;
    tick_period_ = std::chrono::nanoseconds(static_cast<std::int64_t>(1e9 / cfg.link.pxi_rate_hz));
    state_period_ns_ = static_cast<std::uint64_t>(1e9 / cfg.link.pxi_state_rate_hz);
    heartbeat_timeout_ns_ = static_cast<std::uint64_t>(cfg.link.heartbeat_timeout_s * 1e9);
  }

  [[nodiscard]] std::uint16_t port() const { return acceptor_.local_endpoint().port(); }

  void start() {
    accept();
    next_tick_ = std::chrono::steady_clock::now();
    schedule_tick();
  }

  void shutdown() {
    boost::system::error_code ignored;
    acceptor_.close(ignored);
    tick_timer_.cancel();
    close_session("shutdown");
  }

 private:
  struct Session {
    explicit Session(tcp::socket s) : socket(std::move(s)) {}
    tcp::socket socket;
    std::uint32_t id = 0;
    bool hello_done = false;
    bool closed = false;
    std::uint32_t tx_sequence = 0;
    std::uint32_t last_state_sequence = 0;
    std::uint32_t last_rx_sequence = 0;
    std::uint64_t last_rx_timestamp_ns = 0;
    std::uint64_t frames_sent = 0;
    std::uint64_t states_sent = 0;
    std::uint64_t last_alive_ns = 0;  ///< last heartbeat/command/hello received
    std::uint32_t last_command_sequence = 0;
    PxiStreamDecoder decoder;
    std::array<std::uint8_t, 4096> rx{};
    std::deque<std::pair<std::uint64_t, std::vector<std::uint8_t>>> delayed;  ///< (due time, bytes)
    std::vector<std::uint8_t> pending;
    std::vector<std::uint8_t> inflight;
    bool writing = false;
    std::deque<std::vector<std::uint8_t>> replay;  ///< --fault replay-states-after: the last state frames
    std::size_t replay_next = 0;
    bool mute = false;          ///< --fault mute-after-reconnect: no joint state at all
    bool glitch_noted = false;  ///< --fault glitch-after: logged once
  };

  void accept() {
    acceptor_.async_accept([this](const boost::system::error_code& ec, tcp::socket socket) {
      if (ec) {
        if (ec != asio::error::operation_aborted)
          std::fprintf(stderr, "pxi-sim: accept: %s\n", ec.message().c_str());
        if (acceptor_.is_open()) accept();
        return;
      }
      if (session_) close_session("replaced by a new connection");
      if (connections_++ == 1 && faults_.displace_on_reconnect != 0.0) displace();
      session_ = std::make_shared<Session>(std::move(socket));
      session_->mute = faults_.mute_after_reconnect && connections_ > 1;
      session_->id = next_session_id_++;
      session_->last_alive_ns = now_ns();
      boost::system::error_code opt_ec;
      session_->socket.set_option(tcp::no_delay(true), opt_ec);
      boost::system::error_code rep_ec;
      const auto peer = session_->socket.remote_endpoint(rep_ec);
      std::fprintf(stderr, "pxi-sim: connection from %s:%u, session %u\n", peer.address().to_string().c_str(),
                   static_cast<unsigned>(peer.port()), session_->id);
      read(session_);
      accept();
    });
  }

  // --fault displace-on-reconnect: the arm was moved while no controller was connected.
  void displace() {
    const int j = std::min(faults_.displace_joint, robot_.num_joints - 1);
    const auto& lim = robot_.limits[static_cast<std::size_t>(j)];
    q_(j) = std::clamp(q_(j) + faults_.displace_on_reconnect, lim.position_min_rad, lim.position_max_rad);
    v_.setZero();
    traj_.reset(q_, v_);
    segment_start_ns_ = now_ns();
    holding_ = true;
    std::fprintf(stderr, "pxi-sim: fault: joint %d displaced to %.6f rad\n", j, q_(j));
  }

  void close_session(const char* why) {
    if (!session_) return;
    std::fprintf(stderr, "pxi-sim: closing session %u (%s)\n", session_->id, why);
    session_->closed = true;
    boost::system::error_code ignored;
    session_->socket.shutdown(tcp::socket::shutdown_both, ignored);
    session_->socket.close(ignored);
    session_.reset();
    hold("connection closed");
  }

  void read(const std::shared_ptr<Session>& s) {
    s->socket.async_read_some(
        asio::buffer(s->rx), [this, s](const boost::system::error_code& ec, std::size_t n) {
          if (s->closed) return;
          if (ec) {
            close_session(ec == asio::error::eof ? "peer closed" : "read error");
            return;
          }
          std::span<const std::uint8_t> chunk(s->rx.data(), n);
          PxiMessage msg;
          while (!chunk.empty()) {
            chunk = chunk.subspan(s->decoder.feed(chunk));
            PxiDecodeStatus st;
            while ((st = s->decoder.poll(msg)) != PxiDecodeStatus::kNeedMore) {
              if (st == PxiDecodeStatus::kOk) {
                handle(*s, msg);
                if (s->closed) return;
              } else {
                ++decode_errors_;
                std::fprintf(stderr, "pxi-sim: rejected frame: %s\n", std::string(to_string(st)).c_str());
              }
            }
          }
          read(s);
        });
  }

  void handle(Session& s, const PxiMessage& msg) {
    s.last_rx_sequence = msg.header.sequence;
    s.last_rx_timestamp_ns = msg.header.timestamp_ns;
    switch (msg.header.type) {
      case PxiMessageType::kHello: {
        s.last_alive_ns = now_ns();
        PxiHello h;
        h.role = PxiRole::kPxi;
        h.joint_count = static_cast<std::uint16_t>(robot_.num_joints);
        h.software_version = kSimSoftwareVersion;
        h.session_id = s.id;
        std::memcpy(h.name.data(), "proxguard-pxisim", 16);
        send(s, h);
        s.hello_done = true;
        send_state(s);
        if (faults_.close_after_hello) {
          asio::post(io_, [this, id = s.id] {
            if (session_ && session_->id == id) close_session("fault close-after-hello");
          });
        }
        break;
      }
      case PxiMessageType::kCommand:
        handle_command(s, msg.command, msg.header.sequence);
        break;
      case PxiMessageType::kHeartbeat: {
        if (msg.heartbeat.session_id != s.id) break;  // a heartbeat of another session keeps nothing alive
        s.last_alive_ns = now_ns();
        PxiHeartbeat hb;
        hb.session_id = s.id;
        hb.echo_timestamp_ns = msg.header.timestamp_ns;
        send(s, hb);
        break;
      }
      case PxiMessageType::kHold:
        if (msg.hold.session_id == s.id) {
          s.last_alive_ns = now_ns();
          hold("hold requested");
        }
        break;
      case PxiMessageType::kJointState:
        break;  // not for the PXI
    }
  }

  // --command-log: one CSV line per command received (accepted or not).
  void log_command(const PxiCommand& c, std::uint32_t sequence, bool accepted) {
    if (command_log_ == nullptr) return;
    std::fprintf(command_log_, "%.6f,%u,%u,%u,%d,%d,%.6f", static_cast<double>(now_ns()) * 1e-9, c.session_id,
                 sequence, c.state_sequence, accepted ? 1 : 0, c.mode == PxiMode::kHold ? 1 : 0,
                 c.segment_duration_s);
    for (int j = 0; j < robot_.num_joints; ++j) {
      std::fprintf(command_log_, ",%.9f",
                   j < c.joint_count ? c.position_rad[static_cast<std::size_t>(j)] : 0.0);
    }
    std::fputc('\n', command_log_);
    std::fflush(command_log_);
  }

  void handle_command(Session& s, const PxiCommand& c, std::uint32_t sequence) {
    const bool stale =
        c.session_id != s.id || c.state_sequence == 0 || c.state_sequence > s.last_state_sequence;
    log_command(c, sequence, !(stale || !s.hello_done || c.joint_count != robot_.num_joints));
    if (stale || !s.hello_done || c.joint_count != robot_.num_joints) {
      ++rejected_commands_;
      command_rejected_ = true;
      std::fprintf(stderr,
                   "pxi-sim: rejected command %u (session %u, state %u; current session %u, last state %u)\n",
                   sequence, c.session_id, c.state_sequence, s.id, s.last_state_sequence);
      return;
    }
    s.last_alive_ns = now_ns();
    s.last_command_sequence = sequence;
    command_rejected_ = false;
    heartbeat_lost_ = false;
    if (c.mode == PxiMode::kHold) {
      hold("hold command");
      return;
    }
    if (frozen()) return;  // --fault freeze-after: accepted, never executed
    const int n = robot_.num_joints;
    JointVec target(n);
    JointVec target_v(n);
    limit_clamped_ = false;
    for (int j = 0; j < n; ++j) {
      const auto& lim = robot_.limits[static_cast<std::size_t>(j)];
      const double p = c.position_rad[static_cast<std::size_t>(j)];
      const double clamped = std::clamp(p, lim.position_min_rad, lim.position_max_rad);
      if (clamped != p) limit_clamped_ = true;
      target(j) = clamped;
      target_v(j) = clamped != p ? 0.0 : c.velocity_rad_s[static_cast<std::size_t>(j)];
    }
    const std::uint64_t t = now_ns();
    const double t_switch = static_cast<double>(t - segment_start_ns_) * 1e-9;
    traj_.set_target(target, target_v, c.segment_duration_s, t_switch);
    segment_start_ns_ = t;
    holding_ = false;
  }

  // --fault freeze-after=N / freeze-for-ms=T: true while commands are to be ignored.
  bool frozen() {
    if (!faults_.freeze_after) return false;
    if (freeze_start_ns_ == 0) {
      if (accepted_commands_++ < *faults_.freeze_after) return false;
      freeze_start_ns_ = now_ns();
      std::fprintf(stderr, "pxi-sim: fault: ignoring commands from now on\n");
    }
    if (faults_.freeze_for_ms != 0 && now_ns() - freeze_start_ns_ >= faults_.freeze_for_ms * 1'000'000ULL) {
      if (!freeze_over_) std::fprintf(stderr, "pxi-sim: fault: following commands again\n");
      freeze_over_ = true;
      return false;
    }
    return true;
  }

  void hold(const char* why) {
    if (!holding_) std::fprintf(stderr, "pxi-sim: holding (%s)\n", why);
    traj_.reset(q_, v_);  // braking phase from the current state, then hold
    segment_start_ns_ = now_ns();
    holding_ = true;
  }

  void schedule_tick() {
    next_tick_ += tick_period_;
    tick_timer_.expires_at(next_tick_);
    tick_timer_.async_wait([this](const boost::system::error_code& ec) {
      if (ec) return;
      tick();
      schedule_tick();
    });
  }

  // One interpolation step (link.pxi_rate_hz): sample the cubic segment, enforce limits, watch
  // the heartbeat, stream joint state, flush delayed frames.
  void tick() {
    const std::uint64_t t = now_ns();
    traj_.sample(static_cast<double>(t - segment_start_ns_) * 1e-9, q_, v_, a_);
    for (int j = 0; j < robot_.num_joints; ++j) {
      const auto& lim = robot_.limits[static_cast<std::size_t>(j)];
      if (q_(j) < lim.position_min_rad || q_(j) > lim.position_max_rad) {
        q_(j) = std::clamp(q_(j), lim.position_min_rad, lim.position_max_rad);
        v_(j) = 0.0;
        limit_clamped_ = true;
      }
    }
    if (!session_) return;
    Session& s = *session_;
    if (!holding_ && t - s.last_alive_ns > heartbeat_timeout_ns_) {
      heartbeat_lost_ = true;
      hold("heartbeat lost");
    }
    if (s.hello_done && t - last_state_ns_ >= state_period_ns_) {
      last_state_ns_ = t;
      send_state(s);
    }
    // --fault flood-after: valid joint states as fast as the socket takes them (bounded buffer).
    if (s.hello_done && faults_.flood_after != 0 && s.states_sent >= faults_.flood_after) {
      for (std::uint64_t k = 0; k < faults_.flood && s.pending.size() < (1U << 20) && !s.closed; ++k)
        send_state(s);
    }
    flush_delayed(s, t);
  }

  void send_state(Session& s) {
    if (s.mute) return;
    if (faults_.stop_states_after != 0 && s.states_sent >= faults_.stop_states_after) {
      if (s.states_sent++ == faults_.stop_states_after)
        std::fprintf(stderr, "pxi-sim: fault: joint states stop\n");
      return;
    }
    if (faults_.replay_states_after != 0 && s.states_sent >= faults_.replay_states_after &&
        !s.replay.empty()) {
      // Old frames again, byte for byte (their sequence numbers and timestamps are old).
      write(s, s.replay[s.replay_next++ % s.replay.size()]);
      ++s.frames_sent;
      return;
    }
    PxiJointState st;
    st.joint_count = static_cast<std::uint8_t>(robot_.num_joints);
    st.session_id = s.id;
    st.last_command_sequence = s.last_command_sequence;
    st.measured_timestamp_ns = now_ns();
    std::uint16_t status = 0;
    if (holding_) status |= pxi_status::kHolding;
    if (heartbeat_lost_) status |= pxi_status::kHeartbeatLost;
    if (limit_clamped_) status |= pxi_status::kLimitClamped;
    if (!holding_ && v_.cwiseAbs().maxCoeff() > 1e-9) status |= pxi_status::kMoving;
    if (command_rejected_) status |= pxi_status::kCommandRejected;
    st.status = status;
    for (int j = 0; j < robot_.num_joints; ++j) {
      st.position_rad[static_cast<std::size_t>(j)] = q_(j);
      st.velocity_rad_s[static_cast<std::size_t>(j)] = v_(j);
    }
    ++s.states_sent;
    if (faults_.nan_every != 0 && s.states_sent % faults_.nan_every == 0) {
      st.position_rad[0] = std::numeric_limits<double>::quiet_NaN();
    }
    if (faults_.glitch && s.states_sent > faults_.glitch_after &&
        s.states_sent <= faults_.glitch_after + faults_.glitch_count) {
      st.position_rad[static_cast<std::size_t>(std::min(faults_.glitch_joint, robot_.num_joints - 1))] =
          faults_.glitch_value;
      if (!s.glitch_noted) std::fprintf(stderr, "pxi-sim: fault: glitch begins\n");
      s.glitch_noted = true;
    }
    if (faults_.joint_count_after != 0 && s.states_sent > faults_.joint_count_after) {
      st.joint_count = static_cast<std::uint8_t>(
          faults_.joint_count != 0 ? faults_.joint_count : std::max(1, robot_.num_joints - 1));
    }
    // The sequence this frame will carry (send() increments first).
    s.last_state_sequence = s.tx_sequence + 1;
    const bool keep = faults_.replay_states_after != 0;
    send(s, st, keep ? &s.replay : nullptr);
    if (keep && s.replay.size() > 10) s.replay.pop_front();
  }

  template <typename Payload>
  void send(Session& s, const Payload& payload, std::deque<std::vector<std::uint8_t>>* keep = nullptr) {
    if (faults_.silent_after != 0 && s.frames_sent >= faults_.silent_after) return;
    PxiHeader h;
    h.sequence = ++s.tx_sequence;
    h.timestamp_ns = now_ns();
    if (faults_.version) h.version = *faults_.version;
    std::array<std::uint8_t, kPxiMaxFrameBytes> buf{};
    std::size_t n = encode_pxi(h, payload, buf);
    if (n == 0) return;
    ++s.frames_sent;
    if (faults_.corrupt_every != 0 && s.frames_sent % faults_.corrupt_every == 0) {
      buf[rng_() % n] ^= static_cast<std::uint8_t>(1U << (rng_() % 8));
    }
    if (faults_.truncate_every != 0 && s.frames_sent % faults_.truncate_every == 0) n /= 2;
    std::vector<std::uint8_t> bytes(buf.begin(), buf.begin() + static_cast<long>(n));
    if (keep != nullptr) keep->push_back(bytes);
    if (faults_.delay_ms > 0) {
      s.delayed.emplace_back(now_ns() + static_cast<std::uint64_t>(faults_.delay_ms) * 1'000'000ULL,
                             std::move(bytes));
    } else {
      write(s, bytes);
    }
    if (faults_.drop_after != 0 && s.frames_sent >= faults_.drop_after) {
      asio::post(io_, [this, id = s.id] {
        if (session_ && session_->id == id) close_session("fault drop-after");
      });
    }
  }

  void flush_delayed(Session& s, std::uint64_t t) {
    while (!s.delayed.empty() && s.delayed.front().first <= t) {
      write(s, s.delayed.front().second);
      s.delayed.pop_front();
    }
  }

  void write(Session& s, const std::vector<std::uint8_t>& bytes) {
    s.pending.insert(s.pending.end(), bytes.begin(), bytes.end());
    if (!s.writing) start_write(session_);
  }

  void start_write(const std::shared_ptr<Session>& s) {
    if (!s || s->pending.empty() || s->closed) return;
    s->writing = true;
    s->inflight.swap(s->pending);
    s->pending.clear();
    asio::async_write(s->socket, asio::buffer(s->inflight),
                      [this, s](const boost::system::error_code& ec, std::size_t) {
                        s->writing = false;
                        if (s->closed) return;
                        if (ec) {
                          close_session("write error");
                          return;
                        }
                        start_write(s);
                      });
  }

  asio::io_context& io_;
  std::FILE* command_log_ = nullptr;
  std::uint64_t connections_ = 0;
  const RobotModel& robot_;
  Faults faults_;
  tcp::acceptor acceptor_;
  asio::steady_timer tick_timer_;
  CubicTrajectory traj_;
  std::mt19937_64 rng_;
  std::uint32_t next_session_id_;
  std::shared_ptr<Session> session_;
  JointVec q_, v_, a_;
  std::uint64_t segment_start_ns_ = 0;
  bool holding_ = true;
  bool heartbeat_lost_ = false;
  bool limit_clamped_ = false;
  bool command_rejected_ = false;
  std::uint64_t last_state_ns_ = 0;
  std::uint64_t state_period_ns_ = 10'000'000;
  std::uint64_t heartbeat_timeout_ns_ = 300'000'000;
  std::chrono::nanoseconds tick_period_{1'000'000};
  std::chrono::steady_clock::time_point next_tick_;
  std::uint64_t decode_errors_ = 0;
  std::uint64_t rejected_commands_ = 0;
  std::uint64_t accepted_commands_ = 0;  // --fault freeze-after
  std::uint64_t freeze_start_ns_ = 0;
  bool freeze_over_ = false;
};

int run(int argc, char** argv) {
  std::string config_file;
  std::vector<Override> overrides;
  Faults faults;
  std::optional<int> listen_port;
  std::string port_file;
  std::string command_log;
  CLI::App app{kDescription, "proxguard-pxi-sim"};
  cli::init_app(app);
  cli::add_config(app, config_file, "proxguard YAML config (robot.*, link.*, controller.trajectory)")
      ->required();
  cli::add_set(app, overrides);
  app.add_option("--listen-port", listen_port, "listen on port N instead of link.pxi.port (0 = ephemeral)")
      ->type_name("N")
      ->check(cli::integer(0, 65535));
  app.add_option("--port-file", port_file, "write the bound port number to PATH once listening")
      ->type_name("PATH");
  app.add_option("--command-log", command_log,
                 "append one CSV line per command received to PATH: time_s, session, sequence, "
                 "state_sequence, accepted, hold, segment_s, q0..q(n-1)")
      ->type_name("PATH");
  const CLI::Validator fault_spec(
      [](std::string& spec) -> std::string {
        Faults scratch;
        try {
          parse_fault(spec, scratch);
        } catch (const InputError& e) {
          return e.what();
        }
        return {};
      },
      "SPEC");
  app.add_option_function<std::vector<std::string>>(
         "--fault",
         [&faults](const std::vector<std::string>& specs) {
           for (const auto& spec : specs) parse_fault(spec, faults);
         },
         "inject a fault (repeatable; SPEC below)")
      ->check(fault_spec)
      ->allow_extra_args(false);
  app.footer(kFaultHelp);
  if (const auto code = cli::parse(app, argc, argv)) return *code;

  const Config cfg = load_effective_config(config_file, overrides);
  const RobotModel robot = load_robot(cfg);  // robot.home (when set) already replaces the file's home
  const JointVec home = robot.home;

  boost::system::error_code ec;
  const auto address =
      asio::ip::make_address(cfg.link.pxi_host == "localhost" ? "127.0.0.1" : cfg.link.pxi_host, ec);
  if (ec)
    throw ConfigError("link.pxi.host = " + cfg.link.pxi_host + ": must be an IP address (or localhost)");
  const tcp::endpoint endpoint(address, static_cast<std::uint16_t>(listen_port.value_or(cfg.link.pxi_port)));

  std::unique_ptr<std::FILE, int (*)(std::FILE*)> log_file(nullptr, &std::fclose);
  if (!command_log.empty()) {
    log_file.reset(std::fopen(command_log.c_str(), "a"));
    if (!log_file) throw InputError("--command-log " + command_log + ": cannot open for appending");
  }
  asio::io_context io;
  Simulator sim(io, cfg, robot, home, endpoint, faults, log_file.get());
  asio::signal_set signals(io, SIGINT, SIGTERM);
  signals.async_wait([&](const boost::system::error_code& sig_ec, int signo) {
    if (sig_ec) return;
    std::fprintf(stderr, "pxi-sim: signal %d, exiting\n", signo);
    sim.shutdown();
    io.stop();
  });
  sim.start();
  if (!port_file.empty()) {
    const std::string tmp = port_file + ".tmp";
    {
      std::ofstream out(tmp);
      out << sim.port() << "\n";
      if (!out) throw InputError("--port-file " + port_file + ": cannot write");
    }
    std::filesystem::rename(tmp, port_file);  // atomic: readers never see a partial file
  }
  std::printf("proxguard-pxi-sim listening on %s:%u (%d joints, %s)\n", address.to_string().c_str(),
              static_cast<unsigned>(sim.port()), robot.num_joints, robot.name.c_str());
  std::fflush(stdout);
  io.run();
  return 0;
}

}  // namespace
}  // namespace proxguard

int main(int argc, char** argv) {
  try {
    return proxguard::run(argc, argv);
  } catch (const proxguard::Error& e) {
    std::fprintf(stderr, "proxguard-pxi-sim: %s\n", e.what());
    return 2;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "proxguard-pxi-sim: %s\n", e.what());
    return 1;
  }
}
