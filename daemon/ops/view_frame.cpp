// The live view's messages (see view_frame.hpp).
#include "ops/view_frame.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>
#include <nlohmann/json.hpp>

#include "proxguard/perception/depth_io.hpp"

namespace proxguard::daemon {

namespace {

constexpr double kRadToDeg = 180.0 / 3.14159265358979323846;

nlohmann::json vec_json(const Vec3& v) { return nlohmann::json::array({v.x(), v.y(), v.z()}); }

/// Column-major 4x4, the order THREE.Matrix4.fromArray reads.
nlohmann::json pose_json(const Iso3& t) {
  nlohmann::json a = nlohmann::json::array();
  const Eigen::Matrix4d m = t.matrix();
  for (int c = 0; c < 4; ++c) {
    for (int r = 0; r < 4; ++r) a.push_back(m(r, c));
  }
  return a;
}

/// A distance as JSON: null when there is none (+inf or NaN).
nlohmann::json distance_json(double d) {
  return std::isfinite(d) ? nlohmann::json(d) : nlohmann::json(nullptr);
}

void put_u32(std::string& out, std::uint32_t v) {
  for (int i = 0; i < 4; ++i) out.push_back(static_cast<char>((v >> (8 * i)) & 0xFFU));
}

}  // namespace

void set_view_sensor(const Config& config, ViewFrame& frame) {
  frame.base_from_sensor = config.sensor().pose.isometry();
  const auto& cam = config.sensor().camera;
  if (cam.model == CameraModelKind::kPinhole) {
    frame.tan_half_fov_h = 0.5 * static_cast<double>(config.sensor().width) / cam.fx;
    frame.tan_half_fov_v = 0.5 * static_cast<double>(config.sensor().height) / cam.fy;
  } else {
    frame.tan_half_fov_h = std::tan(0.5 * cam.fov_h_deg / kRadToDeg);
    frame.tan_half_fov_v = std::tan(0.5 * cam.fov_v_deg / kRadToDeg);
  }
}

void pose_view_robot(const RobotModel& robot, const JointVec& q, const ProximitySummary& summary,
                     ViewFrame& frame) {
  LinkFrames frames;
  forward_kinematics(robot, q, frames);
  frame.cylinders.clear();
  for (int c = 0; c < robot.num_cylinders; ++c) {
    const auto cu = static_cast<std::size_t>(c);
    const auto& spec = robot.cylinders[cu];
    ViewCylinder vc;
    vc.name = spec.name;
    vc.radius_m = spec.radius_m;
    vc.length_m = spec.length_m;
    vc.pose = cylinder_frame(robot, frames, c);
    if (c < summary.num_cylinders) {
      const auto& p = summary.cylinders[cu];
      vc.force = p.force;
      vc.application_point = p.application_point;
      vc.min_distance_m = p.min_distance_m;
      vc.obstacle_points = p.obstacle_points;
      vc.manipulator_points = p.manipulator_points;
    }
    frame.cylinders.push_back(vc);
  }
  frame.tool = frames.tool;
  const double cz = std::clamp(frames.tool.linear().col(2).z(), -1.0, 1.0);
  frame.tilt_rad = std::acos(cz);
  frame.joints_rad.assign(q.data(), q.data() + q.size());
  frame.vsj_joint = robot.vsj_joint;
}

std::uint8_t view_point_code(Label label, std::uint8_t cylinder) noexcept {
  switch (label) {
    case Label::kObstacle:
      return 1;
    case Label::kManipulator:
      if (cylinder < kMaxCylinders) return static_cast<std::uint8_t>(2 + cylinder);
      return cylinder == kBodyCapsule ? 6 : 2;
    case Label::kIgnored:
    case Label::kInvalid:
      break;
  }
  return 0;
}

int view_stride(int valid_pixels, int max_points) noexcept {
  if (max_points <= 0) return 1;
  int s = 1;
  // A stride s keeps about valid / s^2 pixels; grow it until that fits.
  while (static_cast<long>(valid_pixels) > static_cast<long>(max_points) * s * s) ++s;
  return s;
}

std::string encode_view_cloud(const ViewFrame& frame, int max_points) {
  const int w = frame.width;
  const int h = frame.height;
  const auto n_pixels = static_cast<std::size_t>(w) * static_cast<std::size_t>(h);
  const bool sized = frame.xyz.size() >= 3 * n_pixels && frame.labels.size() >= n_pixels &&
                     frame.cylinder.size() >= n_pixels;
  int valid = 0;
  if (sized) {
    for (std::size_t i = 0; i < n_pixels; ++i) valid += frame.labels[i] != Label::kInvalid ? 1 : 0;
  }
  int stride = view_stride(valid, max_points);
  // The grid count can exceed valid / s^2 (rows and columns round up): grow until it fits.
  std::vector<std::size_t> kept;
  for (;;) {
    kept.clear();
    if (sized) {
      for (int v = 0; v < h; v += stride) {
        for (int u = 0; u < w; u += stride) {
          const auto i =
              static_cast<std::size_t>(v) * static_cast<std::size_t>(w) + static_cast<std::size_t>(u);
          if (frame.labels[i] != Label::kInvalid && std::isfinite(frame.xyz[3 * i])) kept.push_back(i);
        }
      }
    }
    if (static_cast<int>(kept.size()) <= max_points) break;
    ++stride;
  }
  std::string out;
  out.reserve(16 + kept.size() * 13);
  out.append("PGV1");
  put_u32(out, static_cast<std::uint32_t>(frame.frame & 0xFFFFFFFFU));
  put_u32(out, static_cast<std::uint32_t>(kept.size()));
  put_u32(out, static_cast<std::uint32_t>(stride));
  for (const std::size_t i : kept) {
    for (int k = 0; k < 3; ++k) {
      const float f = frame.xyz[3 * i + static_cast<std::size_t>(k)];
      std::uint32_t bits = 0;
      std::memcpy(&bits, &f, sizeof bits);
      put_u32(out, bits);
    }
  }
  for (const std::size_t i : kept)
    out.push_back(static_cast<char>(view_point_code(frame.labels[i], frame.cylinder[i])));
  return out;
}

std::string encode_view_state(const ViewFrame& frame) {
  using nlohmann::json;
  json j;
  j["type"] = "frame";
  j["frame"] = frame.frame;
  j["time_s"] = frame.time_s;
  j["source"] = frame.source;
  j["mode"] = frame.mode;
  j["hold_reason"] = frame.hold_reason;
  j["min_distance_m"] = distance_json(frame.min_distance_m);
  j["latency_us"] = frame.latency_us >= 0.0 ? json(frame.latency_us) : json(nullptr);
  j["latency_p99_us"] = frame.latency_p99_us >= 0.0 ? json(frame.latency_p99_us) : json(nullptr);
  j["fps"] = frame.fps;
  j["deadline_misses"] = frame.deadline_misses;
  j["kshp"] = frame.kshp;
  j["sensing_range_m"] = frame.sensing_range_m;
  j["sensor"] = {{"pose", pose_json(frame.base_from_sensor)},
                 {"tan_half_fov_h", frame.tan_half_fov_h},
                 {"tan_half_fov_v", frame.tan_half_fov_v},
                 {"width", frame.width},
                 {"height", frame.height}};
  json cyl = json::array();
  for (const auto& c : frame.cylinders) {
    cyl.push_back({{"name", c.name},
                   {"radius_m", c.radius_m},
                   {"length_m", c.length_m},
                   {"pose", pose_json(c.pose)},
                   {"force", vec_json(c.force)},
                   {"application_point", vec_json(c.application_point)},
                   {"min_distance_m", distance_json(c.min_distance_m)},
                   {"obstacle_points", c.obstacle_points},
                   {"manipulator_points", c.manipulator_points}});
  }
  j["cylinders"] = cyl;
  j["tool"] = {{"pose", pose_json(frame.tool)}, {"task_constraint", frame.task_constraint}};
  j["tilt_deg"] = frame.tilt_rad * kRadToDeg;
  j["joints_rad"] = frame.joints_rad;
  j["vsj_joint"] = frame.vsj_joint;
  j["have_state"] = frame.have_state;
  // The point colours (codes of view_point_code), Figure 7's as `proxguard classify --out-png`.
  json palette = json::array();
  const std::array<std::pair<Label, std::uint8_t>, 7> codes{{{Label::kIgnored, 255},
                                                             {Label::kObstacle, 255},
                                                             {Label::kManipulator, 0},
                                                             {Label::kManipulator, 1},
                                                             {Label::kManipulator, 2},
                                                             {Label::kManipulator, 3},
                                                             {Label::kManipulator, kBodyCapsule}}};
  for (const auto& [label, cylinder] : codes) {
    const auto c = label_colour(label, cylinder);
    palette.push_back({c[0], c[1], c[2]});
  }
  j["palette"] = palette;
  return j.dump();
}

}  // namespace proxguard::daemon
