// The command-line layer of the proxguard programs (proxguard, proxguardd, proxguardctl,
// proxguard-pxi-sim), built on CLI11 (Debian's libcli11-dev, header-only). CLI11 because each
// program then declares its options once, as a table (name, value, help, validator), and the
// --help text, the usage line and the misuse messages are generated from that table; it has
// subcommands (proxguard kin, proxguardctl record start) and value validators, and it is
// packaged in Debian 12. The options every program shares (--config, --set, --json, --help,
// --version) are registered by the functions below and nowhere else.
//
// Contract: misuse (an unknown option or argument, a missing value, a value its validator
// rejects, a missing subcommand, a rule between options) prints "<program>: <what is wrong>"
// and the usage line on stderr and exits with kUsageExit (2); --help prints the generated help
// on stdout and --version "<program> <version>" (see version()), both exit 0.
//
// Not real-time code: parsing allocates and throws, once, before any real-time thread starts.
#pragma once

#include <CLI/CLI.hpp>

#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "proxguard/config/config.hpp"
#include "proxguard/core/error.hpp"

namespace proxguard::cli {

/// Exit code of every misuse of the command line.
inline constexpr int kUsageExit = 2;

/// Thrown after parsing for a rule CLI11 cannot declare ("give exactly one of --robot and
/// --config"); report it with usage_error() (exit 2).
class UsageError : public Error {
 public:
  using Error::Error;
};

/// The version every program reports: the project version, followed by "+git.<commit>" (12 hex
/// digits) when the build was made from a git checkout, e.g. "0.1.0+git.2b7b11e1c0ff".
/// Not real-time safe (allocates).
std::string version();

/// Sets up `app` (the top-level App of a program): --help, --version ("<name> <version()>"),
/// the usage-error formatting. Not real-time safe.
void init_app(CLI::App& app);

/// Registers `--config FILE` (a path, stored in `file`). Not real-time safe.
CLI::Option* add_config(CLI::App& app, std::string& file,
                        const std::string& help = "configuration file (YAML, docs/configuration.md)");

/// Registers `--set KEY=VALUE` (repeatable; VALUE is YAML), appended to `overrides` in command-line
/// order. A value without '=' is a usage error naming --set. Not real-time safe.
CLI::Option* add_set(CLI::App& app, std::vector<Override>& overrides);

/// Registers the `--json` flag (machine-readable output). Not real-time safe.
CLI::Option* add_json(CLI::App& app, bool& json,
                      const std::string& help = "print one JSON document instead of text");

/// Parses argv into `app`'s options. Returns nullopt when the program should go on, else its
/// exit code: 0 after --help / --version (printed on stdout), kUsageExit on misuse (message and
/// usage line on stderr). Not real-time safe.
std::optional<int> parse(CLI::App& app, int argc, char** argv);

/// Prints "<program> [<subcommand>...]: <message>" and the usage line of `app` (the App or
/// subcommand the message is about) on stderr; returns kUsageExit. Not real-time safe.
int usage_error(const CLI::App& app, const std::string& message);

/// "proxguard kin" for the kin subcommand of proxguard (the names from the root down).
/// Not real-time safe.
std::string full_name(const CLI::App& app);

/// The usage line of `app` ("Usage: proxguard kin [OPTIONS]"), without a newline.
/// Not real-time safe.
std::string usage_line(const CLI::App& app);

/// `text` as a finite double (strtod, the whole text), or nullopt. Not real-time safe.
std::optional<double> to_finite(const std::string& text);

/// Validator: a finite number for which `ok` holds (no `ok`: any finite number); the message
/// names the value and `rule` ("must be > 0"). Not real-time safe.
CLI::Validator number(const std::string& rule, std::function<bool(double)> ok = {});

/// Validator: a decimal integer in [lo, hi]; the message says `rule` (default "an integer in
/// lo..hi"). Not real-time safe.
CLI::Validator integer(long long lo, long long hi, const std::string& rule = "");

/// Validator: one of `names` exactly ("must be none, repulsive or full"). Not real-time safe.
CLI::Validator one_of(const std::vector<std::string>& names);

}  // namespace proxguard::cli
