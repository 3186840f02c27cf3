// Control protocol: every parse_request error path, the command classification and the exact
// key set of the status JSON contract.
#include "proxguard/protocol/control_protocol.hpp"

#include <gtest/gtest.h>

#include <random>
#include <set>

#include "proxguard/core/error.hpp"

namespace ctl = proxguard::ctl;
using nlohmann::json;

namespace {

std::string error_of(std::string_view line, std::size_t max = 4096) {
  const auto r = ctl::parse_request(line, max);
  EXPECT_FALSE(r.ok()) << line;
  return r.error;
}

ctl::Request request_of(std::string_view line) {
  const auto r = ctl::parse_request(line);
  EXPECT_TRUE(r.ok()) << line << ": " << r.error;
  return r.request.value_or(ctl::Request{});
}

}  // namespace

TEST(ControlProtocol, ParsesEveryCommand) {
  EXPECT_EQ(request_of(R"({"cmd":"status"})").cmd, ctl::Command::kStatus);
  EXPECT_EQ(request_of("{\"cmd\":\"status\"}\n").cmd, ctl::Command::kStatus);
  EXPECT_EQ(request_of("{\"cmd\":\"reload\"}\r\n").cmd, ctl::Command::kReload);
  EXPECT_EQ(request_of(R"({"cmd":"hold"})").cmd, ctl::Command::kHold);
  EXPECT_EQ(request_of(R"({"cmd":"resume"})").cmd, ctl::Command::kResume);
  const auto g = request_of(R"({"cmd":"get","key":"perception.kshp"})");
  EXPECT_EQ(g.cmd, ctl::Command::kGet);
  EXPECT_EQ(g.key, "perception.kshp");
  const auto s = request_of(R"({"cmd":"set","key":"perception.kshp","value":1.3,"persist":true})");
  EXPECT_EQ(s.cmd, ctl::Command::kSet);
  EXPECT_EQ(s.value, json(1.3));
  EXPECT_TRUE(s.persist);
  EXPECT_FALSE(request_of(R"({"cmd":"set","key":"logging.level","value":"debug"})").persist);
  const auto rs = request_of(R"({"cmd":"record","action":"start","dir":"/tmp/rec"})");
  EXPECT_EQ(rs.cmd, ctl::Command::kRecordStart);
  EXPECT_EQ(rs.dir, "/tmp/rec");
  EXPECT_EQ(request_of(R"({"cmd":"record","action":"stop"})").cmd, ctl::Command::kRecordStop);
  const auto sn = request_of(R"({"cmd":"snapshot","png":"a.png","ply":"b.ply"})");
  EXPECT_EQ(sn.cmd, ctl::Command::kSnapshot);
  EXPECT_EQ(sn.png, "a.png");
  EXPECT_EQ(sn.ply, "b.ply");
  EXPECT_EQ(request_of(R"({"cmd":"snapshot","ply":"b.ply"})").png, "");
}

TEST(ControlProtocol, RejectsOversize) {
  const std::string line = R"({"cmd":"status"})";  // 16 bytes
  EXPECT_TRUE(ctl::parse_request(line, 16).ok());
  EXPECT_EQ(error_of(line, 15), "request of 16 bytes exceeds the limit of 15 bytes");
  EXPECT_EQ(error_of(std::string(5000, ' ')), "request of 5000 bytes exceeds the limit of 4096 bytes");
}

TEST(ControlProtocol, RejectsMalformedJson) {
  EXPECT_EQ(error_of(""), "malformed JSON");
  EXPECT_EQ(error_of("{"), "malformed JSON");
  EXPECT_EQ(error_of(R"({"cmd":"status"} trailing)"), "malformed JSON");
  EXPECT_EQ(error_of("\xff\xfe"), "malformed JSON");
  EXPECT_EQ(error_of("[1,2]"), "request must be a JSON object");
  EXPECT_EQ(error_of("42"), "request must be a JSON object");
}

