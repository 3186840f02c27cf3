// Synthetic depth renderer: ray casting of capsules, cylinders, spheres, oriented boxes and
// planes from the sensor pose (the camera models of Section 2.1), emitting Kinect v1 11-bit raw
// disparity, so a rendered frame goes through the same decoding as a real one. Also the signed
// distances between the robot's capsules and scene primitives (collisions and clearance in
// the simulator).
// Real-time safety: construction allocates the per-pixel buffers; render() and the distance
// functions are real-time safe (no allocation, no exceptions). A Scene has fixed capacity and
// holds primitives by value.
// Details: docs/robots-render-calibration.md, "Synthetic depth".
#pragma once

#include <algorithm>
#include <array>
#include <cstdint>
#include <vector>

#include "proxguard/config/config.hpp"
#include "proxguard/core/types.hpp"
#include "proxguard/model/robot.hpp"
#include "proxguard/perception/depth.hpp"  // kKinectNoReading, kinect_raw_to_m (the decoder)

namespace proxguard {

/// Encode a z depth as Kinect v1 11-bit raw disparity: the inverse of the OpenKinect tan fit
/// depth_m = 0.1236 * tan(raw / 2842.5 + 1.1863) (Stephane Magnenat's fit, OpenKinect wiki
/// "Imaging Information"), raw = round((atan(d / 0.1236) - 1.1863) * 2842.5). Depths whose raw
/// value falls outside 0..2046 (d < ~0.33 m) give kKinectNoReading. Inverse of
/// kinect_raw_to_m() (depth.hpp) up to quantisation. Real-time safe.
std::uint16_t kinect_raw_from_depth_m(double depth_m);

struct Sphere {
  Vec3 center_m = Vec3::Zero();
  double radius_m = 0.1;
};

/// Oriented box centred on the origin of `pose` (box frame in the base frame), half extents
/// along the box frame's axes.
struct Box {
  Iso3 pose = Iso3::Identity();
  Vec3 half_extents_m = Vec3::Constant(0.1);
};

/// Solid finite cylinder: axis = z of `pose`, from z = 0 to z = length_m, flat caps.
struct Cylinder {
  Iso3 pose = Iso3::Identity();
  double radius_m = 0.1;
  double length_m = 0.1;
};

/// Half space boundary {x : normal . x = offset_m}, normal of unit length (the solid side is
/// normal . x < offset_m). Rendered from both sides.
struct Plane {
  Vec3 normal = Vec3::UnitZ();
  double offset_m = 0.0;
};

inline constexpr int kMaxSceneCapsules = 48;
inline constexpr int kMaxSceneSpheres = 32;
inline constexpr int kMaxSceneBoxes = 32;
inline constexpr int kMaxSceneCylinders = 16;
inline constexpr int kMaxScenePlanes = 8;

/// A scene in the robot base frame with fixed capacity (never allocates). add_* return false
/// when the corresponding array is full. Real-time safe.
struct Scene {
  std::array<Capsule, kMaxSceneCapsules> capsules{};
  std::array<Sphere, kMaxSceneSpheres> spheres{};
  std::array<Box, kMaxSceneBoxes> boxes{};
  std::array<Cylinder, kMaxSceneCylinders> cylinders{};
  std::array<Plane, kMaxScenePlanes> planes{};
  int num_capsules = 0, num_spheres = 0, num_boxes = 0, num_cylinders = 0, num_planes = 0;

