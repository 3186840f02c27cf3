// RuntimeParams (the live-tunable parameters the pipeline hands to its classify and control
// threads) defaults to the configuration's defaults and copies every run-time key of a Config.
#include <gtest/gtest.h>

#include <filesystem>

#include "pipeline/pipeline.hpp"
#include "proxguard/config/config.hpp"

using proxguard::Config;
using proxguard::default_config;
using proxguard::dump_config;
using proxguard::daemon::RuntimeParams;

namespace {

/// Every controller.* key of `control` equals that of `c` (compared through the schema's dump,
/// which lists every key).
bool same_control(const proxguard::ControlConfig& control, const Config& c) {
  Config with = c;
  with.control = control;
  return dump_config(with) == dump_config(c);
}

void expect_same_defaults(const RuntimeParams& p, const Config& c) {
  EXPECT_EQ(p.version, 0U);
  EXPECT_EQ(p.kshp, c.perception.kshp);
  EXPECT_EQ(p.sensing_range_m, c.perception.sensing_range_m);
  EXPECT_EQ(p.min_obstacle_points, c.perception.min_obstacle_points);
  EXPECT_EQ(p.min_obstacle_area_m2, c.perception.min_obstacle_area_m2);
  EXPECT_TRUE(same_control(p.control, c));
}

}  // namespace

TEST(PipelineRuntimeParams, DefaultsAreTheDefaultConfigs) {
  const RuntimeParams p;
  expect_same_defaults(p, Config{});
  // The schema's defaults (what the daemon runs without a config file) agree as well.
  expect_same_defaults(p, default_config(std::filesystem::temp_directory_path()));
  expect_same_defaults(RuntimeParams::from(Config{}), Config{});
}

TEST(PipelineRuntimeParams, FromCopiesEveryRuntimeKey) {
  Config c;
  c.perception.kshp = 1.7;
  c.perception.sensing_range_m = 0.61;
  c.perception.min_obstacle_points = 23;
  c.perception.min_obstacle_area_m2 = 0.004;
  c.control.repulsive_gain_m_per_n = 2.5;
  c.control.attraction_gain = 0.4;
  c.control.task_constraint = false;
  c.control.obstacle_memory_frames = 7;
  const RuntimeParams p = RuntimeParams::from(c, 42);
  EXPECT_EQ(p.version, 42U);
  EXPECT_EQ(p.kshp, 1.7);
  EXPECT_EQ(p.sensing_range_m, 0.61);
  EXPECT_EQ(p.min_obstacle_points, 23);
  EXPECT_EQ(p.min_obstacle_area_m2, 0.004);
  EXPECT_TRUE(same_control(p.control, c));
  EXPECT_FALSE(same_control(p.control, Config{}));
}
