// Classifier: buffers, the scalar reference pass, and the summary (Section 2.3, eq. 1).
#include "proxguard/perception/classify.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>
#include <limits>
#include <numbers>
#include <string>

#include "classify_kernel.hpp"
#include "proxguard/core/error.hpp"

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
  row_depth_.assign(static_cast<std::size_t>(width_), kInvalidDepth);
  row_bounds_.assign(static_cast<std::size_t>(height_) * kMaxCylinders, detail::RowBound{});
  body_bounds_.assign(static_cast<std::size_t>(height_) * kMaxBodyCapsules, detail::RowBound{});
  force_pairs_.assign(ForceTable::kSamples, 0);
  lut_padded_.assign(KinectDepthLut::kSize + 2 * detail::kLutPad, kInvalidDepth);
  std::copy(lut_.metres.begin(), lut_.metres.end(), lut_padded_.begin() + detail::kLutPad);
  {
    // The tan fit is increasing and gated, so the finite entries form one range; check it.
    int lo = 0;
    while (lo < KinectDepthLut::kSize && !(lut_.metres[static_cast<std::size_t>(lo)] < kInvalidDepth)) ++lo;
    int hi = KinectDepthLut::kSize - 1;
    while (hi >= lo && !(lut_.metres[static_cast<std::size_t>(hi)] < kInvalidDepth)) --hi;
    bool contiguous = true;
    for (int v = lo; v <= hi; ++v)
      contiguous = contiguous && lut_.metres[static_cast<std::size_t>(v)] < kInvalidDepth;
    if (contiguous && lo <= hi) {
      lut_finite_lo_ = lo;
      lut_finite_hi_ = hi;
    }
  }
  {
    // The raw samples that decode to a valid depth (decode_sample: table or scale, then the
    // gate), as one interval of u16 values when they form one: the summary-only SIMD pass then
    // counts the invalid pixels outside every sensing volume's bound from the raw samples,
    // without decoding them.
    const float scale = depth_scale_m(format_);
    const bool kinect = format_ == DepthFormat::kKinect11;
    const auto valid = [&](int v) {
      const float d = kinect ? lut_.metres[static_cast<std::size_t>(std::min(v, KinectDepthLut::kSize - 1))]
                             : gate_.apply(static_cast<float>(v) * scale);
      return d < kInvalidDepth;
    };
    constexpr int kRawValues = 65536;
    int lo = 0;
    while (lo < kRawValues && !valid(lo)) ++lo;
    int hi = kRawValues - 1;
    while (hi >= lo && !valid(hi)) --hi;
    bool contiguous = true;
    for (int v = lo; v <= hi && contiguous; ++v) contiguous = valid(v);
    if (contiguous && lo <= hi) {
      raw_valid_lo_ = lo;
      raw_valid_hi_ = hi;
      // Depth by raw sample over the valid range, for the raw bounds of compute_row_bounds.
      raw_depth_.resize(static_cast<std::size_t>(hi - lo + 1));
      bool increasing = true;
      for (int v = lo; v <= hi; ++v) {
        const float d = kinect ? lut_.metres[static_cast<std::size_t>(std::min(v, KinectDepthLut::kSize - 1))]
                               : gate_.apply(static_cast<float>(v) * scale);
        raw_depth_[static_cast<std::size_t>(v - lo)] = d;
        increasing = increasing && (v == lo || !(d < raw_depth_[static_cast<std::size_t>(v - lo - 1)]));
      }
      if (!increasing) raw_depth_.clear();
    }
  }
  const float* cx = camera_.column_ray_x();
  columns_increasing_ = true;
  for (int c = 1; c < width_; ++c) columns_increasing_ = columns_increasing_ && cx[c] > cx[c - 1];
  const float* ry = camera_.row_ray_y();
  rows_increasing_ = true;
  for (int r = 1; r < height_; ++r) rows_increasing_ = rows_increasing_ && ry[r] > ry[r - 1];
}

