// proxguard-pxi-sim's own safety behaviour, driven by a raw protocol client (plain POSIX socket
// plus the library encoder/decoder): it holds on its own when heartbeats stop, clamps targets to
// the joint limits, rejects commands of another session or naming a state it never sent, and
// rejects bad command lines.
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <poll.h>
#include <sys/socket.h>

#include <fcntl.h>

#include <cmath>
#include <cstring>
#include <deque>
#include <optional>

#include "support/pxi_sim_process.hpp"

namespace proxguard {
namespace {

using namespace std::chrono_literals;

class RawClient {
 public:
  explicit RawClient(int port) {
    fd_ = ::socket(AF_INET, SOCK_STREAM, 0);
    sockaddr_in addr{};
    addr.sin_family = AF_INET;
    addr.sin_port = htons(static_cast<std::uint16_t>(port));
    addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    connected_ = ::connect(fd_, reinterpret_cast<const sockaddr*>(&addr), sizeof(addr)) == 0;
  }
  ~RawClient() { ::close(fd_); }
  RawClient(const RawClient&) = delete;
  RawClient& operator=(const RawClient&) = delete;
  [[nodiscard]] bool connected() const { return connected_; }

  template <typename Payload>
  std::uint32_t send(const Payload& p) {
    PxiHeader h;
    h.sequence = ++seq_;
    h.timestamp_ns = PxiLink::now_ns();
    std::array<std::uint8_t, kPxiMaxFrameBytes> buf{};
    const std::size_t n = encode_pxi(h, p, buf);
    EXPECT_EQ(::send(fd_, buf.data(), n, MSG_NOSIGNAL), static_cast<ssize_t>(n));
    return h.sequence;
  }

  /// Next decoded message of `type` within `timeout` (other types are skipped).
  std::optional<PxiMessage> next(PxiMessageType type, std::chrono::milliseconds timeout = 2000ms) {
    const auto deadline = std::chrono::steady_clock::now() + timeout;
    for (;;) {
      while (!queue_.empty()) {
        const PxiMessage m = queue_.front();
        queue_.pop_front();
        if (m.header.type == type) return m;
      }
      const auto left =
          std::chrono::duration_cast<std::chrono::milliseconds>(deadline - std::chrono::steady_clock::now());
      if (left.count() <= 0) return std::nullopt;
      pollfd pfd{fd_, POLLIN, 0};
      if (::poll(&pfd, 1, static_cast<int>(left.count())) <= 0) return std::nullopt;
      std::array<std::uint8_t, 1024> buf{};
      const ssize_t n = ::recv(fd_, buf.data(), buf.size(), 0);
      if (n <= 0) return std::nullopt;
      std::span<const std::uint8_t> chunk(buf.data(), static_cast<std::size_t>(n));
      PxiMessage m;
      while (!chunk.empty()) {
        chunk = chunk.subspan(decoder_.feed(chunk));
        PxiDecodeStatus st;
        while ((st = decoder_.poll(m)) != PxiDecodeStatus::kNeedMore) {
          if (st == PxiDecodeStatus::kOk) queue_.push_back(m);
        }
      }
    }
  }

  /// Hello exchange; returns the PXI session id (0 on failure).
  std::uint32_t handshake() {
    PxiHello h;
    h.role = PxiRole::kController;
    h.joint_count = test::kJoints;
    send(h);
    const auto reply = next(PxiMessageType::kHello);
    return reply ? reply->hello.session_id : 0U;
  }

