// Classification of depth pixels against the cylinder approximation of the arm (Section 2.3,
// Tables 1 and 2; perception.classification kUnion or kPaper) and, in the same pass, the
// per-cylinder proximity summary the controller needs (eq. 1: area-weighted repulsive forces
// from a tabulated force law, with speckle rejection).
// Two implementations, scalar and SIMD (each Classifier picks the best compiled target at
// construction; no global state), give identical labels and minimum distances; the force sums
// differ only by summation order.
// Real-time safety: construction allocates every buffer (not real-time safe; throws
// ConfigError); classify() is real-time safe. The Classifier owns its buffers and a copy of the
// camera; the spans it returns point into those buffers (valid while the Classifier lives, their
// contents replaced by the next classify() with PixelOutputs::kStore).
// Semantics and numerics: docs/perception.md, "Classification (Section 2.3, Tables 1 and 2)",
// "Proximity summary (eq. 1)" and "Scalar and SIMD paths".
#pragma once

#include <cstddef>
#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "proxguard/config/config.hpp"
#include "proxguard/core/types.hpp"
#include "proxguard/model/robot.hpp"
#include "proxguard/perception/camera.hpp"
#include "proxguard/perception/depth.hpp"
#include "proxguard/perception/force_law.hpp"
#include "proxguard/perception/proximity.hpp"

namespace proxguard {

namespace detail {
/// Conservative bound of one cylinder's sensing volume on one image row (the SIMD pass's
/// early-out; see Classifier::run): a pixel of the row whose depth lies outside [z_lo_m, z_hi_m]
/// or whose column lies outside [c0, c1] is in neither the cylinder nor its sensing volume.
/// Empty when c0 > c1. [raw_lo, raw_hi] holds every raw sample that decodes into
/// [z_lo_m, z_hi_m] (all samples when the decode is not monotonic).
struct RowBound {
  float z_lo_m = 0.0F;
  float z_hi_m = -1.0F;
  std::int32_t c0 = 0;
  std::int32_t c1 = -1;
  std::int32_t raw_lo = 0;
  std::int32_t raw_hi = 65535;
};
}  // namespace detail

/// One cylinder of the approximation, posed for this frame.
struct CylinderPose {
  Iso3 cylinder_from_sensor = Iso3::Identity();  ///< maps sensor-frame points into the cylinder frame
  double radius_m = 0.1;
  double length_m = 0.0;  ///< before Kshp
};

/// Most body capsules one classify() call takes (RobotModel::capsules).
inline constexpr int kMaxBodyCapsules = kMaxCapsules;

/// One capsule of the robot's true body (the self-filter), posed for this frame: the points
/// within radius_m + ClassifyParams::self_padding_m of the segment 0 <= z <= length_m on the z
/// axis of the capsule frame. A valid pixel inside it is labelled manipulator whatever the
/// cylinders say, and contributes no obstacle point or force.
struct BodyCapsulePose {
  Iso3 capsule_from_sensor = Iso3::Identity();  ///< maps sensor-frame points into the capsule frame
  double length_m = 0.0;                        ///< segment length (0 = a sphere)
  double radius_m = 0.05;                       ///< unpadded
};

/// The per-frame parameters (kshp, sensing_range_m and the speckle limits may change at run
/// time; the daemon reads semantics and self_padding_m at start).
struct ClassifyParams {
  Classification semantics = Classification::kUnion;
  double kshp = 1.2;              ///< Kshp >= 1
  double sensing_range_m = 0.45;  ///< SR, from the cylinder axis
  int min_obstacle_points = 8;
  double min_obstacle_area_m2 = 0.0;
  double self_padding_m = 0.03;  ///< added to every body capsule's radius (>= 0)
  /// kConservative (with kUnion only; kPaper ignores it): the hidden segment of each pixel's ray
  /// behind its measured surface, of depth occlusion_depth_m, may be occupied (Occlusion).
  Occlusion occlusion = Occlusion::kIgnore;
  double occlusion_depth_m = 0.3;  ///< tau, metres (>= 0, finite)
  static ClassifyParams from(const PerceptionConfig& p) noexcept {
    return {p.classification,       p.kshp,           p.sensing_range_m, p.min_obstacle_points,
            p.min_obstacle_area_m2, p.self_padding_m, p.occlusion,       p.occlusion_depth_m};
  }
};

/// The body capsules of `model` at `frames` for the self-filter, in the sensor frame given by
/// `sensor_from_base`: out[i] is capsule i (capsule_in_base) with its frame's z axis along the
/// segment (a sphere's frame is unrotated). Writes min(model.num_capsules, out.size()) entries
/// and returns that count. Real-time safe (no allocation).
int pose_body_capsules(const RobotModel& model, const LinkFrames& frames, const Iso3& sensor_from_base,
                       std::span<BodyCapsulePose> out) noexcept;

/// Motion padding of posed body capsules (out[i] from pose_body_capsules() at `frames`): capsule
/// i's radius grows by the larger speed of its segment's two end points (|J_v(p) qdot|, the
/// speed of its link there) times `latency_s` (clamped to >= 0), the time its link may have
/// moved between the joint state and the classification. Writes min(model.num_capsules,
/// bodies.size()) entries; qdot_rad_s has model.num_joints entries. Real-time safe.
void pad_body_capsules_for_motion(const RobotModel& model, const LinkFrames& frames,
                                  const JointVec& qdot_rad_s, double latency_s,
                                  std::span<BodyCapsulePose> bodies) noexcept;

enum class ClassifyImpl { kScalar, kSimd };

/// What a classify() call writes besides the summary.
///  - kStore: the per-pixel outputs (depth_m(), labels(), deciding_cylinder()) of this frame.
///  - kSummaryOnly: the summary only; the per-pixel outputs are left unspecified (the SIMD
///    pass decodes each row into a one-row buffer and stores no labels). The summary is the
///    same, bit for bit, as with kStore. The daemon classifies every frame this way and asks
///    for kStore only for a `proxguardctl snapshot`: the 6 bytes per pixel of outputs (1.8 MB
///    at 640x480, more than L2) would be most of the pass's memory traffic.
enum class PixelOutputs { kStore, kSummaryOnly };

/// Status of a classify() call (real-time code returns codes, never throws).
enum class ClassifyStatus { kOk, kBadFrameSize, kBadCylinderCount, kBadPose, kBadBodyCount };

/// Name of the best SIMD target compiled in and supported by this CPU ("AVX3" = AVX-512,
/// "AVX2", "SSE4", "SSSE3", "SCALAR"), as every Classifier chooses it at construction.
/// Real-time safe (CPUID only).
[[nodiscard]] const char* simd_target_name();

/// All compiled targets this CPU supports, best first. Not real-time safe (allocates).
[[nodiscard]] std::vector<std::string> simd_targets();

/// Sized at construction (sensor resolution, camera, decimation, format, gate, cylinder count):
/// every buffer is preallocated there (not real-time safe; throws ConfigError). classify() is
/// real-time safe: no allocation, no exceptions, no locks.
class Classifier {
 public:
  Classifier(const Camera& camera, int sensor_width, int sensor_height, bool decimate, DepthFormat format,
             const DepthGate& gate, int num_cylinders);

