// Robot description, FK and Jacobians: cross-checked against orocos KDL (an independent
// implementation), against finite differences, and against hand-computed numbers.
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <kdl/chain.hpp>
#include <kdl/chainfksolverpos_recursive.hpp>
#include <kdl/chainjnttojacsolver.hpp>
#include <kdl/frames.hpp>
#include <kdl/jacobian.hpp>
#include <kdl/jntarray.hpp>

#include <Eigen/SVD>
#include <cmath>
#include <fstream>
#include <numbers>
#include <random>
#include <string>

#include "proxguard/config/config.hpp"
#include "proxguard/core/error.hpp"
#include "proxguard/model/robot.hpp"
#include "support/test_support.hpp"

namespace proxguard {
namespace {

constexpr double kPi = std::numbers::pi;

std::filesystem::path robot_file(const std::string& name) {
  return test::source_dir() / "config" / "robots" / (name + ".yaml");
}

KDL::Frame to_kdl(const Iso3& t) {
  const Mat3 r = t.linear();
  return KDL::Frame(
      KDL::Rotation(r(0, 0), r(0, 1), r(0, 2), r(1, 0), r(1, 1), r(1, 2), r(2, 0), r(2, 1), r(2, 2)),
      KDL::Vector(t.translation().x(), t.translation().y(), t.translation().z()));
}

Iso3 from_kdl(const KDL::Frame& f) {
  Iso3 t = Iso3::Identity();
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) t.linear()(i, j) = f.M(static_cast<unsigned>(i), static_cast<unsigned>(j));
    t.translation()(i) = f.p(static_cast<unsigned>(i));
  }
  return t;
}

// Build a KDL chain with KDL's own DH frames. Segment layout: [base], then per joint one
// segment whose tip is link i's frame (modified DH: a fixed pre-segment Rx Tx Rz(offset), then
// the joint with tip Tz(d)), then [flange]. Returns the segment index of each link frame.
KDL::Chain make_chain(const RobotModel& m, std::array<int, kMaxJoints + 1>& link_segment) {
  KDL::Chain chain;
  chain.addSegment(KDL::Segment(KDL::Joint(KDL::Joint::None), to_kdl(m.base)));
  link_segment[0] = 0;
  for (int i = 0; i < m.num_joints; ++i) {
    const DhRow& r = m.dh[static_cast<std::size_t>(i)];
    if (m.convention == DhConvention::kStandard) {
      chain.addSegment(KDL::Segment(KDL::Joint(KDL::Joint::RotZ),
                                    KDL::Frame::DH(r.a_m, r.alpha_rad, r.d_m, r.theta_offset_rad)));
    } else {
      chain.addSegment(KDL::Segment(KDL::Joint(KDL::Joint::None),
                                    KDL::Frame::DH_Craig1989(r.a_m, r.alpha_rad, 0.0, r.theta_offset_rad)));
      chain.addSegment(KDL::Segment(KDL::Joint(KDL::Joint::RotZ), KDL::Frame(KDL::Vector(0, 0, r.d_m))));
    }
    link_segment[static_cast<std::size_t>(i) + 1] = static_cast<int>(chain.getNrOfSegments()) - 1;
  }
  chain.addSegment(KDL::Segment(KDL::Joint(KDL::Joint::None), to_kdl(m.flange)));
  return chain;
}

JointVec random_q(const RobotModel& m, std::mt19937_64& rng) {
  JointVec q(m.num_joints);
  for (int j = 0; j < m.num_joints; ++j) {
    const auto& l = m.limits[static_cast<std::size_t>(j)];
    q(j) = std::uniform_real_distribution<double>(l.position_min_rad, l.position_max_rad)(rng);
  }
  return q;
}

class ShippedRobot : public ::testing::TestWithParam<std::string> {};

