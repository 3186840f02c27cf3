// Synthetic Kinect v1 depth renderer and signed-distance helpers.
//
// Rendering is a z-buffer over primitives: each primitive's bounding sphere is projected to a
// conservative pixel rectangle, and only the rays of that rectangle are intersected with it
// (planes cover the whole image); a capsule's ray is first tested against the distance of its
// line from the capsule's axis line, which rejects the rays that pass clear of the capsule
// before the exact sphere and cylinder tests.
// What a sphere or capsule test does not owe to the ray's direction is computed once per cast
// (SphereCast, CapsuleCast), in the same order as a per-ray test, so the depth images are bit
// for bit those of the plain per-ray tests. The ray of a pixel has z = 1 in the sensor frame, so
// the ray parameter t of a hit is its z depth.
#include "proxguard/sim/render.hpp"

#include <algorithm>
#include <cmath>
#include <initializer_list>
#include <limits>
#include <numbers>
#include <random>

#include "proxguard/core/error.hpp"

namespace proxguard {

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kTMin = 1e-6;  // ignore hits at or behind the sensor

// Kinect v1 OpenKinect tan fit constants (depth_m = kA * tan(raw / kB + kC)).
constexpr double kKinectA = 0.1236;
constexpr double kKinectB = 2842.5;
constexpr double kKinectC = 1.1863;

/// Smallest root >= kTMin of a t^2 + b t + c = 0, or kInf.
double smallest_root(double a, double b, double c) {
  const double disc = b * b - 4.0 * a * c;
  if (disc < 0.0 || a <= 0.0) return kInf;
  const double s = std::sqrt(disc);
  const double t0 = (-b - s) / (2.0 * a);
  if (t0 >= kTMin) return t0;
  const double t1 = (-b + s) / (2.0 * a);
  return t1 >= kTMin ? t1 : kInf;
}

struct Hit {
  double t = kInf;
  Vec3 normal = Vec3::UnitZ();  // unnormalised is fine, callers normalise
};

/// Rays from one origin `o` against one sphere: what does not depend on the ray's direction is
/// computed once (the same arithmetic, in the same order, as a per-ray test).
struct SphereCast {
  SphereCast(const Vec3& origin, const Vec3& centre, double r)
      : o(origin), c(centre), oc(origin - centre), c_term(oc.squaredNorm() - r * r) {}
  [[nodiscard]] Hit hit(const Vec3& d) const {
    Hit h;
    h.t = smallest_root(d.squaredNorm(), 2.0 * d.dot(oc), c_term);
    if (h.t < kInf) h.normal = o + h.t * d - c;
    return h;
  }
  Vec3 o, c, oc;
  double c_term;
};

/// Rays from one origin against one capsule: the union of the two end spheres and the finite
/// cylinder around the axis; the first entry into it is the capsule's surface. A ray whose line
/// passes farther than the radius from the axis line (by a margin of 1e-9 m^2, far above the
/// rounding of either test) cannot enter any of the three and is rejected first.
struct CapsuleCast {
  CapsuleCast(const Vec3& o, const Capsule& cap)
      : sa(o, cap.a, cap.radius_m), sb(o, cap.b, cap.radius_m), len((cap.b - cap.a).norm()) {
    has_axis = len > 1e-12;
    if (has_axis) {
      u = (cap.b - cap.a) / len;
      oa = o - cap.a;
      op = oa - oa.dot(u) * u;
      op2 = op.squaredNorm();
      c_term = op2 - cap.radius_m * cap.radius_m;
      reject_m2 = cap.radius_m * cap.radius_m + 1e-9;
    }
  }
  [[nodiscard]] Hit hit(const Vec3& d) const {
    if (!has_axis) return sa.hit(d);
    const Vec3 dp = d - d.dot(u) * u;
    const double dp2 = dp.squaredNorm();
    const double opdp = dp.dot(op);
    const double line_m2 = dp2 > 0.0 ? op2 - opdp * opdp / dp2 : op2;
    if (line_m2 > reject_m2) return Hit{};
    Hit best = sa.hit(d);
    const Hit hb = sb.hit(d);
    if (hb.t < best.t) best = hb;
    const double t = smallest_root(dp2, 2.0 * opdp, c_term);
    if (t < best.t) {
      const double s = (oa + t * d).dot(u);
      if (s >= 0.0 && s <= len) {
        best.t = t;
        best.normal = op + t * dp;
      }
    }
    return best;
  }
  SphereCast sa, sb;
  double len;
  bool has_axis = false;
  Vec3 u = Vec3::Zero(), oa = Vec3::Zero(), op = Vec3::Zero();
  double op2 = 0.0, c_term = 0.0, reject_m2 = 0.0;
};

Hit hit_plane(const Vec3& o, const Vec3& d, const Plane& p) {
  Hit h;
  const double dn = p.normal.dot(d);
  if (std::abs(dn) < 1e-15) return h;
  const double t = (p.offset_m - p.normal.dot(o)) / dn;
  if (t >= kTMin) {
    h.t = t;
    h.normal = p.normal;
  }
  return h;
}

Hit hit_box(const Vec3& o_base, const Vec3& d_base, const Box& b) {
  const Mat3 rt = b.pose.linear().transpose();
  const Vec3 o = rt * (o_base - b.pose.translation());
  const Vec3 d = rt * d_base;
  double t_near = -kInf, t_far = kInf;
  int axis_near = 0, axis_far = 0;
  for (int i = 0; i < 3; ++i) {
    const double h = b.half_extents_m(i);
    if (std::abs(d(i)) < 1e-15) {
      if (o(i) < -h || o(i) > h) return Hit{};
      continue;
    }
    double t0 = (-h - o(i)) / d(i);
    double t1 = (h - o(i)) / d(i);
    if (t0 > t1) std::swap(t0, t1);
    if (t0 > t_near) {
      t_near = t0;
      axis_near = i;
    }
    if (t1 < t_far) {
      t_far = t1;
      axis_far = i;
    }
    if (t_near > t_far) return Hit{};
  }
  Hit h;
  int axis = axis_near;
  if (t_near >= kTMin) {
    h.t = t_near;
  } else if (t_far >= kTMin) {
    h.t = t_far;  // sensor inside the box
    axis = axis_far;
  } else {
    return h;
  }
  h.normal = b.pose.linear().col(axis);
  return h;
}

Hit hit_cylinder(const Vec3& o_base, const Vec3& d_base, const Cylinder& c) {
  const Mat3 rt = c.pose.linear().transpose();
  const Vec3 o = rt * (o_base - c.pose.translation());
  const Vec3 d = rt * d_base;
  Hit best;
  const double r2 = c.radius_m * c.radius_m;
  // Side.
  const double a = d.x() * d.x() + d.y() * d.y();
  if (a > 1e-30) {
    const double b = 2.0 * (o.x() * d.x() + o.y() * d.y());
    const double cc = o.x() * o.x() + o.y() * o.y() - r2;
    const double disc = b * b - 4.0 * a * cc;
    if (disc >= 0.0) {
      const double s = std::sqrt(disc);
      for (const double t : {(-b - s) / (2.0 * a), (-b + s) / (2.0 * a)}) {
        const double z = o.z() + t * d.z();
        if (t >= kTMin && t < best.t && z >= 0.0 && z <= c.length_m) {
          best.t = t;
          best.normal = Vec3(o.x() + t * d.x(), o.y() + t * d.y(), 0.0);
        }
      }
    }
  }
  // Caps.
  if (std::abs(d.z()) > 1e-15) {
    for (const double zc : {0.0, c.length_m}) {
      const double t = (zc - o.z()) / d.z();
      const double x = o.x() + t * d.x(), y = o.y() + t * d.y();
      if (t >= kTMin && t < best.t && x * x + y * y <= r2) {
        best.t = t;
        best.normal = Vec3::UnitZ();
      }
    }
  }
  if (best.t < kInf) best.normal = c.pose.linear() * best.normal;
  return best;
}

/// Golden-section minimisation of a convex function on [0, 1].
template <typename F>
double minimise_convex_01(F&& f) {
  return f(argmin_convex_01(f));
}

}  // namespace

