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
/// over `max_bytes`, not JSON, not an object, missing/non-string "cmd", unknown command,
/// missing or wrong-typed fields, unknown fields. Never throws (safe to fuzz). Not real-time safe.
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

// ---- status (types: proxguard/protocol/status.hpp) ----------------------------------------

/// The status contract object (without "ok"). Not real-time safe.
nlohmann::json to_json(const StatusSnapshot& status);
/// Parse a status object (as found in a status reply). Throws InputError naming the missing or
/// wrong-typed key. Not real-time safe.
StatusSnapshot status_from_json(const nlohmann::json& j);

}  // namespace proxguard::ctl
