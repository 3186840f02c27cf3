// The live view's messages (ops/view_frame.hpp) on hand-made frames: the grid stride, the point
// codes and the little-endian layout of the binary cloud message, the JSON text message
// (column-major poses, null distances, the palette of `proxguard classify --out-png`); and the
// view server in-process: the page, 404 for anything else, and one frame over a WebSocket.
#include "ops/view_frame.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <limits>
#include <nlohmann/json.hpp>
#include <string>

#include "ops/view_server.hpp"
#include "support/web_client.hpp"

namespace proxguard::daemon {
namespace {

using namespace std::chrono_literals;

std::uint32_t u32(const std::string& s, std::size_t at) {
  std::uint32_t v = 0;
  for (int i = 3; i >= 0; --i) v = (v << 8) | static_cast<std::uint8_t>(s[at + static_cast<std::size_t>(i)]);
  return v;
}

float f32(const std::string& s, std::size_t at) {
  const std::uint32_t bits = u32(s, at);
  float f = 0.0F;
  std::memcpy(&f, &bits, sizeof f);
  return f;
}

/// 4 x 3 pixels:  M0 O  I  -     (M0/M1: manipulator of cylinder 0/1, Mb: body capsule alone,
///                I  M1 Mb O      O: obstacle, I: ignored, -: invalid)
///                O  I  I  M0     pixel i at (i, 10 + i, 20 + i) metres, NaN where invalid.
ViewFrame small_frame() {
  ViewFrame f;
  f.frame = 0x1'0000'0007ULL;  // the message keeps the low 32 bits
  f.width = 4;
  f.height = 3;
  const Label M = Label::kManipulator, O = Label::kObstacle, I = Label::kIgnored, X = Label::kInvalid;
  f.labels = {M, O, I, X, I, M, M, O, O, I, I, M};
  f.cylinder = {0, 255, 255, 255, 255, 1, kBodyCapsule, 255, 255, 255, 255, 0};
  for (int i = 0; i < 12; ++i) {
    const bool invalid = f.labels[static_cast<std::size_t>(i)] == X;
    const float nan = std::numeric_limits<float>::quiet_NaN();
    f.xyz.push_back(invalid ? nan : static_cast<float>(i));
    f.xyz.push_back(invalid ? nan : static_cast<float>(10 + i));
    f.xyz.push_back(invalid ? nan : static_cast<float>(20 + i));
  }
  return f;
}

TEST(ViewFrame, StrideKeepsTheValidPixelsWithinMaxPoints) {
  EXPECT_EQ(view_stride(76800, 20000), 2);  // 320 x 240, all valid: 76800 / 4 = 19200 <= 20000
  EXPECT_EQ(view_stride(76800, 19199), 3);
  EXPECT_EQ(view_stride(1000, 1000), 1);
  EXPECT_EQ(view_stride(0, 1000), 1);
}

TEST(ViewFrame, CloudMessageHoldsEveryValidPixelOnTheGrid) {
  const ViewFrame f = small_frame();
  const std::string m = encode_view_cloud(f, 100);
  ASSERT_EQ(m.substr(0, 4), "PGV1");
  EXPECT_EQ(u32(m, 4), 7U);
  const std::uint32_t n = u32(m, 8);
  ASSERT_EQ(n, 11U);  // 12 pixels, one invalid
  EXPECT_EQ(u32(m, 12), 1U);
  ASSERT_EQ(m.size(), 16U + 13U * n);
  const int pixels[11] = {0, 1, 2, 4, 5, 6, 7, 8, 9, 10, 11};
  const std::uint8_t codes[11] = {2, 1, 0, 0, 3, 6, 1, 1, 0, 0, 2};
  for (std::uint32_t k = 0; k < n; ++k) {
    EXPECT_EQ(f32(m, 16 + 12 * k), static_cast<float>(pixels[k])) << k;
    EXPECT_EQ(f32(m, 16 + 12 * k + 4), static_cast<float>(10 + pixels[k])) << k;
    EXPECT_EQ(f32(m, 16 + 12 * k + 8), static_cast<float>(20 + pixels[k])) << k;
    EXPECT_EQ(static_cast<std::uint8_t>(m[16 + 12 * n + k]), codes[k]) << k;
  }
}

TEST(ViewFrame, CloudMessageGrowsTheStrideUntilTheGridFits) {
  // 11 valid pixels, at most 3: stride 2 (11 <= 3 * 4) leaves the grid (0,0) (2,0) (0,2) (2,2),
  // 4 points, too many; stride 3 leaves (0,0) and the invalid (3,0): one point.
  const std::string m = encode_view_cloud(small_frame(), 3);
  ASSERT_EQ(u32(m, 8), 1U);
  EXPECT_EQ(u32(m, 12), 3U);
  EXPECT_EQ(f32(m, 16), 0.0F);
  EXPECT_EQ(f32(m, 20), 10.0F);
  EXPECT_EQ(static_cast<std::uint8_t>(m[28]), 2);
}

TEST(ViewFrame, CloudMessageOfAnEmptyFrameHasNoPoints) {
  ViewFrame f;
  f.width = 320;
  f.height = 240;  // no pixel buffers (no snapshot yet)
  const std::string m = encode_view_cloud(f, 1000);
  EXPECT_EQ(m.size(), 16U);
  EXPECT_EQ(u32(m, 8), 0U);
}

TEST(ViewFrame, StateMessage) {
  ViewFrame f = small_frame();
  f.mode = "hold";
  f.hold_reason = "operator";
  f.base_from_sensor = Iso3::Identity();
  f.base_from_sensor.translation() = Vec3(1.6, 0.0, 0.9);
  ViewCylinder c;
  c.name = "upper";
  c.radius_m = 0.07;
  c.force = Vec3(0.5, -0.25, 0.0);
  f.cylinders.push_back(c);
  f.latency_us = 1234.0;
  const auto j = nlohmann::json::parse(encode_view_state(f));
  EXPECT_EQ(j["type"], "frame");
  EXPECT_EQ(j["frame"], 0x1'0000'0007ULL);
  EXPECT_EQ(j["mode"], "hold");
  EXPECT_EQ(j["hold_reason"], "operator");
  EXPECT_TRUE(j["min_distance_m"].is_null());  // +inf: no obstacle
  EXPECT_TRUE(j["latency_p99_us"].is_null());  // < 0: unknown
  EXPECT_EQ(j["latency_us"], 1234.0);
  const auto& pose = j["sensor"]["pose"];
  ASSERT_EQ(pose.size(), 16U);
  EXPECT_EQ(pose[12], 1.6);  // column-major: translation in elements 12..14
  EXPECT_EQ(pose[14], 0.9);
  EXPECT_EQ(pose[15], 1.0);
  EXPECT_EQ(j["cylinders"][0]["name"], "upper");
  EXPECT_TRUE(j["cylinders"][0]["min_distance_m"].is_null());
  EXPECT_EQ(j["cylinders"][0]["force"], nlohmann::json::array({0.5, -0.25, 0.0}));
  ASSERT_EQ(j["palette"].size(), 7U);
  EXPECT_EQ(j["palette"][0], nlohmann::json::array({128, 128, 128}));
  EXPECT_EQ(j["palette"][1], nlohmann::json::array({230, 0, 0}));
  EXPECT_EQ(j["palette"][2], nlohmann::json::array({0, 200, 0}));
  EXPECT_EQ(j["palette"][3], nlohmann::json::array({0, 80, 255}));
  EXPECT_EQ(j["palette"][6], nlohmann::json::array({0, 200, 200}));
}

TEST(ViewServer, ServesThePageAnswers404AndSendsFrames) {
  ViewServerOptions o;
  o.port = 0;
  o.rate_hz = 20.0;
  o.three_dir = "/nonexistent";
  int calls = 0;
  ViewServer server(o, [&](ViewFrame& f) {
    f = small_frame();
    f.frame = static_cast<std::uint64_t>(++calls);
    return true;
  });
  EXPECT_NE(server.missing_files().find("/nonexistent/three.min.js"), std::string::npos);
  server.start();
  const int port = server.port();
  EXPECT_EQ(server.url(), "http://127.0.0.1:" + std::to_string(port) + "/");
  std::string body;
  EXPECT_EQ(test::http_get(port, "/", &body), 200);
  EXPECT_EQ(body, view_page_html());
  EXPECT_EQ(test::http_get(port, "/three.min.js", &body), 404);
  EXPECT_NE(body.find("libjs-three"), std::string::npos);
  EXPECT_EQ(test::http_get(port, "/nothing"), 404);
  EXPECT_EQ(calls, 0) << "no WebSocket open: the provider is not called";
  test::WsClient ws;
  ASSERT_TRUE(ws.connect(port, "/ws", 5000ms));
  std::string payload;
  bool text = false;
  ASSERT_TRUE(ws.read(payload, text, 5000ms));
  EXPECT_TRUE(text);
  const auto j = nlohmann::json::parse(payload);
  ASSERT_TRUE(ws.read(payload, text, 5000ms));
  EXPECT_FALSE(text);
  EXPECT_EQ(u32(payload, 4), j["frame"].get<std::uint32_t>());
  EXPECT_EQ(u32(payload, 8), 11U);
  server.stop();
  const auto c = server.counters();
  EXPECT_GE(c.websockets, 1U);
  EXPECT_EQ(c.not_found, 2U);
  EXPECT_GE(c.pages, 1U);
}

}  // namespace
}  // namespace proxguard::daemon
