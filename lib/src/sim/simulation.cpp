// Closed-loop simulator. See simulation.hpp.
#include "proxguard/sim/simulation.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <numbers>
#include <optional>
#include <string>
#include <vector>

#include "proxguard/control/constraint.hpp"
#include "proxguard/control/ssm.hpp"
#include "proxguard/core/error.hpp"
#include "proxguard/perception/camera.hpp"
#include "proxguard/perception/depth.hpp"
#include "proxguard/perception/force_law.hpp"
#include "proxguard/perception/fusion.hpp"

namespace proxguard {

namespace {
constexpr double kRadToDeg = 180.0 / std::numbers::pi;
constexpr double kReturnedDeg = 1.0;  ///< SimulationResult::returned_s: every joint within this

/// Throws ConfigError naming `where` unless `values` holds one value per joint of `robot`, each
/// within that joint's position limits (NaN is not).
void check_joint_values(const std::string& where, const std::vector<double>& values,
                        const RobotModel& robot) {
  if (static_cast<int>(values.size()) != robot.num_joints) {
    throw ConfigError(where + ": has " + std::to_string(values.size()) + " entries, robot " + robot.name +
                      " has " + std::to_string(robot.num_joints) + " joints");
  }
  for (std::size_t i = 0; i < values.size(); ++i) {
    const auto& l = robot.limits[i];
    if (!(values[i] >= l.position_min_rad && values[i] <= l.position_max_rad))
      throw ConfigError(where + "[" + std::to_string(i) + "]: must be within the joint limits");
  }
}

}  // namespace

Simulation::Simulation(const Config& config, const RobotModel& robot, const Scenario& scenario,
                       Baseline baseline, std::uint64_t seed, bool fast_render)
    : config_(config),
      robot_(robot),
      scenario_(scenario),
      baseline_(baseline),
      seed_(seed),
      fast_render_(fast_render) {
  if (!scenario_.initial_joints.empty())
    check_joint_values(scenario_.source.string() + ": initial_joints", scenario_.initial_joints, robot_);
  for (std::size_t w = 0; w < scenario_.task.size(); ++w) {
    check_joint_values(scenario_.source.string() + ": task[" + std::to_string(w) + "].joints",
                       scenario_.task[w].joints, robot_);
  }
  if (!(config_.sensor().fps > 0.0)) throw ConfigError("sensor.fps: must be > 0");
}

SimulationResult Simulation::run(std::vector<SimulationFrame>* trace) {
  const int n = robot_.num_joints;
  const double dt = 1.0 / config_.sensor().fps;
  const int frames = static_cast<int>(std::ceil(scenario_.duration_s / dt - 1e-9));
  const int substeps = std::max(1, static_cast<int>(std::lround(config_.link.pxi_rate_hz * dt)));

  ControlConfig cc = config_.control;
  if (scenario_.task_constraint) cc.task_constraint = *scenario_.task_constraint;
  if (baseline_ == Baseline::kNone || baseline_ == Baseline::kSsm) {
    cc.repulsive_gain_m_per_n = 0.0;
    cc.preparatory_gain = 0.0;
  } else if (baseline_ == Baseline::kRepulsive) {
    cc.preparatory_gain = 0.0;
  }
  Controller controller(robot_, cc);
  // The supervisor of the *ssm baselines (the daemon's order: stop before the step, scaling
  // after it). T_r: the sensor latency, the processing floor (the simulator itself takes no
  // time) and one PXI segment.
  const bool with_ssm = baseline_ == Baseline::kSsm || baseline_ == Baseline::kFullSsm;
  SsmConfig ssm_config = config_.ssm;
  ssm_config.enabled = with_ssm;
  SsmSupervisor ssm(robot_, ssm_config);
  ObstacleMotionFilter motion(config_.ssm.motion_alpha, config_.ssm.motion_beta);
  const double reaction_s = config_.ssm.sensor_latency_s + config_.ssm.min_processing_s + dt;
  SsmAssessment assessment;
  JointVec q_before, v_before;
  CubicTrajectory pxi(n, robot_.limits, cc.trajectory);

  JointVec q0 = robot_.home;
  for (std::size_t i = 0; i < scenario_.initial_joints.size(); ++i)
    q0[static_cast<Eigen::Index>(i)] = scenario_.initial_joints[i];
  controller.reset(q0);
  q0 = controller.last_command();  // clamped into the limits
  controller.set_nominal(q0);      // the scenario's start pose is its nominal pose (and its task's start)
  JointVec q_nominal = q0;         // the task's nominal pose at the frame time (task_nominal())
  pxi.reset(q0, JointVec::Zero(n));

  // One renderer, camera and classifier per configured sensor; the scenario's sensor_pose is
  // the first sensor's. Their summaries are fused (fusion.hpp) into the controller's.
  struct SensorView {
    int w = 0, h = 0;
    std::optional<DepthRenderer> renderer;
    std::optional<Classifier> classifier;
    Iso3 base_from_sensor = Iso3::Identity();
    Iso3 sensor_from_base = Iso3::Identity();
    std::vector<std::uint16_t> raw;
    std::vector<CylinderPose> cylinders;
  };
  std::vector<SensorView> views(config_.sensors.size());
  for (std::size_t si = 0; si < views.size(); ++si) {
    const SensorConfig& sc = config_.sensors[si];
    SensorView& v = views[si];
    const bool half = fast_render_ && config_.perception.decimate &&
                      sc.camera.model == CameraModelKind::kPaper && sc.width % 2 == 0 && sc.height % 2 == 0;
    v.w = half ? sc.width / 2 : sc.width;
    v.h = half ? sc.height / 2 : sc.height;
    const bool decimate = half ? false : config_.perception.decimate;
    RenderOptions ro;
    ro.noise_sigma_m = sc.sim_noise_m;
    ro.seed = seed_ + 0x9E3779B97F4A7C15ULL * si;  // the first sensor's noise as with one sensor
    v.renderer.emplace(sc.camera, v.w, v.h, ro);
    const Camera camera(sc.camera, v.w, v.h, decimate);
    v.classifier.emplace(camera, v.w, v.h, decimate, DepthFormat::kKinect11,
                         DepthGate::from(config_.perception), robot_.num_cylinders);
    v.base_from_sensor =
        si == 0 && scenario_.sensor_pose ? scenario_.sensor_pose->isometry() : sc.pose.isometry();
    v.sensor_from_base = v.base_from_sensor.inverse();
    v.raw.resize(static_cast<std::size_t>(v.w) * static_cast<std::size_t>(v.h));
    v.cylinders.resize(static_cast<std::size_t>(robot_.num_cylinders));
  }
  std::vector<ProximitySummary> per_sensor(views.size());
  ForceTable table;
  const double sr = config_.perception.sensing_range_m;
  table.build(SigmoidForceLaw{1.0, sr, 6.0}, sr);
  const ClassifyParams params = ClassifyParams::from(config_.perception);
  std::array<BodyCapsulePose, kMaxBodyCapsules> bodies;  // the self-filter (perception.self_filter)
  std::vector<double> alignment_deg;
  Scene scene;
  LinkFrames frames_meas, frames_sample;
  ProximitySummary summary;
  ControllerOutput out;
  SimulationResult result;
  result.min_clearance_m = std::numeric_limits<double>::infinity();
  JointVec q_meas, v_meas, a_meas;
  double t_segment = 0.0;  // time since the generator's current segment started

  for (int k = 0; k < frames; ++k) {
    const double t = k * dt;
    pxi.sample(t_segment, q_meas, v_meas, a_meas);
    forward_kinematics(robot_, q_meas, frames_meas);
    if (k == 0) {
      result.min_clearance_m =
          std::min(result.min_clearance_m, obstacle_clearance(scenario_, t, robot_, frames_meas));
      result.max_tilt_deg = tilt_angle_rad(Vec3::UnitZ(), frames_meas.tool.linear().col(2)) * kRadToDeg;
    }
    scene.clear();
    add_robot(scene, robot_, frames_meas);
    add_obstacles(scenario_, t, scene);
    for (std::size_t si = 0; si < views.size(); ++si) {
      SensorView& v = views[si];
      v.renderer->render(scene, v.base_from_sensor, v.raw.data());
      for (int c = 0; c < robot_.num_cylinders; ++c) {
        const auto& spec = robot_.cylinders[static_cast<std::size_t>(c)];
        v.cylinders[static_cast<std::size_t>(c)] =
            CylinderPose{cylinder_frame(robot_, frames_meas, c).inverse() * v.base_from_sensor, spec.radius_m,
                         spec.length_m};
      }
      const int num_bodies = config_.perception.self_filter
                                 ? pose_body_capsules(robot_, frames_meas, v.sensor_from_base, bodies)
                                 : 0;
      const auto cs = v.classifier->classify(
          v.raw, v.base_from_sensor, v.cylinders,
          std::span<const BodyCapsulePose>(bodies.data(), static_cast<std::size_t>(num_bodies)), table,
          params, per_sensor[si], ClassifyImpl::kSimd, PixelOutputs::kSummaryOnly);
      if (cs != ClassifyStatus::kOk)
        throw InputError("simulate: classification failed at t = " + std::to_string(t) + " (sensor " +
                         config_.sensors[si].name + ")");
    }
    fuse_proximity(per_sensor, summary);
    double ssm_scale = 1.0;
    bool ssm_stop = false;
    motion.update(summary, dt);
    if (cc.repulsion == RepulsionMode::kVelocity) {
      std::array<double, kMaxCylinders> closing{};
      for (int c = 0; c < kMaxCylinders; ++c)
        closing[static_cast<std::size_t>(c)] = motion.cylinder(c).closing_speed_m_s;
      controller.set_closing_speeds(closing, config_.perception.sensing_range_m);
    }
    if (with_ssm) {
      (void)ssm.update_stop(summary, motion, controller.last_command(), controller.last_velocity(),
                            reaction_s, assessment);
      q_before = controller.last_command();
      v_before = controller.last_velocity();
    }
    if (!scenario_.task.empty()) {
      task_nominal(scenario_, q0, t, q_nominal);
      controller.set_nominal(q_nominal);
    }
    controller.step(summary, q_meas, dt, out);
    if (with_ssm) {
      // As the daemon: the command of a latched stop goes only as a retreat; a held command
      // brakes to rest at the joints' limits (the PXI's hold).
      ssm_scale =
          ssm.scale_for(summary, motion, q_before, v_before, out.q_command, dt, reaction_s, assessment);
      if (assessment.hold) {
        controller.scale_command(0.0, dt, out);
        ssm_stop = true;
        ++result.ssm_stop_frames;
      } else {
        if (assessment.retreat) ++result.ssm_retreat_frames;
        if (ssm_scale < 1.0) {
          controller.scale_command(ssm_scale, dt, out);
          ++result.ssm_scaled_frames;
        }
      }
    }
    pxi.set_target(out.q_command, out.v_command, dt, t_segment);
    t_segment = dt;

    SimulationFrame fr;
    fr.t_s = t;
    fr.mode = ssm_stop ? ControllerMode::kHold : out.mode;
    fr.status = out.status;
    fr.obstacle_points = summary.obstacle_points;
    fr.theta_deg = out.theta_rad * kRadToDeg;
    fr.theta_valid = out.mode == ControllerMode::kCap && out.preparatory_valid;
    fr.q = q_meas;
    if ((q_meas - q_nominal).cwiseAbs().maxCoeff() * kRadToDeg > kReturnedDeg) {
      result.returned_s = std::numeric_limits<double>::infinity();
    } else if (std::isinf(result.returned_s)) {
      result.returned_s = t;
    }
    fr.flags = out.flags;
    fr.limit_scale = out.limit_scale;
    fr.ssm_scale = ssm_scale;
    fr.clearance_m = std::numeric_limits<double>::infinity();
    if (out.mode == ControllerMode::kCap) {
      if (result.cap_frames == 0) result.first_cap_s = t;
      ++result.cap_frames;
      if (out.preparatory_valid) alignment_deg.push_back(std::abs(out.theta_rad) * kRadToDeg);
    }
    // Metrics over the next period at the PXI rate (true geometry).
    bool collided = false;
    for (int s = 1; s <= substeps; ++s) {
      const double ts = dt * s / substeps;
      pxi.sample(ts, q_meas, v_meas, a_meas);
      forward_kinematics(robot_, q_meas, frames_sample);
      const double d = obstacle_clearance(scenario_, t + ts, robot_, frames_sample);
      const double tilt = tilt_angle_rad(Vec3::UnitZ(), frames_sample.tool.linear().col(2)) * kRadToDeg;
      fr.clearance_m = std::min(fr.clearance_m, d);
      fr.tilt_deg = std::max(fr.tilt_deg, tilt);
      collided |= d < 0.0;
      if (d < 0.0 && !result.contact.valid)
        result.contact = measure_contact(scenario_, t + ts, robot_, frames_sample, v_meas);
    }
    result.min_clearance_m = std::min(result.min_clearance_m, fr.clearance_m);
    result.max_tilt_deg = std::max(result.max_tilt_deg, fr.tilt_deg);
    if (collided && result.collisions == 0) result.first_collision_s = t;
    result.collisions += collided ? 1 : 0;
    if (trace != nullptr) trace->push_back(fr);
  }
  pxi.sample(t_segment, q_meas, v_meas, a_meas);
  task_nominal(scenario_, q0, frames * dt, q_nominal);
  result.return_error_deg = (q_meas - q_nominal).cwiseAbs().maxCoeff() * kRadToDeg;
  if (result.return_error_deg > kReturnedDeg) result.returned_s = std::numeric_limits<double>::infinity();
  result.frames = frames;
  if (alignment_deg.empty()) {
    result.vsj_alignment_deg_p50 = std::numeric_limits<double>::quiet_NaN();
  } else {
    const auto mid = alignment_deg.begin() + static_cast<std::ptrdiff_t>(alignment_deg.size() / 2);
    std::nth_element(alignment_deg.begin(), mid, alignment_deg.end());
    double median = *mid;
    if (alignment_deg.size() % 2 == 0)
      median = 0.5 * (median + *std::max_element(alignment_deg.begin(), mid));
    result.vsj_alignment_deg_p50 = median;
  }
  return result;
}

SimulationResult simulate_files(const std::filesystem::path& config_file,
                                const std::filesystem::path& scenario_file, Baseline baseline,
                                std::uint64_t seed, const std::vector<Override>& extra_overrides,
                                std::vector<SimulationFrame>* trace, bool fast_render) {
  const Scenario scenario = load_scenario(scenario_file);
  std::vector<Override> overrides = scenario.overrides;
  overrides.insert(overrides.end(), extra_overrides.begin(), extra_overrides.end());
  const Config config = load_config(config_file, overrides);
  RobotModel robot = scenario.robot.empty() ? load_robot(config) : load_robot(scenario.robot);
  Simulation sim(config, robot, scenario, baseline, seed, fast_render);
  return sim.run(trace);
}

}  // namespace proxguard