TEST_P(ShippedRobot, LoadsAndIsSane) {
  const RobotModel m = load_robot(robot_file(GetParam()));
  EXPECT_EQ(m.name, GetParam());
  EXPECT_EQ(m.num_joints, 7);
  EXPECT_EQ(m.num_cylinders, 2);
  EXPECT_GT(m.num_capsules, 0);
  for (int k = 0; k < m.num_cylinders; ++k) EXPECT_GT(m.cylinders[static_cast<std::size_t>(k)].length_m, 0.1);
  // Home is not singular: the flange Jacobian keeps full rank 6 with margin.
  LinkFrames f;
  forward_kinematics(m, m.home, f);
  Jacobian6 j;
  flange_jacobian(m, f, j);
  const Eigen::MatrixXd jd = j;
  const Eigen::JacobiSVD<Eigen::MatrixXd> svd(jd);
  EXPECT_GT(svd.singularValues()(5), 0.02) << GetParam();
}

TEST_P(ShippedRobot, FkAndJacobiansMatchKdl) {
  const RobotModel m = load_robot(robot_file(GetParam()));
  std::array<int, kMaxJoints + 1> seg{};
  const KDL::Chain chain = make_chain(m, seg);
  ASSERT_EQ(static_cast<int>(chain.getNrOfJoints()), m.num_joints);
  KDL::ChainFkSolverPos_recursive fk(chain);
  KDL::ChainJntToJacSolver jac_solver(chain);
  std::mt19937_64 rng(1234);
  LinkFrames f;
  for (int trial = 0; trial < 200; ++trial) {
    const JointVec q = trial == 0 ? m.home : random_q(m, rng);
    forward_kinematics(m, q, f);
    KDL::JntArray kq(static_cast<unsigned>(m.num_joints));
    for (int j = 0; j < m.num_joints; ++j) kq(static_cast<unsigned>(j)) = q(j);
    for (int i = 0; i <= m.num_joints; ++i) {
      KDL::Frame kf;
      ASSERT_GE(fk.JntToCart(kq, kf, seg[static_cast<std::size_t>(i)] + 1), 0);
      EXPECT_LT(
          (from_kdl(kf).matrix() - f.frames[static_cast<std::size_t>(i)].matrix()).cwiseAbs().maxCoeff(),
          1e-9)
          << GetParam() << " link " << i << " trial " << trial;
    }
    KDL::Frame kflange;
    ASSERT_GE(fk.JntToCart(kq, kflange), 0);
    EXPECT_LT((from_kdl(kflange).matrix() - f.flange.matrix()).cwiseAbs().maxCoeff(), 1e-9);

    // Flange Jacobian (KDL: reference point = end of the chain, base frame).
    KDL::Jacobian kj(static_cast<unsigned>(m.num_joints));
    ASSERT_GE(jac_solver.JntToJac(kq, kj), 0);
    Jacobian6 j;
    flange_jacobian(m, f, j);
    EXPECT_LT((kj.data - Eigen::MatrixXd(j)).cwiseAbs().maxCoeff(), 1e-9) << GetParam() << " trial " << trial;

    // Jacobian of a random point on a random link: KDL's Jacobian up to that segment, moved to the point.
    const int link = std::uniform_int_distribution<int>(1, m.num_joints)(rng);
    const Vec3 local(std::uniform_real_distribution<double>(-0.3, 0.3)(rng),
                     std::uniform_real_distribution<double>(-0.3, 0.3)(rng),
                     std::uniform_real_distribution<double>(-0.3, 0.3)(rng));
    const Vec3 p = f.frames[static_cast<std::size_t>(link)] * local;
    KDL::Jacobian kl(static_cast<unsigned>(m.num_joints));
    ASSERT_GE(jac_solver.JntToJac(kq, kl, seg[static_cast<std::size_t>(link)] + 1), 0);
    const Vec3 tip = f.frames[static_cast<std::size_t>(link)].translation();
    kl.changeRefPoint(KDL::Vector(p.x() - tip.x(), p.y() - tip.y(), p.z() - tip.z()));
    point_jacobian(m, f, link, p, j);
    EXPECT_LT((kl.data - Eigen::MatrixXd(j)).cwiseAbs().maxCoeff(), 1e-9) << GetParam() << " link " << link;
    Jacobian3 jt;
    point_jacobian_translational(m, f, link, p, jt);
    EXPECT_LT((jt - j.topRows<3>()).cwiseAbs().maxCoeff(), 1e-15);
  }
}

