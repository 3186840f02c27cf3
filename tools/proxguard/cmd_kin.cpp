// proxguard kin (--robot FILE | --config FILE) (--joints q1,...,qn | --describe) [--json] [--set KEY=VALUE
// ...] Forward kinematics, the flange Jacobian, the frame of every named link and the cylinder frames of
// Section 2.2; --describe prints the model itself (links, joints and limits, bodies, cylinders).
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

nlohmann::json vec_json(const Vec3& v) { return nlohmann::json::array({v.x(), v.y(), v.z()}); }

const char* convention_name(DhConvention c) {
  switch (c) {
    case DhConvention::kStandard:
      return "standard DH";
    case DhConvention::kModified:
      return "modified DH";
    case DhConvention::kUrdf:
      return "urdf";
  }
  return "?";
}

const char* joint_type_name(JointType t) {
  switch (t) {
    case JointType::kRevolute:
      return "revolute";
    case JointType::kContinuous:
      return "continuous";
    case JointType::kPrismatic:
      return "prismatic";
  }
  return "?";
}

/// Name of link i (0 = base): the URDF link moved by joint i, else "base" / "link<i>".
std::string link_name(const RobotModel& m, int i) {
  for (int k = 0; k < m.num_links; ++k) {
    const LinkSpec& l = m.links[static_cast<std::size_t>(k)];
    if (l.moving_link == i && l.offset.isApprox(Iso3::Identity(), 0.0)) return l.name;
  }
  return i == 0 ? std::string("base") : "link" + std::to_string(i);
}

