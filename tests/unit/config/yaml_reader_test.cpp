// The YAML reader of the loaders: for each rule, a hand-written input and the exact message,
// "<file>:<line>:<col>: <key>: <rule> (got <value>)", with line and column counted by hand.
#include "proxguard/config/yaml_reader.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <functional>
#include <numbers>

#include "proxguard/core/error.hpp"
#include "support/test_support.hpp"

namespace proxguard::yaml {
namespace {

std::string error_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const ConfigError& e) {
    return e.what();
  }
  return "(no error)";
}

Node doc(const std::string& text) { return parse(text, "t.yaml"); }

TEST(YamlReader, ReadsTypedValues) {
  const Node r = doc("name: arm\nn: -3\nok: true\nx: 2.5\nv: [1, 2, 3]\nq: [0.5]\nmode: safe\nm: {a: 1}\n");
  EXPECT_EQ(r.at("name").text(), "arm");
  EXPECT_EQ(r.at("n").integer(), -3);
  EXPECT_TRUE(r.at("ok").boolean());
  EXPECT_DOUBLE_EQ(r.at("x").number(), 2.5);
  EXPECT_EQ(r.at("v").vec3(), Vec3(1, 2, 3));
  EXPECT_EQ(r.at("q").numbers(0, 8), std::vector<double>{0.5});
  EXPECT_EQ(r.at("mode").choice({"slow", "safe"}), 1U);
  EXPECT_FALSE(r.find("absent").has_value());
  const auto entries = r.at("m").entries();
  ASSERT_EQ(entries.size(), 1U);
  EXPECT_EQ(entries[0].first, "a");
  EXPECT_EQ(entries[0].second.key(), "m.a");
  EXPECT_EQ(r.at("v").items()[2].key(), "v[2]");
}

TEST(YamlReader, PiExpressions) {
  const Node r = doc("a: -pi/2\nb: 3*pi/4\nc: pi\nd: 0.25\n");
  constexpr auto kPi = NumberSyntax::kPiExpression;
  EXPECT_DOUBLE_EQ(r.at("a").number(kPi), -std::numbers::pi / 2);
  EXPECT_DOUBLE_EQ(r.at("b").number(kPi), 3 * std::numbers::pi / 4);
  EXPECT_DOUBLE_EQ(r.at("c").number(kPi), std::numbers::pi);
  EXPECT_DOUBLE_EQ(r.at("d").number(kPi), 0.25);
  EXPECT_EQ(error_of([&] { (void)r.at("c").number(); }), "t.yaml:3:4: c: must be a number (got pi)");
  EXPECT_EQ(error_of([&] { (void)doc("a: pi/0\n").at("a").number(kPi); }),
            "t.yaml:1:4: a: must be a number (or pi, -pi/2, 3*pi/4) (got pi/0)");
}

TEST(YamlReader, MissingKey) {
  EXPECT_EQ(error_of([] { (void)doc("a: 1\nb: 2\n").at("c"); }), "t.yaml:1:1: c: required key is missing");
  // The position is that of the map that lacks the key: `radius` at line 3, column 7.
  EXPECT_EQ(error_of([] {
              (void)doc("robot:\n  links:\n    - radius: 1\n").at("robot").at("links").items()[0].at("name");
            }),
            "t.yaml:3:7: robot.links[0].name: required key is missing");
}

TEST(YamlReader, UnknownKey) {
  EXPECT_EQ(
      error_of([] { doc("perception:\n  kshp: 1.2\n  khsp: 1.5\n").at("perception").allow_only({"kshp"}); }),
      "t.yaml:3:3: perception.khsp: unknown key (allowed: kshp)");
  EXPECT_EQ(error_of([] {
              doc("a: 1\nzz: 2\n").allow_only({"a", "b"});
            }),
            "t.yaml:2:1: zz: unknown key (allowed: a, b)");
  EXPECT_EQ(error_of([] { (void)doc("? [a, b]\n: 1\n").entries(); }),
            "t.yaml:1:3: (top level): keys must be strings (got a list of 2)");
}

