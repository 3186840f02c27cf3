// Control socket server in-process on a temporary socket with fake handlers: error replies for
// garbage, oversize and unknown requests while it keeps serving, many concurrent clients, idle
// clients closed (timeout, full table) so that 1000 idle connections lock nobody out, a pause
// instead of a spin when accept() runs out of descriptors,
// socket file mode and group, stale sockets, and the SO_PEERCRED permission check with a
// second uid (fork + setuid(nobody); needs root, skipped otherwise).
#include "ops/control_server.hpp"

#include <fcntl.h>
#include <grp.h>
#include <sys/resource.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <memory>
#include <thread>
#include <vector>

#include "proxguard/core/error.hpp"
#include "support/ctl_client.hpp"
#include "support/process.hpp"
#include "support/test_support.hpp"

using proxguard::daemon::ControlServer;
using proxguard::daemon::ControlServerOptions;
using proxguard::daemon::PeerCred;
using proxguard::test::LineClient;
using proxguard::test::TempDir;
namespace ctl = proxguard::ctl;
using nlohmann::json;

namespace {

// Fake daemon: status echoes a counter, get echoes the key, set accepts kshp >= 1, `get boom`
// throws.
struct FakeDaemon {
  std::atomic<int> calls{0};
  json handle(const ctl::Request& r, const PeerCred& peer) {
    ++calls;
    switch (r.cmd) {
      case ctl::Command::kStatus:
        return ctl::ok_reply({{"uid", peer.uid}});
      case ctl::Command::kGet:
        if (r.key == "boom") throw std::runtime_error("kaboom");
        return ctl::ok_reply({{"key", r.key}});
      case ctl::Command::kSet:
        if (r.value.is_number() && r.value.get<double>() < 1.0) return ctl::error_reply("must be >= 1.0");
        return ctl::ok_reply({{"key", r.key}, {"value", r.value}});
      default:
        return ctl::ok_reply({{"cmd", std::string(ctl::command_name(r.cmd))}});
    }
  }
};

struct Fixture {
  TempDir dir;
  FakeDaemon fake;
  std::unique_ptr<ControlServer> server;
  explicit Fixture(ControlServerOptions o = {}) {
    o.socket_path = dir.path() / "control.sock";
    if (o.group == "proxguard") o.group = "users";
    server = std::make_unique<ControlServer>(
        o, [this](const ctl::Request& r, const PeerCred& p) { return fake.handle(r, p); });
    server->start();
  }
};

json ask(LineClient& c, const std::string& line) {
  EXPECT_TRUE(c.send(line + "\n"));
  const auto reply = c.read_line();
  EXPECT_TRUE(reply.has_value()) << "no reply to " << line;
  return reply ? json::parse(*reply) : json();
}

}  // namespace

TEST(ControlServer, AnswersAndKeepsServingAfterBadRequests) {
  Fixture f;
  LineClient c(f.server->path());
  ASSERT_TRUE(c.connected());
  EXPECT_EQ(ask(c, R"({"cmd":"status"})"), (json{{"ok", true}, {"uid", getuid()}}));
  EXPECT_EQ(ask(c, "this is not json"), ctl::error_reply("malformed JSON"));
  EXPECT_EQ(ask(c, R"({"cmd":"format_disk"})"), ctl::error_reply("unknown command \"format_disk\""));
  EXPECT_EQ(ask(c, R"({"cmd":"get"})"), ctl::error_reply("get: missing \"key\""));
  EXPECT_EQ(ask(c, R"({"cmd":"get","key":"boom"})"), ctl::error_reply("internal error: kaboom"));
  EXPECT_EQ(ask(c, std::string("\0\x01\x02", 3)),
            ctl::error_reply("request contains a NUL byte at offset 0"));
  EXPECT_EQ(ask(c, R"({"cmd":"get","key":"perception.kshp"})"),
            (json{{"ok", true}, {"key", "perception.kshp"}}));
  // Pipelined requests in one write come back in order.
  ASSERT_TRUE(c.send("{\"cmd\":\"get\",\"key\":\"a\"}\n{\"cmd\":\"get\",\"key\":\"b\"}\n"));
  EXPECT_EQ(json::parse(c.read_line().value())["key"], "a");
  EXPECT_EQ(json::parse(c.read_line().value())["key"], "b");
  EXPECT_EQ(f.fake.calls.load(), 5);  // only valid, allowed requests reach the handler
}

