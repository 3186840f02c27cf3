// Synthetic depth renderer: hand-computed raw values and silhouettes, quantisation round trip,
// primitive hit distances, Kinect-like missing pixels, the robot's capsules where FK puts them,
// random capsules against sphere tracing, and the signed-distance helpers against brute force.
#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <limits>
#include <numbers>
#include <random>
#include <vector>

#include "proxguard/core/error.hpp"
#include "proxguard/model/robot.hpp"
#include "proxguard/sim/render.hpp"
#include "support/test_support.hpp"

namespace proxguard {
namespace {

constexpr int kW = 640;
constexpr int kH = 480;

// Independent decoding (OpenKinect tan fit), written here so the test does not trust the encoder.
double decode(std::uint16_t raw) { return 0.1236 * std::tan(raw / 2842.5 + 1.1863); }

CameraConfig paper_camera() {
  CameraConfig c;
  c.model = CameraModelKind::kPaper;
  c.fov_h_deg = 57.0;
  c.fov_v_deg = 43.0;
  return c;
}

std::size_t idx(int col, int row) {
  return static_cast<std::size_t>(row) * kW + static_cast<std::size_t>(col);
}

TEST(KinectEncoding, HandValuesAndRoundTrip) {
  // raw = round((atan(d / 0.1236) - 1.1863) * 2842.5), computed by hand (python, math module).
  EXPECT_EQ(kinect_raw_from_depth_m(0.5), 404);
  EXPECT_EQ(kinect_raw_from_depth_m(1.0), 743);
  EXPECT_EQ(kinect_raw_from_depth_m(2.0), 917);
  EXPECT_EQ(kinect_raw_from_depth_m(4.0), 1005);
  EXPECT_EQ(kinect_raw_from_depth_m(0.0), kKinectNoReading);
  EXPECT_EQ(kinect_raw_from_depth_m(0.2), kKinectNoReading);  // raw < 0
  EXPECT_EQ(kinect_raw_from_depth_m(std::nan("")), kKinectNoReading);
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> u(0.5, 6.0);
  for (int i = 0; i < 2000; ++i) {
    const double d = u(rng);
    const std::uint16_t raw = kinect_raw_from_depth_m(d);
    // Half a quantisation step: 0.5 * d(depth)/d(raw).
    const double step = decode(static_cast<std::uint16_t>(raw + 1)) - decode(raw);
    EXPECT_LE(std::abs(decode(raw) - d), 0.5 * step * 1.0001 + 1e-12) << d;
  }
}

TEST(Renderer, TableEncoderEqualsExactEncoder) {
  const DepthRenderer r(paper_camera(), 4, 4);
  std::mt19937_64 rng(17);
  std::uniform_real_distribution<double> u(0.2, 14.0);
  for (int i = 0; i < 200000; ++i) {
    const double z = u(rng);
    ASSERT_EQ(r.encode_depth(z), kinect_raw_from_depth_m(z)) << z;
  }
  // Exactly at and next to quantisation boundaries.
  for (int raw = 1; raw < 1080; raw += 7) {
    const double zb = 0.1236 * std::tan((raw - 0.5) / 2842.5 + 1.1863);
    for (const double z : {std::nextafter(zb, 0.0), zb, std::nextafter(zb, 100.0)})
      ASSERT_EQ(r.encode_depth(z), kinect_raw_from_depth_m(z)) << z;
  }
  EXPECT_EQ(r.encode_depth(0.1), kKinectNoReading);
  EXPECT_EQ(r.encode_depth(std::nan("")), kKinectNoReading);
}

TEST(Renderer, SphereOnAxisHandComputed) {
  RenderOptions no_grazing;
  no_grazing.grazing_max_deg = 90.0;  // keep the silhouette's grazing rim for the count
  DepthRenderer r(paper_camera(), kW, kH, no_grazing);
  Scene s;
  // Sensor at the origin looking along base +z (identity pose); sphere r = 0.1 m at z = 1 m.
  s.add(Sphere{Vec3(0, 0, 1.0), 0.1});
  std::vector<std::uint16_t> raw(kW * kH);
  r.render(s, Iso3::Identity(), raw.data());
  // Pixel (319, 239) looks along (-0.5 tan(28.5deg)/320, -0.5 tan(21.5deg)/240, 1): the front
  // of the sphere at z = 0.9000056 m, raw (atan(z/0.1236) - 1.1863) * 2842.5 = 704.99 -> 705.
  EXPECT_EQ(raw[idx(319, 239)], 705);
  // Silhouette: the on-axis sphere projects to a circle of radius r / sqrt(D^2 - r^2) = 0.100504
  // in normalised coordinates = 59.23 px horizontally (320 / tan 28.5deg per unit) and 61.23 px
  // vertically (240 / tan 21.5deg): pixel centres at +-0.5 .. +-58.5 -> 118 columns in row 239,
  // +-0.5 .. +-60.5 -> 122 rows in column 319.
  int cols = 0, rows = 0;
  for (int c = 0; c < kW; ++c) cols += raw[idx(c, 239)] != kKinectNoReading;
  for (int rr = 0; rr < kH; ++rr) rows += raw[idx(319, rr)] != kKinectNoReading;
  EXPECT_EQ(cols, 118);
  EXPECT_EQ(rows, 122);
  // Nothing else in the image.
  EXPECT_EQ(raw[idx(0, 0)], kKinectNoReading);
  // With the default 80 deg grazing limit the rim (where rays meet the sphere at > 80 deg) is lost.
  DepthRenderer g(paper_camera(), kW, kH);
  g.render(s, Iso3::Identity(), raw.data());
  int cols80 = 0;
  for (int c = 0; c < kW; ++c) cols80 += raw[idx(c, 239)] != kKinectNoReading;
  EXPECT_LT(cols80, 118);
  EXPECT_GT(cols80, 110);
  EXPECT_EQ(raw[idx(319, 239)], 705);
}

TEST(Renderer, PlanesAndBoxesHitDistances) {
  DepthRenderer r(paper_camera(), kW, kH);
  std::vector<float> depth(kW * kH);
  // A wall facing the sensor at z = 2.5: every pixel's z depth is 2.5.
  Scene s;
  s.add(Plane{Vec3(0, 0, 1), 2.5});
  r.render_depth(s, Iso3::Identity(), depth.data());
  for (int i = 0; i < kW * kH; i += 997) EXPECT_NEAR(depth[static_cast<std::size_t>(i)], 2.5, 1e-6);
  // A box in front of the wall: front face at z = 1.5 (centre 1.7, half depth 0.2), 0.4 m wide.
  Box b;
  b.pose.translation() = Vec3(0, 0, 1.7);
  b.half_extents_m = Vec3(0.2, 0.2, 0.2);
  s.add(b);
  r.render_depth(s, Iso3::Identity(), depth.data());
  EXPECT_NEAR(depth[idx(320, 240)], 1.5, 1e-6);
  // Box edge: x = +-0.2 at z = 1.5 -> tx = 0.1333 -> col = 319.5 + 0.1333 * 320 / tan(28.5deg) = 398.1.
  EXPECT_NEAR(depth[idx(398, 240)], 1.5, 1e-6);
  EXPECT_NEAR(depth[idx(399, 240)], 2.5, 1e-6);
  // Rotated box (45 deg about the view axis y... about base y): the nearest edge at z = 1.7 - 0.2*sqrt(2).
  Box rb;
  rb.pose = Iso3(Eigen::AngleAxisd(std::numbers::pi / 4, Vec3::UnitY()));
  rb.pose.translation() = Vec3(0, 0, 1.7);
  rb.half_extents_m = Vec3(0.2, 0.2, 0.2);
  Scene s2;
  s2.add(rb);
  r.render_depth(s2, Iso3::Identity(), depth.data());
  // Pixel column 319/320 straddle the edge x = 0; the ray at col 320 has x/z = 0.000848.
  const double tx = 0.5 * std::tan(28.5 * std::numbers::pi / 180.0) / 320.0;
  // Face x' = ... the surface near the edge: z = 1.7 - 0.2 sqrt2 + |x| => z = z0 / (1 - tx).
  const double z0 = 1.7 - 0.2 * std::sqrt(2.0);
  EXPECT_NEAR(depth[idx(320, 240)], z0 / (1.0 - tx), 1e-6);
  // Oblique ground plane seen from a tilted sensor: z depth of the hit along each ray.
  Scene g;
  g.add(Plane{Vec3(0, 0, 1), 0.0});  // floor z = 0
  // Sensor 1 m above the floor looking straight down: optical z = -base z.
  Iso3 down = Iso3::Identity();
  down.linear() = Eigen::AngleAxisd(std::numbers::pi, Vec3::UnitX()).toRotationMatrix();
  down.translation() = Vec3(0, 0, 1.0);
  r.render_depth(g, down, depth.data());
  EXPECT_NEAR(depth[idx(0, 0)], 1.0, 1e-6);
  EXPECT_NEAR(depth[idx(639, 479)], 1.0, 1e-6);
}

TEST(Renderer, CylinderAndCapsuleHits) {
  DepthRenderer r(paper_camera(), kW, kH);
  std::vector<float> depth(kW * kH);
  // Vertical (base y) cylinder of radius 0.1 with its axis at z = 2: front surface at z = 1.9
  // on the ray through its axis (column 319/320 hit almost exactly 1.9).
  Cylinder cy;
  cy.pose = Iso3(Eigen::AngleAxisd(-std::numbers::pi / 2, Vec3::UnitX()));  // z -> +y... axis along base y
  cy.pose.translation() = Vec3(0, -0.5, 2.0);
  cy.radius_m = 0.1;
  cy.length_m = 1.0;
  Scene s;
  s.add(cy);
  r.render_depth(s, Iso3::Identity(), depth.data());
  // Exact: x = tx z on (x^2 + (z - 2)^2 = 0.01) -> (1 + tx^2) z^2 - 4 z + 3.99 = 0.
  const double tx = 0.5 * std::tan(28.5 * std::numbers::pi / 180.0) / 320.0;
  const double a = 1.0 + tx * tx;
  EXPECT_NEAR(depth[idx(320, 240)], (4.0 - std::sqrt(16.0 - 4.0 * a * 3.99)) / (2.0 * a), 1e-6);
  // Capsule seen end-on: segment along z from 1.0 to 1.5, radius 0.05: the front cap at 0.95.
  Scene s2;
  s2.add(Capsule{Vec3(0, 0, 1.0), Vec3(0, 0, 1.5), 0.05});
  r.render_depth(s2, Iso3::Identity(), depth.data());
  // Ray (tx, ty, 1) t against the cap sphere at (0, 0, 1): (1 + tx^2 + ty^2) t^2 - 2 t + 1 - 0.05^2 = 0
  // -> t = 0.9500126 (the ray passes ~1.1 mm off the axis).
  const double a2 = 1.0 + tx * tx + std::pow(0.5 * std::tan(21.5 * std::numbers::pi / 180.0) / 240.0, 2);
  EXPECT_NEAR(depth[idx(320, 240)], (2.0 - std::sqrt(4.0 - 4.0 * a2 * (1.0 - 0.0025))) / (2.0 * a2), 1e-6);
  // Capsule seen from the side: segment along x at z = 1, radius 0.05: front surface at 0.95.
  Scene s3;
  s3.add(Capsule{Vec3(-0.3, 0, 1.0), Vec3(0.3, 0, 1.0), 0.05});
  r.render_depth(s3, Iso3::Identity(), depth.data());
  EXPECT_NEAR(depth[idx(330, 240)], 0.95, 1e-5);
  // Beyond the end cap (x = 0.35 / 0.95 ... at z ~ 1): nothing.
  EXPECT_TRUE(std::isnan(depth[idx(319 + 230, 240)]));
}

// Property: random capsules (some of zero length, some seen end-on, two per scene so the
// z-buffer decides) rendered against an independent reference: sphere tracing of the capsules'
// signed distance along each pixel's ray (the paper model's ray, as in the hand case above:
// x/z = (c - (W - 1) / 2) tan(fov_h / 2) / (W / 2)). Rays whose line passes within 1e-4 m of a
// capsule's surface (silhouettes) are not compared; every other pixel must agree: a hit at the
// first surface to 1e-7 m, or no reading.
TEST(Renderer, CapsulesAgainstSphereTracing) {
  constexpr int w = 160, h = 120;
  DepthRenderer r(paper_camera(), w, h);
  std::vector<float> depth(static_cast<std::size_t>(w * h));
  const double kx = std::tan(28.5 * std::numbers::pi / 180.0) / (w / 2.0);
  const double ky = std::tan(21.5 * std::numbers::pi / 180.0) / (h / 2.0);
  std::mt19937_64 rng(29);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  int hits = 0, misses = 0, skipped = 0;
  for (int scene_index = 0; scene_index < 40; ++scene_index) {
    std::array<Capsule, 2> caps;
    Scene s;
    for (auto& c : caps) {
      c.a = Vec3(0.6 * u(rng), 0.4 * u(rng), 1.6 + 0.8 * u(rng));
      const double len = scene_index % 5 == 0 ? 0.0 : 0.3 + 0.3 * u(rng);
      // Every fourth scene's capsules point roughly at the sensor (seen end-on).
      const Vec3 dir = scene_index % 4 == 1 ? Vec3(0.1 * u(rng), 0.1 * u(rng), 1.0).normalized()
                                            : Vec3(u(rng), u(rng), u(rng)).normalized();
      c.b = c.a + len * dir;
      c.radius_m = 0.11 + 0.09 * u(rng);
      s.add(c);
    }
    r.render_depth(s, Iso3::Identity(), depth.data());
    for (int row = 0; row < h; ++row) {
      for (int col = 0; col < w; ++col) {
        const Vec3 d((col - (w - 1) / 2.0) * kx, (row - (h - 1) / 2.0) * ky, 1.0);
        bool near_silhouette = false;
        for (const auto& c : caps) {
          const double line = segment_segment_distance(Vec3::Zero(), 20.0 * d, c.a, c.b);
          near_silhouette = near_silhouette || std::abs(line - c.radius_m) < 1e-4;
        }
        if (near_silhouette) {
          ++skipped;
          continue;
        }
        // Sphere tracing from the sensor: the step is the distance to the nearest surface (t is
        // the z depth, so a step of t moves |d| t along the ray).
        const double step = 1.0 / d.norm();
        double t = 0.0;
        bool hit = false;
        for (int it = 0; it < 100000 && t < 10.0; ++it) {
          double sdf = std::numeric_limits<double>::infinity();
          for (const auto& c : caps)
            sdf = std::min(sdf, point_segment_distance(t * d, c.a, c.b) - c.radius_m);
          if (sdf < 1e-11) {
            hit = true;
            break;
          }
          t += sdf * step;
        }
        const float z = depth[static_cast<std::size_t>(row * w + col)];
        if (hit) {
          ++hits;
          ASSERT_NEAR(z, t, 1e-7 + 2e-7 * t) << "scene " << scene_index << " pixel " << col << "," << row;
        } else {
          ++misses;
          ASSERT_TRUE(std::isnan(z)) << "scene " << scene_index << " pixel " << col << "," << row << ": "
                                     << z;
        }
      }
    }
  }
  // The draws exercise both outcomes (and only silhouettes are skipped).
  EXPECT_GT(hits, 10000);
  EXPECT_GT(misses, 100000);
  EXPECT_LT(skipped, (hits + misses) / 50);
}

TEST(Renderer, MissingPixels) {
  std::vector<std::uint16_t> raw(kW * kH);
  Scene s;
  s.add(Plane{Vec3(0, 0, 1), 9.0});  // beyond max_range 8 m
  DepthRenderer r(paper_camera(), kW, kH);
  r.render(s, Iso3::Identity(), raw.data());
  for (int i = 0; i < kW * kH; i += 101) EXPECT_EQ(raw[static_cast<std::size_t>(i)], kKinectNoReading);
  // Too near.
  Scene n;
  n.add(Plane{Vec3(0, 0, 1), 0.3});
  r.render(n, Iso3::Identity(), raw.data());
  EXPECT_EQ(raw[idx(320, 240)], kKinectNoReading);
  // Grazing: a floor 0.3 m below a sensor looking horizontally. The angle between ray and floor
  // normal is > 80 deg near the horizon (rows just below the centre) -> no reading; the bottom
  // rows see the floor at ~ 70 deg -> readings.
  Scene g;
  g.add(Plane{Vec3(0, 1, 0), 0.3});  // optical y points down; floor at y = 0.3
  r.render(g, Iso3::Identity(), raw.data());
  // Row 479: ty = 239.5 * tan(21.5deg)/240 = 0.393 -> angle from normal atan(1/0.393) = 68.5 deg, z =
  // 0.3/0.393.
  EXPECT_NE(raw[idx(320, 479)], kKinectNoReading);
  EXPECT_EQ(raw[idx(320, 479)],
            kinect_raw_from_depth_m(0.3 / (239.5 * std::tan(21.5 * std::numbers::pi / 180.0) / 240.0)));
  // Row 300: ty = 60.5/240 tan(21.5deg) = 0.0993 -> 84.3 deg: no reading (and z = 3.02 m, in range).
  EXPECT_EQ(raw[idx(320, 300)], kKinectNoReading);
  // Random dropouts: about the requested fraction of a wall, reproducible from the seed.
  RenderOptions o;
  o.dropout_probability = 0.2;
  o.seed = 42;
  DepthRenderer rd(paper_camera(), kW, kH, o);
  Scene w;
  w.add(Plane{Vec3(0, 0, 1), 2.0});
  rd.render(w, Iso3::Identity(), raw.data());
  int missing = 0;
  for (auto v : raw) missing += v == kKinectNoReading;
  EXPECT_NEAR(missing / double(kW * kH), 0.2, 0.005);
  std::vector<std::uint16_t> raw2(kW * kH);
  DepthRenderer rd2(paper_camera(), kW, kH, o);
  rd2.render(w, Iso3::Identity(), raw2.data());
  EXPECT_EQ(raw, raw2);
}

TEST(Renderer, DecodesThroughThePerceptionDecoder) {
  // A rendered frame goes through the same decoding as a real one (depth.hpp): decoded depth
  // equals the exact z depth within half a quantisation step; no-reading pixels decode invalid.
  const RobotModel m = load_robot(test::source_dir() / "config/robots/ss-arm-1.yaml");
  LinkFrames f;
  forward_kinematics(m, m.home, f);
  Scene s;
  ASSERT_TRUE(add_robot(s, m, f));
  s.add(Plane{Vec3::UnitZ(), 0.0});
  s.add(Sphere{Vec3(0.5, 0.4, 0.7), 0.12});
  const Iso3 pose = iso_from_xyz_rpy(Vec3(1.6, 0.0, 0.9), Vec3(-1.7862, 0.0, 1.5708));
  DepthRenderer r(paper_camera(), kW, kH);
  std::vector<std::uint16_t> raw(kW * kH);
  std::vector<float> exact(kW * kH), decoded(kW * kH);
  r.render(s, pose, raw.data());
  r.render_depth(s, pose, exact.data());
  const DepthGate gate{0.5F, 4.0F};
  const KinectDepthLut lut(gate);
  decode_depth(raw.data(), kW, kH, DepthFormat::kKinect11, lut, gate, false, decoded.data());
  int valid = 0;
  for (std::size_t i = 0; i < raw.size(); ++i) {
    if (raw[i] == kKinectNoReading) {
      EXPECT_EQ(decoded[i], kInvalidDepth);
      continue;
    }
    if (!(exact[i] > 0.55F && exact[i] < 3.9F)) continue;
    ++valid;
    const double step = kinect_raw_to_m(static_cast<std::uint16_t>(raw[i] + 1)) - kinect_raw_to_m(raw[i]);
    ASSERT_LE(std::abs(double(decoded[i]) - double(exact[i])), 0.5 * step + 1e-5) << i;
  }
  EXPECT_GT(valid, kW * kH / 2);
}

TEST(Renderer, NoiseStatistics) {
  RenderOptions o;
  o.noise_sigma_m = 0.01;
  o.seed = 7;
  DepthRenderer r(paper_camera(), kW, kH, o);
  Scene w;
  w.add(Plane{Vec3(0, 0, 1), 1.0});
  std::vector<std::uint16_t> raw(kW * kH);
  r.render(w, Iso3::Identity(), raw.data());
  double sum = 0, sum2 = 0;
  for (auto v : raw) {
    const double d = decode(v) - 1.0;
    sum += d;
    sum2 += d * d;
  }
  const double n = kW * kH;
  // Quantisation step at 1 m is ~2.8 mm (variance step^2/12 adds ~0.8 mm^2 to 100 mm^2).
  EXPECT_NEAR(sum / n, 0.0, 5e-4);
  EXPECT_NEAR(std::sqrt(sum2 / n), 0.01, 6e-4);
}

TEST(Renderer, PinholeModel) {
  CameraConfig c;
  c.model = CameraModelKind::kPinhole;
  c.fx = c.fy = 525.0;
  c.cx = 319.5;
  c.cy = 239.5;
  DepthRenderer r(c, kW, kH);
  // A point at (x, y, z) projects to (fx x / z + cx, fy y / z + cy).
  const Eigen::Vector2d p = r.project(Vec3(0.2, -0.1, 2.0));
  EXPECT_NEAR(p.x(), 525.0 * 0.1 + 319.5, 1e-12);
  EXPECT_NEAR(p.y(), -525.0 * 0.05 + 239.5, 1e-12);
  EXPECT_NEAR(r.ray(100, 50).x(), (100 - 319.5) / 525.0, 1e-15);
  // Half resolution: intrinsics scale, the principal point stays at the image centre.
  DepthRenderer h(c, 320, 240);
  EXPECT_NEAR(h.ray(0, 0).x(), (0 - 159.5) / 262.5, 1e-15);
  EXPECT_THROW(DepthRenderer(c, 0, 10), ConfigError);
}

TEST(Renderer, RobotCapsulesWhereFkPutsThem) {
  const RobotModel m = load_robot(test::source_dir() / "config/robots/ss-arm-1.yaml");
  LinkFrames f;
  forward_kinematics(m, m.home, f);
  Scene s;
  ASSERT_TRUE(add_robot(s, m, f));
  ASSERT_EQ(s.num_capsules, m.num_capsules);
  // The sensor of the default config: 1.6 m in front, 0.9 m up, looking at the arm.
  const Iso3 pose = iso_from_xyz_rpy(Vec3(1.6, 0.0, 0.9), Vec3(-1.7862, 0.0, 1.5708));
  DepthRenderer r(paper_camera(), kW, kH);
  std::vector<float> depth(kW * kH);
  r.render_depth(s, pose, depth.data());
  int hits = 0;
  for (int row = 0; row < kH; ++row) {
    for (int col = 0; col < kW; ++col) {
      const float z = depth[idx(col, row)];
      if (std::isnan(z)) continue;
      ++hits;
      // Every hit point lies on the surface of the union of capsules.
      const Vec3 p = pose * (r.ray(col, row) * z);
      double sdf = 1e9;
      for (int k = 0; k < s.num_capsules; ++k) {
        const Capsule& c = s.capsules[static_cast<std::size_t>(k)];
        sdf = std::min(sdf, point_segment_distance(p, c.a, c.b) - c.radius_m);
      }
      ASSERT_NEAR(sdf, 0.0, 1e-5) << col << "," << row;
    }
  }
  EXPECT_GT(hits, 2000);
  // Each capsule's centre, projected, shows something at least as near as the capsule's front.
  const Iso3 inv = pose.inverse();
  for (int k = 0; k < s.num_capsules; ++k) {
    const Capsule& c = s.capsules[static_cast<std::size_t>(k)];
    const Vec3 mid = inv * (0.5 * (c.a + c.b));
    const Eigen::Vector2d px = r.project(mid);
    const int col = static_cast<int>(std::lround(px.x())), row = static_cast<int>(std::lround(px.y()));
    ASSERT_TRUE(col >= 0 && col < kW && row >= 0 && row < kH) << k;
    const float z = depth[idx(col, row)];
    ASSERT_FALSE(std::isnan(z)) << "capsule " << k;
    EXPECT_LE(z, mid.z() + 1e-6) << "capsule " << k;
  }
}

TEST(Distances, AgainstBruteForce) {
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  auto rv = [&] { return Vec3(u(rng), u(rng), u(rng)); };
  for (int trial = 0; trial < 200; ++trial) {
    const Capsule c{rv(), rv(), 0.05 + 0.1 * std::abs(u(rng))};
    Box b;
    b.pose = Iso3(Eigen::AngleAxisd(3.0 * u(rng), rv().normalized()));
    b.pose.translation() = rv();
    b.half_extents_m =
        Vec3(0.1 + 0.3 * std::abs(u(rng)), 0.1 + 0.3 * std::abs(u(rng)), 0.1 + 0.3 * std::abs(u(rng)));
    Cylinder cy;
    cy.pose = b.pose;
    cy.radius_m = 0.2;
    cy.length_m = 0.5;
    const Capsule d{rv(), rv(), 0.1};
    const Sphere sp{rv(), 0.2};
    // Brute force over 2001 samples of each segment.
    double bb = 1e9, bc = 1e9, bcap = 1e9, bs = 1e9;
    for (int i = 0; i <= 2000; ++i) {
      const Vec3 p = c.a + (i / 2000.0) * (c.b - c.a);
      bb = std::min(bb, point_signed_distance(p, b));
      bc = std::min(bc, point_signed_distance(p, cy));
      bs = std::min(bs, (p - sp.center_m).norm());
      for (int j = 0; j <= 200; ++j) bcap = std::min(bcap, (p - (d.a + (j / 200.0) * (d.b - d.a))).norm());
    }
    const double seg = (c.b - c.a).norm();
    EXPECT_NEAR(signed_distance(c, b), bb - c.radius_m, seg / 2000.0 + 1e-9);
    EXPECT_LE(signed_distance(c, b), bb - c.radius_m + 1e-12);
    EXPECT_NEAR(signed_distance(c, cy), bc - c.radius_m, seg / 2000.0 + 1e-9);
    EXPECT_NEAR(signed_distance(c, sp), bs - c.radius_m - sp.radius_m, seg / 2000.0 + 1e-9);
    EXPECT_NEAR(signed_distance(c, d), bcap - c.radius_m - d.radius_m,
                seg / 2000.0 + 2.0 * (d.b - d.a).norm() / 200.0);
    EXPECT_LE(signed_distance(c, d), bcap - c.radius_m - d.radius_m + 1e-12);
  }
  // Hand values: box of half size 0.5 at the origin; point (1, 0, 0) -> 0.5, centre -> -0.5.
  Box unit;
  unit.half_extents_m = Vec3::Constant(0.5);
  EXPECT_NEAR(point_signed_distance(Vec3(1, 0, 0), unit), 0.5, 1e-15);
  EXPECT_NEAR(point_signed_distance(Vec3(1, 1, 0), unit), std::sqrt(0.5), 1e-15);
  EXPECT_NEAR(point_signed_distance(Vec3::Zero(), unit), -0.5, 1e-15);
  // Parallel segments 1 apart.
  EXPECT_NEAR(segment_segment_distance(Vec3(0, 0, 0), Vec3(1, 0, 0), Vec3(0.5, 1, 0), Vec3(2, 1, 0)), 1.0,
              1e-15);
  // Plane: capsule endpoint 0.3 above the floor, radius 0.1 -> 0.2.
  EXPECT_NEAR(signed_distance(Capsule{Vec3(0, 0, 0.3), Vec3(0, 0, 1), 0.1}, Plane{Vec3::UnitZ(), 0.0}), 0.2,
              1e-15);
}

TEST(Distances, RobotClearance) {
  const RobotModel m = load_robot(test::source_dir() / "config/robots/ss-arm-1.yaml");
  LinkFrames f;
  forward_kinematics(m, m.home, f);
  // A sphere touching the glass from above: glass capsule centre line at the tool, radius 0.035.
  const Capsule glass = capsule_in_base(m, f, m.num_capsules - 1);
  const Vec3 top = glass.a.z() > glass.b.z() ? glass.a : glass.b;
  const Sphere s{top + Vec3(0, 0, 0.035 + 0.05 + 0.01), 0.05};
  int which = -1;
  EXPECT_NEAR(distance_to_robot(m, f, s, &which), 0.01, 1e-9);
  EXPECT_EQ(which, m.num_capsules - 1);
  Scene scene;
  scene.add(s);
  scene.add(Plane{Vec3::UnitZ(), -0.5});  // floor well below
  EXPECT_NEAR(distance_to_robot(m, f, scene, &which), 0.01, 1e-9);
}

}  // namespace
}  // namespace proxguard
