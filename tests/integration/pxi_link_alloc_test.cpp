// The link thread allocates nothing in steady state: with commands flowing at
// 30 Hz, joint states at 100 Hz and heartbeats at 20 Hz against the real simulator, the whole
// test process (link thread and the test thread acting as the control thread) makes no heap
// allocation over a 1.5 s window after warm-up.
#include <array>
#include <thread>

#include "support/alloc_counter.hpp"
#include "support/pxi_sim_process.hpp"

namespace proxguard {
namespace {

using namespace std::chrono_literals;

TEST(PxiLinkAllocation, SteadyStateLinkThreadDoesNotAllocate) {
  if (!test::kAllocCounterAvailable) GTEST_SKIP() << "allocation counting is off under sanitizers";
  test::TempDir dir;
  test::SimProcess sim(dir, 0);
  ASSERT_TRUE(sim.started());
  test::LinkThread lt(test::link_config(sim.port()));
  PxiLink& link = lt.link();
  MeasuredJointState s0;
  ASSERT_TRUE(test::wait_for([&] { return test::fresh_state(link, s0); }));
  std::array<double, kMaxJoints> target = s0.position_rad;
  target[0] += 0.3;
  test::drive(link, target, 600ms);  // warm-up: every handler type has run at least once
  const auto before = link.counters();

  long allocations = -1;
  int submitted = 0;
  {
    test::AllocationScope scope;
    const auto end = std::chrono::steady_clock::now() + 1500ms;
    while (std::chrono::steady_clock::now() < end) {
      MeasuredJointState s;
      if (link.connected() && link.joint_state().read(s) && s.session_id == link.session_id()) {
        submitted += link.submit(test::command_from(s, target)) ? 1 : 0;
      }
      std::this_thread::sleep_for(33ms);
    }
    allocations = scope.count();
  }
  const auto after = link.counters();
  EXPECT_GT(submitted, 20);
  EXPECT_GT(after.commands_sent - before.commands_sent, 20U);
  EXPECT_GT(after.states_rx - before.states_rx, 50U);
  EXPECT_GT(after.frames_tx - after.commands_sent, before.frames_tx - before.commands_sent)
      << "heartbeats were sent in the window";
  EXPECT_EQ(after.reconnects, 0U);
  EXPECT_EQ(allocations, 0) << "heap allocations during steady-state link operation";
}

}  // namespace
}  // namespace proxguard