  /// Decode a 16-bit frame (sensor resolution, format given at construction), classify, fill
  /// `summary`. `base_from_sensor` is sensor.pose; `cylinders` has num_cylinders() entries;
  /// `bodies` (at most kMaxBodyCapsules, else kBadBodyCount) are the self-filter's body
  /// capsules (empty: no self-filter). `outputs`: see PixelOutputs. Real-time safe.
  ClassifyStatus classify(std::span<const std::uint16_t> frame, const Iso3& base_from_sensor,
                          std::span<const CylinderPose> cylinders, std::span<const BodyCapsulePose> bodies,
                          const ForceTable& table, const ClassifyParams& params, ProximitySummary& summary,
                          ClassifyImpl impl = ClassifyImpl::kSimd,
                          PixelOutputs outputs = PixelOutputs::kStore) noexcept;
  /// The same without body capsules. Real-time safe.
  ClassifyStatus classify(std::span<const std::uint16_t> frame, const Iso3& base_from_sensor,
                          std::span<const CylinderPose> cylinders, const ForceTable& table,
                          const ClassifyParams& params, ProximitySummary& summary,
                          ClassifyImpl impl = ClassifyImpl::kSimd,
                          PixelOutputs outputs = PixelOutputs::kStore) noexcept {
    return classify(frame, base_from_sensor, cylinders, {}, table, params, summary, impl, outputs);
  }

