// kernel_realtime_notes on fake /sys and /proc trees: a tuned machine gives no note, each
// missing setting gives its own line naming the file and the value found.
#include <gtest/gtest.h>

#include <fstream>
#include <string>
#include <vector>

#include "pipeline/realtime.hpp"
#include "support/test_support.hpp"

namespace proxguard::daemon {
namespace {

void put(const std::filesystem::path& file, const std::string& text) {
  std::filesystem::create_directories(file.parent_path());
  std::ofstream(file) << text;
}

/// The default layout (CPUs 0 and 1 pinned) on a machine tuned as docs/operations.md says.
void tuned(const std::filesystem::path& root) {
  put(root / "sys/kernel/realtime", "1\n");
  put(root / "sys/devices/system/cpu/isolated", "0-1\n");
  put(root / "sys/devices/system/cpu/nohz_full", "0-1\n");
  for (const char* c : {"cpu0", "cpu1"})
    put(root / "sys/devices/system/cpu" / c / "cpufreq/scaling_governor", "performance\n");
  put(root / "proc/sys/kernel/sched_rt_runtime_us", "950000\n");
  put(root / "proc/sys/kernel/sched_rt_period_us", "1000000\n");
}

TEST(RealtimeNotes, TunedMachineHasNone) {
  test::TempDir dir;
  tuned(dir.path());
  EXPECT_EQ(kernel_realtime_notes(RealtimeConfig{}, dir.path()), std::vector<std::string>{});
}

TEST(RealtimeNotes, EachMissingSettingIsNamed) {
  test::TempDir dir;
  tuned(dir.path());
  std::filesystem::remove(dir.path() / "sys/kernel/realtime");
  put(dir.path() / "sys/devices/system/cpu/isolated", "1\n");
  put(dir.path() / "sys/devices/system/cpu/nohz_full", "\n");
  put(dir.path() / "sys/devices/system/cpu/cpu1/cpufreq/scaling_governor", "powersave\n");
  put(dir.path() / "proc/sys/kernel/sched_rt_runtime_us", "-1\n");
  const auto notes = kernel_realtime_notes(RealtimeConfig{}, dir.path());
  const std::vector<std::string> expected = {
      "the kernel is not PREEMPT_RT (/sys/kernel/realtime absent): wake-ups can be late by milliseconds "
      "under "
      "load",
      "pinned CPU(s) 0 not in isolcpus= (/sys/devices/system/cpu/isolated: 1)",
      "pinned CPU(s) 0,1 not in nohz_full= (/sys/devices/system/cpu/nohz_full: none)",
      "CPU 1 frequency governor is powersave, not performance",
      "RT throttling is off (sched_rt_runtime_us = -1): a runaway real-time thread can stall the machine"};
  EXPECT_EQ(notes, expected);
}

TEST(RealtimeNotes, UnpinnedThreadsNeedNoIsolationAndOddThrottlingIsReported) {
  test::TempDir dir;
  tuned(dir.path());
  put(dir.path() / "sys/devices/system/cpu/isolated", "\n");
  put(dir.path() / "proc/sys/kernel/sched_rt_runtime_us", "500000\n");
  RealtimeConfig rt;
  for (ThreadConfig* t : {&rt.capture, &rt.classify, &rt.control, &rt.link, &rt.monitor}) t->cpu = -1;
  EXPECT_EQ(
      kernel_realtime_notes(rt, dir.path()),
      std::vector<std::string>{
          "RT throttling: real-time threads may run 500000 of every 1000000 us (kernel default 950000 of "
          "1000000)"});
}

}  // namespace
}  // namespace proxguard::daemon