/// --describe: the model as loaded.
int describe(const RobotModel& m, bool json) {
  nlohmann::json out;
  out["robot"] = m.name;
  out["source"] = m.source.string();
  out["convention"] = convention_name(m.convention);
  out["links"] = nlohmann::json::array();
  for (int k = 0; k < m.num_links; ++k) {
    const LinkSpec& l = m.links[static_cast<std::size_t>(k)];
    out["links"].push_back(
        {{"name", l.name}, {"moving_link", l.moving_link}, {"offset", matrix_json(l.offset)}});
  }
  out["joints"] = nlohmann::json::array();
  for (int j = 0; j < m.num_joints; ++j) {
    const auto k = static_cast<std::size_t>(j);
    const JointLimits& l = m.limits[k];
    out["joints"].push_back({{"name", m.joint_names[k]},
                             {"type", joint_type_name(m.joints[k].type)},
                             {"position_min", l.position_min_rad},
                             {"position_max", l.position_max_rad},
                             {"velocity_max", l.velocity_max_rad_s},
                             {"acceleration_max", l.acceleration_max_rad_s2},
                             {"home", m.home(j)}});
  }
  out["bodies"] = nlohmann::json::array();
  for (int k = 0; k < m.num_capsules; ++k) {
    const CapsuleSpec& c = m.capsules[static_cast<std::size_t>(k)];
    out["bodies"].push_back({{"link", c.link},
                             {"link_name", link_name(m, c.link)},
                             {"from_m", vec_json(c.from_m)},
                             {"to_m", vec_json(c.to_m)},
                             {"radius_m", c.radius_m}});
  }
  out["cylinders"] = nlohmann::json::array();
  for (int k = 0; k < m.num_cylinders; ++k) {
    const CylinderSpec& c = m.cylinders[static_cast<std::size_t>(k)];
    nlohmann::json rep = nlohmann::json::array();
    for (int j = 0; j < m.num_joints; ++j)
      if (c.repulsive_joints[static_cast<std::size_t>(j)]) rep.push_back(j + 1);
    out["cylinders"].push_back({{"name", c.name},
                                {"attached_link", c.attached_link},
                                {"covered_links", {c.first_covered_link, c.last_covered_link}},
                                {"radius_m", c.radius_m},
                                {"length_m", c.length_m},
                                {"offset", matrix_json(c.offset)},
                                {"repulsive_joints", rep}});
  }
  out["vsj_joint"] = m.vsj_joint < 0 ? nlohmann::json(nullptr) : nlohmann::json(m.vsj_joint + 1);
  // Link inertias (the contact-hardness estimate): null without them, with the reason if any.
  if (m.has_inertia) {
    nlohmann::json in = nlohmann::json::array();
    for (int j = 0; j < m.num_joints; ++j) {
      const LinkInertia& li = m.inertias[static_cast<std::size_t>(j)];
      in.push_back({{"mass_kg", li.mass_kg}, {"com_m", vec_json(li.com_m)}});
    }
    out["inertias"] = in;
  } else {
    out["inertias"] = nullptr;
  }
  out["inertia_note"] = m.inertia_note;
  out["flange"] = matrix_json(m.flange);
  out["tool"] = matrix_json(m.tool);
  if (json) {
    std::cout << out.dump() << "\n";
    return 0;
  }
  std::printf("robot %s (%d joints, %s) from %s\n", m.name.c_str(), m.num_joints,
              convention_name(m.convention), m.source.string().c_str());
  if (m.num_links > 0) {
    std::printf("links (frame = frame of the moving link times a fixed offset)\n");
    for (int k = 0; k < m.num_links; ++k) {
      const LinkSpec& l = m.links[static_cast<std::size_t>(k)];
      const Vec3 t = l.offset.translation();
      std::printf("  %-24s on link %d, offset [% .4f % .4f % .4f] m\n", l.name.c_str(), l.moving_link, t.x(),
                  t.y(), t.z());
    }
  }
  std::printf("joints (limits in rad, rad/s, rad/s^2; m, m/s, m/s^2 for prismatic joints)\n");
  for (int j = 0; j < m.num_joints; ++j) {
    const auto k = static_cast<std::size_t>(j);
    const JointLimits& l = m.limits[k];
    std::printf("  %d %-20s %-10s position [% .4f, % .4f] velocity %.4f acceleration %.4f home % .4f\n",
                j + 1, m.joint_names[k].c_str(), joint_type_name(m.joints[k].type), l.position_min_rad,
                l.position_max_rad, l.velocity_max_rad_s, l.acceleration_max_rad_s2, m.home(j));
  }
  std::printf("bodies (capsules in the frame of their link)\n");
  for (int k = 0; k < m.num_capsules; ++k) {
    const CapsuleSpec& c = m.capsules[static_cast<std::size_t>(k)];
    std::printf("  %2d link %d %-20s from [% .4f % .4f % .4f] to [% .4f % .4f % .4f] radius %.4f m\n", k,
                c.link, link_name(m, c.link).c_str(), c.from_m.x(), c.from_m.y(), c.from_m.z(), c.to_m.x(),
                c.to_m.y(), c.to_m.z(), c.radius_m);
  }
  std::printf("cylinders (Section 2.2)\n");
  for (int k = 0; k < m.num_cylinders; ++k) {
    const CylinderSpec& c = m.cylinders[static_cast<std::size_t>(k)];
    std::string rep;
    for (int j = 0; j < m.num_joints; ++j)
      if (c.repulsive_joints[static_cast<std::size_t>(j)])
        rep += (rep.empty() ? "" : ",") + std::to_string(j + 1);
    std::printf(
        "  %-12s attached to link %d, covers links %d..%d, radius %.4f m, length %.4f m, repulsive joints "
        "%s\n",
        c.name.c_str(), c.attached_link, c.first_covered_link, c.last_covered_link, c.radius_m, c.length_m,
        rep.c_str());
  }
  if (m.vsj_joint >= 0) {
    std::printf("preparatory: vsj joint %d, cylinder %s\n", m.vsj_joint + 1,
                m.cylinders[static_cast<std::size_t>(m.vsj_cylinder)].name.c_str());
  } else {
    std::printf("preparatory: none (no variable-stiffness joint)\n");
  }
  if (m.has_inertia) {
    double total = 0.0;
    for (int j = 0; j < m.num_joints; ++j) total += m.inertias[static_cast<std::size_t>(j)].mass_kg;
    std::printf("inertias: %.3f kg on %d moving links\n", total, m.num_joints);
  } else {
    std::printf("inertias: none%s%s\n", m.inertia_note.empty() ? "" : " (",
                m.inertia_note.empty() ? "" : (m.inertia_note + ")").c_str());
  }
  print_matrix("flange (from the last link frame)", m.flange);
  print_matrix("tool (from the flange)", m.tool);
  return 0;
}