TEST_P(ShippedRobot, JacobianMatchesFiniteDifferences) {
  const RobotModel m = load_robot(robot_file(GetParam()));
  std::mt19937_64 rng(99);
  LinkFrames f, fp, fm;
  for (int trial = 0; trial < 20; ++trial) {
    const JointVec q = random_q(m, rng);
    forward_kinematics(m, q, f);
    const int link = std::uniform_int_distribution<int>(1, m.num_joints)(rng);
    const Vec3 local(0.05, -0.1, 0.2);
    Jacobian6 j;
    point_jacobian(m, f, link, f.frames[static_cast<std::size_t>(link)] * local, j);
    const double h = 1e-6;
    for (int c = 0; c < m.num_joints; ++c) {
      JointVec qp = q, qm = q;
      qp(c) += h;
      qm(c) -= h;
      forward_kinematics(m, qp, fp);
      forward_kinematics(m, qm, fm);
      const Iso3& tp = fp.frames[static_cast<std::size_t>(link)];
      const Iso3& tm = fm.frames[static_cast<std::size_t>(link)];
      const Vec3 v = (tp * local - tm * local) / (2 * h);
      // Angular velocity from dR R^T (skew-symmetric part).
      const Mat3 w_hat = (tp.linear() - tm.linear()) / (2 * h) *
                         f.frames[static_cast<std::size_t>(link)].linear().transpose();
      const Vec3 w(w_hat(2, 1), w_hat(0, 2), w_hat(1, 0));
      EXPECT_LT((v - j.block<3, 1>(0, c)).norm(), 1e-6) << "col " << c;
      EXPECT_LT((w - j.block<3, 1>(3, c)).norm(), 1e-6) << "col " << c;
    }
  }
}

TEST_P(ShippedRobot, CylinderFramesAndRadius) {
  const RobotModel m = load_robot(robot_file(GetParam()));
  LinkFrames f;
  forward_kinematics(m, m.home, f);
  for (int k = 0; k < m.num_cylinders; ++k) {
    const CylinderSpec& c = m.cylinders[static_cast<std::size_t>(k)];
    const Iso3 cf = cylinder_frame(m, f, k);
    // The axis start is the attached link frame's origin moved by the offset.
    EXPECT_LT(
        (cf.translation() - f.frames[static_cast<std::size_t>(c.attached_link)] * c.offset.translation())
            .norm(),
        1e-12);
    // The minimal radius containing the covered capsules is positive; at home, every covered
    // capsule end point lies within it (radially).
    const double r = minimal_cylinder_radius(m, k, 300, 7);
    EXPECT_GT(r, 0.0);
    // Section 2.2: the configured radius contains the covered links at any configuration.
    EXPECT_LE(minimal_cylinder_radius(m, k, 2000, 8), c.radius_m) << GetParam() << " " << c.name;
    const Iso3 inv = cf.inverse();
    for (int i = 0; i < m.num_capsules; ++i) {
      const CapsuleSpec& cap = m.capsules[static_cast<std::size_t>(i)];
      if (cap.link < c.first_covered_link || cap.link > c.last_covered_link) continue;
      const Capsule cb = capsule_in_base(m, f, i);
      EXPECT_LE((inv * cb.a).head<2>().norm() + cb.radius_m, r + 1e-12);
      EXPECT_LE((inv * cb.b).head<2>().norm() + cb.radius_m, r + 1e-12);
    }
    // The cylinder axis runs along the covered links at home: the far end of the covered run lies
    // close to the axis (within the cylinder's radius).
    const int last = c.last_covered_link;
    const Vec3 end_local =
        inv * (last == m.num_joints ? f.flange.translation()
                                    : f.frames[static_cast<std::size_t>(last) + 1].translation());
    const Vec3 end_std = inv * f.frames[static_cast<std::size_t>(last)].translation();
    const Vec3 end = m.convention == DhConvention::kModified ? end_local : end_std;
    EXPECT_LT(end.head<2>().norm(), c.radius_m) << c.name;
    EXPECT_GT(end.z(), 0.0) << c.name;
  }
}