TEST(YamlReader, WrongType) {
  EXPECT_EQ(error_of([] { (void)doc("controller:\n  kshp: high\n").at("controller").at("kshp").number(); }),
            "t.yaml:2:9: controller.kshp: must be a number (got high)");
  EXPECT_EQ(error_of([] { (void)doc("a:\n  b: [1, 2]\n").at("a").at("b").text(); }),
            "t.yaml:2:6: a.b: must be a string (got a list of 2)");
  EXPECT_EQ(error_of([] { (void)doc("a: {x: 1}\n").at("a").number(); }),
            "t.yaml:1:4: a: must be a number (got a map)");
  EXPECT_EQ(error_of([] { (void)doc("b: yes\n").at("b").boolean(); }),
            "t.yaml:1:4: b: must be true or false (got yes)");
  EXPECT_EQ(error_of([] { (void)doc("n: 2.5\n").at("n").integer(); }),
            "t.yaml:1:4: n: must be an integer (got 2.5)");
  EXPECT_EQ(error_of([] { (void)doc("n: 99999999999\n").at("n").integer(); }),
            "t.yaml:1:4: n: must be an integer (got 99999999999)");
  EXPECT_EQ(error_of([] {
              (void)doc("mode: fast\n").at("mode").choice({"slow", "safe"});
            }),
            "t.yaml:1:7: mode: must be one of: slow, safe (got fast)");
  EXPECT_EQ(error_of([] { (void)doc("s: ''\n").at("s").nonempty_text(); }),
            "t.yaml:1:4: s: must be a non-empty string (got \"\")");
  EXPECT_EQ(error_of([] { (void)doc("m: 3\n").at("m").entries(); }), "t.yaml:1:4: m: must be a map (got 3)");
  EXPECT_EQ(error_of([] { (void)doc("[1, 2]\n").at("x"); }),
            "t.yaml:1:1: (top level): must be a map (got a list of 2)");
  EXPECT_EQ(doc("a:\n").at("a").got(), "null");
}

TEST(YamlReader, OutOfRange) {
  EXPECT_EQ(error_of([] {
              (void)doc("perception:\n  kshp: 0.8\n").at("perception").at("kshp").number(at_least(1.0));
            }),
            "t.yaml:2:9: perception.kshp: must be >= 1.0 (got 0.8)");
  EXPECT_EQ(error_of([] { (void)doc("port: 0\n").at("port").integer(1, 65535); }),
            "t.yaml:1:7: port: must be an integer >= 1 and <= 65535 (got 0)");
  EXPECT_EQ(error_of([] { (void)doc("x: .nan\n").at("x").number(); }),
            "t.yaml:1:4: x: must be finite (got .nan)");
  EXPECT_EQ(error_of([] {
              (void)doc("robot:\n  links:\n    - radius: -1\n")
                  .at("robot")
                  .at("links")
                  .items()[0]
                  .at("radius")
                  .number(greater_than(0.0));
            }),
            "t.yaml:3:15: robot.links[0].radius: must be > 0.0 (got -1)");
  EXPECT_EQ(error_of([] {
              (void)doc("r: 4.5\n").at("r").number(Bounds{0.0, 4.0, true, false});
            }),
            "t.yaml:1:4: r: must be > 0.0 and <= 4.0 (got 4.5)");
}

