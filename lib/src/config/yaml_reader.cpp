// The YAML reader of the loaders (yaml_reader.hpp): yaml-cpp behind typed, checked getters.
#include "proxguard/config/yaml_reader.hpp"

#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cerrno>
#include <climits>
#include <cmath>
#include <cstdlib>
#include <ios>
#include <numbers>
#include <sstream>
#include <system_error>

#include "proxguard/core/error.hpp"

namespace proxguard::yaml {

struct Source {
  std::string label;
  bool positions = true;
};

struct NodeImpl {
  YAML::Node node;
  std::shared_ptr<const Source> source;
  std::string key;
  YAML::Mark key_mark = YAML::Mark::null_mark();  // where this node's key is written, if any
};

struct NodeAccess {
  static Node make(YAML::Node node, std::shared_ptr<const Source> source, std::string key,
                   YAML::Mark key_mark = YAML::Mark::null_mark()) {
    return Node(std::make_shared<const NodeImpl>(
        NodeImpl{std::move(node), std::move(source), std::move(key), key_mark}));
  }
};

namespace {

std::string format_double(double v) {
  std::ostringstream os;
  os.precision(10);
  os << v;
  return os.str();
}

std::string format_bound(double v) {
  std::string s = format_double(v);
  if (s.find_first_of(".e") == std::string::npos) s += ".0";
  return s;
}

std::string where_of(const Source& source, const YAML::Mark& mark) {
  if (!source.positions || mark.is_null() || mark.line < 0) return source.label;
  return source.label + ":" + std::to_string(mark.line + 1) + ":" + std::to_string(mark.column + 1);
}

std::string shown_key(const std::string& key) { return key.empty() ? "(top level)" : key; }

std::string child_key(const std::string& parent, std::string_view name) {
  return parent.empty() ? std::string(name) : parent + "." + std::string(name);
}

bool parse_plain(const std::string& s, double& out) {
  if (s.empty()) return false;
  if (s == ".inf" || s == ".Inf" || s == ".INF" || s == "+.inf" || s == "+.Inf" || s == "+.INF") {
    out = HUGE_VAL;
    return true;
  }
  if (s == "-.inf" || s == "-.Inf" || s == "-.INF") {
    out = -HUGE_VAL;
    return true;
  }
  if (s == ".nan" || s == ".NaN" || s == ".NAN") {
    out = std::nan("");
    return true;
  }
  char* end = nullptr;
  out = std::strtod(s.c_str(), &end);
  return end != nullptr && end != s.c_str() && *end == '\0';
}

// [sign][factor*]pi[/divisor], or a plain number; spaces are ignored.
bool parse_pi(const std::string& text, double& out) {
  std::string s;
  for (char c : text)
    if (c != ' ') s += c;
  const auto pi_pos = s.find("pi");
  if (pi_pos == std::string::npos) return parse_plain(s, out);
  double factor = 1.0;
  std::string head = s.substr(0, pi_pos);
  if (head == "-") {
    factor = -1.0;
  } else if (!(head == "+" || head.empty())) {
    if (head.back() != '*') return false;
    head.pop_back();
    if (!parse_plain(head, factor)) return false;
  }
  double divisor = 1.0;
  std::string tail = s.substr(pi_pos + 2);
  if (!tail.empty()) {
    if (tail.front() != '/') return false;
    tail.erase(0, 1);
    if (!parse_plain(tail, divisor) || divisor == 0.0) return false;
  }
  out = factor * std::numbers::pi / divisor;
  return true;
}

std::string join(const std::vector<std::string>& names) {
  std::string out;
  for (const auto& n : names) out += (out.empty() ? "" : ", ") + n;
  return out;
}

std::string list_rule(std::size_t min, std::size_t max, std::string_view noun) {
  constexpr auto kUnbounded = std::numeric_limits<std::size_t>::max();
  const std::string n(noun);
  if (min == max) return "must be a list of " + std::to_string(min) + " " + n;
  if (max == kUnbounded) {
    if (min <= 1) return min == 0 ? "must be a list" : "must be a non-empty list";
    return "must be a list of at least " + std::to_string(min) + " " + n;
  }
  if (min == 0) return "must be a list of at most " + std::to_string(max) + " " + n;
  return "must be a list of " + std::to_string(min) + ".." + std::to_string(max) + " " + n;
}

}  // namespace

std::string message(const std::string& where, const std::string& key, const std::string& rule,
                    const std::string& got) {
  std::string m = where + ": " + shown_key(key) + ": " + rule;
  if (!got.empty()) m += " (got " + got + ")";
  return m;
}

std::string Bounds::text() const {
  std::string r;
  if (std::isfinite(lo)) r += std::string(lo_open ? "> " : ">= ") + format_bound(lo);
  if (std::isfinite(hi))
    r += std::string(r.empty() ? "" : " and ") + (hi_open ? "< " : "<= ") + format_bound(hi);
  return r.empty() ? "finite" : r;
}

bool Bounds::contains(double v) const {
  if (!std::isfinite(v)) return false;
  if (lo_open ? !(v > lo) : !(v >= lo)) return false;
  if (hi_open ? !(v < hi) : !(v <= hi)) return false;
  return true;
}

Bounds at_least(double lo) { return Bounds{lo, HUGE_VAL, false, false}; }
Bounds greater_than(double lo) { return Bounds{lo, HUGE_VAL, true, false}; }
Bounds between(double lo, double hi) { return Bounds{lo, hi, false, false}; }

Node::Node(std::shared_ptr<const NodeImpl> impl) : impl_(std::move(impl)) {}

const std::string& Node::key() const { return impl_->key; }

std::string Node::where() const { return where_of(*impl_->source, impl_->node.Mark()); }

std::string Node::got() const {
  const YAML::Node& n = impl_->node;
  if (n.IsScalar()) return n.Scalar().empty() ? std::string("\"\"") : n.Scalar();
  if (n.IsSequence()) return "a list of " + std::to_string(n.size());
  if (n.IsMap()) return "a map";
  return "null";
}

bool Node::is_null() const { return impl_->node.IsNull(); }
bool Node::is_scalar() const { return impl_->node.IsScalar(); }
bool Node::is_list() const { return impl_->node.IsSequence(); }
bool Node::is_map() const { return impl_->node.IsMap(); }

std::size_t Node::size() const {
  const YAML::Node& n = impl_->node;
  return n.IsSequence() || n.IsMap() ? n.size() : 0;
}

std::string Node::message(const std::string& rule) const {
  return yaml::message(where(), impl_->key, rule, got());
}

std::string Node::key_message(const std::string& rule) const {
  const YAML::Mark& m = impl_->key_mark.is_null() ? impl_->node.Mark() : impl_->key_mark;
  return yaml::message(where_of(*impl_->source, m), impl_->key, rule);
}

void Node::fail(const std::string& rule) const { throw ConfigError(message(rule)); }

void Node::fail_key(const std::string& rule) const { throw ConfigError(key_message(rule)); }

std::vector<std::pair<std::string, Node>> Node::entries() const {
  if (!is_map()) fail("must be a map");
  std::vector<std::pair<std::string, Node>> out;
  for (const auto& kv : impl_->node) {
    if (!kv.first.IsScalar()) {
      throw ConfigError(yaml::message(where_of(*impl_->source, kv.first.Mark()), impl_->key,
                                      "keys must be strings",
                                      NodeAccess::make(kv.first, impl_->source, impl_->key).got()));
    }
    const std::string name = kv.first.Scalar();
    out.emplace_back(
        name, NodeAccess::make(kv.second, impl_->source, child_key(impl_->key, name), kv.first.Mark()));
  }
  return out;
}

std::optional<Node> Node::find(std::string_view name) const {
  if (!is_map()) fail("must be a map");
  for (const auto& kv : impl_->node) {
    if (kv.first.IsScalar() && kv.first.Scalar() == name)
      return NodeAccess::make(kv.second, impl_->source, child_key(impl_->key, name), kv.first.Mark());
  }
  return std::nullopt;
}

Node Node::at(std::string_view name) const {
  if (auto n = find(name)) return *n;
  throw ConfigError(yaml::message(where(), child_key(impl_->key, name), "required key is missing"));
}

void Node::allow_only(std::initializer_list<std::string_view> names) const {
  for (const auto& [name, value] : entries()) {
    if (std::find(names.begin(), names.end(), name) == names.end()) {
      std::string list;
      for (auto a : names) list += (list.empty() ? "" : ", ") + std::string(a);
      value.fail_key("unknown key (allowed: " + list + ")");
    }
  }
}

std::vector<Node> Node::items(std::size_t min, std::size_t max, std::string_view noun) const {
  const std::string rule = list_rule(min, max, noun);
  if (!is_list()) fail(rule);
  const std::size_t n = impl_->node.size();
  if (n < min || n > max) fail(rule);
  std::vector<Node> out;
  out.reserve(n);
  for (std::size_t i = 0; i < n; ++i)
    out.push_back(
        NodeAccess::make(impl_->node[i], impl_->source, impl_->key + "[" + std::to_string(i) + "]"));
  return out;
}

std::vector<double> Node::numbers(std::size_t min, std::size_t max, NumberSyntax syntax) const {
  std::vector<double> out;
  for (const Node& item : items(min, max, "numbers")) out.push_back(item.number(syntax));
  return out;
}

Vec3 Node::vec3(NumberSyntax syntax) const {
  const auto v = numbers(3, 3, syntax);
  return Vec3(v[0], v[1], v[2]);
}

std::string Node::text() const {
  if (!is_scalar()) fail("must be a string");
  return impl_->node.Scalar();
}

std::string Node::nonempty_text() const {
  if (!is_scalar() || impl_->node.Scalar().empty()) fail("must be a non-empty string");
  return impl_->node.Scalar();
}

double Node::number(NumberSyntax syntax) const {
  const bool pi = syntax == NumberSyntax::kPiExpression;
  const std::string rule = pi ? "must be a number (or pi, -pi/2, 3*pi/4)" : "must be a number";
  if (!is_scalar()) fail(rule);
  double v = 0.0;
  if (!(pi ? parse_pi(impl_->node.Scalar(), v) : parse_plain(impl_->node.Scalar(), v))) fail(rule);
  if (!std::isfinite(v)) fail("must be finite");
  return v;
}

double Node::number(const Bounds& bounds, NumberSyntax syntax) const {
  const double v = number(syntax);
  if (!bounds.contains(v)) fail("must be " + bounds.text());
  return v;
}

int Node::integer() const {
  if (!is_scalar()) fail("must be an integer");
  const std::string& s = impl_->node.Scalar();
  char* end = nullptr;
  errno = 0;
  const long v = std::strtol(s.c_str(), &end, 10);
  if (s.empty() || end == nullptr || *end != '\0' || errno == ERANGE || v < INT_MIN || v > INT_MAX)
    fail("must be an integer");
  return static_cast<int>(v);
}

int Node::integer(long lo, long hi) const {
  const int v = integer();
  if (v < lo || v > hi) fail("must be an integer >= " + std::to_string(lo) + " and <= " + std::to_string(hi));
  return v;
}

bool Node::boolean() const {
  if (is_scalar()) {
    if (impl_->node.Scalar() == "true") return true;
    if (impl_->node.Scalar() == "false") return false;
  }
  fail("must be true or false");
}

std::size_t Node::choice(const std::vector<std::string>& names) const {
  if (is_scalar()) {
    for (std::size_t i = 0; i < names.size(); ++i)
      if (impl_->node.Scalar() == names[i]) return i;
  }
  fail("must be one of: " + join(names));
}

std::string Node::flow() const {
  YAML::Emitter e;
  e << YAML::Flow << impl_->node;
  return e.c_str();
}

Node load_file(const std::filesystem::path& file, const std::string& what) {
  const std::string label = file.string();
  std::error_code ec;
  // YAML::LoadFile opens whatever std::ifstream opens: a directory "opens" and its first read
  // throws std::ios_base::failure through yaml-cpp; a FIFO blocks. Only regular files are read.
  if (!std::filesystem::is_regular_file(file, ec)) {
    throw ConfigError(label + ": cannot read " + what + " (" +
                      (ec ? ec.message() : std::string("not a regular file")) + ")");
  }
  auto source = std::make_shared<const Source>(Source{label, true});
  try {
    return NodeAccess::make(YAML::LoadFile(label), source, "");
  } catch (const YAML::BadFile&) {
    throw ConfigError(label + ": cannot read " + what + " (cannot open it)");
  } catch (const std::ios_base::failure& e) {
    throw ConfigError(label + ": cannot read " + what + ": " + e.what());
  } catch (const YAML::ParserException& e) {
    throw ConfigError(where_of(*source, e.mark) + ": YAML syntax error: " + e.msg);
  } catch (const YAML::Exception& e) {
    throw ConfigError(label + ": cannot read " + what + ": " + e.msg);
  }
}

Node parse(const std::string& text, const std::string& label, const std::string& root_key, bool positions) {
  auto source = std::make_shared<const Source>(Source{label, positions});
  try {
    return NodeAccess::make(YAML::Load(text), source, root_key);
  } catch (const YAML::ParserException& e) {
    throw ConfigError(where_of(*source, e.mark) + ": YAML syntax error: " + e.msg);
  } catch (const YAML::Exception& e) {
    throw ConfigError(label + ": YAML error: " + e.msg);
  }
}

}  // namespace proxguard::yaml