TEST(ControlProtocol, RejectsANulByteAnywhere) {
  using namespace std::string_literals;
  EXPECT_EQ(error_of("{\"cmd\":\"status\"}\0"s), "request contains a NUL byte at offset 16");
  EXPECT_EQ(error_of("{\"cmd\":\"status\"}\0{\"cmd\":\"hold\"}\n"s),
            "request contains a NUL byte at offset 16");
  EXPECT_EQ(error_of("\0{\"cmd\":\"status\"}"s), "request contains a NUL byte at offset 0");
  EXPECT_EQ(error_of("{\"cmd\":\"sta\0tus\"}"s), "request contains a NUL byte at offset 11");
}

TEST(ControlProtocol, RejectsBadCommandField) {
  EXPECT_EQ(error_of("{}"), "missing \"cmd\"");
  EXPECT_EQ(error_of(R"({"cmd":7})"), "\"cmd\" must be a string");
  EXPECT_EQ(error_of(R"({"cmd":"reboot"})"), "unknown command \"reboot\"");
  EXPECT_EQ(error_of(R"({"cmd":"status","x":1})"), "status: unknown field \"x\"");
}

TEST(ControlProtocol, RejectsBadFields) {
  EXPECT_EQ(error_of(R"({"cmd":"get"})"), "get: missing \"key\"");
  EXPECT_EQ(error_of(R"({"cmd":"get","key":3})"), "get: \"key\" must be a string");
  EXPECT_EQ(error_of(R"({"cmd":"get","key":""})"), "get: \"key\" must not be empty");
  EXPECT_EQ(error_of(R"({"cmd":"set","value":1})"), "set: missing \"key\"");
  EXPECT_EQ(error_of(R"({"cmd":"set","key":"a"})"), "set: missing \"value\"");
  EXPECT_EQ(error_of(R"({"cmd":"set","key":"a","value":[1]})"),
            "set: \"value\" must be a number, a boolean or a string");
  EXPECT_EQ(error_of(R"({"cmd":"set","key":"a","value":null})"),
            "set: \"value\" must be a number, a boolean or a string");
  EXPECT_EQ(error_of(R"({"cmd":"set","key":"a","value":1,"persist":"yes"})"),
            "set: \"persist\" must be true or false");
  EXPECT_EQ(error_of(R"({"cmd":"set","key":"a","value":1,"pesist":true})"), "set: unknown field \"pesist\"");
  EXPECT_EQ(error_of(R"({"cmd":"record"})"), "record: missing \"action\"");
  EXPECT_EQ(error_of(R"({"cmd":"record","action":"pause"})"),
            "record: \"action\" must be \"start\" or \"stop\", not \"pause\"");
  EXPECT_EQ(error_of(R"({"cmd":"record","action":"start"})"), "record start: missing \"dir\"");
  EXPECT_EQ(error_of(R"({"cmd":"record","action":"start","dir":false})"),
            "record start: \"dir\" must be a string");
  EXPECT_EQ(error_of(R"({"cmd":"record","action":"stop","dir":"x"})"), "record: unknown field \"dir\"");
  EXPECT_EQ(error_of(R"({"cmd":"snapshot"})"), "snapshot: needs \"png\" or \"ply\" (or both)");
  EXPECT_EQ(error_of(R"({"cmd":"snapshot","png":1})"), "snapshot: \"png\" must be a string");
  EXPECT_EQ(error_of(R"({"cmd":"snapshot","png":"a","pcd":"b"})"), "snapshot: unknown field \"pcd\"");
}

TEST(ControlProtocol, RejectsDuplicateKeys) {
  // The last value would win silently: this one would hold the arm.
  EXPECT_EQ(error_of(R"({"cmd":"status","cmd":"hold"})"), "duplicate key \"cmd\": every key may appear once");
  EXPECT_EQ(error_of(R"({"cmd":"set","key":"perception.kshp","value":1.3,"value":9})"),
            "duplicate key \"value\": every key may appear once");
  EXPECT_EQ(error_of(R"({"cmd":"set","key":"a","value":1,"x":{"k":1,"k":2}})"),
            "duplicate key \"k\": every key may appear once");
  // The same key in different objects is fine (here: then refused as an unknown field).
  EXPECT_EQ(error_of(R"({"cmd":"status","x":{"cmd":1}})"), "status: unknown field \"x\"");
}