  /// Same for a frame already in metres (NaN or 0 = missing; decoded by the scalar code into
  /// depth_m(), which is therefore written with either PixelOutputs). Real-time safe.
  ClassifyStatus classify_m(std::span<const float> frame_m, const Iso3& base_from_sensor,
                            std::span<const CylinderPose> cylinders, std::span<const BodyCapsulePose> bodies,
                            const ForceTable& table, const ClassifyParams& params, ProximitySummary& summary,
                            ClassifyImpl impl = ClassifyImpl::kSimd,
                            PixelOutputs outputs = PixelOutputs::kStore) noexcept;
  /// The same without body capsules. Real-time safe.
  ClassifyStatus classify_m(std::span<const float> frame_m, const Iso3& base_from_sensor,
                            std::span<const CylinderPose> cylinders, const ForceTable& table,
                            const ClassifyParams& params, ProximitySummary& summary,
                            ClassifyImpl impl = ClassifyImpl::kSimd,
                            PixelOutputs outputs = PixelOutputs::kStore) noexcept {
    return classify_m(frame_m, base_from_sensor, cylinders, {}, table, params, summary, impl, outputs);
  }

  [[nodiscard]] int width() const noexcept { return width_; }  ///< after decimation
  [[nodiscard]] int height() const noexcept { return height_; }
  [[nodiscard]] std::size_t pixels() const noexcept { return depth_.size(); }
  [[nodiscard]] int num_cylinders() const noexcept { return num_cylinders_; }
  [[nodiscard]] const Camera& camera() const noexcept { return camera_; }
  /// The SIMD target ClassifyImpl::kSimd runs (the CPU's best unless set_simd_target()).
  [[nodiscard]] const char* simd_target() const noexcept;
  /// Run the SIMD pass with the named target from simd_targets() (tests, bench); "" = the
  /// CPU's best. Returns false (and changes nothing) for an unknown or unsupported name.
  /// Not real-time safe.
  bool set_simd_target(const std::string& name);
  /// Results of the last classify() with PixelOutputs::kStore, row-major, width() x height()
  /// (unspecified after a kSummaryOnly call).
  [[nodiscard]] std::span<const float> depth_m() const noexcept { return depth_; }  ///< kInvalidDepth = none
  [[nodiscard]] std::span<const Label> labels() const noexcept { return labels_; }
  [[nodiscard]] std::span<const std::uint8_t> deciding_cylinder() const noexcept { return deciding_; }

  /// Base-frame points of the last frame classified with PixelOutputs::kStore (x, y, z
  /// interleaved, 3 * pixels() floats; NaN where invalid). Not on the hot path, but real-time safe (writes
  /// into the caller's buffer).
  void base_points(const Iso3& base_from_sensor, std::span<float> xyz) const noexcept;

 private:
  ClassifyStatus run(const std::uint16_t* raw, const float* metres, const Iso3& base_from_sensor,
                     std::span<const CylinderPose> cylinders, std::span<const BodyCapsulePose> bodies,
                     const ForceTable& table, const ClassifyParams& params, ProximitySummary& summary,
                     ClassifyImpl impl, PixelOutputs outputs) noexcept;

  Camera camera_;  ///< copy (ray tables of the decoded image)
  int sensor_width_, sensor_height_;
  bool decimate_;
  DepthFormat format_;
  DepthGate gate_;
  KinectDepthLut lut_;
  int width_, height_;
  int num_cylinders_;
  int simd_target_;
  std::vector<float> depth_;
  std::vector<Label> labels_;
  std::vector<std::uint8_t> deciding_;
  std::vector<float> row_depth_;   ///< one decoded row (PixelOutputs::kSummaryOnly)
  std::vector<float> lut_padded_;  ///< lut_ with kLutPad entries before and after (SIMD decode windows)
  int lut_finite_lo_ = 1, lut_finite_hi_ = 0;  ///< lut_ is finite exactly on [lo, hi] (else lo > hi)
  int raw_valid_lo_ = 1, raw_valid_hi_ = 0;    ///< raw samples decoding to a valid depth (else lo > hi)
  /// Decoded depth of raw sample raw_valid_lo_ + i, when non-decreasing (else empty).
  std::vector<float> raw_depth_;
  std::vector<std::int64_t> force_pairs_;      ///< (value[i], value[i + 1]) of the call's force table
  std::vector<detail::RowBound> row_bounds_;   ///< height() x kMaxCylinders, rewritten per frame
  std::vector<detail::RowBound> body_bounds_;  ///< height() x kMaxBodyCapsules, rewritten per frame
  bool columns_increasing_ = false;            ///< column ray table strictly increasing
  bool rows_increasing_ = false;               ///< row ray table strictly increasing
};

}  // namespace proxguard
