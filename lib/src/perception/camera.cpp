// Camera model: ray tables of the paper's projection (Section 2.1) and of a pinhole.
#include "proxguard/perception/camera.hpp"

#include <cmath>
#include <numbers>
#include <string>

#include "proxguard/core/error.hpp"

namespace proxguard {

Camera::Camera(const CameraConfig& config, int sensor_width, int sensor_height, bool decimate) {
  if (sensor_width <= 0 || sensor_height <= 0) {
    throw ConfigError("sensor.width/height = " + std::to_string(sensor_width) + "x" +
                      std::to_string(sensor_height) + ": must be positive");
  }
  if (decimate && (sensor_width % 2 != 0 || sensor_height % 2 != 0)) {
    throw ConfigError("perception.decimate with sensor " + std::to_string(sensor_width) + "x" +
                      std::to_string(sensor_height) + ": width and height must be even");
  }
  width_ = decimate ? sensor_width / 2 : sensor_width;
  height_ = decimate ? sensor_height / 2 : sensor_height;
  if (config.model == CameraModelKind::kPaper) {
    if (!(config.fov_h_deg > 0.0 && config.fov_h_deg < 180.0) ||
        !(config.fov_v_deg > 0.0 && config.fov_v_deg < 180.0)) {
      throw ConfigError("sensor.camera.fov_h_deg/fov_v_deg = " + std::to_string(config.fov_h_deg) + "/" +
                        std::to_string(config.fov_v_deg) + ": must be in (0, 180)");
    }
    // Section 2.1: x = d u / w tan(phi_max), w = W/2, u from the image centre.
    const double deg = std::numbers::pi / 180.0;
    const double w = width_ / 2.0;
    const double h = height_ / 2.0;
    fx_ = w / std::tan(config.fov_h_deg / 2.0 * deg);
    fy_ = h / std::tan(config.fov_v_deg / 2.0 * deg);
    cx_ = w - 0.5;
    cy_ = h - 0.5;
  } else {
    if (!(config.fx > 0.0) || !(config.fy > 0.0) || !std::isfinite(config.cx) || !std::isfinite(config.cy)) {
      throw ConfigError("sensor.camera.fx/fy = " + std::to_string(config.fx) + "/" +
                        std::to_string(config.fy) + ": must be positive (cx, cy finite)");
    }
    // Intrinsics refer to the sensor resolution; decimated pixel c covers sensor columns 2c, 2c+1
    // (centre 2c + 0.5), hence c = (c_sensor - 0.5) / 2.
    const double s = decimate ? 0.5 : 1.0;
    fx_ = config.fx * s;
    fy_ = config.fy * s;
    cx_ = decimate ? (config.cx - 0.5) / 2.0 : config.cx;
    cy_ = decimate ? (config.cy - 0.5) / 2.0 : config.cy;
  }
  inv_ff_ = static_cast<float>(1.0 / (fx_ * fy_));
  col_x_.resize(static_cast<std::size_t>(width_));
  row_y_.resize(static_cast<std::size_t>(height_));
  for (int c = 0; c < width_; ++c) col_x_[static_cast<std::size_t>(c)] = static_cast<float>((c - cx_) / fx_);
  for (int r = 0; r < height_; ++r) row_y_[static_cast<std::size_t>(r)] = static_cast<float>((r - cy_) / fy_);
  const std::size_t n = static_cast<std::size_t>(width_) * static_cast<std::size_t>(height_);
  ray_x_.resize(n);
  ray_y_.resize(n);
  for (int r = 0; r < height_; ++r) {
    for (int c = 0; c < width_; ++c) {
      const std::size_t i =
          static_cast<std::size_t>(r) * static_cast<std::size_t>(width_) + static_cast<std::size_t>(c);
      ray_x_[i] = col_x_[static_cast<std::size_t>(c)];
      ray_y_[i] = row_y_[static_cast<std::size_t>(r)];
    }
  }
}

}  // namespace proxguard
