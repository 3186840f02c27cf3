// Robot description loader, forward kinematics and geometric Jacobians, and the cylinder
// approximation of Section 2.2 of the paper.
#include "proxguard/model/robot.hpp"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cassert>
#include <cmath>
#include <filesystem>
#include <random>
#include <sstream>

#include "proxguard/config/config.hpp"
#include "proxguard/config/yaml_reader.hpp"
#include "proxguard/core/error.hpp"
#include "proxguard/model/urdf.hpp"
#include "robot_yaml.hpp"

namespace proxguard {

namespace {

Vec3 closest_point_on_axis_radial(const Iso3& cyl_inv, const Vec3& p_base) {
  const Vec3 p = cyl_inv * p_base;
  return Vec3(p.x(), p.y(), 0.0);
}

}  // namespace

// -------------------------------------------------------------------------------------------
// Poses

Iso3 iso_from_xyz_rpy(const Vec3& xyz_m, const Vec3& rpy_rad) {
  Iso3 t = Iso3::Identity();
  t.linear() = (Eigen::AngleAxisd(rpy_rad.z(), Vec3::UnitZ()) *
                Eigen::AngleAxisd(rpy_rad.y(), Vec3::UnitY()) * Eigen::AngleAxisd(rpy_rad.x(), Vec3::UnitX()))
                   .toRotationMatrix();
  t.translation() = xyz_m;
  return t;
}

Vec3 rpy_from_rotation(const Mat3& r) {
  // R = Rz(y) Ry(p) Rx(r): r20 = -sin(p), r21 = cos(p) sin(r), r22 = cos(p) cos(r),
  // r10 = sin(y) cos(p), r00 = cos(y) cos(p).
  const double pitch = std::asin(std::clamp(-r(2, 0), -1.0, 1.0));
  double roll = 0.0;
  double yaw = 0.0;
  if (std::abs(r(2, 0)) < 1.0 - 1e-12) {
    roll = std::atan2(r(2, 1), r(2, 2));
    yaw = std::atan2(r(1, 0), r(0, 0));
  } else {
    // Gimbal lock: yaw and roll are coupled; put it all in yaw.
    yaw = std::atan2(-r(0, 1), r(1, 1));
  }
  return Vec3(roll, pitch, yaw);
}

// -------------------------------------------------------------------------------------------
// Kinematics

Iso3 joint_motion(const JointSpec& joint, double q) {
  Iso3 t = Iso3::Identity();
  if (joint.type == JointType::kPrismatic) {
    t.translation() = q * joint.axis;
  } else {
    t.linear() = Eigen::AngleAxisd(q, joint.axis).toRotationMatrix();
  }
  return t;
}

Iso3 dh_transform(DhConvention convention, const DhRow& row, double q_rad) {
  const double theta = q_rad + row.theta_offset_rad;
  const double ct = std::cos(theta), st = std::sin(theta);
  const double ca = std::cos(row.alpha_rad), sa = std::sin(row.alpha_rad);
  Iso3 t = Iso3::Identity();
  Mat4& m = t.matrix();
  if (convention == DhConvention::kStandard) {
    // Rz(theta) Tz(d) Tx(a) Rx(alpha)
    m << ct, -st * ca, st * sa, row.a_m * ct,  //
        st, ct * ca, -ct * sa, row.a_m * st,   //
        0.0, sa, ca, row.d_m,                  //
        0.0, 0.0, 0.0, 1.0;
  } else {
    // Rx(alpha) Tx(a) Rz(theta) Tz(d)  (Craig 1989)
    m << ct, -st, 0.0, row.a_m,                //
        st * ca, ct * ca, -sa, -sa * row.d_m,  //
        st * sa, ct * sa, ca, ca * row.d_m,    //
        0.0, 0.0, 0.0, 1.0;
  }
  return t;
}

void forward_kinematics(const RobotModel& model, const JointVec& q, LinkFrames& out) {
  assert(q.size() == model.num_joints);
  const int n = std::min<int>(model.num_joints, static_cast<int>(q.size()));
  out.num_joints = n;
  out.frames[0] = model.base;
  for (int i = 0; i < n; ++i) {
    const auto k = static_cast<std::size_t>(i);
    if (model.convention == DhConvention::kUrdf) {
      out.frames[k + 1] = out.frames[k] * model.joints[k].origin * joint_motion(model.joints[k], q(i));
    } else {
      out.frames[k + 1] = out.frames[k] * dh_transform(model.convention, model.dh[k], q(i));
    }
  }
  out.flange = out.frames[static_cast<std::size_t>(n)] * model.flange;
  out.tool = out.flange * model.tool;
}

Vec3 joint_axis(const RobotModel& model, const LinkFrames& frames, int joint) {
  const auto idx = static_cast<std::size_t>(model.convention == DhConvention::kStandard ? joint : joint + 1);
  if (model.convention == DhConvention::kUrdf)
    return frames.frames[idx].linear() * model.joints[static_cast<std::size_t>(joint)].axis;
  return frames.frames[idx].linear().col(2);
}

Vec3 joint_origin(const RobotModel& model, const LinkFrames& frames, int joint) {
  const auto idx = static_cast<std::size_t>(model.convention == DhConvention::kStandard ? joint : joint + 1);
  return frames.frames[idx].translation();
}

void point_jacobian(const RobotModel& model, const LinkFrames& frames, int link, const Vec3& point_base,
                    Jacobian6& out) {
  const int n = frames.num_joints;
  out.setZero(6, n);
  if (link < 0 || link > n) return;
  for (int j = 0; j < link; ++j) {
    const Vec3 z = joint_axis(model, frames, j);
    if (model.joints[static_cast<std::size_t>(j)].type == JointType::kPrismatic) {
      out.block<3, 1>(0, j) = z;  // angular part stays zero
      continue;
    }
    const Vec3 o = joint_origin(model, frames, j);
    out.block<3, 1>(0, j) = z.cross(point_base - o);
    out.block<3, 1>(3, j) = z;
  }
}

void point_jacobian_translational(const RobotModel& model, const LinkFrames& frames, int link,
                                  const Vec3& point_base, Jacobian3& out) {
  const int n = frames.num_joints;
  out.setZero(3, n);
  if (link < 0 || link > n) return;
  for (int j = 0; j < link; ++j) {
    const Vec3 z = joint_axis(model, frames, j);
    out.col(j) = model.joints[static_cast<std::size_t>(j)].type == JointType::kPrismatic
                     ? z
                     : Vec3(z.cross(point_base - joint_origin(model, frames, j)));
  }
}

void flange_jacobian(const RobotModel& model, const LinkFrames& frames, Jacobian6& out) {
  point_jacobian(model, frames, frames.num_joints, frames.flange.translation(), out);
}

double link_length(const RobotModel& model, const LinkFrames& frames, int link) {
  const int n = frames.num_joints;
  if (link < 1 || link > n) return 0.0;
  const auto i = static_cast<std::size_t>(link);
  double len = 0.0;
  if (model.convention == DhConvention::kStandard) {
    len = (frames.frames[i].translation() - frames.frames[i - 1].translation()).norm();
    if (link == n) len += (frames.flange.translation() - frames.frames[i].translation()).norm();
  } else {
    const Vec3 next = link == n ? frames.flange.translation() : frames.frames[i + 1].translation();
    len = (next - frames.frames[i].translation()).norm();
  }
  return len;
}

Iso3 cylinder_frame(const RobotModel& model, const LinkFrames& frames, int cylinder) {
  const CylinderSpec& c = model.cylinders[static_cast<std::size_t>(cylinder)];
  return frames.frames[static_cast<std::size_t>(c.attached_link)] * c.offset;
}

Capsule capsule_in_base(const RobotModel& model, const LinkFrames& frames, int index) {
  const CapsuleSpec& c = model.capsules[static_cast<std::size_t>(index)];
  const Iso3& f = frames.frames[static_cast<std::size_t>(c.link)];
  return Capsule{f * c.from_m, f * c.to_m, c.radius_m};
}

double minimal_cylinder_radius(const RobotModel& model, int cylinder, int samples, std::uint64_t seed) {
  const CylinderSpec& c = model.cylinders[static_cast<std::size_t>(cylinder)];
  std::mt19937_64 rng(seed);
  LinkFrames frames;
  JointVec q = model.home;
  double radius = 0.0;
  for (int s = -1; s < samples; ++s) {
    if (s >= 0) {
      for (int j = 0; j < model.num_joints; ++j) {
        const JointLimits& lim = model.limits[static_cast<std::size_t>(j)];
        q(j) = std::uniform_real_distribution<double>(lim.position_min_rad, lim.position_max_rad)(rng);
      }
    }
    forward_kinematics(model, q, frames);
    const Iso3 inv = cylinder_frame(model, frames, cylinder).inverse();
    for (int k = 0; k < model.num_capsules; ++k) {
      const CapsuleSpec& cap = model.capsules[static_cast<std::size_t>(k)];
      if (cap.link < c.first_covered_link || cap.link > c.last_covered_link) continue;
      const Capsule cb = capsule_in_base(model, frames, k);
      // The radial distance is convex along the segment, so its maximum is at an end point.
      const double ra = closest_point_on_axis_radial(inv, cb.a).norm();
      const double rb = closest_point_on_axis_radial(inv, cb.b).norm();
      radius = std::max(radius, std::max(ra, rb) + cb.radius_m);
    }
  }
  return radius;
}

// -------------------------------------------------------------------------------------------
// Loader

namespace detail {

constexpr auto kPi = yaml::NumberSyntax::kPiExpression;

/// {xyz: [..], rpy: [..]} (both optional, default zero).
Iso3 read_pose(const yaml::Node& node) {
  node.allow_only({"xyz", "rpy"});
  const auto xyz = node.find("xyz");
  const auto rpy = node.find("rpy");
  return iso_from_xyz_rpy(xyz ? xyz->vec3(kPi) : Vec3::Zero(), rpy ? rpy->vec3(kPi) : Vec3::Zero());
}

/// A number > 0.
double positive(const yaml::Node& n) {
  const double v = n.number(kPi);
  if (!(v > 0.0)) n.fail("must be > 0");
  return v;
}

std::string check_inertia(const LinkInertia& in) {
  if (!(in.mass_kg > 0.0) || !std::isfinite(in.mass_kg)) return "mass must be finite and > 0";
  const Mat3& i = in.inertia_kg_m2;
  if (!i.allFinite()) return "inertia must be finite";
  if ((i - i.transpose()).cwiseAbs().maxCoeff() > 1e-12 * (1.0 + i.cwiseAbs().maxCoeff()))
    return "inertia must be symmetric";
  const Eigen::SelfAdjointEigenSolver<Mat3> es(i, Eigen::EigenvaluesOnly);
  const Vec3 p = es.eigenvalues();  // ascending
  const double tol = 1e-9 * (1.0 + p.cwiseAbs().maxCoeff());
  if (p.x() < -tol) return "inertia must be positive semi-definite";
  // A rigid body's principal moments satisfy the triangle inequality: I_a + I_b >= I_c.
  if (p.x() + p.y() < p.z() - tol) return "principal moments must satisfy I1 + I2 >= I3 (a rigid body)";
  return {};
}

LinkInertia read_inertia(const yaml::Node& node) {
  node.allow_only({"mass_kg", "com_m", "inertia_kg_m2"});
  LinkInertia in;
  in.mass_kg = positive(node.at("mass_kg"));
  if (const auto c = node.find("com_m")) in.com_m = c->vec3();
  const yaml::Node t = node.at("inertia_kg_m2");
  const std::vector<double> v = t.numbers(6, 6);  // ixx, iyy, izz, ixy, ixz, iyz
  in.inertia_kg_m2 << v[0], v[3], v[4], v[3], v[1], v[5], v[4], v[5], v[2];
  const std::string rule = check_inertia(in);
  if (!rule.empty()) t.fail(rule + " ([ixx, iyy, izz, ixy, ixz, iyz] about the centre of mass)");
  return in;
}

}  // namespace detail

namespace {

using detail::kPi;
using detail::positive;
using detail::read_pose;

/// Name, convention and the fixed poses.
void read_header(const yaml::Node& root, RobotModel& m) {
  m.name = root.at("name").nonempty_text();
  m.convention = root.at("convention").choice({"standard", "modified"}) == 0 ? DhConvention::kStandard
                                                                             : DhConvention::kModified;
  if (const auto n = root.find("base")) m.base = read_pose(*n);
  if (const auto n = root.find("flange")) m.flange = read_pose(*n);
  if (const auto n = root.find("tool")) m.tool = read_pose(*n);
}

void read_joints(const yaml::Node& root, RobotModel& m) {
  const auto joints = root.at("joints").items(1, static_cast<std::size_t>(kMaxJoints), "joints");
  m.num_joints = static_cast<int>(joints.size());
  for (std::size_t i = 0; i < joints.size(); ++i) {
    const yaml::Node& j = joints[i];
    j.allow_only({"name", "dh", "limits", "inertia"});
    const auto name = j.find("name");
    m.joint_names[i] = name ? name->nonempty_text() : "joint" + std::to_string(i + 1);
    const yaml::Node dh = j.at("dh");
    dh.allow_only({"a_m", "alpha_rad", "d_m", "theta_offset_rad"});
    DhRow& row = m.dh[i];
    row.a_m = dh.at("a_m").number(kPi);
    row.alpha_rad = dh.at("alpha_rad").number(kPi);
    row.d_m = dh.at("d_m").number(kPi);
    const auto offset = dh.find("theta_offset_rad");
    row.theta_offset_rad = offset ? offset->number(kPi) : 0.0;

    const yaml::Node lim = j.at("limits");
    lim.allow_only({"position_min_rad", "position_max_rad", "velocity_max_rad_s", "acceleration_max_rad_s2"});
    JointLimits& l = m.limits[i];
    const yaml::Node pmin = lim.at("position_min_rad");
    const yaml::Node pmax = lim.at("position_max_rad");
    l.position_min_rad = pmin.number(kPi);
    l.position_max_rad = pmax.number(kPi);
    l.velocity_max_rad_s = positive(lim.at("velocity_max_rad_s"));
    l.acceleration_max_rad_s2 = positive(lim.at("acceleration_max_rad_s2"));
    if (!(l.position_min_rad < l.position_max_rad))
      pmax.fail("must be > position_min_rad (" + pmin.text() + ")");
    // Inertias: every joint's link or none (the dynamics need the whole chain).
    const auto inertia = j.find("inertia");
    if (inertia) m.inertias[i] = detail::read_inertia(*inertia);
    if (i == 0) {
      m.has_inertia = inertia.has_value();
    } else if (m.has_inertia != inertia.has_value()) {
      (inertia
           ? inertia->fail_key("given for this joint but not for joint 1: give every joint's inertia or none")
           : j.fail("has no inertia while joint 1 has one: give every joint's inertia or none"));
    }
  }
}

}  // namespace

namespace detail {

void read_home(const yaml::Node& root, RobotModel& m) {
  const auto n = static_cast<std::size_t>(m.num_joints);
  const auto home = root.at("home").items(n, n, "joint angles (rad)");
  m.home.resize(m.num_joints);
  for (std::size_t i = 0; i < n; ++i) {
    const double v = home[i].number(kPi);
    const JointLimits& l = m.limits[i];
    if (v < l.position_min_rad || v > l.position_max_rad) {
      std::ostringstream os;
      os << "must lie within the position limits of joint " << (i + 1) << " [" << l.position_min_rad << ", "
         << l.position_max_rad << "]";
      home[i].fail(os.str());
    }
    m.home(static_cast<Eigen::Index>(i)) = v;
  }
}

}  // namespace detail

namespace {

/// The true link geometry (optional).
void read_capsules(const yaml::Node& root, RobotModel& m) {
  const auto list = root.find("capsules");
  if (!list) return;
  const auto caps = list->items(0, static_cast<std::size_t>(kMaxCapsules), "capsules");
  m.num_capsules = static_cast<int>(caps.size());
  for (std::size_t i = 0; i < caps.size(); ++i) {
    const yaml::Node& c = caps[i];
    c.allow_only({"link", "from", "to", "radius_m"});
    CapsuleSpec& cap = m.capsules[i];
    const yaml::Node link = c.at("link");
    cap.link = link.integer();
    if (cap.link < 0 || cap.link > m.num_joints)
      link.fail("must be 0 (base) .. " + std::to_string(m.num_joints));
    cap.from_m = c.at("from").vec3(kPi);
    cap.to_m = c.at("to").vec3(kPi);
    cap.radius_m = positive(c.at("radius_m"));
  }
}

}  // namespace

namespace detail {

/// The cylinders of Section 2.2.
void read_cylinders(const yaml::Node& root, RobotModel& m) {
  const auto cyls = root.at("cylinders").items(1, static_cast<std::size_t>(kMaxCylinders), "cylinders");
  m.num_cylinders = static_cast<int>(cyls.size());
  const std::string joints = std::to_string(m.num_joints);
  for (std::size_t i = 0; i < cyls.size(); ++i) {
    const yaml::Node& c = cyls[i];
    c.allow_only(
        {"name", "attached_link", "covered_links", "radius_m", "length_m", "offset", "repulsive_joints"});
    CylinderSpec& cyl = m.cylinders[i];
    const yaml::Node name = c.at("name");
    cyl.name = name.nonempty_text();
    for (std::size_t k = 0; k < i; ++k)
      if (m.cylinders[k].name == cyl.name) name.fail("duplicate cylinder name");
    const yaml::Node attached = c.at("attached_link");
    cyl.attached_link = attached.integer();
    if (cyl.attached_link < 1 || cyl.attached_link > m.num_joints)
      attached.fail("must be a link 1.." + joints);
    const yaml::Node covered = c.at("covered_links");
    const auto cov = covered.items(2, 2, "links: [first, last] (1-based, inclusive)");
    cyl.first_covered_link = cov[0].integer();
    cyl.last_covered_link = cov[1].integer();
    if (cyl.first_covered_link < 1 || cyl.last_covered_link > m.num_joints ||
        cyl.first_covered_link > cyl.last_covered_link)
      covered.fail("must satisfy 1 <= first <= last <= " + joints);
    cyl.radius_m = positive(c.at("radius_m"));
    if (const auto len = c.find("length_m")) {
      cyl.length_m = positive(*len);
      cyl.length_from_file = true;
    }
    if (const auto offset = c.find("offset")) cyl.offset = read_pose(*offset);
    for (const yaml::Node& rj :
         c.at("repulsive_joints").items(1, static_cast<std::size_t>(kMaxJoints), "joints")) {
      const int jn = rj.integer();
      if (jn < 1 || jn > m.num_joints) rj.fail("must be a joint 1.." + joints);
      if (jn > cyl.last_covered_link)
        rj.fail("joint does not move the cylinder's links (must be <= last covered link)");
      cyl.repulsive_joints[static_cast<std::size_t>(jn - 1)] = true;
    }
  }
}

/// The preparatory term of Section 3, eqs. 4-5 (optional).
void read_preparatory(const yaml::Node& root, RobotModel& m) {
  const auto prep = root.find("preparatory");
  if (!prep) return;
  prep->allow_only({"vsj_joint", "vsj_cylinder", "soft_axis", "vsj_stiffness_nm_per_rad"});
  const yaml::Node vj = prep->at("vsj_joint");
  const int jn = vj.integer();
  if (jn < 1 || jn > m.num_joints) vj.fail("must be a joint 1.." + std::to_string(m.num_joints));
  m.vsj_joint = jn - 1;
  const yaml::Node vc = prep->at("vsj_cylinder");
  const std::string cname = vc.nonempty_text();
  for (int k = 0; k < m.num_cylinders; ++k)
    if (m.cylinders[static_cast<std::size_t>(k)].name == cname) m.vsj_cylinder = k;
  if (m.vsj_cylinder < 0) vc.fail("must name one of the cylinders");
  const yaml::Node sa = prep->at("soft_axis");
  const Vec3 axis = sa.vec3(kPi);
  if (axis.norm() < 1e-9) sa.fail("must be a non-zero vector");
  m.vsj_soft_axis = axis.normalized();
  if (const auto k = prep->find("vsj_stiffness_nm_per_rad")) m.vsj_stiffness_nm_per_rad = positive(*k);
}

/// What follows from the home pose: cylinder lengths (Section 2.2) and the soft axis check.
void derive_at_home(const yaml::Node& root, RobotModel& m) {
  LinkFrames frames;
  forward_kinematics(m, m.home, frames);
  for (int k = 0; k < m.num_cylinders; ++k) {
    CylinderSpec& cyl = m.cylinders[static_cast<std::size_t>(k)];
    if (cyl.length_from_file) continue;
    double len = 0.0;
    for (int l = cyl.first_covered_link; l <= cyl.last_covered_link; ++l) len += link_length(m, frames, l);
    if (!(len > 0.0)) {
      const yaml::Node c = root.at("cylinders").items()[static_cast<std::size_t>(k)];
      throw ConfigError(yaml::message(c.where(), c.key() + ".length_m",
                                      "covered links have zero length at home; give length_m"));
    }
    cyl.length_m = len;
  }
  if (m.vsj_joint >= 0) {
    // V_soft must be perpendicular to the VSJ axis (Section 3): check at home in the cylinder frame.
    const Vec3 axis_cyl =
        cylinder_frame(m, frames, m.vsj_cylinder).linear().transpose() * joint_axis(m, frames, m.vsj_joint);
    if (std::abs(axis_cyl.dot(m.vsj_soft_axis)) > 1e-2)
      root.at("preparatory")
          .at("soft_axis")
          .fail("must be perpendicular to the axis of the VSJ joint (|cos| <= 0.01 at home)");
  }
}

}  // namespace detail

RobotModel load_robot(const std::filesystem::path& file) {
  if (file.extension() == ".urdf") return load_urdf(file);
  using namespace detail;
  const yaml::Node root = yaml::load_file(file, "robot description");
  root.allow_only({"name", "convention", "base", "joints", "home", "flange", "tool", "capsules", "cylinders",
                   "preparatory"});
  RobotModel m;
  m.source = file;
  read_header(root, m);
  read_joints(root, m);
  read_home(root, m);
  read_capsules(root, m);
  read_cylinders(root, m);
  read_preparatory(root, m);
  derive_at_home(root, m);
  return m;
}

RobotModel load_robot(const Config& config) {
  RobotModel m;
  if (config.robot.description.extension() == ".urdf") {
    UrdfOptions options;
    options.overlay = config.robot.overlay;
    options.base_link = config.robot.base_link;
    options.tip_link = config.robot.tip_link;
    options.package_paths = config.robot.package_paths;
    options.base_link_where = config.where("robot.base_link");
    options.tip_link_where = config.where("robot.tip_link");
    m = load_urdf(config.robot.description, options);
    if (m.num_cylinders == 0)
      throw ConfigError(
          yaml::message(config.where("robot.description"), "robot.description",
                        "the URDF chain gives no cylinder (no collision geometry or zero length "
                        "on the links): give cylinders in the overlay"));
  } else {
    m = load_robot(config.robot.description);
  }
  const auto& home = config.robot.home;
  if (home.empty()) return m;
  const std::string where = config.where("robot.home");  // the config file, the scenario or a --set
  if (static_cast<int>(home.size()) != m.num_joints)
    throw ConfigError(yaml::message(
        where, "robot.home",
        "must be a list of " + std::to_string(m.num_joints) + " joint angles (robot " + m.name + ")",
        "a list of " + std::to_string(home.size())));
  for (std::size_t i = 0; i < home.size(); ++i) {
    const JointLimits& l = m.limits[i];
    if (!std::isfinite(home[i]) || home[i] < l.position_min_rad || home[i] > l.position_max_rad) {
      std::ostringstream rule, got;
      rule << "must be finite and within the limits of joint " << (i + 1) << " [" << l.position_min_rad
           << ", " << l.position_max_rad << "]";
      got << home[i];
      throw ConfigError(yaml::message(where, "robot.home[" + std::to_string(i) + "]", rule.str(), got.str()));
    }
    m.home(static_cast<Eigen::Index>(i)) = home[i];
  }
  // Cylinder lengths follow the home pose (Section 2.2) unless given in the robot file.
  LinkFrames frames;
  forward_kinematics(m, m.home, frames);
  for (int k = 0; k < m.num_cylinders; ++k) {
    CylinderSpec& cyl = m.cylinders[static_cast<std::size_t>(k)];
    if (cyl.length_from_file) continue;
    double len = 0.0;
    for (int l = cyl.first_covered_link; l <= cyl.last_covered_link; ++l) len += link_length(m, frames, l);
    cyl.length_m = len;
  }
  return m;
}

}  // namespace proxguard