TEST(YamlReader, WrongListLength) {
  EXPECT_EQ(error_of([] {
              (void)doc("robot:\n  links:\n    - {radius: 0.1}\n    - {radius: 0.2}\n")
                  .at("robot")
                  .at("links")
                  .items(3, 3, "links");
            }),
            "t.yaml:3:5: robot.links: must be a list of 3 links (got a list of 2)");
  EXPECT_EQ(error_of([] { (void)doc("xyz: [1, 2]\n").at("xyz").vec3(); }),
            "t.yaml:1:6: xyz: must be a list of 3 numbers (got a list of 2)");
  EXPECT_EQ(error_of([] { (void)doc("xyz: [1, x, 3]\n").at("xyz").vec3(); }),
            "t.yaml:1:10: xyz[1]: must be a number (got x)");
  EXPECT_EQ(error_of([] { (void)doc("q: 1\n").at("q").numbers(0, 8); }),
            "t.yaml:1:4: q: must be a list of at most 8 numbers (got 1)");
  EXPECT_EQ(error_of([] { (void)doc("j: []\n").at("j").items(1, 8, "joints"); }),
            "t.yaml:1:4: j: must be a list of 1..8 joints (got a list of 0)");
  EXPECT_EQ(error_of([] { (void)doc("p: []\n").at("p").items(1); }),
            "t.yaml:1:4: p: must be a non-empty list (got a list of 0)");
}

TEST(YamlReader, SyntaxError) {
  // The flow sequence of line 1 is not closed: yaml-cpp fails at the ':' of `b: 3` (line 2,
  // column 2), a map value where the sequence expects ',' or ']'.
  EXPECT_EQ(error_of([] { (void)doc("a: [1, 2\nb: 3\n"); }),
            "t.yaml:2:2: YAML syntax error: end of sequence flow not found");
  // Not closed before the end of the input: at the end, line 2, column 1.
  EXPECT_EQ(error_of([] { (void)doc("a: [1, 2\n"); }),
            "t.yaml:2:1: YAML syntax error: end of sequence flow not found");
}

TEST(YamlReader, SourceWithoutPositions) {
  const Node v = parse("0.5", "--set perception.kshp=0.5", "perception.kshp", false);
  EXPECT_EQ(error_of([&] { (void)v.number(at_least(1.0)); }),
            "--set perception.kshp=0.5: perception.kshp: must be >= 1.0 (got 0.5)");
  EXPECT_EQ(message("c.yaml", "link.reconnect_min_s", "must be <= link.reconnect_max_s (2)", "3"),
            "c.yaml: link.reconnect_min_s: must be <= link.reconnect_max_s (2) (got 3)");
  EXPECT_EQ(message("c.yaml", "x", "unknown key"), "c.yaml: x: unknown key");
}

TEST(YamlReader, FlowText) {
  const Node o = doc("o: {a: 1, b: [1, 2]}\n").at("o");
  EXPECT_EQ(o.at("b").flow(), "[1, 2]");
  EXPECT_EQ(o.at("a").flow(), "1");
}

TEST(YamlReader, Files) {
  test::TempDir dir;
  const auto missing = dir.path() / "none.yaml";
  EXPECT_EQ(error_of([&] { (void)load_file(missing, "robot description"); }),
            missing.string() + ": cannot read robot description (No such file or directory)");
  EXPECT_EQ(error_of([&] { (void)load_file(dir.path(), "scenario file"); }),
            dir.path().string() + ": cannot read scenario file (not a regular file)");
  const auto bad = dir.path() / "bad.yaml";
  std::ofstream(bad) << "name: x\njoints: [\n";
  EXPECT_EQ(error_of([&] { (void)load_file(bad, "robot description"); }),
            bad.string() + ":3:1: YAML syntax error: end of sequence flow not found");
  const auto good = dir.path() / "good.yaml";
  std::ofstream(good) << "# comment\nperception:\n  kshp: 0.8\n";
  EXPECT_EQ(error_of([&] {
              (void)load_file(good, "config file").at("perception").at("kshp").number(at_least(1.0));
            }),
            good.string() + ":3:9: perception.kshp: must be >= 1.0 (got 0.8)");
  const auto empty = dir.path() / "empty.yaml";
  std::ofstream(empty) << "";
  EXPECT_TRUE(load_file(empty, "config file").is_null());
}

}  // namespace
}  // namespace proxguard::yaml
