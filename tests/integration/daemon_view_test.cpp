// The live view of a real proxguardd (sim source) next to a real proxguard-pxi-sim: the page
// and its scripts over HTTP, the frames over a WebSocket, bad requests (unknown paths, wrong
// methods, oversized headers and WebSocket messages, 200 WebSocket clients) leave the cycle
// latencies and the deadline count as they were, and a headless Chromium (Debian's chromium;
// skipped when absent) draws the classified cloud and the cylinders where the daemon's own
// snapshot says they are, shows the mode `proxguardctl status` shows, and counts frames.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <sstream>

#include "support/cell.hpp"
#include "support/web_client.hpp"

namespace proxguard::test {
namespace {

constexpr auto kIo = std::chrono::milliseconds(10000);

/// A cell whose daemon serves the view on a free port. Without the speed-and-separation
/// supervisor: its protective stops near the paper demo's ball are holds this test would count
/// against the view, and they change the mode between a screenshot and the status read.
struct ViewCell {
  int port = free_tcp_port();
  Cell cell{
      CellOptions{{"view.enabled=true", "view.port=" + std::to_string(port), "ssm.enabled=false"}, {}, {}}};

  /// Wait until the pipeline runs and has processed `frames` frames.
  bool running(std::uint64_t frames) {
    return cell.wait_status(
        [&](const nlohmann::json& s) {
          return s["mode"] != "starting" && s["frames"]["processed"].get<std::uint64_t>() >= frames;
        },
        60000ms);
  }
};

/// The first frame (JSON, binary) a new WebSocket client receives; false when none came.
bool first_frame(int port, nlohmann::json& state, std::string& cloud) {
  WsClient ws;
  if (!ws.connect(port, "/ws", kIo)) return false;
  std::string payload;
  bool text = false;
  for (int i = 0; i < 4; ++i) {
    if (!ws.read(payload, text, kIo)) return false;
    if (text) {
      state = nlohmann::json::parse(payload, nullptr, false);
    } else if (state.is_object()) {
      cloud = payload;
      return true;
    }
  }
  return false;
}

std::string hex(const std::string& bytes) {
  std::string out;
  char b[4];
  for (const char c : bytes) {
    std::snprintf(b, sizeof b, "%02x ", static_cast<unsigned>(static_cast<std::uint8_t>(c)));
    out += b;
  }
  return out;
}

std::uint32_t u32(const std::string& s, std::size_t at) {
  std::uint32_t v = 0;
  for (int i = 3; i >= 0; --i) v = (v << 8) | static_cast<std::uint8_t>(s[at + static_cast<std::size_t>(i)]);
  return v;
}

TEST(DaemonView, ServesThePageAndFramesOverAWebSocket) {
  ViewCell v;
  ASSERT_TRUE(v.running(30)) << v.cell.daemon().log();
  std::string body;
  EXPECT_EQ(http_get(v.port, "/", &body), 200);
  EXPECT_NE(body.find("<title>proxguard view</title>"), std::string::npos);
  if (std::filesystem::exists("/usr/share/javascript/three/three.min.js")) {
    EXPECT_EQ(http_get(v.port, "/three.min.js", &body), 200);
    EXPECT_GT(body.size(), 100000U);  // three.min.js r111 is ~600 KB
    EXPECT_EQ(http_get(v.port, "/OrbitControls.js", &body), 200);
    EXPECT_NE(body.find("OrbitControls"), std::string::npos);
  }
  nlohmann::json state;
  std::string cloud;
  ASSERT_TRUE(first_frame(v.port, state, cloud)) << "no frame over the WebSocket";
  EXPECT_EQ(state["type"], "frame");
  EXPECT_EQ(state["source"], "sim");
  EXPECT_EQ(state["sensor"]["width"], 320);
  EXPECT_EQ(state["sensor"]["height"], 240);
  ASSERT_EQ(state["cylinders"].size(), 2U);                             // config/robots/ss-arm-1.yaml
  EXPECT_EQ(state["palette"][1], nlohmann::json::array({230, 0, 0}));   // obstacle, as classify --out-png
  EXPECT_EQ(state["palette"][2], nlohmann::json::array({0, 200, 0}));   // cylinder 1
  EXPECT_EQ(state["palette"][3], nlohmann::json::array({0, 80, 255}));  // cylinder 2
  // Binary: "PGV1", frame, n, stride, n x 3 float32, n codes.
  ASSERT_GE(cloud.size(), 16U);
  EXPECT_EQ(cloud.substr(0, 4), "PGV1");
  EXPECT_EQ(u32(cloud, 4), static_cast<std::uint32_t>(state["frame"].get<std::uint64_t>()));
  const std::uint32_t n = u32(cloud, 8);
  EXPECT_EQ(cloud.size(), 16U + 13U * n);
  EXPECT_GT(n, 1000U);
  EXPECT_LE(n, 20000U);  // view.max_points
  EXPECT_GE(u32(cloud, 12), 1U);
  int manipulator = 0;
  for (std::uint32_t i = 0; i < n; ++i) {
    const auto code = static_cast<std::uint8_t>(cloud[16 + 12 * n + i]);
    EXPECT_LE(code, 6);
    manipulator += (code == 2 || code == 3) ? 1 : 0;
  }
  EXPECT_GT(manipulator, 50) << "the arm is in view: points of both cylinders";
}

/// `proxguard view` serves the same page for one recorded frame (--depth, --joints) and for the
/// whole recording (--replay), classified offline.
TEST(DaemonView, OfflineViewServesARecordedFrameAndTheRecording) {
  ViewCell v;
  ASSERT_TRUE(v.running(30)) << v.cell.daemon().log();
  const auto rec = v.cell.dir().path() / "rec";
  ASSERT_TRUE(
      v.cell.request({{"cmd", "record"}, {"action", "start"}, {"dir", rec.string()}}).value("ok", false));
  const auto p0 = v.cell.status()["frames"]["processed"].get<std::uint64_t>();
  ASSERT_TRUE(v.cell.wait_status(
      [&](const nlohmann::json& s) { return s["frames"]["processed"].get<std::uint64_t>() >= p0 + 40; },
      30000ms));
  ASSERT_TRUE(v.cell.request({{"cmd", "record"}, {"action", "stop"}}).value("ok", false));
  // The first recorded frame and its measured joints (frames.csv row 1).
  std::ifstream index(rec / "INDEX.txt");
  std::string depth;
  while (std::getline(index, depth) && depth.rfind("d-", 0) != 0) {
  }
  ASSERT_FALSE(depth.empty());
  std::ifstream csv(rec / "frames.csv");
  std::string header, row;
  std::getline(csv, header);
  std::getline(csv, row);
  std::vector<std::string> h, r;
  {
    std::stringstream hs(header), rs(row);
    for (std::string c; std::getline(hs, c, ',');) h.push_back(c);
    for (std::string c; std::getline(rs, c, ',');) r.push_back(c);
  }
  ASSERT_EQ(h.size(), r.size());
  std::string joints;
  for (std::size_t i = 0; i < h.size(); ++i) {
    if (h[i].rfind("q_meas_", 0) == 0) joints += (joints.empty() ? "" : ",") + r[i];
  }
  const std::string config = (source_dir() / "config/proxguard.yaml").string();
  struct Offline {
    const char* what;
    std::vector<std::string> args;
    const char* source;
  };
  for (const Offline& o :
       {Offline{"--depth", {"--depth", (rec / depth).string(), "--joints", joints}, "frame"},
        Offline{"--replay", {"--replay", rec.string()}, "replay"}}) {
    const int port = free_tcp_port();
    std::vector<std::string> args = {PROXGUARD_TOOL_PATH,  "view",      "--config", config, "--port",
                                     std::to_string(port), "--seconds", "120"};
    args.insert(args.end(), o.args.begin(), o.args.end());
    Process tool(args, v.cell.dir().path() / (std::string("view") + o.what + ".log"));
    ASSERT_TRUE(wait_for([&] { return http_get(port, "/") == 200 || !tool.alive(); }, 60000ms, 100ms))
        << tool.log();
    ASSERT_TRUE(tool.alive()) << tool.log();
    nlohmann::json state;
    std::string cloud;
    ASSERT_TRUE(first_frame(port, state, cloud)) << o.what << ": no frame\n" << tool.log();
    EXPECT_EQ(state["source"], o.source);
    EXPECT_EQ(state["cylinders"].size(), 2U);
    const std::uint32_t n = u32(cloud, 8);
    EXPECT_GT(n, 1000U) << o.what;
    int manipulator = 0;
    for (std::uint32_t i = 0; i < n; ++i) {
      const auto code = static_cast<std::uint8_t>(cloud[16 + 12 * n + i]);
      manipulator += (code == 2 || code == 3) ? 1 : 0;
    }
    EXPECT_GT(manipulator, 50) << o.what << ": the arm's points, classified at the recorded joints";
    EXPECT_EQ(tool.terminate(10000ms), 0) << tool.log();
  }
}

/// Abuse of the view port while the daemon runs: nothing reaches the real-time threads.
TEST(DaemonView, BadRequestsLeaveCycleLatencyAndDeadlinesUnchanged) {
  ViewCell v;
  ASSERT_TRUE(v.running(60)) << v.cell.daemon().log();
  const auto before = v.cell.status();
  ASSERT_FALSE(before.is_null());

  // Unknown paths, wrong methods, /ws without the upgrade, an oversized header, garbage.
  for (const char* target :
       {"/etc/passwd", "/../../etc/passwd", "/index.htm", "/three.min.js/x", "/%00", "/ws/x"}) {
    EXPECT_EQ(http_get(v.port, target), 404) << target;
  }
  EXPECT_EQ(http_get(v.port, "/ws"), 400);
  std::string reply = http_exchange(v.port, "POST / HTTP/1.1\r\nHost: x\r\nContent-Length: 3\r\n\r\nabc");
  EXPECT_EQ(reply.rfind("HTTP/1.1 405", 0), 0U) << reply.substr(0, 80);
  reply =
      http_exchange(v.port, "GET / HTTP/1.1\r\nHost: x\r\nX-Big: " + std::string(20000, 'a') + "\r\n\r\n");
  EXPECT_EQ(reply.rfind("HTTP/1.1 431", 0), 0U) << reply.substr(0, 80);
  reply = http_exchange(v.port, std::string("\x16\x03\x01\x02\x00\x01\x00\x01\xfc\x03\x03", 11) + "\r\n\r\n",
                        3000ms);
  EXPECT_EQ(reply.find("200 OK"), std::string::npos);

  // A WebSocket frame announcing more than view.max_message_bytes (4096): the server answers
  // with a close frame, code 1009 (message too big: 0x88 0x02 0x03 0xF1), and closes.
  {
    const std::string upgrade =
        "GET /ws HTTP/1.1\r\nHost: 127.0.0.1\r\nUpgrade: websocket\r\nConnection: Upgrade\r\n"
        "Sec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==\r\nSec-WebSocket-Version: 13\r\n\r\n";
    // After the 101 (a client sends nothing before it): FIN + binary, masked, 64-bit length 2^20,
    // the mask key and the first bytes (the length alone is refused; the rest never comes).
    std::string frame("\x82\xFF\x00\x00\x00\x00\x00\x10\x00\x00\x01\x02\x03\x04", 14);
    frame += "xxxx";
    const int fd = tcp_connect(v.port);
    ASSERT_GE(fd, 0);
    ASSERT_EQ(::send(fd, upgrade.data(), upgrade.size(), MSG_NOSIGNAL), static_cast<ssize_t>(upgrade.size()));
    std::string got;
    char buf[65536];
    const auto recv_some = [&] {
      pollfd p{fd, POLLIN, 0};
      if (::poll(&p, 1, 5000) <= 0) return false;
      const ssize_t n = ::recv(fd, buf, sizeof buf, 0);
      if (n <= 0) return false;
      got.append(buf, static_cast<std::size_t>(n));
      return true;
    };
    while (got.find("\r\n\r\n") == std::string::npos && recv_some()) {
    }
    EXPECT_EQ(got.rfind("HTTP/1.1 101", 0), 0U) << got.substr(0, 80);
    ASSERT_EQ(::send(fd, frame.data(), frame.size(), MSG_NOSIGNAL), static_cast<ssize_t>(frame.size()));
    // Frames may be on their way; read until the server closes (at most 64 MiB).
    while (got.size() < (64U << 20) && recv_some()) {
    }
    ::close(fd);
    EXPECT_NE(got.find(std::string("\x88\x02\x03\xF1", 4)), std::string::npos)
        << "no close frame 1009 after the oversized message; " << got.size() << " bytes, tail "
        << hex(got.substr(got.size() > 16 ? got.size() - 16 : 0));
  }

  // 200 WebSocket clients that never read: view.max_connections (16) are served, the others
  // wait in the listen queue; then they all go away.
  {
    const std::string upgrade =
        "GET /ws HTTP/1.1\r\nHost: 127.0.0.1\r\nUpgrade: websocket\r\nConnection: Upgrade\r\n"
        "Sec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==\r\nSec-WebSocket-Version: 13\r\n\r\n";
    std::vector<int> fds;
    for (int i = 0; i < 200; ++i) {
      const int fd = tcp_connect(v.port);
      if (fd < 0) continue;
      (void)::send(fd, upgrade.data(), upgrade.size(), MSG_NOSIGNAL);
      fds.push_back(fd);
    }
    EXPECT_EQ(fds.size(), 200U);
    // Let the served ones receive frames for a while (their socket buffers fill: slow readers).
    const auto p0 = v.cell.status()["frames"]["processed"].get<std::uint64_t>();
    EXPECT_TRUE(v.cell.wait_status(
        [&](const nlohmann::json& s) { return s["frames"]["processed"].get<std::uint64_t>() >= p0 + 60; },
        30000ms));
    for (const int fd : fds) ::close(fd);
  }

  // The view still serves a new client.
  nlohmann::json state;
  std::string cloud;
  EXPECT_TRUE(first_frame(v.port, state, cloud)) << "no frame after the abuse";
  EXPECT_EQ(http_get(v.port, "/"), 200);

  const auto after = v.cell.status();
  ASSERT_FALSE(after.is_null());
  EXPECT_EQ(after["deadline"]["misses"], before["deadline"]["misses"]) << after["deadline"].dump();
  EXPECT_GT(after["frames"]["processed"].get<std::uint64_t>(),
            before["frames"]["processed"].get<std::uint64_t>());
  // No hold during the abuse. Asserted in the plain build: a sanitized build's starved PXI
  // simulator can fall behind under the load of 200 clients, and the tracking supervision then
  // holds (correctly; docs/reliability.md, "Sanitizers").
  if (kSanitizerSlowdown == 1) {
    for (const auto& s : v.cell.samples()) {
      if (s["uptime_s"].get<double>() >= before["uptime_s"].get<double>()) {
        EXPECT_NE(s["mode"], "hold") << s["hold_reason"];
      }
    }
  }
  std::printf(
      "cycle latency receipt->sent before / after the abuse: p50 %.0f / %.0f us, p99 %.0f / %.0f us, "
      "max %.0f / %.0f us; deadline misses %llu / %llu\n",
      before["latency_us"]["p50"].get<double>(), after["latency_us"]["p50"].get<double>(),
      before["latency_us"]["p99"].get<double>(), after["latency_us"]["p99"].get<double>(),
      before["latency_us"]["max"].get<double>(), after["latency_us"]["max"].get<double>(),
      static_cast<unsigned long long>(before["deadline"]["misses"].get<std::uint64_t>()),
      static_cast<unsigned long long>(after["deadline"]["misses"].get<std::uint64_t>()));
}

/// A local process already listens on the view port: by default the daemon warns and runs
/// without the view; with view.required: true it refuses to start (exit 1, naming the address
/// and port) before the link comes up.
TEST(DaemonView, BusyPortIsAWarningUnlessRequired) {
  const int blocker = ::socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  ASSERT_EQ(::bind(blocker, reinterpret_cast<const sockaddr*>(&addr), sizeof(addr)), 0);
  ASSERT_EQ(::listen(blocker, 4), 0);
  socklen_t len = sizeof(addr);
  ::getsockname(blocker, reinterpret_cast<sockaddr*>(&addr), &len);
  const std::string port = std::to_string(ntohs(addr.sin_port));
  {
    Cell cell(CellOptions{{"view.enabled=true", "view.port=" + port}, {}, {}});
    ASSERT_TRUE(cell.wait_status([](const nlohmann::json& s) { return s["mode"] != "starting"; }, 30000ms))
        << cell.daemon().log();
    const std::string log = cell.daemon().log();
    EXPECT_NE(log.find("view.address 127.0.0.1, view.port " + port), std::string::npos) << log;
    EXPECT_NE(log.find("running without it (view.required: false)"), std::string::npos) << log;
    cell.daemon().signal(SIGTERM);
    EXPECT_EQ(cell.daemon().wait(10000ms), 0) << cell.daemon().log();
  }
  {
    Cell cell(CellOptions{{"view.enabled=true", "view.port=" + port, "view.required=true"}, {}, {}});
    EXPECT_EQ(cell.daemon().wait(20000ms), 1) << cell.daemon().log();
    const std::string log = cell.daemon().log();
    EXPECT_NE(log.find("view.port " + port), std::string::npos) << log;
    EXPECT_NE(log.find("view.required: true"), std::string::npos) << log;
    EXPECT_EQ(log.find("pxi link: connected"), std::string::npos) << log;  // failed before the link
  }
  ::close(blocker);
}

/// Chromium's path: $PROXGUARD_CHROMIUM, else /usr/bin/chromium; "" when absent.
std::string chromium_path() {
  const char* env = std::getenv("PROXGUARD_CHROMIUM");
  const std::string p = env != nullptr ? env : "/usr/bin/chromium";
  return ::access(p.c_str(), X_OK) == 0 ? p : std::string();
}

/// Bounding box of the pixels of one colour in an image.
struct Box {
  int x0 = 1 << 30, y0 = 1 << 30, x1 = -1, y1 = -1, count = 0;
  void add(int x, int y) {
    x0 = std::min(x0, x);
    y0 = std::min(y0, y);
    x1 = std::max(x1, x);
    y1 = std::max(y1, y);
    ++count;
  }
};

Box colour_box(const RgbImage& img, const std::array<int, 3>& c) {
  Box b;
  for (int y = 0; y < img.height; ++y) {
    for (int x = 0; x < img.width; ++x) {
      const auto* p = img.at(x, y);
      if (p[0] == c[0] && p[1] == c[1] && p[2] == c[2]) b.add(x, y);
    }
  }
  return b;
}

/// Pixels of colour c in the screenshot inside / outside the label image's box of that colour,
/// mapped onto the canvas (canvas_x, canvas_y, canvas_w, canvas_h) and grown by `margin` of its size.
std::pair<int, int> inside_outside(const RgbImage& shot, const RgbImage& labels, const Box& lb,
                                   const std::array<int, 3>& c, int cx, int cy, int cw, int ch,
                                   double margin) {
  const double sx = static_cast<double>(cw) / labels.width;
  const double sy = static_cast<double>(ch) / labels.height;
  const double mx = margin * (lb.x1 - lb.x0 + 1) * sx + 8;
  const double my = margin * (lb.y1 - lb.y0 + 1) * sy + 8;
  const double x0 = cx + lb.x0 * sx - mx, x1 = cx + (lb.x1 + 1) * sx + mx;
  const double y0 = cy + lb.y0 * sy - my, y1 = cy + (lb.y1 + 1) * sy + my;
  int in = 0, out = 0;
  for (int y = cy; y < std::min(shot.height, cy + ch); ++y) {
    for (int x = cx; x < std::min(shot.width, cx + cw); ++x) {
      const auto* p = shot.at(x, y);
      if (p[0] != c[0] || p[1] != c[1] || p[2] != c[2]) continue;
      const bool inside = x >= x0 && x <= x1 && y >= y0 && y <= y1;
      (inside ? in : out) += 1;
    }
  }
  return {in, out};
}

TEST(DaemonView, HeadlessChromiumDrawsTheCloudAndTheCylinders) {
  const std::string chromium = chromium_path();
  if (chromium.empty()) {
    GTEST_SKIP() << "chromium is not installed (apt-get install chromium; tools/install-deps installs it): "
                    "the headless browser test of the live view is skipped";
  }
  if (!std::filesystem::exists("/usr/share/javascript/three/three.min.js")) {
    GTEST_SKIP() << "libjs-three is not installed (/usr/share/javascript/three): the page cannot draw";
  }
  ViewCell v;
  ASSERT_TRUE(v.running(30)) << v.cell.daemon().log();
  const int devtools_port = free_tcp_port();
  const auto profile = v.cell.dir().path() / "chromium-profile";
  Process browser({chromium, "--headless", "--no-sandbox", "--disable-gpu", "--use-gl=swiftshader",
                   "--enable-unsafe-swiftshader", "--hide-scrollbars", "--mute-audio", "--no-first-run",
                   "--window-size=960,890", "--user-data-dir=" + profile.string(),
                   "--remote-debugging-port=" + std::to_string(devtools_port),
                   "http://127.0.0.1:" + std::to_string(v.port) + "/"},
                  v.cell.dir().path() / "chromium.log");
  std::string page_ws;
  ASSERT_TRUE(wait_for(
      [&] {
        std::string body;
        if (http_get(devtools_port, "/json/list", &body) != 200) return false;
        const auto list = nlohmann::json::parse(body, nullptr, false);
        if (!list.is_array()) return false;
        for (const auto& t : list) {
          if (t.value("type", "") == "page" &&
              t.value("url", "").find(std::to_string(v.port)) != std::string::npos)
            page_ws = t.value("webSocketDebuggerUrl", "");
        }
        return !page_ws.empty();
      },
      60000ms, 200ms))
      << browser.log();
  DevTools dt;
  ASSERT_TRUE(dt.connect(page_ws, kIo)) << page_ws;
  const auto updates = [&] {
    const auto u = dt.eval("+document.getElementById('updates').textContent");
    return u.is_number() ? u.get<int>() : -1;
  };
  // The page counts the frames it has drawn; wait for a few (WebSocket data arrived).
  ASSERT_TRUE(wait_for([&] { return updates() >= 5; }, 60000ms, 100ms))
      << "updates " << updates() << "; error: " << dt.eval("document.getElementById('error').textContent")
      << "\n"
      << browser.log();
  const int u1 = updates();
  EXPECT_TRUE(wait_for([&] { return updates() >= u1 + 5; }, 30000ms, 100ms))
      << "the frame counter does not advance";

  // The mode the page shows is the mode the status shows (retried across a mode change).
  bool same_mode = false;
  std::string page_mode, status_mode;
  for (int i = 0; i < 50 && !same_mode; ++i) {
    page_mode = dt.eval("document.getElementById('mode').textContent").get<std::string>();
    status_mode = v.cell.status().value("mode", "");
    same_mode = page_mode == status_mode;
    if (!same_mode) std::this_thread::sleep_for(100ms);
  }
  EXPECT_TRUE(same_mode) << "page " << page_mode << ", status " << status_mode;

  // An obstacle in view (the scenario's person reaches into the sensing range), then the
  // daemon's own label image (proxguardctl snapshot --png) says where each label is.
  ASSERT_TRUE(v.cell.wait_status(
      [](const nlohmann::json& s) { return s["obstacle_points"].get<int>() >= 200; }, 60000ms))
      << "no obstacle in view";
  // The scene moves: one label image just before and one just after the screenshot; the frame
  // the page shows lies between them, so each label's region is the union of the two.
  const auto label_image = [&](const char* name, RgbImage& img) {
    const auto snap = v.cell.dir().path() / name;
    const auto r = v.cell.request({{"cmd", "snapshot"}, {"png", snap.string()}});
    ASSERT_TRUE(r.value("ok", false)) << r.dump();
    std::ifstream in(snap, std::ios::binary);
    const std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    ASSERT_TRUE(decode_png_rgb(reinterpret_cast<const std::uint8_t*>(bytes.data()), bytes.size(), img));
    ASSERT_EQ(img.width, 320);
  };
  RgbImage shot, labels, labels_after;
  label_image("labels-before.png", labels);
  const auto shot_reply = dt.call("Page.captureScreenshot", {{"format", "png"}}, kIo);
  label_image("labels-after.png", labels_after);
  ASSERT_TRUE(shot_reply.is_object() && shot_reply.contains("data"));
  const auto png = base64_decode(shot_reply["data"].get<std::string>());
  ASSERT_TRUE(decode_png_rgb(png.data(), png.size(), shot));
  {
    std::ofstream out(binary_dir() / "view-screenshot.png", std::ios::binary);
    out.write(reinterpret_cast<const char*>(png.data()), static_cast<std::streamsize>(png.size()));
  }
  if (const char* copy = std::getenv("PROXGUARD_VIEW_SCREENSHOT")) {
    std::ofstream out(copy, std::ios::binary);
    out.write(reinterpret_cast<const char*>(png.data()), static_cast<std::streamsize>(png.size()));
  }
  const auto rect = dt.eval(
      "(() => { const r = document.querySelector('#view canvas').getBoundingClientRect();"
      " return [Math.round(r.left), Math.round(r.top), Math.round(r.width), Math.round(r.height)]; })()");
  ASSERT_TRUE(rect.is_array() && rect.size() == 4) << rect.dump();
  const int cx = rect[0], cy = rect[1], cw = rect[2], ch = rect[3];
  EXPECT_LE(std::abs(cw * 3 - ch * 4), 4) << "the 3D view keeps the sensor image's 4:3: " << cw << "x" << ch;

  struct Check {
    const char* what;
    std::array<int, 3> colour;
  };
  // Label colours of the cloud (Figure 7's, docs/perception.md) and the two cylinder outlines.
  for (const Check& c : {Check{"cylinder 1 points", {0, 200, 0}}, Check{"cylinder 2 points", {0, 80, 255}},
                         Check{"obstacle points", {230, 0, 0}}}) {
    Box lb = colour_box(labels, c.colour);
    const Box later = colour_box(labels_after, c.colour);
    if (later.count > 0) {
      lb.add(later.x0, later.y0);
      lb.add(later.x1, later.y1);
      lb.count = std::min(lb.count, later.count) + 2;  // the smaller of the two (+ the corners)
    }
    ASSERT_GT(lb.count, 30) << c.what << " in the daemon's label image";
    const auto [in, out] = inside_outside(shot, labels, lb, c.colour, cx, cy, cw, ch, 0.15);
    EXPECT_GT(in, 4 * lb.count / 10) << c.what << ": too few pixels where the label image has them";
    EXPECT_LT(out, in / 10 + 20) << c.what << ": pixels where the label image has none";
    std::printf("%s: label image %d pixels; screenshot %d inside the expected region, %d outside\n", c.what,
                lb.count, in, out);
  }
  for (const Check& c :
       {Check{"cylinder 1 outline", {160, 255, 160}}, Check{"cylinder 2 outline", {150, 190, 255}}}) {
    const Box sb = colour_box(shot, c.colour);
    EXPECT_GT(sb.count, 100) << c.what << " not drawn";
  }
  browser.terminate(10000ms);
}

}  // namespace
}  // namespace proxguard::test
