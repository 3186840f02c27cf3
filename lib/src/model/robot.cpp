// Robot description loader, forward kinematics and geometric Jacobians, and the cylinder
// approximation of Section 2.2 of the paper.
#include "proxguard/model/robot.hpp"

#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cassert>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <initializer_list>
#include <ios>
#include <numbers>
#include <random>
#include <sstream>
#include <string_view>
#include <system_error>

#include "proxguard/config/config.hpp"
#include "proxguard/config/yaml_file.hpp"
#include "proxguard/core/error.hpp"

namespace proxguard {

namespace {

// ---------------------------------------------------------------------------------------------
// YAML reading helpers: every error names file:line, the dotted key, the value and the rule.

class Reader {
 public:
  explicit Reader(std::filesystem::path file) : file_(std::move(file)) {}

  [[noreturn]] void fail(const YAML::Node& node, const std::string& key, const std::string& rule) const {
    std::ostringstream os;
    os << file_.string();
    if (node.IsDefined() && node.Mark().line >= 0) os << ':' << (node.Mark().line + 1);
    os << ": " << key;
    if (node.IsDefined() && node.IsScalar()) os << " = " << node.Scalar();
    os << ": " << rule;
    throw ConfigError(os.str());
  }

  [[noreturn]] void fail_at(const YAML::Mark& mark, const std::string& key, const std::string& rule) const {
    std::ostringstream os;
    os << file_.string();
    if (mark.line >= 0) os << ':' << (mark.line + 1);
    os << ": " << key << ": " << rule;
    throw ConfigError(os.str());
  }

  void require_map(const YAML::Node& node, const std::string& key) const {
    if (!node.IsMap()) fail(node, key, "must be a mapping");
  }

  void check_keys(const YAML::Node& map, const std::string& prefix,
                  std::initializer_list<std::string_view> allowed) const {
    require_map(map, prefix.empty() ? "(document)" : prefix);
    for (const auto& kv : map) {
      // A non-scalar key (`? [a, b]: 1`) is an unknown key, not a YAML::BadConversion escaping.
      const std::string k = kv.first.IsScalar() ? kv.first.Scalar() : "(non-scalar key)";
      if (std::find(allowed.begin(), allowed.end(), k) == allowed.end()) {
        std::string list;
        for (auto a : allowed) list += (list.empty() ? "" : ", ") + std::string(a);
        fail_at(kv.first.Mark(), join(prefix, k), "unknown key (allowed: " + list + ")");
      }
    }
  }

  YAML::Node require(const YAML::Node& map, const std::string& prefix, const std::string& k) const {
    YAML::Node n = map[k];
    if (!n.IsDefined() || n.IsNull()) fail_at(map.Mark(), join(prefix, k), "required key is missing");
    return n;
  }

  double number(const YAML::Node& node, const std::string& key) const {
    if (!node.IsScalar()) fail(node, key, "must be a number");
    double v = 0.0;
    if (!parse_number(node.Scalar(), v)) fail(node, key, "must be a finite number (or pi, -pi/2, 3*pi/4)");
    if (!std::isfinite(v)) fail(node, key, "must be finite");
    return v;
  }

  int integer(const YAML::Node& node, const std::string& key) const {
    if (!node.IsScalar()) fail(node, key, "must be an integer");
    const std::string& s = node.Scalar();
    char* end = nullptr;
    const long v = std::strtol(s.c_str(), &end, 10);
    if (s.empty() || end == nullptr || *end != '\0' || v < -1000000 || v > 1000000)
      fail(node, key, "must be an integer");
    return static_cast<int>(v);
  }

  std::string string(const YAML::Node& node, const std::string& key) const {
    if (!node.IsScalar() || node.Scalar().empty()) fail(node, key, "must be a non-empty string");
    return node.Scalar();
  }

  Vec3 vec3(const YAML::Node& node, const std::string& key) const {
    if (!node.IsSequence() || node.size() != 3) fail(node, key, "must be a list of 3 numbers");
    Vec3 v;
    for (std::size_t i = 0; i < 3; ++i)
      v(static_cast<Eigen::Index>(i)) = number(node[i], key + "[" + std::to_string(i) + "]");
    return v;
  }