TEST(ControlProtocol, NeverThrowsOnRandomBytes) {
  std::mt19937 rng(6);
  const std::string seeds[] = {R"({"cmd":"set","key":"perception.kshp","value":1.3})",
                               R"({"cmd":"record","action":"start","dir":"/x"})",
                               R"({"cmd":"snapshot","png":"a"})"};
  int accepted = 0;
  for (int i = 0; i < 20000; ++i) {
    std::string s = seeds[static_cast<std::size_t>(i) % 3];
    const int edits = 1 + static_cast<int>(rng() % 4);
    for (int e = 0; e < edits; ++e) {
      const std::size_t pos = rng() % s.size();
      switch (rng() % 3) {
        case 0:
          s[pos] = static_cast<char>(rng() % 256);
          break;
        case 1:
          s.erase(pos, 1);
          break;
        default:
          s.insert(pos, 1, static_cast<char>(rng() % 256));
          break;
      }
      if (s.empty()) s = "x";
    }
    const auto r = ctl::parse_request(s, 64);
    EXPECT_NE(r.ok(), !r.error.empty());
    accepted += r.ok() ? 1 : 0;
  }
  EXPECT_LT(accepted, 20000);
}

TEST(ControlProtocol, ClassifiesChangingCommands) {
  EXPECT_FALSE(ctl::is_changing(ctl::Command::kStatus));
  EXPECT_FALSE(ctl::is_changing(ctl::Command::kGet));
  for (auto c : {ctl::Command::kSet, ctl::Command::kReload, ctl::Command::kHold, ctl::Command::kResume,
                 ctl::Command::kRecordStart, ctl::Command::kRecordStop, ctl::Command::kSnapshot}) {
    EXPECT_TRUE(ctl::is_changing(c)) << ctl::command_name(c);
  }
}

TEST(ControlProtocol, KeyAliasesAndReplies) {
  EXPECT_EQ(ctl::canonical_key("kshp"), "perception.kshp");
  EXPECT_EQ(ctl::canonical_key("sensing_range"), "perception.sensing_range_m");
  EXPECT_EQ(ctl::canonical_key("controller.attraction_gain"), "controller.attraction_gain");
  EXPECT_EQ(ctl::to_line(ctl::ok_reply()), "{\"ok\":true}\n");
  EXPECT_EQ(ctl::to_line(ctl::ok_reply(json{{"value", 1.5}, {"ok", false}})),
            "{\"ok\":true,\"value\":1.5}\n");
  EXPECT_EQ(ctl::to_line(ctl::error_reply("no")), "{\"error\":\"no\",\"ok\":false}\n");
  EXPECT_EQ(ctl::to_line(json("\xff")), "\"\xEF\xBF\xBD\"\n");  // invalid UTF-8 replaced, no throw
}

namespace {

std::set<std::string> keys(const json& j) {
  std::set<std::string> out;
  for (const auto& [k, v] : j.items()) out.insert(k);
  return out;
}

ctl::StatusSnapshot sample_status() {
  ctl::StatusSnapshot s;
  s.mode = ctl::Mode::kCap;
  s.uptime_s = 12.5;
  s.frames = {300, 298, 2};
  s.deadline.budget_ms = 33.0;
  s.deadline.misses = 4;
  s.deadline.consecutive_misses = 1;
  s.latency_us.p50 = 4100.0;
  s.latency_us.p99 = 9000.0;
  s.latency_us.p999 = 12000.0;
  s.latency_us.max = 15000.0;
  s.latency_us.controlled_sent = {150.0, 480.0, 700.0, 34000.0};
  s.deadline.causes = {{"late:send", 1}, {"not-sent:disconnected", 3}};
  s.sensor = {"replay", true, 29.9};
  s.link = {true, "127.0.0.1:30330", 3, 1};
  s.params = {1.3, 0.45};
  s.obstacle_points = 812;
  s.hidden_points = 40;
  s.min_distance_m = 0.21;
  s.joints.measured = {0.1, -0.2, 0.3};
  s.joints.commanded = {0.11, -0.21, 0.31};
  s.threads = {{"capture", 0, "fifo", 80}, {"control", 1, "fifo", 75}};
  s.hold_reason = "none";
  s.params_version = 3;
  s.tracking = {0.01, 0.05, 1, 33.3};
  s.recording = {true, "/var/lib/proxguard/rec", 120, 2, ""};
  s.overrides = {{"perception.kshp", "1.3", "set"}};
  s.link_detail.holds_sent = 2;
  s.source_detail.backoff_ms = 400;
  s.ssm.enabled = true;
  s.ssm.stopped = true;
  s.ssm.scale = 0.0;
  s.ssm.limiting = "upper_arm";
  s.ssm.reaction_time_s = 0.071;
  s.ssm.stops = 1;
  s.ssm.scaled_cycles = 4;
  s.ssm.retreat_cycles = 3;
  s.ssm.retreating = true;
  s.ssm.cylinders = {{"upper_arm", 0.21, 1.5, 0.14, 0.0, 0.222},
                     {"lower_arm", std::nullopt, 0.0, std::nullopt, 0.0, 0.0}};
  s.sensors = {{"front", "freenect", true, false, true, 29.8, 300, 2, 0, 1850.0, 812},
               {"side", "replay", false, true, false, 0.0, 12, 0, 3, std::nullopt, 0}};
  s.fusion = {1, 1, 1, {"side"}, {{"upper_arm", 0.75}, {"lower_arm", 0.5}}};
  return s;
}

}  // namespace