std::uint16_t kinect_raw_from_depth_m(double depth_m) {
  if (!(depth_m > 0.0) || !std::isfinite(depth_m)) return kKinectNoReading;
  const double raw = std::round((std::atan(depth_m / kKinectA) - kKinectC) * kKinectB);
  if (raw < 0.0 || raw > 2046.0) return kKinectNoReading;
  return static_cast<std::uint16_t>(raw);
}

// ---------------------------------------------------------------------------------------------
// Scene

bool Scene::add(const Capsule& c) {
  if (num_capsules >= kMaxSceneCapsules) return false;
  capsules[static_cast<std::size_t>(num_capsules++)] = c;
  return true;
}
bool Scene::add(const Sphere& s) {
  if (num_spheres >= kMaxSceneSpheres) return false;
  spheres[static_cast<std::size_t>(num_spheres++)] = s;
  return true;
}
bool Scene::add(const Box& b) {
  if (num_boxes >= kMaxSceneBoxes) return false;
  boxes[static_cast<std::size_t>(num_boxes++)] = b;
  return true;
}
bool Scene::add(const Cylinder& c) {
  if (num_cylinders >= kMaxSceneCylinders) return false;
  cylinders[static_cast<std::size_t>(num_cylinders++)] = c;
  return true;
}
bool Scene::add(const Plane& p) {
  if (num_planes >= kMaxScenePlanes) return false;
  planes[static_cast<std::size_t>(num_planes++)] = p;
  return true;
}