INSTANTIATE_TEST_SUITE_P(Robots, ShippedRobot, ::testing::Values("ss-arm-1", "panda", "iiwa14"));

TEST(SsArm1, PaperParameters) {
  const RobotModel m = load_robot(robot_file("ss-arm-1"));
  ASSERT_EQ(m.num_cylinders, 2);
  EXPECT_EQ(m.cylinders[0].name, "upper_arm");
  EXPECT_EQ(m.cylinders[0].attached_link, 2);
  EXPECT_EQ(m.cylinders[0].first_covered_link, 2);
  EXPECT_EQ(m.cylinders[0].last_covered_link, 3);
  EXPECT_DOUBLE_EQ(m.cylinders[0].radius_m, 0.150);
  EXPECT_EQ(m.cylinders[1].attached_link, 4);
  EXPECT_EQ(m.cylinders[1].last_covered_link, 7);
  EXPECT_DOUBLE_EQ(m.cylinders[1].radius_m, 0.250);
  // Lengths at home = sums of covered link lengths: upper arm 0.32 m; forearm + wrist 0.30 + 0.10 m.
  EXPECT_NEAR(m.cylinders[0].length_m, 0.32, 1e-12);
  EXPECT_NEAR(m.cylinders[1].length_m, 0.40, 1e-12);
  EXPECT_TRUE(m.cylinders[0].repulsive_joints[0] && m.cylinders[0].repulsive_joints[1]);
  EXPECT_FALSE(m.cylinders[0].repulsive_joints[2]);
  EXPECT_TRUE(m.cylinders[1].repulsive_joints[2] && m.cylinders[1].repulsive_joints[3]);
  EXPECT_EQ(m.vsj_joint, 1);
  EXPECT_EQ(m.vsj_cylinder, 0);
  // The paper's radii contain the assumed link geometry over the whole workspace.
  EXPECT_LE(minimal_cylinder_radius(m, 0, 500, 3), 0.150);
  EXPECT_LE(minimal_cylinder_radius(m, 1, 500, 3), 0.250);
  // Home holds the glass upright: tool z is the world z.
  LinkFrames f;
  forward_kinematics(m, m.home, f);
  EXPECT_GT(f.tool.linear().col(2).dot(Vec3::UnitZ()), 0.9999);
  // The elbow is bent: the angle between upper arm and forearm axes is far from 0 and 180 deg.
  const double cosang = cylinder_frame(m, f, 0).linear().col(2).dot(cylinder_frame(m, f, 1).linear().col(2));
  EXPECT_LT(std::abs(cosang), 0.9);
}

// Hand-checked numbers: a planar 2-link arm (standard DH, a1 = 1, a2 = 0.5, alpha = 0).
TEST(PlanarArm, HandComputed) {
  RobotModel m;
  m.convention = DhConvention::kStandard;
  m.num_joints = 2;
  m.dh[0] = DhRow{1.0, 0.0, 0.0, 0.0};
  m.dh[1] = DhRow{0.5, 0.0, 0.0, 0.0};
  JointVec q(2);
  q << kPi / 2, -kPi / 2;
  LinkFrames f;
  forward_kinematics(m, q, f);
  // Elbow at (0, 1), hand at (0.5, 1), hand orientation 0.
  EXPECT_NEAR(f.frames[1].translation().x(), 0.0, 1e-15);
  EXPECT_NEAR(f.frames[1].translation().y(), 1.0, 1e-15);
  EXPECT_NEAR(f.flange.translation().x(), 0.5, 1e-15);
  EXPECT_NEAR(f.flange.translation().y(), 1.0, 1e-15);
  EXPECT_NEAR(f.flange.linear()(0, 0), 1.0, 1e-15);
  // J = [[-l1 s1 - l2 s12, -l2 s12], [l1 c1 + l2 c12, l2 c12]] = [[-1, 0], [0.5, 0.5]]; wz = [1, 1].
  Jacobian6 j;
  flange_jacobian(m, f, j);
  Eigen::Matrix<double, 6, 2> expect;
  expect << -1.0, 0.0, 0.5, 0.5, 0, 0, 0, 0, 0, 0, 1, 1;
  EXPECT_LT((Eigen::MatrixXd(j) - Eigen::MatrixXd(expect)).cwiseAbs().maxCoeff(), 1e-15);
  // A point on link 1 only moves with joint 1: the midpoint of link 1 at (0, 0.5).
  point_jacobian(m, f, 1, Vec3(0, 0.5, 0), j);
  EXPECT_NEAR(j(0, 0), -0.5, 1e-15);
  EXPECT_NEAR(j(1, 0), 0.0, 1e-15);
  EXPECT_EQ(j.col(1).norm(), 0.0);
  EXPECT_NEAR(link_length(m, f, 1), 1.0, 1e-15);
  EXPECT_NEAR(link_length(m, f, 2), 0.5, 1e-15);
}

