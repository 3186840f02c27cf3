// proxguard calibrate --depth FILE [--config FILE] [--format auto|kinect11|mm|tum] [--out-png FILE]
//   [--set KEY=VALUE ...] [--threshold-m T] [--iterations N] [--seed S] [--plane-height-m H]
//   [--max-angle-deg A] [--any-plane] [--min-inlier-ratio R] [--force]
// Fits the floor or table plane (RANSAC) and prints the sensor's roll, pitch and height above it
// as a YAML snippet for sensor.pose (the paper aligns the sensor on Figure 7's magenta plane).
// A plane that holds less than --min-inlier-ratio (default 0.5) of the valid points is refused
// (exit 1, nothing on stdout) unless --force: a pose from a plane that is a small part of the
// view is easily a wrong plane or a tilted fit.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <memory>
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
#include "tool_support.hpp"

namespace proxguard::tool {

namespace {

struct CalibrateOptions {
  std::string depth_file, config_file, out_png;
  DepthFileFormat format = DepthFileFormat::kAuto;
  std::vector<Override> overrides;
  PlaneFitOptions fit;
  double plane_height_m = 0.0;
  bool any_plane = false;
  double min_inlier_ratio = 0.5;
  bool force = false;
  std::string sensor;  ///< --sensor: the name of the sensor of the configuration (empty: the first)
};

/// The depth frame decoded at full resolution, every pixel unprojected (NaN where invalid), so
/// the inlier mask maps to pixels.
struct SensorPoints {
  int width = 0, height = 0;
  DepthGate gate;
  std::vector<float> depth;
  std::vector<Vec3f> points;
};

SensorPoints unproject_frame(const Config& cfg, const SensorConfig& sensor, const DepthImage& img) {
  SensorPoints sp;
  sp.width = img.width;
  sp.height = img.height;
  const Camera camera(sensor.camera, img.width, img.height, false);
  sp.gate = DepthGate::from(cfg.perception);
  const DepthGate& gate = sp.gate;
  const KinectDepthLut lut(gate);
  std::vector<float>& depth = sp.depth;
  depth.resize(static_cast<std::size_t>(img.width) * static_cast<std::size_t>(img.height));
  decode_depth(img.samples.data(), img.width, img.height, img.format, lut, gate, false, depth.data());
  std::vector<Vec3f>& points = sp.points;
  points.resize(depth.size());
  const float nan = std::nanf("");
  for (int r = 0; r < img.height; ++r)
    for (int c = 0; c < img.width; ++c) {
      const std::size_t i =
          static_cast<std::size_t>(r) * static_cast<std::size_t>(img.width) + static_cast<std::size_t>(c);
      points[i] = std::isfinite(depth[i]) ? camera.unproject(r, c, depth[i]) : Vec3f(nan, nan, nan);
    }

  return sp;
}

void print_calibration(const CalibrateOptions& o, const Config& cfg, std::size_t si, const PlaneFit& fit) {
  const std::string& depth_file = o.depth_file;
  const std::string& config_file = o.config_file;
  const double plane_height_m = o.plane_height_m;
  const SensorConfig& sensor = cfg.sensors[si];
  const SensorAlignment al = sensor_alignment(fit);
  const Vec3 rpy_cfg = sensor.pose.rpy;
  const double yaw = config_file.empty() ? 0.0 : rpy_cfg.z();
  const double x = config_file.empty() ? 0.0 : sensor.pose.xyz.x();
  const double y = config_file.empty() ? 0.0 : sensor.pose.xyz.y();

  std::printf("# proxguard calibrate %s: plane n . p + d = 0 in the sensor frame\n", depth_file.c_str());
  std::printf("# yaw, x, y are not observable from a plane: %s\n",
              config_file.empty() ? "set to 0, edit them" : "kept from the configuration");
  std::printf("calibration:\n");
  if (cfg.sensor_list) std::printf("  sensor: %s\n", sensor.name.c_str());
  std::printf("  plane_normal_sensor: [%.6f, %.6f, %.6f]\n", fit.normal.x(), fit.normal.y(), fit.normal.z());
  std::printf("  plane_distance_m: %.4f\n", fit.d_m);
  std::printf("  inliers: %d\n  valid_points: %d\n", fit.inliers, fit.points);
  std::printf("  inlier_ratio: %.4f\n  rms_m: %.5f\n", fit.inlier_ratio, fit.rms_m);
  if (cfg.sensor_list) {
    // A sensor of a sensors: list: its keys by name (the item's pose, or --set).
    const std::string k = cfg.sensor_key(si);
    std::printf(
        "# the sensor's pose, as dotted keys: put the values into its item of sensors: (a file that\n"
        "# also gives them there refuses the dotted lines as given twice)\n");
    std::printf("%s.pose.xyz: [%.4f, %.4f, %.4f]\n", k.c_str(), x, y, al.height_m + plane_height_m);
    std::printf("%s.pose.rpy: [%.6f, %.6f, %.6f]\n", k.c_str(), al.roll_rad, al.pitch_rad, yaw);
    return;
  }
  std::printf("# paste into the configuration:\n");
  std::printf("sensor:\n  pose:\n");
  std::printf("    xyz: [%.4f, %.4f, %.4f]\n", x, y, al.height_m + plane_height_m);
  std::printf("    rpy: [%.6f, %.6f, %.6f]\n", al.roll_rad, al.pitch_rad, yaw);
}

/// Plane pixels magenta (Figure 7), other valid pixels grey by depth (near = bright), invalid black.
void write_plane_png(const std::string& out_png, const SensorPoints& sp,
                     const std::vector<std::uint8_t>& mask) {
  const auto& points = sp.points;
  const auto& depth = sp.depth;
  const auto& gate = sp.gate;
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
  write_png_rgb8(out_png, sp.width, sp.height, rgb);
}

int run_calibrate(const CalibrateOptions& o) {
  Config cfg;
  DepthImage img;
  try {
    cfg = load_config_or_defaults(o.config_file, o.overrides, ".");
    img = read_depth_file(o.depth_file, o.format);
  } catch (const Error& e) {
    std::fprintf(stderr, "proxguard calibrate: %s\n", e.what());
    return 1;
  }
  std::size_t si = 0;  // the sensor calibrated: --sensor, else the first
  if (!o.sensor.empty()) {
    std::string names;
    for (si = 0; si < cfg.sensors.size() && cfg.sensors[si].name != o.sensor; ++si)
      names += (names.empty() ? "" : ", ") + cfg.sensors[si].name;
    if (si == cfg.sensors.size()) {
      std::fprintf(stderr,
                   "proxguard calibrate: --sensor %s: no such sensor in the configuration (it has: %s)\n",
                   o.sensor.c_str(), names.c_str());
      return 1;
    }
  }
  const SensorPoints sp = unproject_frame(cfg, cfg.sensors[si], img);

  PlaneFitOptions options = o.fit;
  const Iso3 configured = cfg.sensors[si].pose.isometry();
  if (!o.config_file.empty() && !o.any_plane)
    options.expected_normal = configured.linear().transpose() * Vec3::UnitZ();
  std::vector<std::uint8_t> mask;
  const PlaneFit fit = fit_plane_ransac(sp.points, options, &mask);
  if (!fit.ok) {
    std::fprintf(stderr, "proxguard calibrate: %s: no plane found among %d valid points%s\n",
                 o.depth_file.c_str(), fit.points,
                 options.expected_normal ? " (within --max-angle-deg of the configured horizontal)" : "");
    return 1;
  }
  if (fit.inlier_ratio < o.min_inlier_ratio) {
    std::fprintf(
        stderr,
        "proxguard calibrate: %s: the plane holds %.1f%% of the %d valid points (%d inliers), below "
        "--min-inlier-ratio %.2f: the pose would rest on a small part of the view (a wrong plane or a "
        "tilted fit); %s\n",
        o.depth_file.c_str(), 100.0 * fit.inlier_ratio, fit.points, fit.inliers, o.min_inlier_ratio,
        o.force ? "printing it anyway (--force)"
                : "refusing. Let the floor or table fill more of the view, check --threshold-m, or pass "
                  "--force");
    if (!o.force) return 1;
  }
  print_calibration(o, cfg, si, fit);
  if (!o.out_png.empty()) {
    try {
      write_plane_png(o.out_png, sp, mask);
    } catch (const Error& e) {
      std::fprintf(stderr, "proxguard calibrate: %s\n", e.what());
      return 1;
    }
  }
  return 0;
}

}  // namespace

Command add_calibrate_command(CLI::App& parent) {
  auto o = std::make_shared<CalibrateOptions>();
  CLI::App* app =
      parent.add_subcommand("calibrate", "sensor roll, pitch and height from the floor or table plane");
  app->add_option("--depth", o->depth_file, "depth frame that sees the plane (PGM or PNG)")
      ->type_name("FILE")
      ->required();
  cli::add_config(*app, o->config_file, "configuration (camera, depth gate, sensor.pose; default: built-in)");
  add_depth_format(*app, o->format);
  app->add_option("--sensor", o->sensor,
                  "the sensor of the configuration's sensors: list that took the frame (default: the first)")
      ->type_name("NAME");
  app->add_option("--out-png", o->out_png, "write the plane's pixels in magenta (Figure 7)")
      ->type_name("FILE");
  cli::add_set(*app, o->overrides);
  app->add_option("--threshold-m", o->fit.inlier_threshold_m, "RANSAC inlier distance in m")
      ->check(cli::number("> 0", [](double v) { return v > 0.0; }));
  app->add_option("--iterations", o->fit.iterations, "RANSAC iterations")
      ->check(cli::integer(1, 10'000'000, "an integer 1..1e7"));
  app->add_option("--seed", o->fit.seed, "RANSAC random seed")
      ->check(cli::integer(0, 8'999'999'999'999'999LL, "a non-negative integer"));
  app->add_option("--plane-height-m", o->plane_height_m,
                  "height of the plane above the base frame's z = 0, m")
      ->check(cli::number("finite"));
  app->add_option("--max-angle-deg", o->fit.max_angle_deg,
                  "largest angle between the plane and the configured horizontal, deg (default 30)")
      ->check(cli::number("in (0, 90]", [](double v) { return v > 0.0 && v <= 90.0; }));
  app->add_flag("--any-plane", o->any_plane, "fit the dominant plane whatever its orientation");
  app->add_option("--min-inlier-ratio", o->min_inlier_ratio,
                  "smallest fraction of the valid points on the plane for a pose to be printed (default 0.5)")
      ->check(cli::number("in [0, 1]", [](double v) { return v >= 0.0 && v <= 1.0; }));
  app->add_flag("--force", o->force, "print the pose even below --min-inlier-ratio (with a warning)");
  app->footer(
      "Fits the dominant plane (with --config: the plane within --max-angle-deg, default 30, of\n"
      "horizontal as predicted by sensor.pose, unless --any-plane) and prints sensor.pose with\n"
      "the sensor's roll, pitch and height above it (plus --plane-height-m); yaw, x and y are\n"
      "not observable from a plane and are kept from --config (else 0). The fit's inlier fraction\n"
      "is printed (inlier_ratio); below --min-inlier-ratio (default 0.5) the command refuses\n"
      "(exit 1, the reason on stderr) unless --force.");
  return {app, [o] { return run_calibrate(*o); }};
}

}  // namespace proxguard::tool
