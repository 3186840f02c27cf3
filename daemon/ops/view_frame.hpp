// What the live view draws for one frame (docs/view.md), and the two WebSocket messages that
// carry it: a JSON text message (mode, distances, latency, sensor pose, cylinders, forces, the
// task frame) and a binary message (the decimated, labelled point cloud). Pure functions of
// their arguments; nothing here is real-time safe (allocation), and nothing here runs on a
// real-time thread: the view's threads fill a ViewFrame from what the snapshot path publishes.
#pragma once

#include <cstdint>
#include <limits>
#include <string>
#include <vector>

#include "proxguard/config/config.hpp"
#include "proxguard/core/types.hpp"
#include "proxguard/model/robot.hpp"
#include "proxguard/perception/classify.hpp"
#include "proxguard/perception/proximity.hpp"

namespace proxguard::daemon {

/// One cylinder of the model at the frame's joint state. Vectors in the robot base frame.
struct ViewCylinder {
  std::string name;
  double radius_m = 0.0;
  double length_m = 0.0;
  Iso3 pose = Iso3::Identity();  ///< base_from_cylinder: z = axis, origin = axis start (Section 2.2)
  Vec3 force = Vec3::Zero();     ///< eq. 1 sum (virtual newtons)
  Vec3 application_point = Vec3::Zero();
  double min_distance_m = std::numeric_limits<double>::infinity();  ///< +inf: no obstacle
  int obstacle_points = 0;
  int manipulator_points = 0;
};

struct ViewFrame {
  std::uint64_t frame = 0;        ///< host sequence number of the depth frame (0: none yet)
  double time_s = 0.0;            ///< since the daemon (or the offline tool) started
  std::string source;             ///< sensor.source of the daemon, or "frame" / "replay" (offline)
  std::string mode = "starting";  ///< as `proxguardctl status` shows it: starting, normal, cap, hold
  std::string hold_reason;        ///< hold reason name ("none" when not held)
  double min_distance_m = std::numeric_limits<double>::infinity();  ///< over the cylinders; +inf none
  double latency_us = -1.0;      ///< receipt -> sent of the newest sent cycle; < 0 unknown
  double latency_p99_us = -1.0;  ///< over the run; < 0 unknown
  double fps = 0.0;
  std::uint64_t deadline_misses = 0;
  double kshp = 0.0;
  double sensing_range_m = 0.0;
  Iso3 base_from_sensor = Iso3::Identity();  ///< sensor.pose
  double tan_half_fov_h = 0.0;               ///< the camera's horizontal half field of view, as a tangent
  double tan_half_fov_v = 0.0;
  std::vector<ViewCylinder> cylinders;
  Iso3 tool =
      Iso3::Identity();  ///< the glass (task) frame: z is kept upright under controller.task_constraint
  bool task_constraint = false;
  double tilt_rad = 0.0;  ///< angle of the tool z axis from the base z axis
  std::vector<double> joints_rad;
  int vsj_joint = -1;
  bool have_state = false;  ///< joints_rad is a measured joint state (else home)
  // The classified cloud (as a Snapshot holds it).
  int width = 0, height = 0;
  std::vector<float> xyz;  ///< base frame, 3 per pixel, NaN when invalid
  std::vector<Label> labels;
  std::vector<std::uint8_t> cylinder;
};

/// The sensor pose and field of view of `config` into `frame` (base_from_sensor, tan_half_fov_*).
void set_view_sensor(const Config& config, ViewFrame& frame);

/// Cylinders (at joint state q, with the summary's forces and distances), tool frame, tilt and
/// joints of `frame` from the robot model. q.size() must be robot.num_joints.
void pose_view_robot(const RobotModel& robot, const JointVec& q, const ProximitySummary& summary,
                     ViewFrame& frame);

/// Colour code of one point in the binary message: 0 ignored, 1 obstacle, 2 + k manipulator of
/// cylinder k (k < 4), 6 manipulator by the body capsules alone (the self-filter).
[[nodiscard]] std::uint8_t view_point_code(Label label, std::uint8_t cylinder) noexcept;

/// The grid stride (in pixels, both directions) that keeps the valid pixels at most max_points.
[[nodiscard]] int view_stride(int valid_pixels, int max_points) noexcept;

/// The binary cloud message: "PGV1", uint32 frame (low 32 bits), uint32 n, uint32 stride, then
/// n x 3 float32 (x, y, z, base frame, metres), then n uint8 codes (view_point_code); little
/// endian. Every valid pixel on the stride grid (rows and columns multiple of the stride).
[[nodiscard]] std::string encode_view_cloud(const ViewFrame& frame, int max_points);

/// The JSON text message (keys: docs/view.md), sent before the frame's cloud message.
[[nodiscard]] std::string encode_view_state(const ViewFrame& frame);

}  // namespace proxguard::daemon