TEST(ControlServer, OversizeRequestsGetAnErrorAndTheConnectionCloses) {
  ControlServerOptions o;
  o.max_request_bytes = 100;
  Fixture f(o);
  {
    LineClient c(f.server->path());
    ASSERT_TRUE(c.send(std::string(5000, 'x')));  // no newline at all
    EXPECT_EQ(json::parse(c.read_line().value()), ctl::error_reply("request exceeds the limit of 100 bytes"));
    EXPECT_TRUE(c.closed_by_peer());
  }
  {
    LineClient c(f.server->path());
    const std::string big = R"({"cmd":"get","key":")" + std::string(200, 'k') + "\"}";
    ASSERT_TRUE(c.send(big + "\n"));
    EXPECT_EQ(json::parse(c.read_line().value()),
              ctl::error_reply("request of " + std::to_string(big.size()) +
                               " bytes exceeds the limit of 100 bytes"));
    EXPECT_TRUE(c.closed_by_peer());
  }
  LineClient c(f.server->path());
  EXPECT_EQ(ask(c, R"({"cmd":"hold"})"), (json{{"ok", true}, {"cmd", "hold"}}));
}

TEST(ControlServer, ServesManyConcurrentClients) {
  Fixture f;
  constexpr int kClients = 40, kRequests = 25;
  std::atomic<int> good{0};
  std::vector<std::thread> threads;
  for (int t = 0; t < kClients; ++t) {
    threads.emplace_back([&, t] {
      LineClient c(f.server->path());
      if (!c.connected()) return;
      for (int i = 0; i < kRequests; ++i) {
        const std::string key = "k" + std::to_string(t) + "." + std::to_string(i);
        const std::string line =
            i % 5 == 4 ? std::string("{broken") : R"({"cmd":"get","key":")" + key + "\"}";
        if (!c.send(line + "\n")) return;
        const auto reply = c.read_line();
        if (!reply) return;
        const json j = json::parse(*reply);
        if (i % 5 == 4 ? j == ctl::error_reply("malformed JSON") : j["key"] == key) ++good;
      }
    });
  }
  for (auto& th : threads) th.join();
  EXPECT_EQ(good.load(), kClients * kRequests);
  EXPECT_EQ(f.server->requests_served(), static_cast<std::uint64_t>(kClients * kRequests));
}

TEST(ControlServer, AFullTableClosesTheClientIdleLongest) {
  ControlServerOptions o;
  o.max_clients = 2;
  Fixture f(o);
  LineClient a(f.server->path());
  EXPECT_TRUE(ask(a, R"({"cmd":"status"})")["ok"].get<bool>());
  LineClient b(f.server->path());
  EXPECT_TRUE(ask(b, R"({"cmd":"status"})")["ok"].get<bool>());
  EXPECT_TRUE(ask(a, R"({"cmd":"status"})")["ok"].get<bool>());  // now b has been idle longest
  LineClient c(f.server->path());
  EXPECT_TRUE(ask(c, R"({"cmd":"status"})")["ok"].get<bool>());  // served: b made room
  EXPECT_TRUE(b.closed_by_peer());
  EXPECT_TRUE(ask(a, R"({"cmd":"status"})")["ok"].get<bool>());
  EXPECT_EQ(f.server->idle_closed(), 1U);
}

