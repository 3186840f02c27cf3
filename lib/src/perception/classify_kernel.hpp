// Internal: the per-pixel arithmetic shared by the scalar reference and the SIMD pass (its
// row tails), and the arguments of one pass. Not a public header.
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <string>

#include "proxguard/core/types.hpp"
#include "proxguard/perception/classify.hpp"
#include "proxguard/perception/depth.hpp"
#include "proxguard/perception/force_law.hpp"
#include "proxguard/perception/proximity.hpp"

namespace proxguard::detail {

/// One cylinder in float, ready for the pass: p_cyl = M * p_sensor + t.
struct CylinderKernel {
  std::array<float, 12> m{};  ///< row-major 3x4: r00 r01 r02 t0 r10 r11 r12 t1 r20 r21 r22 t2
  float height_m = 0.0F;      ///< Kshp * l_k
  float radius_m = 0.0F;
  float radius2 = 0.0F;  ///< r_k^2
  float range2 = 0.0F;   ///< SR^2
};

/// One body capsule in float: p_cap = M * p_sensor + t; inside when
/// (x^2 + y^2) + e^2 < radius2, e = max(max(-z, z - length_m), 0).
struct BodyKernel {
  std::array<float, 12> m{};  ///< row-major 3x4, as CylinderKernel::m
  float length_m = 0.0F;
  float radius2 = 0.0F;  ///< (radius + padding)^2
};

/// Body-capsule test of one point (scalar; the SIMD pass evaluates the same operations).
inline bool inside_body(const BodyKernel& b, float x, float y, float z) noexcept {
  const auto& m = b.m;
  const float px = ((m[0] * x + m[1] * y) + m[2] * z) + m[3];
  const float py = ((m[4] * x + m[5] * y) + m[6] * z) + m[7];
  const float pz = ((m[8] * x + m[9] * y) + m[10] * z) + m[11];
  const float e = std::max(std::max(-pz, pz - b.length_m), 0.0F);
  return (px * px + py * py) + e * e < b.radius2;
}

/// Sums of one cylinder over the frame (cylinder frame), double.
struct CylinderAccum {
  std::int64_t manipulator = 0;
  std::int64_t obstacle = 0;
  std::int64_t hidden = 0;  ///< obstacle points whose measured point is outside the sensing volume
  double area = 0.0;        ///< sum of pixel areas
  double fsum = 0.0;        ///< sum of |f|
  double fdx = 0.0;         ///< sum of |f| px / radial (force = -(fdx, fdy, 0))
  double fdy = 0.0;
  double fpx = 0.0;  ///< sum of |f| px (centroid), likewise py, pz
  double fpy = 0.0;
  double fpz = 0.0;
  float min_s = std::numeric_limits<float>::infinity();
  std::int64_t min_index = -1;
  float min_depth = kInvalidDepth;  ///< depth of pixel min_index (the summary's min_point)
};

struct FrameAccum {
  std::array<std::int64_t, 4> counts{};  ///< by Label value
  std::int64_t hidden = 0;               ///< obstacle pixels whose measured point no sensing volume holds
  std::array<CylinderAccum, kMaxCylinders> cyl{};
};

struct KernelArgs {
  // input (exactly one of raw / depth_in)
  const std::uint16_t* raw = nullptr;  ///< sensor resolution
  int in_width = 0, in_height = 0;
  bool decimate = false;
  bool kinect11 = true;
  const float* lut = nullptr;  ///< KinectDepthLut::metres
  /// The same table with kLutPad entries of padding on both sides (lut_padded[kLutPad + v] ==
  /// lut[v]), for the SIMD decode's window lookups, and the raw range [lut_lo, lut_hi] on which
  /// the table is finite (kInvalidDepth outside it); lut_lo > lut_hi disables the windows.
  const float* lut_padded = nullptr;
  int lut_lo = 1, lut_hi = 0;
  /// decode_sample(v) is a valid depth exactly for v in [raw_valid_lo, raw_valid_hi] (u16
  /// values); raw_valid_lo > raw_valid_hi when the valid samples are not one interval. Lets the
  /// summary-only SIMD pass count invalid pixels from the raw frame without decoding them.
  int raw_valid_lo = 1, raw_valid_hi = 0;
  float scale = 0.0F;  ///< metres per count (mm / TUM)
  float gate_min = 0.5F, gate_max = 4.0F;
  // image
  int width = 0, height = 0;
  const float* col_x = nullptr;
  const float* row_y = nullptr;
  float inv_ff = 0.0F;
  // model
  int num_cyl = 0;
  bool paper = false;
  /// Occlusion::kConservative (union semantics only): a pixel that no cylinder or body capsule
  /// contains is tested, for each cylinder, at the point of its hidden segment [d, d + occ_depth]
  /// nearest to the cylinder's axis line (hidden_candidate()).
  bool conservative = false;
  float occ_depth = 0.0F;
  std::array<CylinderKernel, kMaxCylinders> cyl{};
  const ForceTable* table = nullptr;
  /// Entry i = (value[i], value[i + 1]) of *table as two floats (low word first), i < kSamples.
  const std::int64_t* force_pairs = nullptr;
  /// Per-row conservative bounds of each cylinder's sensing volume ([row * kMaxCylinders + k],
  /// see compute_row_bounds in classify.cpp); the SIMD pass labels vectors that lie outside
  /// every bound ignored/invalid without the cylinder arithmetic. Set for the SIMD pass only.
  const RowBound* bounds = nullptr;
  // self-filter body capsules
  int num_body = 0;
  std::array<BodyKernel, kMaxBodyCapsules> body{};
  /// Per-row conservative bounds of each body capsule ([row * kMaxBodyCapsules + j]); SIMD only.
  const RowBound* body_bounds = nullptr;
  // outputs
  float* depth = nullptr;  ///< decoded (written by the pass when raw != nullptr, else input)
  std::uint8_t* labels = nullptr;
  std::uint8_t* deciding = nullptr;
  /// false (PixelOutputs::kSummaryOnly): the pass writes no labels/deciding and, when raw !=
  /// nullptr, decodes each row into row_depth (width floats) instead of depth.
  bool store_pixels = true;
  float* row_depth = nullptr;
};

/// Padding of KernelArgs::lut_padded on each side (at least half the widest vector, 16 lanes).
inline constexpr int kLutPad = 16;

/// Gate exactly as DepthGate::apply.
inline float gate(const KernelArgs& a, float d) noexcept {
  return (d >= a.gate_min && d <= a.gate_max) ? d : kInvalidDepth;
}

/// Decode one sample (scalar): the same operations as decode_depth().
inline float decode_sample(const KernelArgs& a, std::uint16_t v) noexcept {
  if (a.kinect11) return a.lut[v < KinectDepthLut::kSize ? v : KinectDepthLut::kSize - 1];
  return gate(a, static_cast<float>(v) * a.scale);
}

/// Decode output pixel (r, c) from the raw frame, with the nearest-wins decimation.
inline float decode_pixel(const KernelArgs& a, int r, int c) noexcept {
  const auto w = static_cast<std::size_t>(a.in_width);
  if (!a.decimate)
    return decode_sample(a, a.raw[static_cast<std::size_t>(r) * w + static_cast<std::size_t>(c)]);
  const std::size_t i0 = static_cast<std::size_t>(2 * r) * w + static_cast<std::size_t>(2 * c);
  const float p = std::fmin(decode_sample(a, a.raw[i0]), decode_sample(a, a.raw[i0 + 1]));
  const float q = std::fmin(decode_sample(a, a.raw[i0 + w]), decode_sample(a, a.raw[i0 + w + 1]));
  return std::fmin(p, q);
}

/// Smallest radial distance a hidden candidate divides by (its force direction): a candidate on
/// the axis itself pushes along the cylinder frame's x axis scaled by 1/kMinRadial (finite).
inline constexpr float kMinRadial = 1e-6F;

/// The hidden candidate of a pixel for one cylinder (Occlusion::kConservative): the pixel's
/// ray is p(t) = t (rx, ry, 1) in the sensor frame, its measured point p(d) is (px, py, pz) in
/// the cylinder frame (squared radial distance r2), and its direction there is
/// (mx, my, mz) = M (rx, ry, 1). The squared radial distance along the ray is a convex
/// quadratic in t, least at t* = -(mx t0 + my t1) / (mx^2 + my^2); the candidate is the ray's
/// point at t_c = min(max(t*, d), d + occ_depth), the point of the hidden segment nearest to
/// the axis line (t* undefined, a ray parallel to the axis: t_c = d, or d + occ_depth when
/// t* = +inf). When that point lies within the radius, the segment enters the cylinder: the
/// candidate is the entry point instead, t_c = d + (-b - sqrt(b^2 - a c)) / a with
/// a = mx^2 + my^2, b = px mx + py my, c = r2 - radius^2 (clamped to >= d), the hidden point
/// nearest to the arm's surface, with a defined direction towards the axis. Writes the
/// candidate (qx, qy, qz) and its squared radial distance q2 and returns t_c. The SIMD pass
/// evaluates the same operations in the same order.
inline float hidden_candidate(const CylinderKernel& ck, float d, float occ_depth, float rx, float ry,
                              float px, float py, float pz, float r2, float& qx, float& qy, float& qz,
                              float& q2) noexcept {
  const auto& m = ck.m;
  const float mx = (m[0] * rx + m[1] * ry) + m[2];
  const float my = (m[4] * rx + m[5] * ry) + m[6];
  const float mz = (m[8] * rx + m[9] * ry) + m[10];
  const float a = mx * mx + my * my;
  const float ts = -(mx * m[3] + my * m[7]) / a;
  float tc = ts > d ? ts : d;  // NaN: d
  const float t_max = d + occ_depth;
  tc = tc < t_max ? tc : t_max;
  float dt = tc - d;
  qx = px + dt * mx;
  qy = py + dt * my;
  q2 = qx * qx + qy * qy;
  if (q2 < ck.radius2) {
    const float b = px * mx + py * my;
    const float c = r2 - ck.radius2;
    const float disc = b * b - a * c;
    float e = (-b - std::sqrt(disc > 0.0F ? disc : 0.0F)) / a;
    e = e > 0.0F ? e : 0.0F;  // NaN (a = 0): 0
    dt = e;
    tc = d + e;
    qx = px + dt * mx;
    qy = py + dt * my;
    q2 = qx * qx + qy * qy;
  }
  qz = pz + dt * mz;
  return tc;
}

/// Eq. 1 table lookup, the same operations as ForceTable::lookup.
inline float force_lookup(const ForceTable& t, float s) noexcept { return t.lookup(s); }

/// Classify one pixel (scalar reference) and accumulate. `index` = row-major pixel index.
inline void classify_pixel(const KernelArgs& a, FrameAccum& acc, std::size_t index, float d, float rx,
                           float ry) noexcept {
  if (!(d < kInvalidDepth)) {
    if (a.store_pixels) {
      a.labels[index] = static_cast<std::uint8_t>(Label::kInvalid);
      a.deciding[index] = kNoCylinder;
    }
    ++acc.counts[static_cast<std::size_t>(Label::kInvalid)];
    return;
  }
  const float x = d * rx;
  const float y = d * ry;
  const float z = d;
  std::array<float, kMaxCylinders> px{}, py{}, pz{}, r2{};
  std::array<bool, kMaxCylinders> inside{}, near{};
  std::array<float, kMaxCylinders> qd{};              // conservative: the candidate's depth t_c
  std::array<bool, kMaxCylinders> near_seen{};        // conservative: the measured point is near
  std::array<float, kMaxCylinders> sx{}, sy{}, sz{};  // the measured point (centroid sums)
  for (int k = 0; k < a.num_cyl; ++k) {
    const auto& m = a.cyl[static_cast<std::size_t>(k)].m;
    const auto ku = static_cast<std::size_t>(k);
    // Section 2.3: transform into the body frame of cylinder k.
    px[ku] = ((m[0] * x + m[1] * y) + m[2] * z) + m[3];
    py[ku] = ((m[4] * x + m[5] * y) + m[6] * z) + m[7];
    pz[ku] = ((m[8] * x + m[9] * y) + m[10] * z) + m[11];
    r2[ku] = px[ku] * px[ku] + py[ku] * py[ku];
    const bool band = pz[ku] > 0.0F && pz[ku] < a.cyl[ku].height_m;  // Table 1 line 5
    inside[ku] = band && r2[ku] < a.cyl[ku].radius2;                 // line 7
    near[ku] = band && !inside[ku] && r2[ku] < a.cyl[ku].range2;     // line 9
    if (a.conservative) {
      // A hidden candidate in the sensing volume replaces the measured point for the force and
      // the distance; `inside` (manipulator) stays the measured point's.
      near_seen[ku] = near[ku];
      sx[ku] = px[ku];
      sy[ku] = py[ku];
      sz[ku] = pz[ku];
      float qx = 0.0F, qy = 0.0F, qz = 0.0F, q2 = 0.0F;
      const float tc =
          hidden_candidate(a.cyl[ku], d, a.occ_depth, rx, ry, px[ku], py[ku], pz[ku], r2[ku], qx, qy, qz, q2);
      qd[ku] = d;
      if ((qz > 0.0F && qz < a.cyl[ku].height_m) && q2 < a.cyl[ku].range2) {
        qd[ku] = tc;
        px[ku] = qx;
        py[ku] = qy;
        pz[ku] = qz;
        r2[ku] = q2;
        near[ku] = true;
      }  // else a measured point in the sensing volume stays what pushes
    }
  }
  Label label = Label::kIgnored;
  std::uint8_t decider = kNoCylinder;
  if (a.paper) {
    // Table 2: classify_points with each cylinder in turn (Table 1).
    for (int k = 0; k < a.num_cyl; ++k) {
      const auto ku = static_cast<std::size_t>(k);
      const bool band = pz[ku] > 0.0F && pz[ku] < a.cyl[ku].height_m;
      if ((label == Label::kIgnored || label == Label::kObstacle) && band) {  // line 3 and 5
        label = inside[ku] ? Label::kManipulator : (near[ku] ? Label::kObstacle : Label::kIgnored);
        decider = (inside[ku] || near[ku]) ? static_cast<std::uint8_t>(k) : kNoCylinder;
      }
    }
  } else {
    for (int k = a.num_cyl - 1; k >= 0; --k) {
      if (inside[static_cast<std::size_t>(k)]) {
        label = Label::kManipulator;
        decider = static_cast<std::uint8_t>(k);
      }
    }
    if (label != Label::kManipulator) {
      for (int k = a.num_cyl - 1; k >= 0; --k) {
        if (near[static_cast<std::size_t>(k)]) {
          label = Label::kObstacle;
          decider = static_cast<std::uint8_t>(k);
        }
      }
    }
  }
  // Self-filter: a point inside a padded body capsule is manipulator whatever the cylinders say.
  if (label != Label::kManipulator) {
    for (int j = 0; j < a.num_body; ++j) {
      if (inside_body(a.body[static_cast<std::size_t>(j)], x, y, z)) {
        label = Label::kManipulator;
        decider = kBodyCapsule;
        break;
      }
    }
  }
  if (a.store_pixels) {
    a.labels[index] = static_cast<std::uint8_t>(label);
    a.deciding[index] = decider;
  }
  ++acc.counts[static_cast<std::size_t>(label)];
  if (label == Label::kManipulator && decider < kMaxCylinders) ++acc.cyl[decider].manipulator;
  if (label != Label::kObstacle) return;
  if (a.conservative) {
    bool seen = false;
    for (int k = 0; k < a.num_cyl; ++k) seen = seen || near_seen[static_cast<std::size_t>(k)];
    if (!seen) ++acc.hidden;
  }
  for (int k = 0; k < a.num_cyl; ++k) {
    const auto ku = static_cast<std::size_t>(k);
    if (!near[ku]) continue;
    const float dk = a.conservative ? qd[ku] : d;  // depth of the point that pushes
    const float area = (dk * dk) * a.inv_ff;
    const float radial = std::sqrt(r2[ku]);
    float s = radial - a.cyl[ku].radius_m;  // surface distance
    // A hidden segment that reaches into the cylinder may touch the arm: distance 0.
    if (a.conservative && !(s > 0.0F)) s = 0.0F;
    const float f = area * force_lookup(*a.table, s);  // eq. 1, area-weighted
    const float g = f / (a.conservative && radial < kMinRadial ? kMinRadial : radial);
    auto& c = acc.cyl[ku];
    ++c.obstacle;
    if (a.conservative && !near_seen[ku]) ++c.hidden;
    c.area += static_cast<double>(area);
    c.fsum += static_cast<double>(f);
    c.fdx += static_cast<double>(g * px[ku]);
    c.fdy += static_cast<double>(g * py[ku]);
    // The obstacle centroid and the application point: where the pixel's obstacle is seen.
    c.fpx += static_cast<double>(f * (a.conservative ? sx[ku] : px[ku]));
    c.fpy += static_cast<double>(f * (a.conservative ? sy[ku] : py[ku]));
    c.fpz += static_cast<double>(f * (a.conservative ? sz[ku] : pz[ku]));
    if (s < c.min_s) {
      c.min_s = s;
      c.min_index = static_cast<std::int64_t>(index);
      c.min_depth = dk;
    }
  }
}

/// The scalar reference pass over all rows: decode (when a.raw) and classify_pixel().
inline void classify_scalar_rows(const KernelArgs& a, FrameAccum& acc) noexcept {
  for (int r = 0; r < a.height; ++r) {
    const float ry = a.row_y[r];
    for (int c = 0; c < a.width; ++c) {
      const std::size_t i =
          static_cast<std::size_t>(r) * static_cast<std::size_t>(a.width) + static_cast<std::size_t>(c);
      float d = 0.0F;
      if (a.raw == nullptr) {
        d = a.depth[i];
      } else {
        d = decode_pixel(a, r, c);
        if (a.store_pixels) a.depth[i] = d;
      }
      classify_pixel(a, acc, i, d, a.col_x[c], ry);
    }
  }
}

/// SIMD pass (classify_simd.cpp): decode (when a.raw) + classify every row with compiled
/// target `target` (an index from best_simd_target() / find_simd_target()).
void classify_simd(const KernelArgs& a, FrameAccum& acc, int target) noexcept;
/// Index of the best compiled target this CPU supports (CPUID). Real-time safe.
int best_simd_target() noexcept;
/// Index of the named target when compiled and supported, else -1.
int find_simd_target(const std::string& name) noexcept;
const char* simd_target_name(int target) noexcept;

}  // namespace proxguard::detail