// The same arm in modified DH: rows shift by one (a_{i-1}), the tool carries the last length.
TEST(PlanarArm, ModifiedConventionEquivalent) {
  RobotModel m;
  m.convention = DhConvention::kModified;
  m.num_joints = 2;
  m.dh[0] = DhRow{0.0, 0.0, 0.0, 0.0};
  m.dh[1] = DhRow{1.0, 0.0, 0.0, 0.0};
  m.flange.translation() = Vec3(0.5, 0, 0);
  JointVec q(2);
  q << kPi / 2, -kPi / 2;
  LinkFrames f;
  forward_kinematics(m, q, f);
  EXPECT_NEAR(f.flange.translation().x(), 0.5, 1e-15);
  EXPECT_NEAR(f.flange.translation().y(), 1.0, 1e-15);
  Jacobian6 j;
  flange_jacobian(m, f, j);
  EXPECT_NEAR(j(0, 0), -1.0, 1e-15);
  EXPECT_NEAR(j(1, 0), 0.5, 1e-15);
  EXPECT_NEAR(j(0, 1), 0.0, 1e-15);
  EXPECT_NEAR(j(1, 1), 0.5, 1e-15);
}

TEST(Rpy, RoundTrip) {
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> u(-3.0, 3.0), p(-1.5, 1.5);
  for (int i = 0; i < 100; ++i) {
    const Vec3 rpy(u(rng), p(rng), u(rng));
    const Iso3 t = iso_from_xyz_rpy(Vec3::Zero(), rpy);
    EXPECT_LT((rpy_from_rotation(t.linear()) - rpy).norm(), 1e-9);
  }
  // Hand check: roll pi/2 maps y to z.
  const Iso3 t = iso_from_xyz_rpy(Vec3(1, 2, 3), Vec3(kPi / 2, 0, 0));
  EXPECT_LT((t.linear() * Vec3::UnitY() - Vec3::UnitZ()).norm(), 1e-15);
  EXPECT_EQ(t.translation(), Vec3(1, 2, 3));
}

// ---------------------------------------------------------------------------------------------
// Loader errors: "<file>:<line>:<col>: <key>: <rule> (got <value>)", columns counted by hand.

std::string load_error(const std::string& yaml) {
  test::TempDir dir;
  const auto p = dir.path() / "bad.yaml";
  std::ofstream(p) << yaml;
  try {
    (void)load_robot(p);
  } catch (const ConfigError& e) {
    // The file as "bad.yaml" instead of its temporary folder's path.
    std::string m = e.what();
    if (m.rfind(p.string(), 0) == 0) m = "bad.yaml" + m.substr(p.string().size());
    return m;
  }
  return "(no error)";
}