TEST(ControlServer, ClientsWithoutACompleteRequestAreClosedAfterTheIdleTimeout) {
  ControlServerOptions o;
  o.idle_timeout_s = 0.3;
  Fixture f(o);
  LineClient silent(f.server->path());
  LineClient dribbling(f.server->path());  // a request, one byte at a time, never finished
  LineClient busy(f.server->path());
  for (int i = 0; i < 12; ++i) {  // 1.2 s: four idle timeouts
    EXPECT_TRUE(ask(busy, R"({"cmd":"status"})")["ok"].get<bool>()) << i;
    (void)dribbling.send("{");
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  EXPECT_TRUE(silent.closed_by_peer(0));
  EXPECT_TRUE(dribbling.closed_by_peer(0));
  EXPECT_TRUE(ask(busy, R"({"cmd":"status"})")["ok"].get<bool>());  // a client that asks stays
  EXPECT_EQ(f.server->idle_closed(), 2U);
}

TEST(ControlServer, AThousandIdleConnectionsDoNotLockOutANewClient) {
  rlimit rl{};
  ASSERT_EQ(::getrlimit(RLIMIT_NOFILE, &rl), 0);
  if (rl.rlim_cur < 2048) {
    rl.rlim_cur = std::min<rlim_t>(rl.rlim_max, 2048);
    ASSERT_EQ(::setrlimit(RLIMIT_NOFILE, &rl), 0);
  }
  if (rl.rlim_cur < 1100) GTEST_SKIP() << "RLIMIT_NOFILE hard limit " << rl.rlim_max << " < 1100";
  Fixture f;  // the defaults: 64 clients, 5 s idle timeout
  std::vector<std::unique_ptr<LineClient>> idle;
  for (int i = 0; i < 1000; ++i) {
    idle.push_back(std::make_unique<LineClient>(f.server->path()));
    ASSERT_TRUE(idle.back()->connected()) << i;
  }
  const auto t0 = std::chrono::steady_clock::now();
  LineClient c(f.server->path());
  ASSERT_TRUE(c.send(std::string(R"({"cmd":"status"})") + "\n"));
  const auto reply = c.read_line(1000 * proxguard::test::kSanitizerSlowdown);
  ASSERT_TRUE(reply.has_value()) << "no status answer within 1 s behind 1000 idle connections";
  EXPECT_TRUE(json::parse(*reply)["ok"].get<bool>());
  EXPECT_LT(std::chrono::steady_clock::now() - t0,
            std::chrono::seconds(1) * proxguard::test::kSanitizerSlowdown);
  EXPECT_GE(f.server->idle_closed(), 1000U - 64U);
}

// Out of descriptors, the pending connection keeps the listening socket readable: the server
// must pause accepting (10 ms doubling to 1 s) rather than spin on accept(), and take the
// client once a descriptor is free. A spinning loop makes thousands of attempts in 0.5 s; the
// back-off at most 6 (10 + 20 + 40 + 80 + 160 ms, then the 320 ms pause).
TEST(ControlServer, OutOfDescriptorsItBacksOffAndAcceptsOnceOneIsFree) {
  Fixture f;
  // One request served before the descriptors run out: the server thread is then running and
  // UndefinedBehaviorSanitizer has checked the types on its path. Its vptr check needs a pipe
  // for every type it has not seen yet and, without a descriptor, reports a false "invalid
  // vptr". The warm-up client stays connected, so it frees nothing later.
  LineClient warm(f.server->path());
  ASSERT_TRUE(warm.connected());
  ASSERT_TRUE(ask(warm, R"({"cmd":"status"})")["ok"].get<bool>());
  rlimit saved{};
  ASSERT_EQ(::getrlimit(RLIMIT_NOFILE, &saved), 0);
  int open_fds = 0;
  for (const auto& e : std::filesystem::directory_iterator("/proc/self/fd")) {
    (void)e;
    ++open_fds;
  }
  rlimit low = saved;
  low.rlim_cur = static_cast<rlim_t>(open_fds + 16);
  ASSERT_EQ(::setrlimit(RLIMIT_NOFILE, &low), 0);
  std::vector<int> fillers;
  for (;;) {
    const int fd = ::open("/dev/null", O_RDONLY | O_CLOEXEC);
    if (fd < 0) break;
    fillers.push_back(fd);
  }
  ASSERT_EQ(errno, EMFILE);
  ASSERT_FALSE(fillers.empty());
  ::close(fillers.back());  // one descriptor for the client's own socket
  fillers.pop_back();
  LineClient c(f.server->path());
  ASSERT_TRUE(c.connected());  // queued in the listen backlog; the server cannot accept it
  ASSERT_TRUE(c.send(std::string(R"({"cmd":"status"})") + "\n"));
  std::this_thread::sleep_for(std::chrono::milliseconds(500));
  const std::uint64_t errors = f.server->accept_errors();
  EXPECT_GE(errors, 1U);
  EXPECT_LE(errors, 6U) << "accept() retried without a pause";
  for (int i = 0; i < 8 && !fillers.empty(); ++i) {
    ::close(fillers.back());
    fillers.pop_back();
  }
  const auto reply = c.read_line(3000 * proxguard::test::kSanitizerSlowdown);
  for (const int fd : fillers) ::close(fd);
  ASSERT_EQ(::setrlimit(RLIMIT_NOFILE, &saved), 0);
  ASSERT_TRUE(reply.has_value()) << "the queued client was not served once descriptors were free";
  EXPECT_TRUE(json::parse(*reply)["ok"].get<bool>());
}

TEST(ControlServer, SocketFileHasMode0660AndTheGroup) {
  Fixture f;
  struct stat st {};
  ASSERT_EQ(::stat(f.server->path().c_str(), &st), 0);
  EXPECT_TRUE(S_ISSOCK(st.st_mode));
  EXPECT_EQ(st.st_mode & 07777, 0660U);
  ASSERT_TRUE(f.server->group_id().has_value());  // group "users" exists on Debian
  EXPECT_EQ(st.st_gid, *f.server->group_id());
  const auto path = f.server->path();
  f.server.reset();
  EXPECT_FALSE(std::filesystem::exists(path));  // unlinked on shutdown
}

TEST(ControlServer, ReplacesAStaleSocketRefusesALiveOneAndNonSockets) {
  TempDir dir;
  ControlServerOptions o;
  o.socket_path = dir.path() / "control.sock";
  o.group = "no-such-group-proxguard";
  auto handler = [](const ctl::Request&, const PeerCred&) { return ctl::ok_reply(); };
  {
    ControlServer live(o, handler);
    EXPECT_FALSE(live.group_id().has_value());
    try {
      ControlServer second(o, handler);
      FAIL() << "second server on a live socket";
    } catch (const proxguard::InputError& e) {
      EXPECT_NE(std::string(e.what()).find("another process is listening"), std::string::npos) << e.what();
    }
  }
  // A socket file left behind by a dead process (bound, never listening) is replaced.
  {
    const int fd = ::socket(AF_UNIX, SOCK_STREAM, 0);
    sockaddr_un addr{};
    addr.sun_family = AF_UNIX;
    std::strncpy(addr.sun_path, o.socket_path.c_str(), sizeof(addr.sun_path) - 1);
    ASSERT_EQ(::bind(fd, reinterpret_cast<const sockaddr*>(&addr), sizeof(addr)), 0);
    ::close(fd);
  }
  {
    ControlServer replaced(o, handler);
    replaced.start();
    LineClient c(o.socket_path);
    EXPECT_EQ(ask(c, R"({"cmd":"status"})"), ctl::ok_reply());
  }
  std::ofstream(o.socket_path) << "not a socket";
  EXPECT_THROW(ControlServer(o, handler), proxguard::InputError);
}

namespace {

// In a forked child: drop to uid nobody (primary group `gid`), send `line`, exit 0 when the
// reply's "ok" is true, 1 when false, 2..5 on failures.
int as_nobody(const std::filesystem::path& socket, gid_t gid, const char* line) {
  const pid_t pid = ::fork();
  if (pid == 0) {
    if (::setgroups(0, nullptr) != 0 || ::setgid(gid) != 0 || ::setuid(65534) != 0) ::_exit(2);
    LineClient c(socket);
    if (!c.connected()) ::_exit(3);
    if (!c.send(std::string(line) + "\n")) ::_exit(4);
    const auto reply = c.read_line();
    if (!reply) ::_exit(5);
    const bool ok = reply->find("\"ok\":true") != std::string::npos;
    const bool denied = reply->find("permission denied") != std::string::npos;
    ::_exit(ok ? 0 : denied ? 1 : 6);
  }
  int status = 0;
  ::waitpid(pid, &status, 0);
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

}  // namespace

TEST(ControlServer, ChangingRequestsNeedRootOrTheGroup) {
  if (::geteuid() != 0) GTEST_SKIP() << "needs root to fork a child with uid 65534 (nobody)";
  Fixture f;  // group "users" (gid 100); nobody is not a member
  ASSERT_TRUE(f.server->group_id().has_value());
  const gid_t users = *f.server->group_id();
  // Open the socket file to everyone so that the unprivileged child can connect at all; the
  // request-level check is what this test is about.
  ASSERT_EQ(::chmod(f.server->path().c_str(), 0666), 0);
  LineClient root(f.server->path());
  EXPECT_TRUE(ask(root, R"({"cmd":"set","key":"perception.kshp","value":1.3})")["ok"].get<bool>());

  EXPECT_EQ(as_nobody(f.server->path(), 65534, R"({"cmd":"status"})"), 0);
  EXPECT_EQ(as_nobody(f.server->path(), 65534, R"({"cmd":"get","key":"perception.kshp"})"), 0);
  for (const char* changing :
       {R"({"cmd":"set","key":"perception.kshp","value":1.3})", R"({"cmd":"reload"})", R"({"cmd":"hold"})",
        R"({"cmd":"resume"})", R"({"cmd":"record","action":"start","dir":"/tmp/x"})",
        R"({"cmd":"record","action":"stop"})", R"({"cmd":"snapshot","png":"/tmp/x.png"})"}) {
    EXPECT_EQ(as_nobody(f.server->path(), 65534, changing), 1) << changing;
  }
  // Same uid with the control group as its primary group: allowed.
  EXPECT_EQ(as_nobody(f.server->path(), users, R"({"cmd":"hold"})"), 0);
  EXPECT_TRUE(f.server->is_privileged(0, 65534, {}));
  EXPECT_TRUE(f.server->is_privileged(65534, 65534, {users}));
  EXPECT_FALSE(f.server->is_privileged(65534, 65534, {}));
}
