// URDF robot descriptions: general-joint kinematics (hand-computed numbers, finite differences,
// an independent orocos KDL chain built from the URDF's raw joint origins), the loader's rules
// (exact messages), capsule fitting (every vertex inside, over seeded random point sets), mesh
// formats and package:// paths (synthetic files written at test time), and the real URDFs of
// PROXGUARD_DATA against the shipped DH robot files.
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <tinyxml.h>
#include <kdl/chain.hpp>
#include <kdl/chainfksolverpos_recursive.hpp>
#include <kdl/chainjnttojacsolver.hpp>
#include <kdl/frames.hpp>
#include <kdl/jacobian.hpp>
#include <kdl/jntarray.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <ctime>
#include <fstream>
#include <map>
#include <numbers>
#include <random>
#include <sstream>
#include <string>

#include "proxguard/config/config.hpp"
#include "proxguard/control/controller.hpp"
#include "proxguard/core/error.hpp"
#include "proxguard/model/robot.hpp"
#include "proxguard/model/urdf.hpp"
#include "proxguard/perception/proximity.hpp"
#include "support/alloc_counter.hpp"
#include "support/test_support.hpp"

namespace proxguard {
namespace {

constexpr double kPi = std::numbers::pi;
namespace fs = std::filesystem;

void write(const fs::path& p, const std::string& text) {
  fs::create_directories(p.parent_path());
  std::ofstream(p) << text;
}

std::string joint(const std::string& name, const std::string& type, const std::string& parent,
                  const std::string& child, const std::string& xyz = "0 0 0",
                  const std::string& rpy = "0 0 0", const std::string& axis = "0 0 1",
                  const std::string& limit = "lower=\"-2\" upper=\"2\" velocity=\"1\"") {
  std::string s = "  <joint name=\"" + name + "\" type=\"" + type + "\">\n    <parent link=\"" + parent +
                  "\"/>\n    <child link=\"" + child + "\"/>\n    <origin xyz=\"" + xyz + "\" rpy=\"" + rpy +
                  "\"/>\n";
  if (type != "fixed") s += "    <axis xyz=\"" + axis + "\"/>\n    <limit effort=\"10\" " + limit + "/>\n";
  return s + "  </joint>\n";
}

std::string link(const std::string& name, const std::string& collision = "") {
  if (collision.empty()) return "  <link name=\"" + name + "\"/>\n";
  return "  <link name=\"" + name + "\">\n" + collision + "  </link>\n";
}

std::string robot(const std::string& body) {
  return "<?xml version=\"1.0\"?>\n<robot name=\"synth\">\n" + body + "</robot>\n";
}

std::string box_collision(const std::string& size, const std::string& xyz = "0 0 0") {
  return "    <collision>\n      <origin xyz=\"" + xyz + "\" rpy=\"0 0 0\"/>\n      <geometry><box size=\"" +
         size + "\"/></geometry>\n    </collision>\n";
}

/// A three-joint arm: revolute z at 0.3 m up, revolute y (via a fixed joint and an rpy), a
/// prismatic x, then a fixed tool link. Every link carries a box.
std::string three_joint_arm() {
  return robot(
      link("base", box_collision("0.2 0.2 0.1")) + link("l1", box_collision("0.1 0.1 0.3", "0 0 0.15")) +
      link("mid", box_collision("0.05 0.05 0.05")) + link("l2", box_collision("0.5 0.08 0.08", "0.25 0 0")) +
      link("l3", box_collision("0.3 0.05 0.05", "0.15 0 0")) + link("tool") +
      joint("j1", "revolute", "base", "l1", "0 0 0.3") +
      joint("fix", "fixed", "l1", "mid", "0 0 0.2", "0 0 0.5") +
      joint("j2", "revolute", "mid", "l2", "0.1 0 0", "1.5707963267948966 0 0", "0 0 1") +
      joint("j3", "prismatic", "l2", "l3", "0.5 0 0", "0 0 0", "1 0 0",
            "lower=\"0\" upper=\"0.4\" velocity=\"0.5\"") +
      joint("tip", "fixed", "l3", "tool", "0.3 0 0"));
}

RobotModel load_text(const std::string& urdf, const UrdfOptions& options = {}) {
  test::TempDir dir;
  const fs::path p = dir.path() / "robot.urdf";
  write(p, urdf);
  return load_urdf(p, options);
}

/// The error message of loading `urdf` (with the temporary folder replaced by "DIR").
std::string urdf_error(const std::string& urdf, const UrdfOptions& options = {},
                       const std::map<std::string, std::string>& extra_files = {}) {
  test::TempDir dir;
  const fs::path p = dir.path() / "robot.urdf";
  write(p, urdf);
  for (const auto& [name, text] : extra_files) write(dir.path() / name, text);
  try {
    (void)load_urdf(p, options);
  } catch (const ConfigError& e) {
    std::string m = e.what();
    const std::string d = dir.path().string();
    for (auto pos = m.find(d); pos != std::string::npos; pos = m.find(d)) m.replace(pos, d.size(), "DIR");
    return m;
  }
  return "(no error)";
}

JointVec random_q(const RobotModel& m, std::mt19937_64& rng) {
  JointVec q(m.num_joints);
  for (int j = 0; j < m.num_joints; ++j) {
    const auto& l = m.limits[static_cast<std::size_t>(j)];
    q(j) = std::uniform_real_distribution<double>(l.position_min_rad, l.position_max_rad)(rng);
  }
  return q;
}

double max_abs(const Eigen::MatrixXd& m) { return m.cwiseAbs().maxCoeff(); }

// ---------------------------------------------------------------------------------------------
// Kinematics of the general chain

TEST(UrdfKinematics, HandComputedThreeJointArm) {
  const RobotModel m = load_text(three_joint_arm());
  ASSERT_EQ(m.convention, DhConvention::kUrdf);
  ASSERT_EQ(m.num_joints, 3);
  EXPECT_EQ(m.joint_names[0], "j1");
  EXPECT_EQ(m.joint_names[2], "j3");
  EXPECT_EQ(m.joints[2].type, JointType::kPrismatic);
  // The fixed joint folds into j2's origin: Tz(0.2) Rz(0.5) then Tx(0.1) Rx(pi/2).
  const Iso3 expected_origin = Iso3(Eigen::Translation3d(0, 0, 0.2)) * Eigen::AngleAxisd(0.5, Vec3::UnitZ()) *
                               Eigen::Translation3d(0.1, 0, 0) * Eigen::AngleAxisd(kPi / 2, Vec3::UnitX());
  EXPECT_LT(max_abs(m.joints[1].origin.matrix() - expected_origin.matrix()), 1e-12);
  // q = (q1, q2, d): tool = Tz(0.3) Rz(q1) * origin2 * Rz(q2) * Tx(0.5) Tx(d) * Tx(0.3).
  JointVec q(3);
  q << 0.7, -0.4, 0.25;
  LinkFrames f;
  forward_kinematics(m, q, f);
  const Iso3 tool = Iso3(Eigen::Translation3d(0, 0, 0.3)) * Eigen::AngleAxisd(0.7, Vec3::UnitZ()) *
                    expected_origin * Eigen::AngleAxisd(-0.4, Vec3::UnitZ()) *
                    Eigen::Translation3d(0.5 + 0.25 + 0.3, 0, 0);
  EXPECT_LT(max_abs(f.flange.matrix() - tool.matrix()), 1e-12);
  // Hand numbers of the same chain: j2's axis is the mid frame's -y after Rx(pi/2)... computed
  // from its pieces: origin of j2 in the base = Tz(0.5) + Rz(0.7 + 0.5) * (0.1, 0, 0).
  const double c = std::cos(1.2), s = std::sin(1.2);
  EXPECT_NEAR(f.frames[2].translation().x(), 0.1 * c, 1e-12);
  EXPECT_NEAR(f.frames[2].translation().y(), 0.1 * s, 1e-12);
  EXPECT_NEAR(f.frames[2].translation().z(), 0.5, 1e-12);
  // Axis of j2: z of Rz(1.2) Rx(pi/2) = (sin(1.2), -cos(1.2), 0).
  const Vec3 a2 = joint_axis(m, f, 1);
  EXPECT_NEAR(a2.x(), s, 1e-12);
  EXPECT_NEAR(a2.y(), -c, 1e-12);
  EXPECT_NEAR(a2.z(), 0.0, 1e-12);
  EXPECT_LT((joint_origin(m, f, 1) - f.frames[2].translation()).norm(), 1e-15);
  // Prismatic column: [axis in base; 0].
  Jacobian6 j;
  flange_jacobian(m, f, j);
  const Vec3 a3 = f.frames[3].linear() * Vec3::UnitX();
  EXPECT_LT((j.col(2).head<3>() - a3).norm(), 1e-12);
  EXPECT_LT(j.col(2).tail<3>().norm(), 1e-15);
  // Revolute column 1: z x (p - o).
  const Vec3 p = f.flange.translation();
  EXPECT_LT((j.col(0).head<3>() - Vec3::UnitZ().cross(p - Vec3(0, 0, 0.3))).norm(), 1e-12);
  Jacobian3 jt;
  point_jacobian_translational(m, f, 3, p, jt);
  EXPECT_LT(max_abs(jt - j.topRows<3>()), 1e-15);
  // Link lengths: |o_{i+1} - o_i|, the last one to the flange (0.5 + 0.25 + 0.3).
  EXPECT_NEAR(link_length(m, f, 3), 0.3, 1e-12);
  EXPECT_NEAR(link_length(m, f, 2), 0.75, 1e-12);
}

TEST(UrdfKinematics, JacobianMatchesFiniteDifferences) {
  const RobotModel m = load_text(three_joint_arm());
  std::mt19937_64 rng(77);
  LinkFrames f, fp, fm;
  for (int trial = 0; trial < 50; ++trial) {
    const JointVec q = random_q(m, rng);
    forward_kinematics(m, q, f);
    Jacobian6 j;
    flange_jacobian(m, f, j);
    for (int c = 0; c < m.num_joints; ++c) {
      const double h = 1e-6;
      JointVec qp = q, qm = q;
      qp(c) += h;
      qm(c) -= h;
      forward_kinematics(m, qp, fp);
      forward_kinematics(m, qm, fm);
      const Vec3 dv = (fp.flange.translation() - fm.flange.translation()) / (2 * h);
      const Mat3 dr = (fp.flange.linear() - fm.flange.linear()) / (2 * h) * f.flange.linear().transpose();
      const Vec3 w(dr(2, 1), dr(0, 2), dr(1, 0));
      EXPECT_LT((j.col(c).head<3>() - dv).norm(), 1e-7) << "joint " << c << " trial " << trial;
      EXPECT_LT((j.col(c).tail<3>() - w).norm(), 1e-7) << "joint " << c << " trial " << trial;
    }
  }
}

TEST(UrdfKinematics, AllocationFree) {
  if (!test::kAllocCounterAvailable) GTEST_SKIP() << "allocation counter unavailable under sanitizers";
  const RobotModel m = load_text(three_joint_arm());
  JointVec q(3);
  q << 0.3, -0.2, 0.1;
  LinkFrames f;
  Jacobian6 j;
  Jacobian3 jt;
  double sink = 0.0;
  long count = 0;
  {
    test::AllocationScope scope;
    for (int k = 0; k < 100; ++k) {
      q(0) += 0.01;
      forward_kinematics(m, q, f);
      flange_jacobian(m, f, j);
      point_jacobian_translational(m, f, 2, f.frames[2].translation(), jt);
      sink += joint_axis(m, f, 2).x() + joint_origin(m, f, 1).y() + link_length(m, f, 2) +
              cylinder_frame(m, f, 0).translation().z() + capsule_in_base(m, f, 1).radius_m;
    }
    count = scope.count();
  }
  EXPECT_EQ(count, 0);
  EXPECT_TRUE(std::isfinite(sink));
}

/// An orocos KDL chain from the raw XML (TinyXML, not liburdfdom): per joint on the way from
/// `base` to `tip` one segment with the origin (KDL's RPY) and one with the joint about/along
/// its axis. Returns the chain and the segment count after each movable joint.
KDL::Chain kdl_chain(const fs::path& urdf, const std::string& base, const std::string& tip,
                     std::vector<unsigned>& movable_segments) {
  TiXmlDocument doc;
  EXPECT_TRUE(doc.LoadFile(urdf.string().c_str()));
  const auto link_of = [](const TiXmlElement* j, const char* which) {
    const TiXmlElement* e = j->FirstChildElement(which);
    const char* v = e == nullptr ? nullptr : e->Attribute("link");
    return v == nullptr ? std::string() : std::string(v);
  };
  std::map<std::string, const TiXmlElement*> parent_joint;
  for (const TiXmlElement* j = doc.RootElement()->FirstChildElement("joint"); j;
       j = j->NextSiblingElement("joint"))
    parent_joint[link_of(j, "child")] = j;
  std::vector<const TiXmlElement*> path;
  for (std::string cur = tip; cur != base;) {
    const TiXmlElement* j = parent_joint.at(cur);
    path.push_back(j);
    cur = link_of(j, "parent");
  }
  std::reverse(path.begin(), path.end());
  const auto triple = [](const TiXmlElement* e, const char* child, const char* a, KDL::Vector def) {
    const TiXmlElement* c = e->FirstChildElement(child);
    if (c == nullptr || c->Attribute(a) == nullptr) return def;
    std::istringstream in(c->Attribute(a));
    double x = 0, y = 0, z = 0;
    in >> x >> y >> z;
    return KDL::Vector(x, y, z);
  };
  KDL::Chain chain;
  for (const TiXmlElement* j : path) {
    const KDL::Vector xyz = triple(j, "origin", "xyz", KDL::Vector::Zero());
    const KDL::Vector rpy = triple(j, "origin", "rpy", KDL::Vector::Zero());
    chain.addSegment(KDL::Segment(KDL::Joint(KDL::Joint::None),
                                  KDL::Frame(KDL::Rotation::RPY(rpy.x(), rpy.y(), rpy.z()), xyz)));
    const char* type_attr = j->Attribute("type");
    const std::string type = type_attr == nullptr ? std::string() : std::string(type_attr);
    if (type == "fixed") continue;
    KDL::Vector axis = triple(j, "axis", "xyz", KDL::Vector(1, 0, 0));
    axis.Normalize();
    chain.addSegment(
        KDL::Segment(KDL::Joint(KDL::Vector::Zero(), axis,
                                type == "prismatic" ? KDL::Joint::TransAxis : KDL::Joint::RotAxis),
                     KDL::Frame::Identity()));
    movable_segments.push_back(chain.getNrOfSegments());
  }
  return chain;
}

Iso3 from_kdl(const KDL::Frame& f) {
  Iso3 t = Iso3::Identity();
  for (unsigned i = 0; i < 3; ++i) {
    for (unsigned j = 0; j < 3; ++j) t.linear()(i, j) = f.M(i, j);
    t.translation()(i) = f.p(i);
  }
  return t;
}

/// FK (every movable link frame, the tip) and the tip Jacobian against KDL at 50 seeded q.
void expect_matches_kdl(const fs::path& urdf, const UrdfOptions& options, const std::string& base,
                        const std::string& tip) {
  const RobotModel m = load_urdf(urdf, options);
  std::vector<unsigned> seg;
  const KDL::Chain chain = kdl_chain(urdf, base, tip, seg);
  ASSERT_EQ(static_cast<int>(chain.getNrOfJoints()), m.num_joints);
  KDL::ChainFkSolverPos_recursive fk(chain);
  KDL::ChainJntToJacSolver jac(chain);
  std::mt19937_64 rng(2024);
  LinkFrames f;
  for (int trial = 0; trial < 50; ++trial) {
    const JointVec q = random_q(m, rng);
    forward_kinematics(m, q, f);
    KDL::JntArray kq(static_cast<unsigned>(m.num_joints));
    for (int j = 0; j < m.num_joints; ++j) kq(static_cast<unsigned>(j)) = q(j);
    for (int i = 0; i < m.num_joints; ++i) {
      KDL::Frame kf;
      ASSERT_GE(fk.JntToCart(kq, kf, static_cast<int>(seg[static_cast<std::size_t>(i)])), 0);
      EXPECT_LT(max_abs(from_kdl(kf).matrix() - f.frames[static_cast<std::size_t>(i) + 1].matrix()), 1e-9)
          << urdf << " link " << i + 1 << " trial " << trial;
    }
    KDL::Frame kt;
    ASSERT_GE(fk.JntToCart(kq, kt), 0);
    EXPECT_LT(max_abs(from_kdl(kt).matrix() - f.flange.matrix()), 1e-9) << urdf << " tip, trial " << trial;
    KDL::Jacobian kj(static_cast<unsigned>(m.num_joints));
    ASSERT_GE(jac.JntToJac(kq, kj), 0);
    Jacobian6 j;
    flange_jacobian(m, f, j);
    EXPECT_LT(max_abs(kj.data - Eigen::MatrixXd(j)), 1e-9) << urdf << " jacobian, trial " << trial;
  }
}

TEST(UrdfKinematics, SyntheticChainMatchesKdl) {
  test::TempDir dir;
  const fs::path p = dir.path() / "arm.urdf";
  write(p, three_joint_arm());
  expect_matches_kdl(p, {}, "base", "tool");
}

// ---------------------------------------------------------------------------------------------
// Loader: limits, defaults, chain selection, overlay

TEST(UrdfLoad, LimitsAndDefaults) {
  const std::string urdf =
      robot(link("a", box_collision("0.1 0.1 0.4", "0 0 0.2")) +
            link("b", box_collision("0.1 0.1 0.4", "0 0 0.2")) +
            link("c", box_collision("0.1 0.1 0.4", "0 0 0.2")) + link("d", box_collision("0.1 0.1 0.2")) +
            joint("j1", "continuous", "a", "b", "0 0 0.4", "0 0 0", "0 0 1", "velocity=\"2\"") +
            joint("j2", "revolute", "b", "c", "0 0 0.4", "0 0 0", "0 1 0",
                  "lower=\"0.5\" upper=\"1.5\" velocity=\"3\"") +
            joint("j3", "revolute", "c", "d", "0 0 0.4", "0 0 0", "0 2 0",
                  "lower=\"-1\" upper=\"1\" velocity=\"4\""));
  const RobotModel m = load_text(urdf);
  ASSERT_EQ(m.num_joints, 3);
  EXPECT_EQ(m.name, "synth");
  EXPECT_EQ(m.joints[0].type, JointType::kContinuous);
  EXPECT_DOUBLE_EQ(m.limits[0].position_min_rad, -2 * kPi);
  EXPECT_DOUBLE_EQ(m.limits[0].position_max_rad, 2 * kPi);
  EXPECT_DOUBLE_EQ(m.limits[0].velocity_max_rad_s, 2.0);
  EXPECT_DOUBLE_EQ(m.limits[1].position_min_rad, 0.5);
  EXPECT_DOUBLE_EQ(m.limits[1].position_max_rad, 1.5);
  EXPECT_DOUBLE_EQ(m.limits[2].velocity_max_rad_s, 4.0);
  for (int i = 0; i < 3; ++i)
    EXPECT_DOUBLE_EQ(m.limits[static_cast<std::size_t>(i)].acceleration_max_rad_s2, 5.0);
  EXPECT_LT((m.joints[2].axis - Vec3::UnitY()).norm(), 1e-15);  // normalised
  // Home: zero where the range allows it, else the middle of the range.
  EXPECT_DOUBLE_EQ(m.home(0), 0.0);
  EXPECT_DOUBLE_EQ(m.home(1), 1.0);
  EXPECT_DOUBLE_EQ(m.home(2), 0.0);
  EXPECT_EQ(m.vsj_joint, -1);
  EXPECT_EQ(m.vsj_cylinder, -1);
  // Links by name; one capsule per collision element.
  ASSERT_EQ(m.num_links, 4);
  EXPECT_EQ(m.links[3].name, "d");
  EXPECT_EQ(m.links[3].moving_link, 3);
  EXPECT_EQ(m.num_capsules, 4);
  // Derived cylinders: n = 3 -> elbow e = 2: upper arm = link 1, lower arm = links 2..3.
  ASSERT_EQ(m.num_cylinders, 2);
  EXPECT_EQ(m.cylinders[0].name, "upper_arm");
  EXPECT_EQ(m.cylinders[0].first_covered_link, 1);
  EXPECT_EQ(m.cylinders[0].last_covered_link, 1);
  EXPECT_EQ(m.cylinders[1].name, "lower_arm");
  EXPECT_EQ(m.cylinders[1].attached_link, 2);
  EXPECT_EQ(m.cylinders[1].last_covered_link, 3);
  EXPECT_TRUE(m.cylinders[1].repulsive_joints[0]);
  EXPECT_TRUE(m.cylinders[1].repulsive_joints[1]);
  EXPECT_FALSE(m.cylinders[1].repulsive_joints[2]);
  // Each radius is the Section 2.2 minimal radius: every covered capsule inside at home.
  for (int k = 0; k < m.num_cylinders; ++k) {
    const CylinderSpec& c = m.cylinders[static_cast<std::size_t>(k)];
    EXPECT_DOUBLE_EQ(c.radius_m, minimal_cylinder_radius(m, k, 200, 1));
    EXPECT_GT(c.radius_m, 0.05);
    EXPECT_GT(c.length_m, 0.0);
  }
  // The lower arm runs straight up at home (j2 = 1 rad tilts it): its cylinder axis follows
  // the links from joint 2 to the flange.
  LinkFrames f;
  forward_kinematics(m, m.home, f);
  const Iso3 cf = cylinder_frame(m, f, 1);
  const Vec3 dir = (f.flange.translation() - f.frames[2].translation()).normalized();
  EXPECT_LT((cf.linear().col(2) - dir).norm(), 1e-9);
  EXPECT_NEAR(m.cylinders[1].length_m, 0.4, 1e-12);  // link 2 (0.4) + link 3 (0: flange at joint 3)
}

TEST(UrdfLoad, ChainSelection) {
  // A tree: base -> a (revolute) -> b (revolute) -> b_tool (fixed); a -> side (prismatic).
  const std::string urdf = robot(
      link("base") + link("a", box_collision("0.1 0.1 0.1")) + link("b", box_collision("0.1 0.1 0.1")) +
      link("b_tool", box_collision("0.05 0.05 0.05")) + link("side") +
      link("marker", box_collision("0.02 0.02 0.02")) + joint("ja", "revolute", "base", "a", "0 0 0.1") +
      joint("jb", "revolute", "a", "b", "0 0 0.2") + joint("jt", "fixed", "b", "b_tool", "0 0 0.1") +
      joint("js", "prismatic", "a", "side", "0.1 0 0", "0 0 0", "1 0 0",
            "lower=\"0\" upper=\"0.1\" velocity=\"1\"") +
      joint("jm", "fixed", "a", "marker", "0 0.1 0"));
  RobotModel m = load_text(urdf);
  // Default: most movable joints (2 either way), then most links (b_tool: 4), so the tip is b_tool.
  EXPECT_EQ(m.num_joints, 2);
  EXPECT_EQ(m.joint_names[1], "jb");
  EXPECT_NEAR(m.flange.translation().z(), 0.1, 1e-15);
  // Links: the chain and the ones fixed to it (marker on a), not side (movable, off the chain).
  std::vector<std::string> names;
  for (int i = 0; i < m.num_links; ++i) names.push_back(m.links[static_cast<std::size_t>(i)].name);
  EXPECT_THAT(names, ::testing::ElementsAre("base", "a", "marker", "b", "b_tool"));
  EXPECT_EQ(m.num_capsules, 4);
  UrdfOptions o;
  o.tip_link = "side";
  m = load_text(urdf, o);
  EXPECT_EQ(m.num_joints, 2);
  EXPECT_EQ(m.joints[1].type, JointType::kPrismatic);
  o.base_link = "a";
  o.tip_link = "b";
  m = load_text(urdf, o);
  EXPECT_EQ(m.num_joints, 1);
  EXPECT_EQ(m.joint_names[0], "jb");
}

TEST(UrdfLoad, Overlay) {
  test::TempDir dir;
  write(dir.path() / "arm.urdf", three_joint_arm());
  // Found next to the URDF by its stem.
  write(dir.path() / "arm.overlay.yaml",
        "home: [0.1, -0.2, 0.05]\n"
        "acceleration_max: [1, 2, 3]\n"
        "tool: {xyz: [0, 0, 0.1]}\n"
        "flange: {xyz: [0.01, 0, 0]}\n"
        "capsule_padding_m: 0.01\n"
        "cylinders:\n"
        "  - {name: arm, attached_link: 2, covered_links: [2, 3], radius_m: 0.3, repulsive_joints: [1, 2]}\n"
        "preparatory: {vsj_joint: 2, vsj_cylinder: arm, soft_axis: [1, 0, 0]}\n");
  const RobotModel m = load_urdf(dir.path() / "arm.urdf");
  EXPECT_DOUBLE_EQ(m.home(1), -0.2);
  EXPECT_DOUBLE_EQ(m.limits[2].acceleration_max_rad_s2, 3.0);
  EXPECT_NEAR(m.flange.translation().x(), 0.31, 1e-15);  // tip link (0.3) then the overlay's flange
  EXPECT_NEAR(m.tool.translation().z(), 0.1, 1e-15);
  ASSERT_EQ(m.num_cylinders, 1);
  EXPECT_EQ(m.vsj_joint, 1);
  EXPECT_EQ(m.vsj_cylinder, 0);
  // Padding: the same arm without an overlay has capsules 0.01 m thinner.
  UrdfOptions none;
  none.overlay = dir.path() / "empty.yaml";
  write(none.overlay, "");
  const RobotModel bare = load_urdf(dir.path() / "arm.urdf", none);
  ASSERT_EQ(bare.num_capsules, m.num_capsules);
  for (int k = 0; k < m.num_capsules; ++k)
    EXPECT_NEAR(m.capsules[static_cast<std::size_t>(k)].radius_m -
                    bare.capsules[static_cast<std::size_t>(k)].radius_m,
                0.01, 1e-12);
  // A single acceleration for every joint; overlay errors in the robot YAML format.
  UrdfOptions o;
  o.overlay = dir.path() / "o2.yaml";
  write(o.overlay, "acceleration_max: 7\n");
  EXPECT_DOUBLE_EQ(load_urdf(dir.path() / "arm.urdf", o).limits[0].acceleration_max_rad_s2, 7.0);
  const auto overlay_error = [&](const std::string& text) {
    write(o.overlay, text);
    try {
      (void)load_urdf(dir.path() / "arm.urdf", o);
    } catch (const ConfigError& e) {
      std::string s = e.what();
      return s.substr(s.find("o2.yaml"));
    }
    return std::string("(no error)");
  };
  EXPECT_EQ(overlay_error("acceleration_max: [1, 2]\n"),
            "o2.yaml:1:19: acceleration_max: must be a list of 3 accelerations (rad/s^2, m/s^2 for prismatic "
            "joints) (got a list of 2)");
  EXPECT_EQ(overlay_error("home: [0, 0, 0.9]\n"),
            "o2.yaml:1:14: home[2]: must lie within the position limits of joint 3 [0, 0.4] (got 0.9)");
  EXPECT_EQ(overlay_error("colour: red\n"),
            "o2.yaml:1:1: colour: unknown key (allowed: home, base, flange, tool, capsule_padding_m, "
            "velocity_max, acceleration_max, cylinders, preparatory)");
  write(o.overlay, "velocity_max: [0.1, 0.2, 0.3]\n");
  EXPECT_DOUBLE_EQ(load_urdf(dir.path() / "arm.urdf", o).limits[2].velocity_max_rad_s, 0.3);
  EXPECT_EQ(overlay_error("velocity_max: 0\n"), "o2.yaml:1:15: velocity_max: must be > 0 (got 0)");
}

TEST(UrdfLoad, ConfigKeysChooseTheChain) {
  test::TempDir dir;
  write(dir.path() / "robots" / "arm.urdf", three_joint_arm());
  write(dir.path() / "proxguard.yaml",
        "robot:\n  description: robots/arm.urdf\n  base_link: mid\n  tip_link: l3\n  package_paths: [meshes, "
        "/opt/x]\n");
  const Config c = load_config(dir.path() / "proxguard.yaml");
  EXPECT_EQ(c.robot.tip_link, "l3");
  ASSERT_EQ(c.robot.package_paths.size(), 2U);
  EXPECT_EQ(c.robot.package_paths[0], (dir.path() / "meshes").lexically_normal());
  const RobotModel m = load_robot(c);
  EXPECT_EQ(m.num_joints, 2);
  EXPECT_EQ(m.joint_names[0], "j2");
  // A missing tip names the key where it was set.
  try {
    (void)load_robot(load_config(dir.path() / "proxguard.yaml", {parse_override("robot.tip_link=nope")}));
    FAIL();
  } catch (const ConfigError& e) {
    EXPECT_EQ(std::string(e.what()), "--set robot.tip_link=nope: robot.tip_link: no link \"nope\" in " +
                                         (dir.path() / "robots" / "arm.urdf").string());
  }
}

// ---------------------------------------------------------------------------------------------
// Loader errors: "<file>:<line>: <element>: <rule> (got <value>)"

TEST(UrdfLoad, Errors) {
  const std::string arm = three_joint_arm();
  EXPECT_EQ(urdf_error(arm), "(no error)");
  // Broken XML (TinyXML's message, with line and column).
  EXPECT_EQ(urdf_error("<robot name=\"x\">\n  <link name=\"a\">\n</robot>\n"),
            "DIR/robot.urdf:3:1: XML syntax error: Error reading end tag.");
  EXPECT_EQ(urdf_error("<?xml version=\"1.0\"?>\n<model/>\n"),
            "DIR/robot.urdf:2: <robot>: the root element must be <robot> (got <model>)");
  // Unknown joint type.
  EXPECT_EQ(
      urdf_error(robot(link("a") + link("b") + joint("j", "screw", "a", "b"))),
      "DIR/robot.urdf:5: joint \"j\": unknown joint type (revolute, continuous, prismatic, fixed, floating, "
      "planar) (got \"screw\")");
  // NaN origin.
  EXPECT_EQ(urdf_error(robot(link("a") + link("b") + joint("j", "revolute", "a", "b", "0 nan 0"))),
            "DIR/robot.urdf:8: joint \"j\" origin xyz: must be 3 finite numbers (got \"0 nan 0\")");
  EXPECT_EQ(
      urdf_error(robot(link("a") + link("b") + joint("j", "revolute", "a", "b", "0 0 0", "0 0 0", "0 0 0"))),
      "DIR/robot.urdf:9: joint \"j\" axis xyz: must be a non-zero vector (got \"0 0 0\")");
  EXPECT_EQ(urdf_error(robot(link("a") + link("b") +
                             joint("j", "revolute", "a", "b", "0 0 0", "0 0 0", "0 0 1",
                                   "lower=\"1\" upper=\"-1\" velocity=\"1\""))),
            "DIR/robot.urdf:10: joint \"j\" limit: lower must be < upper (got lower 1, upper -1)");
  EXPECT_EQ(urdf_error(robot(link("a") + link("b") +
                             joint("j", "revolute", "a", "b", "0 0 0", "0 0 0", "0 0 1",
                                   "lower=\"-1\" upper=\"1\" velocity=\"0\""))),
            "DIR/robot.urdf:10: joint \"j\" limit velocity: must be > 0 (got \"0\")");
  // Missing links, two parents, a cycle.
  EXPECT_EQ(urdf_error(robot(link("a") + joint("j", "revolute", "a", "ghost"))),
            "DIR/robot.urdf:6: joint \"j\": child link does not exist (got \"ghost\")");
  EXPECT_EQ(urdf_error(robot(link("a") + link("b") + link("c") + joint("j1", "fixed", "a", "c") +
                             joint("j2", "fixed", "b", "c"))),
            "DIR/robot.urdf:11: joint \"j2\": child link already has the parent joint \"j1\" (got \"c\")");
  EXPECT_EQ(urdf_error(robot(link("r") + link("a") + link("b") + joint("ra", "revolute", "r", "a") +
                             joint("ab", "revolute", "a", "b") +
                             joint("ba", "revolute", "b", "a", "0 0 0", "0 0 0", "0 0 1"))),
            "DIR/robot.urdf:20: joint \"ba\": child link already has the parent joint \"ra\" (got \"a\")");
  EXPECT_EQ(urdf_error(robot(link("r") + link("a") + link("b") + joint("ab", "revolute", "a", "b") +
                             joint("ba", "revolute", "b", "a"))),
            "DIR/robot.urdf:13: joint \"ba\": the links form a cycle (a -> b -> a)");
  // Chain selection.
  UrdfOptions o;
  o.tip_link = "nope";
  EXPECT_EQ(urdf_error(arm, o), "DIR/robot.urdf: robot.tip_link: no link \"nope\" in DIR/robot.urdf");
  o.tip_link.clear();
  o.base_link = "nope";
  EXPECT_EQ(urdf_error(arm, o), "DIR/robot.urdf: robot.base_link: no link \"nope\" in DIR/robot.urdf");
  o.base_link = "l2";
  o.tip_link = "l1";
  o.tip_link_where = "proxguard.yaml:3:13";
  EXPECT_EQ(urdf_error(arm, o),
            "proxguard.yaml:3:13: robot.tip_link: link \"l1\" is not below the base link \"l2\"");
  o.base_link = "l3";
  o.tip_link = "tool";
  EXPECT_EQ(urdf_error(arm, o),
            "proxguard.yaml:3:13: robot.tip_link: the chain from \"l3\" to \"tool\" has no movable joint");
  EXPECT_EQ(urdf_error(robot(link("a") + link("b") + joint("j", "fixed", "a", "b"))),
            "DIR/robot.urdf: robot.tip_link: the chain from \"a\" to \"b\" has no movable joint");
  std::string nine = link("l0");
  for (int i = 1; i <= 9; ++i)
    nine += link("l" + std::to_string(i)) +
            joint("j" + std::to_string(i), "revolute", "l" + std::to_string(i - 1), "l" + std::to_string(i));
  EXPECT_EQ(
      urdf_error(robot(nine)),
      "DIR/robot.urdf: robot.tip_link: the chain from \"l0\" to \"l9\" has 9 movable joints (at most 8)");
  EXPECT_EQ(urdf_error(robot(link("a") + link("b") + joint("j", "floating", "a", "b"))),
            "DIR/robot.urdf:5: joint \"j\": type floating cannot be part of the chain (revolute, continuous, "
            "prismatic, fixed)");
  // Meshes.
  const auto mesh_link = [](const std::string& file, const std::string& extra = "") {
    return "  <link name=\"b\">\n    <collision>\n      <geometry><mesh filename=\"" + file + "\"" + extra +
           "/></geometry>\n    </collision>\n  </link>\n";
  };
  const std::string j = joint("j", "revolute", "a", "b");
  EXPECT_EQ(urdf_error(robot(link("a") + mesh_link("meshes/missing.stl") + j)),
            "DIR/robot.urdf:5: link \"b\" collision[0]: mesh not found (tried DIR/meshes/missing.stl) (got "
            "\"meshes/missing.stl\")");
  EXPECT_EQ(urdf_error(robot(link("a") + mesh_link("package://pkg/m/missing.obj") + j)),
            "DIR/robot.urdf:5: link \"b\" collision[0]: mesh not found (tried DIR/pkg/m/missing.obj, "
            "DIR/m/missing.obj, " +
                fs::temp_directory_path().string() + "/pkg/m/missing.obj, " +
                fs::temp_directory_path().string() + "/m/missing.obj) (got \"package://pkg/m/missing.obj\")");
  EXPECT_EQ(
      urdf_error(robot(link("a") + mesh_link("meshes/part.ply") + j), {}, {{"meshes/part.ply", "ply\n"}}),
      "DIR/robot.urdf:5: link \"b\" collision[0]: unsupported mesh format (STL, OBJ and DAE are read) (got "
      "\"meshes/part.ply\")");
  EXPECT_EQ(urdf_error(robot(link("a") + mesh_link("meshes/bad.stl") + j), {},
                       {{"meshes/bad.stl", "solid x\nbroken\n"}}),
            "DIR/robot.urdf:5: link \"b\" collision[0]: mesh DIR/meshes/bad.stl has no vertices");
  // urdfdom's own rules come through with its message.
  EXPECT_EQ(
      urdf_error(robot(link("a") +
                       "  <link name=\"b\">\n    <collision>\n      <geometry><box/></geometry>\n"
                       "    </collision>\n  </link>\n" +
                       j)),
      "DIR/robot.urdf:4: link \"b\": liburdfdom read 0 of its 1 <collision> elements; Box shape has no size "
      "attribute; Could not parse collision element for Link [b]");
  // Missing file.
  EXPECT_EQ(urdf_error("", {}, {}).rfind("DIR/robot.urdf:", 0), 0U);
  try {
    (void)load_robot(fs::path("/nonexistent/robot.urdf"));
    FAIL();
  } catch (const ConfigError& e) {
    EXPECT_EQ(std::string(e.what()),
              "/nonexistent/robot.urdf: cannot read robot description (No such file or directory)");
  }
}

// ---------------------------------------------------------------------------------------------
// Capsules and meshes

double segment_distance(const Vec3& p, const Vec3& a, const Vec3& b) {
  const Vec3 ab = b - a;
  const double l2 = ab.squaredNorm();
  const double t = l2 > 0 ? std::clamp((p - a).dot(ab) / l2, 0.0, 1.0) : 0.0;
  return (p - (a + t * ab)).norm();
}

TEST(CapsuleFit, EveryPointInsideOverRandomSets) {
  std::mt19937_64 rng(99);
  std::normal_distribution<double> n(0.0, 1.0);
  std::uniform_real_distribution<double> u(0.01, 1.0);
  for (int trial = 0; trial < 200; ++trial) {
    const Vec3 scale(u(rng), u(rng), u(rng));
    const Mat3 rot = Eigen::Quaterniond(n(rng), n(rng), n(rng), n(rng)).normalized().toRotationMatrix();
    const Vec3 shift(n(rng), n(rng), n(rng));
    std::vector<Vec3> pts;
    const int count = 1 + trial % 60;
    for (int i = 0; i < count; ++i)
      pts.push_back(rot * Vec3(n(rng), n(rng), n(rng)).cwiseProduct(scale) + shift);
    const FittedCapsule c = fit_capsule(pts);
    double worst = 0.0;
    for (const Vec3& p : pts) worst = std::max(worst, segment_distance(p, c.from_m, c.to_m) - c.radius_m);
    EXPECT_LE(worst, 1e-12) << "trial " << trial;
    // Tight: some point touches the surface.
    double touch = HUGE_VAL;
    for (const Vec3& p : pts) touch = std::min(touch, c.radius_m - segment_distance(p, c.from_m, c.to_m));
    EXPECT_LT(touch, 1e-9) << "trial " << trial;
  }
}

TEST(CapsuleFit, HandComputedRod) {
  // Points on two rings of radius 0.1 at z = 0 and z = 1 (a rod along z): the axis is z, the
  // radius 0.1, and the ends pull in to z = 0 and z = 1 exactly (the ring points are radial).
  std::vector<Vec3> pts;
  for (int k = 0; k < 12; ++k) {
    const double a = 2 * kPi * k / 12;
    pts.emplace_back(0.1 * std::cos(a), 0.1 * std::sin(a), 0.0);
    pts.emplace_back(0.1 * std::cos(a), 0.1 * std::sin(a), 1.0);
  }
  const FittedCapsule c = fit_capsule(pts);
  EXPECT_NEAR(c.radius_m, 0.1, 1e-12);
  EXPECT_NEAR(std::min(c.from_m.z(), c.to_m.z()), 0.0, 1e-12);
  EXPECT_NEAR(std::max(c.from_m.z(), c.to_m.z()), 1.0, 1e-12);
  EXPECT_NEAR(c.from_m.head<2>().norm(), 0.0, 1e-12);
  // One point: a sphere of radius 0 at it.
  const FittedCapsule one = fit_capsule({Vec3(1, 2, 3)});
  EXPECT_EQ(one.radius_m, 0.0);
  EXPECT_EQ(one.from_m, Vec3(1, 2, 3));
}

std::string ascii_stl_box(double sx, double sy, double sz) {
  // 12 triangles of an axis-aligned box centred at the origin (normals left zero).
  std::ostringstream os;
  os << "solid box\n";
  const double x = sx / 2, y = sy / 2, z = sz / 2;
  const Vec3 v[8] = {{-x, -y, -z}, {x, -y, -z}, {x, y, -z}, {-x, y, -z},
                     {-x, -y, z},  {x, -y, z},  {x, y, z},  {-x, y, z}};
  const int f[12][3] = {{0, 2, 1}, {0, 3, 2}, {4, 5, 6}, {4, 6, 7}, {0, 1, 5}, {0, 5, 4},
                        {2, 3, 7}, {2, 7, 6}, {1, 2, 6}, {1, 6, 5}, {0, 4, 7}, {0, 7, 3}};
  for (const auto& t : f) {
    os << " facet normal 0 0 0\n  outer loop\n";
    for (int k : t) os << "   vertex " << v[k].x() << " " << v[k].y() << " " << v[k].z() << "\n";
    os << "  endloop\n endfacet\n";
  }
  os << "endsolid box\n";
  return os.str();
}

std::string obj_box(double sx, double sy, double sz) {
  std::ostringstream os;
  const double x = sx / 2, y = sy / 2, z = sz / 2;
  for (int c = 0; c < 8; ++c)
    os << "v " << (c & 1 ? x : -x) << " " << (c & 2 ? y : -y) << " " << (c & 4 ? z : -z) << "\n";
  os << "f 1 3 2\nf 2 3 4\nf 5 6 8\nf 5 8 7\nf 1 2 6\nf 1 6 5\nf 3 7 8\nf 3 8 4\nf 1 5 7\nf 1 7 3\nf 2 4 "
        "8\nf 2 8 6\n";
  return os.str();
}

TEST(UrdfMeshes, StlObjDaeAndPrimitivesBecomeCapsules) {
  test::TempDir dir;
  // A long box along x, 1.0 x 0.1 x 0.1: the capsule axis is x, radius sqrt(0.05^2 + 0.05^2),
  // the ends pulled in by that radius (the corners are at the radius from the axis).
  write(dir.path() / "meshes" / "rod.stl", ascii_stl_box(1.0, 0.1, 0.1));
  write(dir.path() / "pkgroot" / "arm_description" / "meshes" / "rod.obj", obj_box(1.0, 0.1, 0.1));
  write(dir.path() / "meshes" / "rod.dae",
        "<?xml version=\"1.0\" encoding=\"utf-8\"?>\n"
        "<COLLADA xmlns=\"http://www.collada.org/2005/11/COLLADASchema\" version=\"1.4.1\">\n"
        "  <asset><unit meter=\"0.01\" name=\"centimeter\"/><up_axis>Z_UP</up_axis></asset>\n"
        "  <library_geometries><geometry id=\"g\"><mesh>\n"
        "    <source id=\"p\"><float_array id=\"pa\" count=\"9\">0 0 0 100 0 0 0 10 0</float_array>\n"
        "      <technique_common><accessor source=\"#pa\" count=\"3\" stride=\"3\">\n"
        "        <param name=\"X\" type=\"float\"/><param name=\"Y\" type=\"float\"/><param name=\"Z\" "
        "type=\"float\"/>\n"
        "      </accessor></technique_common></source>\n"
        "    <vertices id=\"v\"><input semantic=\"POSITION\" source=\"#p\"/></vertices>\n"
        "    <triangles count=\"1\"><input semantic=\"VERTEX\" source=\"#v\" offset=\"0\"/><p>0 1 "
        "2</p></triangles>\n"
        "  </mesh></geometry></library_geometries>\n"
        "  <library_visual_scenes><visual_scene id=\"s\"><node id=\"n\">\n"
        "    <instance_geometry url=\"#g\"/></node></visual_scene></library_visual_scenes>\n"
        "  <scene><instance_visual_scene url=\"#s\"/></scene>\n"
        "</COLLADA>\n");
  const auto col = [](const std::string& geometry, const std::string& xyz = "0 0 0") {
    return "    <collision>\n      <origin xyz=\"" + xyz + "\" rpy=\"0 0 0\"/>\n      <geometry>" + geometry +
           "</geometry>\n    </collision>\n";
  };
  const std::string urdf = robot(
      link("base", col("<mesh filename=\"meshes/rod.stl\"/>", "0 0 1")) +
      link("b", col("<mesh filename=\"package://arm_description/meshes/rod.obj\" scale=\"2 1 1\"/>") +
                    col("<cylinder radius=\"0.2\" length=\"0.6\"/>", "0 0 0.5") +
                    col("<sphere radius=\"0.3\"/>", "1 2 3") + col("<mesh filename=\"meshes/rod.dae\"/>")) +
      joint("j", "revolute", "base", "b", "0 0 0.5", "0 0 1.5707963267948966"));
  write(dir.path() / "arm.urdf", urdf);
  UrdfOptions o;
  o.package_paths = {dir.path() / "nowhere", dir.path() / "pkgroot"};
  const RobotModel m = load_urdf(dir.path() / "arm.urdf", o);
  ASSERT_EQ(m.num_capsules, 5);
  const double r = std::hypot(0.05, 0.05);  // to 1e-8: assimp keeps vertices as float
  const CapsuleSpec& stl = m.capsules[0];
  EXPECT_EQ(stl.link, 0);
  EXPECT_NEAR(stl.radius_m, r, 1e-8);
  // Every corner is at the radius from the axis, so the ends cannot be pulled in: length 1.
  EXPECT_NEAR(std::abs(stl.to_m.x() - stl.from_m.x()), 1.0, 1e-7);
  EXPECT_NEAR(0.5 * (stl.from_m + stl.to_m).z(), 1.0, 1e-9);  // the collision origin
  // package:// resolved against the second root; scale 2 along x doubles the length.
  const CapsuleSpec& obj = m.capsules[1];
  EXPECT_EQ(obj.link, 1);
  EXPECT_NEAR(obj.radius_m, r, 1e-8);
  EXPECT_NEAR((obj.to_m - obj.from_m).norm(), 2.0, 1e-7);
  const CapsuleSpec& cyl = m.capsules[2];
  EXPECT_NEAR(cyl.radius_m, 0.2, 1e-15);
  EXPECT_NEAR((cyl.from_m - Vec3(0, 0, 0.2)).norm(), 0.0, 1e-15);
  EXPECT_NEAR((cyl.to_m - Vec3(0, 0, 0.8)).norm(), 0.0, 1e-15);
  const CapsuleSpec& sph = m.capsules[3];
  EXPECT_NEAR(sph.radius_m, 0.3, 1e-15);
  EXPECT_EQ(sph.from_m, Vec3(1, 2, 3));
  // The DAE element's capsule holds its triangle (1 m along x, 0.1 m along y, in metres).
  const CapsuleSpec& dae_cap = m.capsules[4];
  for (const Vec3& v : {Vec3(0, 0, 0), Vec3(1, 0, 0), Vec3(0, 0.1, 0)})
    EXPECT_LE(segment_distance(v, dae_cap.from_m, dae_cap.to_m), dae_cap.radius_m + 1e-7) << v.transpose();
  EXPECT_GT((dae_cap.to_m - dae_cap.from_m).norm(), 0.5);  // along the 1 m side, not a sphere
  // DAE: unit centimetre applied (100 cm = 1 m), Z_UP kept: the triangle spans 1 m along x.
  const std::vector<Vec3> dae = load_mesh_vertices(dir.path() / "meshes" / "rod.dae", "dae");
  ASSERT_EQ(dae.size(), 3U);
  double xmax = 0, ymax = 0;
  for (const Vec3& v : dae) {
    xmax = std::max(xmax, v.x());
    ymax = std::max(ymax, v.y());
    EXPECT_NEAR(v.z(), 0.0, 1e-12);
  }
  EXPECT_NEAR(xmax, 1.0, 1e-6);
  EXPECT_NEAR(ymax, 0.1, 1e-6);
}

// ---------------------------------------------------------------------------------------------
// The real URDFs of PROXGUARD_DATA

/// Every vertex of every collision mesh of `urdf` (read again, transformed by the test from the
/// raw XML) lies inside the capsule fitted to it.
TEST(UrdfRealRobots, CapsulesContainEveryMeshVertex) {
  PROXGUARD_REQUIRE_DATA(urdf, "robots/kuka-iiwa/model.urdf");
  const RobotModel m = load_urdf(urdf);
  ASSERT_EQ(m.num_capsules, 8);
  LinkFrames f;
  forward_kinematics(m, m.home, f);
  for (int i = 0; i <= 7; ++i) {
    const std::vector<Vec3> v =
        load_mesh_vertices(urdf.parent_path() / "meshes" / ("link_" + std::to_string(i) + ".stl"), "test");
    const CapsuleSpec& c = m.capsules[static_cast<std::size_t>(i)];
    ASSERT_EQ(c.link, i);  // collision origins are zero in this URDF
    double worst = 0.0;
    for (const Vec3& p : v) worst = std::max(worst, segment_distance(p, c.from_m, c.to_m) - c.radius_m);
    EXPECT_LE(worst, 1e-12) << "link " << i;
    EXPECT_LT(c.radius_m, 0.2) << "link " << i;
  }
}

TEST(UrdfRealRobots, LoadTimeWithMeshes) {
  PROXGUARD_REQUIRE_DATA(urdf, "robots/kuka-iiwa/model.urdf");
  const std::clock_t c0 = std::clock();
  const auto t0 = std::chrono::steady_clock::now();
  const RobotModel m = load_urdf(urdf);
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  const double cpu = static_cast<double>(std::clock() - c0) / CLOCKS_PER_SEC;
  RecordProperty("load_wall_s", std::to_string(wall));
  RecordProperty("load_cpu_s", std::to_string(cpu));
  std::printf("iiwa URDF with 8 meshes: %.3f s wall, %.3f s CPU\n", wall, cpu);
  EXPECT_EQ(m.num_joints, 7);
  EXPECT_LT(cpu, 1.0);
}

TEST(UrdfRealRobots, IiwaAndPandaMatchKdl) {
  PROXGUARD_REQUIRE_DATA(iiwa, "robots/kuka-iiwa/model.urdf");
  expect_matches_kdl(iiwa, {}, "lbr_iiwa_link_0", "lbr_iiwa_link_7");
  PROXGUARD_REQUIRE_DATA(panda, "robots/franka-panda/panda.urdf");
  UrdfOptions o;
  o.tip_link = "panda_hand";
  expect_matches_kdl(panda, o, "panda_link0", "panda_hand");
  PROXGUARD_REQUIRE_DATA(widowx, "robots/widowx/widowx.urdf");
  const RobotModel w = load_urdf(widowx);
  EXPECT_GE(w.num_joints, 5);
}

/// The URDF chain against a DH robot file: the same flange pose up to a constant transform C
/// (dh_flange = urdf_flange * C, found at q = 0), the same joint axis lines (direction and a
/// point on the line), the same flange Jacobian, at 50 seeded random joint vectors.
void expect_matches_dh(const RobotModel& urdf, const RobotModel& dh, Iso3& c_out) {
  ASSERT_EQ(urdf.num_joints, dh.num_joints);
  LinkFrames fu, fd;
  forward_kinematics(urdf, JointVec::Zero(urdf.num_joints), fu);
  forward_kinematics(dh, JointVec::Zero(dh.num_joints), fd);
  const Iso3 c = fu.flange.inverse() * fd.flange;
  c_out = c;
  std::mt19937_64 rng(50);
  for (int trial = 0; trial < 50; ++trial) {
    const JointVec q = random_q(dh, rng);
    forward_kinematics(urdf, q, fu);
    forward_kinematics(dh, q, fd);
    EXPECT_LT(max_abs((fu.flange * c).matrix() - fd.flange.matrix()), 1e-9) << "trial " << trial;
    for (int j = 0; j < dh.num_joints; ++j) {
      const Vec3 au = joint_axis(urdf, fu, j), ad = joint_axis(dh, fd, j);
      EXPECT_LT((au - ad).norm(), 1e-9) << "axis " << j << " trial " << trial;
      const Vec3 d = joint_origin(urdf, fu, j) - joint_origin(dh, fd, j);
      EXPECT_LT((d - d.dot(ad) * ad).norm(), 1e-9) << "axis point " << j << " trial " << trial;
    }
    // The Jacobian of the DH flange point, with the URDF model.
    Jacobian6 ju, jd;
    point_jacobian(urdf, fu, urdf.num_joints, fd.flange.translation(), ju);
    flange_jacobian(dh, fd, jd);
    EXPECT_LT(max_abs(ju - jd), 1e-9) << "trial " << trial;
  }
}

TEST(UrdfRealRobots, IiwaMatchesTheDhChain) {
  PROXGUARD_REQUIRE_DATA(urdf, "robots/kuka-iiwa/model.urdf");
  const RobotModel u = load_urdf(urdf);
  const RobotModel d = load_robot(test::source_dir() / "config" / "robots" / "iiwa14.yaml");
  Iso3 c;
  expect_matches_dh(u, d, c);
  // The DH flange is 0.045 m further along z7 (d7 = 0.126 = 0.081 + 0.045), same orientation.
  EXPECT_LT(max_abs(c.matrix() - Iso3(Eigen::Translation3d(0, 0, 0.045)).matrix()), 1e-9) << c.matrix();
}

TEST(UrdfRealRobots, PandaMatchesTheModifiedDhChain) {
  PROXGUARD_REQUIRE_DATA(urdf, "robots/franka-panda/panda.urdf");
  UrdfOptions o;
  o.tip_link = "panda_link8";
  const RobotModel u = load_urdf(urdf, o);
  const RobotModel d = load_robot(test::source_dir() / "config" / "robots" / "panda.yaml");
  Iso3 c;
  expect_matches_dh(u, d, c);
  // panda_link8 is Franka's flange (d = 0.107 m): no constant transform left.
  EXPECT_LT(max_abs(c.matrix() - Mat4::Identity()), 1e-9) << c.matrix();
  // Link frames coincide with the modified DH frames one for one.
  LinkFrames fu, fd;
  const JointVec q = d.home;
  forward_kinematics(u, q, fu);
  forward_kinematics(d, q, fd);
  for (int i = 0; i <= 7; ++i)
    EXPECT_LT(max_abs(fu.frames[static_cast<std::size_t>(i)].matrix() -
                      fd.frames[static_cast<std::size_t>(i)].matrix()),
              1e-9)
        << "frame " << i;
  // The default chain of the Panda ends in a finger (8 movable joints: most joints wins).
  EXPECT_EQ(load_urdf(urdf).num_joints, 8);
}

TEST(UrdfRealRobots, IiwaConfigWithOverlay) {
  PROXGUARD_REQUIRE_DATA(urdf, "robots/kuka-iiwa/model.urdf");
  const Config c = load_config(test::source_dir() / "config" / "proxguard-iiwa.yaml",
                               {parse_override("robot.description=" + urdf.string())});
  const RobotModel u = load_robot(c);
  const RobotModel d = load_robot(test::source_dir() / "config" / "robots" / "iiwa14.yaml");
  EXPECT_EQ(u.num_joints, 7);
  EXPECT_EQ(u.vsj_joint, 1);
  EXPECT_EQ(u.num_cylinders, 2);
  for (int j = 0; j < 7; ++j) {
    const auto k = static_cast<std::size_t>(j);
    EXPECT_DOUBLE_EQ(u.limits[k].velocity_max_rad_s, d.limits[k].velocity_max_rad_s) << j;
    EXPECT_DOUBLE_EQ(u.limits[k].acceleration_max_rad_s2, d.limits[k].acceleration_max_rad_s2) << j;
    EXPECT_DOUBLE_EQ(u.home(j), d.home(j)) << j;
  }
  // The overlay's flange and tool make the URDF's flange and tool the DH file's.
  LinkFrames fu, fd;
  forward_kinematics(u, u.home, fu);
  forward_kinematics(d, d.home, fd);
  EXPECT_LT(max_abs(fu.flange.matrix() - fd.flange.matrix()), 1e-9);
  EXPECT_LT(max_abs(fu.tool.matrix() - fd.tool.matrix()), 1e-9);
  // Every derived radius is inside the sensing range, and the controller takes the model.
  for (int k = 0; k < u.num_cylinders; ++k)
    EXPECT_LT(u.cylinders[static_cast<std::size_t>(k)].radius_m, c.perception.sensing_range_m);
  EXPECT_NO_THROW(Controller(u, c.control));
}

TEST(UrdfRealRobots, ControllerRunsWithoutVsj) {
  PROXGUARD_REQUIRE_DATA(urdf, "robots/kuka-iiwa/model.urdf");
  UrdfOptions o;
  test::TempDir dir;
  o.overlay = dir.path() / "empty.yaml";
  write(o.overlay, "home: [0, 0.5, 0, -1.4, 0, 0.8, 0]\n");
  const RobotModel m = load_urdf(urdf, o);
  ASSERT_EQ(m.vsj_joint, -1);
  ControlConfig cc;
  cc.task_constraint = false;  // this home does not hold the tool upright (eqs. 6-8 would move it)
  Controller ctrl(m, cc);
  ControllerOutput out;
  ProximitySummary s;
  s.num_cylinders = m.num_cylinders;
  JointVec q = m.home;
  ASSERT_TRUE(ctrl.reset(q));
  for (int k = 0; k < 10; ++k) {
    ASSERT_NE(ctrl.step(s, q, 0.033, out), ControllerStatus::kBadInput);
    q = out.q_command;
  }
  EXPECT_LT((q - m.home).cwiseAbs().maxCoeff(), 1e-6);
  // An obstacle beside the lower arm pushes it away; the preparatory term stays off.
  LinkFrames f;
  forward_kinematics(m, q, f);
  const Iso3 cf = cylinder_frame(m, f, 1);
  const Vec3 axis_point = cf * Vec3(0, 0, 0.2);
  const Vec3 side = cf.linear().col(0);
  CylinderProximity& cp = s.cylinders[1];
  cp.obstacle_points = 100;
  cp.obstacle_area_m2 = 0.01;
  cp.min_distance_m = 0.05;
  cp.min_point = axis_point + (m.cylinders[1].radius_m + 0.05) * side;
  cp.force = -side * 2.0;
  cp.force_magnitude_sum = 2.0;
  cp.application_point = axis_point;
  cp.obstacle_centroid = cp.min_point;
  for (int k = 0; k < 10; ++k) {
    ASSERT_NE(ctrl.step(s, q, 0.033, out), ControllerStatus::kBadInput);
    q = out.q_command;
  }
  EXPECT_GT((q - m.home).cwiseAbs().maxCoeff(), 1e-3);
  EXPECT_TRUE(q.allFinite());
  EXPECT_FALSE(out.preparatory_valid);
  EXPECT_EQ(out.dq_preparatory.cwiseAbs().maxCoeff(), 0.0);
}

}  // namespace
}  // namespace proxguard