std::string good_robot(
    const std::string& joint2_limits =
        "{position_min_rad: -1, position_max_rad: 1, velocity_max_rad_s: 1, acceleration_max_rad_s2: 1}",
    const std::string& extra = "") {
  return "name: two\n"
         "convention: standard\n"
         "joints:\n"
         "  - dh: {a_m: 1.0, alpha_rad: 0, d_m: 0}\n"
         "    limits: {position_min_rad: -1, position_max_rad: 1, velocity_max_rad_s: 1, "
         "acceleration_max_rad_s2: 1}\n"
         "  - dh: {a_m: 0.5, alpha_rad: 0, d_m: 0}\n"
         "    limits: " +
         joint2_limits +
         "\n"
         "home: [0, 0.5]\n"
         "cylinders:\n"
         "  - {name: c, attached_link: 1, covered_links: [1, 2], radius_m: 0.1, repulsive_joints: [1, 2]}\n" +
         extra;
}

TEST(LoadRobot, GoodMinimalFile) { EXPECT_EQ(load_error(good_robot()), "(no error)"); }

TEST(LoadRobot, Errors) {
  using ::testing::HasSubstr;
  std::string e = load_error(good_robot(
      "{position_min_rad: 1, position_max_rad: -1, velocity_max_rad_s: 1, acceleration_max_rad_s2: 1}"));
  EXPECT_EQ(e, "bad.yaml:7:53: joints[1].limits.position_max_rad: must be > position_min_rad (1) (got -1)");
  e = load_error(good_robot(
      "{position_min_rad: -1, position_max_rad: 1, velocity_max_rad_s: 0, acceleration_max_rad_s2: 1}"));
  EXPECT_EQ(e, "bad.yaml:7:77: joints[1].limits.velocity_max_rad_s: must be > 0 (got 0)");
  e = load_error(good_robot(
      "{position_min_rad: -1, position_max_rad: 1, velocity_max_rad_s: 1, acceleration_max_rad_s2: .nan}"));
  EXPECT_EQ(e, "bad.yaml:7:105: joints[1].limits.acceleration_max_rad_s2: must be finite (got .nan)");
  e =
      load_error(good_robot("{position_min_rad: -1, position_max_rad: 1, velocity_max_rad_s: 1, "
                            "acceleration_max_rad_s2: 1, colour: red}"));
  EXPECT_EQ(
      e,
      "bad.yaml:7:108: joints[1].limits.colour: unknown key (allowed: position_min_rad, position_max_rad, "
      "velocity_max_rad_s, acceleration_max_rad_s2)");
  e = load_error(good_robot(
      "{position_min_rad: -1, position_max_rad: 0.2, velocity_max_rad_s: 1, acceleration_max_rad_s2: 1}"));
  EXPECT_EQ(e, "bad.yaml:8:11: home[1]: must lie within the position limits of joint 2 [-1, 0.2] (got 0.5)");
  e = load_error(good_robot() + "surprise: 1\n");
  EXPECT_EQ(
      e,
      "bad.yaml:11:1: surprise: unknown key (allowed: name, convention, base, joints, home, flange, tool, "
      "capsules, cylinders, preparatory)");
  e = load_error(good_robot() + "capsules:\n  - {link: 9, from: [0,0,0], to: [1,0,0], radius_m: 0.1}\n");
  EXPECT_EQ(e, "bad.yaml:12:12: capsules[0].link: must be 0 (base) .. 2 (got 9)");
  e = load_error(good_robot() + "capsules:\n  - {link: 1, from: [0,0,0], to: [1,0,0], radius_m: -0.1}\n");
  EXPECT_EQ(e, "bad.yaml:12:53: capsules[0].radius_m: must be > 0 (got -0.1)");
  e = load_error(good_robot() + "preparatory: {vsj_joint: 2, vsj_cylinder: nope, soft_axis: [1, 0, 0]}\n");
  EXPECT_EQ(e, "bad.yaml:11:43: preparatory.vsj_cylinder: must name one of the cylinders (got nope)");
  // Soft axis along the VSJ axis (z for this planar arm) is rejected.
  e = load_error(good_robot() + "preparatory: {vsj_joint: 1, vsj_cylinder: c, soft_axis: [0, 0, 1]}\n");
  EXPECT_EQ(
      e,
      "bad.yaml:11:57: preparatory.soft_axis: must be perpendicular to the axis of the VSJ joint (|cos| <= "
      "0.01 at home) (got a list of 3)");
  e = load_error("name: x\nconvention: sideways\n");
  EXPECT_EQ(e, "bad.yaml:2:13: convention: must be one of: standard, modified (got sideways)");
  e = load_error("name: x\nconvention: standard\njoints: []\n");
  EXPECT_EQ(e, "bad.yaml:3:9: joints: must be a list of 1..8 joints (got a list of 0)");
  e = load_error("name: x\nconvention: standard\njoints: [\n");
  EXPECT_EQ(e, "bad.yaml:4:1: YAML syntax error: end of sequence flow not found");
  EXPECT_EQ(load_error(good_robot() + "tool: {xyz: [0, 0], rpy: [0, 0, 0]}\n"),
            "bad.yaml:11:13: tool.xyz: must be a list of 3 numbers (got a list of 2)");
  EXPECT_EQ(load_error("name: x\nconvention: standard\n"), "bad.yaml:1:1: joints: required key is missing");
  try {
    (void)load_robot("/nonexistent/robot.yaml");
    FAIL();
  } catch (const ConfigError& ex) {
    EXPECT_EQ(std::string(ex.what()),
              "/nonexistent/robot.yaml: cannot read robot description (No such file or directory)");
  }
}