bool add_robot(Scene& scene, const RobotModel& model, const LinkFrames& frames) {
  for (int i = 0; i < model.num_capsules; ++i)
    if (!scene.add(capsule_in_base(model, frames, i))) return false;
  return true;
}

// ---------------------------------------------------------------------------------------------
// Renderer

DepthRenderer::DepthRenderer(const CameraConfig& camera, int width, int height, const RenderOptions& options)
    : width_(width), height_(height), options_(options) {
  reseed(options.seed);
  build_encoder();
  if (width <= 0 || height <= 0 || width > 4096 || height > 4096)
    throw ConfigError("DepthRenderer: image size " + std::to_string(width) + "x" + std::to_string(height) +
                      ": must be 1..4096 in each direction");
  if (camera.model == CameraModelKind::kPaper) {
    if (!(camera.fov_h_deg > 0.0 && camera.fov_h_deg < 180.0 && camera.fov_v_deg > 0.0 &&
          camera.fov_v_deg < 180.0))
      throw ConfigError("DepthRenderer: sensor.camera.fov_h_deg/fov_v_deg: must be in (0, 180)");
    // Section 2.1: x = d * u / w * tan(phi_max), y = d * v / h * tan(psi_max).
    const double tan_phi = std::tan(camera.fov_h_deg * std::numbers::pi / 360.0);
    const double tan_psi = std::tan(camera.fov_v_deg * std::numbers::pi / 360.0);
    ax_ = (width / 2.0) / tan_phi;
    ay_ = (height / 2.0) / tan_psi;
    bx_ = (width - 1) / 2.0;
    by_ = (height - 1) / 2.0;
  } else {
    if (!(camera.fx > 0.0 && camera.fy > 0.0))
      throw ConfigError("DepthRenderer: sensor.camera.fx/fy: must be > 0");
    const double sx = width / 640.0, sy = height / 480.0;
    ax_ = camera.fx * sx;
    ay_ = camera.fy * sy;
    bx_ = (camera.cx + 0.5) * sx - 0.5;
    by_ = (camera.cy + 0.5) * sy - 0.5;
  }
  tx_.resize(static_cast<std::size_t>(width));
  ty_.resize(static_cast<std::size_t>(height));
  for (int c = 0; c < width; ++c) tx_[static_cast<std::size_t>(c)] = (c - bx_) / ax_;
  for (int r = 0; r < height; ++r) ty_[static_cast<std::size_t>(r)] = (r - by_) / ay_;
  z_.resize(static_cast<std::size_t>(width) * static_cast<std::size_t>(height));
  cos_.resize(z_.size());
}

