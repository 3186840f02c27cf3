// Soak (ctest label `soak`, outside the default suite): the real proxguardd process with the sim
// source at sensor.sim.rate 0 (frames as fast as the pipeline takes them) against a real
// proxguard-pxi-sim process, for 108,000 processed frames (one hour of Kinect frames at 30 FPS;
// PROXGUARD_SOAK_FRAMES overrides, e.g. for the shorter LeakSanitizer run in the ASan build).
// Asserts:
//   - resident memory (VmRSS of /proc/<pid>/status) grows by less than 1 MB between the
//     warm-up sample (after kWarmupFrames, or half the run if that is shorter) and the end
//     (not in a sanitizer build: ASan's
//     quarantine keeps freed blocks, e.g. of the status requests, resident; LeakSanitizer at
//     exit is the leak check there);
//   - the counters of the control socket's status JSON are consistent while running
//     (0 <= received - processed - dropped <= frames in flight, which the pool bounds) and exactly
//     after the daemon stopped (its final "summary: R frames received, P processed, D dropped;
//     ..." log line: R = P + D + the frames in flight);
//   - no deadline miss (monitor.budget_ms) and no PXI reconnect when PROXGUARD_SOAK_DEDICATED=1
//     (a real-time machine; on a shared one both are scheduling effects and only reported);
//   - SIGTERM -> exit status 0 (under AddressSanitizer, LeakSanitizer runs at exit and turns a
//     leak into a non-zero status, so the same assertion is the leak check).
// The figures go to stdout (and docs/reliability.md).
#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <functional>
#include <regex>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "support/ctl_client.hpp"
#include "support/process.hpp"
#include "support/sanitizer_detect.hpp"
#include "support/test_support.hpp"

