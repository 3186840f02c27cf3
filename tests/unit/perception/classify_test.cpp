// Classification (Section 2.3, Tables 1-2) and the proximity summary (eq. 1): hand-computed
// labels and forces, a case where `paper` and `union` differ, speckle rejection, and the SIMD
// pass against the scalar reference (every compiled target) on seeded random and real frames.
#include "proxguard/perception/classify.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <random>

#include "proxguard/perception/depth_io.hpp"
#include "proxguard/sim/render.hpp"
#include "support/alloc_counter.hpp"
#include "support/test_support.hpp"

namespace proxguard {
namespace {

/// A constant law (1 per m^2) so the forces are the pixel areas.
struct UnitLaw {
  double operator()(double /*d*/) const { return 1.0; }
};

/// Cylinder whose axis is the sensor's +x axis through sensor point (0, 0, z0): cylinder
/// frame x = sensor y, y = sensor z, z = sensor x (right-handed). p_cyl = (y, z - z0, x).
Iso3 axis_along_sensor_x(double z0) {
  Iso3 sensor_from_cyl = Iso3::Identity();
  sensor_from_cyl.linear().col(0) = Vec3::UnitY();
  sensor_from_cyl.linear().col(1) = Vec3::UnitZ();
  sensor_from_cyl.linear().col(2) = Vec3::UnitX();
  sensor_from_cyl.translation() = Vec3(0.0, 0.0, z0);
  return sensor_from_cyl.inverse();
}

/// A 4x2 pinhole (fx = fy = 10, cx = -0.5, cy = 0): ray x/z = 0.05, 0.15, 0.25, 0.35; ray y/z = 0, 0.1.
Camera tiny_camera() {
  CameraConfig cfg;
  cfg.model = CameraModelKind::kPinhole;
  cfg.fx = cfg.fy = 10.0;
  cfg.cx = -0.5;
  cfg.cy = 0.0;
  return Camera(cfg, 4, 2, false);
}

ClassifyParams hand_params(Classification semantics) {
  ClassifyParams p;
  p.semantics = semantics;
  p.kshp = 1.0;
  p.sensing_range_m = 0.5;
  p.min_obstacle_points = 0;
  return p;
}

TEST(Classify, HandComputedLabelsAndForces) {
  const Camera cam = tiny_camera();
  Classifier cl(cam, 4, 2, false, DepthFormat::kKinect11, DepthGate{0.5F, 4.0F}, 1);
  // Row 0 (y = 0): d = 2.1 -> p_cyl = (0, 0.1, 0.105): radial 0.1 < 0.2 -> manipulator;
  //   d = 2.4 -> (0, 0.4, 0.36): radial 0.4 in [0.2, 0.5) -> obstacle, surface 0.2;
  //   d = 3.0 -> radial 1.0 -> ignored; 0 -> invalid.
  // Row 1 (y = 0.1 d): d = 1.7 -> (0.17, -0.3, 0.085): radial 0.34482 -> obstacle;
  //   d = 1.9 -> (0.19, -0.1, 0.285): radial 0.21471 -> obstacle, surface 0.01471;
  //   d = 10 (beyond 4 m) and 0.3 (below 0.5 m) -> invalid.
  const std::vector<float> depth = {2.1F, 2.4F, 3.0F, 0.0F, 1.7F, 1.9F, 10.0F, 0.3F};
  const CylinderPose cyl{axis_along_sensor_x(2.0), 0.2, 1.0};
  ForceTable table;
  table.build(UnitLaw{}, 1.0);
  for (const ClassifyImpl impl : {ClassifyImpl::kScalar, ClassifyImpl::kSimd}) {
    ProximitySummary s;
    ASSERT_EQ(cl.classify_m(depth, Iso3::Identity(), {&cyl, 1}, table, hand_params(Classification::kUnion), s,
                            impl),
              ClassifyStatus::kOk);
    const std::vector<Label> expect = {Label::kManipulator, Label::kObstacle, Label::kIgnored,
                                       Label::kInvalid,     Label::kObstacle, Label::kObstacle,
                                       Label::kInvalid,     Label::kInvalid};
    ASSERT_EQ(std::vector<Label>(cl.labels().begin(), cl.labels().end()), expect);
    EXPECT_EQ(cl.deciding_cylinder()[0], 0);
    EXPECT_EQ(cl.deciding_cylinder()[1], 0);
    EXPECT_EQ(cl.deciding_cylinder()[2], kNoCylinder);
    EXPECT_EQ(cl.deciding_cylinder()[3], kNoCylinder);
    EXPECT_EQ(s.valid_points, 5);
    EXPECT_EQ(s.invalid_points, 3);
    EXPECT_EQ(s.obstacle_points, 3);
    const CylinderProximity& c = s.cylinders[0];
    EXPECT_EQ(c.obstacle_points, 3);
    EXPECT_EQ(c.manipulator_points, 1);
    EXPECT_NEAR(c.min_distance_m, std::sqrt(0.19 * 0.19 + 0.1 * 0.1) - 0.2, 1e-6);
    EXPECT_TRUE(c.min_point.isApprox(Vec3(0.285, 0.19, 1.9), 1e-6));
    // Each force = area d^2 / (fx fy) * 1, from the point towards the axis (sensor = base frame):
    // towards the axis in the sensor frame = (0, -y, -(z - 2)) / radial.
    Vec3 f = Vec3::Zero();
    double area = 0.0;
    const double pts[3][3] = {{0.36, 0.0, 2.4}, {0.085, 0.17, 1.7}, {0.285, 0.19, 1.9}};
    Vec3 fz = Vec3::Zero();
    double fsum = 0.0;
    for (const auto& p : pts) {
      const double a = p[2] * p[2] / 100.0;
      const double radial = std::hypot(p[1], p[2] - 2.0);
      f += a * Vec3(0.0, -p[1], -(p[2] - 2.0)) / radial;
      area += a;
      fsum += a;
      fz += a * Vec3(p[0], 0.0, 2.0);  // application point on the axis
    }
    EXPECT_NEAR(c.obstacle_area_m2, area, 1e-6);
    EXPECT_TRUE(c.force.isApprox(f, 1e-5)) << c.force.transpose() << " vs " << f.transpose();
    EXPECT_NEAR(c.force_magnitude_sum, fsum, 1e-6);
    EXPECT_TRUE(c.application_point.isApprox(fz / fsum, 1e-5)) << c.application_point.transpose();
    EXPECT_NEAR(c.obstacle_centroid.x(), (0.0576 * 0.36 + 0.0289 * 0.085 + 0.0361 * 0.285) / fsum, 1e-5);
  }
}

TEST(Classify, ConservativeOcclusionPushesFromTheHiddenSegmentBehindASurface) {
  // The cylinder of HandComputedLabelsAndForces (axis = sensor x through (0, 0, 2), radius 0.2,
  // band 0 < x < 1, SR 0.5), occlusion depth 0.3. In the cylinder frame the ray of pixel
  // (rx, ry) has direction m = (ry, 1, rx) and origin (0, -2, 0), so the point nearest to the
  // axis line is at t* = 2 / (1 + ry^2).
  //  (0,0) rx 0.05, d 1.3: measured (0, -0.7, 0.065), radial 0.7 >= SR: ignored. Hidden segment
  //        [1.3, 1.6], t* = 2 -> t_c = 1.6: (0, -0.4, 0.08), radial 0.4: obstacle, s = 0.2.
  //  (0,1) rx 0.15, d 1.0: t_c = 1.3: (0, -0.7, 0.195), radial 0.7: ignored (the surface is
  //        more than 0.3 m in front of the sensing volume: it hides it but does not push).
  //  (0,2) rx 0.25, d 1.85: (0, -0.15, 0.4625), radial 0.15 < 0.2: manipulator, no candidate.
  //  (0,3) rx 0.35, d 1.75: measured (0, -0.25, 0.6125), s = 0.05; t_c = 2 lies on the axis, so
  //        the candidate is the entry point: b = -0.25, a = 1, c = 0.0225, e = 0.25 - 0.2 = 0.05,
  //        t = 1.8: (0, -0.2, 0.63), s = 0 (the hidden segment reaches the arm).
  //  (1,0) rx 0.05, ry 0.1, d 1.3: measured (0.13, -0.7, 0.065): ignored; t* = 1.9802 -> t_c =
  //        1.6: (0.16, -0.4, 0.08), radial sqrt(0.1856): obstacle.
  const Camera cam = tiny_camera();
  Classifier cl(cam, 4, 2, false, DepthFormat::kKinect11, DepthGate{0.5F, 4.0F}, 1);
  const std::vector<float> depth = {1.3F, 1.0F, 1.85F, 1.75F, 1.3F, 0.0F, 0.0F, 0.0F};
  const CylinderPose cyl{axis_along_sensor_x(2.0), 0.2, 1.0};
  ForceTable table;
  table.build(UnitLaw{}, 1.0);
  ClassifyParams p = hand_params(Classification::kUnion);
  p.occlusion = Occlusion::kConservative;
  p.occlusion_depth_m = 0.3;
  for (const ClassifyImpl impl : {ClassifyImpl::kScalar, ClassifyImpl::kSimd}) {
    ProximitySummary s;
    ASSERT_EQ(cl.classify_m(depth, Iso3::Identity(), {&cyl, 1}, table, p, s, impl), ClassifyStatus::kOk);
    const std::vector<Label> expect = {Label::kObstacle, Label::kIgnored,  Label::kManipulator,
                                       Label::kObstacle, Label::kObstacle, Label::kInvalid,
                                       Label::kInvalid,  Label::kInvalid};
    ASSERT_EQ(std::vector<Label>(cl.labels().begin(), cl.labels().end()), expect);
    const CylinderProximity& c = s.cylinders[0];
    EXPECT_EQ(c.obstacle_points, 3);
    EXPECT_EQ(c.hidden_points, 2);  // (0,0) and (1,0): only their hidden segments are near
    EXPECT_EQ(s.hidden_points, 2);
    EXPECT_EQ(s.obstacle_points, 3);
    EXPECT_EQ(c.manipulator_points, 1);
    EXPECT_EQ(c.min_distance_m, 0.0);
    EXPECT_TRUE(c.min_point.isApprox(Vec3(0.63, 0.0, 1.8), 1e-5)) << c.min_point.transpose();
    // Forces: area t_c^2 / 100 towards the axis, (0, -y, -(z - 2)) / radial in the sensor frame.
    const double pts[3][3] = {{0.08, 0.0, 1.6}, {0.63, 0.0, 1.8}, {0.08, 0.16, 1.6}};
    Vec3 f = Vec3::Zero();
    double area = 0.0;
    for (const auto& q : pts) {
      const double a = q[2] * q[2] / 100.0;
      f += a * Vec3(0.0, -q[1], -(q[2] - 2.0)) / std::hypot(q[1], q[2] - 2.0);
      area += a;
    }
    EXPECT_NEAR(c.obstacle_area_m2, area, 1e-6);
    EXPECT_TRUE(c.force.isApprox(f, 1e-5)) << c.force.transpose() << " vs " << f.transpose();

    // The same frame ignoring occlusion: only (0,3) is an obstacle, at its measured point.
    ClassifyParams q = p;
    q.occlusion = Occlusion::kIgnore;
    ProximitySummary t;
    ASSERT_EQ(cl.classify_m(depth, Iso3::Identity(), {&cyl, 1}, table, q, t, impl), ClassifyStatus::kOk);
    EXPECT_EQ(t.cylinders[0].obstacle_points, 1);
    EXPECT_EQ(t.cylinders[0].hidden_points, 0);
    EXPECT_NEAR(t.cylinders[0].min_distance_m, 0.05, 1e-6);
    // Depth 0 behind a surface: the conservative pass is the measured one.
    q.occlusion = Occlusion::kConservative;
    q.occlusion_depth_m = 0.0;
    ProximitySummary u;
    ASSERT_EQ(cl.classify_m(depth, Iso3::Identity(), {&cyl, 1}, table, q, u, impl), ClassifyStatus::kOk);
    EXPECT_EQ(u.cylinders[0].obstacle_points, 1);
    EXPECT_NEAR(u.cylinders[0].min_distance_m, 0.05, 1e-6);
    EXPECT_TRUE(u.cylinders[0].force.isApprox(t.cylinders[0].force, 1e-6));
    // A depth that is not finite or negative is refused, not clamped.
    q.occlusion_depth_m = -0.1;
    EXPECT_EQ(cl.classify_m(depth, Iso3::Identity(), {&cyl, 1}, table, q, u, impl), ClassifyStatus::kBadPose);
    // The paper's Table 1 stages have no hidden points: kPaper ignores the occlusion setting.
    q = p;
    q.semantics = Classification::kPaper;
    ASSERT_EQ(cl.classify_m(depth, Iso3::Identity(), {&cyl, 1}, table, q, u, impl), ClassifyStatus::kOk);
    EXPECT_EQ(u.cylinders[0].obstacle_points, 1);
    EXPECT_EQ(u.cylinders[0].hidden_points, 0);
  }
}

TEST(Classify, PaperAndUnionDiffer) {
  // Two cylinders along sensor x: cylinder 0 through z = 2, cylinder 1 through z = 3.
  // Pixel (0, 1): d = 2.4 is obstacle for cylinder 0 (radial 0.4) and lies in cylinder 1's
  // band beyond SR (radial 0.6): Table 2 resets it to ignored; union keeps it obstacle.
  // Pixel (0, 2): d = 3.0 is inside cylinder 1 in both.
  const Camera cam = tiny_camera();
  Classifier cl(cam, 4, 2, false, DepthFormat::kKinect11, DepthGate{0.5F, 4.0F}, 2);
  const std::vector<float> depth = {2.1F, 2.4F, 3.0F, 0.0F, 0.0F, 0.0F, 0.0F, 0.0F};
  const std::array<CylinderPose, 2> cyl{CylinderPose{axis_along_sensor_x(2.0), 0.2, 1.0},
                                        CylinderPose{axis_along_sensor_x(3.0), 0.2, 1.0}};
  ForceTable table;
  table.build(UnitLaw{}, 1.0);
  for (const ClassifyImpl impl : {ClassifyImpl::kScalar, ClassifyImpl::kSimd}) {
    ProximitySummary su, sp;
    ASSERT_EQ(
        cl.classify_m(depth, Iso3::Identity(), cyl, table, hand_params(Classification::kUnion), su, impl),
        ClassifyStatus::kOk);
    EXPECT_EQ(cl.labels()[1], Label::kObstacle);
    EXPECT_EQ(cl.deciding_cylinder()[1], 0);
    EXPECT_EQ(cl.labels()[2], Label::kManipulator);
    EXPECT_EQ(cl.deciding_cylinder()[2], 1);
    ASSERT_EQ(
        cl.classify_m(depth, Iso3::Identity(), cyl, table, hand_params(Classification::kPaper), sp, impl),
        ClassifyStatus::kOk);
    EXPECT_EQ(cl.labels()[0], Label::kManipulator);
    EXPECT_EQ(cl.labels()[1], Label::kIgnored);
    EXPECT_EQ(cl.deciding_cylinder()[1], kNoCylinder);
    EXPECT_EQ(cl.labels()[2], Label::kManipulator);
    EXPECT_EQ(su.obstacle_points, 1);
    EXPECT_EQ(sp.obstacle_points, 0);
    EXPECT_EQ(sp.cylinders[0].obstacle_points, 0);
    EXPECT_TRUE(std::isinf(sp.cylinders[0].min_distance_m));
  }
}

TEST(Classify, SpeckleRejectionAndStatusCodes) {
  const Camera cam = tiny_camera();
  Classifier cl(cam, 4, 2, false, DepthFormat::kKinect11, DepthGate{0.5F, 4.0F}, 1);
  const std::vector<float> depth = {2.1F, 2.4F, 3.0F, 0.0F, 1.7F, 1.9F, 10.0F, 0.3F};
  const CylinderPose cyl{axis_along_sensor_x(2.0), 0.2, 1.0};
  ForceTable table;
  table.build(UnitLaw{}, 1.0);
  ClassifyParams p = hand_params(Classification::kUnion);
  p.min_obstacle_points = 4;  // 3 obstacle points: speckle
  ProximitySummary s;
  ASSERT_EQ(cl.classify_m(depth, Iso3::Identity(), {&cyl, 1}, table, p, s), ClassifyStatus::kOk);
  EXPECT_EQ(s.obstacle_points, 3);  // the labels stay
  EXPECT_EQ(s.cylinders[0].obstacle_points, 0);
  EXPECT_TRUE(s.cylinders[0].force.isZero());
  p.min_obstacle_points = 0;
  p.min_obstacle_area_m2 = 1.0;  // area ~0.12 m^2
  ASSERT_EQ(cl.classify_m(depth, Iso3::Identity(), {&cyl, 1}, table, p, s), ClassifyStatus::kOk);
  EXPECT_EQ(s.cylinders[0].obstacle_points, 0);
  EXPECT_EQ(cl.classify_m(std::vector<float>(7, 1.0F), Iso3::Identity(), {&cyl, 1}, table, p, s),
            ClassifyStatus::kBadFrameSize);
  EXPECT_EQ(cl.classify_m(depth, Iso3::Identity(), {}, table, p, s), ClassifyStatus::kBadCylinderCount);
  CylinderPose nan_pose = cyl;
  nan_pose.cylinder_from_sensor.translation().x() = std::nan("");
  EXPECT_EQ(cl.classify_m(depth, Iso3::Identity(), {&nan_pose, 1}, table, p, s), ClassifyStatus::kBadPose);
}

/// Two cylinders in front of the sensor, jittered by `rng`: an upper arm hanging down-forward
/// and a lower arm reaching sideways (sensor frame: x right, y down, z forward).
std::array<CylinderPose, 2> random_arm(std::mt19937& rng) {
  std::uniform_real_distribution<double> j(-0.1, 0.1);
  const auto pose = [&](Vec3 origin, Vec3 axis) {
    Iso3 sensor_from_cyl = Iso3::Identity();
    sensor_from_cyl.linear() =
        Eigen::Quaterniond::FromTwoVectors(Vec3::UnitZ(), axis.normalized()).toRotationMatrix();
    sensor_from_cyl.translation() = origin;
    return sensor_from_cyl.inverse();
  };
  const Vec3 o0(-0.3 + j(rng), -0.4 + j(rng), 1.3 + j(rng));
  const Vec3 a0(0.3 + j(rng), 1.0, -0.2 + j(rng));
  const Vec3 o1 = o0 + 0.6 * a0.normalized();
  const Vec3 a1(1.0, 0.2 + j(rng), 0.5 + j(rng));
  return {CylinderPose{pose(o0, a0), 0.15, 0.6}, CylinderPose{pose(o1, a1), 0.25, 0.5}};
}

/// Uniformly random depths (Kinect raw 450-1060 or 300-4500 mm) with 1 in 20 samples missing.
std::vector<std::uint16_t> random_frame(std::mt19937& rng, int w, int h, DepthFormat fmt) {
  std::vector<std::uint16_t> frame(static_cast<std::size_t>(w) * static_cast<std::size_t>(h));
  std::uniform_int_distribution<int> raw(450, 1060), mm(300, 4500), hole(0, 19);
  for (auto& v : frame) {
    v = static_cast<std::uint16_t>(fmt == DepthFormat::kKinect11 ? raw(rng) : mm(rng));
    if (hole(rng) == 0) v = fmt == DepthFormat::kKinect11 ? kKinectNoReading : 0;
  }
  return frame;
}

/// The summaries agree: counts, minima and their points exactly; the sums within `rel` of
/// their scale (the SIMD pass sums in another order; 0 = bit for bit).
void expect_same_summary(const ProximitySummary& a, const ProximitySummary& b, const std::string& what,
                         double rel) {
  EXPECT_EQ(a.num_cylinders, b.num_cylinders) << what;
  EXPECT_EQ(a.valid_points, b.valid_points) << what;
  EXPECT_EQ(a.ignored_points, b.ignored_points) << what;
  EXPECT_EQ(a.manipulator_points, b.manipulator_points) << what;
  EXPECT_EQ(a.obstacle_points, b.obstacle_points) << what;
  EXPECT_EQ(a.hidden_points, b.hidden_points) << what;
  EXPECT_EQ(a.invalid_points, b.invalid_points) << what;
  for (int k = 0; k < a.num_cylinders; ++k) {
    const auto& p = a.cylinders[static_cast<std::size_t>(k)];
    const auto& q = b.cylinders[static_cast<std::size_t>(k)];
    EXPECT_EQ(p.manipulator_points, q.manipulator_points) << what << " cyl " << k;
    EXPECT_EQ(p.obstacle_points, q.obstacle_points) << what << " cyl " << k;
    EXPECT_EQ(p.hidden_points, q.hidden_points) << what << " cyl " << k;
    EXPECT_EQ(p.min_distance_m, q.min_distance_m) << what << " cyl " << k;
    EXPECT_EQ(p.min_point, q.min_point) << what << " cyl " << k;
    const double scale = std::max(p.force_magnitude_sum, 1e-30);
    EXPECT_LE((p.force - q.force).norm(), rel * scale) << what << " cyl " << k;
    EXPECT_LE(std::abs(p.force_magnitude_sum - q.force_magnitude_sum), rel * scale) << what;
    EXPECT_LE(std::abs(p.obstacle_area_m2 - q.obstacle_area_m2), rel * std::max(p.obstacle_area_m2, 1e-30))
        << what;
    EXPECT_LE((p.application_point - q.application_point).norm(), rel * (1.0 + p.application_point.norm()))
        << what;
    EXPECT_LE((p.obstacle_centroid - q.obstacle_centroid).norm(), rel * (1.0 + p.obstacle_centroid.norm()))
        << what;
  }
}

void expect_same(const Classifier& ref, const ProximitySummary& a, const Classifier& simd,
                 const ProximitySummary& b, const std::string& what) {
  ASSERT_EQ(ref.pixels(), simd.pixels());
  std::size_t label_diff = 0, cyl_diff = 0, depth_diff = 0;
  for (std::size_t i = 0; i < ref.pixels(); ++i) {
    label_diff += ref.labels()[i] != simd.labels()[i];
    cyl_diff += ref.deciding_cylinder()[i] != simd.deciding_cylinder()[i];
    depth_diff += ref.depth_m()[i] != simd.depth_m()[i];
  }
  EXPECT_EQ(label_diff, 0U) << what;
  EXPECT_EQ(cyl_diff, 0U) << what;
  EXPECT_EQ(depth_diff, 0U) << what;
  expect_same_summary(a, b, what, 1e-5);
}

TEST(AllTargets, SimdEqualsScalarOnSeededRandomFrames) {
  const std::vector<std::string> targets = simd_targets();
  ASSERT_FALSE(targets.empty());
  std::string names;
  for (const auto& t : targets) names += " " + t;
  std::printf("SIMD targets compiled and supported:%s (dispatch picks %s)\n", names.c_str(),
              simd_target_name());
  EXPECT_EQ(targets.front(), simd_target_name());
  EXPECT_EQ(targets.back(), "SCALAR");
  std::mt19937 rng(20240611);
  SigmoidForceLaw law;
  law.rho_m = 0.45;
  ForceTable table;
  table.build(law, 0.45);
  int obstacle_frames = 0, hidden_frames = 0;
  for (const bool decimate : {true, false}) {
    for (const DepthFormat fmt : {DepthFormat::kKinect11, DepthFormat::kMillimetre}) {
      const Camera cam(CameraConfig{}, 640, 480, decimate);
      Classifier ref(cam, 640, 480, decimate, fmt, DepthGate{0.5F, 4.0F}, 2);
      Classifier simd(cam, 640, 480, decimate, fmt, DepthGate{0.5F, 4.0F}, 2);
      const std::vector<std::uint16_t> frame = random_frame(rng, 640, 480, fmt);
      const auto arm = random_arm(rng);
      for (const int mode : {0, 1, 2}) {  // union, union + conservative occlusion, paper
        const Classification sem = mode == 2 ? Classification::kPaper : Classification::kUnion;
        ClassifyParams p;
        p.semantics = sem;
        p.occlusion = mode == 1 ? Occlusion::kConservative : Occlusion::kIgnore;
        ProximitySummary a;
        ASSERT_EQ(ref.classify(frame, Iso3::Identity(), arm, table, p, a, ClassifyImpl::kScalar),
                  ClassifyStatus::kOk);
        obstacle_frames += a.cylinders[0].obstacle_points > 0 && a.cylinders[1].obstacle_points > 0;
        hidden_frames += a.cylinders[0].hidden_points > 0 && a.cylinders[1].hidden_points > 0;
        for (const std::string& t : targets) {
          ASSERT_TRUE(simd.set_simd_target(t));
          ASSERT_EQ(std::string(simd.simd_target()), t);
          ProximitySummary b;
          ASSERT_EQ(simd.classify(frame, Iso3::Identity(), arm, table, p, b, ClassifyImpl::kSimd),
                    ClassifyStatus::kOk);
          expect_same(ref, a, simd, b,
                      t + (decimate ? " 320" : " 640") +
                          (mode == 2   ? " paper"
                           : mode == 1 ? " union conservative"
                                       : " union") +
                          (fmt == DepthFormat::kKinect11 ? " kinect11" : " mm"));
        }
      }
    }
  }
  EXPECT_EQ(obstacle_frames, 12);  // every frame exercised both cylinders' force sums
  EXPECT_EQ(hidden_frames, 4);     // and, conservative, both cylinders' hidden candidates
}

TEST(AllTargets, SummaryOnlyGivesTheStoredSummaryAndStoresNoPixels) {
  // PixelOutputs::kSummaryOnly (the daemon's every frame) must give the kStore summary bit for
  // bit, with every implementation, size (640 and 320 wide, and 250 wide for the vector row
  // tails), format and semantics; the min_point comes from the depth kept with the minimum,
  // not from the (unwritten) depth image. A fresh classifier's labels stay kInvalid.
  std::mt19937 rng(77);
  ForceTable table;
  table.build(SigmoidForceLaw{1.0, 0.45, 6.0}, 0.45);
  std::vector<std::string> impls = simd_targets();
  impls.emplace_back("reference");
  struct Size {
    int w, h;
    bool decimate;
  };
  int with_obstacle = 0, runs = 0;
  for (const Size sz : {Size{640, 480, false}, Size{640, 480, true}, Size{250, 37, false}}) {
    const Camera cam(CameraConfig{}, sz.w, sz.h, sz.decimate);
    for (const DepthFormat fmt : {DepthFormat::kKinect11, DepthFormat::kMillimetre}) {
      const std::vector<std::uint16_t> frame = random_frame(rng, sz.w, sz.h, fmt);
      const auto arm = random_arm(rng);
      for (const Classification sem : {Classification::kUnion, Classification::kPaper}) {
        ClassifyParams p;
        p.semantics = sem;
        for (const std::string& t : impls) {
          const bool ref = t == "reference";
          const ClassifyImpl impl = ref ? ClassifyImpl::kScalar : ClassifyImpl::kSimd;
          Classifier stored(cam, sz.w, sz.h, sz.decimate, fmt, DepthGate{0.5F, 4.0F}, 2);
          Classifier summary_only(cam, sz.w, sz.h, sz.decimate, fmt, DepthGate{0.5F, 4.0F}, 2);
          if (!ref) {
            ASSERT_TRUE(stored.set_simd_target(t));
            ASSERT_TRUE(summary_only.set_simd_target(t));
          }
          ProximitySummary a, b;
          ASSERT_EQ(stored.classify(frame, Iso3::Identity(), arm, table, p, a, impl, PixelOutputs::kStore),
                    ClassifyStatus::kOk);
          ASSERT_EQ(summary_only.classify(frame, Iso3::Identity(), arm, table, p, b, impl,
                                          PixelOutputs::kSummaryOnly),
                    ClassifyStatus::kOk);
          const std::string what = t + " " + std::to_string(sz.w) + (sz.decimate ? " decimated" : "") +
                                   (fmt == DepthFormat::kKinect11 ? " kinect11" : " mm") +
                                   (sem == Classification::kPaper ? " paper" : " union");
          expect_same_summary(a, b, what, 0.0);
          ++runs;
          with_obstacle += a.cylinders[0].obstacle_points > 0 && a.cylinders[1].obstacle_points > 0;
          EXPECT_TRUE(std::all_of(summary_only.labels().begin(), summary_only.labels().end(), [](Label l) {
            return l == Label::kInvalid;
          })) << what;
          // The stored pass did write labels (the frame has valid pixels).
          EXPECT_FALSE(std::all_of(stored.labels().begin(), stored.labels().end(), [](Label l) {
            return l == Label::kInvalid;
          })) << what;
        }
      }
    }
  }
  EXPECT_EQ(with_obstacle, runs);  // every run exercised both cylinders' minima and force sums
}

TEST(AllTargets, OddWidthUsesScalarTail) {
  std::mt19937 rng(5);
  CameraConfig cfg;
  const Camera cam(cfg, 250, 37, false);
  Classifier ref(cam, 250, 37, false, DepthFormat::kKinect11, DepthGate{0.5F, 4.0F}, 2);
  Classifier simd(cam, 250, 37, false, DepthFormat::kKinect11, DepthGate{0.5F, 4.0F}, 2);
  std::vector<std::uint16_t> frame(250 * 37);
  std::uniform_int_distribution<int> raw(450, 1060);
  for (auto& v : frame) v = static_cast<std::uint16_t>(raw(rng));
  ForceTable table;
  table.build(SigmoidForceLaw{}, 0.5);
  const auto arm = random_arm(rng);
  ProximitySummary a, b;
  ASSERT_EQ(ref.classify(frame, Iso3::Identity(), arm, table, ClassifyParams{}, a, ClassifyImpl::kScalar),
            ClassifyStatus::kOk);
  EXPECT_FALSE(simd.set_simd_target("NEON"));
  for (const std::string& t : simd_targets()) {
    ASSERT_TRUE(simd.set_simd_target(t));
    ASSERT_EQ(simd.classify(frame, Iso3::Identity(), arm, table, ClassifyParams{}, b, ClassifyImpl::kSimd),
              ClassifyStatus::kOk);
    expect_same(ref, a, simd, b, t + " 250x37");
  }
}

TEST(AllTargets, ImageRegionCullingIsConservative) {
  // Small cylinders at random places (also partly outside the view and behind the sensor) in a
  // frame of random depths: the SIMD pass skips pixels outside the per-row bounds of the sensing
  // volumes; the scalar reference evaluates every pixel, so equal labels mean the bounds are
  // conservative.
  std::mt19937 rng(99);
  std::uniform_real_distribution<double> ux(-2.0, 2.0), uz(-0.5, 3.5), ua(-1.0, 1.0);
  const Camera cam(CameraConfig{}, 640, 480, true);
  Classifier ref(cam, 640, 480, true, DepthFormat::kKinect11, DepthGate{0.5F, 4.0F}, 1);
  Classifier simd(cam, 640, 480, true, DepthFormat::kKinect11, DepthGate{0.5F, 4.0F}, 1);
  std::vector<std::uint16_t> frame(640 * 480);
  std::uniform_int_distribution<int> raw(450, 1060);
  for (auto& v : frame) v = static_cast<std::uint16_t>(raw(rng));
  ForceTable table;
  table.build(SigmoidForceLaw{}, 0.45);
  int seen = 0, hidden = 0;
  for (int trial = 0; trial < 100; ++trial) {
    // One draw per statement: the order of evaluation of function arguments differs between
    // compilers (GCC right to left, clang left to right), and the trials must be the same.
    Vec3 axis, position;
    for (int k = 0; k < 3; ++k) axis[k] = ua(rng);
    position.x() = ux(rng);
    position.y() = ux(rng) * 0.7;
    position.z() = uz(rng);
    Iso3 sensor_from_cyl = Iso3::Identity();
    sensor_from_cyl.linear() =
        Eigen::Quaterniond::FromTwoVectors(Vec3::UnitZ(), axis.normalized()).toRotationMatrix();
    sensor_from_cyl.translation() = position;
    const CylinderPose cyl{sensor_from_cyl.inverse(), 0.1, 0.3};
    ClassifyParams p;
    p.sensing_range_m = 0.25;
    p.min_obstacle_points = 0;
    // Odd trials: conservative occlusion, whose bounds start occlusion_depth_m nearer.
    if (trial % 2 == 1) {
      p.occlusion = Occlusion::kConservative;
      p.occlusion_depth_m = 0.1 * (trial % 7);
    }
    ProximitySummary a, b;
    ASSERT_EQ(ref.classify(frame, Iso3::Identity(), {&cyl, 1}, table, p, a, ClassifyImpl::kScalar),
              ClassifyStatus::kOk);
    for (const std::string& t : simd_targets()) {
      ASSERT_TRUE(simd.set_simd_target(t));
      ASSERT_EQ(simd.classify(frame, Iso3::Identity(), {&cyl, 1}, table, p, b, ClassifyImpl::kSimd),
                ClassifyStatus::kOk);
      expect_same(ref, a, simd, b, t + " trial " + std::to_string(trial));
    }
    seen += a.obstacle_points > 0 && a.obstacle_points + a.manipulator_points < a.valid_points / 4;
    hidden += a.cylinders[0].hidden_points > 0;
  }
  EXPECT_GT(seen, 10);    // many trials had a small sensing volume inside the view
  EXPECT_GT(hidden, 10);  // and many conservative ones hidden candidates
}

/// Depth along pixel ray u (sensor frame, z = 1) at which the point lands on a boundary of
/// cylinder `cyl`'s volume or sensing volume (kind 0: radial = SR, 1: radial = r, 2: z = 0,
/// 3: z = Kshp l, 4: radial = SR on the far side), or NaN when the ray misses it.
double boundary_depth(const CylinderPose& cyl, const ClassifyParams& p, const Vec3& u, int kind) {
  const Vec3 a = cyl.cylinder_from_sensor.linear() * u;  // p_cyl(d) = d a + b
  const Vec3 b = cyl.cylinder_from_sensor.translation();
  if (kind == 2 || kind == 3) {
    const double z = kind == 2 ? 0.0 : p.kshp * cyl.length_m;
    return std::abs(a.z()) < 1e-12 ? std::nan("") : (z - b.z()) / a.z();
  }
  const double r = kind == 1 ? cyl.radius_m : p.sensing_range_m;
  const double qa = a.x() * a.x() + a.y() * a.y();
  const double qb = 2.0 * (a.x() * b.x() + a.y() * b.y());
  const double qc = b.x() * b.x() + b.y() * b.y() - r * r;
  const double disc = qb * qb - 4.0 * qa * qc;
  if (qa < 1e-12 || disc < 0.0) return std::nan("");
  return (-qb + (kind == 4 ? 1.0 : -1.0) * std::sqrt(disc)) / (2.0 * qa);
}

TEST(AllTargets, EarlyOutsAreExactAtTheBounds) {
  // Property test of the SIMD pass's shortcuts against the scalar reference (which evaluates
  // every pixel with the full arithmetic): the per-row sensing-volume bounds (vectors and
  // cylinders skipped), and the Kinect decode windows (table entries fetched by an in-register
  // permutation instead of a gather). Seeded random cylinders (1-2, anywhere in front of or
  // beside the sensor, random radius, length, Kshp, SR); half of the pixels are put exactly on
  // (and 1-2 float ulps either side of) a boundary of some cylinder's volume or sensing volume:
  // radial = SR, radial = r, z = 0, z = Kshp l. Metres frames test the bounds on those exact
  // points; Kinect frames of smooth surfaces with steps and holes test the decode windows (both
  // the window and the gather fallback) and the bounds on quantised depths. Labels, deciding
  // cylinders, depths, counts and minima must be bit-identical for every compiled target.
  std::mt19937 rng(7031);
  std::uniform_real_distribution<double> u01(0.0, 1.0);
  ForceTable table;
  table.build(SigmoidForceLaw{1.0, 0.6, 6.0}, 0.6);
  const std::vector<std::string> targets = simd_targets();
  long boundary_pixels = 0, claimed = 0;
  for (int trial = 0; trial < 10; ++trial) {
    const bool decimate = trial % 3 == 2;
    const int ncyl = 1 + trial % 2;
    const Camera cam(CameraConfig{}, 640, 480, decimate);
    const int w = cam.width(), h = cam.height();
    ClassifyParams p;
    p.kshp = 1.0 + 0.5 * u01(rng);
    p.sensing_range_m = 0.1 + 0.5 * u01(rng);
    p.min_obstacle_points = 0;
    std::vector<CylinderPose> cyl;
    for (int k = 0; k < ncyl; ++k) {
      // One draw per statement (the evaluation order of function arguments differs between
      // GCC and clang; the trials must be the same).
      Vec3 axis, position;
      for (int i = 0; i < 3; ++i) axis[i] = u01(rng) - 0.5;
      position.x() = 2.0 * u01(rng) - 1.0;
      position.y() = 1.4 * u01(rng) - 0.7;
      position.z() = 0.3 + 2.5 * u01(rng);
      Iso3 sensor_from_cyl = Iso3::Identity();
      sensor_from_cyl.linear() =
          Eigen::Quaterniond::FromTwoVectors(Vec3::UnitZ(), axis.normalized()).toRotationMatrix();
      sensor_from_cyl.translation() = position;
      const double radius = 0.05 + 0.25 * u01(rng);
      const double length = 0.1 + 0.7 * u01(rng);
      cyl.push_back(CylinderPose{sensor_from_cyl.inverse(), radius, length});
    }
    // Metres frame at the decoded resolution's rays (the sensor frame has 2x2 blocks of equal
    // depth when decimating, so the decoded pixel keeps the boundary depth).
    const int sw = 640, sh = 480;
    std::vector<float> metres(static_cast<std::size_t>(sw) * sh);
    std::vector<std::uint16_t> raw(metres.size());
    const double slope = 0.002 * (u01(rng) - 0.5);
    for (int r = 0; r < h; ++r) {
      for (int c = 0; c < w; ++c) {
        const Vec3 u(static_cast<double>(cam.column_ray_x()[c]), static_cast<double>(cam.row_ray_y()[r]),
                     1.0);
        double d = std::nan("");
        if (u01(rng) < 0.5) {
          const auto which = static_cast<std::size_t>(rng() % cyl.size());
          const auto kind = static_cast<int>(rng() % 5);
          d = boundary_depth(cyl[which], p, u, kind);
        }
        float f = 0.5F + 3.5F * static_cast<float>(u01(rng));
        if (std::isfinite(d) && d > 0.5 && d < 4.0) {
          f = static_cast<float>(d);
          const int ulps = static_cast<int>(rng() % 5) - 2;
          for (int i = 0; i < std::abs(ulps); ++i) f = std::nextafter(f, ulps > 0 ? 10.0F : 0.0F);
          ++boundary_pixels;
        }
        if (u01(rng) < 0.02) f = 0.0F;  // missing
        // Smooth Kinect surface: a tilted plane with a step every 37 columns, holes.
        const double smooth = 1.2 + slope * c + 0.001 * r + ((c / 37) % 3 == 0 ? 0.4 : 0.0);
        const std::uint16_t v = u01(rng) < 0.03 ? kKinectNoReading : kinect_raw_from_depth_m(smooth);
        const int f2 = decimate ? 2 : 1;
        for (int dr = 0; dr < f2; ++dr) {
          for (int dc = 0; dc < f2; ++dc) {
            const auto i = static_cast<std::size_t>(r * f2 + dr) * sw + static_cast<std::size_t>(c * f2 + dc);
            metres[i] = f;
            raw[i] = v;
          }
        }
      }
    }
    Classifier ref(cam, sw, sh, decimate, DepthFormat::kKinect11, DepthGate{0.5F, 4.0F}, ncyl);
    Classifier simd(cam, sw, sh, decimate, DepthFormat::kKinect11, DepthGate{0.5F, 4.0F}, ncyl);
    for (const Classification sem : {Classification::kUnion, Classification::kPaper}) {
      p.semantics = sem;
      for (const bool kinect : {false, true}) {
        ProximitySummary a, b;
        const auto run = [&](Classifier& cl, ClassifyImpl impl, ProximitySummary& s) {
          return kinect ? cl.classify(raw, Iso3::Identity(), cyl, table, p, s, impl)
                        : cl.classify_m(metres, Iso3::Identity(), cyl, table, p, s, impl);
        };
        ASSERT_EQ(run(ref, ClassifyImpl::kScalar, a), ClassifyStatus::kOk);
        claimed += a.manipulator_points + a.obstacle_points;
        for (const std::string& t : targets) {
          ASSERT_TRUE(simd.set_simd_target(t));
          ASSERT_EQ(run(simd, ClassifyImpl::kSimd, b), ClassifyStatus::kOk);
          expect_same(ref, a, simd, b,
                      t + " trial " + std::to_string(trial) + (kinect ? " kinect" : " metres") +
                          (sem == Classification::kPaper ? " paper" : " union"));
        }
      }
    }
  }
  EXPECT_GT(boundary_pixels, 100000);  // the boundaries were hit often
  EXPECT_GT(claimed, 100000);          // and many pixels were manipulator or obstacle
}

/// A random cylinder pose for SummaryOnlyCulledPassEqualsScalarOnRandomScenes: `where` 0 in
/// front of the sensor, 1 partly behind it (origin near or behind the image plane), 2 at an
/// image border (origin on the ray of a border pixel, so the volume is partly outside the view).
Iso3 random_cylinder_from_sensor(std::mt19937& rng, const Camera& cam, int where) {
  std::uniform_real_distribution<double> u01(0.0, 1.0);
  // One draw per statement (argument evaluation order differs between GCC and clang).
  Vec3 axis, position;
  for (int i = 0; i < 3; ++i) axis[i] = u01(rng) - 0.5;
  if (where == 0) {
    position.x() = 2.0 * u01(rng) - 1.0;
    position.y() = 1.4 * u01(rng) - 0.7;
    position.z() = 0.4 + 2.8 * u01(rng);
  } else if (where == 1) {
    position.x() = 1.6 * u01(rng) - 0.8;
    position.y() = 1.2 * u01(rng) - 0.6;
    position.z() = 0.7 * u01(rng) - 0.4;
  } else {
    const int side = static_cast<int>(rng() % 4);
    const int r = side == 0 ? 0 : side == 1 ? cam.height() - 1 : static_cast<int>(rng() % cam.height());
    const int c = side == 2 ? 0 : side == 3 ? cam.width() - 1 : static_cast<int>(rng() % cam.width());
    const double d = 0.6 + 2.6 * u01(rng);
    position =
        d * Vec3(static_cast<double>(cam.column_ray_x()[c]), static_cast<double>(cam.row_ray_y()[r]), 1.0);
  }
  if (axis.norm() < 1e-3) axis = Vec3::UnitX();
  Iso3 sensor_from_cyl = Iso3::Identity();
  sensor_from_cyl.linear() =
      Eigen::Quaterniond::FromTwoVectors(Vec3::UnitZ(), axis.normalized()).toRotationMatrix();
  sensor_from_cyl.translation() = position;
  return sensor_from_cyl.inverse();
}

TEST(AllTargets, SummaryOnlyCulledPassEqualsScalarOnRandomScenes) {
  // Property test of the summary-only SIMD pass (the daemon's every frame), which decodes only
  // the columns that can meet a sensing volume and counts the invalid pixels elsewhere from the
  // raw samples, against the scalar reference (every pixel decoded and evaluated). Seeded random
  // scenes: 1-4 cylinders in front of the sensor, partly behind it, or at an image border;
  // random radius, length, Kshp and SR (also SR < r). Pixels: 40% exactly on (or one raw step
  // either side of) a volume or sensing-volume boundary of some cylinder, 15% raw values at the
  // edges of the valid raw range (gate and table ends, no-reading codes, values past the 11-bit
  // table), the rest random depths and holes. Kinect and millimetre frames, 640x480, decimated
  // 320x240 and an odd 250x37 (vector row tails), both semantics. Counts, minima and their
  // points exactly, sums within 1e-5; the stored SIMD pass's labels bit for bit.
  std::mt19937 rng(424242);
  std::uniform_real_distribution<double> u01(0.0, 1.0);
  const std::vector<std::string> targets = simd_targets();
  struct Size {
    int w, h;
    bool decimate;
  };
  const Size sizes[] = {{640, 480, false}, {640, 480, true}, {250, 37, false}};
  long claimed = 0, invalid = 0, runs = 0, behind_or_border = 0, hidden = 0;
  for (int trial = 0; trial < 12; ++trial) {
    const Size sz = sizes[trial % 3];
    const DepthFormat fmt = (trial / 3) % 2 == 0 ? DepthFormat::kKinect11 : DepthFormat::kMillimetre;
    const Camera cam(CameraConfig{}, sz.w, sz.h, sz.decimate);
    const int w = cam.width(), h = cam.height();
    const int ncyl = 1 + static_cast<int>(rng() % 4);
    ClassifyParams p;
    p.kshp = 1.0 + 0.6 * u01(rng);
    p.sensing_range_m = 0.05 + 0.65 * u01(rng);
    p.min_obstacle_points = 0;
    p.occlusion_depth_m = 0.05 + 0.55 * u01(rng);  // used by the conservative runs
    std::vector<CylinderPose> cyl;
    for (int k = 0; k < ncyl; ++k) {
      const int where = static_cast<int>(rng() % 3);
      behind_or_border += where != 0;
      const Iso3 pose = random_cylinder_from_sensor(rng, cam, where);
      const double radius = 0.03 + 0.3 * u01(rng);
      const double length = 0.05 + 0.95 * u01(rng);
      cyl.push_back(CylinderPose{pose, radius, length});
    }
    ForceTable table;
    table.build(SigmoidForceLaw{1.0, p.sensing_range_m, 6.0}, p.sensing_range_m);
    const bool kinect = fmt == DepthFormat::kKinect11;
    const auto encode = [&](double d) {
      return kinect ? static_cast<int>(kinect_raw_from_depth_m(d))
                    : static_cast<int>(std::lround(d * 1000.0));
    };
    // Raw values at the edges of the valid range (gate 0.5-4 m) and special codes.
    const int g_lo = encode(0.5), g_hi = encode(4.0);
    const int edges[] = {0,        1,        g_lo - 2, g_lo - 1, g_lo,
                         g_lo + 1, g_hi - 1, g_hi,     g_hi + 1, g_hi + 2,
                         2046,     2047,     2048,     4095,     kinect ? 1100 : 6000,
                         32768,    65534,    65535};
    const int sw = sz.decimate ? 2 * w : w, sh = sz.decimate ? 2 * h : h;  // sensor resolution
    std::vector<std::uint16_t> raw(static_cast<std::size_t>(sw) * static_cast<std::size_t>(sh), 0);
    const int f2 = sz.decimate ? 2 : 1;
    for (int r = 0; r < h; ++r) {
      for (int c = 0; c < w; ++c) {
        const Vec3 u(static_cast<double>(cam.column_ray_x()[c]), static_cast<double>(cam.row_ray_y()[r]),
                     1.0);
        for (int dr = 0; dr < f2; ++dr) {
          for (int dc = 0; dc < f2; ++dc) {
            const double x = u01(rng);
            int v = 0;
            if (x < 0.4) {
              const auto which = static_cast<std::size_t>(rng() % cyl.size());
              double d = boundary_depth(cyl[which], p, u, static_cast<int>(rng() % 5));
              // A quarter of them occlusion_depth_m nearer: their hidden segments end there.
              if (rng() % 4 == 0) d -= p.occlusion_depth_m;
              v = std::isfinite(d) && d > 0.3 && d < 5.0 ? encode(d) + static_cast<int>(rng() % 3) - 1
                                                         : encode(0.5 + 3.5 * u01(rng));
            } else if (x < 0.55) {
              v = edges[rng() % (sizeof(edges) / sizeof(edges[0]))];
            } else if (x < 0.6) {
              v = kinect ? kKinectNoReading : 0;
            } else {
              v = encode(0.4 + 3.8 * u01(rng));
            }
            v = std::clamp(v, 0, 65535);
            raw[static_cast<std::size_t>(r * f2 + dr) * static_cast<std::size_t>(sw) +
                static_cast<std::size_t>(c * f2 + dc)] = static_cast<std::uint16_t>(v);
          }
        }
      }
    }
    Classifier ref(cam, sw, sh, sz.decimate, fmt, DepthGate{0.5F, 4.0F}, ncyl);
    Classifier simd(cam, sw, sh, sz.decimate, fmt, DepthGate{0.5F, 4.0F}, ncyl);
    for (const int mode : {0, 1, 2}) {  // union, union + conservative occlusion, paper
      const Classification sem = mode == 2 ? Classification::kPaper : Classification::kUnion;
      p.semantics = sem;
      p.occlusion = mode == 1 ? Occlusion::kConservative : Occlusion::kIgnore;
      ProximitySummary a;
      ASSERT_EQ(ref.classify(raw, Iso3::Identity(), cyl, table, p, a, ClassifyImpl::kScalar),
                ClassifyStatus::kOk);
      claimed += a.manipulator_points + a.obstacle_points;
      for (int k = 0; k < ncyl; ++k) hidden += a.cylinders[static_cast<std::size_t>(k)].hidden_points;
      invalid += a.invalid_points;
      for (const std::string& t : targets) {
        ASSERT_TRUE(simd.set_simd_target(t));
        const std::string what = t + " trial " + std::to_string(trial) + " " + std::to_string(w) + "x" +
                                 std::to_string(h) + (kinect ? " kinect11" : " mm") +
                                 (mode == 2   ? " paper"
                                  : mode == 1 ? " union conservative"
                                              : " union") +
                                 " " + std::to_string(ncyl) + " cylinders";
        ProximitySummary b, s;
        ASSERT_EQ(simd.classify(raw, Iso3::Identity(), cyl, table, p, s, ClassifyImpl::kSimd,
                                PixelOutputs::kSummaryOnly),
                  ClassifyStatus::kOk);
        expect_same_summary(a, s, what + " summary-only", 1e-5);
        ASSERT_EQ(simd.classify(raw, Iso3::Identity(), cyl, table, p, b, ClassifyImpl::kSimd),
                  ClassifyStatus::kOk);
        expect_same(ref, a, simd, b, what + " stored");
        expect_same_summary(b, s, what + " stored vs summary-only", 0.0);
        ++runs;
      }
    }
  }
  EXPECT_EQ(runs, 36 * static_cast<long>(targets.size()));
  EXPECT_GT(hidden, 10000);        // many hidden candidates (conservative runs)
  EXPECT_GT(behind_or_border, 6);  // cylinders behind the sensor or at a border were drawn
  EXPECT_GT(claimed, 50000);       // many manipulator/obstacle pixels
  EXPECT_GT(invalid, 50000);       // and many invalid ones (counted from the raw samples)
}

TEST(Classify, ClassifyAllocatesNothing) {
  std::mt19937 rng(3);
  const Camera cam(CameraConfig{}, 640, 480, true);
  Classifier cl(cam, 640, 480, true, DepthFormat::kKinect11, DepthGate{0.5F, 4.0F}, 2);
  std::vector<std::uint16_t> frame(640 * 480);
  std::vector<float> frame_m(640 * 480, 1.5F);
  std::uniform_int_distribution<int> raw(450, 1060);
  for (auto& v : frame) v = static_cast<std::uint16_t>(raw(rng));
  ForceTable table;
  table.build(SigmoidForceLaw{}, 0.45);
  const auto arm = random_arm(rng);
  ProximitySummary s;
  long allocations = 0;
  {
    test::AllocationScope scope;
    for (const ClassifyImpl impl : {ClassifyImpl::kScalar, ClassifyImpl::kSimd}) {
      for (const Classification sem : {Classification::kUnion, Classification::kPaper}) {
        ClassifyParams p;
        p.semantics = sem;
        (void)cl.classify(frame, Iso3::Identity(), arm, table, p, s, impl);
        (void)cl.classify_m(frame_m, Iso3::Identity(), arm, table, p, s, impl);
      }
    }
    allocations = scope.count();
  }
  if (!test::kAllocCounterAvailable) GTEST_SKIP() << "allocation counting is off under sanitizers";
  EXPECT_EQ(allocations, 0);
  EXPECT_GT(s.valid_points, 0);
}

void real_frame_check(const std::filesystem::path& file) {
  const DepthImage img = read_depth_file(file);
  ForceTable table;
  table.build(SigmoidForceLaw{1.0, 0.45, 6.0}, 0.45);
  std::mt19937 rng(11);
  // Sensor tilted down 0.3 rad, 1 m above the base; the arm jittered in front of it.
  Pose pose;
  pose.xyz = Vec3(0.0, 0.0, 1.0);
  pose.rpy = Vec3(-0.3, 0.0, 0.0);
  for (const bool decimate : {true, false}) {
    const Camera cam(CameraConfig{}, img.width, img.height, decimate);
    Classifier ref(cam, img.width, img.height, decimate, img.format, DepthGate{0.5F, 4.0F}, 2);
    Classifier simd(cam, img.width, img.height, decimate, img.format, DepthGate{0.5F, 4.0F}, 2);
    const auto arm = random_arm(rng);
    for (const Classification sem : {Classification::kUnion, Classification::kPaper}) {
      ClassifyParams p;
      p.semantics = sem;
      ProximitySummary a, b;
      ASSERT_EQ(ref.classify(img.samples, pose.isometry(), arm, table, p, a, ClassifyImpl::kScalar),
                ClassifyStatus::kOk);
      ASSERT_EQ(simd.classify(img.samples, pose.isometry(), arm, table, p, b, ClassifyImpl::kSimd),
                ClassifyStatus::kOk);
      EXPECT_GT(a.valid_points, 0);
      expect_same(ref, a, simd, b, file.filename().string() + (decimate ? " 320" : " 640"));
      // The daemon's summary-only pass (raw-sample culling) on the same real frame.
      ProximitySummary s;
      ASSERT_EQ(simd.classify(img.samples, pose.isometry(), arm, table, p, s, ClassifyImpl::kSimd,
                              PixelOutputs::kSummaryOnly),
                ClassifyStatus::kOk);
      expect_same_summary(a, s, file.filename().string() + (decimate ? " 320" : " 640") + " summary-only",
                          1e-5);
    }
  }
}

TEST(RealData, SimdEqualsScalarOnNyuFrame) {
  PROXGUARD_REQUIRE_DATA(file, "frames/nyu/NYU_depth.pgm");
  real_frame_check(file);
}

TEST(RealData, SimdEqualsScalarOnOpenissTable) {
  const auto dir = test::data_file("kinect/openiss-table");
  if (dir.empty()) GTEST_SKIP() << "real data kinect/openiss-table not found under " << test::data_dir();
  int n = 0;
  for (const auto& e : std::filesystem::directory_iterator(dir)) {
    if (e.path().filename().string().rfind("d-", 0) == 0 && e.path().extension() == ".pgm" && n++ < 4) {
      real_frame_check(e.path());
    }
  }
  EXPECT_GT(n, 0);
}

}  // namespace
}  // namespace proxguard
