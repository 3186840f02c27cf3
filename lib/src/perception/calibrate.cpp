// RANSAC plane fit and sensor alignment (Figure 7's horizontal plane).
#include "proxguard/perception/calibrate.hpp"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <numbers>
#include <random>

#include "proxguard/model/robot.hpp"

namespace proxguard {

namespace {

struct Plane3 {
  Vec3 n = Vec3::UnitZ();
  double d = 0.0;
};

/// Least-squares plane through the points selected by `mask` (total-least-squares: the
/// normal is the eigenvector of the covariance with the smallest eigenvalue).
bool refit(const std::vector<Vec3>& pts, const std::vector<std::uint8_t>& mask, Plane3& out) {
  Vec3 mean = Vec3::Zero();
  std::size_t n = 0;
  for (std::size_t i = 0; i < pts.size(); ++i)
    if (mask[i]) {
      mean += pts[i];
      ++n;
    }
  if (n < 3) return false;
  mean /= static_cast<double>(n);
  Mat3 cov = Mat3::Zero();
  for (std::size_t i = 0; i < pts.size(); ++i)
    if (mask[i]) {
      const Vec3 q = pts[i] - mean;
      cov.noalias() += q * q.transpose();
    }
  const Eigen::SelfAdjointEigenSolver<Mat3> es(cov);
  out.n = es.eigenvectors().col(0).normalized();
  out.d = -out.n.dot(mean);
  return true;
}

bool normal_acceptable(const Vec3& n, const PlaneFitOptions& o) {
  if (!o.expected_normal) return true;
  const Vec3 e = o.expected_normal->normalized();
  return std::abs(n.dot(e)) >= std::cos(o.max_angle_deg * std::numbers::pi / 180.0);
}

}  // namespace

PlaneFit fit_plane_ransac(std::span<const Vec3f> points, const PlaneFitOptions& options,
                          std::vector<std::uint8_t>* inlier_mask) {
  PlaneFit fit;
  // Finite points (with their index in the input for the mask).
  std::vector<Vec3> pts;
  std::vector<std::size_t> origin;
  pts.reserve(points.size());
  origin.reserve(points.size());
  for (std::size_t i = 0; i < points.size(); ++i) {
    const Vec3f& p = points[i];
    if (std::isfinite(p.x()) && std::isfinite(p.y()) && std::isfinite(p.z())) {
      pts.push_back(p.cast<double>());
      origin.push_back(i);
    }
  }
  if (inlier_mask != nullptr) inlier_mask->assign(points.size(), 0);
  fit.points = static_cast<int>(pts.size());
  if (pts.size() < 3) return fit;

  // Scoring subset: evenly strided.
  const std::size_t stride =
      std::max<std::size_t>(1, pts.size() / static_cast<std::size_t>(std::max(1, options.max_score_points)));
  std::mt19937_64 rng(options.seed);
  std::uniform_int_distribution<std::size_t> pick(0, pts.size() - 1);
  const double thr = options.inlier_threshold_m;
  Plane3 best;
  long best_score = -1;
  for (int it = 0; it < options.iterations; ++it) {
    const Vec3& a = pts[pick(rng)];
    const Vec3& b = pts[pick(rng)];
    const Vec3& c = pts[pick(rng)];
    Vec3 n = (b - a).cross(c - a);
    const double len = n.norm();
    if (len < 1e-9) continue;  // coincident or collinear sample
    n /= len;
    if (!normal_acceptable(n, options)) continue;
    const double d = -n.dot(a);
    long score = 0;
    for (std::size_t i = 0; i < pts.size(); i += stride) score += std::abs(n.dot(pts[i]) + d) < thr;
    if (score > best_score) {
      best_score = score;
      best = Plane3{n, d};
    }
  }
  if (best_score < 3) return fit;

  // Refinement on the inliers of the full set.
  std::vector<std::uint8_t> mask(pts.size(), 0);
  auto select = [&](const Plane3& p) {
    int count = 0;
    for (std::size_t i = 0; i < pts.size(); ++i) {
      mask[i] = std::abs(p.n.dot(pts[i]) + p.d) < thr;
      count += mask[i];
    }
    return count;
  };
  Plane3 plane = best;
  int count = select(plane);
  for (int r = 0; r < options.refine_iterations; ++r) {
    Plane3 refined;
    if (!refit(pts, mask, refined)) break;
    if (!normal_acceptable(refined.n, options)) break;
    plane = refined;
    count = select(plane);
  }
  if (count < 3) return fit;
  // Orient towards the sensor (the origin): d > 0.
  if (plane.d < 0.0) {
    plane.n = -plane.n;
    plane.d = -plane.d;
  }
  double sum2 = 0.0;
  for (std::size_t i = 0; i < pts.size(); ++i)
    if (mask[i]) {
      const double r = plane.n.dot(pts[i]) + plane.d;
      sum2 += r * r;
    }
  fit.ok = true;
  fit.normal = plane.n;
  fit.d_m = plane.d;
  fit.inliers = count;
  fit.inlier_ratio = static_cast<double>(count) / static_cast<double>(pts.size());
  fit.rms_m = std::sqrt(sum2 / count);
  if (inlier_mask != nullptr)
    for (std::size_t i = 0; i < pts.size(); ++i) (*inlier_mask)[origin[i]] = mask[i];
  return fit;
}

SensorAlignment sensor_alignment(const PlaneFit& plane) {
  // The third row of R = Rz(yaw) Ry(pitch) Rx(roll) is base z expressed in the sensor frame,
  // which must equal the plane normal n: (-sin p, cos p sin r, cos p cos r) = n.
  const Vec3& n = plane.normal;
  SensorAlignment a;
  a.pitch_rad = std::asin(std::clamp(-n.x(), -1.0, 1.0));
  a.roll_rad = std::atan2(n.y(), n.z());
  a.height_m = plane.d_m;
  return a;
}

Iso3 SensorAlignment::pose(double yaw_rad, double x_m, double y_m) const {
  return iso_from_xyz_rpy(Vec3(x_m, y_m, height_m), Vec3(roll_rad, pitch_rad, yaw_rad));
}

}  // namespace proxguard