  /// {xyz: [..], rpy: [..]} (both optional, default zero).
  Iso3 pose(const YAML::Node& node, const std::string& key) const {
    check_keys(node, key, {"xyz", "rpy"});
    Vec3 xyz = Vec3::Zero();
    Vec3 rpy = Vec3::Zero();
    if (node["xyz"]) xyz = vec3(node["xyz"], key + ".xyz");
    if (node["rpy"]) rpy = vec3(node["rpy"], key + ".rpy");
    return iso_from_xyz_rpy(xyz, rpy);
  }

  static std::string join(const std::string& prefix, const std::string& k) {
    return prefix.empty() ? k : prefix + "." + k;
  }

  const std::filesystem::path& file() const { return file_; }

 private:
  // Accepts a plain number, or [sign][factor*]pi[/divisor].
  static bool parse_number(const std::string& text, double& out) {
    std::string s;
    for (char c : text)
      if (c != ' ') s += c;
    if (s.empty()) return false;
    const auto pi_pos = s.find("pi");
    if (pi_pos == std::string::npos) {
      char* end = nullptr;
      out = std::strtod(s.c_str(), &end);
      return end != nullptr && *end == '\0';
    }
    double factor = 1.0;
    std::string head = s.substr(0, pi_pos);
    if (head == "-") {
      factor = -1.0;
    } else if (head == "+" || head.empty()) {
      factor = 1.0;
    } else {
      if (head.back() != '*') return false;
      head.pop_back();
      char* end = nullptr;
      factor = std::strtod(head.c_str(), &end);
      if (end == nullptr || *end != '\0' || head.empty()) return false;
    }
    double divisor = 1.0;
    std::string tail = s.substr(pi_pos + 2);
    if (!tail.empty()) {
      if (tail.front() != '/') return false;
      tail.erase(0, 1);
      char* end = nullptr;
      divisor = std::strtod(tail.c_str(), &end);
      if (end == nullptr || *end != '\0' || tail.empty() || divisor == 0.0) return false;
    }
    out = factor * std::numbers::pi / divisor;
    return true;
  }

  std::filesystem::path file_;
};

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
    out.frames[static_cast<std::size_t>(i) + 1] =
        out.frames[static_cast<std::size_t>(i)] *
        dh_transform(model.convention, model.dh[static_cast<std::size_t>(i)], q(i));
  }
  out.flange = out.frames[static_cast<std::size_t>(n)] * model.flange;
  out.tool = out.flange * model.tool;
}