namespace proxguard {
namespace {

using namespace std::chrono_literals;

constexpr std::uint64_t kWarmupFrames = 3000;
constexpr std::uint64_t kPoolBound = 64;  // frames that can be in flight (pool + rings), generous

long vm_rss_kb(pid_t pid) {
  std::ifstream in("/proc/" + std::to_string(pid) + "/status");
  std::string line;
  while (std::getline(in, line)) {
    if (line.rfind("VmRSS:", 0) == 0) return std::strtol(line.c_str() + 6, nullptr, 10);
  }
  return -1;
}

std::string read_file(const std::filesystem::path& p) {
  std::ifstream in(p);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

std::optional<nlohmann::json> daemon_status(const std::filesystem::path& socket) {
  test::LineClient c(socket);
  if (!c.connected() || !c.send("{\"cmd\":\"status\"}\n")) return std::nullopt;
  const auto line = c.read_line(5000);
  if (!line) return std::nullopt;
  auto j = nlohmann::json::parse(*line, nullptr, false);
  if (j.is_discarded() || !j.value("ok", false)) return std::nullopt;
  return j.at("status");
}

TEST(Soak, FramesThroughSimAndPxiSimMemoryStableCountersConsistent) {
  std::uint64_t total = 108'000;
  if (const char* env = std::getenv("PROXGUARD_SOAK_FRAMES")) total = std::strtoull(env, nullptr, 10);
  // The warm-up sample is taken after kWarmupFrames, or half way through a shorter run (the
  // LeakSanitizer run, where the growth is not asserted).
  const std::uint64_t warmup = std::min<std::uint64_t>(kWarmupFrames, total / 2);
  ASSERT_GT(warmup, 0u) << "PROXGUARD_SOAK_FRAMES must be at least 2";
  test::TempDir dir;
  const std::string config = (test::source_dir() / "config/proxguard.yaml").string();
  const auto port_file = dir.path() / "pxi-port";
  test::Process pxi(
      {PROXGUARD_PXI_SIM_PATH, "--config", config, "--listen-port", "0", "--port-file", port_file.string()},
      dir.path() / "pxi.log");
  int port = 0;
  ASSERT_TRUE(test::wait_for(
      [&] {
        std::ifstream in(port_file);
        return static_cast<bool>(in >> port);
      },
      30s));
  const auto socket = dir.path() / "ctl.sock";
  const auto log = dir.path() / "proxguardd.log";
  const auto t0 = std::chrono::steady_clock::now();
  test::Process daemon(
      {PROXGUARD_DAEMON_PATH, "--config", config, "--set", "realtime.policy=warn", "--set",
       "realtime.lock_memory=false", "--set", "sensor.source=sim", "--set", "sensor.sim.rate=0", "--set",
       "control.socket=" + socket.string(), "--set", "link.pxi.host=127.0.0.1", "--set",
       "link.pxi.port=" + std::to_string(port), "--log-level", "info"},
      log);
  ASSERT_GT(daemon.pid(), 0);

  nlohmann::json st;
  auto processed = [&] { return st["frames"]["processed"].get<std::uint64_t>(); };
  std::uint64_t worst_in_flight = 0;
  bool consistent = true;
  auto poll_until = [&](std::uint64_t frames, std::chrono::seconds timeout) {
    return test::wait_for(
        [&] {
          const auto s = daemon_status(socket);
          if (!s) return false;
          st = *s;
          const auto r = st["frames"]["received"].get<std::uint64_t>();
          const auto p = st["frames"]["processed"].get<std::uint64_t>();
          const auto d = st["frames"]["dropped"].get<std::uint64_t>();
          // Read in one snapshot but not atomically: processed/dropped may run ahead of the
          // received value by the frames counted between the loads; allow the pool bound both ways.
          const std::int64_t in_flight = static_cast<std::int64_t>(r) - static_cast<std::int64_t>(p + d);
          if (in_flight < -static_cast<std::int64_t>(kPoolBound) ||
              in_flight > static_cast<std::int64_t>(kPoolBound))
            consistent = false;
          if (in_flight > 0 && static_cast<std::uint64_t>(in_flight) > worst_in_flight)
            worst_in_flight = static_cast<std::uint64_t>(in_flight);
          return p >= frames;
        },
        timeout, 200ms);
  };
  ASSERT_TRUE(poll_until(warmup, 600s)) << "no warm-up; daemon log:\n" << read_file(log);
  const long rss_warm_kb = vm_rss_kb(daemon.pid());
  const auto warm_status = st;
  ASSERT_TRUE(poll_until(total, 36000s)) << "stopped early; daemon log:\n" << read_file(log);
  const long rss_end_kb = vm_rss_kb(daemon.pid());
  const auto t_end = std::chrono::steady_clock::now();
  const auto end_status = st;
  const int exit_status = daemon.terminate(60s);
  const std::string text = read_file(log);

  const double wall_s = std::chrono::duration<double>(t_end - t0).count();
  std::printf("soak: %llu frames processed in %.1f s (%.0f frames/s), received %llu, dropped %llu\n",
              static_cast<unsigned long long>(processed()), wall_s, static_cast<double>(processed()) / wall_s,
              static_cast<unsigned long long>(end_status["frames"]["received"].get<std::uint64_t>()),
              static_cast<unsigned long long>(end_status["frames"]["dropped"].get<std::uint64_t>()));
  std::printf("soak: VmRSS %ld kB after %llu frames, %ld kB at the end (growth %ld kB)\n", rss_warm_kb,
              static_cast<unsigned long long>(warm_status["frames"]["processed"].get<std::uint64_t>()),
              rss_end_kb, rss_end_kb - rss_warm_kb);
  std::printf("soak: deadline misses %llu (budget %.1f ms), latency p50 %s p99 %s p999 %s max %s us\n",
              static_cast<unsigned long long>(end_status["deadline"]["misses"].get<std::uint64_t>()),
              end_status["deadline"]["budget_ms"].get<double>(),
              end_status["latency_us"]["p50"].dump().c_str(), end_status["latency_us"]["p99"].dump().c_str(),
              end_status["latency_us"]["p999"].dump().c_str(),
              end_status["latency_us"]["max"].dump().c_str());
  std::printf("soak: link reconnects %s errors %s; worst in flight %llu\n",
              end_status["link"]["reconnects"].dump().c_str(), end_status["link"]["errors"].dump().c_str(),
              static_cast<unsigned long long>(worst_in_flight));

  // The daemon's warnings and errors (what a deadline miss or a link error was).
  {
    std::istringstream lines(text);
    std::string line;
    int shown = 0;
    while (std::getline(lines, line) && shown < 40) {
      const bool black_box = line.find("   frame ") != std::string::npos;  // the hold's cycle records
      if (!black_box &&
          (line.find(" warning ") != std::string::npos || line.find(" error ") != std::string::npos ||
           line.find(" critical ") != std::string::npos)) {
        std::printf("daemon: %s\n", line.c_str());
        ++shown;
      }
    }
  }
  EXPECT_GT(rss_warm_kb, 0);
  if (!PROXGUARD_TEST_ASAN && !PROXGUARD_TEST_TSAN) {
    EXPECT_LT(rss_end_kb - rss_warm_kb, 1024) << "resident memory grew by more than 1 MB";
  } else {
    std::printf("soak: VmRSS growth not asserted in a sanitizer build (allocator quarantine)\n");
  }
  EXPECT_TRUE(consistent) << "received - processed - dropped outside [-" << kPoolBound << ", " << kPoolBound
                          << "]";
  // Deadline misses: on a dedicated real-time machine (PROXGUARD_SOAK_DEDICATED=1: SCHED_FIFO
  // threads on isolated CPUs) any miss is the software's and fails the soak. On a shared
  // machine without real-time priorities a miss can be the scheduler's (a thread descheduled for
  // tens of ms); they are reported (count, p99, max) but not asserted.
  const char* dedicated = std::getenv("PROXGUARD_SOAK_DEDICATED");
  // Likewise the link: the PXI simulator is an ordinary process here, and a 0.3 s scheduling gap
  // (link.heartbeat_timeout_s) is a reconnect.
  if (dedicated != nullptr && std::string(dedicated) == "1") {
    EXPECT_EQ(end_status["deadline"]["misses"].get<std::uint64_t>(), 0u);
    EXPECT_EQ(end_status["link"]["reconnects"].get<std::uint64_t>(), 0u);
  }
  EXPECT_TRUE(end_status["link"]["connected"].get<bool>() ||
              end_status["link"]["reconnects"].get<std::uint64_t>() > 0);
  EXPECT_EQ(exit_status, 0) << "daemon log:\n" << text.substr(text.size() > 20000 ? text.size() - 20000 : 0);
  const std::regex stopped(
      R"(summary: (\d+) frames received, (\d+) processed, (\d+) dropped; .* deadline misses: (\d+))");
  std::smatch m;
  ASSERT_TRUE(std::regex_search(text, m, stopped)) << "no final counters in the log";
  const auto r = std::stoull(m[1]), p = std::stoull(m[2]), d = std::stoull(m[3]);
  // Frames captured but not yet through the controller when the pipeline stopped are neither
  // processed nor dropped: at most the frames in flight (pool + rings).
  std::printf("soak: final received %llu, processed %llu + dropped %llu = %llu (in flight at stop %llu)\n", r,
              p, d, p + d, r - (p + d));
  EXPECT_GE(r, p + d);
  EXPECT_LE(r - (p + d), kPoolBound);
  EXPECT_GE(p, total);
}

}  // namespace
}  // namespace proxguard