void DepthRenderer::cast(const Scene& scene, const Iso3& pose) {
  std::fill(z_.begin(), z_.end(), kInf);
  std::fill(cos_.begin(), cos_.end(), 1.0f);
  const Vec3 o = pose.translation();
  const Mat3 rot = pose.linear();
  const Iso3 inv = pose.inverse();
  const double max_range = options_.max_range_m;

  // Visit the pixel rectangle that can see a bounding sphere (centre/radius in the base frame).
  auto for_pixels = [&](const Vec3& centre_base, double radius, auto&& intersect) {
    int c0 = 0, c1 = width_ - 1, r0 = 0, r1 = height_ - 1;
    const Vec3 c = inv * centre_base;
    if (c.z() + radius < kTMin) return;  // entirely behind the sensor
    const double dxz = std::hypot(c.x(), c.z()), dyz = std::hypot(c.y(), c.z());
    if (c.z() > 0.0 && dxz > radius * 1.0000001 && dyz > radius * 1.0000001) {
      const double ax = std::atan2(c.x(), c.z()), sx = std::asin(radius / dxz);
      const double ay = std::atan2(c.y(), c.z()), sy = std::asin(radius / dyz);
      const double half_pi = std::numbers::pi / 2.0;
      if (ax - sx > -half_pi && ax + sx < half_pi && ay - sy > -half_pi && ay + sy < half_pi) {
        c0 = std::max(c0, static_cast<int>(std::floor(ax_ * std::tan(ax - sx) + bx_)));
        c1 = std::min(c1, static_cast<int>(std::ceil(ax_ * std::tan(ax + sx) + bx_)));
        r0 = std::max(r0, static_cast<int>(std::floor(ay_ * std::tan(ay - sy) + by_)));
        r1 = std::min(r1, static_cast<int>(std::ceil(ay_ * std::tan(ay + sy) + by_)));
      }
    }
    const Vec3 col_x = rot.col(0);
    for (int r = r0; r <= r1; ++r) {
      const Vec3 row_base = rot.col(1) * ty_[static_cast<std::size_t>(r)] + rot.col(2);
      for (int col = c0; col <= c1; ++col) {
        const Vec3 d = row_base + col_x * tx_[static_cast<std::size_t>(col)];
        const Hit h = intersect(d);
        const std::size_t i =
            static_cast<std::size_t>(r) * static_cast<std::size_t>(width_) + static_cast<std::size_t>(col);
        if (h.t < z_[i] && h.t <= max_range) {
          z_[i] = h.t;
          if (need_cos_) {
            const double nn2 = h.normal.squaredNorm() * d.squaredNorm();
            cos_[i] = nn2 > 0.0 ? static_cast<float>(std::abs(h.normal.dot(d)) / std::sqrt(nn2)) : 1.0f;
          }
        }
      }
    }
  };

  for (int k = 0; k < scene.num_capsules; ++k) {
    const Capsule& cap = scene.capsules[static_cast<std::size_t>(k)];
    for_pixels(0.5 * (cap.a + cap.b), 0.5 * (cap.b - cap.a).norm() + cap.radius_m,
               [cast = CapsuleCast(o, cap)](const Vec3& d) { return cast.hit(d); });
  }
  for (int k = 0; k < scene.num_spheres; ++k) {
    const Sphere& s = scene.spheres[static_cast<std::size_t>(k)];
    for_pixels(s.center_m, s.radius_m,
               [cast = SphereCast(o, s.center_m, s.radius_m)](const Vec3& d) { return cast.hit(d); });
  }
  for (int k = 0; k < scene.num_boxes; ++k) {
    const Box& b = scene.boxes[static_cast<std::size_t>(k)];
    for_pixels(b.pose.translation(), b.half_extents_m.norm(),
               [&](const Vec3& d) { return hit_box(o, d, b); });
  }
  for (int k = 0; k < scene.num_cylinders; ++k) {
    const Cylinder& cy = scene.cylinders[static_cast<std::size_t>(k)];
    const Vec3 mid = cy.pose * Vec3(0, 0, 0.5 * cy.length_m);
    for_pixels(mid, std::hypot(cy.radius_m, 0.5 * cy.length_m),
               [&](const Vec3& d) { return hit_cylinder(o, d, cy); });
  }
  for (int k = 0; k < scene.num_planes; ++k) {
    const Plane& p = scene.planes[static_cast<std::size_t>(k)];
    for_pixels(o + rot.col(2), kInf, [&](const Vec3& d) { return hit_plane(o, d, p); });
  }
}