  void clear() { num_capsules = num_spheres = num_boxes = num_cylinders = num_planes = 0; }
  bool add(const Capsule& c);
  bool add(const Sphere& s);
  bool add(const Box& b);
  bool add(const Cylinder& c);
  bool add(const Plane& p);
};

/// Add the robot's true link capsules (model.capsules at `frames`). Returns false when the
/// scene ran out of capsule slots (the capsules that fitted are added). Real-time safe.
bool add_robot(Scene& scene, const RobotModel& model, const LinkFrames& frames);

/// Kinect-like imperfections. Defaults: exact quantised depth, no noise, no dropouts.
struct RenderOptions {
  double min_range_m = 0.4;          ///< nearer than this: no reading (Kinect v1 near limit)
  double max_range_m = 8.0;          ///< farther than this (or no hit): no reading
  double grazing_max_deg = 80.0;     ///< angle between the ray and the surface normal above which
                                     ///< the pattern is lost: no reading
  double noise_sigma_m = 0.0;        ///< Gaussian z noise (before quantisation)
  bool noise_quadratic = false;      ///< true: sigma = noise_sigma_m * (z / 1 m)^2 (Kinect-like)
  double dropout_probability = 0.0;  ///< independent random missing pixels
  std::uint64_t seed = 1;            ///< noise and dropouts are reproducible from this seed
};

/// Ray-casting depth renderer. The sensor frame is the camera optical frame (x right, y down,
/// z along the view). Pixel (col, row) looks along (tx(col), ty(row), 1) in the sensor frame:
///  - paper model (Section 2.1): tx = u / w * tan(phi_max), ty = v / h * tan(psi_max) with
///    u = col - (width - 1) / 2, v = row - (height - 1) / 2 (pixel centres, measured from the image
///    centre), w = width / 2, h = height / 2, phi_max = fov_h / 2, psi_max = fov_v / 2;
///  - pinhole: tx = (col - cx) / fx, ty = (row - cy) / fy, with fx, fy, cx, cy given at 640x480
///    and scaled to width x height.
/// The rendered value is the z depth (the Kinect's convention), not the ray length.
class DepthRenderer {
 public:
  /// Allocates the ray tables and the depth buffers. Throws ConfigError for a non-positive size
  /// or field of view. Not real-time safe.
  DepthRenderer(const CameraConfig& camera, int width, int height, const RenderOptions& options = {});

  /// Render raw 11-bit Kinect disparity (row-major, width*height values) with quantisation,
  /// noise and missing pixels per the options. Real-time safe.
  void render(const Scene& scene, const Iso3& sensor_pose_in_base, std::uint16_t* raw_out);

  /// Exact z depth in metres (row-major), NaN where nothing is hit within max_range_m; no
  /// noise, no quantisation, no grazing or range dropouts. Real-time safe.
  void render_depth(const Scene& scene, const Iso3& sensor_pose_in_base, float* depth_m_out);

  /// The renderer's table-driven encoder (exactly kinect_raw_from_depth_m, faster). Real-time safe.
  [[nodiscard]] std::uint16_t encode_depth(double z_m) const { return encode(z_m); }

  /// Ray direction (z = 1) of a pixel in the sensor frame. Real-time safe.
  [[nodiscard]] Vec3 ray(int col, int row) const {
    return Vec3(tx_[static_cast<std::size_t>(col)], ty_[static_cast<std::size_t>(row)], 1.0);
  }
  /// Project a point of the sensor frame (z > 0) to fractional pixel coordinates. Real-time safe.
  [[nodiscard]] Eigen::Vector2d project(const Vec3& p_sensor) const {
    return Eigen::Vector2d(ax_ * p_sensor.x() / p_sensor.z() + bx_, ay_ * p_sensor.y() / p_sensor.z() + by_);
  }

  /// Restart the noise/dropout sequence from `seed`. Allocates the noise table on first use
  /// only (construction does it); real-time safe afterwards.
  void reseed(std::uint64_t seed);
  [[nodiscard]] int width() const { return width_; }
  [[nodiscard]] int height() const { return height_; }
  [[nodiscard]] const RenderOptions& options() const { return options_; }
  void set_options(const RenderOptions& options) { options_ = options; }

 private:
  void cast(const Scene& scene, const Iso3& sensor_pose_in_base);

