// proxguard coverage [--config FILE] [--set KEY=VALUE ...] [--add-sensor x,y,z,roll,pitch,yaw ...]
//                    [--poses N] [--samples M] [--seed S] [--png FILE] [--json]
// Sensor placement help (lib/include/proxguard/sim/coverage.hpp): the fraction of each
// cylinder's sensing volume that the configured sensor (sensor.pose) and every --add-sensor pose
// (the same camera model; metres and radians, the sensor.pose convention) can see, over sampled
// joint poses. --png writes a top view of the base x-y plane: per 1 cm cell the fraction of the
// volume points above it that a sensor sees (red 0 .. green 1), the sensors as blue squares.
// JSON: {"poses", "sensors":[{"name","xyz","rpy"}], "cylinders":[{"name","mean","min",
//        "worst_pose","per_sensor":[...],"samples"}]}.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <memory>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "cli.hpp"
#include "commands.hpp"
#include "proxguard/config/config.hpp"
#include "proxguard/core/error.hpp"
#include "proxguard/model/robot.hpp"
#include "proxguard/perception/depth_io.hpp"
#include "proxguard/sim/coverage.hpp"
#include "tool_support.hpp"

namespace proxguard::tool {

namespace {

struct CoverageCliOptions {
  std::string config_file, png;
  std::vector<Override> overrides;
  std::vector<std::string> add_sensor;
  CoverageOptions coverage;
  bool json = false;
};

/// "x,y,z,roll,pitch,yaw" -> Pose; UsageError naming the option otherwise.
Pose parse_pose(const std::string& text) {
  std::vector<double> v;
  bool ok = true;
  std::size_t start = 0;
  while (ok && start <= text.size()) {  // exactly six comma-separated finite numbers
    const std::size_t comma = std::min(text.find(',', start), text.size());
    const auto x = cli::to_finite(text.substr(start, comma - start));
    ok = x.has_value();
    if (ok) v.push_back(*x);
    start = comma + 1;
  }
  if (!ok || v.size() != 6)
    throw cli::UsageError("--add-sensor " + text + ": must be x,y,z,roll,pitch,yaw (6 finite numbers)");
  Pose p;
  p.xyz = Vec3(v[0], v[1], v[2]);
  p.rpy = Vec3(v[3], v[4], v[5]);
  return p;
}

void write_map(const std::string& file, const CoverageResult& r, const std::vector<CoverageSensor>& sensors) {
  constexpr double kCell = 0.01;  // m
  constexpr int kScale = 2;       // pixels per cell
  double x0 = 1e300, x1 = -1e300, y0 = 1e300, y1 = -1e300;
  for (const auto& p : r.points) {
    x0 = std::min(x0, p.base_m.x());
    x1 = std::max(x1, p.base_m.x());
    y0 = std::min(y0, p.base_m.y());
    y1 = std::max(y1, p.base_m.y());
  }
  // The map shows the sensors too, unless one is so far away that the volumes would shrink to a
  // few cells: the extent grows by at most 3 m beyond the volume points (farther sensors are
  // drawn at the edge, toward where they are).
  if (r.points.empty()) x0 = y0 = -1.0, x1 = y1 = 1.0;
  const double vx0 = x0, vx1 = x1, vy0 = y0, vy1 = y1;
  for (const auto& s : sensors) {
    const Vec3 t = s.base_from_sensor.translation();
    x0 = std::min(x0, std::max(t.x(), vx0 - 3.0)), x1 = std::max(x1, std::min(t.x(), vx1 + 3.0));
    y0 = std::min(y0, std::max(t.y(), vy0 - 3.0)), y1 = std::max(y1, std::min(t.y(), vy1 + 3.0));
  }
  x0 -= 0.05, y0 -= 0.05, x1 += 0.05, y1 += 0.05;
  const int cw = std::max(1, static_cast<int>(std::ceil((x1 - x0) / kCell)));
  const int ch = std::max(1, static_cast<int>(std::ceil((y1 - y0) / kCell)));
  std::vector<int> seen(static_cast<std::size_t>(cw * ch), 0), all(static_cast<std::size_t>(cw * ch), 0);
  // Image column = x, image row = -y (north up).
  const auto cell = [&](double x, double y) {
    const int cx = std::clamp(static_cast<int>((x - x0) / kCell), 0, cw - 1);
    const int cy = std::clamp(static_cast<int>((y1 - y) / kCell), 0, ch - 1);
    return static_cast<std::size_t>(cy * cw + cx);
  };
  for (const auto& p : r.points) {
    const auto i = cell(p.base_m.x(), p.base_m.y());
    ++all[i];
    seen[i] += p.seen ? 1 : 0;
  }
  const int w = cw * kScale, h = ch * kScale;
  std::vector<std::uint8_t> rgb(static_cast<std::size_t>(w * h * 3), 255);
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      const auto i = static_cast<std::size_t>((y / kScale) * cw + x / kScale);
      if (all[i] == 0) continue;
      const double f = static_cast<double>(seen[i]) / all[i];
      auto* px = &rgb[static_cast<std::size_t>((y * w + x) * 3)];
      px[0] = static_cast<std::uint8_t>(std::lround(220.0 * (1.0 - f)));
      px[1] = static_cast<std::uint8_t>(std::lround(60.0 + 140.0 * f));
      px[2] = 40;
    }
  }
  const auto mark = [&](double bx, double by, std::uint8_t r8, std::uint8_t g8, std::uint8_t b8) {
    bx = std::clamp(bx, x0, x1), by = std::clamp(by, y0, y1);
    const int cx = static_cast<int>((bx - x0) / kCell) * kScale,
              cy = static_cast<int>((y1 - by) / kCell) * kScale;
    for (int dy = -4; dy <= 4; ++dy)
      for (int dx = -4; dx <= 4; ++dx) {
        const int x = cx + dx, y = cy + dy;
        if (x < 0 || y < 0 || x >= w || y >= h) continue;
        auto* px = &rgb[static_cast<std::size_t>((y * w + x) * 3)];
        px[0] = r8, px[1] = g8, px[2] = b8;
      }
  };
  mark(0.0, 0.0, 0, 0, 0);  // the robot base
  for (const auto& s : sensors)
    mark(s.base_from_sensor.translation().x(), s.base_from_sensor.translation().y(), 30, 60, 220);
  write_png_rgb8(file, w, h, rgb);
}

