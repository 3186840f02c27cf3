// Joint-space inertia and effective mass (proxguard/model/dynamics.hpp): hand-computed one- and
// two-link arms, orocos KDL's ChainDynParam on the real URDF robots (inertias read by liburdfdom
// here, independently of the loader), the loader's inertia rules, and no allocation.
#include "proxguard/model/dynamics.hpp"

#include <gtest/gtest.h>
#include <urdf_parser/urdf_parser.h>

#include <Eigen/Eigenvalues>

#include <cmath>
#include <fstream>
#include <kdl/chaindynparam.hpp>
#include <kdl/jntspaceinertiamatrix.hpp>
#include <random>
#include <string>

#include "proxguard/core/error.hpp"
#include "proxguard/model/robot.hpp"
#include "proxguard/model/urdf.hpp"
#include "support/alloc_counter.hpp"
#include "support/test_support.hpp"

namespace proxguard {
namespace {

/// Planar chain of revolute joints about z (standard DH, a_i = link length, frame i at the far
/// end of link i with x along it). `inertia` is the text of each joint's inertia entry (or "").
RobotModel planar_arm(const test::TempDir& dir, const std::vector<double>& lengths,
                      const std::vector<std::string>& inertia, const std::string& name = "planar.yaml") {
  std::ostringstream y;
  y << "name: planar\nconvention: standard\njoints:\n";
  for (std::size_t i = 0; i < lengths.size(); ++i) {
    y << "  - name: j" << i + 1 << "\n    dh: {a_m: " << lengths[i]
      << ", alpha_rad: 0.0, d_m: 0.0, theta_offset_rad: 0.0}\n"
      << "    limits: {position_min_rad: -3.0, position_max_rad: 3.0, velocity_max_rad_s: 1.5, "
         "acceleration_max_rad_s2: 5.0}\n";
    if (!inertia[i].empty()) y << "    inertia: " << inertia[i] << "\n";
  }
  y << "home: [";
  for (std::size_t i = 0; i < lengths.size(); ++i) y << (i ? ", " : "") << "0.3";
  y << "]\ncapsules:\n";
  for (std::size_t i = 0; i < lengths.size(); ++i)
    y << "  - {link: " << i + 1 << ", from: [" << -lengths[i] << ", 0, 0], to: [0, 0, 0], radius_m: 0.05}\n";
  y << "cylinders:\n  - {name: c, attached_link: 1, covered_links: [1, 1], radius_m: 0.1, length_m: "
    << lengths[0] << ", offset: {xyz: [" << -lengths[0]
    << ", 0, 0], rpy: [0, pi/2, 0]}, repulsive_joints: [1]}\n";
  const auto file = dir.path() / name;
  std::ofstream(file) << y.str();
  return load_robot(file);
}

JointVec vec(std::initializer_list<double> v) {
  JointVec q(static_cast<Eigen::Index>(v.size()));
  Eigen::Index i = 0;
  for (double x : v) q(i++) = x;
  return q;
}

TEST(Dynamics, OneLinkRodHandComputed) {
  // A uniform rod of mass 2 kg and length 0.5 m about one end: M = m L^2 / 3 = 1/6 kg m^2. At the
  // tip, along the motion: m_eff = M / L^2 = m / 3; along the rod: rigid (+inf); at 45 deg
  // between them: M / (L^2 cos^2 45) = 2 m / 3.
  test::TempDir dir;
  const RobotModel m =
      planar_arm(dir, {0.5},
                 {"{mass_kg: 2.0, com_m: [-0.25, 0, 0], inertia_kg_m2: [0.0001, 0.0416666666666667, "
                  "0.0416666666666667, 0, 0, 0]}"});
  ASSERT_TRUE(m.has_inertia);
  for (const double q : {0.0, 0.7, -2.0}) {
    LinkFrames f;
    forward_kinematics(m, vec({q}), f);
    JointMatrix mm;
    joint_space_inertia(m, f, mm);
    ASSERT_EQ(mm.rows(), 1);
    EXPECT_NEAR(mm(0, 0), 2.0 * 0.25 / 3.0, 1e-12);
    const Vec3 tip = f.frames[1].translation();
    const Vec3 along = f.frames[1].linear().col(0), across = f.frames[1].linear().col(1);
    EXPECT_NEAR(effective_mass(m, f, 1, tip, across), 2.0 / 3.0, 1e-12);
    EXPECT_TRUE(std::isinf(effective_mass(m, f, 1, tip, along)));
    EXPECT_NEAR(effective_mass(m, f, 1, tip, (along + across).normalized()), 4.0 / 3.0, 1e-12);
    // Half way along the rod the lever arm halves: m_eff = M / (L/2)^2 = 4 m / 3.
    EXPECT_NEAR(effective_mass(m, f, 1, tip - 0.25 * along, across), 8.0 / 3.0, 1e-12);
  }
}

TEST(Dynamics, TwoLinkPlanarArmMatchesTheTextbookMatrix) {
  // Siciliano et al., Robotics (2009), eq. 7.82: with link masses m_i, centre-of-mass distances
  // c_i from joint i, and moments I_i about the centre of mass (axis z):
  //   M11 = I1 + I2 + m1 c1^2 + m2 (l1^2 + c2^2 + 2 l1 c2 cos q2)
  //   M12 = I2 + m2 (c2^2 + l1 c2 cos q2),   M22 = I2 + m2 c2^2
  const double l1 = 0.6, l2 = 0.4, m1 = 3.0, m2 = 1.5, c1 = 0.35, c2 = 0.15, i1 = 0.09, i2 = 0.02;
  test::TempDir dir;
  const auto entry = [](double mass, double com, double izz) {
    std::ostringstream s;
    s.precision(17);
    s << "{mass_kg: " << mass << ", com_m: [" << com << ", 0, 0], inertia_kg_m2: [0.001, " << izz << ", "
      << izz << ", 0, 0, 0]}";
    return s.str();
  };
  const RobotModel m = planar_arm(dir, {l1, l2}, {entry(m1, c1 - l1, i1), entry(m2, c2 - l2, i2)});
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> u(-3.0, 3.0);
  for (int trial = 0; trial < 20; ++trial) {
    const JointVec q = vec({u(rng), u(rng)});
    LinkFrames f;
    forward_kinematics(m, q, f);
    JointMatrix mm;
    joint_space_inertia(m, f, mm);
    const double cq2 = std::cos(q(1));
    EXPECT_NEAR(mm(0, 0), i1 + i2 + m1 * c1 * c1 + m2 * (l1 * l1 + c2 * c2 + 2 * l1 * c2 * cq2), 1e-12);
    EXPECT_NEAR(mm(0, 1), i2 + m2 * (c2 * c2 + l1 * c2 * cq2), 1e-12);
    EXPECT_NEAR(mm(1, 0), mm(0, 1), 1e-15);
    EXPECT_NEAR(mm(1, 1), i2 + m2 * c2 * c2, 1e-12);
  }
}

/// KDL chain base -> tip from liburdfdom's model, with each link's inertia (kdl_parser's
/// convention: the <inertial> frame's inertia moved into the link frame; mass-0 links carry none,
/// as the loader ignores them).
KDL::Chain kdl_dynamic_chain(const std::filesystem::path& file, const std::string& base,
                             const std::string& tip) {
  const urdf::ModelInterfaceSharedPtr model = urdf::parseURDFFile(file.string());
  EXPECT_TRUE(model);
  const auto frame = [](const urdf::Pose& p) {
    double x = 0, y = 0, z = 0, w = 1;
    p.rotation.getQuaternion(x, y, z, w);
    return KDL::Frame(KDL::Rotation::Quaternion(x, y, z, w),
                      KDL::Vector(p.position.x, p.position.y, p.position.z));
  };
  std::vector<urdf::LinkConstSharedPtr> path;
  for (urdf::LinkConstSharedPtr l = model->getLink(tip); l && l->name != base; l = l->getParent())
    path.push_back(l);
  std::reverse(path.begin(), path.end());
  KDL::Chain chain;
  for (const auto& link : path) {
    const urdf::Joint& j = *link->parent_joint;
    const KDL::Frame origin = frame(j.parent_to_joint_origin_transform);
    KDL::RigidBodyInertia inertia = KDL::RigidBodyInertia::Zero();
    if (link->inertial && link->inertial->mass > 0.0) {
      const urdf::Inertial& in = *link->inertial;
      inertia = frame(in.origin) *
                KDL::RigidBodyInertia(in.mass, KDL::Vector::Zero(),
                                      KDL::RotationalInertia(in.ixx, in.iyy, in.izz, in.ixy, in.ixz, in.iyz));
    }
    const KDL::Vector axis(j.axis.x, j.axis.y, j.axis.z);
    const KDL::Joint kj = j.type == urdf::Joint::FIXED ? KDL::Joint(j.name, KDL::Joint::None)
                          : j.type == urdf::Joint::PRISMATIC
                              ? KDL::Joint(j.name, origin.p, origin.M * axis, KDL::Joint::TransAxis)
                              : KDL::Joint(j.name, origin.p, origin.M * axis, KDL::Joint::RotAxis);
    chain.addSegment(KDL::Segment(link->name, kj, origin, inertia));
  }
  return chain;
}

void expect_mass_matrix_matches_kdl(const std::filesystem::path& file, const UrdfOptions& options,
                                    const std::string& base, const std::string& tip) {
  const RobotModel m = load_urdf(file, options);
  ASSERT_TRUE(m.has_inertia) << file;
  const KDL::Chain chain = kdl_dynamic_chain(file, base, tip);
  ASSERT_EQ(static_cast<int>(chain.getNrOfJoints()), m.num_joints);
  KDL::ChainDynParam dyn(chain, KDL::Vector(0, 0, -9.81));
  std::mt19937_64 rng(2025);
  for (int trial = 0; trial < 30; ++trial) {
    JointVec q(m.num_joints);
    for (int i = 0; i < m.num_joints; ++i) {
      const JointLimits& l = m.limits[static_cast<std::size_t>(i)];
      q(i) = std::uniform_real_distribution<double>(l.position_min_rad, l.position_max_rad)(rng);
    }
    KDL::JntArray kq(static_cast<unsigned>(m.num_joints));
    for (int i = 0; i < m.num_joints; ++i) kq(static_cast<unsigned>(i)) = q(i);
    KDL::JntSpaceInertiaMatrix km(static_cast<unsigned>(m.num_joints));
    ASSERT_GE(dyn.JntToMass(kq, km), 0);
    LinkFrames f;
    forward_kinematics(m, q, f);
    JointMatrix mm;
    joint_space_inertia(m, f, mm);
    for (int r = 0; r < m.num_joints; ++r)
      for (int c = 0; c < m.num_joints; ++c)
        EXPECT_NEAR(mm(r, c), km(static_cast<unsigned>(r), static_cast<unsigned>(c)), 1e-10)
            << file.filename() << " trial " << trial << " (" << r << ", " << c << ")";
  }
}

TEST(Dynamics, UrdfRobotsMatchKdl) {
  PROXGUARD_REQUIRE_DATA(iiwa, "robots/kuka-iiwa/model.urdf");
  expect_mass_matrix_matches_kdl(iiwa, {}, "lbr_iiwa_link_0", "lbr_iiwa_link_7");
  PROXGUARD_REQUIRE_DATA(panda, "robots/franka-panda/panda.urdf");
  UrdfOptions o;
  o.tip_link = "panda_hand";
  expect_mass_matrix_matches_kdl(panda, o, "panda_link0", "panda_hand");
}

TEST(Dynamics, TheShippedSsArmHasInertiasAndAPositiveDefiniteMatrix) {
  const RobotModel m =
      load_robot(std::filesystem::path(PROXGUARD_SOURCE_DIR) / "config/robots/ss-arm-1.yaml");
  ASSERT_TRUE(m.has_inertia);
  EXPECT_GT(m.vsj_stiffness_nm_per_rad, 0.0);
  double total = 0.0;
  for (int i = 0; i < m.num_joints; ++i) total += m.inertias[static_cast<std::size_t>(i)].mass_kg;
  EXPECT_NEAR(total, 14.8, 1e-9);  // the file's comment
  LinkFrames f;
  forward_kinematics(m, m.home, f);
  JointMatrix mm;
  joint_space_inertia(m, f, mm);
  const Eigen::SelfAdjointEigenSolver<JointMatrix> es(mm);
  EXPECT_GT(es.eigenvalues().minCoeff(), 0.0);
}

TEST(Dynamics, WithoutInertiasTheMassIsUnknown) {
  test::TempDir dir;
  const RobotModel m = planar_arm(dir, {0.5}, {""});
  EXPECT_FALSE(m.has_inertia);
  LinkFrames f;
  forward_kinematics(m, m.home, f);
  EXPECT_TRUE(std::isnan(effective_mass(m, f, 1, f.frames[1].translation(), Vec3::UnitY())));
  JointMatrix mm;
  joint_space_inertia(m, f, mm);
  EXPECT_TRUE(mm.isZero());
}

std::string load_error(const test::TempDir& dir, const std::vector<std::string>& inertia) {
  try {
    planar_arm(dir, std::vector<double>(inertia.size(), 0.5), inertia, "bad.yaml");
  } catch (const ConfigError& e) {
    return e.what();
  }
  return "";
}

TEST(Dynamics, TheLoaderRejectsImpossibleInertias) {
  test::TempDir dir;
  const std::string ok = "{mass_kg: 1.0, inertia_kg_m2: [0.01, 0.01, 0.01, 0, 0, 0]}";
  EXPECT_NE(load_error(dir, {ok, ""}).find("joints[1]: has no inertia while joint 1 has one"),
            std::string::npos)
      << load_error(dir, {ok, ""});
  EXPECT_NE(load_error(dir, {"", ok}).find("joints[1].inertia: given for this joint but not for joint 1"),
            std::string::npos)
      << load_error(dir, {"", ok});
  EXPECT_NE(load_error(dir, {"{mass_kg: -1, inertia_kg_m2: [0.01, 0.01, 0.01, 0, 0, 0]}"})
                .find("mass_kg: must be > 0"),
            std::string::npos);
  const std::string tri = load_error(dir, {"{mass_kg: 1, inertia_kg_m2: [0.01, 0.01, 0.05, 0, 0, 0]}"});
  EXPECT_NE(tri.find("bad.yaml:"), std::string::npos) << tri;
  EXPECT_NE(tri.find("inertia_kg_m2: principal moments must satisfy I1 + I2 >= I3"), std::string::npos)
      << tri;
  const std::string neg = load_error(dir, {"{mass_kg: 1, inertia_kg_m2: [0.01, 0.01, 0.01, 0.05, 0, 0]}"});
  EXPECT_NE(neg.find("must be positive semi-definite"), std::string::npos) << neg;
  EXPECT_NE(
      load_error(dir, {"{mass_kg: 1, inertia_kg_m2: [0.01, 0.01]}"}).find("must be a list of 6 numbers"),
      std::string::npos)
      << load_error(dir, {"{mass_kg: 1, inertia_kg_m2: [0.01, 0.01]}"});
  EXPECT_NE(load_error(dir, {"{mass_kg: 1, inertia_kg_m2: [0.01, 0.01, 0.01, 0, 0, 0], spin: 1}"})
                .find("unknown key"),
            std::string::npos);
}

/// A two-joint URDF chain base -> a -> b (b fixed to a marker link "tip"); `inertial_a`,
/// `inertial_b`, `inertial_tip` are the links' <inertial> elements (or "").
RobotModel synthetic_urdf(const test::TempDir& dir, const std::string& inertial_a,
                          const std::string& inertial_b, const std::string& inertial_tip = "") {
  const auto link = [](const std::string& name, const std::string& inertial) {
    return "  <link name=\"" + name + "\">\n" + inertial +
           "    <collision><geometry><box size=\"0.05 0.05 0.3\"/></geometry></collision>\n  </link>\n";
  };
  const auto joint = [](const std::string& name, const std::string& parent, const std::string& child,
                        const std::string& type) {
    std::string j = "  <joint name=\"" + name + "\" type=\"" + type + "\">\n    <parent link=\"" + parent +
                    "\"/>\n    <child link=\"" + child +
                    "\"/>\n    <origin xyz=\"0 0 0.3\" rpy=\"0 0 0\"/>\n";
    if (type != "fixed")
      j += "    <axis xyz=\"0 1 0\"/>\n    <limit lower=\"-2\" upper=\"2\" velocity=\"1\" effort=\"1\"/>\n";
    return j + "  </joint>\n";
  };
  const auto file = dir.path() / "synth.urdf";
  std::ofstream(file) << "<?xml version=\"1.0\"?>\n<robot name=\"synth\">\n" + link("base", "") +
                             link("a", inertial_a) + link("b", inertial_b) + link("tip", inertial_tip) +
                             joint("j1", "base", "a", "revolute") + joint("j2", "a", "b", "revolute") +
                             joint("fix", "b", "tip", "fixed") + "</robot>\n";
  return load_urdf(file);
}

std::string inertial(double mass, double ixx, double iyy, double izz, const std::string& xyz = "0 0 0.15") {
  std::ostringstream s;
  s << "    <inertial><origin xyz=\"" << xyz << "\" rpy=\"0 0 0\"/><mass value=\"" << mass
    << "\"/><inertia ixx=\"" << ixx << "\" ixy=\"0\" ixz=\"0\" iyy=\"" << iyy << "\" iyz=\"0\" izz=\"" << izz
    << "\"/></inertial>\n";
  return s.str();
}

TEST(Dynamics, UrdfInertialsLumpIntoTheMovingLinkAndBadOnesOnlyDisableTheEstimate) {
  test::TempDir dir;
  // b (1 kg at z = 0.15) and the fixed tip (1 kg at z = 0.45 of b's frame, i.e. 0.3 + 0.15 above
  // b) lump into one 2 kg link with the centre of mass at z = 0.3 and, about y, 2 x (I + m 0.15^2).
  const RobotModel m = synthetic_urdf(dir, inertial(2.0, 0.02, 0.02, 0.01), inertial(1.0, 0.01, 0.01, 0.005),
                                      inertial(1.0, 0.01, 0.01, 0.005));
  ASSERT_TRUE(m.has_inertia) << m.inertia_note;
  EXPECT_TRUE(m.inertia_note.empty());
  const LinkInertia& b = m.inertias[1];
  EXPECT_NEAR(b.mass_kg, 2.0, 1e-12);
  EXPECT_NEAR(b.com_m.z(), 0.30, 1e-12);
  EXPECT_NEAR(b.inertia_kg_m2(1, 1), 2.0 * (0.01 + 1.0 * 0.15 * 0.15), 1e-12);
  EXPECT_NEAR(b.inertia_kg_m2(2, 2), 2.0 * 0.005, 1e-12);  // about the axis through both
  // A massless marker (mass 0, whatever inertia it states) is ignored.
  const RobotModel marker = synthetic_urdf(dir, inertial(2.0, 0.02, 0.02, 0.01),
                                           inertial(1.0, 0.01, 0.01, 0.005), inertial(0.0, 0.1, 0.1, 0.1));
  ASSERT_TRUE(marker.has_inertia);
  EXPECT_NEAR(marker.inertias[1].mass_kg, 1.0, 1e-12);
  // A tensor no rigid body has (I1 + I2 < I3): the robot loads, without inertias, and says why.
  const RobotModel bad =
      synthetic_urdf(dir, inertial(2.0, 0.01, 0.01, 0.05), inertial(1.0, 0.01, 0.01, 0.005));
  EXPECT_FALSE(bad.has_inertia);
  EXPECT_NE(bad.inertia_note.find("synth.urdf:"), std::string::npos) << bad.inertia_note;
  EXPECT_NE(bad.inertia_note.find("link \"a\" inertial: principal moments must satisfy I1 + I2 >= I3"),
            std::string::npos)
      << bad.inertia_note;
  // A moving link without mass while others have some: no inertias, named.
  const RobotModel partial = synthetic_urdf(dir, inertial(2.0, 0.02, 0.02, 0.01), "");
  EXPECT_FALSE(partial.has_inertia);
  EXPECT_NE(partial.inertia_note.find("joint \"j2\" moves no link with mass"), std::string::npos)
      << partial.inertia_note;
  // No inertial anywhere: no inertias and nothing to say.
  const RobotModel none = synthetic_urdf(dir, "", "");
  EXPECT_FALSE(none.has_inertia);
  EXPECT_TRUE(none.inertia_note.empty());
}

TEST(Dynamics, AllocationFree) {
  if (!test::kAllocCounterAvailable) GTEST_SKIP() << "no allocation counter on this platform";
  const RobotModel m =
      load_robot(std::filesystem::path(PROXGUARD_SOURCE_DIR) / "config/robots/ss-arm-1.yaml");
  LinkFrames f;
  forward_kinematics(m, m.home, f);
  JointMatrix mm;
  double sink = 0.0;
  {
    test::AllocationScope scope;
    joint_space_inertia(m, f, mm);
    sink += effective_mass(m, f, 4, f.frames[4].translation(), Vec3::UnitX());
    EXPECT_EQ(scope.count(), 0);
  }
  EXPECT_GT(sink + mm(0, 0), 0.0);
}

}  // namespace
}  // namespace proxguard