  int width_;
  int height_;
  RenderOptions options_;
  double ax_, bx_, ay_, by_;  // col = ax * tx + bx, row = ay * ty + by
  std::vector<double> tx_, ty_;
  std::vector<double> z_;   // nearest hit, z depth
  std::vector<float> cos_;  // |cos| between ray and surface normal at the hit
  std::uint64_t next_random();
  [[nodiscard]] std::uint16_t encode(double z) const;
  void build_encoder();
  static constexpr double kEncodeCellsPerMetre = 4000.0;  // 0.25 mm cells
  static constexpr double kEncodeTableMaxM = 12.0;        // beyond: the exact function
  std::vector<double> raw_boundary_m_;                    // 2048 quantisation boundaries
  std::vector<std::uint16_t> encode_start_;               // first raw of each cell
  static constexpr int kGaussBits = 16;
  std::vector<double> gauss_;  // 2^16 standard normal samples
  std::uint64_t state_ = 1;
  bool need_cos_ = true;
};

// ---------------------------------------------------------------------------------------------
// Signed distances (negative = penetration). All real-time safe.

/// The s in [0, 1] minimising a convex (or unimodal) f, by 64 golden-section steps (the
/// interval shrinks to 0.618^64 ~ 4e-14), with both ends checked. Real-time safe when f is.
template <typename F>
double argmin_convex_01(F&& f) {
  constexpr double kInvPhi = 0.6180339887498949;
  double lo = 0.0, hi = 1.0;
  double x1 = hi - kInvPhi * (hi - lo), x2 = lo + kInvPhi * (hi - lo);
  double f1 = f(x1), f2 = f(x2);
  for (int i = 0; i < 64; ++i) {
    if (f1 < f2) {
      hi = x2;
      x2 = x1;
      f2 = f1;
      x1 = hi - kInvPhi * (hi - lo);
      f1 = f(x1);
    } else {
      lo = x1;
      x1 = x2;
      f1 = f2;
      x2 = lo + kInvPhi * (hi - lo);
      f2 = f(x2);
    }
  }
  double best = f1 < f2 ? x1 : x2, fbest = std::min(f1, f2);
  if (const double f0 = f(0.0); f0 < fbest) best = 0.0, fbest = f0;
  if (f(1.0) < fbest) best = 1.0;
  return best;
}

/// Distance between segments [p0, p1] and [q0, q1].
double segment_segment_distance(const Vec3& p0, const Vec3& p1, const Vec3& q0, const Vec3& q1);
/// Distance from a point to the segment [a, b].
double point_segment_distance(const Vec3& p, const Vec3& a, const Vec3& b);

double signed_distance(const Capsule& capsule, const Sphere& sphere);
double signed_distance(const Capsule& a, const Capsule& b);
/// Exact (to ~1e-12 m) by golden-section search: the signed distance to a convex solid is convex
/// along the capsule's segment.
double signed_distance(const Capsule& capsule, const Box& box);
double signed_distance(const Capsule& capsule, const Cylinder& cylinder);
/// Distance to the plane's solid side boundary: positive on the normal side.
double signed_distance(const Capsule& capsule, const Plane& plane);

/// Signed distance of a point to a primitive's surface.
double point_signed_distance(const Vec3& p, const Box& box);
double point_signed_distance(const Vec3& p, const Cylinder& cylinder);

/// Smallest signed distance between the robot's capsules (at `frames`) and a primitive;
/// `capsule_index` (optional) receives the closest capsule, -1 when the robot has none (the
/// distance is then +infinity).
template <typename Primitive>
double distance_to_robot(const RobotModel& model, const LinkFrames& frames, const Primitive& primitive,
                         int* capsule_index = nullptr);

/// Smallest signed distance between the robot's capsules and every primitive of `scene`.
double distance_to_robot(const RobotModel& model, const LinkFrames& frames, const Scene& scene,
                         int* capsule_index = nullptr);

}  // namespace proxguard
