// Closed-loop simulator (Section 4.2 of the paper): offline, single-threaded, no sockets. Every
// frame period it samples the plant (the PXI trajectory generator, trajectory.hpp) as the
// measured joints, renders a depth frame of the scene (render.hpp), classifies it
// (classify.hpp), runs the Controller (controller.hpp) and hands the command to the generator,
// which is sampled at link.pxi_rate_hz for the metrics (collisions, clearance, tilt, return
// error, VSJ alignment, and at the first contact how hard it was: contact.hpp). Baselines:
// none, repulsive, full, ssm, full+ssm.
// Real-time safety: none needed; construction allocates everything (renderer, classifier,
// buffers; throws ConfigError / InputError). run() is deterministic for a given seed.
// The Simulation owns its renderer, classifier, controller and generator.
// Steps and metrics: docs/control.md, "Section 4.2: the closed-loop simulator".
#pragma once

#include <cstdint>
#include <limits>
#include <memory>
#include <vector>

#include "proxguard/config/config.hpp"
#include "proxguard/control/controller.hpp"
#include "proxguard/model/robot.hpp"
#include "proxguard/perception/classify.hpp"
#include "proxguard/sim/contact.hpp"
#include "proxguard/sim/render.hpp"
#include "proxguard/sim/scenario.hpp"
#include "proxguard/sim/trajectory.hpp"

namespace proxguard {

/// none: no avoidance; repulsive: no preparatory term; full: the paper's controller; ssm: no
/// avoidance, the speed-and-separation supervisor (control/ssm.hpp) only; full_ssm: full with the
/// supervisor after it. Only the *ssm baselines run the supervisor, whatever config.ssm.enabled.
enum class Baseline { kNone, kRepulsive, kFull, kSsm, kFullSsm };

struct SimulationResult {
  int collisions = 0;
  double min_clearance_m = 0.0;
  double max_tilt_deg = 0.0;
  /// Largest joint error (deg) at the end against the nominal pose there (the initial pose, or
  /// the task's pose at the end: scenario.hpp, task_nominal()).
  double return_error_deg = 0.0;
  double vsj_alignment_deg_p50 = 0.0;  ///< NaN when there was no cap frame with a valid V_obs'
  int cap_frames = 0;
  int frames = 0;
  /// Time of the first frame in cap mode / of the first frame with a collision; +infinity when
  /// there was none (the Monte Carlo avoidability criterion, monte_carlo.hpp, uses them).
  double first_cap_s = std::numeric_limits<double>::infinity();
  double first_collision_s = std::numeric_limits<double>::infinity();
  /// Time of the first frame from which every joint stays within 1 deg of the nominal pose (the
  /// initial pose, or the task's pose at that time) to the end (0 when it never left);
  /// +infinity when the arm is not back at the end.
  double returned_s = 0.0;
  int ssm_stop_frames = 0;     ///< frames held by the supervisor's protective stop (*ssm baselines)
  int ssm_scaled_frames = 0;   ///< frames whose command the supervisor slowed
  int ssm_retreat_frames = 0;  ///< frames of a latched stop whose command went as a retreat
  /// The first contact (the first PXI-rate sample with a negative clearance): how hard it was
  /// (contact.hpp). valid false when the run had none.
  ContactMetrics contact;
};

/// Per-frame trace (for tests and plots).
struct SimulationFrame {
  double t_s = 0.0;
  ControllerMode mode = ControllerMode::kNormal;
  ControllerStatus status = ControllerStatus::kOk;
  double clearance_m = 0.0;  ///< smallest over the frame's PXI samples
  double tilt_deg = 0.0;     ///< largest over the frame's PXI samples
  int obstacle_points = 0;
  double theta_deg = 0.0;
  bool theta_valid = false;
  std::uint32_t flags = 0;   ///< ControllerOutput::flags
  double limit_scale = 1.0;  ///< ControllerOutput::limit_scale
  double ssm_scale = 1.0;    ///< the supervisor's speed scale (0 in its protective stop)
  JointVec q;                ///< plant joints at the frame time
};

class Simulation {
 public:
  /// `config` is the effective configuration (scenario overrides already applied); `robot` its
  /// robot (the scenario's when it names one). Not real-time safe.
  /// `fast_render`: with perception.decimate and the paper camera model, render directly at the
  /// decimated resolution (320x240) and classify without decimation: the same rays as the pixel
  /// centres of the decimated image up to the 2x2 block choice, 4x fewer rays (tests use it).
  Simulation(const Config& config, const RobotModel& robot, const Scenario& scenario, Baseline baseline,
             std::uint64_t seed, bool fast_render = false);

  /// Run the whole scenario. `trace` (optional) receives one entry per frame. Not real-time
  /// safe (allocates the result and the trace).
  SimulationResult run(std::vector<SimulationFrame>* trace = nullptr);

 private:
  Config config_;
  RobotModel robot_;
  Scenario scenario_;
  Baseline baseline_;
  std::uint64_t seed_;
  bool fast_render_;
};

/// Convenience for the tool and tests: load the config (with the scenario's overrides, then
/// `extra_overrides`), the scenario and the robot, and run. Throws ConfigError / InputError.
/// Not real-time safe.
SimulationResult simulate_files(const std::filesystem::path& config_file,
                                const std::filesystem::path& scenario_file, Baseline baseline,
                                std::uint64_t seed, const std::vector<Override>& extra_overrides = {},
                                std::vector<SimulationFrame>* trace = nullptr, bool fast_render = false);

}  // namespace proxguard