void DepthRenderer::render_depth(const Scene& scene, const Iso3& sensor_pose_in_base, float* depth_m_out) {
  need_cos_ = false;
  cast(scene, sensor_pose_in_base);
  need_cos_ = true;
  for (std::size_t i = 0; i < z_.size(); ++i)
    depth_m_out[i] = z_[i] < kInf ? static_cast<float>(z_[i]) : std::numeric_limits<float>::quiet_NaN();
}

void DepthRenderer::render(const Scene& scene, const Iso3& sensor_pose_in_base, std::uint16_t* raw_out) {
  need_cos_ = options_.grazing_max_deg < 90.0;
  cast(scene, sensor_pose_in_base);
  const float cos_min = static_cast<float>(std::cos(options_.grazing_max_deg * std::numbers::pi / 180.0));
  const bool noisy = options_.noise_sigma_m > 0.0;
  const bool dropouts = options_.dropout_probability > 0.0;
  // Dropout test on the top 53 bits of the generator: u < p  <=>  bits < p * 2^53.
  const auto drop_below =
      static_cast<std::uint64_t>(std::clamp(options_.dropout_probability, 0.0, 1.0) * 9007199254740992.0);
  for (std::size_t i = 0; i < z_.size(); ++i) {
    double z = z_[i];
    if (!(z < kInf) || z < options_.min_range_m || z > options_.max_range_m || cos_[i] < cos_min) {
      raw_out[i] = kKinectNoReading;
      continue;
    }
    if (noisy) {
      const double sigma = options_.noise_quadratic ? options_.noise_sigma_m * z * z : options_.noise_sigma_m;
      z += sigma * gauss_[static_cast<std::size_t>(next_random() >> (64 - kGaussBits))];
    }
    if (dropouts && (next_random() >> 11) < drop_below) {
      raw_out[i] = kKinectNoReading;
      continue;
    }
    raw_out[i] = encode(z);
  }
}

std::uint16_t DepthRenderer::encode(double z) const {
  // Same result as kinect_raw_from_depth_m (boundaries found by bisection on it), without atan.
  if (!(z >= raw_boundary_m_[0]) || !(z < kEncodeTableMaxM)) return kinect_raw_from_depth_m(z);
  const auto c = static_cast<std::size_t>((z - raw_boundary_m_[0]) * kEncodeCellsPerMetre);
  std::size_t k = encode_start_[c];
  while (k < 2047 && z >= raw_boundary_m_[k + 1]) ++k;
  return static_cast<std::uint16_t>(k);
}

