// The operator's view of a real proxguardd (sim source) and a real proxguard-pxi-sim: a real
// Prometheus scrapes the metrics port and its HTTP API returns the daemon's values; promtool
// accepts the daemon's exposition; the metrics port resists abuse (connection flood, descriptor
// exhaustion, a port taken by another process); a flapping PXI link gives few log lines with
// repeat counts.
#include <arpa/inet.h>
#include <dirent.h>
#include <netinet/in.h>
#include <sys/resource.h>
#include <sys/socket.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <thread>

#include "support/cell.hpp"
#include "support/tcp.hpp"

namespace proxguard::test {
namespace {

/// Body of `curl -s URL` (empty when curl fails).
std::string curl(const TempDir& dir, const std::string& url) {
  static int n = 0;
  const auto out = dir.path() / ("curl-" + std::to_string(++n) + ".out");
  Process p({"/usr/bin/curl", "-s", "--max-time", "10", url}, out);
  if (p.wait(20000ms) != 0) return {};
  std::ifstream in(out);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

std::string metrics_of(const Cell& cell, int port) {
  return curl(cell.dir(), "http://127.0.0.1:" + std::to_string(port) + "/metrics");
}

/// The value of the sample line starting with `series` + " " in an exposition, or NaN.
double sample_value(const std::string& text, const std::string& series) {
  std::istringstream in(text);
  for (std::string line; std::getline(in, line);) {
    if (line.rfind(series + " ", 0) == 0) return std::stod(line.substr(series.size() + 1));
  }
  return std::nan("");
}

bool have_program(const std::string& name) {
  return std::system(("command -v " + name + " > /dev/null 2>&1").c_str()) == 0;
}

/// utime + stime in clock ticks of the task of `pid` whose comm is `name` (the whole process
/// when `name` is empty); -1 when absent.
long cpu_ticks(pid_t pid, const std::string& name) {
  const auto read_ticks = [](const std::string& stat_path) {
    std::ifstream stat(stat_path);
    std::string line;
    std::getline(stat, line);
    if (line.empty()) return -1L;
    std::istringstream rest(line.substr(line.rfind(')') + 2));
    std::string f;
    long ticks = 0;
    for (int i = 3; i <= 15 && rest >> f; ++i) {
      if (i == 14 || i == 15) ticks += std::stol(f);
    }
    return ticks;
  };
  const std::string base = "/proc/" + std::to_string(pid);
  if (name.empty()) return read_ticks(base + "/stat");
  DIR* d = ::opendir((base + "/task").c_str());
  if (d == nullptr) return -1;
  long ticks = -1;
  while (const dirent* e = ::readdir(d)) {
    if (e->d_name[0] == '.') continue;
    std::ifstream comm(base + "/task/" + e->d_name + "/comm");
    std::string c;
    std::getline(comm, c);
    if (c == name) ticks = read_ticks(base + "/task/" + e->d_name + "/stat");
  }
  ::closedir(d);
  return ticks;
}

int open_fds(pid_t pid) {
  int n = 0;
  if (DIR* d = ::opendir(("/proc/" + std::to_string(pid) + "/fd").c_str())) {
    while (const dirent* e = ::readdir(d)) {
      if (e->d_name[0] != '.') ++n;
    }
    ::closedir(d);
  }
  return n;
}

CellOptions metrics_cell(int port, std::vector<std::string> extra = {}) {
  CellOptions o;
  o.daemon_sets = {"sensor.sim.loop=true", "metrics.enabled=true", "metrics.port=" + std::to_string(port)};
  o.daemon_sets.insert(o.daemon_sets.end(), extra.begin(), extra.end());
  return o;
}

// A real Prometheus scrapes the daemon every 0.5 s; its query API returns up == 1 and the
// daemon's own values (build info, frames, cap entries, the hold counter and reason after an
// operator hold). promtool accepts the exposition the daemon serves.
TEST(DaemonMetrics, RealPrometheusScrapesTheDaemon) {
  if (!have_program("prometheus") || !have_program("promtool")) {
    GTEST_SKIP() << "prometheus / promtool not installed (Debian package prometheus, tools/install-deps)";
  }
  const int port = free_tcp_port();
  Cell cell(metrics_cell(port, {"sensor.sim.loop=false"}));  // the scenario: normal -> cap -> normal
  ASSERT_TRUE(cell.wait_status([](const nlohmann::json& s) { return s["mode"] == "cap"; }, 30s))
      << cell.daemon().log();

  const std::string text = metrics_of(cell, port);
  ASSERT_FALSE(text.empty()) << cell.daemon().log();
  const auto file = cell.dir().path() / "exposition.txt";
  std::ofstream(file) << text;
  const auto lint = cell.dir().path() / "promtool.out";
  const int rc =
      std::system(("promtool check metrics < " + file.string() + " > " + lint.string() + " 2>&1").c_str());
  std::ifstream lin(lint);
  std::stringstream lint_buf;
  lint_buf << lin.rdbuf();
  const std::string lint_text = lint_buf.str();
  EXPECT_EQ(rc, 0) << lint_text << text;
  EXPECT_EQ(lint_text, "") << text;
  EXPECT_GE(sample_value(text, "proxguard_cap_entries_total"), 1.0) << text;
  EXPECT_FALSE(std::isnan(sample_value(text, "proxguard_obstacle_distance_meters"))) << text;
  EXPECT_NE(text.find("proxguard_cylinder_obstacle_distance_meters{cylinder=\"0\",name=\""),
            std::string::npos)
      << text;
  // The pipeline's latencies (a few hundred us) are resolved: not all in the first bucket.
  const double first = sample_value(text, "proxguard_latency_seconds_bucket{le=\"0.0001\"}");
  const double count = sample_value(text, "proxguard_latency_seconds_count");
  EXPECT_GT(count, 0.0) << text;
  EXPECT_LT(first, count) << text;

  const int prom_port = free_tcp_port();
  const auto cfg = cell.dir().path() / "prometheus.yml";
  std::ofstream(cfg) << "global:\n  scrape_interval: 500ms\n  scrape_timeout: 400ms\n"
                     << "scrape_configs:\n  - job_name: proxguard\n    static_configs:\n"
                     << "      - targets: ['127.0.0.1:" << port << "']\n";
  Process prom({"/usr/bin/prometheus", "--config.file=" + cfg.string(),
                "--storage.tsdb.path=" + (cell.dir().path() / "tsdb").string(),
                "--web.listen-address=127.0.0.1:" + std::to_string(prom_port), "--log.level=warn"},
               cell.dir().path() / "prometheus.log");
  const std::string api = "http://127.0.0.1:" + std::to_string(prom_port) + "/api/v1/query?query=";
  // The value of an instant query's first result, or NaN.
  const auto query = [&](const std::string& q) {
    const auto j = nlohmann::json::parse(curl(cell.dir(), api + q), nullptr, false);
    if (j.is_discarded() || j.value("status", "") != "success") return std::nan("");
    const auto& r = j["data"]["result"];
    if (!r.is_array() || r.empty()) return std::nan("");
    return std::stod(r[0]["value"][1].get<std::string>());
  };
  EXPECT_TRUE(wait_for([&] { return query("up%7Bjob%3D%22proxguard%22%7D") == 1.0; }, 30000ms, 200ms))
      << prom.log();
  EXPECT_TRUE(wait_for([&] { return query("proxguard_frames_received_total") > 0.0; }, 10000ms, 200ms));
  EXPECT_EQ(query("proxguard_build_info%7Bversion%3D%220.1.0%22%7D"), 1.0);
  EXPECT_GE(query("proxguard_cap_entries_total"), 1.0);
  EXPECT_GT(query("process_start_time_seconds"), 1.6e9);

  // Operator hold: the hold counter and the reason gauge follow, as Prometheus sees them.
  ASSERT_TRUE(cell.request({{"cmd", "hold"}}).value("ok", false));
  EXPECT_TRUE(wait_for([&] { return query("proxguard_hold_reason%7Breason%3D%22operator%22%7D") == 1.0; },
                       10000ms, 200ms))
      << metrics_of(cell, port);
  EXPECT_GE(query("proxguard_holds_total"), 1.0);
  EXPECT_EQ(query("proxguard_hold_reason%7Breason%3D%22none%22%7D"), 0.0);
  prom.terminate(10000ms);
}

/// GET /metrics over a raw loopback connection (no child process: fast enough to scrape in a
/// loop); the whole response, or empty when the connection fails.
std::string scrape(int port) {
  const int fd = tcp_connect(port);
  if (fd < 0) return {};
  const std::string request = "GET /metrics HTTP/1.1\r\nHost: 127.0.0.1\r\nConnection: close\r\n\r\n";
  if (::send(fd, request.data(), request.size(), MSG_NOSIGNAL) != static_cast<ssize_t>(request.size())) {
    ::close(fd);
    return {};
  }
  std::string out;
  char buf[4096];
  for (ssize_t n; (n = ::recv(fd, buf, sizeof buf, 0)) > 0;) out.append(buf, static_cast<std::size_t>(n));
  ::close(fd);
  return out;
}

// The metrics thread serves while the control socket's thread rewrites the configuration
// (set, reload): the metrics read only what was fixed at start and the pipeline's atomics, never
// the configuration being replaced (under ThreadSanitizer this was a data race on the sensor's
// name). Every scrape is whole and names the sensor; every change is applied.
TEST(DaemonMetrics, ScrapesWhileTheConfigurationChangesSeeTheSensorAndEveryChangeApplies) {
  const int port = free_tcp_port();
  Cell cell(metrics_cell(port));
  ASSERT_TRUE(cell.wait_status([](const nlohmann::json& s) { return s["mode"] != "starting"; }, 30s))
      << cell.daemon().log();
  const std::string name = cell.status()["sensors"][0]["name"].get<std::string>();
  std::atomic<bool> done{false};
  std::atomic<int> scrapes{0}, whole{0};
  std::thread scraper([&] {
    while (!done.load()) {
      const std::string r = scrape(port);
      scrapes.fetch_add(1);
      if (r.find("proxguard_sensor_connected{sensor=\"" + name + "\"}") != std::string::npos &&
          r.find("proxguard_build_info") != std::string::npos)
        whole.fetch_add(1);
    }
  });
  int applied = 0;
  std::string failure;  // a request that throws (the daemon gone) must still join the scraper
  try {
    for (int i = 0; i < 20; ++i) {
      const double kshp = 1.0 + 0.05 * (i % 8);
      if (cell.request({{"cmd", "set"}, {"key", "perception.kshp"}, {"value", kshp}}).value("ok", false))
        ++applied;
      if (cell.request({{"cmd", "reload"}}).value("ok", false)) ++applied;
    }
  } catch (const std::exception& e) {
    failure = e.what();
  }
  done.store(true);
  scraper.join();
  EXPECT_EQ(failure, "") << cell.daemon().log();
  EXPECT_EQ(applied, 40) << cell.daemon().log();
  EXPECT_GE(scrapes.load(), 1);
  EXPECT_EQ(whole.load(), scrapes.load()) << cell.daemon().log();
  EXPECT_TRUE(cell.daemon().alive()) << cell.daemon().log();
}

// A local process already listens on the metrics port: by default the daemon warns and runs
// without metrics (the robot is controlled as usual); with metrics.required: true it refuses
// to start (exit 1, naming the port) before the link comes up.
TEST(DaemonMetrics, BusyPortIsAWarningUnlessRequired) {
  const int blocker = ::socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  ASSERT_EQ(::bind(blocker, reinterpret_cast<const sockaddr*>(&addr), sizeof(addr)), 0);
  ASSERT_EQ(::listen(blocker, 4), 0);
  socklen_t len = sizeof(addr);
  ::getsockname(blocker, reinterpret_cast<sockaddr*>(&addr), &len);
  const int port = ntohs(addr.sin_port);
  {
    Cell cell(metrics_cell(port));
    ASSERT_TRUE(cell.wait_status([](const nlohmann::json& s) { return s["mode"] == "normal"; }, 30s))
        << cell.daemon().log();
    EXPECT_TRUE(cell.daemon().alive());
    const std::string log = cell.daemon().log();
    EXPECT_NE(log.find("metrics.port " + std::to_string(port)), std::string::npos) << log;
    EXPECT_NE(log.find("running without them (metrics.required: false)"), std::string::npos) << log;
    cell.daemon().signal(SIGTERM);
    EXPECT_EQ(cell.daemon().wait(10s), 0) << cell.daemon().log();
  }
  {
    CellOptions o = metrics_cell(port, {"metrics.required=true"});
    Cell cell(o);
    EXPECT_EQ(cell.daemon().wait(20s), 1) << cell.daemon().log();
    const std::string log = cell.daemon().log();
    EXPECT_NE(log.find("metrics.port " + std::to_string(port)), std::string::npos) << log;
    EXPECT_NE(log.find("metrics.required: true"), std::string::npos) << log;
    EXPECT_EQ(log.find("pxi link: connected"), std::string::npos) << log;  // failed before the link
  }
  ::close(blocker);
}

// 200 idle connections to the metrics port: the daemon holds at most metrics.max_connections
// of them (its descriptor count grows by no more), closes them after metrics.idle_timeout_s,
// its metrics thread stays nearly idle, the link stays up, and a scrape works afterwards.
TEST(DaemonMetrics, ConnectionFloodIsBounded) {
  const int port = free_tcp_port();
  Cell cell(metrics_cell(port, {"metrics.max_connections=8", "metrics.idle_timeout_s=1"}));
  ASSERT_TRUE(cell.wait_status([](const nlohmann::json& s) { return s["mode"] == "normal"; }, 30s))
      << cell.daemon().log();
  const pid_t pid = cell.daemon().pid();
  ASSERT_FALSE(metrics_of(cell, port).empty());
  const int fds_before = open_fds(pid);
  std::vector<int> clients;
  for (int i = 0; i < 200; ++i) {
    const int fd = tcp_connect(port);
    if (fd >= 0) clients.push_back(fd);
  }
  std::this_thread::sleep_for(300ms);
  const int fds_during = open_fds(pid);
  EXPECT_LE(fds_during - fds_before, 8 + 2) << "before " << fds_before << ", with 200 clients " << fds_during;
  EXPECT_TRUE(cell.status()["link"]["connected"].get<bool>());
  for (int fd : clients) ::close(fd);
  // Served and closed in groups of 8 (1 s each); then a scrape works again.
  EXPECT_TRUE(wait_for([&] { return !metrics_of(cell, port).empty(); }, 60000ms, 500ms))
      << cell.daemon().log();
  EXPECT_TRUE(cell.daemon().alive());
}

// The daemon's descriptor limit lowered to what it has open (prlimit on the running process)
// and connections waiting on the metrics port: accept() fails with EMFILE, and the metrics
// thread must wait rather than retry at once (before: 100% of a core). Checked on the thread's
// CPU time over 3 s; afterwards, with the limit restored, the port serves again.
TEST(DaemonMetrics, DescriptorExhaustionDoesNotSpin) {
  const int port = free_tcp_port();
  Cell cell(metrics_cell(port));
  ASSERT_TRUE(cell.wait_status([](const nlohmann::json& s) { return s["mode"] == "normal"; }, 30s))
      << cell.daemon().log();
  const pid_t pid = cell.daemon().pid();
  ASSERT_FALSE(metrics_of(cell, port).empty());
  rlimit old{};
  ASSERT_EQ(::prlimit(pid, RLIMIT_NOFILE, nullptr, &old), 0);
  int max_fd = 0;
  if (DIR* d = ::opendir(("/proc/" + std::to_string(pid) + "/fd").c_str())) {
    while (const dirent* e = ::readdir(d)) {
      if (e->d_name[0] != '.') max_fd = std::max(max_fd, std::atoi(e->d_name));
    }
    ::closedir(d);
  }
  // Every free descriptor number of the daemon is above max_fd unless it has holes below: the
  // connections below fill those first (accepted), the rest meet EMFILE.
  rlimit low = old;
  low.rlim_cur = static_cast<rlim_t>(max_fd + 1);
  ASSERT_EQ(::prlimit(pid, RLIMIT_NOFILE, &low, nullptr), 0);
  std::vector<int> clients;
  for (int i = 0; i < 24; ++i) clients.push_back(tcp_connect(port));
  std::this_thread::sleep_for(500ms);
  const std::string thread = cpu_ticks(pid, "metrics") >= 0 ? "metrics" : "";
  const long before = cpu_ticks(pid, thread);
  std::this_thread::sleep_for(3s);
  const long after = cpu_ticks(pid, thread);
  const double seconds = static_cast<double>(after - before) / static_cast<double>(::sysconf(_SC_CLK_TCK));
  ASSERT_EQ(::prlimit(pid, RLIMIT_NOFILE, &old, nullptr), 0);
  EXPECT_TRUE(cell.daemon().alive());
  EXPECT_LT(seconds, 0.3) << (thread.empty() ? "whole daemon" : "metrics thread") << " used " << seconds
                          << " s of CPU in 3 s";
  for (int fd : clients) ::close(fd);
  EXPECT_TRUE(wait_for([&] { return !metrics_of(cell, port).empty(); }, 30000ms, 500ms));
}

std::vector<std::string> lines_with(const std::string& log, const std::string& what) {
  std::vector<std::string> out;
  std::istringstream in(log);
  for (std::string line; std::getline(in, line);) {
    if (line.find(what) != std::string::npos) out.push_back(line);
  }
  return out;
}

// The simulator drops every connection after 5 frames and the reconnect back-off is pinned at
// 50 ms (such short sessions otherwise keep doubling it): the link connects and fails about ten
// times a second. Over 8 s the daemon writes a handful of link lines, not ~160, and says how
// often they repeated; hold / resume / mode lines are summarised the same way.
TEST(DaemonMetrics, FlappingLinkLogsFewLinesWithRepeatCounts) {
  CellOptions o;
  o.daemon_sets = {"sensor.sim.loop=true", "link.reconnect_min_s=0.05", "link.reconnect_max_s=0.05"};
  o.sim_args = {"--fault", "drop-after=5"};
  Cell cell(o);
  ASSERT_TRUE(
      cell.wait_status([](const nlohmann::json& s) { return s["link"]["reconnects"].get<int>() >= 3; }, 30s))
      << cell.daemon().log();
  std::this_thread::sleep_for(8s);
  const auto reconnects = cell.status()["link"]["reconnects"].get<int>();
  const std::string log = cell.daemon().log();
  const auto link_lines = lines_with(log, "pxi link:");
  EXPECT_GE(reconnects, 20) << "the link did not flap: " << log;
  EXPECT_LE(link_lines.size(), 12U) << reconnects << " reconnects:\n" << log;
  const auto repeated = lines_with(log, "repeated ");
  EXPECT_FALSE(repeated.empty()) << log;
  EXPECT_LE(lines_with(log, "hold: ").size() + lines_with(log, "resumed").size(), 10U) << log;
}

// The PXI port is closed: connection attempts fail every 50 ms; the first failure is a warning
// and the repeats come as one line per interval with their count.
TEST(DaemonMetrics, ClosedPxiPortLogsOneWarningAndRepeatCounts) {
  CellOptions o;
  o.daemon_sets = {"sensor.sim.loop=true", "link.reconnect_min_s=0.05", "link.reconnect_max_s=0.05"};
  Cell cell(o);
  ASSERT_TRUE(cell.wait_status([](const nlohmann::json& s) { return s["mode"] == "normal"; }, 30s))
      << cell.daemon().log();
  cell.sim().kill_hard();
  std::this_thread::sleep_for(12s);
  const std::string log = cell.daemon().log();
  const auto fails = lines_with(log, "connect: Connection refused");
  ASSERT_FALSE(fails.empty()) << log;
  EXPECT_LE(fails.size(), 5U) << log;  // 12 s / 5 s interval + the first
  EXPECT_EQ(fails.front().find("repeated"), std::string::npos) << fails.front();
  ASSERT_GE(fails.size(), 2U) << log;
  EXPECT_NE(fails[1].find(" (repeated "), std::string::npos) << fails[1];
}

}  // namespace
}  // namespace proxguard::test
