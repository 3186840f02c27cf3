// The self-filter of the classification: a pixel inside a padded body capsule is manipulator
// whatever the cylinders say and contributes no obstacle point. Hand-built cases just inside and
// just outside a padded capsule (side and end cap), pose_body_capsules() against a hand-built
// frame, and the SIMD pass against the scalar reference (every compiled target, stored and
// summary-only) on seeded random frames, arms and bodies.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>
#include <string>
#include <vector>

#include "proxguard/model/robot.hpp"
#include "proxguard/perception/classify.hpp"

namespace proxguard {
namespace {

struct UnitLaw {
  double operator()(double /*d*/) const { return 1.0; }
};

/// Cylinder whose axis is the sensor's +x axis through sensor point (0, 0, z0) (as in
/// classify_test.cpp): p_cyl = (y, z - z0, x).
Iso3 axis_along_sensor_x(double z0) {
  Iso3 sensor_from_cyl = Iso3::Identity();
  sensor_from_cyl.linear().col(0) = Vec3::UnitY();
  sensor_from_cyl.linear().col(1) = Vec3::UnitZ();
  sensor_from_cyl.linear().col(2) = Vec3::UnitX();
  sensor_from_cyl.translation() = Vec3(0.0, 0.0, z0);
  return sensor_from_cyl.inverse();
}

/// A 4x2 pinhole: ray x/z = 0.05, 0.15, 0.25, 0.35; ray y/z = 0, 0.1.
Camera tiny_camera() {
  CameraConfig cfg;
  cfg.model = CameraModelKind::kPinhole;
  cfg.fx = cfg.fy = 10.0;
  cfg.cx = -0.5;
  cfg.cy = 0.0;
  return Camera(cfg, 4, 2, false);
}

/// A robot with no joints and one capsule on the base (link 0), so that with identity frames
/// and sensor pose the capsule is given directly in the sensor frame.
RobotModel one_capsule(const Vec3& from, const Vec3& to, double radius) {
  RobotModel m;
  m.num_joints = 0;
  m.num_capsules = 1;
  m.capsules[0] = CapsuleSpec{0, from, to, radius};
  return m;
}

/// Link frames with the base at the identity (a default LinkFrames leaves its frames unset).
LinkFrames base_frames() {
  LinkFrames f;
  f.frames[0] = Iso3::Identity();
  return f;
}

BodyCapsulePose posed(const RobotModel& m) {
  const LinkFrames frames = base_frames();
  std::array<BodyCapsulePose, 1> out;
  EXPECT_EQ(pose_body_capsules(m, frames, Iso3::Identity(), out), 1);
  return out[0];
}

TEST(SelfFilter, PoseBodyCapsulesPutsTheSegmentOnTheZAxis) {
  const Vec3 a(0.2, -0.1, 1.5), b(0.5, 0.3, 1.5);  // |b - a| = 0.5
  const BodyCapsulePose p = posed(one_capsule(a, b, 0.07));
  EXPECT_NEAR(p.length_m, 0.5, 1e-12);
  EXPECT_EQ(p.radius_m, 0.07);
  EXPECT_LT((p.capsule_from_sensor * a - Vec3::Zero()).norm(), 1e-12);
  EXPECT_LT((p.capsule_from_sensor * b - Vec3(0.0, 0.0, 0.5)).norm(), 1e-12);
  // A sphere (from == to): length 0, centred at the origin.
  const BodyCapsulePose s = posed(one_capsule(a, a, 0.05));
  EXPECT_EQ(s.length_m, 0.0);
  EXPECT_LT((s.capsule_from_sensor * a).norm(), 1e-12);
  // Fewer outputs than capsules: writes what fits.
  RobotModel two = one_capsule(a, b, 0.07);
  two.num_capsules = 2;
  two.capsules[1] = two.capsules[0];
  std::array<BodyCapsulePose, 1> out;
  EXPECT_EQ(pose_body_capsules(two, base_frames(), Iso3::Identity(), out), 1);
}

TEST(SelfFilter, MotionPaddingIsLinkSpeedTimesLatency) {
  // One revolute joint about the base z (standard DH, a = 0): a capsule of link 1 from
  // (1, 0, 0) to (2, 0, 0) moves at 2 and 4 m/s at 2 rad/s; 0.05 s of latency pads it by
  // 4 * 0.05 = 0.2 m (the faster end). A capsule on the base does not move.
  RobotModel m;
  m.num_joints = 1;
  m.limits[0] = JointLimits{-3.0, 3.0, 2.0, 5.0};
  m.home = JointVec::Zero(1);
  m.num_capsules = 2;
  m.capsules[0] = CapsuleSpec{1, Vec3(1.0, 0.0, 0.0), Vec3(2.0, 0.0, 0.0), 0.05};
  m.capsules[1] = CapsuleSpec{0, Vec3(0.0, 0.0, 0.0), Vec3(0.0, 0.0, 0.3), 0.1};
  LinkFrames f;
  forward_kinematics(m, JointVec::Constant(1, 0.3), f);
  std::array<BodyCapsulePose, 2> bodies;
  ASSERT_EQ(pose_body_capsules(m, f, Iso3::Identity(), bodies), 2);
  JointVec qdot(1);
  qdot << 2.0;
  pad_body_capsules_for_motion(m, f, qdot, 0.05, bodies);
  EXPECT_NEAR(bodies[0].radius_m, 0.05 + 0.2, 1e-12);
  EXPECT_EQ(bodies[1].radius_m, 0.1);
  // No latency (or a negative one) and no motion: unchanged.
  pad_body_capsules_for_motion(m, f, qdot, -1.0, bodies);
  pad_body_capsules_for_motion(m, f, JointVec::Zero(1), 0.05, bodies);
  EXPECT_NEAR(bodies[0].radius_m, 0.25, 1e-12);
}

/// Pixel (0, 1) at depth 2.4 is the sensor point P = (0.36, 0, 2.4): radial 0.4 from the
/// cylinder (axis along sensor x at z = 2, r = 0.2, SR = 0.5), an obstacle at surface distance
/// 0.2. Pixel (0, 0) at depth 2.1 is inside the cylinder (manipulator, cylinder 0). The body
/// capsule (radius 0.05, padding 0.03: 0.08 in all) is placed so that P lies `gap` beyond its
/// padded surface (negative: inside), either beside the segment or beyond its end cap.
struct Case {
  const char* what;
  double gap_m;
  bool end_cap;
};

TEST(SelfFilter, PointJustInsideOrOutsidePaddedCapsuleFlipsLabel) {
  const Camera cam = tiny_camera();
  ForceTable table;
  table.build(UnitLaw{}, 1.0);
  ClassifyParams p;
  p.kshp = 1.0;
  p.sensing_range_m = 0.5;
  p.min_obstacle_points = 0;
  p.self_padding_m = 0.03;
  const CylinderPose cyl{axis_along_sensor_x(2.0), 0.2, 1.0};
  const Vec3 point(0.36, 0.0, 2.4);
  // Pixels: (0,0) 2.1 manipulator by the cylinder; (0,1) P; the rest invalid.
  const std::vector<float> depth = {2.1F, 2.4F, 0.0F, 0.0F, 0.0F, 0.0F, 0.0F, 0.0F};
  for (const Case c :
       {Case{"side, 1 mm inside", -0.001, false}, Case{"side, 1 mm outside", 0.001, false},
        Case{"end cap, 1 mm inside", -0.001, true}, Case{"end cap, 1 mm outside", 0.001, true}}) {
    const double dist = 0.08 + c.gap_m;  // from P to the segment
    // Side: segment along sensor y, at z = 2.4 + dist, through P's x. End cap: segment along
    // +z from 2.4 + dist (its nearest point to P is the end).
    const RobotModel m = c.end_cap
                             ? one_capsule(point + Vec3(0, 0, dist), point + Vec3(0, 0, dist + 0.3), 0.05)
                             : one_capsule(point + Vec3(0, -0.2, dist), point + Vec3(0, 0.2, dist), 0.05);
    const BodyCapsulePose body = posed(m);
    const bool inside = c.gap_m < 0.0;
    for (const Classification sem : {Classification::kUnion, Classification::kPaper}) {
      p.semantics = sem;
      for (const ClassifyImpl impl : {ClassifyImpl::kScalar, ClassifyImpl::kSimd}) {
        const std::string what = std::string(c.what) + (sem == Classification::kPaper ? " paper" : " union") +
                                 (impl == ClassifyImpl::kSimd ? " simd" : " scalar");
        Classifier cl(cam, 4, 2, false, DepthFormat::kKinect11, DepthGate{0.5F, 4.0F}, 1);
        ProximitySummary s;
        ASSERT_EQ(cl.classify_m(depth, Iso3::Identity(), {&cyl, 1}, {&body, 1}, table, p, s, impl),
                  ClassifyStatus::kOk)
            << what;
        EXPECT_EQ(cl.labels()[0], Label::kManipulator) << what;
        EXPECT_EQ(cl.deciding_cylinder()[0], 0) << what;
        EXPECT_EQ(cl.labels()[1], inside ? Label::kManipulator : Label::kObstacle) << what;
        EXPECT_EQ(cl.deciding_cylinder()[1], inside ? kBodyCapsule : 0) << what;
        EXPECT_EQ(s.manipulator_points, inside ? 2 : 1) << what;
        EXPECT_EQ(s.obstacle_points, inside ? 0 : 1) << what;
        EXPECT_EQ(s.cylinders[0].manipulator_points, 1) << what;  // the body's pixel is no cylinder's
        EXPECT_EQ(s.cylinders[0].obstacle_points, inside ? 0 : 1) << what;
        if (inside) {
          EXPECT_EQ(s.cylinders[0].force, Vec3::Zero()) << what;
          EXPECT_TRUE(std::isinf(s.cylinders[0].min_distance_m)) << what;
        } else {
          EXPECT_NEAR(s.cylinders[0].min_distance_m, 0.2, 1e-6) << what;
        }
      }
    }
  }
  // The padding decides: with no padding the 1 mm-inside capsule (0.079 from P, radius 0.05)
  // no longer holds P.
  p.semantics = Classification::kUnion;
  p.self_padding_m = 0.0;
  const BodyCapsulePose body =
      posed(one_capsule(point + Vec3(0, -0.2, 0.079), point + Vec3(0, 0.2, 0.079), 0.05));
  Classifier cl(cam, 4, 2, false, DepthFormat::kKinect11, DepthGate{0.5F, 4.0F}, 1);
  ProximitySummary s;
  ASSERT_EQ(cl.classify_m(depth, Iso3::Identity(), {&cyl, 1}, {&body, 1}, table, p, s), ClassifyStatus::kOk);
  EXPECT_EQ(cl.labels()[1], Label::kObstacle);
  // An ignored pixel (outside every sensing volume) inside a body is manipulator too.
  const std::vector<float> far = {3.5F, 0.0F, 0.0F, 0.0F, 0.0F, 0.0F, 0.0F, 0.0F};  // (0.175, 0, 3.5)
  const BodyCapsulePose ball = posed(one_capsule(Vec3(0.175, 0.0, 3.55), Vec3(0.175, 0.0, 3.55), 0.06));
  for (const ClassifyImpl impl : {ClassifyImpl::kScalar, ClassifyImpl::kSimd}) {
    ASSERT_EQ(cl.classify_m(far, Iso3::Identity(), {&cyl, 1}, {&ball, 1}, table, p, s, impl),
              ClassifyStatus::kOk);
    EXPECT_EQ(cl.labels()[0], Label::kManipulator);
    EXPECT_EQ(cl.deciding_cylinder()[0], kBodyCapsule);
    EXPECT_EQ(s.ignored_points, 0);
  }
}

TEST(SelfFilter, RejectsBadBodies) {
  const Camera cam = tiny_camera();
  Classifier cl(cam, 4, 2, false, DepthFormat::kKinect11, DepthGate{0.5F, 4.0F}, 1);
  ForceTable table;
  table.build(UnitLaw{}, 1.0);
  const CylinderPose cyl{axis_along_sensor_x(2.0), 0.2, 1.0};
  const std::vector<float> depth(8, 2.0F);
  ProximitySummary s;
  std::vector<BodyCapsulePose> too_many(static_cast<std::size_t>(kMaxBodyCapsules) + 1);
  EXPECT_EQ(cl.classify_m(depth, Iso3::Identity(), {&cyl, 1}, too_many, table, ClassifyParams{}, s),
            ClassifyStatus::kBadBodyCount);
  BodyCapsulePose bad;
  bad.radius_m = std::nan("");
  EXPECT_EQ(cl.classify_m(depth, Iso3::Identity(), {&cyl, 1}, {&bad, 1}, table, ClassifyParams{}, s),
            ClassifyStatus::kBadPose);
  bad = BodyCapsulePose{};
  bad.length_m = -0.1;
  EXPECT_EQ(cl.classify_m(depth, Iso3::Identity(), {&cyl, 1}, {&bad, 1}, table, ClassifyParams{}, s),
            ClassifyStatus::kBadPose);
  ClassifyParams neg;
  neg.self_padding_m = -0.01;
  EXPECT_EQ(cl.classify_m(depth, Iso3::Identity(), {&cyl, 1}, {}, table, neg, s), ClassifyStatus::kOk);
  EXPECT_EQ(cl.classify_m(depth, Iso3::Identity(), {&cyl, 1}, {&bad, 0}, table, neg, s), ClassifyStatus::kOk);
  const BodyCapsulePose good;
  EXPECT_EQ(cl.classify_m(depth, Iso3::Identity(), {&cyl, 1}, {&good, 1}, table, neg, s),
            ClassifyStatus::kBadPose);
}

/// Two cylinders in front of the sensor (as classify_test.cpp's random_arm).
std::array<CylinderPose, 2> random_arm(std::mt19937& rng) {
  std::uniform_real_distribution<double> j(-0.1, 0.1);
  const auto pose = [&](Vec3 origin, Vec3 axis) {
    Iso3 sensor_from_cyl = Iso3::Identity();
    sensor_from_cyl.linear() =
        Eigen::Quaterniond::FromTwoVectors(Vec3::UnitZ(), axis.normalized()).toRotationMatrix();
    sensor_from_cyl.translation() = origin;
    return sensor_from_cyl.inverse();
  };
  Vec3 o0, a0, a1;
  o0.x() = -0.3 + j(rng);
  o0.y() = -0.4 + j(rng);
  o0.z() = 1.3 + j(rng);
  a0.x() = 0.3 + j(rng);
  a0.y() = 1.0;
  a0.z() = -0.2 + j(rng);
  const Vec3 o1 = o0 + 0.6 * a0.normalized();
  a1.x() = 1.0;
  a1.y() = 0.2 + j(rng);
  a1.z() = 0.5 + j(rng);
  return {CylinderPose{pose(o0, a0), 0.15, 0.6}, CylinderPose{pose(o1, a1), 0.25, 0.5}};
}

/// `n` random capsules: most near the arm's region in front of the sensor, some anywhere
/// (partly out of view, behind the sensor), spheres among them.
std::vector<BodyCapsulePose> random_bodies(std::mt19937& rng, int n) {
  std::uniform_real_distribution<double> near_x(-0.6, 0.6), near_y(-0.5, 0.5), near_z(0.8, 2.2);
  std::uniform_real_distribution<double> any(-2.0, 2.0), dir(-1.0, 1.0), len(0.0, 0.4), rad(0.02, 0.12);
  std::uniform_int_distribution<int> kind(0, 4);
  RobotModel m;
  m.num_capsules = n;
  for (int i = 0; i < n; ++i) {
    const int k = kind(rng);
    Vec3 a, d;
    if (k == 0) {
      a.x() = any(rng);
      a.y() = any(rng);
      a.z() = any(rng);
    } else {
      a.x() = near_x(rng);
      a.y() = near_y(rng);
      a.z() = near_z(rng);
    }
    d.x() = dir(rng);
    d.y() = dir(rng);
    d.z() = dir(rng);
    const double l = k == 1 ? 0.0 : len(rng);  // kind 1: a sphere
    const double r = rad(rng);
    m.capsules[static_cast<std::size_t>(i)] = CapsuleSpec{0, a, a + l * d.normalized(), r};
  }
  std::vector<BodyCapsulePose> out(static_cast<std::size_t>(n));
  EXPECT_EQ(pose_body_capsules(m, base_frames(), Iso3::Identity(), out), n);
  return out;
}

std::vector<std::uint16_t> random_frame(std::mt19937& rng, int w, int h, DepthFormat fmt) {
  std::vector<std::uint16_t> frame(static_cast<std::size_t>(w) * static_cast<std::size_t>(h));
  std::uniform_int_distribution<int> raw(450, 1060), mm(300, 4500), hole(0, 19);
  for (auto& v : frame) {
    v = static_cast<std::uint16_t>(fmt == DepthFormat::kKinect11 ? raw(rng) : mm(rng));
    if (hole(rng) == 0) v = fmt == DepthFormat::kKinect11 ? kKinectNoReading : 0;
  }
  return frame;
}

void expect_same_summary(const ProximitySummary& a, const ProximitySummary& b, const std::string& what,
                         double rel) {
  EXPECT_EQ(a.valid_points, b.valid_points) << what;
  EXPECT_EQ(a.ignored_points, b.ignored_points) << what;
  EXPECT_EQ(a.manipulator_points, b.manipulator_points) << what;
  EXPECT_EQ(a.obstacle_points, b.obstacle_points) << what;
  EXPECT_EQ(a.invalid_points, b.invalid_points) << what;
  for (int k = 0; k < a.num_cylinders; ++k) {
    const auto& p = a.cylinders[static_cast<std::size_t>(k)];
    const auto& q = b.cylinders[static_cast<std::size_t>(k)];
    EXPECT_EQ(p.manipulator_points, q.manipulator_points) << what << " cyl " << k;
    EXPECT_EQ(p.obstacle_points, q.obstacle_points) << what << " cyl " << k;
    EXPECT_EQ(p.min_distance_m, q.min_distance_m) << what << " cyl " << k;
    EXPECT_EQ(p.min_point, q.min_point) << what << " cyl " << k;
    const double scale = std::max(p.force_magnitude_sum, 1e-30);
    EXPECT_LE((p.force - q.force).norm(), rel * scale) << what << " cyl " << k;
    EXPECT_LE(std::abs(p.force_magnitude_sum - q.force_magnitude_sum), rel * scale) << what;
    EXPECT_LE(std::abs(p.obstacle_area_m2 - q.obstacle_area_m2), rel * std::max(p.obstacle_area_m2, 1e-30))
        << what;
  }
}

TEST(AllTargets, SelfFilterSimdEqualsScalarOnSeededRandomFrames) {
  // Random depths, a random two-cylinder arm and 4..24 random body capsules: every SIMD target,
  // stored and summary-only, gives the scalar reference's labels, deciding cylinders and
  // summary (sums up to summation order); the culling of the body test by its per-row bounds is
  // therefore conservative. Every frame has pixels the body test alone claims, among them
  // pixels the cylinders call obstacles.
  std::mt19937 rng(20261220);
  ForceTable table;
  table.build(SigmoidForceLaw{1.0, 0.45, 6.0}, 0.45);
  std::vector<std::string> targets = simd_targets();
  ASSERT_FALSE(targets.empty());
  std::uniform_int_distribution<int> count(4, kMaxBodyCapsules);
  int runs = 0, with_self = 0, with_removed_obstacle = 0;
  struct Size {
    int w, h;
    bool decimate;
  };
  for (const Size sz : {Size{640, 480, true}, Size{640, 480, false}, Size{250, 37, false}}) {
    const Camera cam(CameraConfig{}, sz.w, sz.h, sz.decimate);
    for (const DepthFormat fmt : {DepthFormat::kKinect11, DepthFormat::kMillimetre}) {
      for (int trial = 0; trial < 3; ++trial) {
        const std::vector<std::uint16_t> frame = random_frame(rng, sz.w, sz.h, fmt);
        const auto arm = random_arm(rng);
        const std::vector<BodyCapsulePose> bodies = random_bodies(rng, count(rng));
        for (const Classification sem : {Classification::kUnion, Classification::kPaper}) {
          ClassifyParams p;
          p.semantics = sem;
          Classifier ref(cam, sz.w, sz.h, sz.decimate, fmt, DepthGate{0.5F, 4.0F}, 2);
          ProximitySummary a, none;
          ASSERT_EQ(ref.classify(frame, Iso3::Identity(), arm, {}, table, p, none, ClassifyImpl::kScalar),
                    ClassifyStatus::kOk);
          const std::vector<Label> labels_without(ref.labels().begin(), ref.labels().end());
          ASSERT_EQ(ref.classify(frame, Iso3::Identity(), arm, bodies, table, p, a, ClassifyImpl::kScalar),
                    ClassifyStatus::kOk);
          std::size_t self = 0, removed = 0;
          for (std::size_t i = 0; i < ref.pixels(); ++i) {
            self += ref.deciding_cylinder()[i] == kBodyCapsule;
            removed += ref.deciding_cylinder()[i] == kBodyCapsule && labels_without[i] == Label::kObstacle;
          }
          ++runs;
          with_self += self > 0;
          with_removed_obstacle += removed > 0;
          EXPECT_EQ(a.obstacle_points + static_cast<std::int32_t>(removed), none.obstacle_points);
          for (const std::string& t : targets) {
            for (const PixelOutputs out : {PixelOutputs::kStore, PixelOutputs::kSummaryOnly}) {
              Classifier simd(cam, sz.w, sz.h, sz.decimate, fmt, DepthGate{0.5F, 4.0F}, 2);
              ASSERT_TRUE(simd.set_simd_target(t));
              ProximitySummary b;
              ASSERT_EQ(
                  simd.classify(frame, Iso3::Identity(), arm, bodies, table, p, b, ClassifyImpl::kSimd, out),
                  ClassifyStatus::kOk);
              const std::string what = t + " " + std::to_string(sz.w) + (sz.decimate ? " decimated" : "") +
                                       (fmt == DepthFormat::kKinect11 ? " kinect11" : " mm") +
                                       (sem == Classification::kPaper ? " paper" : " union") +
                                       (out == PixelOutputs::kStore ? " stored" : " summary-only") +
                                       " trial " + std::to_string(trial);
              expect_same_summary(a, b, what, 1e-5);
              if (out == PixelOutputs::kStore) {
                std::size_t label_diff = 0, cyl_diff = 0;
                for (std::size_t i = 0; i < ref.pixels(); ++i) {
                  label_diff += ref.labels()[i] != simd.labels()[i];
                  cyl_diff += ref.deciding_cylinder()[i] != simd.deciding_cylinder()[i];
                }
                EXPECT_EQ(label_diff, 0U) << what;
                EXPECT_EQ(cyl_diff, 0U) << what;
              }
            }
          }
        }
      }
    }
  }
  EXPECT_EQ(with_self, runs);
  EXPECT_GT(with_removed_obstacle, runs / 2);
}

}  // namespace
}  // namespace proxguard
