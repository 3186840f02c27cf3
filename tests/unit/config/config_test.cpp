// Config schema: every rule rejects a bad value with file:line:col, key, rule and value; unknown keys
// and wrong types are rejected; overrides and relative paths work.
#include "proxguard/config/config.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <sstream>

#include "proxguard/core/error.hpp"
#include "support/test_support.hpp"

namespace proxguard {
namespace {

using test::TempDir;

std::filesystem::path write(const TempDir& dir, const std::string& name, const std::string& text) {
  const auto p = dir.path() / name;
  std::ofstream(p) << text;
  return p;
}

/// YAML text that sets the dotted key to value (nested maps), with the value on line N.
std::string nested(const std::string& key, const std::string& value) {
  std::string out, indent;
  std::size_t start = 0;
  for (;;) {
    const auto dot = key.find('.', start);
    const std::string part = key.substr(start, dot == std::string::npos ? std::string::npos : dot - start);
    if (dot == std::string::npos) {
      out += indent + part + ": " + value + "\n";
      break;
    }
    out += indent + part + ":\n";
    indent += "  ";
    start = dot + 1;
  }
  return out;
}

/// A number as YAML text: integers for int keys.
std::string number(const SchemaEntry& e, double v) {
  if (e.type == "int") return std::to_string(static_cast<long>(v));
  std::ostringstream os;
  os.precision(12);
  os << v;
  return os.str();
}

std::string error_of(const std::filesystem::path& file, const std::vector<Override>& o = {}) {
  try {
    (void)load_config(file, o);
  } catch (const ConfigError& e) {
    return e.what();
  }
  return "";
}

TEST(Config, DefaultFileIsValid) {
  const Config c = load_config(test::source_dir() / "config/proxguard.yaml");
  EXPECT_DOUBLE_EQ(c.perception.kshp, 1.2);
  EXPECT_EQ(c.sensor().source, SensorSource::kSim);
  EXPECT_TRUE(c.robot.description.is_absolute());
  EXPECT_EQ(c.robot.description.filename(), "ss-arm-1.yaml");
}

TEST(Config, KshpBelowOneNamesFileLineKeyValueRule) {
  TempDir dir;
  const auto f = write(dir, "proxguard.yaml", "# comment\nperception:\n  kshp: 0.8\n");
  EXPECT_EQ(error_of(f), f.string() + ":3:9: perception.kshp: must be >= 1.0 and <= 3.0 (got 0.8)");
}

TEST(Config, UnknownKeyIsRejectedWithLine) {
  TempDir dir;
  const auto f = write(dir, "c.yaml", "perception:\n  kshp: 1.5\n  khsp: 1.5\n");
  EXPECT_EQ(error_of(f), f.string() + ":3:3: perception.khsp: unknown key");
  const auto g = write(dir, "d.yaml", "percepton:\n  kshp: 1.5\n");
  EXPECT_EQ(error_of(g), g.string() + ":1:1: percepton: unknown key");
}

TEST(Config, WrongTypesAreRejectedWithLine) {
  TempDir dir;
  const auto at = [&](const std::string& name) { return (dir.path() / name).string(); };
  EXPECT_EQ(error_of(write(dir, "a.yaml", "perception:\n  kshp: high\n")),
            at("a.yaml") + ":2:9: perception.kshp: must be a number (got high)");
  EXPECT_EQ(error_of(write(dir, "b.yaml", "perception:\n  decimate: 3\n")),
            at("b.yaml") + ":2:13: perception.decimate: must be true or false (got 3)");
  EXPECT_EQ(error_of(write(dir, "c.yaml", "link:\n  pxi:\n    port: 80.5\n")),
            at("c.yaml") + ":3:11: link.pxi.port: must be an integer (got 80.5)");
  EXPECT_EQ(error_of(write(dir, "d.yaml", "sensor:\n  pose:\n    xyz: [1, 2]\n")),
            at("d.yaml") + ":3:10: sensor.pose.xyz: must be a list of 3 numbers (got a list of 2)");
  EXPECT_EQ(error_of(write(dir, "d2.yaml", "sensor:\n  pose:\n    xyz: [1, 2, 300]\n")),
            at("d2.yaml") + ":3:17: sensor.pose.xyz[2]: must be >= -100.0 and <= 100.0 (got 300)");
  EXPECT_EQ(error_of(write(dir, "e.yaml", "perception: 3\n")),
            at("e.yaml") + ":1:13: perception: must be a map (got 3)");
  EXPECT_EQ(error_of(write(dir, "g.yaml", "- 1\n- 2\n")),
            at("g.yaml") + ":1:1: (top level): must be a map (got a list of 2)");
  EXPECT_EQ(error_of(write(dir, "f.yaml", "perception:\n  kshp: [1\n"))
                .rfind(at("f.yaml") + ":3:1: YAML syntax error: ", 0),
            0U);
}

TEST(Config, NonFiniteNumbersAreRejected) {
  TempDir dir;
  EXPECT_EQ(error_of(write(dir, "a.yaml", "perception:\n  kshp: .nan\n")),
            (dir.path() / "a.yaml").string() + ":2:9: perception.kshp: must be finite (got .nan)");
  EXPECT_EQ(error_of(write(dir, "b.yaml", "perception:\n  kshp: .inf\n")),
            (dir.path() / "b.yaml").string() + ":2:9: perception.kshp: must be finite (got .inf)");
  EXPECT_EQ(error_of(write(dir, "c.yaml", "robot:\n  home: [0, .nan]\n")),
            (dir.path() / "c.yaml").string() + ":2:13: robot.home[1]: must be finite (got .nan)");
}

// Every key of the schema: a value of the wrong type and, for bounded numbers, a value just
// outside each bound, rejected with the file, the line, the column (scalars), the key, the rule
// and the value.
TEST(Config, EveryRuleRejectsABadValue) {
  TempDir dir;
  int checked = 0;
  for (const auto& e : config_schema()) {
    std::vector<std::string> bad;
    if (e.type == "real" || e.type == "int") {
      bad.push_back("[1]");
      if (std::isfinite(e.min)) bad.push_back(number(e, e.min_open ? e.min : e.min - 1.0));
      if (std::isfinite(e.max)) bad.push_back(number(e, e.max_open ? e.max : e.max + 1.0));
      if (e.type == "int") bad.push_back("2.5");
    } else if (e.type == "bool") {
      bad.push_back("maybe");
    } else if (e.type == "enum") {
      bad.push_back("no-such-choice");
    } else if (e.type == "vec3") {
      bad.push_back("[0, 0]");
      bad.push_back("[0, 0, .inf]");
    } else if (e.type == "list") {
      bad.push_back("[0, x]");
      bad.push_back("[0, 0, 0, 0, 0, 0, 0, 0, 0]");
    } else if (e.type == "path" || e.type == "string") {
      bad.push_back("{a: 1}");
    } else if (e.type == "paths") {
      bad.push_back("{a: 1}");
      bad.push_back("[a, {a: 1}]");
    }
    ASSERT_FALSE(bad.empty()) << e.key;
    for (const auto& value : bad) {
      const auto f = write(dir, "bad.yaml", nested(e.key, value));
      const std::string msg = error_of(f);
      const auto depth = static_cast<std::size_t>(std::count(e.key.begin(), e.key.end(), '.'));
      const std::string leaf = e.key.substr(e.key.rfind('.') + 1);
      // The value follows "<indent><leaf>: " on line depth + 1.
      const std::string col = std::to_string(2 * depth + leaf.size() + 3);
      const std::string prefix = f.string() + ":" + std::to_string(depth + 1) + ":";
      if (value.front() == '[') {
        // A list: the message is at the list or at the offending item (key[i]).
        EXPECT_EQ(msg.rfind(prefix, 0), 0U) << e.key << " = " << value << " gave: " << msg;
        EXPECT_NE(msg.find(": " + e.key), std::string::npos) << msg;
      } else {
        EXPECT_EQ(msg.rfind(prefix + col + ": " + e.key + ": must be ", 0), 0U)
            << e.key << " = " << value << " gave: " << msg;
      }
      EXPECT_NE(msg.find(": must be"), std::string::npos) << msg;
      EXPECT_NE(msg.find(" (got "), std::string::npos) << msg;
      ++checked;
    }
    // The rule text itself appears for out-of-range numbers.
    if ((e.type == "real" || e.type == "int") && std::isfinite(e.min)) {
      const auto f = write(dir, "bad.yaml", nested(e.key, number(e, e.min_open ? e.min : e.min - 1.0)));
      EXPECT_NE(error_of(f).find(e.rule), std::string::npos) << e.key << ": " << error_of(f);
    }
  }
  EXPECT_GT(checked, 100);
}

// Values that switch the safety function off silently are refused (kshp 1e300: every point is in
// a band; min_obstacle_points 1,000,000: no obstacle is ever counted); every number key has a
// finite upper bound.
TEST(Config, SafetyRangesRefuseValuesThatSwitchAvoidanceOff) {
  TempDir dir;
  const auto f = write(dir, "a.yaml", "perception:\n  kshp: 1e300\n  min_obstacle_points: 1000000\n");
  EXPECT_EQ(error_of(f),
            f.string() + ":2:9: perception.kshp: must be >= 1.0 and <= 3.0 (got 1e300)\n" + f.string() +
                ":3:24: perception.min_obstacle_points: must be an integer >= 0 and <= 50 (got 1000000)");
  for (const char* key : {"perception.min_obstacle_area_m2", "controller.max_displacement_m",
                          "controller.preparatory_min_sensitivity", "controller.obstacle_memory_distance_m",
                          "controller.constraint_epsilon", "monitor.stall_frames", "link.heartbeat_timeout_s",
                          "link.heartbeat_period_s", "link.connect_timeout_s"}) {
    const auto g = write(dir, "b.yaml", nested(key, "1e300"));
    EXPECT_NE(error_of(g).find(std::string(key) + ": must be "), std::string::npos)
        << key << ": " << error_of(g);
  }
  for (const auto& e : config_schema()) {
    if (e.type == "real" || e.type == "int") {
      EXPECT_TRUE(std::isfinite(e.max)) << e.key << " has no upper bound";
    }
  }
}

TEST(Config, CrossKeyRules) {
  TempDir dir;
  // At the node the value was read from; a default is reported at the file.
  const auto a = write(dir, "a.yaml", "perception:\n  min_depth_m: 2.0\n  max_depth_m: 1.0\n");
  EXPECT_EQ(error_of(a),
            a.string() + ":2:16: perception.min_depth_m: must be < perception.max_depth_m (1) (got 2.0)");
  EXPECT_NE(error_of(write(dir, "b.yaml", "link:\n  reconnect_min_s: 3.0\n"))
                .find(":2:20: link.reconnect_min_s: must be <= link.reconnect_max_s ("),
            std::string::npos);
  const auto c = write(dir, "c.yaml", "sensor:\n  source: replay\n");
  EXPECT_EQ(error_of(c),
            c.string() + ": sensor.replay.path: must be set when sensor.source is replay (got \"\")");
  // Conservative occlusion has no meaning for the paper's Table 1 stages: named, not silently
  // dropped; with occlusion: ignore (the default) the paper classification loads.
  const auto d = write(dir, "d.yaml", "perception:\n  classification: paper\n  occlusion: conservative\n");
  EXPECT_NE(error_of(d).find("perception.occlusion: needs perception.classification: union"),
            std::string::npos)
      << error_of(d);
  const Config e = load_config(write(dir, "e.yaml", "perception:\n  classification: paper\n"), {});
  EXPECT_EQ(e.perception.occlusion, Occlusion::kIgnore);
  EXPECT_EQ(e.perception.classification, Classification::kPaper);
}

TEST(Config, OverridesAreYamlAndNamed) {
  const auto file = test::source_dir() / "config/proxguard.yaml";
  const Config c = load_config(
      file, {parse_override("sensor.pose.xyz=[1.2,0,0.8]"), parse_override("perception.kshp=1.7")});
  EXPECT_DOUBLE_EQ(c.sensor().pose.xyz.x(), 1.2);
  EXPECT_DOUBLE_EQ(c.sensor().pose.xyz.z(), 0.8);
  EXPECT_DOUBLE_EQ(c.perception.kshp, 1.7);
  EXPECT_EQ(error_of(file, {parse_override("perception.kshp=0.5")}),
            "--set perception.kshp=0.5: perception.kshp: must be >= 1.0 and <= 3.0 (got 0.5)");
  EXPECT_EQ(error_of(file, {parse_override("perception.nope=1")}),
            "--set perception.nope=1: perception.nope: unknown key");
  // A --set replaces the file's value before it is checked; every bad key is reported.
  TempDir dir;
  const auto bad = write(dir, "bad.yaml", "perception:\n  kshp: 0.5\n  decimate: 2\n");
  EXPECT_DOUBLE_EQ(
      load_config(bad, {parse_override("perception.kshp=1.5"), parse_override("perception.decimate=true")})
          .perception.kshp,
      1.5);
  EXPECT_EQ(error_of(bad), bad.string() + ":2:9: perception.kshp: must be >= 1.0 and <= 3.0 (got 0.5)\n" +
                               bad.string() + ":3:13: perception.decimate: must be true or false (got 2)");
  EXPECT_THROW(parse_override("novalue"), ConfigError);
}

TEST(Config, RelativePathsResolveAgainstTheConfigFolder) {
  TempDir dir;
  std::filesystem::create_directories(dir.path() / "etc");
  const auto f = write(dir, "etc/p.yaml", "robot:\n  description: robots/x.yaml\n");
  const Config c = load_config(f);
  EXPECT_EQ(c.robot.description,
            (std::filesystem::absolute(dir.path()) / "etc/robots/x.yaml").lexically_normal());
  EXPECT_EQ(c.sensor().sim_scenario.filename(), "paper-demo.yaml");
}

TEST(Config, RuntimeKeys) {
  EXPECT_TRUE(is_runtime_key("perception.kshp"));
  EXPECT_TRUE(is_runtime_key("perception.sensing_range_m"));
  EXPECT_FALSE(is_runtime_key("sensor.source"));
  EXPECT_FALSE(is_runtime_key("no.such.key"));
}

TEST(Config, DumpShowsEveryKey) {
  const Config c = default_config(test::source_dir() / "config");
  const std::string text = dump_config(c);
  for (const auto& e : config_schema()) EXPECT_NE(text.find(e.key + ": "), std::string::npos) << e.key;
}

TEST(Config, DumpQuotesStringsAndPathsSoTheDumpLoadsBackUnchanged) {
  TempDir dir;
  // A path with a line break, a quote, a backslash, a tab and a control byte; a group name
  // with a quote and a backslash (YAML double-quoted escapes in the source file).
  const auto f = write(dir, "proxguard.yaml",
                       "sensor:\n  replay:\n    path: \"/rec/a\\nb \\\"q\\\" c\\\\d\\te\\x01\"\n"
                       "control:\n  group: \"op\\\"s\\\\\"\n");
  const Config c = load_config(f);
  EXPECT_EQ(c.sensor().replay_path.string(), "/rec/a\nb \"q\" c\\d\te\x01");
  EXPECT_EQ(c.control_socket.group, "op\"s\\");
  const std::string text = dump_config(c);
  EXPECT_NE(text.find("sensor.replay.path: \"/rec/a\\nb \\\"q\\\" c\\\\d\\te\\x01\""), std::string::npos)
      << text;
  const Config again = load_config(write(dir, "dump.yaml", text));
  EXPECT_EQ(again.sensor().replay_path, c.sensor().replay_path);
  EXPECT_EQ(again.control_socket.group, c.control_socket.group);
  const auto body = [](const std::string& dump) {
    return dump.substr(dump.find('\n'));
  };  // after the source line
  EXPECT_EQ(body(dump_config(again)), body(text));
}

// Several sensors: `sensors:` as a list (each with a name) or a map of names; `sensor:` stays
// one sensor named "main" (or sensor.name).
TEST(Config, SensorsListNamesEverySensorInFileOrder) {
  TempDir dir;
  const auto f = write(dir, "two.yaml",
                       "sensors:\n"
                       "  - name: front\n"
                       "    source: freenect\n"
                       "    freenect: {device: 1}\n"
                       "    pose: {xyz: [1.6, 0, 0.9], rpy: [0, 0, 0]}\n"
                       "  - name: side-2\n"
                       "    source: replay\n"
                       "    replay: {path: rec/side}\n"
                       "    fps: 15\n");
  const Config c = load_config(f);
  ASSERT_EQ(c.sensors.size(), 2U);
  EXPECT_TRUE(c.sensor_list);
  EXPECT_EQ(c.sensors[0].name, "front");
  EXPECT_EQ(c.sensors[0].source, SensorSource::kFreenect);
  EXPECT_EQ(c.sensors[0].freenect_device, 1);
  EXPECT_DOUBLE_EQ(c.sensors[0].pose.xyz.x(), 1.6);
  EXPECT_DOUBLE_EQ(c.sensors[0].fps, 30.0);  // the default
  EXPECT_EQ(c.sensors[1].name, "side-2");
  EXPECT_EQ(c.sensors[1].source, SensorSource::kReplay);
  EXPECT_EQ(c.sensors[1].replay_path, dir.path() / "rec/side");
  EXPECT_DOUBLE_EQ(c.sensors[1].fps, 15.0);
  EXPECT_EQ(c.sensor_key(1), "sensors.side-2");
  EXPECT_EQ(&c.sensor(), &c.sensors[0]);
  EXPECT_NE(c.where("sensors.side-2.fps").find("two.yaml:9:"), std::string::npos)
      << c.where("sensors.side-2.fps");
  // --set addresses a sensor by name; a new name adds a sensor (after the file's).
  const Config d = load_config(f, {{"sensors.side-2.fps", "60"}, {"sensors.top.source", "sim"}});
  ASSERT_EQ(d.sensors.size(), 3U);
  EXPECT_DOUBLE_EQ(d.sensors[1].fps, 60.0);
  EXPECT_EQ(d.sensors[2].name, "top");
  EXPECT_EQ(d.sensors[2].source, SensorSource::kSim);
  // The map form and dotted keys are the same configuration.
  const auto g =
      write(dir, "map.yaml",
            "sensors:\n  front: {source: freenect, freenect: {device: 1}, pose: {xyz: [1.6, 0, 0.9], "
            "rpy: [0, 0, 0]}}\nsensors.side-2.source: replay\nsensors.side-2.replay.path: rec/side\n"
            "sensors.side-2.fps: 15\n");
  const auto body = [](const std::string& dump) { return dump.substr(dump.find('\n')); };
  EXPECT_EQ(body(dump_config(load_config(g))), body(dump_config(c)));
  // One sensor block: named "main" unless sensor.name says otherwise.
  const Config one = load_config(write(dir, "one.yaml", "sensor:\n  source: sim\n"));
  ASSERT_EQ(one.sensors.size(), 1U);
  EXPECT_FALSE(one.sensor_list);
  EXPECT_EQ(one.sensor().name, "main");
  EXPECT_EQ(one.sensor_key(0), "sensor");
  EXPECT_EQ(load_config(write(dir, "n.yaml", "sensor: {name: kinect-a}\n")).sensor().name, "kinect-a");
}

TEST(Config, SensorsListDumpLoadsBackUnchanged) {
  TempDir dir;
  const auto f = write(dir, "two.yaml",
                       "sensors:\n  - {name: b, source: sim, sim: {noise_m: 0.01}}\n  - {name: a}\n"
                       "  - {name: c, camera: {model: pinhole, fx: 570}}\n");
  const Config c = load_config(f);
  ASSERT_EQ(c.sensors.size(), 3U);
  EXPECT_EQ(c.sensors[1].name, "a");  // file order, not sorted
  const std::string text = dump_config(c);
  EXPECT_NE(text.find("sensors.b.sim.noise_m: 0.01"), std::string::npos) << text;
  EXPECT_NE(text.find("sensors.a.name: \"a\""), std::string::npos) << text;
  EXPECT_EQ(text.find("\nsensor."), std::string::npos) << text;
  const Config again = load_config(write(dir, "dump.yaml", text));
  ASSERT_EQ(again.sensors.size(), 3U);
  EXPECT_EQ(again.sensors[2].camera.fx, 570.0);
  const auto body = [](const std::string& dump) { return dump.substr(dump.find('\n')); };
  EXPECT_EQ(body(dump_config(again)), body(text));
}

TEST(Config, BadSensorListsNameTheKeyAndTheRule) {
  TempDir dir;
  const auto err = [&](const std::string& text, const std::vector<Override>& o = {}) {
    return error_of(write(dir, "bad.yaml", text), o);
  };
  EXPECT_NE(
      err("sensors:\n  - {source: sim}\n").find("bad.yaml:2:5: sensors[0].name: required key is missing"),
      std::string::npos)
      << err("sensors:\n  - {source: sim}\n");
  const std::string dup = err("sensors:\n  - {name: a}\n  - {name: a}\n");
  EXPECT_NE(
      dup.find(
          "bad.yaml:3:12: sensors[1].name: must be unique within sensors (sensors[0] has it too) (got a)"),
      std::string::npos)
      << dup;
  const std::string bad_name = err("sensors:\n  - {name: \"front cam\"}\n");
  EXPECT_NE(bad_name.find("sensors[0].name: must be 1-32 characters of A-Z a-z 0-9 _ -"), std::string::npos)
      << bad_name;
  EXPECT_NE(err("sensors:\n  _x: {source: sim}\n").find("sensors._x: sensor name must be 1-32"),
            std::string::npos)
      << err("sensors:\n  _x: {source: sim}\n");
  const std::string both = err("sensor:\n  fps: 30\nsensors:\n  - {name: a}\n");
  EXPECT_NE(both.find("bad.yaml:2:8: sensor.fps: a sensor: key beside sensors:"), std::string::npos) << both;
  EXPECT_NE(err("sensors: []\n").find("sensors: must be a list of 1..4 sensors (got a list of 0)"),
            std::string::npos)
      << err("sensors: []\n");
  EXPECT_NE(err("sensors:\n  - {name: a}\n  - {name: b}\n  - {name: c}\n  - {name: d}\n  - {name: e}\n")
                .find("sensors: must be a list of 1..4 sensors"),
            std::string::npos)
      << err("sensors:\n  - {name: a}\n  - {name: b}\n  - {name: c}\n  - {name: d}\n  - {name: e}\n");
  EXPECT_NE(err("sensors: 3\n").find("sensors: must be a non-empty list of sensors"), std::string::npos);
  EXPECT_NE(err("sensors:\n  a: {name: b}\n").find("sensors.a.name: must be the name in its key (a)"),
            std::string::npos)
      << err("sensors:\n  a: {name: b}\n");
  EXPECT_NE(err("sensors:\n  - {name: a, fps: 0}\n").find("sensors[0].fps: must be >= 1.0"),
            std::string::npos)
      << err("sensors:\n  - {name: a, fps: 0}\n");
  EXPECT_NE(err("sensors:\n  - {name: a, colour: red}\n").find("sensors[0].colour: unknown key"),
            std::string::npos)
      << err("sensors:\n  - {name: a, colour: red}\n");
  const std::string replay = err("sensors:\n  - {name: a}\n  - {name: b, source: replay}\n");
  EXPECT_NE(replay.find("sensors.b.replay.path: must be set when sensors.b.source is replay"),
            std::string::npos)
      << replay;
  // A sensor given as an empty map is a sensor (with the defaults); an empty map is no list.
  const Config empty_item = load_config(write(dir, "e.yaml", "sensors: {front: {source: sim}, side: {}}\n"));
  ASSERT_EQ(empty_item.sensors.size(), 2U);
  EXPECT_EQ(empty_item.sensors[1].name, "side");
  EXPECT_NE(err("sensors: {}\n").find("sensors: must be a non-empty list of sensors"), std::string::npos)
      << err("sensors: {}\n");
  // One file giving a key twice (a list item's pose and a pasted dotted line): an error naming both.
  const std::string twice = err("sensors:\n  - {name: a, fps: 30}\nsensors.a.fps: 15\n");
  EXPECT_NE(twice.find("bad.yaml:3:1: sensors.a.fps: sensors.a.fps given twice in this file (also at "
                       "/"),
            std::string::npos)
      << twice;
  EXPECT_NE(twice.find("bad.yaml:2:20)"), std::string::npos) << twice;
  EXPECT_NE(err("sensor:\n  fps: 30\nsensor.fps: 15\n").find("given twice in this file"), std::string::npos);
  // Thousands of names: one error at the fifth, no field made for the others.
  std::string hostile;
  for (int i = 0; i < 3000; ++i) hostile += "sensors.s" + std::to_string(i) + ".fps: 1\n";
  const std::string flood = err(hostile);
  EXPECT_NE(flood.find("bad.yaml:5:1: sensors.s4.fps: sensors: at most 4 sensors (s4 would be the 5th)"),
            std::string::npos)
      << flood.substr(0, 300);
  EXPECT_LT(flood.size(), 300U) << "one error, not one per key";
  // Five sensors through --set.
  const std::string many = err(
      "sensors:\n  - {name: a}\n",
      {{"sensors.b.fps", "30"}, {"sensors.c.fps", "30"}, {"sensors.d.fps", "30"}, {"sensors.e.fps", "30"}});
  EXPECT_NE(many.find("sensors.e.fps: sensors: at most 4 sensors (e would be the 5th)"), std::string::npos)
      << many;
  EXPECT_FALSE(is_runtime_key("sensors.a.fps"));
}

TEST(Config, PoseIsFixedAxisRollPitchYaw) {
  Pose p;
  p.rpy = Vec3(0.0, 0.0, M_PI / 2);
  EXPECT_TRUE(p.isometry().linear().col(0).isApprox(Vec3::UnitY(), 1e-12));
  p.rpy = Vec3(M_PI / 2, 0.0, M_PI / 2);  // roll first (about base x), then yaw
  // Rx(90) maps y to z; then Rz(90) leaves z: the y axis ends up along base z.
  EXPECT_TRUE(p.isometry().linear().col(1).isApprox(Vec3::UnitZ(), 1e-12));
}

}  // namespace
}  // namespace proxguard
