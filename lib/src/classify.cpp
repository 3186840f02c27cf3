// Classifier: buffers, the scalar reference pass, and the summary (Section 2.3, eq. 1).
#include "proxguard/classify.hpp"

#include <algorithm>
#include <cmath>
#include <string>

#include "classify_kernel.hpp"
#include "proxguard/error.hpp"

namespace proxguard {

Classifier::Classifier(const Camera& camera, int sensor_width, int sensor_height, bool decimate,
                       DepthFormat format, const DepthGate& gate, int num_cylinders)
    : camera_(camera),
      sensor_width_(sensor_width),
      sensor_height_(sensor_height),
      decimate_(decimate),
      format_(format),
      gate_(gate),
      lut_(gate),
      width_(0),
      height_(0),
      num_cylinders_(num_cylinders),
      simd_target_(detail::best_simd_target()) {
  if (num_cylinders < 1 || num_cylinders > kMaxCylinders) {
    throw ConfigError("robot cylinders: " + std::to_string(num_cylinders) + " cylinders: must be 1.." +
                      std::to_string(kMaxCylinders));
  }
  if (!(gate.min_m > 0.0F) || !(gate.max_m > gate.min_m)) {
    throw ConfigError("perception.min_depth_m/max_depth_m = " + std::to_string(gate.min_m) + "/" +
                      std::to_string(gate.max_m) + ": need 0 < min < max");
  }
  if (sensor_width <= 0 || sensor_height <= 0 ||
      (decimate && (sensor_width % 2 != 0 || sensor_height % 2 != 0))) {
    throw ConfigError("sensor.width/height = " + std::to_string(sensor_width) + "x" +
                      std::to_string(sensor_height) +
                      ": must be positive (and even with perception.decimate)");
  }
  const ImageSize out = decoded_size(sensor_width, sensor_height, decimate);
  if (out.width != camera.width() || out.height != camera.height()) {
    throw ConfigError("camera is " + std::to_string(camera.width()) + "x" + std::to_string(camera.height()) +
                      " but the decoded image is " + std::to_string(out.width) + "x" +
                      std::to_string(out.height));
  }
  width_ = out.width;
  height_ = out.height;
  depth_.assign(out.pixels(), kInvalidDepth);
  labels_.assign(out.pixels(), Label::kInvalid);
  deciding_.assign(out.pixels(), kNoCylinder);
}

ClassifyStatus Classifier::classify(std::span<const std::uint16_t> frame, const Iso3& base_from_sensor,
                                    std::span<const CylinderPose> cylinders, const ForceTable& table,
                                    const ClassifyParams& params, ProximitySummary& summary,
                                    ClassifyImpl impl) noexcept {
  if (frame.size() != static_cast<std::size_t>(sensor_width_) * static_cast<std::size_t>(sensor_height_)) {
    return ClassifyStatus::kBadFrameSize;
  }
  return run(frame.data(), nullptr, base_from_sensor, cylinders, table, params, summary, impl);
}

ClassifyStatus Classifier::classify_m(std::span<const float> frame_m, const Iso3& base_from_sensor,
                                      std::span<const CylinderPose> cylinders, const ForceTable& table,
                                      const ClassifyParams& params, ProximitySummary& summary,
                                      ClassifyImpl impl) noexcept {
  if (frame_m.size() != static_cast<std::size_t>(sensor_width_) * static_cast<std::size_t>(sensor_height_)) {
    return ClassifyStatus::kBadFrameSize;
  }
  return run(nullptr, frame_m.data(), base_from_sensor, cylinders, table, params, summary, impl);
}

namespace {

bool finite_iso(const Iso3& t) { return t.matrix().allFinite(); }

}  // namespace

ClassifyStatus Classifier::run(const std::uint16_t* raw, const float* metres, const Iso3& base_from_sensor,
                               std::span<const CylinderPose> cylinders, const ForceTable& table,
                               const ClassifyParams& params, ProximitySummary& summary,
                               ClassifyImpl impl) noexcept {
  if (static_cast<int>(cylinders.size()) != num_cylinders_) return ClassifyStatus::kBadCylinderCount;
  if (!finite_iso(base_from_sensor)) return ClassifyStatus::kBadPose;
  detail::KernelArgs a;
  a.raw = raw;
  a.in_width = sensor_width_;
  a.in_height = sensor_height_;
  a.decimate = decimate_;
  a.kinect11 = format_ == DepthFormat::kKinect11;
  a.lut = lut_.metres.data();
  a.scale = depth_scale_m(format_);
  a.gate_min = gate_.min_m;
  a.gate_max = gate_.max_m;
  a.width = width_;
  a.height = height_;
  a.col_x = camera_.column_ray_x();
  a.row_y = camera_.row_ray_y();
  a.inv_ff = camera_.inv_focal_product();
  a.num_cyl = num_cylinders_;
  a.paper = params.semantics == Classification::kPaper;
  a.table = &table;
  a.depth = depth_.data();
  a.labels = reinterpret_cast<std::uint8_t*>(labels_.data());
  a.deciding = deciding_.data();
  const double sr = params.sensing_range_m;
  for (int k = 0; k < num_cylinders_; ++k) {
    const CylinderPose& c = cylinders[static_cast<std::size_t>(k)];
    if (!finite_iso(c.cylinder_from_sensor) || !std::isfinite(c.radius_m) || !std::isfinite(c.length_m)) {
      return ClassifyStatus::kBadPose;
    }
    auto& ck = a.cyl[static_cast<std::size_t>(k)];
    const Eigen::Matrix<double, 3, 4> m = c.cylinder_from_sensor.matrix().topRows<3>();
    for (int r = 0; r < 3; ++r) {
      for (int col = 0; col < 4; ++col)
        ck.m[static_cast<std::size_t>(r * 4 + col)] = static_cast<float>(m(r, col));
    }
    ck.height_m = static_cast<float>(params.kshp * c.length_m);  // Table 2 lines 6-7
    ck.radius_m = static_cast<float>(c.radius_m);
    ck.radius2 = static_cast<float>(c.radius_m * c.radius_m);
    ck.range2 = static_cast<float>(sr * sr);
  }

  // Image region of the sensing volumes (for the SIMD pass; the scalar reference evaluates every
  // pixel, so the tests check that this region is conservative). Each sensing volume
  // (0 < z < Kshp l_k, radial < max(SR, r_k)) lies in a box whose 8 corners are projected;
  // a corner less than 1 cm in front of the sensor makes the region the whole image.
  {
    double u0 = 1e30, u1 = -1e30, v0 = 1e30, v1 = -1e30;
    bool whole = false;
    for (int k = 0; k < num_cylinders_ && !whole; ++k) {
      const CylinderPose& c = cylinders[static_cast<std::size_t>(k)];
      const Iso3 sensor_from_cyl = c.cylinder_from_sensor.inverse();
      const double rr = std::max(sr, c.radius_m);
      const double h = std::max(0.0, params.kshp * c.length_m);
      for (int corner = 0; corner < 8; ++corner) {
        const Vec3 q((corner & 1) != 0 ? rr : -rr, (corner & 2) != 0 ? rr : -rr, (corner & 4) != 0 ? h : 0.0);
        const Vec3 p = sensor_from_cyl * q;
        if (!(p.z() > 0.01)) {
          whole = true;
          break;
        }
        const double u = camera_.cx() + camera_.fx() * p.x() / p.z();
        const double v = camera_.cy() + camera_.fy() * p.y() / p.z();
        u0 = std::min(u0, u);
        u1 = std::max(u1, u);
        v0 = std::min(v0, v);
        v1 = std::max(v1, v);
      }
    }
    const auto clamp_px = [](double x, int hi) {
      return static_cast<int>(std::clamp(x, -1.0, static_cast<double>(hi) + 1.0));
    };
    if (whole) {
      a.roi_c0 = 0;
      a.roi_c1 = width_ - 1;
      a.roi_r0 = 0;
      a.roi_r1 = height_ - 1;
    } else {
      // 2-pixel margin for the float rounding of the ray tables.
      a.roi_c0 = clamp_px(std::floor(u0) - 2.0, width_);
      a.roi_c1 = clamp_px(std::ceil(u1) + 2.0, width_);
      a.roi_r0 = clamp_px(std::floor(v0) - 2.0, height_);
      a.roi_r1 = clamp_px(std::ceil(v1) + 2.0, height_);
    }
  }

  detail::FrameAccum acc;
  if (raw == nullptr) decode_depth_m(metres, sensor_width_, sensor_height_, gate_, decimate_, depth_.data());
  if (impl == ClassifyImpl::kSimd) {
    detail::classify_simd(a, acc, simd_target_);
  } else {
    detail::classify_scalar_rows(a, acc);
  }

  // Summary in the base frame.
  summary = ProximitySummary{};
  summary.num_cylinders = num_cylinders_;
  summary.ignored_points = static_cast<std::int32_t>(acc.counts[0]);
  summary.manipulator_points = static_cast<std::int32_t>(acc.counts[1]);
  summary.obstacle_points = static_cast<std::int32_t>(acc.counts[2]);
  summary.invalid_points = static_cast<std::int32_t>(acc.counts[3]);
  summary.valid_points = summary.ignored_points + summary.manipulator_points + summary.obstacle_points;
  for (int k = 0; k < num_cylinders_; ++k) {
    const auto ku = static_cast<std::size_t>(k);
    const detail::CylinderAccum& c = acc.cyl[ku];
    CylinderProximity& p = summary.cylinders[ku];
    p.manipulator_points = static_cast<std::int32_t>(c.manipulator);
    const bool speckle =
        c.obstacle == 0 || c.obstacle < params.min_obstacle_points || c.area < params.min_obstacle_area_m2;
    if (speckle) continue;  // reports no obstacle
    const Iso3 base_from_cyl = base_from_sensor * cylinders[ku].cylinder_from_sensor.inverse();
    p.obstacle_points = static_cast<std::int32_t>(c.obstacle);
    p.obstacle_area_m2 = c.area;
    p.min_distance_m = static_cast<double>(c.min_s);
    const auto mi = static_cast<std::size_t>(c.min_index);
    const Vec3f ps = camera_.unproject(static_cast<int>(mi / static_cast<std::size_t>(width_)),
                                       static_cast<int>(mi % static_cast<std::size_t>(width_)), depth_[mi]);
    p.min_point = base_from_sensor * ps.cast<double>();
    // Direction from the obstacle point towards the axis: -(px, py, 0) / radial.
    p.force = base_from_cyl.linear() * Vec3(-c.fdx, -c.fdy, 0.0);
    p.force_magnitude_sum = c.fsum;
    if (c.fsum > 0.0) {
      p.application_point = base_from_cyl * Vec3(0.0, 0.0, c.fpz / c.fsum);
      p.obstacle_centroid = base_from_cyl * Vec3(c.fpx / c.fsum, c.fpy / c.fsum, c.fpz / c.fsum);
    }
  }
  return ClassifyStatus::kOk;
}

const char* Classifier::simd_target() const noexcept { return detail::simd_target_name(simd_target_); }

bool Classifier::set_simd_target(const std::string& name) {
  const int t = name.empty() ? detail::best_simd_target() : detail::find_simd_target(name);
  if (t < 0) return false;
  simd_target_ = t;
  return true;
}

void Classifier::base_points(const Iso3& base_from_sensor, std::span<float> xyz) const noexcept {
  const std::size_t n = depth_.size();
  if (xyz.size() < 3 * n) return;
  const float* rx = camera_.ray_x();
  const float* ry = camera_.ray_y();
  for (std::size_t i = 0; i < n; ++i) {
    const float d = depth_[i];
    if (!(d < kInvalidDepth)) {
      xyz[3 * i] = xyz[3 * i + 1] = xyz[3 * i + 2] = std::numeric_limits<float>::quiet_NaN();
      continue;
    }
    const Vec3 p = base_from_sensor * Vec3f(d * rx[i], d * ry[i], d).cast<double>();
    xyz[3 * i] = static_cast<float>(p.x());
    xyz[3 * i + 1] = static_cast<float>(p.y());
    xyz[3 * i + 2] = static_cast<float>(p.z());
  }
}

}  // namespace proxguard