TEST(ControlProtocol, StatusJsonHasExactlyTheContractKeys) {
  const json j = ctl::to_json(sample_status());
  using S = std::set<std::string>;
  EXPECT_EQ(keys(j), (S{"mode",
                        "uptime_s",
                        "frames",
                        "deadline",
                        "latency_us",
                        "sensor",
                        "link",
                        "params",
                        "obstacle_points",
                        "hidden_points",
                        "min_distance_m",
                        "joints",
                        "threads",
                        "hold_reason",
                        "params_version",
                        "cap_entries",
                        "constraint_failures",
                        "tracking",
                        "recording",
                        "overrides",
                        "link_detail",
                        "source_detail",
                        "state",
                        "ssm",
                        "sensors",
                        "fusion"}));
  ASSERT_EQ(j["sensors"].size(), 2U);
  EXPECT_EQ(keys(j["sensors"][0]), (S{"name", "source", "connected", "stalled", "fused", "fps", "received",
                                      "dropped", "errors", "latency_us", "obstacle_points"}));
  EXPECT_TRUE(j["sensors"][1]["latency_us"].is_null());
  EXPECT_EQ(keys(j["fusion"]), (S{"required", "live", "fused", "stalled", "cylinders"}));
  EXPECT_EQ(keys(j["fusion"]["cylinders"][0]), (S{"name", "coverage"}));
  EXPECT_EQ(keys(j["ssm"]), (S{"enabled", "stopped", "retreating", "scale", "limiting", "reaction_time_s",
                               "stops", "scaled_cycles", "retreat_cycles", "cylinders"}));
  EXPECT_EQ(keys(j["ssm"]["cylinders"][0]),
            (S{"name", "separation_m", "closing_speed_m_s", "time_to_contact_s", "protective_m", "stop_m"}));
  EXPECT_TRUE(j["ssm"]["cylinders"][1]["separation_m"].is_null());
  EXPECT_TRUE(j["ssm"]["cylinders"][1]["time_to_contact_s"].is_null());
  EXPECT_EQ(keys(j["tracking"]), (S{"error_rad", "max_error_rad", "faults", "control_period_ms"}));
  EXPECT_EQ(keys(j["recording"]), (S{"active", "dir", "written", "dropped", "error"}));
  EXPECT_EQ(keys(j["overrides"][0]), (S{"key", "value", "origin"}));
  EXPECT_EQ(keys(j["link_detail"]),
            (S{"commands_sent", "dropped_ring_full", "dropped_disconnected", "dropped_stale_session",
               "dropped_too_old", "dropped_invalid", "holds_sent", "heartbeat_timeouts", "decode_errors",
               "states_replayed", "states_wrong_joint_count", "flood_pauses", "flooded"}));
  EXPECT_EQ(keys(j["source_detail"]),
            (S{"errors", "reconnects", "reconnect_attempts", "backoff_ms", "bad_frames", "ended"}));
  EXPECT_EQ(keys(j["state"]), (S{"check", "age_ms", "implausible", "stale", "joint_count"}));
  EXPECT_EQ(keys(j["frames"]), (S{"received", "processed", "dropped"}));
  EXPECT_EQ(keys(j["deadline"]), (S{"budget_ms", "misses", "consecutive_misses", "causes"}));
  EXPECT_EQ(keys(j["latency_us"]), (S{"p50", "p99", "p999", "max", "receipt_classified",
                                      "classified_controlled", "controlled_sent"}));
  EXPECT_EQ(keys(j["latency_us"]["controlled_sent"]), (S{"p50", "p99", "p999", "max"}));
  EXPECT_EQ(keys(j["sensor"]), (S{"source", "connected", "fps"}));
  EXPECT_EQ(keys(j["link"]), (S{"connected", "peer", "reconnects", "errors"}));
  EXPECT_EQ(keys(j["params"]), (S{"kshp", "sensing_range_m"}));
  EXPECT_EQ(keys(j["joints"]), (S{"measured", "commanded"}));
  ASSERT_EQ(j["threads"].size(), 2U);
  EXPECT_EQ(keys(j["threads"][0]), (S{"name", "cpu", "policy", "priority"}));
  // Exact text of a small, fully-known snapshot (nlohmann sorts keys).
  ctl::StatusSnapshot s;
  s.sensor.source = "sim";
  EXPECT_EQ(
      ctl::to_json(s).dump(),
      R"({"cap_entries":0,"constraint_failures":0,)"
      R"("deadline":{"budget_ms":0.0,"causes":{},"consecutive_misses":0,"misses":0},)"
      R"("frames":{"dropped":0,"processed":0,"received":0},)"
      R"("fusion":{"cylinders":[],"fused":0,"live":0,"required":1,"stalled":[]},)"
      R"("hidden_points":0,"hold_reason":"starting",)"
      R"("joints":{"commanded":[],"measured":[]},)"
      R"("latency_us":{"classified_controlled":{"max":0.0,"p50":0.0,"p99":0.0,"p999":0.0},)"
      R"("controlled_sent":{"max":0.0,"p50":0.0,"p99":0.0,"p999":0.0},"max":0.0,"p50":0.0,"p99":0.0,"p999":0.0,)"
      R"("receipt_classified":{"max":0.0,"p50":0.0,"p99":0.0,"p999":0.0}},)"
      R"("link":{"connected":false,"errors":0,"peer":"","reconnects":0},)"
      R"("link_detail":{"commands_sent":0,"decode_errors":0,"dropped_disconnected":0,"dropped_invalid":0,)"
      R"("dropped_ring_full":0,"dropped_stale_session":0,"dropped_too_old":0,"flood_pauses":0,"flooded":false,)"
      R"("heartbeat_timeouts":0,"holds_sent":0,"states_replayed":0,"states_wrong_joint_count":0},)"
      R"("min_distance_m":null,)"
      R"("mode":"starting","obstacle_points":0,"overrides":[],"params":{"kshp":0.0,"sensing_range_m":0.0},)"
      R"("params_version":0,"recording":{"active":false,"dir":"","dropped":0,"error":"","written":0},)"
      R"("sensor":{"connected":false,"fps":0.0,"source":"sim"},"sensors":[],)"
      R"("source_detail":{"backoff_ms":0,"bad_frames":0,"ended":false,"errors":0,"reconnect_attempts":0,)"
      R"("reconnects":0},"ssm":{"cylinders":[],"enabled":false,"limiting":null,"reaction_time_s":0.0,)"
      R"("retreat_cycles":0,"retreating":false,"scale":1.0,"scaled_cycles":0,"stopped":false,"stops":0},)"
      R"("state":{"age_ms":0.0,"check":"","implausible":0,"joint_count":0,"stale":0},)"
      R"("threads":[],"tracking":{"control_period_ms":0.0,"error_rad":0.0,"faults":0,"max_error_rad":0.0},)"
      R"("uptime_s":0.0})");
}

