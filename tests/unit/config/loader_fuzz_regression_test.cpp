// Regression tests for the loader findings of the fuzzers (tests/fuzz, docs/reliability.md):
// every malformed file must give a ConfigError naming the file and key, never another exception.
#include <filesystem>
#include <fstream>
#include <string>

#include <gtest/gtest.h>

#include "proxguard/config/config.hpp"
#include "proxguard/core/error.hpp"
#include "proxguard/model/robot.hpp"
#include "proxguard/sim/scenario.hpp"
#include "support/test_support.hpp"

namespace proxguard {
namespace {

std::filesystem::path write(const test::TempDir& dir, const std::string& name, const std::string& text) {
  const auto p = dir.path() / name;
  std::ofstream(p) << text;
  return p;
}

// Expects load to throw ConfigError whose message contains `needle`.
template <class F>
void expect_config_error(F&& load, const std::string& needle) {
  try {
    load();
    ADD_FAILURE() << "no error; expected one mentioning " << needle;
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
  }
}

// scenario_load_fuzz crash-b2a2d650...: `robot:` given a list escaped load_scenario as
// YAML::TypedBadConversion<std::string> (std::terminate in proxguardd / proxguard-pxi-sim).
TEST(LoaderFuzzRegression, ScenarioRobotAsListIsAConfigError) {
  test::TempDir dir;
  const auto f = write(dir, "s.yaml", "description: x\nrobot: \n      - {t: 0.0, xyz: [0.3, 0.3, 0.3]}\n");
  expect_config_error([&] { (void)load_scenario(f); },
                      "s.yaml:3:7: robot: must be a non-empty string (got a list of 1)");
}

TEST(LoaderFuzzRegression, ScenarioNonScalarNamesShapesKeysAreConfigErrors) {
  test::TempDir dir;
  const std::string path = "    path:\n      - {t: 0.0, xyz: [0.3, 0.3, 0.3]}\n";
  const auto shape = write(dir, "shape.yaml",
                           "duration_s: 1.0\nobstacles:\n  - shape: [sphere]\n    radius_m: 0.1\n" + path);
  expect_config_error(
      [&] { (void)load_scenario(shape); },
      "shape.yaml:3:12: obstacles[0].shape: must be one of: sphere, box, capsule (got a list of 1)");
  const auto name =
      write(dir, "name.yaml",
            "duration_s: 1.0\nobstacles:\n  - name: {a: 1}\n    shape: sphere\n    radius_m: 0.1\n" + path);
  expect_config_error([&] { (void)load_scenario(name); },
                      "name.yaml:3:11: obstacles[0].name: must be a string (got a map)");
  const auto key = write(dir, "key.yaml", "? [a, b]\n: 1\nduration_s: 1.0\n");
  expect_config_error([&] { (void)load_scenario(key); },
                      "key.yaml:1:3: (top level): keys must be strings (got a list of 2)");
  const auto ov = write(dir, "ov.yaml", "duration_s: 1.0\noverrides:\n  ? [a]\n  : 1\n");
  expect_config_error([&] { (void)load_scenario(ov); },
                      "ov.yaml:3:5: overrides: keys must be strings (got a list of 1)");
}

// The same pattern in the robot loader: a non-scalar mapping key.
TEST(LoaderFuzzRegression, RobotNonScalarKeyIsAConfigError) {
  test::TempDir dir;
  const auto f = write(dir, "r.yaml", "? [a, b]\n: 1\n");
  expect_config_error([&] { (void)load_robot(f); },
                      "r.yaml:1:3: (top level): keys must be strings (got a list of 2)");
}

// config_load_fuzz crash-572efe8c... (a UBSan-only long run, after ~284,000
// executions): `robot: {description: /}` loads as a config; load_robot(config) then gave the
// directory to YAML::LoadFile, whose first read threw std::ios_base::failure ("Is a directory")
// past yaml-cpp: std::terminate in proxguardd / `proxguard config check`.
TEST(LoaderFuzzRegression, RobotDescriptionIsADirectoryIsAConfigError) {
  test::TempDir dir;
  const auto f = write(dir, "proxguard.yaml", "robot:\n  description: /\n");
  const Config config = load_config(f);
  EXPECT_EQ(config.robot.description, std::filesystem::path("/"));
  expect_config_error([&] { (void)load_robot(config); },
                      "/: cannot read robot description (not a regular file)");
}

// The same for every YAML loader given a directory, and for a path the kernel rejects
// (ENAMETOOLONG: std::filesystem::is_regular_file(path) without an error_code throws
// filesystem_error on it, which load_config used).
TEST(LoaderFuzzRegression, LoadersGivenADirectoryOrAnOverlongPathThrowConfigError) {
  test::TempDir dir;
  expect_config_error([&] { (void)load_robot(dir.path()); }, "cannot read robot description");
  expect_config_error([&] { (void)load_scenario(dir.path()); }, "cannot read scenario file");
  expect_config_error([&] { (void)load_config(dir.path()); }, "cannot read config file");
  const std::filesystem::path overlong = dir.path() / std::string(5000, 'a');
  expect_config_error([&] { (void)load_robot(overlong); }, "cannot read robot description");
  expect_config_error([&] { (void)load_scenario(overlong); }, "cannot read scenario file");
  expect_config_error([&] { (void)load_config(overlong); }, "cannot read config file");
}

}  // namespace
}  // namespace proxguard