ClassifyStatus Classifier::classify(std::span<const std::uint16_t> frame, const Iso3& base_from_sensor,
                                    std::span<const CylinderPose> cylinders,
                                    std::span<const BodyCapsulePose> bodies, const ForceTable& table,
                                    const ClassifyParams& params, ProximitySummary& summary,
                                    ClassifyImpl impl, PixelOutputs outputs) noexcept {
  if (frame.size() != static_cast<std::size_t>(sensor_width_) * static_cast<std::size_t>(sensor_height_)) {
    return ClassifyStatus::kBadFrameSize;
  }
  return run(frame.data(), nullptr, base_from_sensor, cylinders, bodies, table, params, summary, impl,
             outputs);
}

ClassifyStatus Classifier::classify_m(std::span<const float> frame_m, const Iso3& base_from_sensor,
                                      std::span<const CylinderPose> cylinders,
                                      std::span<const BodyCapsulePose> bodies, const ForceTable& table,
                                      const ClassifyParams& params, ProximitySummary& summary,
                                      ClassifyImpl impl, PixelOutputs outputs) noexcept {
  if (frame_m.size() != static_cast<std::size_t>(sensor_width_) * static_cast<std::size_t>(sensor_height_)) {
    return ClassifyStatus::kBadFrameSize;
  }
  return run(nullptr, frame_m.data(), base_from_sensor, cylinders, bodies, table, params, summary, impl,
             outputs);
}

