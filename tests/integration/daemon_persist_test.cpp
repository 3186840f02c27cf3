// proxguardd (sim source) and proxguard-pxi-sim as real processes: `set --persist` writes the
// overrides file and never the operator's config file, the daemon restarts with the persisted
// value, and a config file emptied or cut under a running daemon is refused on reload.
#include <gtest/gtest.h>

#include <csignal>
#include <fstream>
#include <set>
#include <sstream>

#include "support/cell.hpp"

namespace proxguard::test {
namespace {

std::string read(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream text;
  text << in.rdbuf();
  return text.str();
}

void write(const std::filesystem::path& p, const std::string& text) {
  std::ofstream(p, std::ios::binary) << text;
}

nlohmann::json get(const Cell& cell, const std::string& key) {
  return cell.request({{"cmd", "get"}, {"key", key}});
}

// The repro: a config that does not contain controller.attraction_gain. `set ... --persist`
// used to replace the whole file with `attraction_gain: 0.2`.
TEST(DaemonPersist, PersistKeepsTheConfigFileAndTheDaemonRestartsWithTheValue) {
  TempDir dir;
  const auto config = dir.path() / "proxguard.yaml";
  const std::string text = "perception: {kshp: 1.2}\nrobot: {description: " +
                           (source_dir() / "config/robots/ss-arm-1.yaml").string() + "}\n";
  write(config, text);
  CellOptions o;
  o.config = config;
  o.daemon_sets = {"sensor.source=sim",
                   "sensor.sim.scenario=" + (source_dir() / "config/scenarios/paper-demo.yaml").string(),
                   "sensor.sim.loop=true"};
  const auto overrides = dir.path() / "overrides.yaml";
  {
    Cell cell(o);
    ASSERT_TRUE(cell.wait_status([](const nlohmann::json& s) { return s["mode"] != "starting"; }, 20s))
        << cell.daemon().log();
    auto r = cell.request(
        {{"cmd", "set"}, {"key", "controller.attraction_gain"}, {"value", 0.2}, {"persist", true}});
    ASSERT_TRUE(r.value("ok", false)) << r.dump();
    // The reply shape of set --persist.
    EXPECT_EQ(r["persisted"], true) << r.dump();
    EXPECT_EQ(r["overrides_file"], overrides.string()) << r.dump();
    EXPECT_EQ(r["key"], "controller.attraction_gain") << r.dump();
    EXPECT_DOUBLE_EQ(r["value"].get<double>(), 0.2) << r.dump();
    EXPECT_EQ(read(config), text);
    EXPECT_NE(read(overrides).find("\ncontroller.attraction_gain: 0.2\n"), std::string::npos)
        << read(overrides);
    EXPECT_DOUBLE_EQ(get(cell, "controller.attraction_gain")["value"].get<double>(), 0.2);

    // reload re-reads config + overrides file: the value stays; the scenario's values are listed.
    r = cell.request({{"cmd", "reload"}});
    ASSERT_TRUE(r.value("ok", false)) << r.dump();
    EXPECT_DOUBLE_EQ(get(cell, "controller.attraction_gain")["value"].get<double>(), 0.2);
    std::set<std::string> listed;
    for (const auto& e : r["scenario_overrides"]) {
      listed.insert(e["key"].get<std::string>());
      EXPECT_NE(e["where"].get<std::string>().find("paper-demo.yaml:"), std::string::npos) << e.dump();
    }
    EXPECT_TRUE(listed.count("robot.home") && listed.count("robot.description") &&
                listed.count("controller.repulsive_gain_m_per_n"))
        << r.dump();
    for (const auto& e : r["scenario_overrides"]) {
      if (e["key"] == "robot.description") {
        EXPECT_EQ(e["replaces"], config.string() + ":2:22") << e.dump();
      }
    }

    // A config file emptied, left with comments only or cut mid-line is refused: nothing changes.
    // (The status shows the version the classify thread has taken; the reply waits for that at
    // most 100 ms, which a sanitizer build's slow frames can exceed, so wait for it here.)
    const auto params_version = r["params_version"];
    ASSERT_TRUE(
        cell.wait_status([&](const nlohmann::json& s) { return s["params_version"] == params_version; }, 10s))
        << r.dump() << "\n"
        << cell.status().dump();
    for (const std::string& bad :
         {std::string(""), std::string("# all commented out\n"), text.substr(0, 30)}) {
      write(config, bad);
      r = cell.request({{"cmd", "reload"}});
      EXPECT_FALSE(r.value("ok", true)) << "[" << bad << "] " << r.dump();
      EXPECT_NE(r.value("error", "").find(config.string()), std::string::npos) << r.dump();
    }
    EXPECT_EQ(cell.status()["params_version"], params_version);
    EXPECT_DOUBLE_EQ(get(cell, "perception.kshp")["value"].get<double>(), 1.2);
    write(config, text);
    cell.daemon().signal(SIGTERM);
    EXPECT_EQ(cell.daemon().wait(10s), 0) << cell.daemon().log();
  }
  EXPECT_EQ(read(config), text);
  // The daemon restarts from the files as they are and has the persisted value.
  {
    Cell cell(o);
    ASSERT_TRUE(cell.wait_status([](const nlohmann::json& s) { return s["mode"] != "starting"; }, 20s))
        << cell.daemon().log();
    EXPECT_DOUBLE_EQ(get(cell, "controller.attraction_gain")["value"].get<double>(), 0.2);
    EXPECT_DOUBLE_EQ(get(cell, "perception.kshp")["value"].get<double>(), 1.2);
    cell.daemon().signal(SIGTERM);
    EXPECT_EQ(cell.daemon().wait(10s), 0) << cell.daemon().log();
  }
}

}  // namespace
}  // namespace proxguard::test