Vec3 joint_axis(const RobotModel& model, const LinkFrames& frames, int joint) {
  const auto idx = static_cast<std::size_t>(model.convention == DhConvention::kStandard ? joint : joint + 1);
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
    out.col(j) = joint_axis(model, frames, j).cross(point_base - joint_origin(model, frames, j));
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

RobotModel load_robot(const std::filesystem::path& file) {
  YAML::Node root = detail::load_yaml_file(file, "robot description", file.string());
  const Reader rd(file);
  RobotModel m;
  m.source = file;
  rd.check_keys(root, "",
                {"name", "convention", "base", "joints", "home", "flange", "tool", "capsules", "cylinders",
                 "preparatory"});
  m.name = rd.string(rd.require(root, "", "name"), "name");

  const YAML::Node conv = rd.require(root, "", "convention");
  const std::string cs = rd.string(conv, "convention");
  if (cs == "standard") {
    m.convention = DhConvention::kStandard;
  } else if (cs == "modified") {
    m.convention = DhConvention::kModified;
  } else {
    rd.fail(conv, "convention", "must be 'standard' or 'modified'");
  }
  if (root["base"]) m.base = rd.pose(root["base"], "base");
  if (root["flange"]) m.flange = rd.pose(root["flange"], "flange");
  if (root["tool"]) m.tool = rd.pose(root["tool"], "tool");

  // Joints -----------------------------------------------------------------------------------
  const YAML::Node joints = rd.require(root, "", "joints");
  if (!joints.IsSequence()) rd.fail(joints, "joints", "must be a list");
  if (joints.size() < 1 || joints.size() > static_cast<std::size_t>(kMaxJoints))
    rd.fail_at(
        joints.Mark(), "joints",
        "must list 1.." + std::to_string(kMaxJoints) + " joints (has " + std::to_string(joints.size()) + ")");
  m.num_joints = static_cast<int>(joints.size());
  for (std::size_t i = 0; i < joints.size(); ++i) {
    const std::string key = "joints[" + std::to_string(i) + "]";
    const YAML::Node j = joints[i];
    rd.check_keys(j, key, {"name", "dh", "limits"});
    m.joint_names[i] = j["name"] ? rd.string(j["name"], key + ".name") : "joint" + std::to_string(i + 1);
    const YAML::Node dh = rd.require(j, key, "dh");
    rd.check_keys(dh, key + ".dh", {"a_m", "alpha_rad", "d_m", "theta_offset_rad"});
    DhRow& row = m.dh[i];
    row.a_m = rd.number(rd.require(dh, key + ".dh", "a_m"), key + ".dh.a_m");
    row.alpha_rad = rd.number(rd.require(dh, key + ".dh", "alpha_rad"), key + ".dh.alpha_rad");
    row.d_m = rd.number(rd.require(dh, key + ".dh", "d_m"), key + ".dh.d_m");
    row.theta_offset_rad =
        dh["theta_offset_rad"] ? rd.number(dh["theta_offset_rad"], key + ".dh.theta_offset_rad") : 0.0;

    const std::string lk = key + ".limits";
    const YAML::Node lim = rd.require(j, key, "limits");
    rd.check_keys(lim, lk,
                  {"position_min_rad", "position_max_rad", "velocity_max_rad_s", "acceleration_max_rad_s2"});
    JointLimits& l = m.limits[i];
    const YAML::Node pmin = rd.require(lim, lk, "position_min_rad");
    const YAML::Node pmax = rd.require(lim, lk, "position_max_rad");
    const YAML::Node vmax = rd.require(lim, lk, "velocity_max_rad_s");
    const YAML::Node amax = rd.require(lim, lk, "acceleration_max_rad_s2");
    l.position_min_rad = rd.number(pmin, lk + ".position_min_rad");
    l.position_max_rad = rd.number(pmax, lk + ".position_max_rad");
    l.velocity_max_rad_s = rd.number(vmax, lk + ".velocity_max_rad_s");
    l.acceleration_max_rad_s2 = rd.number(amax, lk + ".acceleration_max_rad_s2");
    if (!(l.position_min_rad < l.position_max_rad))
      rd.fail(pmax, lk + ".position_max_rad", "must be > position_min_rad (" + pmin.Scalar() + ")");
    if (!(l.velocity_max_rad_s > 0.0)) rd.fail(vmax, lk + ".velocity_max_rad_s", "must be > 0");
    if (!(l.acceleration_max_rad_s2 > 0.0)) rd.fail(amax, lk + ".acceleration_max_rad_s2", "must be > 0");
  }

  // Home -------------------------------------------------------------------------------------
  const YAML::Node home = rd.require(root, "", "home");
  if (!home.IsSequence() || home.size() != joints.size())
    rd.fail_at(home.Mark(), "home",
               "must be a list of " + std::to_string(joints.size()) + " joint angles (rad)");
  m.home.resize(m.num_joints);
  for (std::size_t i = 0; i < home.size(); ++i) {
    const std::string key = "home[" + std::to_string(i) + "]";
    const double v = rd.number(home[i], key);
    const JointLimits& l = m.limits[i];
    if (v < l.position_min_rad || v > l.position_max_rad) {
      std::ostringstream os;
      os << "must lie within the position limits of joint " << (i + 1) << " [" << l.position_min_rad << ", "
         << l.position_max_rad << "]";
      rd.fail(home[i], key, os.str());
    }
    m.home(static_cast<Eigen::Index>(i)) = v;
  }

  // Capsules (true link geometry) --------------------------------------------------------------
  if (const YAML::Node caps = root["capsules"]) {
    if (!caps.IsSequence()) rd.fail(caps, "capsules", "must be a list");
    if (caps.size() > static_cast<std::size_t>(kMaxCapsules))
      rd.fail_at(caps.Mark(), "capsules", "at most " + std::to_string(kMaxCapsules) + " capsules");
    m.num_capsules = static_cast<int>(caps.size());
    for (std::size_t i = 0; i < caps.size(); ++i) {
      const std::string key = "capsules[" + std::to_string(i) + "]";
      const YAML::Node c = caps[i];
      rd.check_keys(c, key, {"link", "from", "to", "radius_m"});
      CapsuleSpec& cap = m.capsules[i];
      const YAML::Node ln = rd.require(c, key, "link");
      cap.link = rd.integer(ln, key + ".link");
      if (cap.link < 0 || cap.link > m.num_joints)
        rd.fail(ln, key + ".link", "must be 0 (base) .. " + std::to_string(m.num_joints));
      cap.from_m = rd.vec3(rd.require(c, key, "from"), key + ".from");
      cap.to_m = rd.vec3(rd.require(c, key, "to"), key + ".to");
      const YAML::Node r = rd.require(c, key, "radius_m");
      cap.radius_m = rd.number(r, key + ".radius_m");
      if (!(cap.radius_m > 0.0)) rd.fail(r, key + ".radius_m", "must be > 0");
    }
  }

  // Cylinders (Section 2.2) ----------------------------------------------------------------------
  const YAML::Node cyls = rd.require(root, "", "cylinders");
  if (!cyls.IsSequence() || cyls.size() < 1 || cyls.size() > static_cast<std::size_t>(kMaxCylinders))
    rd.fail_at(cyls.Mark(), "cylinders", "must list 1.." + std::to_string(kMaxCylinders) + " cylinders");
  m.num_cylinders = static_cast<int>(cyls.size());
  for (std::size_t i = 0; i < cyls.size(); ++i) {
    const std::string key = "cylinders[" + std::to_string(i) + "]";
    const YAML::Node c = cyls[i];
    rd.check_keys(
        c, key,
        {"name", "attached_link", "covered_links", "radius_m", "length_m", "offset", "repulsive_joints"});
    CylinderSpec& cyl = m.cylinders[i];
    cyl.name = rd.string(rd.require(c, key, "name"), key + ".name");
    for (std::size_t k = 0; k < i; ++k)
      if (m.cylinders[k].name == cyl.name) rd.fail(c["name"], key + ".name", "duplicate cylinder name");
    const YAML::Node al = rd.require(c, key, "attached_link");
    cyl.attached_link = rd.integer(al, key + ".attached_link");
    if (cyl.attached_link < 1 || cyl.attached_link > m.num_joints)
      rd.fail(al, key + ".attached_link", "must be a link 1.." + std::to_string(m.num_joints));
    const YAML::Node cov = rd.require(c, key, "covered_links");
    if (!cov.IsSequence() || cov.size() != 2)
      rd.fail(cov, key + ".covered_links", "must be [first, last] (1-based links, inclusive)");
    cyl.first_covered_link = rd.integer(cov[0], key + ".covered_links[0]");
    cyl.last_covered_link = rd.integer(cov[1], key + ".covered_links[1]");
    if (cyl.first_covered_link < 1 || cyl.last_covered_link > m.num_joints ||
        cyl.first_covered_link > cyl.last_covered_link)
      rd.fail_at(cov.Mark(), key + ".covered_links",
                 "must satisfy 1 <= first <= last <= " + std::to_string(m.num_joints));
    const YAML::Node r = rd.require(c, key, "radius_m");
    cyl.radius_m = rd.number(r, key + ".radius_m");
    if (!(cyl.radius_m > 0.0)) rd.fail(r, key + ".radius_m", "must be > 0");
    if (const YAML::Node len = c["length_m"]) {
      cyl.length_m = rd.number(len, key + ".length_m");
      if (!(cyl.length_m > 0.0)) rd.fail(len, key + ".length_m", "must be > 0");
      cyl.length_from_file = true;
    }
    if (c["offset"]) cyl.offset = rd.pose(c["offset"], key + ".offset");
    const YAML::Node rj = rd.require(c, key, "repulsive_joints");
    if (!rj.IsSequence() || rj.size() < 1)
      rd.fail(rj, key + ".repulsive_joints", "must be a non-empty list of 1-based joints");
    for (std::size_t k = 0; k < rj.size(); ++k) {
      const std::string jk = key + ".repulsive_joints[" + std::to_string(k) + "]";
      const int jn = rd.integer(rj[k], jk);
      if (jn < 1 || jn > m.num_joints)
        rd.fail(rj[k], jk, "must be a joint 1.." + std::to_string(m.num_joints));
      if (jn > cyl.last_covered_link)
        rd.fail(rj[k], jk, "joint does not move the cylinder's links (must be <= last covered link)");
      cyl.repulsive_joints[static_cast<std::size_t>(jn - 1)] = true;
    }
  }

  // Preparatory term (Section 3, eqs. 4-5) --------------------------------------------------------
  if (const YAML::Node prep = root["preparatory"]) {
    rd.check_keys(prep, "preparatory", {"vsj_joint", "vsj_cylinder", "soft_axis"});
    const YAML::Node vj = rd.require(prep, "preparatory", "vsj_joint");
    const int jn = rd.integer(vj, "preparatory.vsj_joint");
    if (jn < 1 || jn > m.num_joints)
      rd.fail(vj, "preparatory.vsj_joint", "must be a joint 1.." + std::to_string(m.num_joints));
    m.vsj_joint = jn - 1;
    const YAML::Node vc = rd.require(prep, "preparatory", "vsj_cylinder");
    const std::string cname = rd.string(vc, "preparatory.vsj_cylinder");
    for (int k = 0; k < m.num_cylinders; ++k)
      if (m.cylinders[static_cast<std::size_t>(k)].name == cname) m.vsj_cylinder = k;
    if (m.vsj_cylinder < 0) rd.fail(vc, "preparatory.vsj_cylinder", "must name one of the cylinders");
    const YAML::Node sa = rd.require(prep, "preparatory", "soft_axis");
    const Vec3 axis = rd.vec3(sa, "preparatory.soft_axis");
    if (axis.norm() < 1e-9) rd.fail_at(sa.Mark(), "preparatory.soft_axis", "must be a non-zero vector");
    m.vsj_soft_axis = axis.normalized();
  }

  // Derived: cylinder lengths at home (Section 2.2), checks at home. -----------------------------
  LinkFrames frames;
  forward_kinematics(m, m.home, frames);
  for (int k = 0; k < m.num_cylinders; ++k) {
    CylinderSpec& cyl = m.cylinders[static_cast<std::size_t>(k)];
    if (!cyl.length_from_file) {
      double len = 0.0;
      for (int l = cyl.first_covered_link; l <= cyl.last_covered_link; ++l) len += link_length(m, frames, l);
      if (!(len > 0.0))
        rd.fail_at(cyls[static_cast<std::size_t>(k)].Mark(), "cylinders[" + std::to_string(k) + "].length_m",
                   "covered links have zero length at home; give length_m");
      cyl.length_m = len;
    }
  }
  if (m.vsj_joint >= 0) {
    // V_soft must be perpendicular to the VSJ axis (Section 3): check at home in the cylinder frame.
    const Vec3 axis_cyl =
        cylinder_frame(m, frames, m.vsj_cylinder).linear().transpose() * joint_axis(m, frames, m.vsj_joint);
    if (std::abs(axis_cyl.dot(m.vsj_soft_axis)) > 1e-2)
      rd.fail_at(root["preparatory"]["soft_axis"].Mark(), "preparatory.soft_axis",
                 "must be perpendicular to the axis of the VSJ joint (|cos| <= 0.01 at home)");
  }
  return m;
}

RobotModel load_robot(const Config& config) {
  RobotModel m = load_robot(config.robot.description);
  const auto& home = config.robot.home;
  if (home.empty()) return m;
  const std::string where =
      (config.source.empty() ? std::string("(defaults)") : config.source.string()) + ": robot.home";
  if (static_cast<int>(home.size()) != m.num_joints)
    throw ConfigError(where + ": has " + std::to_string(home.size()) + " entries, robot " + m.name + " has " +
                      std::to_string(m.num_joints) + " joints");
  for (std::size_t i = 0; i < home.size(); ++i) {
    const JointLimits& l = m.limits[i];
    if (!std::isfinite(home[i]) || home[i] < l.position_min_rad || home[i] > l.position_max_rad) {
      std::ostringstream os;
      os << where << "[" << i << "] = " << home[i] << ": must be finite and within the limits of joint "
         << (i + 1) << " [" << l.position_min_rad << ", " << l.position_max_rad << "]";
      throw ConfigError(os.str());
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