namespace {

bool finite_iso(const Iso3& t) { return t.matrix().allFinite(); }

/// Sides of the prisms that bound the sensing volumes (kCylinderPrismSides) and the body
/// capsules (kBodyPrismSides). An octagon circumscribing a disk is 8 tan(pi/8) / pi = 1.055
/// times its area (a square: 1.27), and seen edge-on at most 1 / cos(pi/8) = 1.082 times its
/// width (a square: 1.414); its bounds cost twice a square's (16 vertices, 24 edges). The
/// sensing volumes are large and few: octagons. The body capsules are small and many: squares
/// (measured, docs/performance.md).
constexpr int kCylinderPrismSides = 8;
constexpr int kBodyPrismSides = 4;

/// The vertices of the regular N-gon whose sides are tangent to the unit circle: (cos, sin) of
/// (2i + 1) pi / N times the circumradius 1 / cos(pi / N). Computed at static initialisation.
template <int N>
const std::array<std::array<double, 2>, N> kPrismVertices = [] {
  std::array<std::array<double, 2>, N> v{};
  const double n = static_cast<double>(N);
  const double rho = 1.0 / std::cos(std::numbers::pi / n);
  for (std::size_t i = 0; i < v.size(); ++i) {
    const double a = (2.0 * static_cast<double>(i) + 1.0) * std::numbers::pi / n;
    v[i] = {rho * std::cos(a), rho * std::sin(a)};
  }
  return v;
}();

/// Bounds (detail::RowBound) of every image row for the prism of a local frame
/// (`sensor_from_local`) whose cross-section is the regular Sides-gon circumscribing the
/// disk of radius `radius` about the z axis, between z = z_lo and z = z_hi; written to
/// out[r * stride], one bound per block of `rows_per_block` rows when the prism is in front of
/// the sensor (else per row); `eps` is the prism's inflation (already in radius, z_lo, z_hi) and
/// the margin of the depth bounds; the depth bound starts `nearer_m` nearer still (the raw bound
/// with it). See compute_row_bounds. Real-time safe.
template <int Sides>
void prism_row_bounds(const Camera& camera, bool columns_increasing, bool rows_increasing, int width,
                      int height, const Iso3& sensor_from_local, double radius, double z_lo, double z_hi,
                      double eps, std::span<const float> raw_depth, int raw_depth_base, detail::RowBound* out,
                      std::size_t stride, int rows_per_block, double nearer_m = 0.0) noexcept {
  const float* col_x = camera.column_ray_x();
  const float* row_y = camera.row_ray_y();
  constexpr std::size_t kN = Sides;
  constexpr std::size_t kVertices = 2 * kN;
  // Vertex i < kN on the z_lo face, i + kN above it on the z_hi face; the circumradius makes the
  // polygon's sides tangent to the disk (the polygon contains it).
  std::array<Vec3, kVertices> p;
  for (std::size_t i = 0; i < kN; ++i) {
    const double x = radius * kPrismVertices<Sides>[i][0], y = radius * kPrismVertices<Sides>[i][1];
    p[i] = sensor_from_local * Vec3(x, y, z_lo);
    p[i + kN] = sensor_from_local * Vec3(x, y, z_hi);
  }
  // The prism's edges: the sides of both faces and the vertical edges.
  std::array<std::pair<std::size_t, std::size_t>, 3 * kN> edges;
  for (std::size_t i = 0; i < kN; ++i) {
    edges[i] = {i, (i + 1) % kN};
    edges[kN + i] = {kN + i, kN + (i + 1) % kN};
    edges[2 * kN + i] = {i, kN + i};
  }
  // With every vertex in front of the sensor, planes with ray_y outside the vertices' y/z range
  // leave all vertices on one side and miss the prism; blocks of rows are then safe.
  const bool in_front = std::all_of(p.begin(), p.end(), [](const Vec3& v) { return v.z() > 1e-6; });
  double ry_lo = -std::numeric_limits<double>::infinity(), ry_hi = -ry_lo;
  std::array<double, kVertices> slope{};  // vertex y/z
  if (in_front) {
    ry_lo = -ry_lo;
    ry_hi = -ry_hi;
    for (std::size_t i = 0; i < kVertices; ++i) {
      slope[i] = p[i].y() / p[i].z();
      ry_lo = std::min(ry_lo, slope[i]);
      ry_hi = std::max(ry_hi, slope[i]);
    }
  }
  const int block = in_front && rows_increasing ? rows_per_block : 1;
  for (int r0 = 0; r0 < height; r0 += block) {
    const int r1 = std::min(height - 1, r0 + block - 1);
    const double ry_a = static_cast<double>(row_y[r0]);
    const double ry_b = static_cast<double>(row_y[r1]);
    detail::RowBound b;  // empty
    double z0 = std::numeric_limits<double>::infinity(), z1 = -z0, t0 = z0, t1 = -z0;
    bool any = false, behind = false;
    const auto add = [&](const Vec3& v) {
      any = true;
      z0 = std::min(z0, v.z());
      z1 = std::max(z1, v.z());
      if (v.z() > 1e-6) {
        t0 = std::min(t0, v.x() / v.z());
        t1 = std::max(t1, v.x() / v.z());
      } else {
        behind = true;
      }
    };
    const auto slice = [&](double ry) {
      std::array<double, kVertices> sd;
      for (std::size_t i = 0; i < kVertices; ++i) sd[i] = p[i].y() - ry * p[i].z();
      for (std::size_t i = 0; i < kVertices; ++i) {
        if (sd[i] == 0.0) add(p[i]);
      }
      for (const auto& [i, j] : edges) {
        if ((sd[i] < 0.0 && sd[j] > 0.0) || (sd[i] > 0.0 && sd[j] < 0.0)) {
          add(p[i] + (sd[i] / (sd[i] - sd[j])) * (p[j] - p[i]));
        }
      }
    };
    if (!(ry_b < ry_lo || ry_a > ry_hi)) {
      slice(ry_a);
      if (r1 != r0) {
        slice(ry_b);
        for (std::size_t i = 0; i < kVertices; ++i) {
          if (slope[i] >= ry_a && slope[i] <= ry_b) add(p[i]);  // vertices inside the wedge
        }
      }
    }
    if (any) {
      // The float rounding of the bounds (< 1e-6 of them) is far inside eps.
      b.z_lo_m = static_cast<float>(z0 - eps - nearer_m);
      b.z_hi_m = static_cast<float>(z1 + eps);
      if (!raw_depth.empty()) {
        // The samples decoding into [z_lo, z_hi] (the pass's test: d >= z_lo && d <= z_hi):
        // from the first with depth >= z_lo to the last with depth <= z_hi.
        const auto first = std::lower_bound(raw_depth.begin(), raw_depth.end(), b.z_lo_m);
        const auto last = std::upper_bound(raw_depth.begin(), raw_depth.end(), b.z_hi_m);
        b.raw_lo = raw_depth_base + static_cast<int>(first - raw_depth.begin());
        b.raw_hi = raw_depth_base + static_cast<int>(last - raw_depth.begin()) - 1;
      }
      b.c0 = 0;
      b.c1 = width - 1;
      if (!behind && columns_increasing) {
        const double xlo = t0 - 1e-6 * (1.0 + std::abs(t0));
        const double xhi = t1 + 1e-6 * (1.0 + std::abs(t1));
        // First column with ray_x >= xlo, last with ray_x <= xhi, one column of margin each.
        const float* first = std::lower_bound(col_x, col_x + width, xlo,
                                              [](float v, double x) { return static_cast<double>(v) < x; });
        const float* last = std::upper_bound(col_x, col_x + width, xhi,
                                             [](double x, float v) { return x < static_cast<double>(v); });
        b.c0 = std::max(0, static_cast<int>(first - col_x) - 1);
        b.c1 = std::min(width - 1, static_cast<int>(last - col_x));
      }
    }
    for (int r = r0; r <= r1; ++r) out[static_cast<std::size_t>(r) * stride] = b;
  }
}

/// The SIMD pass's early-out bounds (detail::RowBound), for every row and cylinder.
///
/// Cylinder k's volume and sensing volume together are {0 < z < Kshp l_k, radial < max(SR, r_k)}
/// in its body frame (Section 2.3, Table 1 lines 5-9). We inflate that set by `eps` on every
/// side (far more than the float rounding of the pass's transform, ~1e-6 of the coordinates):
/// radius R = max(SR, r_k) + eps, -eps <= z <= Kshp l_k + eps; it lies in the prism over the
/// regular octagon circumscribing the disk of radius R (kCylinderPrismSides). Every pixel of image row
/// r lies on the plane {y = ray_y[r] z} (the pass computes p = d (ray_x[c], ray_y[r], 1)). For a
/// block of rows r0..r1 with increasing ray_y, the pixels lie in the wedge between the planes of
/// r0 and r1; prism and wedge intersect in a convex polytope whose vertices are the prism's
/// vertices inside the wedge and the crossings of its 24 edges with the two planes (with the
/// prism in front of the sensor, z > 0; otherwise blocks of one row, a single plane, whose slice
/// may extend behind the sensor). Its z range bounds the depth d and, when every vertex has
/// z > 0, its x/z range bounds ray_x[c] (x/z is linear-fractional, so its extremes over the
/// polytope are at vertices), hence the columns. A pixel outside either range is not in the
/// prism, so the pass's float evaluation cannot put it inside cylinder k or its sensing volume.
/// With hidden_depth_m > 0 (Occlusion::kConservative) the depth bound starts hidden_depth_m
/// nearer: a pixel is also tested at a point of its own ray up to that much behind its depth.
/// Real-time safe (no allocation).
void compute_row_bounds(const Camera& camera, bool columns_increasing, bool rows_increasing, int width,
                        int height, std::span<const CylinderPose> cylinders, const ClassifyParams& params,
                        double hidden_depth_m, float gate_max_m, std::span<const float> raw_depth,
                        int raw_depth_base, detail::RowBound* out) noexcept {
  for (std::size_t k = 0; k < cylinders.size(); ++k) {
    const CylinderPose& c = cylinders[k];
    const Iso3 sensor_from_cyl = c.cylinder_from_sensor.inverse();
    const double h = std::max(0.0, params.kshp * c.length_m);
    const double reach = std::max(params.sensing_range_m, c.radius_m);
    const double scale = sensor_from_cyl.translation().norm() + static_cast<double>(gate_max_m) + h + reach;
    const double eps = 1e-3 + 1e-4 * scale;
    const double rr = reach + eps;
    prism_row_bounds<kCylinderPrismSides>(camera, columns_increasing, rows_increasing, width, height,
                                          sensor_from_cyl, rr, -eps, h + eps, eps, raw_depth, raw_depth_base,
                                          out + k, kMaxCylinders, 8, hidden_depth_m);
  }
}

/// Rows per bound of a body capsule (a capsule covers few rows; each block costs about as much
/// as the vectors a looser bound lets through; callgrind, docs/performance.md).
constexpr int kBodyRowsPerBlock = 16;

/// The same for the body capsules: capsule j (padded radius R, length L), inflated by eps like a
/// cylinder's, lies in the prism (kBodyPrismSides: the box [-R - eps, R + eps]^2) over
/// -R - eps <= z <= L + R + eps of its frame. Real-time safe.
void compute_body_bounds(const Camera& camera, bool columns_increasing, bool rows_increasing, int width,
                         int height, std::span<const BodyCapsulePose> bodies, const ClassifyParams& params,
                         float gate_max_m, std::span<const float> raw_depth, int raw_depth_base,
                         detail::RowBound* out) noexcept {
  for (std::size_t j = 0; j < bodies.size(); ++j) {
    const BodyCapsulePose& b = bodies[j];
    const Iso3 sensor_from_cap = b.capsule_from_sensor.inverse();
    const double rad = b.radius_m + params.self_padding_m;
    const double len = std::max(0.0, b.length_m);
    const double scale = sensor_from_cap.translation().norm() + static_cast<double>(gate_max_m) + len + rad;
    const double eps = 1e-3 + 1e-4 * scale;
    const double rr = rad + eps;
    prism_row_bounds<kBodyPrismSides>(camera, columns_increasing, rows_increasing, width, height,
                                      sensor_from_cap, rr, -rr, len + rr, eps, raw_depth, raw_depth_base,
                                      out + j, kMaxBodyCapsules, kBodyRowsPerBlock);
  }
}

}  // namespace

