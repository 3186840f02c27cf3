// proxguard classify --config FILE --depth FILE --joints q1,...,qn [--format auto|kinect11|mm|tum]
//   [--impl scalar|simd] [--out-png FILE] [--out-ply FILE] [--json] [--set KEY=VALUE ...]
// One depth frame through the perception pass (Section 2): decode, classify against the
// cylinders posed by the forward kinematics at --joints, the proximity summary (eq. 1).
#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <iostream>
#include <limits>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "cli.hpp"
#include "commands.hpp"
#include "label_image.hpp"
#include "proxguard/config/config.hpp"
#include "proxguard/core/error.hpp"
#include "proxguard/model/robot.hpp"
#include "proxguard/perception/camera.hpp"
#include "proxguard/perception/classify.hpp"
#include "proxguard/perception/depth_io.hpp"
#include "proxguard/perception/force_law.hpp"
#include "tool_support.hpp"

namespace proxguard::tool {

namespace {

const char* status_text(ClassifyStatus s) {
  switch (s) {
    case ClassifyStatus::kOk:
      return "ok";
    case ClassifyStatus::kBadFrameSize:
      return "frame size does not match the sensor";
    case ClassifyStatus::kBadCylinderCount:
      return "cylinder count does not match the robot";
    case ClassifyStatus::kBadPose:
      return "a cylinder, body or sensor pose is not finite";
    case ClassifyStatus::kBadBodyCount:
      return "too many body capsules";
  }
  return "unknown status";
}

struct ClassifyOptions {
  std::string config_file, depth_file, joints_text, png_file, ply_file, png_title;
  DepthFileFormat format = DepthFileFormat::kAuto;
  ClassifyImpl impl = ClassifyImpl::kSimd;
  bool json = false;
  std::vector<Override> overrides;
};

int run_classify(const ClassifyOptions& o) {
  const std::string& config_file = o.config_file;
  const std::string& depth_file = o.depth_file;
  const std::string& joints_text = o.joints_text;
  const std::string& png_file = o.png_file;
  const std::string& ply_file = o.ply_file;
  const ClassifyImpl impl = o.impl;
  const Config cfg = load_config(config_file, o.overrides);
  const RobotModel robot = load_robot(cfg.robot.description);
  const std::vector<double> q_list = parse_number_list("--joints", joints_text);
  if (static_cast<int>(q_list.size()) != robot.num_joints) {
    throw InputError("--joints " + joints_text + ": " + std::to_string(q_list.size()) + " values, robot " +
                     robot.name + " has " + std::to_string(robot.num_joints) + " joints");
  }
  JointVec q(robot.num_joints);
  for (int j = 0; j < robot.num_joints; ++j) q[j] = q_list[static_cast<std::size_t>(j)];
  const Iso3 base_from_sensor = cfg.sensor().pose.isometry();
  if (!base_from_sensor.matrix().allFinite()) {
    throw InputError(config_file + ": sensor.pose: not finite");
  }

  const DepthImage img = read_depth_file(depth_file, o.format);
  if (img.width != cfg.sensor().width || img.height != cfg.sensor().height) {
    throw InputError(depth_file + ": image is " + std::to_string(img.width) + "x" +
                     std::to_string(img.height) + " but sensor.width x sensor.height is " +
                     std::to_string(cfg.sensor().width) + "x" + std::to_string(cfg.sensor().height));
  }

  LinkFrames frames;
  forward_kinematics(robot, q, frames);
  std::vector<CylinderPose> cylinders(static_cast<std::size_t>(robot.num_cylinders));
  for (int k = 0; k < robot.num_cylinders; ++k) {
    const Iso3 base_from_cyl = cylinder_frame(robot, frames, k);
    if (!base_from_cyl.matrix().allFinite()) {
      throw InputError("--joints " + joints_text + ": cylinder " +
                       robot.cylinders[static_cast<std::size_t>(k)].name + " pose is not finite");
    }
    cylinders[static_cast<std::size_t>(k)] = CylinderPose{
        base_from_cyl.inverse() * base_from_sensor, robot.cylinders[static_cast<std::size_t>(k)].radius_m,
        robot.cylinders[static_cast<std::size_t>(k)].length_m};
  }

  // The self-filter's body capsules (perception.self_filter).
  std::array<BodyCapsulePose, kMaxBodyCapsules> bodies;
  const int num_bodies =
      cfg.perception.self_filter ? pose_body_capsules(robot, frames, base_from_sensor.inverse(), bodies) : 0;

  const bool decimate = cfg.perception.decimate;
  const Camera camera(cfg.sensor().camera, img.width, img.height, decimate);
  Classifier classifier(camera, img.width, img.height, decimate, img.format, DepthGate::from(cfg.perception),
                        robot.num_cylinders);
  // Eq. 1: the default bounded sigmoid over the sensing range (the control issue owns the law).
  ForceTable table;
  table.build(SigmoidForceLaw{1.0, cfg.perception.sensing_range_m, 6.0}, cfg.perception.sensing_range_m);
  ProximitySummary summary;
  const auto t0 = std::chrono::steady_clock::now();
  const ClassifyStatus st = classifier.classify(
      img.samples, base_from_sensor, cylinders,
      std::span<const BodyCapsulePose>(bodies.data(), static_cast<std::size_t>(num_bodies)), table,
      ClassifyParams::from(cfg.perception), summary, impl);
  const auto t1 = std::chrono::steady_clock::now();
  if (st != ClassifyStatus::kOk) throw InputError(depth_file + ": " + status_text(st));
  const double elapsed_us = std::chrono::duration<double, std::micro>(t1 - t0).count();

  if (!png_file.empty()) {
    std::vector<std::uint8_t> rgb(3 * classifier.pixels());
    colour_labels(classifier.labels(), classifier.deciding_cylinder(), rgb);
    // Figure 7 scaled x2, the cylinder outlines and sensing bands drawn over it, a legend.
    std::vector<CylinderOutline> outlines;
    const Iso3 sensor_from_base = base_from_sensor.inverse();
    for (int k = 0; k < robot.num_cylinders; ++k) {
      const auto& spec = robot.cylinders[static_cast<std::size_t>(k)];
      outlines.push_back({spec.name, sensor_from_base * cylinder_frame(robot, frames, k), spec.radius_m,
                          spec.length_m, cfg.perception.sensing_range_m,
                          cfg.perception.kshp * spec.length_m});
    }
    double min_d = std::numeric_limits<double>::infinity();
    for (int k = 0; k < robot.num_cylinders; ++k)
      min_d = std::min(min_d, summary.cylinders[static_cast<std::size_t>(k)].min_distance_m);
    std::string title = o.png_title;
    if (title.empty()) {
      char buf[64];
      std::snprintf(buf, sizeof buf, "min distance %s", std::isfinite(min_d) ? "" : "none");
      title = buf;
      if (std::isfinite(min_d)) {
        std::snprintf(buf, sizeof buf, "%.3f m", min_d);
        title += buf;
      }
    }
    const RgbCanvas img_out = annotated_label_image(rgb, camera, outlines, title);
    write_png_rgb8(png_file, img_out.width, img_out.height, img_out.rgb);
  }
  if (!ply_file.empty()) {
    std::vector<float> xyz(3 * classifier.pixels());
    classifier.base_points(base_from_sensor, xyz);
    write_classification_ply(ply_file, classifier.width(), classifier.height(), xyz, classifier.labels(),
                             classifier.deciding_cylinder());
  }

  if (o.json) {
    nlohmann::json out;
    out["width"] = classifier.width();
    out["height"] = classifier.height();
    out["valid"] = summary.valid_points;
    out["counts"] = {{"ignored", summary.ignored_points},
                     {"manipulator", summary.manipulator_points},
                     {"obstacle", summary.obstacle_points},
                     {"invalid", summary.invalid_points}};
    nlohmann::json cyl = nlohmann::json::array();
    for (int k = 0; k < robot.num_cylinders; ++k) {
      const CylinderProximity& p = summary.cylinders[static_cast<std::size_t>(k)];
      nlohmann::json c = {{"name", robot.cylinders[static_cast<std::size_t>(k)].name},
                          {"manipulator", p.manipulator_points},
                          {"obstacle", p.obstacle_points},
                          {"hidden", p.hidden_points},
                          {"force", {p.force.x(), p.force.y(), p.force.z()}}};
      // JSON has no infinity: null when the cylinder sees no obstacle.
      c["min_distance_m"] =
          std::isfinite(p.min_distance_m) ? nlohmann::json(p.min_distance_m) : nlohmann::json(nullptr);
      cyl.push_back(c);
    }
    out["cylinders"] = cyl;
    out["elapsed_us"] = elapsed_us;
    std::cout << out.dump() << "\n";
  } else {
    std::printf("%dx%d valid %d: ignored %d manipulator %d obstacle %d invalid %d (%.1f us, %s)\n",
                classifier.width(), classifier.height(), summary.valid_points, summary.ignored_points,
                summary.manipulator_points, summary.obstacle_points, summary.invalid_points, elapsed_us,
                impl == ClassifyImpl::kSimd ? classifier.simd_target() : "scalar");
    for (int k = 0; k < robot.num_cylinders; ++k) {
      const CylinderProximity& p = summary.cylinders[static_cast<std::size_t>(k)];
      std::printf("  %-12s manipulator %6d obstacle %6d (hidden %d) min %.3f m force (%.4g, %.4g, %.4g)\n",
                  robot.cylinders[static_cast<std::size_t>(k)].name.c_str(), p.manipulator_points,
                  p.obstacle_points, p.hidden_points, p.min_distance_m, p.force.x(), p.force.y(),
                  p.force.z());
    }
  }
  return 0;
}

}  // namespace

Command add_classify_command(CLI::App& parent) {
  auto o = std::make_shared<ClassifyOptions>();
  CLI::App* app =
      parent.add_subcommand("classify", "label one depth frame (Figure 7 colours, proximity summary)");
  cli::add_config(*app, o->config_file)->required();
  app->add_option("--depth", o->depth_file, "depth frame (PGM or PNG)")->type_name("FILE")->required();
  app->add_option("--joints", o->joints_text, "joint angles in rad, comma-separated")
      ->type_name("q1,...,qn")
      ->required();
  add_depth_format(*app, o->format);
  app->add_option_function<std::string>(
         "--impl",
         [o](const std::string& v) { o->impl = v == "scalar" ? ClassifyImpl::kScalar : ClassifyImpl::kSimd; },
         "classification kernel (default simd)")
      ->check(cli::one_of({"scalar", "simd"}));
  app->add_option("--out-png", o->png_file,
                  "write the labels as a PNG (Figure 7 colours, x2, cylinder outlines, legend)")
      ->type_name("FILE");
  app->add_option("--png-title", o->png_title,
                  "first legend line of --out-png (default: the minimum distance)")
      ->type_name("TEXT");
  app->add_option("--out-ply", o->ply_file, "write the labelled points as a PLY")->type_name("FILE");
  cli::add_json(*app, o->json);
  cli::add_set(*app, o->overrides);
  return {app, [o] { return run_classify(*o); }};
}

}  // namespace proxguard::tool
