// The configuration proxguardd starts with (effective_config.hpp): config file, scenario,
// overrides file, --set; the start rules shared with `proxguard config check`; and
// `set --persist` into the overrides file (the config file is never written).
#include "proxguard/sim/effective_config.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <map>
#include <random>
#include <set>
#include <sstream>

#include "proxguard/core/error.hpp"
#include "support/test_support.hpp"

namespace proxguard {
namespace {

using test::TempDir;

std::filesystem::path write(const std::filesystem::path& p, const std::string& text) {
  std::ofstream(p, std::ios::binary) << text;
  return p;
}

std::string read(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream text;
  text << in.rdbuf();
  return text.str();
}

std::string robots() { return (test::source_dir() / "config/robots").string(); }
std::string scenarios() { return (test::source_dir() / "config/scenarios").string(); }

/// The message of the ConfigError `f` throws ("" when it does not throw).
template <class F>
std::string error_of(F&& f) {
  try {
    f();
  } catch (const ConfigError& e) {
    return e.what();
  }
  return "";
}

/// Files in `dir` (names), to see that no temporary file is left behind.
std::set<std::string> files_in(const std::filesystem::path& dir) {
  std::set<std::string> out;
  for (const auto& e : std::filesystem::directory_iterator(dir)) out.insert(e.path().filename().string());
  return out;
}

// The repro: a config without the key. set --persist used to replace the whole file with
// `attraction_gain: 0.2`; now the value goes to overrides.yaml next to it, the config file stays
// byte-identical, and the next start has both the file's values and the persisted one.
TEST(EffectiveConfig, PersistLeavesTheConfigFileByteIdentical) {
  TempDir dir;
  const auto config =
      write(dir.path() / "proxguard.yaml",
            "perception: {kshp: 1.2}\nrobot: {description: " + robots() + "/ss-arm-1.yaml}\n");
  const std::string before = read(config);
  const std::vector<Override> cli = {parse_override("sensor.source=freenect"),
                                     parse_override("control.socket=" + (dir.path() / "c.sock").string())};
  const auto file = persist_override(config, cli, "controller.attraction_gain", "0.2");
  EXPECT_EQ(file, dir.path() / "overrides.yaml");
  EXPECT_EQ(read(config), before);
  const std::string overrides = read(file);
  EXPECT_NE(overrides.find("\ncontroller.attraction_gain: 0.2\n"), std::string::npos) << overrides;
  const Config c = load_effective_config(config, cli);
  EXPECT_DOUBLE_EQ(c.control.attraction_gain, 0.2);
  EXPECT_DOUBLE_EQ(c.perception.kshp, 1.2);
  EXPECT_EQ(c.robot.description.filename(), "ss-arm-1.yaml");
  EXPECT_EQ(c.sources.at("controller.attraction_gain").origin, ValueOrigin::kOverridesFile);
  EXPECT_EQ(c.sources.at("controller.attraction_gain").where, file.string() + ":5:29");
  EXPECT_NO_THROW((void)validate_for_start(c));
  // A second persist of the same key replaces the line; another key is added.
  (void)persist_override(config, cli, "controller.attraction_gain", "0.3");
  (void)persist_override(config, cli, "perception.kshp", "1.5");
  const Config d = load_effective_config(config, cli);
  EXPECT_DOUBLE_EQ(d.control.attraction_gain, 0.3);
  EXPECT_DOUBLE_EQ(d.perception.kshp, 1.5);
  EXPECT_EQ(read(config), before);
  const auto lines = read(file);
  EXPECT_EQ(lines.find("attraction_gain: 0.2"), std::string::npos) << lines;
  EXPECT_EQ(files_in(dir.path()), (std::set<std::string>{"proxguard.yaml", "overrides.yaml"}));
}

// A value the daemon would not start with is refused before the rename: the overrides file
// stays as it was and no temporary file is left.
TEST(EffectiveConfig, PersistValidatesBeforeTheRename) {
  TempDir dir;
  const auto config = write(dir.path() / "proxguard.yaml", "robot:\n  description: " + robots() +
                                                               "/ss-arm-1.yaml\nsensor:\n  source: freenect\n"
                                                               "control:\n  socket: c.sock\n");
  (void)persist_override(config, {}, "perception.kshp", "1.4");
  const std::string good = read(dir.path() / "overrides.yaml");
  // Below the largest cylinder radius: a robot rule, checked on the temporary file.
  const std::string e1 =
      error_of([&] { (void)persist_override(config, {}, "perception.sensing_range_m", "0.05"); });
  EXPECT_NE(
      e1.find((dir.path() / "overrides.yaml").string() + ":6:29: perception.sensing_range_m: must be larger "
                                                         "than the largest cylinder radius"),
      std::string::npos)
      << e1;
  EXPECT_EQ(e1.find(".overrides.yaml."), std::string::npos) << e1;  // names the file, not the temporary
  const std::string e2 = error_of([&] { (void)persist_override(config, {}, "sensor.source", "sim"); });
  EXPECT_NE(e2.find("sensor.source: not a run-time key"), std::string::npos) << e2;
  const std::string e3 = error_of([&] { (void)persist_override(config, {}, "perception.kshp", "1e300"); });
  EXPECT_NE(e3.find("perception.kshp: must be >= 1.0 and <= 3.0 (got 1e300)"), std::string::npos) << e3;
  EXPECT_EQ(read(dir.path() / "overrides.yaml"), good);
  EXPECT_EQ(files_in(dir.path()), (std::set<std::string>{"proxguard.yaml", "overrides.yaml"}));
  // The overrides file accepts run-time keys only, with their position in errors.
  write(dir.path() / "overrides.yaml", "perception:\n  kshp: 1.3\nsensor.source: sim\n");
  EXPECT_EQ(
      error_of([&] { (void)load_effective_config(config, {}); }),
      (dir.path() / "overrides.yaml").string() +
          ":3:1: sensor.source: not a run-time key (an overrides file holds only values of `proxguardctl "
          "set --persist`; put it in the config file)");
}

/// A random value of a schema key inside its rule, as YAML text.
std::string random_value(const SchemaEntry& e, std::mt19937& rng) {
  if (e.type == "enum") {
    std::vector<std::string> names;
    std::stringstream ss(e.rule.substr(e.rule.find(':') + 2));
    for (std::string n; std::getline(ss, n, ',');) names.push_back(n.substr(n.find_first_not_of(' ')));
    return names[std::uniform_int_distribution<std::size_t>(0, names.size() - 1)(rng)];
  }
  const double lo = std::isfinite(e.min) ? e.min : 0.0;
  const double hi = std::isfinite(e.max) ? e.max : lo + 10.0;
  if (e.type == "int") {
    return std::to_string(
        std::uniform_int_distribution<long>(static_cast<long>(lo), static_cast<long>(hi))(rng));
  }
  double v = std::uniform_real_distribution<double>(lo, hi)(rng);
  if (e.min_open && v <= lo) v = std::nextafter(lo, hi);
  char buf[40];
  std::snprintf(buf, sizeof buf, "%.17g", v);
  return buf;
}

/// A value outside the key's rule, as YAML text.
std::string bad_value(const SchemaEntry& e) {
  if (e.type == "enum") return "no-such-choice";
  if (std::isfinite(e.max)) return e.type == "int" ? std::to_string(static_cast<long>(e.max) + 1) : "1e300";
  return e.type == "int" ? std::to_string(static_cast<long>(e.min) - 1) : "-1e300";
}

// Property (seeded): random sequences of set --persist over every run-time key, on random valid
// configs (freenect, replay or sim with the paper-demo scenario, random run-time values in the
// file), always leave files that load and reproduce the effective values: after each persist the
// effective configuration equals the one with every accepted value given as --set; a persist is
// refused exactly when that configuration would not start, and then the overrides file is
// unchanged; the config file is never written and no temporary file is left.
TEST(EffectiveConfig, RandomPersistSequencesReproduceTheEffectiveValues) {
  std::vector<SchemaEntry> runtime;
  for (const auto& e : config_schema())
    if (e.runtime) runtime.push_back(e);
  ASSERT_GE(runtime.size(), 15U);
  int accepted = 0, refused = 0;
  for (unsigned seed = 1; seed <= 25; ++seed) {
    std::mt19937 rng(seed);
    TempDir dir;
    std::filesystem::create_directories(dir.path() / "replay");
    // A random valid config: the required keys, a source, some run-time keys by section.
    std::map<std::string, std::vector<std::string>> sections;
    const int source = std::uniform_int_distribution<int>(0, 2)(rng);
    sections["robot"].push_back("description: " + robots() + "/ss-arm-1.yaml");
    sections["sensor"].push_back(std::string("source: ") + (source == 0   ? "freenect"
                                                            : source == 1 ? "replay"
                                                                          : "sim"));
    sections["sensor"].push_back("replay: {path: replay}");
    sections["sensor"].push_back("sim: {scenario: " + scenarios() + "/paper-demo.yaml}");
    sections["control"].push_back("socket: control.sock");
    for (const auto& e : runtime) {
      if (std::uniform_int_distribution<int>(0, 2)(rng) != 0) continue;
      std::string v = random_value(e, rng);
      if (e.key == "perception.sensing_range_m") v = "0.3";  // > every cylinder radius
      sections[e.key.substr(0, e.key.find('.'))].push_back(e.key.substr(e.key.find('.') + 1) + ": " + v);
    }
    std::string text = "# random config, seed " + std::to_string(seed) + "\n";
    for (const auto& [name, lines] : sections) {
      text += name + ":\n";
      for (const auto& l : lines) text += "  " + l + "\n";
    }
    const auto config = write(dir.path() / "proxguard.yaml", text);
    const std::vector<Override> cli;
    ASSERT_NO_THROW((void)validate_for_start(load_effective_config(config, cli))) << text;
    std::vector<Override> sets;  // every accepted persist, as --set
    const auto overrides = dir.path() / "overrides.yaml";
    for (int step = 0; step < 10; ++step) {
      const SchemaEntry& e = runtime[std::uniform_int_distribution<std::size_t>(0, runtime.size() - 1)(rng)];
      // One in four values is outside the key's rule.
      const bool bad = std::uniform_int_distribution<int>(0, 3)(rng) == 0;
      const std::string value = bad ? bad_value(e) : random_value(e, rng);
      std::vector<Override> with = sets;
      with.emplace_back(e.key, value);
      std::string expected_dump;
      try {
        const Config expected = load_effective_config(config, with);
        (void)validate_for_start(expected);
        expected_dump = dump_config(expected);
      } catch (const ConfigError&) {
        expected_dump.clear();
      }
      const bool existed = std::filesystem::exists(overrides);
      const std::string before = existed ? read(overrides) : "";
      const std::string why = "seed " + std::to_string(seed) + " step " + std::to_string(step) + ": " +
                              e.key + "=" + value + "\n" + text + "overrides:\n" + before;
      try {
        (void)persist_override(config, cli, e.key, value);
        ASSERT_FALSE(expected_dump.empty()) << "accepted a value the daemon would not start with: " << why;
        sets = with;
        ++accepted;
      } catch (const ConfigError& err) {
        ASSERT_TRUE(expected_dump.empty()) << "refused a valid value: " << err.what() << "\n" << why;
        EXPECT_EQ(std::filesystem::exists(overrides), existed) << why;
        EXPECT_EQ(existed ? read(overrides) : "", before) << why;
        ++refused;
      }
      const Config now = load_effective_config(config, cli);
      EXPECT_EQ(dump_config(now), dump_config(load_effective_config(config, sets))) << why;
      for (const auto& s : sets) EXPECT_NE(now.sources.at(s.key).origin, ValueOrigin::kDefault) << why;
      ASSERT_EQ(read(config), text) << why;
    }
    const auto left = files_in(dir.path());
    for (const auto& name : left)
      EXPECT_TRUE(name == "proxguard.yaml" || name == "overrides.yaml" || name == "replay") << name;
  }
  EXPECT_GT(accepted, 100);
  EXPECT_GT(refused, 20);  // the property covers refusals too (out of range, below a cylinder radius)
}

// The scenario's values are recorded as such: errors about them name the scenario file, and
// scenario_overrides() lists them with the config file's value they replace.
TEST(EffectiveConfig, ScenarioValuesNameTheScenarioFile) {
  TempDir dir;
  const auto scenario = write(dir.path() / "s.yaml",
                              "robot: " + robots() +
                                  "/ss-arm-1.yaml\nduration_s: 2.0\n"
                                  "initial_joints: [0, 0, 0, 0, 0, 9, 0]\n"
                                  "overrides:\n  controller.repulsive_gain_m_per_n: 0.5\nobstacles: []\n");
  const auto config =
      write(dir.path() / "c.yaml", "robot:\n  description: " + robots() +
                                       "/panda.yaml\n  home: [0, 0, 0, 0, 0, 0, 0]\n"
                                       "sensor:\n  source: sim\n  sim:\n    scenario: s.yaml\n"
                                       "controller:\n  repulsive_gain_m_per_n: 2.0\n"
                                       "control:\n  socket: c.sock\n");
  const Config c = load_effective_config(config, {});
  // The scenario's robot replaces the file's (reported, not silent).
  EXPECT_EQ(c.robot.description.filename(), "ss-arm-1.yaml");
  const auto list = scenario_overrides(c);
  std::map<std::string, ValueSource> by_key(list.begin(), list.end());
  ASSERT_EQ(by_key.size(), 3U);
  EXPECT_EQ(by_key.at("robot.description").where, scenario.string() + ":1:8 (scenario robot)");
  EXPECT_EQ(by_key.at("robot.description").replaced, config.string() + ":2:16");
  EXPECT_EQ(by_key.at("robot.home").replaced, config.string() + ":3:9");
  EXPECT_EQ(by_key.at("controller.repulsive_gain_m_per_n").value, "0.5");
  EXPECT_EQ(by_key.at("controller.repulsive_gain_m_per_n").replaced, config.string() + ":9:27");
  // robot.home[5] = 9 is the scenario's initial_joints, not the config's home.
  const std::string e = error_of([&] { (void)validate_for_start(c); });
  EXPECT_EQ(e.rfind(scenario.string() + ":3:17 (scenario initial_joints): robot.home[5]: must be", 0), 0U)
      << e;
  EXPECT_NE(e.find("(got 9)"), std::string::npos) << e;
}

// What `proxguard config check` and the daemon's start refuse beyond the schema, each message
// naming where the value came from.
TEST(EffectiveConfig, StartRulesNameTheFileAndTheRule) {
  TempDir dir;
  const std::string socket = "control.socket=" + (dir.path() / "c.sock").string();
  const auto start = [&](const std::filesystem::path& f, std::vector<std::string> sets = {}) {
    std::vector<Override> o{parse_override(socket)};
    for (const auto& s : sets) o.push_back(parse_override(s));
    return error_of([&] { (void)validate_for_start(load_effective_config(f, o)); });
  };
  const std::string empty_rule =
      ": empty configuration (no keys): a configuration must name at least robot.description and "
      "sensor.source";
  for (const std::string& text : {std::string(""), std::string("# only a comment\n\n# another\n"),
                                  std::string("{}\n"), std::string("---\n")}) {
    const auto f = write(dir.path() / "empty.yaml", text);
    EXPECT_EQ(start(f), f.string() + empty_rule) << "[" << text << "]";
    EXPECT_EQ(start(f, {"link.pxi.port=40000"}), f.string() + empty_rule);
  }
  // --set works on an empty document: it gives the required keys, and its port is the port.
  const auto f = write(dir.path() / "empty.yaml", "");
  const std::vector<Override> sets = {parse_override(socket), parse_override("link.pxi.port=40000"),
                                      parse_override("sensor.source=freenect"),
                                      parse_override("robot.description=" + robots() + "/ss-arm-1.yaml")};
  const Config c = load_effective_config(f, sets);
  EXPECT_EQ(c.link.pxi_port, 40000);
  EXPECT_NO_THROW((void)validate_for_start(c));
  // One required key missing.
  const auto g = write(dir.path() / "g.yaml", "sensor:\n  source: freenect\n");
  EXPECT_EQ(start(g), g.string() +
                          ": robot.description: required key is missing (a configuration must name "
                          "robot.description and sensor.source)");
  // Files the values name.
  const auto h = write(dir.path() / "h.yaml",
                       "robot:\n  description: robots/none.yaml\nsensor:\n  source: replay\n"
                       "  replay:\n    path: nowhere\n");
  const std::string eh = start(h);
  EXPECT_NE(
      eh.find(h.string() + ":2:16: robot.description: must name an existing robot description file (got " +
              (dir.path() / "robots/none.yaml").string() + ")"),
      std::string::npos)
      << eh;
  EXPECT_NE(eh.find(h.string() +
                    ":6:11: sensor.replay.path: must name an existing folder (sensor.source is "
                    "replay) (got " +
                    (dir.path() / "nowhere").string() + ")"),
            std::string::npos)
      << eh;
  const auto i = write(dir.path() / "i.yaml", "robot:\n  description: " + robots() +
                                                  "/ss-arm-1.yaml\nsensor:\n  source: sim\n  sim:\n"
                                                  "    scenario: missing.yaml\n");
  EXPECT_EQ(start(i),
            i.string() +
                ":6:15: sensor.sim.scenario: must name an existing scenario file (sensor.source is sim) "
                "(got " +
                (dir.path() / "missing.yaml").string() + ")");
  const auto j = write(dir.path() / "j.yaml", "robot:\n  description: " + robots() +
                                                  "/ss-arm-1.yaml\nsensor:\n  source: freenect\n");
  EXPECT_EQ(error_of([&] {
              (void)validate_for_start(
                  load_effective_config(j, {parse_override("control.socket=/no/such/c.sock")}));
            }),
            "--set control.socket=/no/such/c.sock: control.socket: its folder must exist (/no/such) (got "
            "/no/such/c.sock)");
  // A cut mid-line (no newline at the end) is refused.
  const auto k = write(dir.path() / "k.yaml",
                       "robot:\n  description: " + robots() +
                           "/ss-arm-1.yaml\nsensor:\n  source: freenect\nlink:\n  pxi: {port: 303");
  EXPECT_NE(start(k).find("YAML syntax error"), std::string::npos) << start(k);
  const auto l = write(dir.path() / "l.yaml",
                       "robot:\n  description: " + robots() +
                           "/ss-arm-1.yaml\nsensor:\n  source: freenect\nlink:\n  pxi:\n    port: 303");
  EXPECT_EQ(start(l),
            l.string() +
                ": the last line has no newline at its end: the file may be truncated (a configuration "
                "file must end with a newline)");
}

// The shipped config cut at every line end and every 7th byte (and at 300 bytes): each cut
// either fails with a ConfigError naming the file, or starts with exactly the full file's value
// for every key the cut file gives. (Guarantee: a cut mid-line is refused for the missing final
// newline or a YAML error; a cut at a line end is refused unless it keeps robot.description and
// sensor.source, and then every key present has its complete line.)
TEST(EffectiveConfig, TruncatedShippedConfigFailsOrKeepsTheValuesPresent) {
  TempDir dir;
  std::filesystem::create_directory_symlink(test::source_dir() / "config/robots", dir.path() / "robots");
  std::filesystem::create_directory_symlink(test::source_dir() / "config/scenarios",
                                            dir.path() / "scenarios");
  const std::string full = read(test::source_dir() / "config/proxguard.yaml");
  const auto file = dir.path() / "proxguard.yaml";
  const std::vector<Override> cli = {parse_override("control.socket=" + (dir.path() / "c.sock").string())};
  write(file, full);
  const Config whole = load_effective_config(file, cli);
  ASSERT_NO_THROW((void)validate_for_start(whole));
  const std::string whole_dump = dump_config(whole);
  const auto line_of = [](const std::string& dump, const std::string& key) {
    const auto p = dump.find("\n" + key + ": ");
    return dump.substr(p + 1, dump.find('\n', p + 1) - p - 1);
  };
  std::vector<std::size_t> cuts = {300};
  for (std::size_t i = 0; i < full.size(); i += 7) cuts.push_back(i);
  for (std::size_t i = 0; i < full.size(); ++i)
    if (full[i] == '\n') cuts.push_back(i + 1);
  int refused = 0, loaded = 0;
  for (const std::size_t n : cuts) {
    write(file, full.substr(0, n));
    try {
      const Config c = load_effective_config(file, cli);
      (void)validate_for_start(c);
      ++loaded;
      ASSERT_EQ(full[n - 1], '\n') << "a cut mid-line at " << n << " loaded";
      for (const auto& [key, src] : c.sources) {
        if (src.origin != ValueOrigin::kConfigFile) continue;
        EXPECT_EQ(line_of(dump_config(c), key), line_of(whole_dump, key)) << "cut at " << n;
      }
    } catch (const ConfigError& e) {
      ++refused;
      EXPECT_NE(std::string(e.what()).find(file.string()), std::string::npos)
          << "cut at " << n << ": " << e.what();
    }
  }
  EXPECT_GT(refused, 100);
  EXPECT_GT(loaded, 10);
  write(file, full.substr(0, 300));
  EXPECT_NE(error_of([&] {
              (void)validate_for_start(load_effective_config(file, cli));
            }).find("empty configuration"),
            std::string::npos);
}

}  // namespace
}  // namespace proxguard