 private:
  int fd_ = -1;
  bool connected_ = false;
  std::deque<PxiMessage> queue_;
  std::uint32_t seq_ = 0;
  PxiStreamDecoder decoder_;
};

PxiCommand track(std::uint32_t session, const PxiMessage& state, int joint, double target,
                 double duration_s) {
  PxiCommand c;
  c.mode = PxiMode::kTrack;
  c.joint_count = test::kJoints;
  c.session_id = session;
  c.state_sequence = state.header.sequence;
  c.segment_duration_s = duration_s;
  c.position_rad = state.joint_state.position_rad;
  c.position_rad[static_cast<std::size_t>(joint)] = target;
  return c;
}

TEST(PxiSim, HoldsOnItsOwnWhenHeartbeatsStop) {
  test::TempDir dir;
  test::SimProcess sim(dir, 0);
  ASSERT_TRUE(sim.started());
  RawClient client(sim.port());
  ASSERT_TRUE(client.connected());
  const std::uint32_t session = client.handshake();
  ASSERT_NE(session, 0U);
  const auto s0 = client.next(PxiMessageType::kJointState);
  ASSERT_TRUE(s0);
  // A slow 3 s move of the shoulder pitch towards 1.9 rad, then silence.
  client.send(track(session, *s0, 1, 1.9, 3.0));
  bool moving = false;
  for (int i = 0; i < 20 && !moving; ++i) {
    const auto s = client.next(PxiMessageType::kJointState);
    ASSERT_TRUE(s);
    moving = (s->joint_state.status & pxi_status::kMoving) != 0 && s->joint_state.velocity_rad_s[1] > 0.0;
  }
  EXPECT_TRUE(moving);
  std::optional<PxiMessage> held;
  for (int i = 0; i < 300; ++i) {  // 3 s of states at 100 Hz
    held = client.next(PxiMessageType::kJointState);
    ASSERT_TRUE(held);
    if ((held->joint_state.status & pxi_status::kHeartbeatLost) != 0) break;
  }
  ASSERT_NE(held->joint_state.status & pxi_status::kHeartbeatLost, 0)
      << "no hold after the heartbeat stopped";
  EXPECT_NE(held->joint_state.status & pxi_status::kHolding, 0);
  // After braking, the arm stands still short of the target: take the last two of the next
  // 0.8 s of states (read as they come, so they are current).
  std::optional<PxiMessage> a;
  std::optional<PxiMessage> b;
  for (int i = 0; i < 80; ++i) {
    a = b;
    b = client.next(PxiMessageType::kJointState);
    ASSERT_TRUE(b);
  }
  ASSERT_TRUE(a && b);
  EXPECT_EQ(b->joint_state.velocity_rad_s[1], 0.0);
  EXPECT_EQ(a->joint_state.position_rad[1], b->joint_state.position_rad[1]);
  EXPECT_LT(b->joint_state.position_rad[1], 1.9);
  EXPECT_GT(b->joint_state.position_rad[1], s0->joint_state.position_rad[1]);
}

TEST(PxiSim, ClampsTargetsToTheJointLimits) {
  test::TempDir dir;
  test::SimProcess sim(dir, 0);
  ASSERT_TRUE(sim.started());
  RawClient client(sim.port());
  ASSERT_TRUE(client.connected());
  const std::uint32_t session = client.handshake();
  ASSERT_NE(session, 0U);
  constexpr double kPitchMax = 2.0944;  // config/robots/ss-arm-1.yaml, joint 2
  bool clamped_flag = false;
  double last = 0.0;
  double highest = -10.0;
  // Commands towards 5 rad (beyond the limit) at ~30 Hz, 0.1 s segments, for up to 6 s.
  for (int i = 0; i < 180 && last < kPitchMax - 0.01; ++i) {
    const auto s = client.next(PxiMessageType::kJointState);
    ASSERT_TRUE(s);
    clamped_flag = clamped_flag || (s->joint_state.status & pxi_status::kLimitClamped) != 0;
    last = s->joint_state.position_rad[1];
    highest = std::max(highest, last);
    client.send(track(session, *s, 1, 5.0, 0.1));
    std::this_thread::sleep_for(25ms);
  }
  EXPECT_TRUE(clamped_flag);
  EXPECT_LE(highest, kPitchMax);
  EXPECT_GE(last, kPitchMax - 0.01) << "the joint should have reached its limit";
}

TEST(PxiSim, RejectsCommandsOfAnotherSessionOrAnUnsentState) {
  test::TempDir dir;
  test::SimProcess sim(dir, 0);
  ASSERT_TRUE(sim.started());
  RawClient client(sim.port());
  ASSERT_TRUE(client.connected());
  const std::uint32_t session = client.handshake();
  ASSERT_NE(session, 0U);
  const auto s0 = client.next(PxiMessageType::kJointState);
  ASSERT_TRUE(s0);

  client.send(track(session + 1, *s0, 0, 0.5, 0.1));  // another session
  auto s = client.next(PxiMessageType::kJointState);
  for (int i = 0; i < 20 && s && (s->joint_state.status & pxi_status::kCommandRejected) == 0; ++i) {
    s = client.next(PxiMessageType::kJointState);
  }
  ASSERT_TRUE(s);
  EXPECT_NE(s->joint_state.status & pxi_status::kCommandRejected, 0);
  EXPECT_EQ(s->joint_state.last_command_sequence, 0U);

  PxiCommand future = track(session, *s0, 0, 0.5, 0.1);
  future.state_sequence = 1'000'000;  // a state the PXI never sent
  client.send(future);
  for (int i = 0; i < 10; ++i) s = client.next(PxiMessageType::kJointState);
  ASSERT_TRUE(s);
  EXPECT_NE(s->joint_state.status & pxi_status::kCommandRejected, 0);
  EXPECT_EQ(s->joint_state.last_command_sequence, 0U);

  const std::uint32_t good = client.send(track(session, *s, 0, 0.5, 0.1));
  bool applied = false;
  for (int i = 0; i < 30 && !applied; ++i) {
    s = client.next(PxiMessageType::kJointState);
    ASSERT_TRUE(s);
    applied = s->joint_state.last_command_sequence == good;
  }
  EXPECT_TRUE(applied);
  EXPECT_EQ(s->joint_state.status & pxi_status::kCommandRejected, 0);
}

// Runs proxguard-pxi-sim with `extra` to its exit; its exit code (-1 when it did not exit).
int run_sim(const std::vector<std::string>& extra) {
  std::vector<std::string> args = {PROXGUARD_PXI_SIM_PATH};
  args.insert(args.end(), extra.begin(), extra.end());
  const test::TempDir dir;
  test::Process sim(args, dir.path() / "pxi-sim.log");
  return sim.wait(60000ms);
}

TEST(PxiSim, CommandLine) {
  const std::string cfg = (test::source_dir() / "config/proxguard.yaml").string();
  EXPECT_EQ(run_sim({"--help"}), 0);
  EXPECT_EQ(run_sim({}), 2) << "--config is required";
  EXPECT_EQ(run_sim({"--config", cfg, "--fault", "explode=1"}), 2);
  EXPECT_EQ(run_sim({"--config", cfg, "--fault", "delay-ms=-3"}), 2);
  EXPECT_EQ(run_sim({"--config", cfg, "--bogus"}), 2);
  EXPECT_EQ(run_sim({"--config", cfg, "--set", "link.pxi.port=0"}), 2) << "config validation applies";
}

}  // namespace
}  // namespace proxguard
