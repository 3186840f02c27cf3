// The control socket end to end: the real proxguardd (sim source) and the real
// proxguard-pxi-sim, requests over the real socket and the real proxguardctl. The documented
// examples of docs/control-protocol.md against the daemon's replies, duplicate keys, hold
// reasons and the other visible state, audit lines, rejected reloads, `watch` across a daemon
// restart, 1000 idle connections, snapshot targets that are FIFOs or symbolic links, and the
// shutdown order (hold to the PXI before the control socket closes).
#include <fcntl.h>
#include <sys/resource.h>
#include <sys/stat.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <memory>
#include <regex>
#include <set>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "support/cell.hpp"
#include "support/ctl_client.hpp"

namespace proxguard::test {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

std::string read_text(const fs::path& p) {
  std::ifstream in(p);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

/// A cell whose daemon reads a copy of config/proxguard.yaml (so reload and persist may edit it).
struct CopiedCell {
  TempDir dir;
  fs::path config = dir.path() / "proxguard.yaml";
  std::unique_ptr<Cell> cell;
  explicit CopiedCell(std::vector<std::string> sets = {"sensor.sim.loop=true"}) {
    copy_source_config(config);
    CellOptions o;
    o.config = config;
    o.daemon_sets = std::move(sets);
    cell = std::make_unique<Cell>(o);
  }
  Cell& operator*() { return *cell; }
  Cell* operator->() { return cell.get(); }
};

struct Ctl {
  int rc = -1;
  std::string out;
  pid_t pid = 0;
};

/// Run proxguardctl against the cell's socket; stdout and stderr together in `out`.
Ctl ctl(const Cell& cell, const std::vector<std::string>& args) {
  static int n = 0;
  const auto log = cell.dir().path() / ("ctl-" + std::to_string(++n) + ".log");
  std::vector<std::string> argv = {PROXGUARDCTL_PATH, "--socket", cell.socket().string()};
  argv.insert(argv.end(), args.begin(), args.end());
  Process p(argv, log);
  Ctl r;
  r.pid = p.pid();
  r.rc = p.wait(30s);
  r.out = p.log();
  return r;
}

CellOptions looping() {
  CellOptions o;
  o.daemon_sets = {"sensor.sim.loop=true"};
  return o;
}

bool running(const json& s) { return s["mode"] == "normal" || s["mode"] == "cap"; }

/// JSON type classes as the wire shows them (integers signed or not are one class).
std::string type_of(const json& j) {
  if (j.is_null()) return "null";
  if (j.is_boolean()) return "boolean";
  if (j.is_number_integer()) return "integer";
  if (j.is_number_float()) return "float";
  if (j.is_string()) return "string";
  if (j.is_array()) return "array";
  return "object";
}

/// Every difference of keys or JSON types between a documented example and a real reply.
void compare_shape(const json& doc, const json& real, const std::string& path,
                   std::vector<std::string>& diffs) {
  const std::string td = type_of(doc), tr = type_of(real);
  // min_distance_m (and the supervisor's separation_m and time_to_contact_s) are numbers that
  // are null while no obstacle is in range (or closing); ssm.limiting a name, null when none.
  const bool nullable = (path.ends_with(".min_distance_m") || path.ends_with(".separation_m") ||
                         path.ends_with(".time_to_contact_s") || path.ends_with(".ssm.limiting")) &&
                        (td == "null" || tr == "null");
  if (td != tr && !nullable) {
    diffs.push_back(path + ": documented " + td + ", real " + tr + " (" + real.dump() + ")");
    return;
  }
  if (doc.is_object()) {
    for (const auto& [k, v] : doc.items()) {
      if (!real.contains(k)) {
        diffs.push_back(path + "." + k + ": documented, not in the real reply");
      } else {
        compare_shape(v, real[k], path + "." + k, diffs);
      }
    }
    for (const auto& [k, v] : real.items()) {
      if (!doc.contains(k))
        diffs.push_back(path + "." + k + ": in the real reply, not documented (" + v.dump() + ")");
    }
  } else if (doc.is_array() && !doc.empty()) {
    for (std::size_t i = 0; i < real.size(); ++i)
      compare_shape(doc[0], real[i], path + "[" + std::to_string(i) + "]", diffs);
  }
}

struct Example {
  std::string request;
  json reply;
};

/// The request/reply examples of docs/control-protocol.md: fenced json blocks whose first
/// line is a request and the rest its reply.
std::vector<Example> documented_examples() {
  std::istringstream doc(read_text(source_dir() / "docs/control-protocol.md"));
  std::vector<Example> out;
  bool in_block = false;
  std::vector<std::string> block;
  for (std::string line; std::getline(doc, line);) {
    if (!in_block && line == "```json") {
      in_block = true;
      block.clear();
    } else if (in_block && line == "```") {
      in_block = false;
      if (block.size() < 2 || block[0].rfind("{\"cmd\"", 0) != 0) continue;
      std::string rest;
      for (std::size_t i = 1; i < block.size(); ++i) rest += block[i] + "\n";
      out.push_back({block[0], json::parse(rest)});
    } else if (in_block) {
      block.push_back(line);
    }
  }
  return out;
}

/// Send one raw line, read one reply line.
json ask(const fs::path& socket, const std::string& line, int timeout_ms = 5000) {
  LineClient c(socket);
  if (!c.connected() || !c.send(line + "\n")) return nullptr;
  const auto r = c.read_line(timeout_ms);
  return r ? json::parse(*r, nullptr, false) : json(nullptr);
}

TEST(ControlSocket, DocumentedExamplesMatchTheRealRepliesKeyByKey) {
  CopiedCell cell;
  ASSERT_TRUE(cell->wait_status(running, 20s)) << cell->daemon().log();
  const auto examples = documented_examples();
  ASSERT_GE(examples.size(), 10U) << "docs/control-protocol.md lost its examples";
  std::set<std::string> commands;
  int n = 0;
  for (const auto& ex : examples) {
    SCOPED_TRACE(ex.request);
    // The documented paths become fresh ones in the test's folder; everything else is sent as written.
    json req = json::parse(ex.request, nullptr, false);
    std::string line = ex.request;
    if (req.is_object()) {
      for (const char* k : {"dir", "png", "ply"}) {
        if (req.contains(k)) req[k] = (cell.dir.path() / (std::to_string(++n) + "-" + k)).string();
      }
      commands.insert(req.value("cmd", std::string()));
      if (req.contains("dir") || req.contains("png") || req.contains("ply")) line = req.dump();
    }
    if (req.value("cmd", "") == "record" && req.value("action", "") == "stop")
      std::this_thread::sleep_for(300ms);
    const json real = ask(cell->socket(), line);
    ASSERT_TRUE(real.is_object()) << "no reply";
    EXPECT_EQ(real.value("ok", false), ex.reply.value("ok", false)) << real.dump();
    std::vector<std::string> diffs;
    compare_shape(ex.reply, real, "reply", diffs);
    for (const auto& d : diffs) ADD_FAILURE() << d;
  }
  for (const char* c : {"status", "get", "set", "reload", "hold", "resume", "record", "snapshot"}) {
    EXPECT_EQ(commands.count(c), 1U) << "no documented example of " << c;
  }
}

TEST(ControlSocket, ARequestWithADuplicateKeyIsRejected) {
  Cell cell(looping());
  ASSERT_TRUE(cell.wait_status(running, 20s)) << cell.daemon().log();
  const json r = ask(cell.socket(), R"({"cmd":"status","cmd":"hold"})");
  EXPECT_EQ(r, json({{"ok", false}, {"error", "duplicate key \"cmd\": every key may appear once"}}));
  EXPECT_EQ(ask(cell.socket(), R"({"cmd":"set","key":"perception.kshp","value":1.5,"value":1.7})")["ok"],
            false);
  std::this_thread::sleep_for(200ms);
  const json s = cell.status();
  EXPECT_NE(s["hold_reason"], "operator") << s.dump();
  EXPECT_DOUBLE_EQ(s["params"]["kshp"].get<double>(), 1.2);
}

TEST(ControlSocket, StatusAndWatchShowTheHoldReasonTrackingRecordingAndOverrides) {
  Cell cell(looping());
  ASSERT_TRUE(cell.wait_status(running, 20s)) << cell.daemon().log();
  auto r = ctl(cell, {"hold"});
  EXPECT_EQ(r.rc, 0) << r.out;
  EXPECT_EQ(r.out, "mode: hold (operator)\n");
  r = ctl(cell, {"status"});
  EXPECT_EQ(r.rc, 0) << r.out;
  EXPECT_NE(r.out.find("mode:        hold (operator)   uptime"), std::string::npos) << r.out;
  EXPECT_TRUE(std::regex_search(
      r.out, std::regex(R"(\ntracking: +error [0-9.]+ rad \(max [0-9.]+ rad\), [0-9]+ faults\n)")))
      << r.out;
  EXPECT_NE(r.out.find("\nrecording:   off\n"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("\noverride:    link.pxi.port = " + std::to_string(cell.port()) +
                       " (--set on the command line)\n"),
            std::string::npos)
      << r.out;
  EXPECT_EQ(ctl(cell, {"set", "kshp", "1.4"}).rc, 0);
  const auto rec = cell.dir().path() / "rec";
  EXPECT_EQ(ctl(cell, {"record", "start", rec.string()}).rc, 0);
  r = ctl(cell, {"status", "--json"});
  ASSERT_EQ(r.rc, 0) << r.out;
  const json j = json::parse(r.out);
  EXPECT_EQ(j["mode"], "hold");
  EXPECT_EQ(j["hold_reason"], "operator");
  EXPECT_TRUE(j["tracking"]["error_rad"].is_number());
  EXPECT_EQ(j["recording"]["active"], true);
  EXPECT_EQ(j["recording"]["dir"], rec.string());
  EXPECT_NE(std::find(j["overrides"].begin(), j["overrides"].end(),
                      json({{"key", "perception.kshp"}, {"value", "1.4"}, {"origin", "set"}})),
            j["overrides"].end())
      << j["overrides"].dump();
  r = ctl(cell, {"watch", "--count", "1"});
  EXPECT_EQ(r.rc, 0) << r.out;
  EXPECT_NE(r.out.find("mode:        hold (operator)"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("\nrecording:   " + rec.string() + ", "), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("\noverride:    perception.kshp = 1.4 (proxguardctl set)\n"), std::string::npos)
      << r.out;
  EXPECT_EQ(ctl(cell, {"record", "stop"}).rc, 0);
  r = ctl(cell, {"resume"});
  EXPECT_EQ(r.rc, 0) << r.out;
  EXPECT_EQ(r.out.find("operator"), std::string::npos) << r.out;
  EXPECT_TRUE(cell.wait_status([](const json& s) { return s["hold_reason"] != "operator"; }, 2s));
}

TEST(ControlSocket, WatchWaitsWhileTheDaemonRestartsAndResumes) {
  Cell cell(looping());
  ASSERT_TRUE(cell.wait_status(running, 20s)) << cell.daemon().log();
  const auto out = cell.dir().path() / "watch.log";
  Process watch({PROXGUARDCTL_PATH, "--socket", cell.socket().string(), "watch", "--interval", "0.2"}, out);
  auto views = [&] {
    const std::string t = read_text(out);
    std::size_t n = 0;
    for (std::size_t p = t.find("\nmode:"); p != std::string::npos; p = t.find("\nmode:", p + 1)) ++n;
    return n;
  };
  ASSERT_TRUE(wait_for([&] { return views() >= 2; }, 10s)) << read_text(out);
  EXPECT_EQ(cell.daemon().terminate(10s), 0);
  ASSERT_TRUE(
      wait_for([&] { return read_text(out).find("waiting for proxguardd on ") != std::string::npos; }, 10s))
      << read_text(out);
  EXPECT_TRUE(watch.alive()) << read_text(out);
  cell.start_daemon();
  ASSERT_TRUE(
      wait_for([&] { return read_text(out).find("proxguardd is back on ") != std::string::npos; }, 20s))
      << read_text(out);
  const std::string t = read_text(out);
  EXPECT_NE(t.find("\nmode:", t.find("proxguardd is back on ")), std::string::npos) << t;
  EXPECT_TRUE(watch.alive());
}

TEST(ControlSocket, EveryAcceptedChangeIsAuditedWithThePeerKeyOldAndNewValue) {
  CopiedCell cell;
  ASSERT_TRUE(cell->wait_status(running, 20s)) << cell->daemon().log();
  const std::string who = "audit: uid=" + std::to_string(::getuid()) + " pid=";
  auto audited = [&](const Ctl& r, const std::string& rest) {
    const std::string want = who + std::to_string(r.pid) + " " + rest;
    const bool found = wait_for([&] { return cell->daemon().log().find(want) != std::string::npos; }, 5s);
    EXPECT_TRUE(found) << "no line with '" << want << "' in\n" << cell->daemon().log();
  };
  auto r = ctl(*cell, {"set", "kshp", "1.3"});
  ASSERT_EQ(r.rc, 0) << r.out;
  audited(r, "set perception.kshp: 1.2 -> 1.3");
  r = ctl(*cell, {"hold"});
  audited(r, "hold: operator_hold false -> true");
  r = ctl(*cell, {"resume"});
  audited(r, "resume: operator_hold true -> false");
  const auto rec = cell.dir.path() / "rec";
  r = ctl(*cell, {"record", "start", rec.string()});
  audited(r, "record start: recording off -> " + rec.string());
  r = ctl(*cell, {"record", "stop"});
  audited(r, "record stop: " + rec.string() + " -> recording off");
  std::string text = read_text(cell.config);
  text.replace(text.find("kshp: 1.2"), 9, "kshp: 1.6");
  std::ofstream(cell.config) << text;
  r = ctl(*cell, {"reload"});
  EXPECT_EQ(r.rc, 0) << r.out;
  // The --set 1.3 of before still overrides the file's 1.6; the file's other run-time keys: none.
  audited(r, "(proxguardctl reload) reload: no run-time key changed");
  EXPECT_NE(cell->daemon().log().find("warning audit: uid="), std::string::npos);  // warning level
}

TEST(ControlSocket, ARejectedReloadLogsItsReasonAndProxguardctlExitsNonZero) {
  CopiedCell cell;
  ASSERT_TRUE(cell->wait_status(running, 20s)) << cell->daemon().log();
  const std::string good = read_text(cell.config);
  std::string bad = good;
  bad.replace(bad.find("kshp: 1.2"), 9, "kshp: 0.5");
  std::ofstream(cell.config) << bad;
  auto r = ctl(*cell, {"reload"});
  EXPECT_EQ(r.rc, 1) << r.out;
  EXPECT_NE(r.out.find("proxguardctl: rejected: reload rejected, nothing changed: "), std::string::npos)
      << r.out;
  EXPECT_NE(r.out.find("perception.kshp: must be >= 1.0 and <= 3.0 (got 0.5)"), std::string::npos) << r.out;
  const std::string ctl_line = "warning reload rejected (uid=" + std::to_string(::getuid()) +
                               " pid=" + std::to_string(r.pid) + " (proxguardctl reload)), nothing changed: ";
  EXPECT_TRUE(wait_for([&] { return cell->daemon().log().find(ctl_line) != std::string::npos; }, 5s))
      << cell->daemon().log();
  cell->daemon().signal(SIGHUP);
  EXPECT_TRUE(wait_for(
      [&] {
        const std::string log = cell->daemon().log();
        const auto p = log.find("(SIGHUP)), nothing changed: ");
        return p != std::string::npos &&
               log.find("must be >= 1.0 and <= 3.0 (got 0.5)", p) != std::string::npos;
      },
      5s))
      << cell->daemon().log();
  EXPECT_EQ(cell->daemon().log().find("{\"ok\""), std::string::npos);  // plain words, no JSON
  EXPECT_DOUBLE_EQ(cell->status()["params"]["kshp"].get<double>(), 1.2);
  // A changed key that needs a restart: accepted, reported, not applied.
  std::string fps = good;
  fps.replace(fps.find("fps: 30.0"), 9, "fps: 15.0");
  std::ofstream(cell.config) << fps;
  r = ctl(*cell, {"reload"});
  EXPECT_EQ(r.rc, 0) << r.out;
  EXPECT_NE(r.out.find("restart required (not applied): sensor.fps"), std::string::npos) << r.out;
}

// The sensor block turned into a named sensor (keys the running configuration does not have,
// and keys it has that are gone): a reload reports them as needing a restart, it does not
// ignore them.
TEST(ControlSocket, AReloadThatRenamesTheSensorNeedsARestart) {
  CopiedCell cell(std::vector<std::string>{});
  ASSERT_TRUE(cell->wait_status(running, 20s)) << cell->daemon().log();
  std::string named = read_text(cell.config);
  named.replace(named.find("\nsensor:\n"), 9, "\nsensors.cam:\n");
  std::ofstream(cell.config) << named;
  const auto r = ctl(*cell, {"reload"});
  EXPECT_EQ(r.rc, 0) << r.out;
  EXPECT_NE(r.out.find("restart required (not applied): "), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("sensors.cam.source"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("sensor.source"), std::string::npos) << r.out;
  EXPECT_EQ(cell->status()["sensor"]["source"], "sim");  // still running the old one
}

TEST(ControlSocket, AThousandIdleConnectionsDoNotLockOutStatus) {
  rlimit rl{};
  ASSERT_EQ(::getrlimit(RLIMIT_NOFILE, &rl), 0);
  if (rl.rlim_cur < 2048) {
    rl.rlim_cur = std::min<rlim_t>(rl.rlim_max, 2048);
    ASSERT_EQ(::setrlimit(RLIMIT_NOFILE, &rl), 0);
  }
  if (rl.rlim_cur < 1100) GTEST_SKIP() << "RLIMIT_NOFILE hard limit " << rl.rlim_max << " < 1100";
  Cell cell(looping());
  ASSERT_TRUE(cell.wait_status(running, 20s)) << cell.daemon().log();
  cell.stop_poller();
  std::vector<std::unique_ptr<LineClient>> idle;
  for (int i = 0; i < 1000; ++i) {
    idle.push_back(std::make_unique<LineClient>(cell.socket()));
    ASSERT_TRUE(idle.back()->connected()) << i;
  }
  for (int round = 0; round < 3; ++round) {
    const auto t0 = std::chrono::steady_clock::now();
    const json r = ask(cell.socket(), R"({"cmd":"status"})", 1000 * kSanitizerSlowdown);
    ASSERT_TRUE(r.is_object()) << "round " << round
                               << ": no status answer within 1 s behind 1000 idle clients";
    EXPECT_EQ(r["ok"], true);
    EXPECT_LT(std::chrono::steady_clock::now() - t0, 1s * kSanitizerSlowdown);
  }
  const auto c = ctl(cell, {"status"});
  EXPECT_EQ(c.rc, 0) << c.out;
}

TEST(ControlSocket, SnapshotTargetsThatAreFifosSymlinksOrExistingFilesAreRefused) {
  CopiedCell cell;
  ASSERT_TRUE(cell->wait_status(running, 20s)) << cell->daemon().log();
  const fs::path fifo = cell.dir.path() / "snap.fifo";
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0666), 0);
  LineClient snapper(cell->socket());
  ASSERT_TRUE(snapper.send(json({{"cmd", "snapshot"}, {"png", fifo.string()}}).dump() + "\n"));
  std::this_thread::sleep_for(100ms);
  const auto t0 = std::chrono::steady_clock::now();
  const json s = ask(cell->socket(), R"({"cmd":"status"})", 1000 * kSanitizerSlowdown);
  EXPECT_TRUE(s.is_object()) << "status did not answer within 1 s while a snapshot targets a FIFO";
  EXPECT_LT(std::chrono::steady_clock::now() - t0, 1s * kSanitizerSlowdown);
  const auto reply = snapper.read_line(2000);
  if (!reply) {  // the daemon is stuck in open(): let it go before the checks below
    const int fd = ::open(fifo.c_str(), O_RDONLY | O_NONBLOCK);
    std::this_thread::sleep_for(500ms);
    if (fd >= 0) ::close(fd);
  }
  ASSERT_TRUE(reply.has_value()) << "no reply to a snapshot into a FIFO";
  EXPECT_EQ(json::parse(*reply)["error"],
            "snapshot --png " + fifo.string() + ": exists: refusing to replace it (give a new file name)");

  // A symbolic link to the configuration: refused, the configuration unchanged.
  const std::string config_before = read_text(cell.config);
  const fs::path link = cell.dir.path() / "snap.png";
  fs::create_symlink(cell.config, link);
  auto r = ctl(*cell, {"snapshot", "--png", link.string()});
  EXPECT_EQ(r.rc, 1) << r.out;
  EXPECT_NE(r.out.find("rejected: snapshot --png " + link.string() + ": exists"), std::string::npos) << r.out;
  EXPECT_EQ(read_text(cell.config), config_before);
  EXPECT_TRUE(fs::is_symlink(link));
  // A dangling link: refused, nothing created where it points.
  const fs::path dangling = cell.dir.path() / "d.ply";
  fs::create_symlink(cell.dir.path() / "created-through-the-link.ply", dangling);
  r = ctl(*cell, {"snapshot", "--ply", dangling.string()});
  EXPECT_EQ(r.rc, 1) << r.out;
  EXPECT_FALSE(fs::exists(cell.dir.path() / "created-through-the-link.ply"));
  // An existing file: refused, unchanged.
  const fs::path existing = cell.dir.path() / "old.png";
  std::ofstream(existing) << "keep me";
  r = ctl(*cell, {"snapshot", "--png", existing.string(), "--ply", (cell.dir.path() / "new.ply").string()});
  EXPECT_EQ(r.rc, 1) << r.out;
  EXPECT_EQ(read_text(existing), "keep me");
  EXPECT_FALSE(fs::exists(cell.dir.path() / "new.ply"));  // nothing half done
  // A new file: written.
  r = ctl(*cell, {"snapshot", "--png", (cell.dir.path() / "fresh.png").string()});
  EXPECT_EQ(r.rc, 0) << r.out;
  EXPECT_EQ(read_text(cell.dir.path() / "fresh.png").substr(0, 8), "\x89PNG\r\n\x1a\n");
  // Recording folders: only new ones.
  const fs::path dirlink = cell.dir.path() / "reclink";
  fs::create_directory(cell.dir.path() / "somewhere");
  fs::create_directory_symlink(cell.dir.path() / "somewhere", dirlink);
  r = ctl(*cell, {"record", "start", dirlink.string()});
  EXPECT_EQ(r.rc, 1) << r.out;
  EXPECT_TRUE(fs::is_empty(cell.dir.path() / "somewhere"));
  r = ctl(*cell, {"record", "start", (cell.dir.path() / "somewhere").string()});
  EXPECT_EQ(r.rc, 1) << r.out;
  EXPECT_NE(r.out.find("exists"), std::string::npos) << r.out;
}

TEST(ControlSocket, SigtermCommandsHoldThroughThePipelineBeforeTheControlSocketCloses) {
  CopiedCell cell;
  ASSERT_TRUE(cell->wait_status(running, 20s)) << cell->daemon().log();
  cell->stop_poller();
  // A client whose snapshot target is a FIFO (it used to block the control-socket thread in
  // open(), and with it the shutdown), and a client that stays connected.
  const fs::path fifo = cell.dir.path() / "snap.fifo";
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0666), 0);
  LineClient snapper(cell->socket());
  ASSERT_TRUE(snapper.send(json({{"cmd", "snapshot"}, {"png", fifo.string()}}).dump() + "\n"));
  LineClient watcher(cell->socket());
  ASSERT_TRUE(watcher.connected());
  ASSERT_TRUE(running(cell->status()));
  cell->daemon().signal(SIGTERM);
  const bool held = wait_for(
      [&] { return cell->sim().log().find("pxi-sim: holding (hold requested)") != std::string::npos; }, 5s);
  const int fd = ::open(fifo.c_str(), O_RDONLY | O_NONBLOCK);  // release a daemon stuck in open()
  EXPECT_TRUE(held) << "the PXI simulator got no hold after SIGTERM\n" << cell->sim().log();
  EXPECT_EQ(cell->daemon().wait(10s), 0) << cell->daemon().log();
  if (fd >= 0) ::close(fd);
  EXPECT_TRUE(watcher.closed_by_peer(0));
  // The simulator notes the closed connection when it reads the end of the stream, which can
  // come after the daemon's exit.
  std::string sim;
  const bool closed_after_hold = wait_for(
      [&] {
        sim = cell->sim().log();
        const auto hold_at = sim.find("pxi-sim: holding (hold requested)");
        return hold_at != std::string::npos &&
               sim.find("pxi-sim: closing session", hold_at) != std::string::npos;
      },
      5s);
  EXPECT_TRUE(closed_after_hold) << "the hold came after the PXI connection closed\n" << sim;
  const std::string log = cell->daemon().log();
  const auto hold_line = log.find("shutdown: hold commanded to the PXI");
  const auto socket_line = log.find("control socket closed");
  ASSERT_NE(hold_line, std::string::npos) << log;
  ASSERT_NE(socket_line, std::string::npos) << log;
  EXPECT_LT(hold_line, socket_line) << log;
}

}  // namespace
}  // namespace proxguard::test
