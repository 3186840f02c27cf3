// The control-socket protocol of proxguardd (docs/control-protocol.md): one JSON object per
// line over a Unix stream socket, one reply line per request. This header holds the pure parts
// shared by the daemon's socket server and proxguardctl: request parsing and validation, the
// read-only / changing classification, reply helpers and the status JSON contract.
//
// Nothing here is real-time code: everything allocates. The daemon's socket thread (never on
// the real-time path) calls it.
#pragma once

#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include <nlohmann/json.hpp>

#include "proxguard/core/mode.hpp"
#include "proxguard/protocol/status.hpp"

namespace proxguard::ctl {

/// The request verbs. kRecordStart / kRecordStop are `{"cmd":"record","action":...}`.
enum class Command { kStatus, kGet, kSet, kReload, kHold, kResume, kRecordStart, kRecordStop, kSnapshot };

/// One validated request. Fields not used by `cmd` stay empty.
struct Request {
  Command cmd = Command::kStatus;
  std::string key;       ///< get, set: dotted config key as sent (aliases are not expanded)
  nlohmann::json value;  ///< set: the new value (number, bool or string)
  bool persist = false;  ///< set: also write the YAML file back
  std::string dir;       ///< record start: output folder (created by the daemon)
  std::string png, ply;  ///< snapshot: output files; at least one is non-empty
};

/// Result of parse_request: either a request or a human-readable error.
struct ParseResult {
  std::optional<Request> request;
  std::string error;  ///< set when !request
  [[nodiscard]] bool ok() const { return request.has_value(); }
};

/// Default request size limit (control.max_request_bytes).
inline constexpr std::size_t kDefaultMaxRequestBytes = 4096;

/// Parse and validate one request line (the trailing '\n' may be present or not). Errors:
/// over `max_bytes`, not JSON, not an object, a key given twice in one object, missing or
/// non-string "cmd", unknown command, missing or wrong-typed fields, unknown fields. Never throws (safe to
/// fuzz). Not real-time safe.
ParseResult parse_request(std::string_view line, std::size_t max_bytes = kDefaultMaxRequestBytes) noexcept;

/// The wire name of a command ("status", "record", ...).
std::string_view command_name(Command cmd) noexcept;

/// True for requests that change the daemon (set, reload, hold, resume, record start/stop,
/// snapshot — the latter writes files with the daemon's rights). They need root or the
/// configured group; status and get are open to anyone who can open the socket.
bool is_changing(Command cmd) noexcept;

/// Expand proxguardctl's short key names: "kshp" -> "perception.kshp", "sensing_range" ->
/// "perception.sensing_range_m"; any other key is returned unchanged.
std::string canonical_key(std::string_view key);

/// `{"ok":true}` merged with the members of `extra` (an object or null).
nlohmann::json ok_reply(const nlohmann::json& extra = nullptr);
/// `{"ok":false,"error":message}`.
nlohmann::json error_reply(std::string_view message);
/// One wire line: compact JSON (invalid UTF-8 replaced) followed by '\n'.
std::string to_line(const nlohmann::json& message);

// ---- replies: one type per request, serialised by the daemon and parsed by proxguardctl ----
// to_json(X) gives the whole reply line's object ({"ok":true, ...}); from_reply(json, X&)
// parses one and throws InputError naming the missing or wrong-typed key ("set reply: missing
// \"key\""). Members beyond the documented ones are ignored. Not real-time safe.

/// `get`: the effective value.
struct GetReply {
  std::string key;
  nlohmann::json value;  ///< number, boolean, string or array, as the configuration holds it
  bool runtime = false;  ///< may change while the daemon runs
};
/// `set`: the applied value; `overrides_file` names the file written when `persisted`.
struct SetReply {
  std::string key;
  nlohmann::json value;
  std::uint64_t params_version = 0;
  /// The pipeline took the new parameters (they hold from the next classified frame on);
  /// false when no frame took them within 100 ms: they apply from the next frame.
  bool applied = false;
  bool persisted = false;
  std::string overrides_file;  ///< only with persisted (absent from the JSON otherwise)
  /// Only with persisted, when proxguardd's own --set gives the key too (it wins at start);
  /// absent from the JSON when empty.
  std::string warning;
};
/// A value the scenario sets (sim source), which beats the configuration file's.
struct ScenarioOverride {
  std::string key, value;
  std::string where;     ///< "scenario.yaml:3:17 (initial_joints)"
  std::string replaces;  ///< where the value it replaces came from ("file:line:col"; empty: the default)
};
/// `reload` (and SIGHUP): run-time keys applied, keys whose change needs a restart (not applied),
/// and the scenario's values that a file edit cannot change.
struct ReloadReply {
  std::uint64_t params_version = 0;
  bool applied = false;  ///< as in SetReply
  std::vector<std::string> changed, restart_required;
  std::vector<ScenarioOverride> scenario_overrides;
};
/// `hold`, `resume`: the mode once the monitor has taken the request (another reason may hold).
struct ModeReply {
  Mode mode = Mode::kStarting;
  std::string hold_reason;  ///< as in status
};
struct RecordStartReply {
  std::string dir;
};
struct RecordStopReply {
  std::string dir;
  std::uint64_t frames = 0, dropped = 0;
  std::string error;  ///< first write error, absent from the JSON when none
};
struct SnapshotReply {
  std::uint64_t frame = 0;
  int width = 0, height = 0;
  std::string png, ply;  ///< files written (absent from the JSON when not requested)
};

nlohmann::json to_json(const GetReply& r);
nlohmann::json to_json(const SetReply& r);
nlohmann::json to_json(const ReloadReply& r);
nlohmann::json to_json(const ModeReply& r);
nlohmann::json to_json(const RecordStartReply& r);
nlohmann::json to_json(const RecordStopReply& r);
nlohmann::json to_json(const SnapshotReply& r);
void from_reply(const nlohmann::json& j, GetReply& out);
void from_reply(const nlohmann::json& j, SetReply& out);
void from_reply(const nlohmann::json& j, ReloadReply& out);
void from_reply(const nlohmann::json& j, ModeReply& out);
void from_reply(const nlohmann::json& j, RecordStartReply& out);
void from_reply(const nlohmann::json& j, RecordStopReply& out);
void from_reply(const nlohmann::json& j, SnapshotReply& out);

// ---- status (types: proxguard/protocol/status.hpp) ----------------------------------------

/// The status contract object (without "ok"). Not real-time safe.
nlohmann::json to_json(const StatusSnapshot& status);
/// Parse a status object (as found in a status reply). Throws InputError naming the missing or
/// wrong-typed key. Not real-time safe.
StatusSnapshot status_from_json(const nlohmann::json& j);

}  // namespace proxguard::ctl