TEST(LoadRobot, ConfigHomeMustMatchTheRobot) {
  const auto dir = test::source_dir() / "config";
  EXPECT_EQ(load_robot(default_config(dir, {parse_override("robot.home=[0, 0, 0, 0, 0, 0, 0]")})).home,
            JointVec::Zero(7));
  try {
    (void)load_robot(default_config(dir, {parse_override("robot.home=[0, 0]")}));
    FAIL();
  } catch (const ConfigError& e) {
    EXPECT_EQ(std::string(e.what()),
              "--set robot.home=[0, 0]: robot.home: must be a list of 7 joint angles (robot ss-arm-1) (got a "
              "list of 2)");
  }
  try {
    (void)load_robot(default_config(dir, {parse_override("robot.home=[0, 0, 0, 0, 0, 0, 9]")}));
    FAIL();
  } catch (const ConfigError& e) {
    EXPECT_EQ(
        std::string(e.what()).rfind(
            "--set robot.home=[0, 0, 0, 0, 0, 0, 9]: robot.home[6]: must be finite and within the limits of "
            "joint 7 [",
            0),
        0U)
        << e.what();
    EXPECT_NE(std::string(e.what()).find("] (got 9)"), std::string::npos) << e.what();
  }
}

TEST(LoadRobot, PiExpressionsAndOverride) {
  const std::string y =
      "name: two\nconvention: modified\njoints:\n"
      "  - dh: {a_m: 0, alpha_rad: -pi/2, d_m: 0.1, theta_offset_rad: 3*pi/4}\n"
      "    limits: {position_min_rad: -pi, position_max_rad: pi, velocity_max_rad_s: 1, "
      "acceleration_max_rad_s2: 1}\n"
      "home: [0]\n"
      "flange: {xyz: [0, 0, 0.2]}\n"
      "cylinders:\n  - {name: c, attached_link: 1, covered_links: [1, 1], radius_m: 0.1, length_m: 0.7, "
      "repulsive_joints: [1]}\n";
  test::TempDir dir;
  const auto p = dir.path() / "ok.yaml";
  std::ofstream(p) << y;
  const RobotModel m = load_robot(p);
  EXPECT_DOUBLE_EQ(m.dh[0].alpha_rad, -kPi / 2);
  EXPECT_DOUBLE_EQ(m.dh[0].theta_offset_rad, 3 * kPi / 4);
  EXPECT_DOUBLE_EQ(m.limits[0].position_min_rad, -kPi);
  EXPECT_DOUBLE_EQ(m.cylinders[0].length_m, 0.7);
  EXPECT_TRUE(m.cylinders[0].length_from_file);
}

}  // namespace
}  // namespace proxguard
