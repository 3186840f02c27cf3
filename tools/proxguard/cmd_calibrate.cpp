// proxguard calibrate --depth FILE [--config FILE] [--format auto|kinect11|mm|tum] [--out-png FILE]
//   [--set KEY=VALUE ...] [--threshold-m T] [--iterations N] [--seed S] [--plane-height-m H]
//   [--max-angle-deg A] [--any-plane]
// Fits the floor or table plane (RANSAC) and prints the sensor's roll, pitch and height above it
// as a YAML snippet for sensor.pose (the paper aligns the sensor on Figure 7's magenta plane).
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include "cli.hpp"
#include "commands.hpp"
#include "proxguard/config/config.hpp"
#include "proxguard/core/error.hpp"
#include "proxguard/model/robot.hpp"
#include "proxguard/perception/calibrate.hpp"
#include "proxguard/perception/camera.hpp"
#include "proxguard/perception/depth.hpp"
#include "proxguard/perception/depth_io.hpp"

namespace proxguard::tool {

namespace {

int usage() {
  std::fprintf(
      stderr,
      "usage: proxguard calibrate --depth FILE [--config FILE] [--format auto|kinect11|mm|tum]\n"
      "         [--out-png FILE] [--set KEY=VALUE ...] [--threshold-m T] [--iterations N] [--seed S]\n"
      "         [--plane-height-m H] [--max-angle-deg A] [--any-plane]\n"
      "  Fits the dominant plane (with --config: the plane within --max-angle-deg, default 30, of\n"
      "  horizontal as predicted by sensor.pose, unless --any-plane) and prints sensor.pose with\n"
      "  the sensor's roll, pitch and height above it (plus --plane-height-m); yaw, x and y are\n"
      "  not observable from a plane and are kept from --config (else 0).\n");
  return 2;
}

double parse_double(const std::string& name, const std::string& text) {
  const auto v = parse_number_list(name, text);
  if (v.size() != 1) throw InputError(name + " " + text + ": must be one number");
  return v[0];
}

}  // namespace

int cmd_calibrate(int argc, char** argv) {
  std::string depth_file, config_file, out_png;
  DepthFileFormat format = DepthFileFormat::kAuto;
  std::vector<Override> overrides;
  PlaneFitOptions options;
  double plane_height_m = 0.0;
  bool any_plane = false;
  try {
    for (int i = 1; i < argc; ++i) {
      const std::string a = argv[i];
      const bool has_value = i + 1 < argc;
      if (a == "--depth" && has_value) {
        depth_file = argv[++i];
      } else if (a == "--config" && has_value) {
        config_file = argv[++i];
      } else if (a == "--format" && has_value) {
        format = parse_depth_file_format(argv[++i], "--format");
      } else if (a == "--out-png" && has_value) {
        out_png = argv[++i];
      } else if (a == "--set" && has_value) {
        overrides.push_back(parse_override(argv[++i]));
      } else if (a == "--threshold-m" && has_value) {
        options.inlier_threshold_m = parse_double("--threshold-m", argv[++i]);
        if (!(options.inlier_threshold_m > 0.0)) throw InputError("--threshold-m: must be > 0");
      } else if (a == "--iterations" && has_value) {
        const double v = parse_double("--iterations", argv[++i]);
        if (!(v >= 1.0 && v <= 1e7) || v != std::floor(v))
          throw InputError("--iterations: must be an integer 1..1e7");
        options.iterations = static_cast<int>(v);
      } else if (a == "--seed" && has_value) {
        const double v = parse_double("--seed", argv[++i]);
        if (!(v >= 0.0 && v < 9e15) || v != std::floor(v))
          throw InputError("--seed: must be a non-negative integer");
        options.seed = static_cast<std::uint64_t>(v);
      } else if (a == "--plane-height-m" && has_value) {
        plane_height_m = parse_double("--plane-height-m", argv[++i]);
      } else if (a == "--max-angle-deg" && has_value) {
        options.max_angle_deg = parse_double("--max-angle-deg", argv[++i]);
        if (!(options.max_angle_deg > 0.0 && options.max_angle_deg <= 90.0))
          throw InputError("--max-angle-deg: must be in (0, 90]");
      } else if (a == "--any-plane") {
        any_plane = true;
      } else if (a == "--help" || a == "-h") {
        usage();
        return 0;
      } else {
        std::fprintf(stderr, "proxguard calibrate: unexpected argument '%s'\n", a.c_str());
        return usage();
      }
    }
  } catch (const InputError& e) {
    std::fprintf(stderr, "proxguard calibrate: %s\n", e.what());
    return 1;
  } catch (const ConfigError& e) {
    std::fprintf(stderr, "proxguard calibrate: %s\n", e.what());
    return 1;
  }
  if (depth_file.empty()) {
    std::fprintf(stderr, "proxguard calibrate: --depth FILE is required\n");
    return usage();
  }

  Config cfg;
  DepthImage img;
  try {
    cfg = load_config_or_defaults(config_file, overrides, ".");
    img = read_depth_file(depth_file, format);
  } catch (const Error& e) {
    std::fprintf(stderr, "proxguard calibrate: %s\n", e.what());
    return 1;
  }

  // Decode at full resolution and unproject every pixel (NaN where invalid) so the inlier mask
  // maps to pixels.
  const Camera camera(cfg.sensor.camera, img.width, img.height, false);
  const DepthGate gate = DepthGate::from(cfg.perception);
  const KinectDepthLut lut(gate);
  std::vector<float> depth(static_cast<std::size_t>(img.width) * static_cast<std::size_t>(img.height));
  decode_depth(img.samples.data(), img.width, img.height, img.format, lut, gate, false, depth.data());
  std::vector<Vec3f> points(depth.size());
  const float nan = std::nanf("");
  for (int r = 0; r < img.height; ++r)
    for (int c = 0; c < img.width; ++c) {
      const std::size_t i =
          static_cast<std::size_t>(r) * static_cast<std::size_t>(img.width) + static_cast<std::size_t>(c);
      points[i] = std::isfinite(depth[i]) ? camera.unproject(r, c, depth[i]) : Vec3f(nan, nan, nan);
    }

  const Iso3 configured = cfg.sensor.pose.isometry();
  if (!config_file.empty() && !any_plane)
    options.expected_normal = configured.linear().transpose() * Vec3::UnitZ();
  std::vector<std::uint8_t> mask;
  const PlaneFit fit = fit_plane_ransac(points, options, &mask);
  if (!fit.ok) {
    std::fprintf(stderr, "proxguard calibrate: %s: no plane found among %d valid points%s\n",
                 depth_file.c_str(), fit.points,
                 options.expected_normal ? " (within --max-angle-deg of the configured horizontal)" : "");
    return 1;
  }
  const SensorAlignment al = sensor_alignment(fit);
  const Vec3 rpy_cfg = cfg.sensor.pose.rpy;
  const double yaw = config_file.empty() ? 0.0 : rpy_cfg.z();
  const double x = config_file.empty() ? 0.0 : cfg.sensor.pose.xyz.x();
  const double y = config_file.empty() ? 0.0 : cfg.sensor.pose.xyz.y();

  std::printf("# proxguard calibrate %s: plane n . p + d = 0 in the sensor frame\n", depth_file.c_str());
  std::printf("# yaw, x, y are not observable from a plane: %s\n",
              config_file.empty() ? "set to 0, edit them" : "kept from the configuration");
  std::printf("calibration:\n");
  std::printf("  plane_normal_sensor: [%.6f, %.6f, %.6f]\n", fit.normal.x(), fit.normal.y(), fit.normal.z());
  std::printf("  plane_distance_m: %.4f\n", fit.d_m);
  std::printf("  inliers: %d\n  valid_points: %d\n", fit.inliers, fit.points);
  std::printf("  inlier_ratio: %.4f\n  rms_m: %.5f\n", fit.inlier_ratio, fit.rms_m);
  std::printf("# paste into the configuration:\n");
  std::printf("sensor:\n  pose:\n");
  std::printf("    xyz: [%.4f, %.4f, %.4f]\n", x, y, al.height_m + plane_height_m);
  std::printf("    rpy: [%.6f, %.6f, %.6f]\n", al.roll_rad, al.pitch_rad, yaw);

  if (!out_png.empty()) {
    // Plane pixels magenta (Figure 7), other valid pixels grey by depth (near = bright), invalid black.
    std::vector<std::uint8_t> rgb(points.size() * 3, 0);
    const double lo = static_cast<double>(gate.min_m), hi = static_cast<double>(gate.max_m);
    for (std::size_t i = 0; i < points.size(); ++i) {
      if (mask[i]) {
        rgb[3 * i] = 255;
        rgb[3 * i + 1] = 0;
        rgb[3 * i + 2] = 255;
      } else if (std::isfinite(depth[i])) {
        const double t = std::clamp((static_cast<double>(depth[i]) - lo) / (hi - lo), 0.0, 1.0);
        const auto g = static_cast<std::uint8_t>(220.0 - 160.0 * t);
        rgb[3 * i] = rgb[3 * i + 1] = rgb[3 * i + 2] = g;
      }
    }
    try {
      write_png_rgb8(out_png, img.width, img.height, rgb);
    } catch (const Error& e) {
      std::fprintf(stderr, "proxguard calibrate: %s\n", e.what());
      return 1;
    }
  }
  return 0;
}

}  // namespace proxguard::tool
