// proxguard kin (--robot FILE | --config FILE) --joints q1,...,qn [--json] [--set KEY=VALUE ...]
// Forward kinematics, the flange Jacobian and (with --config) the cylinder frames of Section 2.2.
#include <cstdio>
#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "cli.hpp"
#include "commands.hpp"
#include "proxguard/config/config.hpp"
#include "proxguard/core/error.hpp"
#include "proxguard/model/robot.hpp"
#include "tool_support.hpp"

namespace proxguard::tool {

namespace {

nlohmann::json matrix_json(const Iso3& t) {
  nlohmann::json rows = nlohmann::json::array();
  for (int r = 0; r < 4; ++r) {
    nlohmann::json row = nlohmann::json::array();
    for (int c = 0; c < 4; ++c) row.push_back(t.matrix()(r, c));
    rows.push_back(row);
  }
  return rows;
}

void print_matrix(const char* title, const Iso3& t) {
  std::printf("%s\n", title);
  for (int r = 0; r < 4; ++r)
    std::printf("  % .6f % .6f % .6f % .6f\n", t.matrix()(r, 0), t.matrix()(r, 1), t.matrix()(r, 2),
                t.matrix()(r, 3));
}

struct KinOptions {
  std::string robot_file, config_file, joints_text;
  bool json = false;
  std::vector<Override> overrides;
};

int run_kin(const KinOptions& o) {
  const std::string& robot_file = o.robot_file;
  const std::string& config_file = o.config_file;
  const std::string& joints_text = o.joints_text;
  if (robot_file.empty() == config_file.empty()) {
    throw cli::UsageError("give exactly one of --robot FILE and --config FILE");
  }
  if (!o.overrides.empty() && config_file.empty()) throw cli::UsageError("--set needs --config");

  RobotModel model;
  try {
    model = config_file.empty() ? load_robot(std::filesystem::path(robot_file))
                                : load_robot(load_config(config_file, o.overrides));
  } catch (const ConfigError& e) {
    std::fprintf(stderr, "proxguard kin: %s\n", e.what());
    return 1;
  }
  std::vector<double> qv;
  try {
    qv = parse_number_list("--joints", joints_text);
  } catch (const InputError& e) {
    std::fprintf(stderr, "proxguard kin: %s\n", e.what());
    return 1;
  }
  if (static_cast<int>(qv.size()) != model.num_joints) {
    std::fprintf(stderr, "proxguard kin: --joints %s: has %zu values, robot %s has %d joints\n",
                 joints_text.c_str(), qv.size(), model.name.c_str(), model.num_joints);
    return 1;
  }
  JointVec q(model.num_joints);
  for (int j = 0; j < model.num_joints; ++j) q(j) = qv[static_cast<std::size_t>(j)];

  LinkFrames frames;
  forward_kinematics(model, q, frames);
  Jacobian6 jac;
  flange_jacobian(model, frames, jac);

  if (o.json) {
    nlohmann::json out;
    out["robot"] = model.name;
    out["frames"] = nlohmann::json::array();
    for (int i = 1; i <= model.num_joints; ++i)
      out["frames"].push_back(matrix_json(frames.frames[static_cast<std::size_t>(i)]));
    out["flange"] = matrix_json(frames.flange);
    out["tool"] = matrix_json(frames.tool);
    nlohmann::json jrows = nlohmann::json::array();
    for (int r = 0; r < 6; ++r) {
      nlohmann::json row = nlohmann::json::array();
      for (int c = 0; c < model.num_joints; ++c) row.push_back(jac(r, c));
      jrows.push_back(row);
    }
    out["jacobian"] = jrows;
    out["cylinders"] = nlohmann::json::array();
    if (!config_file.empty()) {
      for (int k = 0; k < model.num_cylinders; ++k) {
        const CylinderSpec& c = model.cylinders[static_cast<std::size_t>(k)];
        out["cylinders"].push_back({{"name", c.name},
                                    {"frame", matrix_json(cylinder_frame(model, frames, k))},
                                    {"radius_m", c.radius_m},
                                    {"length_m", c.length_m}});
      }
    }
    std::cout << out.dump() << "\n";
    return 0;
  }
  std::printf("robot %s (%d joints)\n", model.name.c_str(), model.num_joints);
  for (int i = 1; i <= model.num_joints; ++i) {
    const std::string title =
        "link " + std::to_string(i) + " (" + model.joint_names[static_cast<std::size_t>(i - 1)] + ")";
    print_matrix(title.c_str(), frames.frames[static_cast<std::size_t>(i)]);
  }
  print_matrix("flange", frames.flange);
  print_matrix("tool", frames.tool);
  std::printf("jacobian at the flange origin (rows vx vy vz wx wy wz)\n");
  for (int r = 0; r < 6; ++r) {
    std::printf(" ");
    for (int c = 0; c < model.num_joints; ++c) std::printf(" % .6f", jac(r, c));
    std::printf("\n");
  }
  if (!config_file.empty()) {
    for (int k = 0; k < model.num_cylinders; ++k) {
      const CylinderSpec& c = model.cylinders[static_cast<std::size_t>(k)];
      const std::string title = "cylinder " + c.name + " radius " + std::to_string(c.radius_m) +
                                " m, length " + std::to_string(c.length_m) + " m";
      print_matrix(title.c_str(), cylinder_frame(model, frames, k));
    }
  }
  return 0;
}

}  // namespace

Command add_kin_command(CLI::App& parent) {
  auto o = std::make_shared<KinOptions>();
  CLI::App* app = parent.add_subcommand("kin", "forward kinematics, flange Jacobian, cylinder frames");
  app->add_option("--robot", o->robot_file, "robot description (YAML); or --config")->type_name("FILE");
  cli::add_config(*app, o->config_file, "configuration whose robot to use (also gives the cylinders)");
  app->add_option("--joints", o->joints_text, "joint angles in rad, comma-separated (one per joint)")
      ->type_name("q1,...,qn")
      ->required();
  cli::add_json(*app, o->json);
  cli::add_set(*app, o->overrides);
  app->footer(
      "frames: one row-major 4x4 per joint (frame of the link it moves, base frame); flange;\n"
      "jacobian: 6 x n at the flange origin (rows vx vy vz wx wy wz); with --config also the\n"
      "cylinders {name, frame, radius_m, length_m} (length before Kshp).");
  return {app, [o] { return run_kin(*o); }};
}

}  // namespace proxguard::tool
