// Internal: the one YAML reader of the config, robot and scenario loaders. Not a public header
// (yaml-cpp stays behind it; cmake/Packaging.cmake leaves it out of the install).
//
// Every rule a loader checks fails with one message format:
//   <file>:<line>:<col>: <key>: <rule> (got <value>)
// <key> is the full dotted path of the node (robot.links[2].radius, controller.kshp); line and
// column are 1-based; <value> is the offending scalar, `""` for an empty one, or the node kind
// for others (`null`, `a list of 2`, `a map`). A missing or unknown key has no "(got ...)". A
// node of a source without positions (a --set value) shows only the source label. All failures
// throw ConfigError. Nothing here is real-time safe (file I/O, allocation).
#pragma once

#include <cstddef>
#include <filesystem>
#include <initializer_list>
#include <limits>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "proxguard/core/types.hpp"

namespace proxguard::yaml {

/// "<where>: <key>: <rule>" plus " (got <got>)" when `got` is not empty: the one message format,
/// for checks made after reading (cross-key rules, values that came from defaults).
std::string message(const std::string& where, const std::string& key, const std::string& rule,
                    const std::string& got = "");

/// Numbers: kPlain accepts what strtod accepts in full (and YAML's .inf/.nan spellings, so they
/// fail the finiteness rule by name); kPiExpression also accepts [sign][factor*]pi[/divisor].
enum class NumberSyntax { kPlain, kPiExpression };

/// A closed or open interval of reals; text() is the rule ("must be " + text()).
struct Bounds {
  double lo = -std::numeric_limits<double>::infinity();
  double hi = std::numeric_limits<double>::infinity();
  bool lo_open = false;
  bool hi_open = false;
  /// ">= 1.0", "> 0.0 and <= 4.0", or "finite" when unbounded; bounds always show a decimal point.
  [[nodiscard]] std::string text() const;
  /// Finite and inside.
  [[nodiscard]] bool contains(double v) const;
};
Bounds at_least(double lo);
Bounds greater_than(double lo);
Bounds between(double lo, double hi);

struct NodeImpl;

/// One node of a parsed document, with its full dotted key and its position. Cheap to copy
/// (shared). Getters check the node's kind and rule and throw ConfigError in the format above.
class Node {
 public:
  /// Full dotted key ("" for the document itself; messages show "(top level)").
  [[nodiscard]] const std::string& key() const;
  /// "<file>:<line>:<col>" (or the source label alone when it has no positions).
  [[nodiscard]] std::string where() const;
  /// The "(got ...)" text: the scalar, `""`, `null`, `a list of N` or `a map`.
  [[nodiscard]] std::string got() const;
  [[nodiscard]] bool is_null() const;
  [[nodiscard]] bool is_scalar() const;
  [[nodiscard]] bool is_list() const;
  [[nodiscard]] bool is_map() const;
  /// Entries of a list or a map, 0 for anything else.
  [[nodiscard]] std::size_t size() const;

  // --- maps ---
  /// Required key: fails "must be a map" on a non-map, "required key is missing" (at this map).
  [[nodiscard]] Node at(std::string_view name) const;
  /// Optional key: nullopt when absent. Fails "must be a map" on a non-map.
  [[nodiscard]] std::optional<Node> find(std::string_view name) const;
  /// Unknown-key rejection: fails "must be a map", or, at the offending key,
  /// "unknown key (allowed: a, b)". A non-scalar key fails "keys must be strings".
  void allow_only(std::initializer_list<std::string_view> names) const;
  /// The members in file order (name, value). Fails "must be a map", "keys must be strings".
  [[nodiscard]] std::vector<std::pair<std::string, Node>> entries() const;

  // --- lists ---
  /// The items (keys key[0], key[1], ...). Fails "must be a list", or, outside [min, max],
  /// "must be a list of N <noun>" / "of N..M <noun>" / "of at most M <noun>" / "must be a
  /// non-empty list".
  [[nodiscard]] std::vector<Node> items(std::size_t min = 0,
                                        std::size_t max = std::numeric_limits<std::size_t>::max(),
                                        std::string_view noun = "entries") const;
  /// A list of min..max numbers, each one checked as by number().
  [[nodiscard]] std::vector<double> numbers(std::size_t min, std::size_t max,
                                            NumberSyntax syntax = NumberSyntax::kPlain) const;
  /// Exactly 3 numbers: fails "must be a list of 3 numbers".
  [[nodiscard]] Vec3 vec3(NumberSyntax syntax = NumberSyntax::kPlain) const;

  // --- scalars ---
  /// Any scalar as text: fails "must be a string".
  [[nodiscard]] std::string text() const;
  /// A non-empty scalar: fails "must be a non-empty string".
  [[nodiscard]] std::string nonempty_text() const;
  /// A finite number: fails "must be a number" (or "must be a number (or pi, -pi/2, 3*pi/4)"),
  /// then "must be finite".
  [[nodiscard]] double number(NumberSyntax syntax = NumberSyntax::kPlain) const;
  /// A number within `bounds`: as number(), then "must be " + bounds.text().
  [[nodiscard]] double number(const Bounds& bounds, NumberSyntax syntax = NumberSyntax::kPlain) const;
  /// A decimal integer that fits an int: fails "must be an integer".
  [[nodiscard]] int integer() const;
  /// As integer(), then "must be an integer >= lo and <= hi".
  [[nodiscard]] int integer(long lo, long hi) const;
  /// true or false: fails "must be true or false".
  [[nodiscard]] bool boolean() const;
  /// Index of the scalar in `names`: fails "must be one of: a, b".
  [[nodiscard]] std::size_t choice(const std::vector<std::string>& names) const;
  /// The node as flow YAML text ("1.5", "[1, 2]", "{a: 1}").
  [[nodiscard]] std::string flow() const;

  // --- failing ---
  /// The message for `rule` at this node, with "(got ...)".
  [[nodiscard]] std::string message(const std::string& rule) const;
  /// The message for `rule` at this node's key in its map (where the key is written), no "(got)".
  [[nodiscard]] std::string key_message(const std::string& rule) const;
  /// Throws ConfigError(message(rule)).
  [[noreturn]] void fail(const std::string& rule) const;
  /// Throws ConfigError(key_message(rule)).
  [[noreturn]] void fail_key(const std::string& rule) const;

 private:
  explicit Node(std::shared_ptr<const NodeImpl> impl);
  friend struct NodeAccess;
  std::shared_ptr<const NodeImpl> impl_;
};

/// Parse `file`. `what` names it in messages ("config file", "robot description"). Only a
/// regular file is read (a directory or a FIFO is refused). Messages show the path as given.
/// Throws ConfigError:
///  - "<file>: cannot read <what> (<reason>)": missing, not a regular file, cannot open;
///  - "<file>: cannot read <what>: <error>": the read failed;
///  - "<file>:<line>:<col>: YAML syntax error: <message>".
/// An empty file is a null document.
Node load_file(const std::filesystem::path& file, const std::string& what);

/// Parse `text` (a --set value, a test input). Messages show `label`, with ":<line>:<col>" when
/// `positions`; the document's key is `root_key`. Throws ConfigError
/// "<label>[:<line>:<col>]: YAML syntax error: <message>".
Node parse(const std::string& text, const std::string& label, const std::string& root_key = "",
           bool positions = true);

}  // namespace proxguard::yaml
