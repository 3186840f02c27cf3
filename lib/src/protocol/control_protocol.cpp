// Control-socket protocol: request parsing and the status contract (docs/control-protocol.md).
#include "proxguard/protocol/control_protocol.hpp"

#include <algorithm>
#include <array>
#include <exception>
#include <initializer_list>

#include "proxguard/core/error.hpp"

namespace proxguard::ctl {
namespace {

using nlohmann::json;

ParseResult fail(std::string message) {
  ParseResult r;
  r.error = std::move(message);
  return r;
}

// Every member of `object` must be one of `allowed`; returns the first stranger or "".
std::string unknown_member(const json& object, std::initializer_list<std::string_view> allowed) {
  for (const auto& [name, value] : object.items()) {
    bool known = false;
    for (auto a : allowed) known = known || name == a;
    if (!known) return name;
  }
  return {};
}

// A required (or optional, when `required` is false) non-empty string member.
bool string_member(const json& object, const char* cmd, const char* name, bool required, std::string& out,
                   std::string& error) {
  const auto it = object.find(name);
  if (it == object.end()) {
    if (required) error = std::string(cmd) + ": missing \"" + name + "\"";
    return !required;
  }
  if (!it->is_string()) {
    error = std::string(cmd) + ": \"" + name + "\" must be a string";
    return false;
  }
  out = it->get<std::string>();
  if (out.empty()) {
    error = std::string(cmd) + ": \"" + name + "\" must not be empty";
    return false;
  }
  return true;
}

ParseResult parse_object(const json& j) {
  if (!j.is_object()) return fail("request must be a JSON object");
  const auto cmd_it = j.find("cmd");
  if (cmd_it == j.end()) return fail("missing \"cmd\"");
  if (!cmd_it->is_string()) return fail("\"cmd\" must be a string");
  const std::string cmd = cmd_it->get<std::string>();

  Request r;
  std::string error;
  auto strangers = [&](std::initializer_list<std::string_view> allowed) -> std::string {
    const std::string u = unknown_member(j, allowed);
    return u.empty() ? std::string{} : cmd + ": unknown field \"" + u + "\"";
  };

  if (cmd == "status" || cmd == "reload" || cmd == "hold" || cmd == "resume") {
    if (auto e = strangers({"cmd"}); !e.empty()) return fail(e);
    r.cmd = cmd == "status"   ? Command::kStatus
            : cmd == "reload" ? Command::kReload
            : cmd == "hold"   ? Command::kHold
                              : Command::kResume;
  } else if (cmd == "get") {
    if (auto e = strangers({"cmd", "key"}); !e.empty()) return fail(e);
    if (!string_member(j, "get", "key", true, r.key, error)) return fail(error);
    r.cmd = Command::kGet;
  } else if (cmd == "set") {
    if (auto e = strangers({"cmd", "key", "value", "persist"}); !e.empty()) return fail(e);
    if (!string_member(j, "set", "key", true, r.key, error)) return fail(error);
    const auto v = j.find("value");
    if (v == j.end()) return fail("set: missing \"value\"");
    if (!(v->is_number() || v->is_boolean() || v->is_string())) {
      return fail("set: \"value\" must be a number, a boolean or a string");
    }
    r.value = *v;
    if (const auto p = j.find("persist"); p != j.end()) {
      if (!p->is_boolean()) return fail("set: \"persist\" must be true or false");
      r.persist = p->get<bool>();
    }
    r.cmd = Command::kSet;
  } else if (cmd == "record") {
    std::string action;
    if (!string_member(j, "record", "action", true, action, error)) return fail(error);
    if (action == "start") {
      if (auto e = strangers({"cmd", "action", "dir"}); !e.empty()) return fail(e);
      if (!string_member(j, "record start", "dir", true, r.dir, error)) return fail(error);
      r.cmd = Command::kRecordStart;
    } else if (action == "stop") {
      if (auto e = strangers({"cmd", "action"}); !e.empty()) return fail(e);
      r.cmd = Command::kRecordStop;
    } else {
      return fail("record: \"action\" must be \"start\" or \"stop\", not \"" + action + "\"");
    }
  } else if (cmd == "snapshot") {
    if (auto e = strangers({"cmd", "png", "ply"}); !e.empty()) return fail(e);
    if (!string_member(j, "snapshot", "png", false, r.png, error)) return fail(error);
    if (!string_member(j, "snapshot", "ply", false, r.ply, error)) return fail(error);
    if (r.png.empty() && r.ply.empty()) return fail("snapshot: needs \"png\" or \"ply\" (or both)");
    r.cmd = Command::kSnapshot;
  } else {
    return fail("unknown command \"" + cmd + "\"");
  }
  ParseResult ok;
  ok.request = std::move(r);
  return ok;
}

}  // namespace

ParseResult parse_request(std::string_view line, std::size_t max_bytes) noexcept {
  try {
    if (!line.empty() && line.back() == '\n') line.remove_suffix(1);
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
    if (line.size() > max_bytes) {
      return fail("request of " + std::to_string(line.size()) + " bytes exceeds the limit of " +
                  std::to_string(max_bytes) + " bytes");
    }
    // nlohmann's lexer ends the input at a NUL byte: without this check the bytes after it
    // (another request, garbage) would be ignored and the line accepted.
    if (const std::size_t nul = line.find('\0'); nul != std::string_view::npos) {
      return fail("request contains a NUL byte at offset " + std::to_string(nul));
    }
    // A key given twice would otherwise be resolved silently (the last one wins: a request
    // {"cmd":"status","cmd":"hold"} would hold), so the parser callback records every key of
    // every object and the request is refused when one repeats.
    std::vector<std::vector<std::string>> keys;
    std::string duplicate;
    const json::parser_callback_t check = [&](int, json::parse_event_t event, json& parsed) {
      if (event == json::parse_event_t::object_start) {
        keys.emplace_back();
      } else if (event == json::parse_event_t::object_end) {
        if (!keys.empty()) keys.pop_back();
      } else if (event == json::parse_event_t::key && !keys.empty() && parsed.is_string()) {
        const std::string& k = parsed.get_ref<const std::string&>();
        auto& seen = keys.back();
        if (duplicate.empty() && std::find(seen.begin(), seen.end(), k) != seen.end()) duplicate = k;
        seen.push_back(k);
      }
      return true;
    };
    json j = json::parse(line, check, /*allow_exceptions=*/false);
    if (j.is_discarded()) return fail("malformed JSON");
    if (!duplicate.empty()) return fail("duplicate key \"" + duplicate + "\": every key may appear once");
    return parse_object(j);
  } catch (const std::exception& e) {
    try {
      return fail(std::string("bad request: ") + e.what());
    } catch (...) {
      return ParseResult{};
    }
  } catch (...) {
    return ParseResult{};
  }
}

std::string_view command_name(Command cmd) noexcept {
  switch (cmd) {
    case Command::kStatus:
      return "status";
    case Command::kGet:
      return "get";
    case Command::kSet:
      return "set";
    case Command::kReload:
      return "reload";
    case Command::kHold:
      return "hold";
    case Command::kResume:
      return "resume";
    case Command::kRecordStart:
    case Command::kRecordStop:
      return "record";
    case Command::kSnapshot:
      return "snapshot";
  }
  return "?";
}

bool is_changing(Command cmd) noexcept { return !(cmd == Command::kStatus || cmd == Command::kGet); }

std::string canonical_key(std::string_view key) {
  if (key == "kshp") return "perception.kshp";
  if (key == "sensing_range" || key == "sensing_range_m") return "perception.sensing_range_m";
  return std::string(key);
}

nlohmann::json ok_reply(const nlohmann::json& extra) {
  json r = json::object();
  r["ok"] = true;
  if (extra.is_object()) {
    for (const auto& [k, v] : extra.items()) {
      if (k != "ok") r[k] = v;
    }
  }
  return r;
}

nlohmann::json error_reply(std::string_view message) {
  return json{{"ok", false}, {"error", std::string(message)}};
}

std::string to_line(const nlohmann::json& message) {
  return message.dump(-1, ' ', false, json::error_handler_t::replace) + "\n";
}

namespace {
json percentiles_json(const StatusSnapshot::Percentiles& p) {
  return {{"p50", p.p50}, {"p99", p.p99}, {"p999", p.p999}, {"max", p.max}};
}

json optional_json(const std::optional<double>& v) { return v ? json(*v) : json(nullptr); }

json sensors_json(const std::vector<StatusSnapshot::SensorStatus>& sensors) {
  json out = json::array();
  for (const auto& x : sensors) {
    out.push_back({{"name", x.name},
                   {"source", x.source},
                   {"connected", x.connected},
                   {"stalled", x.stalled},
                   {"fused", x.fused},
                   {"fps", x.fps},
                   {"received", x.received},
                   {"dropped", x.dropped},
                   {"errors", x.errors},
                   {"latency_us", optional_json(x.latency_us)},
                   {"obstacle_points", x.obstacle_points}});
  }
  return out;
}

json fusion_json(const StatusSnapshot::Fusion& f) {
  json cylinders = json::array();
  for (const auto& c : f.cylinders) cylinders.push_back({{"name", c.name}, {"coverage", c.coverage}});
  return {{"required", f.required},
          {"live", f.live},
          {"fused", f.fused},
          {"stalled", f.stalled},
          {"cylinders", cylinders}};
}

json ssm_json(const StatusSnapshot::Ssm& s) {
  json cylinders = json::array();
  for (const auto& c : s.cylinders) {
    cylinders.push_back({{"name", c.name},
                         {"separation_m", optional_json(c.separation_m)},
                         {"closing_speed_m_s", c.closing_speed_m_s},
                         {"time_to_contact_s", optional_json(c.time_to_contact_s)},
                         {"protective_m", c.protective_m},
                         {"stop_m", c.stop_m}});
  }
  return {{"enabled", s.enabled},
          {"stopped", s.stopped},
          {"retreating", s.retreating},
          {"scale", s.scale},
          {"limiting", s.limiting ? json(*s.limiting) : json(nullptr)},
          {"reaction_time_s", s.reaction_time_s},
          {"stops", s.stops},
          {"scaled_cycles", s.scaled_cycles},
          {"retreat_cycles", s.retreat_cycles},
          {"cylinders", cylinders}};
}
}  // namespace

nlohmann::json to_json(const StatusSnapshot& s) {
  json threads = json::array();
  for (const auto& t : s.threads) {
    threads.push_back({{"name", t.name}, {"cpu", t.cpu}, {"policy", t.policy}, {"priority", t.priority}});
  }
  json overrides = json::array();
  for (const auto& o : s.overrides)
    overrides.push_back({{"key", o.key}, {"value", o.value}, {"origin", o.origin}});
  return json{
      {"mode", std::string(mode_name(s.mode))},
      {"uptime_s", s.uptime_s},
      {"frames",
       {{"received", s.frames.received}, {"processed", s.frames.processed}, {"dropped", s.frames.dropped}}},
      {"deadline",
       {{"budget_ms", s.deadline.budget_ms},
        {"misses", s.deadline.misses},
        {"consecutive_misses", s.deadline.consecutive_misses},
        {"causes", s.deadline.causes}}},
      {"latency_us",
       {{"p50", s.latency_us.p50},
        {"p99", s.latency_us.p99},
        {"p999", s.latency_us.p999},
        {"max", s.latency_us.max},
        {"receipt_classified", percentiles_json(s.latency_us.receipt_classified)},
        {"classified_controlled", percentiles_json(s.latency_us.classified_controlled)},
        {"controlled_sent", percentiles_json(s.latency_us.controlled_sent)}}},
      {"sensor", {{"source", s.sensor.source}, {"connected", s.sensor.connected}, {"fps", s.sensor.fps}}},
      {"sensors", sensors_json(s.sensors)},
      {"fusion", fusion_json(s.fusion)},
      {"link",
       {{"connected", s.link.connected},
        {"peer", s.link.peer},
        {"reconnects", s.link.reconnects},
        {"errors", s.link.errors}}},
      {"params", {{"kshp", s.params.kshp}, {"sensing_range_m", s.params.sensing_range_m}}},
      {"obstacle_points", s.obstacle_points},
      {"hidden_points", s.hidden_points},
      {"min_distance_m", s.min_distance_m ? json(*s.min_distance_m) : json(nullptr)},
      {"joints", {{"measured", s.joints.measured}, {"commanded", s.joints.commanded}}},
      {"threads", threads},
      {"hold_reason", s.hold_reason},
      {"params_version", s.params_version},
      {"cap_entries", s.cap_entries},
      {"constraint_failures", s.constraint_failures},
      {"tracking",
       {{"error_rad", s.tracking.error_rad},
        {"max_error_rad", s.tracking.max_error_rad},
        {"faults", s.tracking.faults},
        {"control_period_ms", s.tracking.control_period_ms}}},
      {"recording",
       {{"active", s.recording.active},
        {"dir", s.recording.dir},
        {"written", s.recording.written},
        {"dropped", s.recording.dropped},
        {"error", s.recording.error}}},
      {"overrides", overrides},
      {"link_detail",
       {{"commands_sent", s.link_detail.commands_sent},
        {"dropped_ring_full", s.link_detail.dropped_ring_full},
        {"dropped_disconnected", s.link_detail.dropped_disconnected},
        {"dropped_stale_session", s.link_detail.dropped_stale_session},
        {"dropped_too_old", s.link_detail.dropped_too_old},
        {"dropped_invalid", s.link_detail.dropped_invalid},
        {"holds_sent", s.link_detail.holds_sent},
        {"heartbeat_timeouts", s.link_detail.heartbeat_timeouts},
        {"decode_errors", s.link_detail.decode_errors},
        {"states_replayed", s.link_detail.states_replayed},
        {"states_wrong_joint_count", s.link_detail.states_wrong_joint_count},
        {"flood_pauses", s.link_detail.flood_pauses},
        {"flooded", s.link_detail.flooded}}},
      {"source_detail",
       {{"errors", s.source_detail.errors},
        {"reconnects", s.source_detail.reconnects},
        {"reconnect_attempts", s.source_detail.reconnect_attempts},
        {"backoff_ms", s.source_detail.backoff_ms},
        {"bad_frames", s.source_detail.bad_frames},
        {"ended", s.source_detail.ended}}},
      {"state",
       {{"check", s.state.check},
        {"age_ms", s.state.age_ms},
        {"implausible", s.state.implausible},
        {"stale", s.state.stale},
        {"joint_count", s.state.joint_count}}},
      {"ssm", ssm_json(s.ssm)},
  };
}

namespace {

// Typed access to reply members; `ctx` names the reply in messages ("status", "set reply").
const json& member(const json& j, const char* ctx, const std::string& path, const char* name) {
  if (!j.is_object())
    throw InputError(std::string(ctx) + ": " + (path.empty() ? "the reply" : path) + " must be an object");
  const auto it = j.find(name);
  if (it == j.end())
    throw InputError(std::string(ctx) + ": missing \"" + (path.empty() ? "" : path + ".") + name + "\"");
  return *it;
}

template <typename T>
T typed(const json& j, const char* ctx, const std::string& path, const char* name) {
  const json& v = member(j, ctx, path, name);
  const std::string where = std::string(ctx) + ": \"" + (path.empty() ? "" : path + ".") + name + "\"";
  if constexpr (std::is_same_v<T, bool>) {
    if (!v.is_boolean()) throw InputError(where + " must be a boolean");
  } else if constexpr (std::is_same_v<T, std::string>) {
    if (!v.is_string()) throw InputError(where + " must be a string");
  } else if constexpr (std::is_integral_v<T>) {
    if (!v.is_number_integer()) throw InputError(where + " must be an integer");
    if constexpr (std::is_unsigned_v<T>) {
      if (!v.is_number_unsigned() && v.get<std::int64_t>() < 0)
        throw InputError(where + " must not be negative");
    }
  } else {
    if (!v.is_number()) throw InputError(where + " must be a number");
  }
  return v.get<T>();
}

template <typename T>
T typed(const json& j, const std::string& path, const char* name) {
  return typed<T>(j, "status", path, name);
}

const json& member(const json& j, const std::string& path, const char* name) {
  return member(j, "status", path, name);
}

std::vector<double> numbers(const json& j, const std::string& path, const char* name) {
  const json& v = member(j, path, name);
  if (!v.is_array()) throw InputError("status: \"" + path + "." + name + "\" must be an array");
  std::vector<double> out;
  for (const auto& x : v) {
    if (!x.is_number()) throw InputError("status: \"" + path + "." + name + "\" must hold numbers");
    out.push_back(x.get<double>());
  }
  return out;
}

std::vector<std::string> strings(const json& j, const char* ctx, const char* name) {
  const json& v = member(j, ctx, "", name);
  if (!v.is_array()) throw InputError(std::string(ctx) + ": \"" + name + "\" must be an array");
  std::vector<std::string> out;
  for (const auto& x : v) {
    if (!x.is_string()) throw InputError(std::string(ctx) + ": \"" + name + "\" must hold strings");
    out.push_back(x.get<std::string>());
  }
  return out;
}

// An ok reply: {"ok":true} plus the members; ok_reply drops nothing here.
void check_ok(const json& j, const char* ctx) {
  if (!typed<bool>(j, ctx, "", "ok")) throw InputError(std::string(ctx) + ": \"ok\" is false");
}

std::string optional_string(const json& j, const char* ctx, const char* name) {
  if (!j.contains(name)) return {};
  return typed<std::string>(j, ctx, "", name);
}

/// A number or null of the status.
std::optional<double> number_or_null(const json& j, const std::string& path, const char* name) {
  const json& v = member(j, path, name);
  if (v.is_number()) return v.get<double>();
  if (!v.is_null())
    throw InputError("status: \"" + (path.empty() ? "" : path + ".") + name + "\" must be a number or null");
  return std::nullopt;
}

std::vector<StatusSnapshot::SensorStatus> sensors_from_json(const json& j) {
  if (!j.is_array()) throw InputError("status: \"sensors\" must be an array");
  const std::string S = "sensors";
  std::vector<StatusSnapshot::SensorStatus> out;
  for (const auto& x : j) {
    StatusSnapshot::SensorStatus s;
    s.name = typed<std::string>(x, S, "name");
    s.source = typed<std::string>(x, S, "source");
    s.connected = typed<bool>(x, S, "connected");
    s.stalled = typed<bool>(x, S, "stalled");
    s.fused = typed<bool>(x, S, "fused");
    s.fps = typed<double>(x, S, "fps");
    s.received = typed<std::uint64_t>(x, S, "received");
    s.dropped = typed<std::uint64_t>(x, S, "dropped");
    s.errors = typed<std::uint64_t>(x, S, "errors");
    s.latency_us = number_or_null(x, S, "latency_us");
    s.obstacle_points = typed<std::uint64_t>(x, S, "obstacle_points");
    out.push_back(std::move(s));
  }
  return out;
}

StatusSnapshot::Fusion fusion_from_json(const json& j) {
  const std::string F = "fusion";
  StatusSnapshot::Fusion f;
  f.required = typed<int>(j, F, "required");
  f.live = typed<int>(j, F, "live");
  f.fused = typed<int>(j, F, "fused");
  const json& st = member(j, F, "stalled");
  if (!st.is_array()) throw InputError("status: \"fusion.stalled\" must be an array");
  for (const auto& n : st) {
    if (!n.is_string()) throw InputError("status: \"fusion.stalled\" must hold sensor names");
    f.stalled.push_back(n.get<std::string>());
  }
  const json& cs = member(j, F, "cylinders");
  if (!cs.is_array()) throw InputError("status: \"fusion.cylinders\" must be an array");
  const std::string C = "fusion.cylinders";
  for (const auto& c : cs)
    f.cylinders.push_back({typed<std::string>(c, C, "name"), typed<double>(c, C, "coverage")});
  return f;
}

StatusSnapshot::Ssm ssm_from_json(const json& j) {
  const std::string S = "ssm";
  StatusSnapshot::Ssm s;
  s.enabled = typed<bool>(j, S, "enabled");
  s.stopped = typed<bool>(j, S, "stopped");
  s.retreating = typed<bool>(j, S, "retreating");
  s.scale = typed<double>(j, S, "scale");
  const json& lim = member(j, S, "limiting");
  if (lim.is_string()) {
    s.limiting = lim.get<std::string>();
  } else if (!lim.is_null()) {
    throw InputError("status: \"ssm.limiting\" must be a string or null");
  }
  s.reaction_time_s = typed<double>(j, S, "reaction_time_s");
  s.stops = typed<std::uint64_t>(j, S, "stops");
  s.scaled_cycles = typed<std::uint64_t>(j, S, "scaled_cycles");
  s.retreat_cycles = typed<std::uint64_t>(j, S, "retreat_cycles");
  const json& cs = member(j, S, "cylinders");
  if (!cs.is_array()) throw InputError("status: \"ssm.cylinders\" must be an array");
  const std::string C = "ssm.cylinders";
  for (const auto& c : cs) {
    StatusSnapshot::SsmCylinder x;
    x.name = typed<std::string>(c, C, "name");
    x.separation_m = number_or_null(c, C, "separation_m");
    x.closing_speed_m_s = typed<double>(c, C, "closing_speed_m_s");
    x.time_to_contact_s = number_or_null(c, C, "time_to_contact_s");
    x.protective_m = typed<double>(c, C, "protective_m");
    x.stop_m = typed<double>(c, C, "stop_m");
    s.cylinders.push_back(std::move(x));
  }
  return s;
}

}  // namespace

StatusSnapshot status_from_json(const nlohmann::json& j) {
  StatusSnapshot s;
  const auto mode = parse_mode(typed<std::string>(j, "", "mode"));
  if (!mode) throw InputError("status: unknown mode \"" + j.at("mode").get<std::string>() + "\"");
  s.mode = *mode;
  s.uptime_s = typed<double>(j, "", "uptime_s");
  const json& f = member(j, "", "frames");
  s.frames = {typed<std::uint64_t>(f, "frames", "received"), typed<std::uint64_t>(f, "frames", "processed"),
              typed<std::uint64_t>(f, "frames", "dropped")};
  const json& d = member(j, "", "deadline");
  s.deadline = {typed<double>(d, "deadline", "budget_ms"),
                typed<std::uint64_t>(d, "deadline", "misses"),
                typed<std::uint64_t>(d, "deadline", "consecutive_misses"),
                {}};
  const json& causes = member(d, "deadline", "causes");
  if (!causes.is_object()) throw InputError("status: deadline.causes: must be an object");
  for (const auto& [name, n] : causes.items()) {
    if (!n.is_number_unsigned()) throw InputError("status: deadline.causes." + name + ": must be a count");
    s.deadline.causes[name] = n.get<std::uint64_t>();
  }
  const json& l = member(j, "", "latency_us");
  s.latency_us.p50 = typed<double>(l, "latency_us", "p50");
  s.latency_us.p99 = typed<double>(l, "latency_us", "p99");
  s.latency_us.p999 = typed<double>(l, "latency_us", "p999");
  s.latency_us.max = typed<double>(l, "latency_us", "max");
  const auto hop = [&](const char* name) {
    const json& h = member(l, "latency_us", name);
    const std::string where = std::string("latency_us.") + name;
    return ctl::StatusSnapshot::Percentiles{typed<double>(h, where, "p50"), typed<double>(h, where, "p99"),
                                            typed<double>(h, where, "p999"), typed<double>(h, where, "max")};
  };
  s.latency_us.receipt_classified = hop("receipt_classified");
  s.latency_us.classified_controlled = hop("classified_controlled");
  s.latency_us.controlled_sent = hop("controlled_sent");
  const json& se = member(j, "", "sensor");
  s.sensor = {typed<std::string>(se, "sensor", "source"), typed<bool>(se, "sensor", "connected"),
              typed<double>(se, "sensor", "fps")};
  const json& li = member(j, "", "link");
  s.link = {typed<bool>(li, "link", "connected"), typed<std::string>(li, "link", "peer"),
            typed<std::uint64_t>(li, "link", "reconnects"), typed<std::uint64_t>(li, "link", "errors")};
  const json& p = member(j, "", "params");
  s.params = {typed<double>(p, "params", "kshp"), typed<double>(p, "params", "sensing_range_m")};
  s.obstacle_points = typed<std::uint64_t>(j, "", "obstacle_points");
  s.hidden_points = typed<std::uint64_t>(j, "", "hidden_points");
  const json& md = member(j, "", "min_distance_m");
  if (md.is_number()) {
    s.min_distance_m = md.get<double>();
  } else if (!md.is_null()) {
    throw InputError("status: \"min_distance_m\" must be a number or null");
  }
  const json& jo = member(j, "", "joints");
  s.joints.measured = numbers(jo, "joints", "measured");
  s.joints.commanded = numbers(jo, "joints", "commanded");
  const json& th = member(j, "", "threads");
  if (!th.is_array()) throw InputError("status: \"threads\" must be an array");
  for (const auto& t : th) {
    s.threads.push_back({typed<std::string>(t, "threads[]", "name"), typed<int>(t, "threads[]", "cpu"),
                         typed<std::string>(t, "threads[]", "policy"),
                         typed<int>(t, "threads[]", "priority")});
  }
  s.hold_reason = typed<std::string>(j, "", "hold_reason");
  s.params_version = typed<std::uint64_t>(j, "", "params_version");
  s.cap_entries = typed<std::uint64_t>(j, "", "cap_entries");
  s.constraint_failures = typed<std::uint64_t>(j, "", "constraint_failures");
  const json& tr = member(j, "", "tracking");
  s.tracking = {typed<double>(tr, "tracking", "error_rad"), typed<double>(tr, "tracking", "max_error_rad"),
                typed<std::uint64_t>(tr, "tracking", "faults"),
                typed<double>(tr, "tracking", "control_period_ms")};
  const json& rec = member(j, "", "recording");
  s.recording = {typed<bool>(rec, "recording", "active"), typed<std::string>(rec, "recording", "dir"),
                 typed<std::uint64_t>(rec, "recording", "written"),
                 typed<std::uint64_t>(rec, "recording", "dropped"),
                 typed<std::string>(rec, "recording", "error")};
  const json& ov = member(j, "", "overrides");
  if (!ov.is_array()) throw InputError("status: \"overrides\" must be an array");
  for (const auto& o : ov) {
    s.overrides.push_back({typed<std::string>(o, "overrides[]", "key"),
                           typed<std::string>(o, "overrides[]", "value"),
                           typed<std::string>(o, "overrides[]", "origin")});
  }
  const json& ld = member(j, "", "link_detail");
  const std::string L = "link_detail";
  s.link_detail = {typed<std::uint64_t>(ld, L, "commands_sent"),
                   typed<std::uint64_t>(ld, L, "dropped_ring_full"),
                   typed<std::uint64_t>(ld, L, "dropped_disconnected"),
                   typed<std::uint64_t>(ld, L, "dropped_stale_session"),
                   typed<std::uint64_t>(ld, L, "dropped_too_old"),
                   typed<std::uint64_t>(ld, L, "dropped_invalid"),
                   typed<std::uint64_t>(ld, L, "holds_sent"),
                   typed<std::uint64_t>(ld, L, "heartbeat_timeouts"),
                   typed<std::uint64_t>(ld, L, "decode_errors"),
                   typed<std::uint64_t>(ld, L, "states_replayed"),
                   typed<std::uint64_t>(ld, L, "states_wrong_joint_count"),
                   typed<std::uint64_t>(ld, L, "flood_pauses"),
                   typed<bool>(ld, L, "flooded")};
  const json& sd = member(j, "", "source_detail");
  const std::string D = "source_detail";
  s.source_detail = {typed<std::uint64_t>(sd, D, "errors"),
                     typed<std::uint64_t>(sd, D, "reconnects"),
                     typed<std::uint64_t>(sd, D, "reconnect_attempts"),
                     typed<std::int64_t>(sd, D, "backoff_ms"),
                     typed<std::uint64_t>(sd, D, "bad_frames"),
                     typed<bool>(sd, D, "ended")};
  const json& sc = member(j, "", "state");
  const std::string C = "state";
  s.state = {typed<std::string>(sc, C, "check"), typed<double>(sc, C, "age_ms"),
             typed<std::uint64_t>(sc, C, "implausible"), typed<std::uint64_t>(sc, C, "stale"),
             typed<std::uint64_t>(sc, C, "joint_count")};
  s.ssm = ssm_from_json(member(j, "", "ssm"));
  // Optional on reading: a daemon older than the per-sensor status sends neither.
  if (j.contains("sensors")) s.sensors = sensors_from_json(j.at("sensors"));
  if (j.contains("fusion")) s.fusion = fusion_from_json(j.at("fusion"));
  return s;
}

// ---- replies -------------------------------------------------------------------------------

json to_json(const GetReply& r) {
  return ok_reply(json{{"key", r.key}, {"value", r.value}, {"runtime", r.runtime}});
}

json to_json(const SetReply& r) {
  json j = ok_reply(json{{"key", r.key},
                         {"value", r.value},
                         {"params_version", r.params_version},
                         {"applied", r.applied},
                         {"persisted", r.persisted}});
  if (r.persisted) j["overrides_file"] = r.overrides_file;
  if (r.persisted && !r.warning.empty()) j["warning"] = r.warning;
  return j;
}

json to_json(const ReloadReply& r) {
  json so = json::array();
  for (const auto& o : r.scenario_overrides) {
    so.push_back({{"key", o.key}, {"value", o.value}, {"where", o.where}, {"replaces", o.replaces}});
  }
  return ok_reply(json{{"params_version", r.params_version},
                       {"applied", r.applied},
                       {"changed", r.changed},
                       {"restart_required", r.restart_required},
                       {"scenario_overrides", so}});
}

json to_json(const ModeReply& r) {
  return ok_reply(json{{"mode", std::string(mode_name(r.mode))}, {"hold_reason", r.hold_reason}});
}

json to_json(const RecordStartReply& r) { return ok_reply(json{{"dir", r.dir}}); }

json to_json(const RecordStopReply& r) {
  json j = ok_reply(json{{"dir", r.dir}, {"frames", r.frames}, {"dropped", r.dropped}});
  if (!r.error.empty()) j["error"] = r.error;
  return j;
}

json to_json(const SnapshotReply& r) {
  json j = ok_reply(json{{"frame", r.frame}, {"width", r.width}, {"height", r.height}});
  if (!r.png.empty()) j["png"] = r.png;
  if (!r.ply.empty()) j["ply"] = r.ply;
  return j;
}

void from_reply(const json& j, GetReply& out) {
  constexpr const char* c = "get reply";
  check_ok(j, c);
  out.key = typed<std::string>(j, c, "", "key");
  out.value = member(j, c, "", "value");
  out.runtime = typed<bool>(j, c, "", "runtime");
}

void from_reply(const json& j, SetReply& out) {
  constexpr const char* c = "set reply";
  check_ok(j, c);
  out.key = typed<std::string>(j, c, "", "key");
  out.value = member(j, c, "", "value");
  out.params_version = typed<std::uint64_t>(j, c, "", "params_version");
  out.applied = typed<bool>(j, c, "", "applied");
  out.persisted = typed<bool>(j, c, "", "persisted");
  out.overrides_file = out.persisted ? typed<std::string>(j, c, "", "overrides_file") : std::string();
  out.warning =
      out.persisted && j.contains("warning") ? typed<std::string>(j, c, "", "warning") : std::string();
}

void from_reply(const json& j, ReloadReply& out) {
  constexpr const char* c = "reload reply";
  check_ok(j, c);
  out.params_version = typed<std::uint64_t>(j, c, "", "params_version");
  out.applied = typed<bool>(j, c, "", "applied");
  out.changed = strings(j, c, "changed");
  out.restart_required = strings(j, c, "restart_required");
  const json& so = member(j, c, "", "scenario_overrides");
  if (!so.is_array()) throw InputError(std::string(c) + ": \"scenario_overrides\" must be an array");
  out.scenario_overrides.clear();
  for (const auto& o : so) {
    const std::string path = "scenario_overrides[]";
    out.scenario_overrides.push_back(
        {typed<std::string>(o, c, path, "key"), typed<std::string>(o, c, path, "value"),
         typed<std::string>(o, c, path, "where"), typed<std::string>(o, c, path, "replaces")});
  }
}

void from_reply(const json& j, ModeReply& out) {
  constexpr const char* c = "hold/resume reply";
  check_ok(j, c);
  const std::string m = typed<std::string>(j, c, "", "mode");
  const auto mode = parse_mode(m);
  if (!mode) throw InputError(std::string(c) + ": unknown mode \"" + m + "\"");
  out.mode = *mode;
  out.hold_reason = typed<std::string>(j, c, "", "hold_reason");
}

void from_reply(const json& j, RecordStartReply& out) {
  constexpr const char* c = "record start reply";
  check_ok(j, c);
  out.dir = typed<std::string>(j, c, "", "dir");
}

void from_reply(const json& j, RecordStopReply& out) {
  constexpr const char* c = "record stop reply";
  check_ok(j, c);
  out.dir = typed<std::string>(j, c, "", "dir");
  out.frames = typed<std::uint64_t>(j, c, "", "frames");
  out.dropped = typed<std::uint64_t>(j, c, "", "dropped");
  out.error = optional_string(j, c, "error");
}

void from_reply(const json& j, SnapshotReply& out) {
  constexpr const char* c = "snapshot reply";
  check_ok(j, c);
  out.frame = typed<std::uint64_t>(j, c, "", "frame");
  out.width = typed<int>(j, c, "", "width");
  out.height = typed<int>(j, c, "", "height");
  out.png = optional_string(j, c, "png");
  out.ply = optional_string(j, c, "ply");
}

}  // namespace proxguard::ctl