struct KinOptions {
  std::string robot_file, config_file, joints_text;
  bool json = false;
  bool describe = false;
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
  if (o.describe == !joints_text.empty())
    throw cli::UsageError("give exactly one of --joints and --describe");

  RobotModel model;
  try {
    model = config_file.empty() ? load_robot(std::filesystem::path(robot_file))
                                : load_robot(load_config(config_file, o.overrides));
  } catch (const ConfigError& e) {
    std::fprintf(stderr, "proxguard kin: %s\n", e.what());
    return 1;
  }
  if (o.describe) return describe(model, o.json);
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
    out["links"] = nlohmann::json::object();
    if (model.num_links > 0) {
      for (int k = 0; k < model.num_links; ++k) {
        const LinkSpec& l = model.links[static_cast<std::size_t>(k)];
        out["links"][l.name] = matrix_json(frames.frames[static_cast<std::size_t>(l.moving_link)] * l.offset);
      }
    } else {
      for (int i = 0; i <= model.num_joints; ++i)
        out["links"][link_name(model, i)] = matrix_json(frames.frames[static_cast<std::size_t>(i)]);
    }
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
    for (int k = 0; k < model.num_cylinders; ++k) {
      const CylinderSpec& c = model.cylinders[static_cast<std::size_t>(k)];
      out["cylinders"].push_back({{"name", c.name},
                                  {"frame", matrix_json(cylinder_frame(model, frames, k))},
                                  {"radius_m", c.radius_m},
                                  {"length_m", c.length_m}});
    }
    std::cout << out.dump() << "\n";
    return 0;
  }
  std::printf("robot %s (%d joints)\n", model.name.c_str(), model.num_joints);
  for (int i = 1; i <= model.num_joints; ++i) {
    const std::string title = "link " + std::to_string(i) + " " + link_name(model, i) + " (joint " +
                              model.joint_names[static_cast<std::size_t>(i - 1)] + ")";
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
  for (int k = 0; k < model.num_cylinders; ++k) {
    const CylinderSpec& c = model.cylinders[static_cast<std::size_t>(k)];
    const std::string title = "cylinder " + c.name + " radius " + std::to_string(c.radius_m) + " m, length " +
                              std::to_string(c.length_m) + " m";
    print_matrix(title.c_str(), cylinder_frame(model, frames, k));
  }
  return 0;
}

}  // namespace

Command add_kin_command(CLI::App& parent) {
  auto o = std::make_shared<KinOptions>();
  CLI::App* app = parent.add_subcommand("kin", "forward kinematics, flange Jacobian, cylinder frames");
  app->add_option("--robot", o->robot_file,
                  "robot description (YAML, or URDF: a name ending in .urdf); or --config")
      ->type_name("FILE");
  cli::add_config(*app, o->config_file, "configuration whose robot to use (also gives the cylinders)");
  app->add_option("--joints", o->joints_text, "joint angles in rad, comma-separated (one per joint)")
      ->type_name("q1,...,qn");
  app->add_flag("--describe", o->describe,
                "print the model instead: links, joints and limits, bodies, cylinders");
  cli::add_json(*app, o->json);
  cli::add_set(*app, o->overrides);
  app->footer(
      "frames: one row-major 4x4 per joint (frame of the link it moves, base frame); links: the\n"
      "frame of every link by name (URDF link names; base, link1.. for DH robots); flange;\n"
      "jacobian: 6 x n at the flange origin (rows vx vy vz wx wy wz); cylinders {name, frame,\n"
      "radius_m, length_m} (length before Kshp). Give exactly one of --joints and --describe.");
  return {app, [o] { return run_kin(*o); }};
}

}  // namespace proxguard::tool