ClassifyStatus Classifier::run(const std::uint16_t* raw, const float* metres, const Iso3& base_from_sensor,
                               std::span<const CylinderPose> cylinders,
                               std::span<const BodyCapsulePose> bodies, const ForceTable& table,
                               const ClassifyParams& params, ProximitySummary& summary, ClassifyImpl impl,
                               PixelOutputs outputs) noexcept {
  if (static_cast<int>(cylinders.size()) != num_cylinders_) return ClassifyStatus::kBadCylinderCount;
  if (bodies.size() > static_cast<std::size_t>(kMaxBodyCapsules)) return ClassifyStatus::kBadBodyCount;
  if (!finite_iso(base_from_sensor)) return ClassifyStatus::kBadPose;
  detail::KernelArgs a;
  a.raw = raw;
  a.in_width = sensor_width_;
  a.in_height = sensor_height_;
  a.decimate = decimate_;
  a.kinect11 = format_ == DepthFormat::kKinect11;
  a.lut = lut_.metres.data();
  a.lut_padded = lut_padded_.data();
  a.lut_lo = lut_finite_lo_;
  a.lut_hi = lut_finite_hi_;
  a.raw_valid_lo = raw_valid_lo_;
  a.raw_valid_hi = raw_valid_hi_;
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
  a.conservative = !a.paper && params.occlusion == Occlusion::kConservative;
  if (a.conservative) {
    if (!std::isfinite(params.occlusion_depth_m) || params.occlusion_depth_m < 0.0) {
      return ClassifyStatus::kBadPose;
    }
    a.occ_depth = static_cast<float>(params.occlusion_depth_m);
  }
  a.table = &table;
  a.depth = depth_.data();
  a.labels = reinterpret_cast<std::uint8_t*>(labels_.data());
  a.deciding = deciding_.data();
  a.store_pixels = outputs == PixelOutputs::kStore;
  a.row_depth = row_depth_.data();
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
  const double pad = params.self_padding_m;
  if (!bodies.empty() && (!std::isfinite(pad) || pad < 0.0)) return ClassifyStatus::kBadPose;
  a.num_body = static_cast<int>(bodies.size());
  for (int j = 0; j < a.num_body; ++j) {
    const BodyCapsulePose& b = bodies[static_cast<std::size_t>(j)];
    if (!finite_iso(b.capsule_from_sensor) || !std::isfinite(b.radius_m) || !std::isfinite(b.length_m) ||
        b.radius_m < 0.0 || b.length_m < 0.0) {
      return ClassifyStatus::kBadPose;
    }
    auto& bk = a.body[static_cast<std::size_t>(j)];
    const Eigen::Matrix<double, 3, 4> m = b.capsule_from_sensor.matrix().topRows<3>();
    for (int r = 0; r < 3; ++r) {
      for (int col = 0; col < 4; ++col)
        bk.m[static_cast<std::size_t>(r * 4 + col)] = static_cast<float>(m(r, col));
    }
    bk.length_m = static_cast<float>(b.length_m);
    const double rad = b.radius_m + pad;
    bk.radius2 = static_cast<float>(rad * rad);
  }

  // Per-row bounds of the sensing volumes (the SIMD pass's early-out; the scalar reference
  // evaluates every pixel, so the tests check that the bounds are conservative).
  if (impl == ClassifyImpl::kSimd) {
    compute_row_bounds(camera_, columns_increasing_, rows_increasing_, width_, height_, cylinders, params,
                       a.conservative ? static_cast<double>(a.occ_depth) : 0.0, gate_.max_m, raw_depth_,
                       raw_valid_lo_, row_bounds_.data());
    a.bounds = row_bounds_.data();
    if (a.num_body > 0) {
      compute_body_bounds(camera_, columns_increasing_, rows_increasing_, width_, height_, bodies, params,
                          gate_.max_m, raw_depth_, raw_valid_lo_, body_bounds_.data());
      a.body_bounds = body_bounds_.data();
    }
    for (std::size_t i = 0; i < force_pairs_.size(); ++i) {
      std::uint32_t lo = 0, hi = 0;
      std::memcpy(&lo, &table.value[i], sizeof(lo));
      std::memcpy(&hi, &table.value[i + 1], sizeof(hi));
      force_pairs_[i] = static_cast<std::int64_t>((static_cast<std::uint64_t>(hi) << 32) | lo);
    }
    a.force_pairs = force_pairs_.data();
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
  summary.hidden_points = static_cast<std::int32_t>(acc.hidden);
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
    p.hidden_points = static_cast<std::int32_t>(c.hidden);
    p.obstacle_area_m2 = c.area;
    p.min_distance_m = static_cast<double>(c.min_s);
    const auto mi = static_cast<std::size_t>(c.min_index);
    const Vec3f ps = camera_.unproject(static_cast<int>(mi / static_cast<std::size_t>(width_)),
                                       static_cast<int>(mi % static_cast<std::size_t>(width_)), c.min_depth);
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

int pose_body_capsules(const RobotModel& model, const LinkFrames& frames, const Iso3& sensor_from_base,
                       std::span<BodyCapsulePose> out) noexcept {
  const int n = std::min(model.num_capsules, static_cast<int>(out.size()));
  for (int i = 0; i < n; ++i) {
    const Capsule c = capsule_in_base(model, frames, i);
    const Vec3 a = sensor_from_base * c.a;
    const Vec3 axis = sensor_from_base.linear() * (c.b - c.a);
    const double len = axis.norm();
    // Sensor from capsule: origin at a, z along the segment.
    Iso3 sensor_from_cap = Iso3::Identity();
    if (len > 1e-9) {
      sensor_from_cap.linear() =
          Eigen::Quaterniond::FromTwoVectors(Vec3::UnitZ(), axis / len).toRotationMatrix();
    }
    sensor_from_cap.translation() = a;
    BodyCapsulePose& p = out[static_cast<std::size_t>(i)];
    p.capsule_from_sensor = sensor_from_cap.inverse();
    p.length_m = len > 1e-9 ? len : 0.0;
    p.radius_m = c.radius_m;
  }
  return n;
}

void pad_body_capsules_for_motion(const RobotModel& model, const LinkFrames& frames,
                                  const JointVec& qdot_rad_s, double latency_s,
                                  std::span<BodyCapsulePose> bodies) noexcept {
  const double t = std::isfinite(latency_s) ? std::max(0.0, latency_s) : 0.0;
  if (t == 0.0 || qdot_rad_s.size() != model.num_joints) return;
  const int n = std::min(model.num_capsules, static_cast<int>(bodies.size()));
  Jacobian3 j(3, model.num_joints);
  for (int i = 0; i < n; ++i) {
    const Capsule c = capsule_in_base(model, frames, i);
    const int link = model.capsules[static_cast<std::size_t>(i)].link;
    double speed = 0.0;
    for (const Vec3* p : {&c.a, &c.b}) {
      point_jacobian_translational(model, frames, link, *p, j);
      speed = std::max(speed, (j * qdot_rad_s).norm());
    }
    if (std::isfinite(speed)) bodies[static_cast<std::size_t>(i)].radius_m += speed * t;
  }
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