void DepthRenderer::build_encoder() {
  // raw_boundary_m_[k] = smallest depth that encodes to raw >= k, for k = 0..2047, found by
  // bisection on kinect_raw_from_depth_m itself so the table agrees with it exactly. The tan
  // fit saturates at raw ~1093 (z -> infinity), so boundaries above what 60 m encodes to stay
  // at 60 m (never reached by the table, which ends at kEncodeTableMaxM).
  auto raw_at = [](double z) {
    const std::uint16_t r = kinect_raw_from_depth_m(z);
    return r == kKinectNoReading ? -1 : static_cast<int>(r);  // only near depths give no reading
  };
  raw_boundary_m_.resize(2048);
  for (int k = 0; k < 2048; ++k) {
    double lo = 0.05, hi = 60.0;
    for (int it = 0; it < 200; ++it) {
      const double mid = 0.5 * (lo + hi);
      if (mid <= lo || mid >= hi) break;
      (raw_at(mid) >= k ? hi : lo) = mid;
    }
    raw_boundary_m_[static_cast<std::size_t>(k)] = hi;
  }
  const double span = kEncodeTableMaxM - raw_boundary_m_[0];
  encode_start_.resize(static_cast<std::size_t>(span * kEncodeCellsPerMetre) + 1);
  std::size_t k = 0;
  for (std::size_t c = 0; c < encode_start_.size(); ++c) {
    const double z0 = raw_boundary_m_[0] + static_cast<double>(c) / kEncodeCellsPerMetre;
    while (k < 2047 && z0 >= raw_boundary_m_[k + 1]) ++k;
    encode_start_[c] = static_cast<std::uint16_t>(k);
  }
}

void DepthRenderer::reseed(std::uint64_t seed) {
  // Standard normal samples drawn once from the seed (std::normal_distribution on mt19937_64),
  // then indexed by a xorshift generator per pixel: cheap and reproducible.
  std::mt19937_64 mt(seed);
  std::normal_distribution<double> g(0.0, 1.0);
  gauss_.resize(std::size_t{1} << kGaussBits);
  for (double& v : gauss_) v = g(mt);
  state_ = mt() | 1u;
}

std::uint64_t DepthRenderer::next_random() {
  // xorshift64* (Marsaglia's xorshift with a multiplicative output scramble).
  state_ ^= state_ >> 12;
  state_ ^= state_ << 25;
  state_ ^= state_ >> 27;
  return state_ * 2685821657736338717ULL;
}

// ---------------------------------------------------------------------------------------------
// Distances

double point_segment_distance(const Vec3& p, const Vec3& a, const Vec3& b) {
  const Vec3 ab = b - a;
  const double l2 = ab.squaredNorm();
  const double s = l2 > 0.0 ? std::clamp((p - a).dot(ab) / l2, 0.0, 1.0) : 0.0;
  return (a + s * ab - p).norm();
}

double segment_segment_distance(const Vec3& p0, const Vec3& p1, const Vec3& q0, const Vec3& q1) {
  // Closest points of two segments (Ericson, Real-Time Collision Detection, 5.1.9), with the
  // degenerate cases handled by clamping.
  const Vec3 d1 = p1 - p0, d2 = q1 - q0, r = p0 - q0;
  const double a = d1.squaredNorm(), e = d2.squaredNorm(), f = d2.dot(r);
  constexpr double kEps = 1e-18;
  double s = 0.0, t = 0.0;
  if (a <= kEps && e <= kEps) return r.norm();
  if (a <= kEps) {
    t = std::clamp(f / e, 0.0, 1.0);
  } else {
    const double c = d1.dot(r);
    if (e <= kEps) {
      s = std::clamp(-c / a, 0.0, 1.0);
    } else {
      const double b = d1.dot(d2);
      const double denom = a * e - b * b;
      s = denom > kEps ? std::clamp((b * f - c * e) / denom, 0.0, 1.0) : 0.0;
      t = (b * s + f) / e;
      if (t < 0.0) {
        t = 0.0;
        s = std::clamp(-c / a, 0.0, 1.0);
      } else if (t > 1.0) {
        t = 1.0;
        s = std::clamp((b - c) / a, 0.0, 1.0);
      }
    }
  }
  return ((p0 + s * d1) - (q0 + t * d2)).norm();
}

namespace {
/// point_signed_distance() with the primitive's inverse pose given (`local` = pose^-1 * p).
double local_signed_distance(const Vec3& local, const Box& box) {
  const Vec3 q = local.cwiseAbs() - box.half_extents_m;
  return q.cwiseMax(0.0).norm() + std::min(q.maxCoeff(), 0.0);
}
double local_signed_distance(const Vec3& local, const Cylinder& c) {
  const double dr = std::hypot(local.x(), local.y()) - c.radius_m;
  const double dz = std::max(-local.z(), local.z() - c.length_m);
  return std::min(std::max(dr, dz), 0.0) + std::hypot(std::max(dr, 0.0), std::max(dz, 0.0));
}
}  // namespace

