// Benchmark cases of the classification hot path: decode + classify +
// force sums of one Kinect 11-bit frame, two cylinders, on a synthetic cell rendered
// analytically here (floor, back wall, a two-cylinder arm, a person-sized sphere and a box
// next to it), about 20% obstacle pixels at 640x480 (see docs/performance.md).
#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "bench.hpp"
#include "proxguard/config/config.hpp"
#include "proxguard/model/robot.hpp"
#include "proxguard/perception/camera.hpp"
#include "proxguard/perception/classify.hpp"
#include "proxguard/perception/depth.hpp"
#include "proxguard/perception/force_law.hpp"
#include "proxguard/perception/fusion.hpp"
#include "proxguard/sim/render.hpp"
#include "proxguard/sim/scenario.hpp"

#ifndef PROXGUARD_SOURCE_CONFIG_DIR
#define PROXGUARD_SOURCE_CONFIG_DIR "config"
#endif

namespace proxguard::tool {

namespace {

struct Ray {
  Vec3 o, d;
};

/// Smallest t > 0 where the ray hits a solid finite cylinder (axis z of `pose`, 0..len), or nullopt.
std::optional<double> hit_cylinder(const Ray& ray_s, const Iso3& cyl_from_sensor, double r, double len) {
  const Vec3 o = cyl_from_sensor * ray_s.o;
  const Vec3 d = cyl_from_sensor.linear() * ray_s.d;
  const double a = d.x() * d.x() + d.y() * d.y();
  const double b = 2.0 * (o.x() * d.x() + o.y() * d.y());
  const double c = o.x() * o.x() + o.y() * o.y() - r * r;
  const double disc = b * b - 4.0 * a * c;
  if (a < 1e-12 || disc < 0.0) return std::nullopt;
  const double t = (-b - std::sqrt(disc)) / (2.0 * a);
  const double z = o.z() + t * d.z();
  if (t > 0.0 && z >= 0.0 && z <= len) return t;
  return std::nullopt;
}

std::optional<double> hit_sphere(const Ray& ray, const Vec3& centre, double r) {
  const Vec3 oc = ray.o - centre;
  const double a = ray.d.squaredNorm();
  const double b = 2.0 * oc.dot(ray.d);
  const double c = oc.squaredNorm() - r * r;
  const double disc = b * b - 4.0 * a * c;
  if (disc < 0.0) return std::nullopt;
  const double t = (-b - std::sqrt(disc)) / (2.0 * a);
  return t > 0.0 ? std::optional<double>(t) : std::nullopt;
}

std::optional<double> hit_box(const Ray& ray, const Vec3& lo, const Vec3& hi) {
  double t0 = 0.0, t1 = std::numeric_limits<double>::infinity();
  for (int i = 0; i < 3; ++i) {
    const double inv = 1.0 / ray.d[i];
    double a = (lo[i] - ray.o[i]) * inv, b = (hi[i] - ray.o[i]) * inv;
    if (a > b) std::swap(a, b);
    t0 = std::max(t0, a);
    t1 = std::min(t1, b);
  }
  return t0 < t1 && t0 > 0.0 ? std::optional<double>(t0) : std::nullopt;
}

Iso3 cylinder_from_sensor(const Vec3& origin, const Vec3& axis) {
  Iso3 sensor_from_cyl = Iso3::Identity();
  sensor_from_cyl.linear() =
      Eigen::Quaterniond::FromTwoVectors(Vec3::UnitZ(), axis.normalized()).toRotationMatrix();
  sensor_from_cyl.translation() = origin;
  return sensor_from_cyl.inverse();
}

/// The bench cell, all in the sensor frame (x right, y down, z forward).
struct Cell {
  std::array<CylinderPose, 2> cylinders;
  std::vector<BodyCapsulePose> bodies;  ///< the self-filter's body model of the true links
  std::vector<std::uint16_t> raw;       ///< 640x480 Kinect 11-bit
};

Cell make_cell() {
  Cell cell;
  // Approximating cylinders (Section 2.2): upper arm r = 0.15 rising from the floor, lower arm
  // r = 0.25 reaching to the right and slightly towards the sensor.
  const Vec3 o0(-0.3, 0.85, 1.45), a0(0.0, -1.0, 0.0);
  const Vec3 o1(-0.3, 0.30, 1.45), a1(1.0, 0.05, -0.25);
  cell.cylinders = {CylinderPose{cylinder_from_sensor(o0, a0), 0.15, 0.55},
                    CylinderPose{cylinder_from_sensor(o1, a1), 0.25, 0.8}};
  // Body model (self-filter), 6 capsules like a robot file's: the two true links rendered
  // below (capped cylinders r = 0.07 / 0.09 along the cylinder axes), a base housing below the
  // upper arm, an elbow housing, a wrist and a gripper beyond the lower arm's end.
  const auto capsule = [](const Vec3& a, const Vec3& b, double r) {
    const Vec3 axis = b - a;
    const double len = axis.norm();
    return BodyCapsulePose{cylinder_from_sensor(a, len > 0.0 ? axis : Vec3::UnitZ()), len, r};
  };
  const Vec3 end1 = o1 + 0.8 * a1.normalized();
  cell.bodies = {capsule(o0, o0 + 0.55 * a0, 0.07),
                 capsule(o1, end1, 0.09),
                 capsule(o0 + Vec3(0.0, 0.1, 0.0), o0 + Vec3(0.0, 0.1, 0.0), 0.1),
                 capsule(o1, o1, 0.1),
                 capsule(end1, end1 + 0.1 * a1.normalized(), 0.06),
                 capsule(end1 + 0.1 * a1.normalized(), end1 + 0.22 * a1.normalized(), 0.04)};
  const Camera cam(CameraConfig{}, 640, 480, false);
  cell.raw.resize(640 * 480);
  for (int r = 0; r < 480; ++r) {
    for (int c = 0; c < 640; ++c) {
      const std::size_t i = static_cast<std::size_t>(r) * 640 + static_cast<std::size_t>(c);
      const Ray ray{Vec3::Zero(),
                    Vec3(static_cast<double>(cam.ray_x()[i]), static_cast<double>(cam.ray_y()[i]), 1.0)};
      double t = 3.6;                                          // back wall
      if (ray.d.y() > 0.0) t = std::min(t, 0.85 / ray.d.y());  // floor 0.85 m below the sensor
      // The true links, thinner than the approximating cylinders.
      if (auto h = hit_cylinder(ray, cell.cylinders[0].cylinder_from_sensor, 0.07, 0.55)) t = std::min(t, *h);
      if (auto h = hit_cylinder(ray, cell.cylinders[1].cylinder_from_sensor, 0.09, 0.8)) t = std::min(t, *h);
      // A person's torso (sphere) next to the lower arm and a table-top box.
      if (auto h = hit_sphere(ray, Vec3(0.15, 0.02, 1.25), 0.34)) t = std::min(t, *h);
      if (auto h = hit_box(ray, Vec3(-0.85, 0.3, 1.2), Vec3(-0.5, 0.85, 1.9))) t = std::min(t, *h);
      // Depth along the optical axis = t (ray z = 1); Kinect quantisation (inverse tan fit).
      std::uint16_t v = static_cast<std::uint16_t>(std::lround((std::atan(t / 0.1236) - 1.1863) * 2842.5));
      if ((r * 131 + c * 71) % 53 == 0) v = kKinectNoReading;  // sparse missing pixels
      cell.raw[i] = v;
    }
  }
  return cell;
}

/// The paper-demo frame (config/proxguard.yaml + config/scenarios/paper-demo.yaml, as the
/// daemon's sim source renders it): SS-Arm I at the scenario's initial pose, its true link
/// capsules and the ball at t = 2.5 s (approaching the forearm), 640x480 Kinect 11-bit through the
/// project's DepthRenderer, no noise; the scene has no floor or walls, so most pixels have no
/// reading. Cylinders and parameters (Kshp, SR, gate) from the config.
struct DemoFrame {
  Config config;
  std::vector<CylinderPose> cylinders;
  std::vector<BodyCapsulePose> bodies;  ///< the robot file's capsules (self-filter)
  std::vector<std::uint16_t> raw;
  Iso3 base_from_sensor = Iso3::Identity();
};

/// `config_name` and `sensor` pick the configuration file (in config/) and which of its sensors
/// looks (the scenario's sensor_pose applies to the first).
DemoFrame make_demo_frame(double t_s, const std::string& config_name = "proxguard.yaml",
                          std::size_t sensor = 0) {
  DemoFrame f;
  const std::string dir = PROXGUARD_SOURCE_CONFIG_DIR;
  f.config = load_config(dir + "/" + config_name);
  const Scenario scenario = load_scenario(dir + "/scenarios/paper-demo.yaml");
  const RobotModel robot = scenario.robot.empty() ? load_robot(f.config) : load_robot(scenario.robot);
  JointVec q = robot.home;
  for (std::size_t i = 0; i < scenario.initial_joints.size(); ++i)
    q[static_cast<Eigen::Index>(i)] = scenario.initial_joints[i];
  LinkFrames frames;
  forward_kinematics(robot, q, frames);
  const SensorConfig& sc = f.config.sensors.at(sensor);
  f.base_from_sensor =
      sensor == 0 && scenario.sensor_pose ? scenario.sensor_pose->isometry() : sc.pose.isometry();
  Scene scene;
  add_robot(scene, robot, frames);
  add_obstacles(scenario, t_s, scene);
  DepthRenderer renderer(sc.camera, 640, 480);
  f.raw.resize(640 * 480);
  renderer.render(scene, f.base_from_sensor, f.raw.data());
  for (int c = 0; c < robot.num_cylinders; ++c) {
    const auto& spec = robot.cylinders[static_cast<std::size_t>(c)];
    f.cylinders.push_back(CylinderPose{cylinder_frame(robot, frames, c).inverse() * f.base_from_sensor,
                                       spec.radius_m, spec.length_m});
  }
  f.bodies.resize(static_cast<std::size_t>(robot.num_capsules));
  (void)pose_body_capsules(robot, frames, f.base_from_sensor.inverse(), f.bodies);
  return f;
}

constexpr double kDemoTime =
    2.5;  // the ball approaching the forearm (obstacle pixels; at 3 s it is inside the cylinder)

struct DemoBenchState {
  DemoFrame frame;
  Camera camera;
  Classifier classifier;
  ForceTable table;
  ProximitySummary summary;
  ClassifyImpl impl;
  PixelOutputs outputs;
  bool body;
  ClassifyParams params;
  DemoBenchState(ClassifyImpl i, const std::string& target, double t_s = kDemoTime,
                 PixelOutputs o = PixelOutputs::kStore, bool with_body = false, bool occlusion = false)
      : frame(make_demo_frame(t_s)),
        camera(frame.config.sensor().camera, 640, 480, false),
        classifier(camera, 640, 480, false, DepthFormat::kKinect11, DepthGate::from(frame.config.perception),
                   static_cast<int>(frame.cylinders.size())),
        impl(i),
        outputs(o),
        body(with_body) {
    const double sr = frame.config.perception.sensing_range_m;
    table.build(SigmoidForceLaw{1.0, sr, 6.0}, sr);
    (void)classifier.set_simd_target(target);
    // The cases name their occlusion rule; the configuration's default does not choose it.
    params = ClassifyParams::from(frame.config.perception);
    params.occlusion = occlusion ? Occlusion::kConservative : Occlusion::kIgnore;
  }
  void run() {
    (void)classifier.classify(
        frame.raw, frame.base_from_sensor, frame.cylinders,
        body ? std::span<const BodyCapsulePose>(frame.bodies) : std::span<const BodyCapsulePose>(), table,
        params, summary, impl, outputs);
  }
};

BenchCase demo_case(const char* name, ClassifyImpl impl, const std::string& target,
                    PixelOutputs outputs = PixelOutputs::kStore, bool body = false, bool occlusion = false) {
  return BenchCase{name,
                   640.0 * 480.0,
                   [impl, target, outputs, body, occlusion]() {
                     auto state =
                         std::make_shared<DemoBenchState>(impl, target, kDemoTime, outputs, body, occlusion);
                     return std::function<void()>([state]() { state->run(); });
                   },
                   {}};
}

/// Two sensors of config/proxguard-two-sensors.yaml (the front one is config/proxguard.yaml's)
/// on the paper-demo frame: both frames classified (summary only, body capsules) and fused, as a
/// two-sensor pipeline does per frame pair.
struct TwoSensorDemoBenchState {
  struct View {
    DemoFrame frame;
    Camera camera;
    Classifier classifier;
    ProximitySummary summary;
    explicit View(std::size_t sensor)
        : frame(make_demo_frame(kDemoTime, "proxguard-two-sensors.yaml", sensor)),
          camera(frame.config.sensors.at(sensor).camera, 640, 480, false),
          classifier(camera, 640, 480, false, DepthFormat::kKinect11,
                     DepthGate::from(frame.config.perception), static_cast<int>(frame.cylinders.size())) {}
  };
  std::array<View, 2> views{View(0), View(1)};
  ForceTable table;
  ClassifyParams params;
  std::array<ProximitySummary, 2> summaries;
  ProximitySummary fused;
  explicit TwoSensorDemoBenchState(const std::string& target) {
    const double sr = views[0].frame.config.perception.sensing_range_m;
    table.build(SigmoidForceLaw{1.0, sr, 6.0}, sr);
    params = ClassifyParams::from(views[0].frame.config.perception);
    for (auto& v : views) (void)v.classifier.set_simd_target(target);
  }
  void run() {
    for (std::size_t i = 0; i < views.size(); ++i) {
      View& v = views[i];
      (void)v.classifier.classify(v.frame.raw, v.frame.base_from_sensor, v.frame.cylinders, v.frame.bodies,
                                  table, params, summaries[i], ClassifyImpl::kSimd,
                                  PixelOutputs::kSummaryOnly);
    }
    fuse_proximity(summaries, fused);
  }
};

struct ClassifyBenchState {
  Cell cell;
  Camera camera;
  Classifier classifier;
  ForceTable table;
  ProximitySummary summary;
  ClassifyImpl impl;
  PixelOutputs outputs;
  bool body;
  ClassifyParams params;
  ClassifyBenchState(bool decimate, ClassifyImpl i, const std::string& target = "",
                     PixelOutputs o = PixelOutputs::kStore, bool with_body = false, bool occlusion = false)
      : cell(make_cell()),
        camera(CameraConfig{}, 640, 480, decimate),
        classifier(camera, 640, 480, decimate, DepthFormat::kKinect11, DepthGate{}, 2),
        impl(i),
        outputs(o),
        body(with_body) {
    table.build(SigmoidForceLaw{1.0, 0.45, 6.0}, 0.45);
    (void)classifier.set_simd_target(target);                    // checked by cmd_bench
    if (occlusion) params.occlusion = Occlusion::kConservative;  // occlusion_depth_m 0.3
  }
  void run() {
    (void)classifier.classify(
        cell.raw, Iso3::Identity(), cell.cylinders,
        body ? std::span<const BodyCapsulePose>(cell.bodies) : std::span<const BodyCapsulePose>(), table,
        params, summary, impl, outputs);
  }
};

BenchCase classify_case(const char* name, bool decimate, ClassifyImpl impl, const std::string& target,
                        PixelOutputs outputs = PixelOutputs::kStore, bool body = false,
                        bool occlusion = false) {
  // ns_per_pixel counts the 640x480 sensor pixels decoded in both cases.
  return BenchCase{name,
                   640.0 * 480.0,
                   [decimate, impl, target, outputs, body, occlusion]() {
                     auto state = std::make_shared<ClassifyBenchState>(decimate, impl, target, outputs, body,
                                                                       occlusion);
                     return std::function<void()>([state]() { state->run(); });
                   },
                   {}};
}

}  // namespace

std::vector<BenchCase> classify_bench_cases(const std::string& simd_target) {
  return {classify_case("classify-scalar-640", false, ClassifyImpl::kScalar, simd_target),
          classify_case("classify-simd-640", false, ClassifyImpl::kSimd, simd_target),
          classify_case("classify-scalar-320", true, ClassifyImpl::kScalar, simd_target),
          classify_case("classify-simd-320", true, ClassifyImpl::kSimd, simd_target),
          demo_case("classify-scalar-640-demo", ClassifyImpl::kScalar, simd_target),
          demo_case("classify-simd-640-demo", ClassifyImpl::kSimd, simd_target),
          // What the daemon runs per frame (PixelOutputs::kSummaryOnly: no per-pixel outputs).
          classify_case("classify-simd-640-summary", false, ClassifyImpl::kSimd, simd_target,
                        PixelOutputs::kSummaryOnly),
          classify_case("classify-simd-320-summary", true, ClassifyImpl::kSimd, simd_target,
                        PixelOutputs::kSummaryOnly),
          demo_case("classify-simd-640-demo-summary", ClassifyImpl::kSimd, simd_target,
                    PixelOutputs::kSummaryOnly),
          // The same with the self-filter's body capsules (perception.self_filter, the default).
          classify_case("classify-simd-640-summary-body", false, ClassifyImpl::kSimd, simd_target,
                        PixelOutputs::kSummaryOnly, true),
          classify_case("classify-simd-640-body", false, ClassifyImpl::kSimd, simd_target,
                        PixelOutputs::kStore, true),
          classify_case("classify-scalar-640-body", false, ClassifyImpl::kScalar, simd_target,
                        PixelOutputs::kStore, true),
          demo_case("classify-simd-640-demo-summary-body", ClassifyImpl::kSimd, simd_target,
                    PixelOutputs::kSummaryOnly, true),
          // The same with conservative occlusion (perception.occlusion: conservative, 0.3 m).
          classify_case("classify-simd-640-summary-body-occlusion", false, ClassifyImpl::kSimd, simd_target,
                        PixelOutputs::kSummaryOnly, true, true),
          classify_case("classify-scalar-640-body-occlusion", false, ClassifyImpl::kScalar, simd_target,
                        PixelOutputs::kStore, true, true),
          demo_case("classify-simd-640-demo-summary-body-occlusion", ClassifyImpl::kSimd, simd_target,
                    PixelOutputs::kSummaryOnly, true, true),
          // Two sensors (config/proxguard-two-sensors.yaml): both frames and the fusion; per
          // pixel of one frame, so it compares with classify-simd-640-demo-summary-body.
          BenchCase{"classify-simd-640-demo-summary-body-two-sensors",
                    640.0 * 480.0,
                    [simd_target]() {
                      auto state = std::make_shared<TwoSensorDemoBenchState>(simd_target);
                      return std::function<void()>([state]() { state->run(); });
                    },
                    {}}};
}

/// Label fractions of the bench cell (for docs/performance.md; `proxguard bench --describe`).
std::array<double, 4> classify_demo_fractions(double t_s) {
  DemoBenchState s(ClassifyImpl::kScalar, "", t_s);
  s.run();
  const double n = static_cast<double>(s.classifier.pixels());
  return {s.summary.ignored_points / n, s.summary.manipulator_points / n, s.summary.obstacle_points / n,
          s.summary.invalid_points / n};
}

std::array<double, 4> classify_bench_fractions(bool decimate) {
  ClassifyBenchState s(decimate, ClassifyImpl::kScalar);
  s.run();
  const double n = static_cast<double>(s.classifier.pixels());
  return {s.summary.ignored_points / n, s.summary.manipulator_points / n, s.summary.obstacle_points / n,
          s.summary.invalid_points / n};
}

}  // namespace proxguard::tool
