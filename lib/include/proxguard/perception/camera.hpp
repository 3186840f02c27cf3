// Camera model (Section 2.1 of the paper, Figure 2): pixel + depth -> point in the sensor
// optical frame (x right, y down, z along the view, metres; depth d along the optical axis).
// Two separable models: kPaper (default), x = d u / w tan(phi_max), y = d v / h tan(psi_max)
// (similar triangles), and kPinhole with intrinsics at 640x480, scaled when decimated.
// Real-time safety: the ray tables are computed once at construction (allocates; not
// real-time safe); every accessor is real-time safe. A Camera owns its tables (copyable).
// Conventions: docs/perception.md, "Camera (Section 2.1)".
#pragma once

#include <cstddef>
#include <vector>

#include "proxguard/config/config.hpp"
#include "proxguard/core/types.hpp"

namespace proxguard {

class Camera {
 public:
  /// `sensor_width/height`: the sensor's resolution (what the intrinsics refer to);
  /// `decimate`: the image the camera describes is the 2x2-decimated one. Throws ConfigError
  /// for non-positive sizes, odd sizes with decimation, non-positive focal lengths or a field
  /// of view outside (0, 180) degrees.
  Camera(const CameraConfig& config, int sensor_width, int sensor_height, bool decimate);

  [[nodiscard]] int width() const noexcept { return width_; }
  [[nodiscard]] int height() const noexcept { return height_; }
  [[nodiscard]] std::size_t pixels() const noexcept { return ray_x_.size(); }
  /// Effective pinhole parameters at width() x height().
  [[nodiscard]] double fx() const noexcept { return fx_; }
  [[nodiscard]] double fy() const noexcept { return fy_; }
  [[nodiscard]] double cx() const noexcept { return cx_; }
  [[nodiscard]] double cy() const noexcept { return cy_; }

  /// Per-pixel ray tables, structure of arrays, row-major: x/z and y/z of pixel (r, c).
  [[nodiscard]] const float* ray_x() const noexcept { return ray_x_.data(); }
  [[nodiscard]] const float* ray_y() const noexcept { return ray_y_.data(); }
  /// The separable factors: x/z of column c (width() entries), y/z of row r (height() entries).
  [[nodiscard]] const float* column_ray_x() const noexcept { return col_x_.data(); }
  [[nodiscard]] const float* row_ray_y() const noexcept { return row_y_.data(); }

  /// Point in the sensor frame of pixel (row, col) at depth d (float arithmetic exactly as the
  /// classification pass: x = d * ray_x, y = d * ray_y, z = d). Real-time safe.
  [[nodiscard]] Vec3f unproject(int row, int col, float depth_m) const noexcept {
    const std::size_t i =
        static_cast<std::size_t>(row) * static_cast<std::size_t>(width_) + static_cast<std::size_t>(col);
    return {depth_m * ray_x_[i], depth_m * ray_y_[i], depth_m};
  }

  /// 1 / (fx * fy): the surface area a pixel covers at depth d is d^2 / (fx * fy) (square
  /// metres, for a surface facing the sensor). Real-time safe.
  [[nodiscard]] float inv_focal_product() const noexcept { return inv_ff_; }
  [[nodiscard]] float pixel_area_m2(float depth_m) const noexcept { return depth_m * depth_m * inv_ff_; }

 private:
  int width_ = 0;
  int height_ = 0;
  double fx_ = 0.0, fy_ = 0.0, cx_ = 0.0, cy_ = 0.0;
  float inv_ff_ = 0.0F;
  std::vector<float> ray_x_, ray_y_, col_x_, row_y_;
};

}  // namespace proxguard
