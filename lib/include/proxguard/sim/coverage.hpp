// Sensor coverage of the sensing volumes (sensor placement help): at sampled joint poses, the
// fraction of each cylinder's sensing volume (Section 2.3: the band 0 < z < Kshp l of the
// cylinder frame, radius r <= rho < SR from the axis) that a set of depth sensors can see. A
// point of the volume is seen by a sensor when it lies in the sensor's field of view and depth
// gate and the straight line from the sensor's optical centre to it meets none of the robot's
// true link capsules (the arm hiding part of its own surroundings, the limit the paper names).
// Points inside a link capsule are part of the arm, not of the free volume, and are not counted.
// Fixed scene geometry (floor, table) is not modelled: it hides the same for every placement.
// Not modelled either: the self-filter's padding (perception.self_padding_m: points that close to
// the arm are labelled arm, so the figure is slightly high near it) and the shadow of the
// Kinect's projector (its emitter sits 7.5 cm beside the camera).
// The estimate is Monte Carlo: points uniform in each volume, joint poses uniform within the
// limits (the first pose is the home pose), all from one seed.
// Real-time safety: none; placement-time analysis that allocates.
// Method and use: docs/perception.md, "Sensor coverage".
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "proxguard/config/config.hpp"
#include "proxguard/model/robot.hpp"

namespace proxguard {

struct CoverageSensor {
  std::string name;
  Iso3 base_from_sensor = Iso3::Identity();  ///< the sensor (camera optical) frame in the base frame
  CameraConfig camera;                       ///< its projection (field of view)
  int width = 640, height = 480;             ///< its image size
};

struct CoverageOptions {
  int poses = 50;                   ///< joint poses: home, then poses - 1 uniform within the limits
  int samples_per_cylinder = 2000;  ///< volume points per cylinder and pose
  std::uint64_t seed = 1;
  bool keep_points = false;  ///< fill CoverageResult::points (for the map)
};

struct CylinderCoverage {
  std::string name;
  double mean = 0.0;  ///< seen by at least one sensor, mean over the poses (0..1)
  double min = 0.0;   ///< the worst pose
  int worst_pose = 0;
  std::vector<double> per_sensor_mean;  ///< seen by that sensor alone, mean over the poses
  long samples = 0;                     ///< volume points counted (outside every capsule)
};

struct CoveragePoint {
  Vec3 base_m = Vec3::Zero();
  int pose = 0;  ///< 0 = home
  int cylinder = 0;
  bool seen = false;  ///< by at least one sensor
};

struct CoverageResult {
  std::vector<CylinderCoverage> cylinders;
  std::vector<CoveragePoint> points;  ///< every counted point (keep_points)
  int poses = 0;
};

/// Coverage of `robot`'s sensing volumes (perception.kshp, sensing_range_m; the depth gate
/// perception.min_depth_m..max_depth_m) by `sensors`, each with its own camera model and
/// resolution. Throws InputError for no sensor, poses < 1 or samples < 1, ConfigError for a bad
/// camera. Not real-time safe.
CoverageResult compute_coverage(const Config& config, const RobotModel& robot,
                                const std::vector<CoverageSensor>& sensors, const CoverageOptions& options);

}  // namespace proxguard