double point_signed_distance(const Vec3& p, const Box& box) {
  return local_signed_distance(box.pose.inverse() * p, box);
}

double point_signed_distance(const Vec3& p, const Cylinder& c) {
  return local_signed_distance(c.pose.inverse() * p, c);
}

double signed_distance(const Capsule& capsule, const Sphere& sphere) {
  return point_segment_distance(sphere.center_m, capsule.a, capsule.b) - capsule.radius_m - sphere.radius_m;
}

double signed_distance(const Capsule& a, const Capsule& b) {
  return segment_segment_distance(a.a, a.b, b.a, b.b) - a.radius_m - b.radius_m;
}

double signed_distance(const Capsule& capsule, const Box& box) {
  // The inverse once, not per evaluation (the same values as point_signed_distance()).
  const Iso3 inv = box.pose.inverse();
  const Vec3 ab = capsule.b - capsule.a;
  return minimise_convex_01(
             [&](double s) { return local_signed_distance(inv * (capsule.a + s * ab), box); }) -
         capsule.radius_m;
}

double signed_distance(const Capsule& capsule, const Cylinder& cylinder) {
  const Iso3 inv = cylinder.pose.inverse();
  const Vec3 ab = capsule.b - capsule.a;
  return minimise_convex_01(
             [&](double s) { return local_signed_distance(inv * (capsule.a + s * ab), cylinder); }) -
         capsule.radius_m;
}

double signed_distance(const Capsule& capsule, const Plane& plane) {
  return std::min(plane.normal.dot(capsule.a), plane.normal.dot(capsule.b)) - plane.offset_m -
         capsule.radius_m;
}

template <typename Primitive>
double distance_to_robot(const RobotModel& model, const LinkFrames& frames, const Primitive& primitive,
                         int* capsule_index) {
  double best = kInf;
  int best_i = -1;
  for (int i = 0; i < model.num_capsules; ++i) {
    const double d = signed_distance(capsule_in_base(model, frames, i), primitive);
    if (d < best) {
      best = d;
      best_i = i;
    }
  }
  if (capsule_index != nullptr) *capsule_index = best_i;
  return best;
}

template double distance_to_robot<Sphere>(const RobotModel&, const LinkFrames&, const Sphere&, int*);
template double distance_to_robot<Capsule>(const RobotModel&, const LinkFrames&, const Capsule&, int*);
template double distance_to_robot<Box>(const RobotModel&, const LinkFrames&, const Box&, int*);
template double distance_to_robot<Cylinder>(const RobotModel&, const LinkFrames&, const Cylinder&, int*);
template double distance_to_robot<Plane>(const RobotModel&, const LinkFrames&, const Plane&, int*);

double distance_to_robot(const RobotModel& model, const LinkFrames& frames, const Scene& scene,
                         int* capsule_index) {
  double best = kInf;
  int best_i = -1;
  auto consider = [&](const auto& prim) {
    int i = -1;
    const double d = distance_to_robot(model, frames, prim, &i);
    if (d < best) {
      best = d;
      best_i = i;
    }
  };
  for (int k = 0; k < scene.num_capsules; ++k) consider(scene.capsules[static_cast<std::size_t>(k)]);
  for (int k = 0; k < scene.num_spheres; ++k) consider(scene.spheres[static_cast<std::size_t>(k)]);
  for (int k = 0; k < scene.num_boxes; ++k) consider(scene.boxes[static_cast<std::size_t>(k)]);
  for (int k = 0; k < scene.num_cylinders; ++k) consider(scene.cylinders[static_cast<std::size_t>(k)]);
  for (int k = 0; k < scene.num_planes; ++k) consider(scene.planes[static_cast<std::size_t>(k)]);
  if (capsule_index != nullptr) *capsule_index = best_i;
  return best;
}

}  // namespace proxguard