TEST(ControlProtocol, StatusRoundTripsAndReportsMissingKeys) {
  const auto s = sample_status();
  const json j = ctl::to_json(s);
  const auto back = ctl::status_from_json(j);
  EXPECT_EQ(ctl::to_json(back), j);
  EXPECT_EQ(back.mode, ctl::Mode::kCap);
  EXPECT_DOUBLE_EQ(*back.min_distance_m, 0.21);
  EXPECT_EQ(back.threads[1].name, "control");
  EXPECT_DOUBLE_EQ(back.latency_us.controlled_sent.max, 34000.0);
  EXPECT_EQ(back.deadline.causes.at("not-sent:disconnected"), 3U);

  json missing = j;
  missing["link"].erase("peer");
  try {
    (void)ctl::status_from_json(missing);
    FAIL() << "no throw";
  } catch (const proxguard::InputError& e) {
    EXPECT_STREQ(e.what(), "status: missing \"link.peer\"");
  }
  json wrong = j;
  wrong["frames"]["dropped"] = "two";
  EXPECT_THROW((void)ctl::status_from_json(wrong), proxguard::InputError);
  json mode = j;
  mode["mode"] = "sleep";
  EXPECT_THROW((void)ctl::status_from_json(mode), proxguard::InputError);
  json none = j;
  none["min_distance_m"] = nullptr;
  EXPECT_FALSE(ctl::status_from_json(none).min_distance_m.has_value());
}

