// PxiLink against the real proxguard-pxi-sim process over loopback TCP: commands flow and the
// measured state moves towards the target; the simulator is killed and restarted and the link
// reports the disconnect, reconnects, drops the stale commands and the first command after the
// reconnect is built on (and accepted against) a joint state of the new session; faults
// (corruption, wrong version, delayed replies, a silent peer, NaN states) are counted and survived.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <memory>

#include "support/pxi_sim_process.hpp"

namespace proxguard {
namespace {

using namespace std::chrono_literals;
using test::command_from;
using test::drive;
using test::fresh_state;
using test::kJoints;
using test::latest;
using test::link_config;
using test::LinkThread;
using test::SimProcess;
using test::wait_for;

TEST(PxiLinkIntegration, CommandsFlowAndTheArmMovesTowardsTheTarget) {
  test::TempDir dir;
  SimProcess sim(dir, 0);
  ASSERT_TRUE(sim.started());
  LinkThread lt(link_config(sim.port()));
  PxiLink& link = lt.link();
  MeasuredJointState s0;
  ASSERT_TRUE(wait_for([&] { return fresh_state(link, s0); })) << "no joint state from the simulator";
  EXPECT_EQ(s0.joint_count, kJoints);
  EXPECT_NE(s0.status & pxi_status::kHolding, 0) << "the simulator starts holding at home";

  std::array<double, kMaxJoints> target = s0.position_rad;
  target[0] += 0.2;
  target[2] -= 0.1;
  drive(link, target, 1500ms);
  const MeasuredJointState s1 = latest(link);
  EXPECT_EQ(s1.session_id, s0.session_id);
  EXPECT_GT(s1.sequence, s0.sequence);
  EXPECT_LT(std::abs(s1.position_rad[0] - target[0]), 0.5 * std::abs(s0.position_rad[0] - target[0]));
  EXPECT_LT(std::abs(s1.position_rad[2] - target[2]), 0.5 * std::abs(s0.position_rad[2] - target[2]));
  EXPECT_EQ(s1.status & pxi_status::kCommandRejected, 0);
  EXPECT_GT(s1.last_command_sequence, 0U) << "the simulator applied our commands";

  // A command older than one cycle is dropped, not sent.
  const auto before = link.counters();
  PxiLinkCommand old = command_from(s1, target);
  old.created_ns -= 1'000'000'000ULL;
  ASSERT_TRUE(link.submit(old));
  ASSERT_TRUE(wait_for(
      [&] { return link.counters().commands_dropped_too_old == before.commands_dropped_too_old + 1; }));
  EXPECT_EQ(link.counters().commands_sent, before.commands_sent);

  const auto c = link.counters();
  EXPECT_TRUE(c.connected);
  EXPECT_EQ(c.connects, 1U);
  EXPECT_EQ(c.reconnects, 0U);
  EXPECT_GT(c.commands_sent, 20U);
  EXPECT_GT(c.states_rx, 50U);  // >= 100 Hz for 1.5 s
  EXPECT_EQ(c.sequence_gaps, 0U);
  EXPECT_GT(c.last_rtt_ns, 0U) << "heartbeats are echoed";

  // Every command sent left a record for the deadline monitor, in order, with sane times.
  PxiSentRecord rec;
  std::uint32_t last_seq = 0;
  std::uint64_t records = 0;
  std::uint64_t max_submit_to_send_ns = 0;
  std::uint64_t dropped_records = 0;
  while (link.pop_sent(rec)) {
    if (rec.not_sent != MissCause::kNone) {  // the command dropped as too old above: reported, never written
      EXPECT_EQ(rec.not_sent, MissCause::kNotSentTooOld) << "too old";
      EXPECT_EQ(rec.sent_ns, 0U);
      ++dropped_records;
      continue;
    }
    EXPECT_GT(rec.command_sequence, last_seq);
    EXPECT_GE(rec.sent_ns, rec.created_ns);
    max_submit_to_send_ns = std::max(max_submit_to_send_ns, rec.sent_ns - rec.created_ns);
    last_seq = rec.command_sequence;
    ++records;
  }
  EXPECT_EQ(records + c.sent_records_dropped, c.commands_sent);
  EXPECT_EQ(dropped_records, 1U) << "the monitor learns of every dropped command";
  std::printf(
      "figures: %llu commands, submit->socket max %.3f ms, heartbeat round trip last %.3f ms max %.3f ms\n",
      static_cast<unsigned long long>(c.commands_sent), static_cast<double>(max_submit_to_send_ns) * 1e-6,
      static_cast<double>(c.last_rtt_ns) * 1e-6, static_cast<double>(c.max_rtt_ns) * 1e-6);
  for (std::size_t k = 2; k < c.decode_errors.size(); ++k) EXPECT_EQ(c.decode_errors[k], 0U) << k;
  EXPECT_EQ(c.last_peer, "127.0.0.1:" + std::to_string(sim.port()));
  EXPECT_EQ(sim.terminate(), 0) << "SIGTERM must exit 0";
}

TEST(PxiLinkIntegration, KillAndRestartReconnectsWithoutReplayingStaleCommands) {
  test::TempDir dir;
  auto sim = std::make_unique<SimProcess>(dir, 0);
  ASSERT_TRUE(sim->started());
  const int port = sim->port();
  LinkThread lt(link_config(port));
  PxiLink& link = lt.link();
  MeasuredJointState s_old;
  ASSERT_TRUE(wait_for([&] { return fresh_state(link, s_old); }));
  std::array<double, kMaxJoints> target = s_old.position_rad;
  target[0] += 0.15;
  drive(link, target, 300ms);
  ASSERT_TRUE(link.joint_state().read(s_old));
  const std::uint32_t old_session = s_old.session_id;

  sim->kill_hard();
  ASSERT_TRUE(wait_for([&] { return !link.connected(); })) << "the link must notice the dead simulator";
  EXPECT_GE(link.counters().disconnects, 1U);
  EXPECT_EQ(link.session_id(), 0U);

  // A command computed before the crash, submitted while down: dropped.
  const auto down = link.counters();
  ASSERT_TRUE(link.submit(command_from(s_old, target)));
  ASSERT_TRUE(wait_for(
      [&] { return link.counters().commands_dropped_disconnected > down.commands_dropped_disconnected; }));

  sim = std::make_unique<SimProcess>(dir, port);
  ASSERT_TRUE(sim->started());
  MeasuredJointState s_new;
  ASSERT_TRUE(wait_for([&] { return fresh_state(link, s_new); })) << "no reconnection";
  EXPECT_NE(s_new.session_id, old_session);
  EXPECT_GE(link.counters().reconnects, 1U);
  EXPECT_EQ(s_new.last_command_sequence, 0U) << "the new PXI session has applied nothing yet";

  // The stale command (old session) is dropped by the link, never reaches the PXI.
  const auto up = link.counters();
  PxiLinkCommand stale = command_from(s_old, target);
  ASSERT_TRUE(link.submit(stale));
  ASSERT_TRUE(wait_for([&] {
    return link.counters().commands_dropped_stale_session == up.commands_dropped_stale_session + 1;
  }));
  EXPECT_EQ(link.counters().commands_sent, up.commands_sent);

  // The first command after the reconnect, built on a fresh state, is sent and accepted.
  ASSERT_TRUE(link.submit(command_from(s_new, target)));
  ASSERT_TRUE(wait_for([&] { return link.counters().commands_sent == up.commands_sent + 1; }));
  const std::uint32_t sent_seq = link.counters().last_command_sequence;
  MeasuredJointState s_after;
  ASSERT_TRUE(wait_for([&] {
    return link.joint_state().read(s_after) && s_after.last_command_sequence == sent_seq;
  })) << "the simulator did not apply the first command of the new session";
  EXPECT_EQ(s_after.status & pxi_status::kCommandRejected, 0) << "the simulator saw a stale command";
  EXPECT_EQ(s_after.session_id, s_new.session_id);
  EXPECT_EQ(sim->terminate(), 0);
}

TEST(PxiLinkIntegration, CorruptFramesAreCountedAndTheStreamResynchronises) {
  test::TempDir dir;
  SimProcess sim(dir, 0, {"--fault", "corrupt-every=7", "--fault", "truncate-every=11"});
  ASSERT_TRUE(sim.started());
  LinkThread lt(link_config(sim.port()));
  PxiLink& link = lt.link();
  ASSERT_TRUE(wait_for([&] {
    MeasuredJointState s;
    return fresh_state(link, s) && link.counters().states_rx > 60;
  }));
  const auto c = link.counters();
  EXPECT_TRUE(c.connected);
  EXPECT_GT(c.decode_errors[static_cast<std::size_t>(PxiDecodeStatus::kBadCrc)], 0U);
  EXPECT_GT(c.sequence_gaps, 0U) << "rejected frames show up as sequence gaps";
}

TEST(PxiLinkIntegration, DroppedConnectionsAreReconnectedWithBackoff) {
  test::TempDir dir;
  SimProcess sim(dir, 0, {"--fault", "drop-after=30"});  // ~0.3 s of joint states per connection
  ASSERT_TRUE(sim.started());
  LinkThread lt(link_config(sim.port()));
  PxiLink& link = lt.link();
  ASSERT_TRUE(wait_for([&] { return link.counters().reconnects >= 3; }, 10000ms));
  const auto c = link.counters();
  EXPECT_GE(c.disconnects, 3U);
  EXPECT_GE(c.io_errors, 3U);
  EXPECT_GT(c.states_rx, 3U * 20U);
  EXPECT_EQ(c.handshake_failures, 0U);
}

TEST(PxiLinkIntegration, WrongProtocolVersionNeverConnects) {
  test::TempDir dir;
  SimProcess sim(dir, 0, {"--fault", "version=2"});
  ASSERT_TRUE(sim.started());
  LinkThread lt(link_config(sim.port()));
  PxiLink& link = lt.link();
  ASSERT_TRUE(wait_for([&] {
    return link.counters().decode_errors[static_cast<std::size_t>(PxiDecodeStatus::kBadVersion)] >= 2;
  }));
  const auto c = link.counters();
  EXPECT_FALSE(c.connected);
  EXPECT_EQ(c.connects, 0U);
  EXPECT_EQ(c.states_rx, 0U);
}

TEST(PxiLinkIntegration, DelayedRepliesTakeTheLinkDown) {
  test::TempDir dir;
  // 350 ms late: the hello still arrives within connect_timeout_s (0.5 s), but every heartbeat
  // round trip exceeds heartbeat_timeout_s (0.25 s).
  SimProcess sim(dir, 0, {"--fault", "delay-ms=350"});
  ASSERT_TRUE(sim.started());
  LinkThread lt(link_config(sim.port()));
  PxiLink& link = lt.link();
  ASSERT_TRUE(wait_for([&] { return link.counters().rtt_timeouts >= 1; }));
  const auto c = link.counters();
  EXPECT_GE(c.connects, 1U);
  EXPECT_GE(c.disconnects, 1U);
  EXPECT_GT(c.max_rtt_ns, 250'000'000U);
}

TEST(PxiLinkIntegration, SilentPeerTimesOutAndNanStatesAreRejected) {
  test::TempDir dir;
  SimProcess sim(dir, 0, {"--fault", "silent-after=40", "--fault", "nan-every=5"});
  ASSERT_TRUE(sim.started());
  LinkThread lt(link_config(sim.port()));
  PxiLink& link = lt.link();
  ASSERT_TRUE(wait_for([&] { return link.counters().heartbeat_timeouts >= 1; }));
  const auto c = link.counters();
  EXPECT_GE(c.connects, 1U);
  EXPECT_GE(c.disconnects, 1U);
  EXPECT_GT(c.decode_errors[static_cast<std::size_t>(PxiDecodeStatus::kNonFinite)], 0U);
  MeasuredJointState s;
  ASSERT_TRUE(link.joint_state().read(s));
  for (int j = 0; j < s.joint_count; ++j)
    EXPECT_TRUE(std::isfinite(s.position_rad[static_cast<std::size_t>(j)]));
}

}  // namespace
}  // namespace proxguard
