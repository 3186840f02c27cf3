// proxguard kin (--robot FILE | --config FILE) --joints q1,...,qn [--json] [--set KEY=VALUE ...]
// Forward kinematics, the flange Jacobian and (with --config) the cylinder frames of Section 2.2.
#include <cstdio>
#include <iostream>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "cli.hpp"
#include "commands.hpp"
#include "proxguard/config/config.hpp"
#include "proxguard/core/error.hpp"
#include "proxguard/model/robot.hpp"

namespace proxguard::tool {

namespace {

int usage() {
  std::fprintf(stderr,
               "usage: proxguard kin (--robot FILE | --config FILE) --joints q1,...,qn [--json] [--set "
               "KEY=VALUE ...]\n"
               "  frames: one row-major 4x4 per joint (frame of the link it moves, base frame); flange;\n"
               "  jacobian: 6 x n at the flange origin (rows vx vy vz wx wy wz); with --config also the\n"
               "  cylinders {name, frame, radius_m, length_m} (length before Kshp).\n");
  return 2;
}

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

}  // namespace

int cmd_kin(int argc, char** argv) {
  std::string robot_file, config_file, joints_text;
  bool json = false;
  bool have_joints = false;
  std::vector<Override> overrides;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    const bool has_value = i + 1 < argc;
    if (a == "--robot" && has_value) {
      robot_file = argv[++i];
    } else if (a == "--config" && has_value) {
      config_file = argv[++i];
    } else if (a == "--joints" && has_value) {
      joints_text = argv[++i];
      have_joints = true;
    } else if (a.rfind("--joints=", 0) == 0) {
      joints_text = a.substr(9);
      have_joints = true;
    } else if (a == "--set" && has_value) {
      overrides.push_back(parse_override(argv[++i]));
    } else if (a == "--json") {
      json = true;
    } else if (a == "--help" || a == "-h") {
      usage();
      return 0;
    } else {
      std::fprintf(stderr, "proxguard kin: unexpected argument '%s'\n", a.c_str());
      return usage();
    }
  }
  if (robot_file.empty() == config_file.empty()) {
    std::fprintf(stderr, "proxguard kin: give exactly one of --robot FILE and --config FILE\n");
    return usage();
  }
  if (!have_joints) {
    std::fprintf(stderr, "proxguard kin: --joints q1,...,qn is required\n");
    return usage();
  }
  if (!overrides.empty() && config_file.empty()) {
    std::fprintf(stderr, "proxguard kin: --set needs --config\n");
    return usage();
  }

  RobotModel model;
  try {
    model = config_file.empty() ? load_robot(std::filesystem::path(robot_file))
                                : load_robot(load_config(config_file, overrides));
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

  if (json) {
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

}  // namespace proxguard::tool