int run_coverage(const CoverageCliOptions& o) {
  std::vector<Pose> added;  // usage errors (exit 2) before any work
  for (const auto& text : o.add_sensor) added.push_back(parse_pose(text));
  try {
    const Config cfg = load_config_or_defaults(o.config_file, o.overrides, ".");
    const RobotModel robot = load_robot(cfg);
    // Every configured sensor under its name, then the --add-sensor poses with the first
    // sensor's camera.
    std::vector<CoverageSensor> sensors;
    std::vector<Pose> poses;
    for (const auto& sc : cfg.sensors) {
      sensors.push_back({sc.name, sc.pose.isometry(), sc.camera, sc.width, sc.height});
      poses.push_back(sc.pose);
    }
    for (std::size_t i = 0; i < added.size(); ++i) {
      poses.push_back(added[i]);
      sensors.push_back({"added" + std::to_string(i + 1), added[i].isometry(), cfg.sensor().camera,
                         cfg.sensor().width, cfg.sensor().height});
    }
    CoverageOptions copt = o.coverage;
    copt.keep_points = !o.png.empty();
    const CoverageResult r = compute_coverage(cfg, robot, sensors, copt);
    if (!o.png.empty()) write_map(o.png, r, sensors);
    if (o.json) {
      nlohmann::json j;
      j["poses"] = r.poses;
      j["sensors"] = nlohmann::json::array();
      for (std::size_t s = 0; s < sensors.size(); ++s) {
        j["sensors"].push_back({{"name", sensors[s].name},
                                {"xyz", {poses[s].xyz.x(), poses[s].xyz.y(), poses[s].xyz.z()}},
                                {"rpy", {poses[s].rpy.x(), poses[s].rpy.y(), poses[s].rpy.z()}}});
      }
      j["cylinders"] = nlohmann::json::array();
      for (const auto& c : r.cylinders) {
        j["cylinders"].push_back({{"name", c.name},
                                  {"mean", c.mean},
                                  {"min", c.min},
                                  {"worst_pose", c.worst_pose},
                                  {"per_sensor", c.per_sensor_mean},
                                  {"samples", c.samples}});
      }
      std::printf("%s\n", j.dump().c_str());
      return 0;
    }
    std::printf("%d joint poses (home first), %zu sensor(s):", r.poses, sensors.size());
    for (const auto& s : sensors) std::printf(" %s", s.name.c_str());
    std::printf("\n%-12s %8s %8s %6s  %s\n", "cylinder", "mean", "worst", "pose", "per sensor (mean)");
    for (const auto& c : r.cylinders) {
      std::printf("%-12s %8.3f %8.3f %6d ", c.name.c_str(), c.mean, c.min, c.worst_pose);
      for (const double f : c.per_sensor_mean) std::printf(" %.3f", f);
      std::printf("\n");
    }
    return 0;
  } catch (const Error& e) {
    std::fprintf(stderr, "proxguard coverage: %s\n", e.what());
    return 1;
  }
}

}  // namespace

Command add_coverage_command(CLI::App& parent) {
  auto o = std::make_shared<CoverageCliOptions>();
  CLI::App* app = parent.add_subcommand(
      "coverage",
      "how much of each sensing volume the sensors see over sampled joint poses (placement help)");
  cli::add_config(*app, o->config_file, "configuration (default: the built-in defaults)");
  cli::add_set(*app, o->overrides);
  cli::add_json(*app, o->json);
  app->add_option("--add-sensor", o->add_sensor,
                  "another sensor of the config's camera model at x,y,z,roll,pitch,yaw (m, rad; repeatable)")
      ->type_name("POSE");
  app->add_option("--poses", o->coverage.poses,
                  "joint poses: home, then uniform within the limits (default 50)")
      ->check(cli::integer(1, 100000));
  app->add_option("--samples", o->coverage.samples_per_cylinder,
                  "volume points per cylinder and pose (default 2000)")
      ->check(cli::integer(1, 10000000));
  app->add_option("--seed", o->coverage.seed, "seed of the poses and points (default 1)")
      ->check(cli::integer(0, std::numeric_limits<long long>::max(), "a non-negative integer"));
  app->add_option("--png", o->png, "write the top-view coverage map")->type_name("FILE.png");
  app->footer("Method: docs/perception.md, \"Sensor coverage\".");
  return {app, [o] { return run_coverage(*o); }};
}

}  // namespace proxguard::tool