TEST(ControlProtocol, RepliesRoundTripAndNameWhatIsMissing) {
  ctl::SetReply set{"perception.kshp", json(1.3), 4, false, true, "/etc/proxguard/overrides.yaml", ""};
  json j = ctl::to_json(set);
  EXPECT_EQ(j, json::parse(
                   R"({"ok":true,"key":"perception.kshp","value":1.3,"params_version":4,)"
                   R"("applied":false,"persisted":true,"overrides_file":"/etc/proxguard/overrides.yaml"})"));
  ctl::SetReply back;
  back.applied = true;
  ctl::from_reply(j, back);
  EXPECT_FALSE(back.applied);
  EXPECT_EQ(back.overrides_file, "/etc/proxguard/overrides.yaml");
  EXPECT_TRUE(back.persisted);
  set.persisted = false;
  EXPECT_FALSE(ctl::to_json(set).contains("overrides_file"));
  // The old daemon's answer (a path where a boolean belongs) is named, not a type_error.
  j["persisted"] = "/etc/proxguard/proxguard.yaml";
  try {
    ctl::from_reply(j, back);
    FAIL() << "no throw";
  } catch (const proxguard::InputError& e) {
    EXPECT_STREQ(e.what(), "set reply: \"persisted\" must be a boolean");
  }

  const ctl::ReloadReply reload{7, true, {"perception.kshp"}, {"sensor.fps"}, {}};
  ctl::ReloadReply rb;
  ctl::from_reply(ctl::to_json(reload), rb);
  EXPECT_EQ(rb.params_version, 7U);
  EXPECT_TRUE(rb.applied);
  EXPECT_EQ(rb.changed, std::vector<std::string>{"perception.kshp"});
  EXPECT_EQ(rb.restart_required, std::vector<std::string>{"sensor.fps"});
  json old_names =
      json::parse(R"({"ok":true,"params_version":7,"applied":true,"changed":[],"restart_needed":[]})");
  try {
    ctl::from_reply(old_names, rb);
    FAIL() << "no throw";
  } catch (const proxguard::InputError& e) {
    EXPECT_STREQ(e.what(), "reload reply: missing \"restart_required\"");
  }

  ctl::ModeReply mode;
  ctl::from_reply(ctl::to_json(ctl::ModeReply{ctl::Mode::kHold, "operator"}), mode);
  EXPECT_EQ(mode.mode, ctl::Mode::kHold);
  EXPECT_EQ(mode.hold_reason, "operator");
  ctl::RecordStopReply stop;
  ctl::from_reply(ctl::to_json(ctl::RecordStopReply{"/r", 10, 1, ""}), stop);
  EXPECT_EQ(stop.frames, 10U);
  EXPECT_TRUE(stop.error.empty());
  ctl::SnapshotReply snap;
  ctl::from_reply(ctl::to_json(ctl::SnapshotReply{5, 320, 240, "/a.png", ""}), snap);
  EXPECT_EQ(snap.png, "/a.png");
  EXPECT_EQ(snap.ply, "");
  ctl::GetReply get;
  ctl::from_reply(ctl::to_json(ctl::GetReply{"perception.kshp", json(1.2), true}), get);
  EXPECT_EQ(get.value, json(1.2));
  EXPECT_THROW(ctl::from_reply(ctl::error_reply("no"), get), proxguard::InputError);
}
