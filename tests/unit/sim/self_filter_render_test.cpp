// The self-filter on rendered frames: the simulator renders the arm alone (its capsules, no
// obstacle) in seeded configurations far from home; with the body capsules the classification
// finds no obstacle point of the arm's own body, without them it finds some (so the test can
// fail); with the Monte Carlo study's depth noise the few points past the padding fall to the
// speckle rejection. SS-Arm I and the KUKA iiwa 14, the default sensor pose, 640x480
// decimated as the daemon classifies.
#include <gtest/gtest.h>

#include <algorithm>
#include <random>
#include <string>
#include <vector>

#include "proxguard/config/config.hpp"
#include "proxguard/core/error.hpp"
#include "proxguard/model/robot.hpp"
#include "proxguard/perception/classify.hpp"
#include "proxguard/sim/render.hpp"
#include "support/test_support.hpp"

namespace proxguard {
namespace {

struct Totals {
  int frames = 0;
  long with_body = 0;     ///< obstacle points with the self-filter, all frames
  long without_body = 0;  ///< the same without it
  int frames_with_self_obstacles = 0;
};

Totals run_robot(const std::string& robot_file, std::uint32_t seed, int trials, double noise_sigma_m = 0.0) {
  const Config config = load_config(test::source_dir() / "config/proxguard.yaml");
  const RobotModel robot = load_robot(test::source_dir() / "config/robots" / robot_file);
  const int w = config.sensor().width, h = config.sensor().height;
  const bool decimate = config.perception.decimate;
  RenderOptions ro;
  ro.noise_sigma_m = noise_sigma_m;  // constant Gaussian z noise, as the Monte Carlo study draws it
  ro.seed = seed;
  DepthRenderer renderer(config.sensor().camera, w, h, ro);
  const Camera camera(config.sensor().camera, w, h, decimate);
  Classifier cl(camera, w, h, decimate, DepthFormat::kKinect11, DepthGate::from(config.perception),
                robot.num_cylinders);
  ForceTable table;
  const double sr = config.perception.sensing_range_m;
  table.build(SigmoidForceLaw{1.0, sr, 6.0}, sr);
  const ClassifyParams params = ClassifyParams::from(config.perception);
  EXPECT_EQ(params.self_padding_m, 0.03);  // the documented default
  const Iso3 base_from_sensor = config.sensor().pose.isometry();
  const Iso3 sensor_from_base = base_from_sensor.inverse();
  std::vector<std::uint16_t> raw(static_cast<std::size_t>(w) * static_cast<std::size_t>(h));
  std::vector<CylinderPose> cylinders(static_cast<std::size_t>(robot.num_cylinders));
  std::array<BodyCapsulePose, kMaxBodyCapsules> bodies;
  Scene scene;
  LinkFrames frames;
  std::mt19937 rng(seed);
  Totals t;
  for (int trial = 0; trial < trials; ++trial) {
    // Far from home: joints uniform over the inner 90% of their ranges (the escapes of the
    // Monte Carlo study drive joints up to 3 rad from home, where it stayed in cap mode).
    JointVec q = robot.home;
    for (int j = 0; j < robot.num_joints; ++j) {
      const JointLimits& l = robot.limits[static_cast<std::size_t>(j)];
      const double mid = 0.5 * (l.position_min_rad + l.position_max_rad);
      const double half = 0.45 * (l.position_max_rad - l.position_min_rad);
      std::uniform_real_distribution<double> u(mid - half, mid + half);
      q[j] = u(rng);
    }
    forward_kinematics(robot, q, frames);
    scene.clear();
    EXPECT_TRUE(add_robot(scene, robot, frames));
    renderer.render(scene, base_from_sensor, raw.data());
    for (int c = 0; c < robot.num_cylinders; ++c) {
      const auto& spec = robot.cylinders[static_cast<std::size_t>(c)];
      cylinders[static_cast<std::size_t>(c)] = CylinderPose{
          cylinder_frame(robot, frames, c).inverse() * base_from_sensor, spec.radius_m, spec.length_m};
    }
    const int nb = pose_body_capsules(robot, frames, sensor_from_base, bodies);
    EXPECT_EQ(nb, robot.num_capsules);
    const std::span<const BodyCapsulePose> body_span(bodies.data(), static_cast<std::size_t>(nb));
    ProximitySummary with, without, reference;
    EXPECT_EQ(cl.classify(raw, base_from_sensor, cylinders, body_span, table, params, with,
                          ClassifyImpl::kSimd, PixelOutputs::kSummaryOnly),
              ClassifyStatus::kOk);
    EXPECT_EQ(cl.classify(raw, base_from_sensor, cylinders, body_span, table, params, reference,
                          ClassifyImpl::kScalar),
              ClassifyStatus::kOk);
    EXPECT_EQ(cl.classify(raw, base_from_sensor, cylinders, {}, table, params, without, ClassifyImpl::kSimd,
                          PixelOutputs::kSummaryOnly),
              ClassifyStatus::kOk);
    const std::string what = robot_file + " trial " + std::to_string(trial);
    EXPECT_GT(with.manipulator_points, 500) << what << ": the arm should be in view";
    if (noise_sigma_m == 0.0) {
      EXPECT_EQ(with.obstacle_points, 0) << what;
      EXPECT_EQ(reference.obstacle_points, 0) << what;
    }
    EXPECT_EQ(reference.obstacle_points, with.obstacle_points) << what;
    EXPECT_EQ(reference.manipulator_points, with.manipulator_points) << what;
    // Every valid pixel is the arm: manipulator with the self-filter; with noise, no cylinder
    // reports an obstacle after speckle rejection.
    if (noise_sigma_m == 0.0) {
      EXPECT_EQ(with.ignored_points, 0) << what;
    }
    for (int c = 0; c < robot.num_cylinders; ++c)
      EXPECT_EQ(with.cylinders[static_cast<std::size_t>(c)].obstacle_points, 0) << what << " cylinder " << c;
    ++t.frames;
    t.with_body += with.obstacle_points;
    t.without_body += without.obstacle_points;
    t.frames_with_self_obstacles += without.obstacle_points > 0;
  }
  return t;
}

TEST(SelfFilterConfig, KeysHaveTheirDefaultsAndRanges) {
  const auto file = test::source_dir() / "config/proxguard.yaml";
  const Config c = load_config(file);
  EXPECT_TRUE(c.perception.self_filter);
  EXPECT_EQ(c.perception.self_padding_m, 0.03);
  EXPECT_EQ(ClassifyParams::from(c.perception).self_padding_m, 0.03);
  EXPECT_EQ(load_config(file, {parse_override("perception.self_padding_m=0.2")}).perception.self_padding_m,
            0.2);
  EXPECT_FALSE(load_config(file, {parse_override("perception.self_filter=false")}).perception.self_filter);
  EXPECT_THROW((void)load_config(file, {parse_override("perception.self_padding_m=0.25")}), ConfigError);
  EXPECT_THROW((void)load_config(file, {parse_override("perception.self_padding_m=-0.01")}), ConfigError);
}

TEST(SelfFilterRendered, SsArmFarFromHomeHasNoSelfObstacles) {
  const Totals t = run_robot("ss-arm-1.yaml", 1, 24);
  EXPECT_EQ(t.with_body, 0);
  std::printf("ss-arm-1: %d frames, obstacle points without the self-filter %ld (%d frames), with 0\n",
              t.frames, t.without_body, t.frames_with_self_obstacles);
  EXPECT_GT(t.frames_with_self_obstacles, t.frames / 4);  // without the body test the arm repels itself
}

TEST(SelfFilterRendered, NoisyFramesHaveNoSelfObstacleAfterSpeckleRejection) {
  // Depth noise of the study's median (0.005 m, 3 sigma half the padding) and its largest
  // (0.01 m, 3 sigma = the padding): points past the padded surface are rare and fewer than
  // perception.min_obstacle_points per cylinder.
  for (const double sigma : {0.005, 0.01}) {
    for (const char* robot : {"ss-arm-1.yaml", "iiwa14.yaml"}) {
      const Totals t = run_robot(robot, 3, 12, sigma);
      std::printf("%s, noise %.3f m: obstacle points with the self-filter %ld, without %ld (%d frames)\n",
                  robot, sigma, t.with_body, t.without_body, t.frames);
      EXPECT_LT(t.with_body * 20, t.without_body) << robot << " noise " << sigma;
    }
  }
}

TEST(SelfFilterRendered, Iiwa14FarFromHomeHasNoSelfObstacles) {
  const Totals t = run_robot("iiwa14.yaml", 2, 24);
  EXPECT_EQ(t.with_body, 0);
  std::printf("iiwa14: %d frames, obstacle points without the self-filter %ld (%d frames), with 0\n",
              t.frames, t.without_body, t.frames_with_self_obstacles);
  EXPECT_GT(t.frames_with_self_obstacles, t.frames / 4);
}

}  // namespace
}  // namespace proxguard
