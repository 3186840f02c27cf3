// The typed configuration of proxguard, loaded from YAML (config/proxguard.yaml documents every
// key). Every key has a type, unit, default, rule and a run-time-changeable flag in one table
// (lib/src/config_schema.cpp); load_config() throws ConfigError naming file:line, key, value
// and rule. Loading is not real-time safe.
#pragma once

#include <array>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <limits>
#include <map>
#include <string>
#include <utility>
#include <vector>

#include "proxguard/core/types.hpp"

namespace proxguard {

enum class Classification { kUnion, kPaper };
/// What the classifier assumes behind a measured surface (docs/perception.md, "Occlusion"):
/// kIgnore: nothing (unseen space is free); kConservative: the first
/// perception.occlusion_depth_m behind a surface that is not the arm may be occupied.
enum class Occlusion { kIgnore, kConservative };
enum class SensorSource { kFreenect, kReplay, kSim };
enum class CameraModelKind { kPaper, kPinhole };
enum class DepthFormat { kKinect11, kMillimetre, kTum };
enum class RealtimePolicy { kEnforce, kWarn };
enum class TrajectoryMode { kHermite, kC2 };
/// Joints the preparatory term (eq. 5) may move: the VSJ only (literal eq. 5) or every joint
/// that moves the VSJ cylinder's frame (minimum-norm, default). See preparatory.hpp.
enum class PreparatoryJoints { kCylinder, kVsj };
/// Human speed of the speed-and-separation supervisor: the measured closing speed of each
/// cylinder's obstacle, or ISO 13855's 1.6 m/s (2.0 m/s closer than 0.5 m).
enum class HumanSpeed { kMeasured, kStandard };
/// Repulsive step (eq. 3): static = the paper's; velocity = grown with the obstacle's closing
/// speed (controller.hpp, docs/control.md "Velocity-aware repulsion").
enum class RepulsionMode { kStatic, kVelocity };

struct Pose {
  Vec3 xyz = Vec3::Zero();  ///< metres
  Vec3 rpy = Vec3::Zero();  ///< fixed-axis roll, pitch, yaw, radians
  [[nodiscard]] Iso3 isometry() const;
};

struct CameraConfig {
  CameraModelKind model = CameraModelKind::kPaper;
  double fov_h_deg = 57.0;                                ///< paper model: full horizontal field of view
  double fov_v_deg = 43.0;                                ///< paper model: full vertical field of view
  double fx = 585.0, fy = 585.0, cx = 319.5, cy = 239.5;  ///< pinhole, pixels at 640x480
};

struct PerceptionConfig {
  double kshp = 1.2;              ///< sensing height parameter Kshp (>= 1), run-time
  double sensing_range_m = 0.45;  ///< SR from the cylinder axis, metres, run-time
  Classification classification = Classification::kUnion;
  bool decimate = true;      ///< 640x480 -> 320x240, nearest of each 2x2 block
  double min_depth_m = 0.5;  ///< valid range gating
  double max_depth_m = 4.0;
  int min_obstacle_points = 8;               ///< speckle rejection per cylinder
  double min_obstacle_area_m2 = 0.0;         ///< speckle rejection per cylinder
  bool self_filter = true;                   ///< body capsules label manipulator points, restart
  double self_padding_m = 0.03;              ///< added to every body capsule's radius, metres, restart
  Occlusion occlusion = Occlusion::kIgnore;  ///< restart (docs/perception.md, "Occlusion")
  double occlusion_depth_m = 0.3;  ///< tau: hidden depth behind a surface that may be occupied, restart
};

/// Most depth sensors one configuration may list (`sensors:`).
inline constexpr int kMaxSensors = 4;

struct SensorConfig {
  /// Names the sensor in status, metrics, messages and recordings: 1-32 characters of
  /// A-Z a-z 0-9 _ -, the first a letter or digit; unique within `sensors:`.
  std::string name = "main";
  SensorSource source = SensorSource::kSim;
  Pose pose;  ///< sensor optical frame in the robot base frame
  CameraConfig camera;
  DepthFormat format = DepthFormat::kKinect11;
  int width = 640, height = 480;
  double fps = 30.0;
  std::filesystem::path replay_path;  ///< resolved against the config folder
  double replay_rate = 1.0;           ///< 1 = recorded timing, 0 = as fast as possible
  bool replay_loop = false;
  std::filesystem::path sim_scenario;  ///< resolved against the config folder
  bool sim_loop = true;
  double sim_rate = 1.0;     ///< 1 = real time at fps, 0 = as fast as possible
  double sim_noise_m = 0.0;  ///< extra Gaussian depth noise of the sim source
  int freenect_device = 0;
};

struct RobotConfig {
  std::filesystem::path description;  ///< robot YAML or URDF, resolved against the config folder
  std::vector<double> home;           ///< joint angles, radians (empty = the robot file's home)
  /// URDF only: the overlay YAML (empty = `<urdf stem>.overlay.yaml` next to the URDF if present)
  std::filesystem::path overlay;
  std::string base_link;  ///< URDF only: first link of the chain (empty = the root link)
  std::string tip_link;   ///< URDF only: last link of the chain (empty = end of the longest chain)
  /// URDF only: roots for package:// mesh names (empty = the URDF's folder and its parent)
  std::vector<std::filesystem::path> package_paths;
};

struct ControlConfig {
  double repulsive_gain_m_per_n = 1.0;  ///< dx_i = gain * f_i (eq. 3)
  double max_displacement_m = 0.01;     ///< clamp of |dx_i| per cycle
  /// f_i is scaled up as if the obstacle points covered at least this area (0 = eq. 3 as is):
  /// the escape of a small or partly visible obstacle does not shrink with its area.
  double repulsive_min_area_m2 = 0.01;
  double dls_damping_max = 0.05;      ///< damped least squares: lambda at sigma = 0
  double dls_sigma_threshold = 0.05;  ///< damping starts below this singular value
  double preparatory_gain = 0.3;      ///< fraction of theta (eq. 4) applied per cycle
  double preparatory_rate_max_rad_s = 0.5;
  bool task_constraint = true;  ///< keep the tool z axis upright (eqs. 6-8)
  double constraint_epsilon = 1e-6;
  int constraint_max_iterations = 10;
  double attraction_gain = 0.15;  ///< normal mode: fraction of the error per cycle
  int cap_enter_frames = 2;       ///< hysteresis
  int cap_leave_frames = 10;
  /// An obstacle last seen closer than this to a cylinder's surface that then disappears (inside
  /// the cylinder volume, where Section 2.3 labels it manipulator, or occluded) is assumed to be
  /// still there: cap mode goes on with its last proximity summary for up to
  /// obstacle_memory_frames frames (0 disables). See controller.hpp.
  double obstacle_memory_distance_m = 0.10;
  int obstacle_memory_frames = 30;
  double position_margin_rad = 0.05;
  TrajectoryMode trajectory = TrajectoryMode::kHermite;
  PreparatoryJoints preparatory_joints = PreparatoryJoints::kCylinder;  ///< cylinder | vsj
  double preparatory_min_sensitivity = 0.05;  ///< rad/rad: |d theta'/dq| below it, no preparatory step
  /// Limit the commands so that the PXI's Hermite interpolation of them stays within the joint
  /// limits: blended knot velocity v_k = u_k + beta (u_k - v_{k-1}) and |u_k - v_{k-1}| <=
  /// a_max dt / (4 - 2 beta), |v_k| <= v_max (see controller.hpp, kKnotVelocityBlend).
  bool interpolation_safe_limits = true;
  /// velocity: dx_i and its clamp are multiplied by g_i = min(1 + max(0, v_i) T / SR, g_max),
  /// v_i the closing speed of cylinder i's obstacle, T = repulsion_lookahead_s.
  RepulsionMode repulsion = RepulsionMode::kStatic;
  double repulsion_lookahead_s = 0.3;
  double repulsion_max_gain = 3.0;
};

/// Speed and separation monitoring (ISO/TS 15066 5.5.4; lib/include/proxguard/control/ssm.hpp,
/// docs/control.md "Speed and separation monitoring").
struct SsmConfig {
  bool enabled = true;
  HumanSpeed human_speed = HumanSpeed::kMeasured;
  double intrusion_distance_m = 0.05;  ///< C: intrusion before detection (detection capability)
  double sensor_uncertainty_m = 0.02;  ///< Z_d: position uncertainty of the obstacle
  double robot_uncertainty_m = 0.01;   ///< Z_r: position uncertainty of the arm
  double sensor_latency_s = 0.033;     ///< part of T_r: exposure to host receipt of a frame
  double min_processing_s = 0.002;     ///< part of T_r: floor of the measured receipt -> sent p99.9
  double resume_margin_m = 0.05;       ///< a protective stop ends when every separation exceeds
                                       ///< its stop distance by this much
  /// A surface moving away from its closest obstacle (directed speed and braking travel both
  /// away) is not slowed, and a protective stop lets such a command go (docs/control.md,
  /// "Retreat"); false: ISO/TS 15066 eq. (1) limits every motion and a stop holds.
  bool retreat = true;
  double motion_alpha = 0.5;    ///< alpha-beta filter of each cylinder's separation
  double motion_beta = 0.1667;  ///< (alpha 0.5, beta 1/6: critically damped)
};

struct LinkConfig {
  std::string pxi_host = "127.0.0.1";
  int pxi_port = 30330;
  double connect_timeout_s = 1.0;
  double reconnect_min_s = 0.1;
  double reconnect_max_s = 2.0;
  double heartbeat_period_s = 0.1;
  double heartbeat_timeout_s = 0.3;
  double pxi_rate_hz = 1000.0;       ///< PXI interpolation rate (simulator)
  double pxi_state_rate_hz = 100.0;  ///< joint-state stream rate (simulator)
};

struct ThreadConfig {
  int cpu = -1;      ///< -1 = no affinity
  int priority = 0;  ///< SCHED_FIFO priority, 0 = SCHED_OTHER
};

struct RealtimeConfig {
  RealtimePolicy policy = RealtimePolicy::kEnforce;
  bool lock_memory = true;
  ThreadConfig capture{1, 70}, classify{1, 72}, control{1, 75}, link{1, 85}, monitor{0, 80};
  int frame_pool_size = 8;
};

struct MonitorConfig {
  double budget_ms = 33.0;
  int hold_after_consecutive_misses = 3;
  double stall_frames = 2.0;  ///< stall after this many frame periods without a frame
  /// Sensors that must deliver (none stalled) for the arm to move; 0 = every configured sensor.
  int min_sensors = 0;
  int history = 256;                     ///< cycle records kept (black box)
  double max_tracking_error_rad = 0.25;  ///< commanded - measured bound (tracking.hpp)
  double max_state_age_ms = 50.0;        ///< newest joint state older than this = stale (hold)
};

struct ControlSocketConfig {
  std::filesystem::path socket = "/run/proxguard/control.sock";
  /// Where `proxguardctl set --persist` writes (resolved against the config folder; default
  /// overrides.yaml next to the config file). The config file itself is never rewritten.
  std::filesystem::path overrides_file;
  std::string group = "proxguard";
  int max_request_bytes = 4096;
  int max_clients = 64;         ///< a further client closes the one idle the longest
  double idle_timeout_s = 5.0;  ///< a client without a complete request for this long is closed
};

struct LoggingConfig {
  std::string level = "info";
};

struct MetricsConfig {
  bool enabled = false;
  int port = 9733;              ///< loopback only
  bool required = false;        ///< true: a port that cannot be bound fails the start
  int max_connections = 16;     ///< open at once; more wait in the listen queue
  double idle_timeout_s = 5.0;  ///< a connection silent this long is closed
};

/// The live view (daemon/ops/view_server.hpp): an HTTP + WebSocket server of one read-only page.
struct ViewConfig {
  bool enabled = false;
  std::string address = "127.0.0.1";  ///< IPv4 or IPv6 literal the server binds (loopback by default)
  int port = 9734;
  bool required = false;         ///< true: an address/port that cannot be bound fails the start
  double rate_hz = 15.0;         ///< frames sent to the browsers per second (at most sensor.fps)
  int max_points = 20000;        ///< points per frame after decimation
  int max_connections = 16;      ///< HTTP + WebSocket connections open at once; more wait in the listen queue
  int max_message_bytes = 4096;  ///< a browser's WebSocket message larger than this closes the connection
  double idle_timeout_s = 5.0;   ///< an HTTP request not sent / answer not read within this is closed
  std::filesystem::path three_dir = "/usr/share/javascript/three";  ///< Debian's libjs-three
};

/// Where a configuration value came from, lowest layer first (a later layer wins).
enum class ValueOrigin { kDefault, kConfigFile, kScenario, kOverridesFile, kCommandLine };

/// "default", "config file", "scenario", "overrides file", "--set".
const char* origin_name(ValueOrigin origin);

struct ValueSource {
  ValueOrigin origin = ValueOrigin::kDefault;
  std::string where;     ///< "<file>:<line>:<col>" (scenario values: plus the scenario key), "--set k=v"
  std::string value;     ///< the value as written (flow YAML)
  std::string replaced;  ///< `where` of the lower layer's value it replaced ("" = the default)
};

struct Config {
  std::filesystem::path source;  ///< file it was loaded from, empty for built-in defaults
  /// Dotted key -> where its value came from; keys at their default are absent.
  std::map<std::string, ValueSource> sources;
  /// The overrides file that was read (empty when none was read: absent file or no such layer).
  std::filesystem::path overrides_loaded;
  PerceptionConfig perception;
  /// The depth sensors, never empty, in the order of the file: one `sensor:` block (named
  /// "main" unless `sensor.name` says otherwise) or every entry of `sensors:`.
  std::vector<SensorConfig> sensors{SensorConfig{}};
  /// True when the sensors came from `sensors:` (dump_config then writes `sensors.<name>.*`).
  bool sensor_list = false;
  RobotConfig robot;
  ControlConfig control;
  SsmConfig ssm;
  LinkConfig link;
  RealtimeConfig realtime;
  MonitorConfig monitor;
  ControlSocketConfig control_socket;
  LoggingConfig logging;
  MetricsConfig metrics;
  ViewConfig view;

  /// The position shown in messages about `key`: where its value came from, else the config
  /// file (or "<defaults>").
  [[nodiscard]] std::string where(const std::string& key) const;
  /// The first sensor (the only one of a `sensor:` block): the one the single-sensor tools and
  /// the daemon use.
  [[nodiscard]] SensorConfig& sensor() { return sensors.front(); }
  [[nodiscard]] const SensorConfig& sensor() const { return sensors.front(); }
  /// The dotted key prefix of sensor `i` ("sensor" or "sensors.<name>").
  [[nodiscard]] std::string sensor_key(std::size_t i) const;
};

/// One `--set dotted.key=VALUE` override; VALUE is parsed as YAML.
struct Override {
  std::string key;
  std::string value;
  std::string where;  ///< position shown in messages; empty: "--set KEY=VALUE"
  Override() = default;
  Override(std::string k, std::string v, std::string w = {})
      : key(std::move(k)), value(std::move(v)), where(std::move(w)) {}
};

/// One layer of values on top of the config file: the values of a YAML file (`file` not
/// empty; nested or dotted keys; skipped when the file does not exist) or key=value pairs.
struct ConfigLayer {
  ValueOrigin origin = ValueOrigin::kCommandLine;
  std::filesystem::path file;
  std::vector<Override> values;
};

/// Parse "key=value" (throws ConfigError naming the argument when there is no '=').
Override parse_override(const std::string& arg);

/// Load, apply overrides, validate. Throws ConfigError: one line per bad key,
/// `<file>:<line>:<col>: <key>: <rule> (got <value>)` (`--set <key>=<value>` in place of the
/// position for an override). Not real-time safe.
Config load_config(const std::filesystem::path& file, const std::vector<Override>& overrides = {});

/// The config file, then `layers` in order (a later layer's value of a key wins; a key given by
/// a later layer is not read from an earlier one). A layer of kind kOverridesFile may hold only
/// run-time keys. Every value's origin is recorded in Config::sources. Throws ConfigError as
/// load_config. Not real-time safe.
Config load_config_layers(const std::filesystem::path& file, const std::vector<ConfigLayer>& layers);

/// Built-in defaults (no file) with overrides. Relative paths resolve against `base_dir`.
Config default_config(const std::filesystem::path& base_dir, const std::vector<Override>& overrides = {});

/// The effective configuration as YAML (every key, documented), for `proxguard config check`;
/// `with_sources` appends where each value came from ("(from <where>)", "(default)").
std::string dump_config(const Config& config, bool with_sources = false);

/// The values of an overrides file (a YAML map of run-time keys, nested or dotted), in file
/// order, each with its position in `where`; empty when the file does not exist or holds no
/// keys. Throws ConfigError naming file:line:col for anything else. Not real-time safe.
std::vector<Override> read_overrides_file(const std::filesystem::path& file);

/// Writes `values` (dotted run-time keys, values as YAML flow text on one line) to `file` so
/// that it cannot be lost or left half-written: a temporary file in the same folder, write,
/// fsync, `validate(temporary)` (throws to refuse; the temporary file is removed and `file`
/// stays as it was), rename over `file`, fsync the folder. Throws ConfigError for a value that
/// is not a run-time key or not single-line YAML, Error naming the file and errno for I/O.
/// Not real-time safe.
void write_overrides_file(const std::filesystem::path& file, const std::vector<Override>& values,
                          const std::function<void(const std::filesystem::path&)>& validate);

/// True when the dotted key may change while the daemon runs (perception.kshp, ...).
bool is_runtime_key(const std::string& dotted_key);

/// One row of the schema, for documentation and `proxguard config schema`.
struct SchemaEntry {
  std::string key, type, unit, default_value, rule;
  bool runtime = false;
  std::string doc;
  /// Numeric bounds of real and int keys (+-infinity when unbounded), for tools and tests.
  double min = -std::numeric_limits<double>::infinity();
  double max = std::numeric_limits<double>::infinity();
  bool min_open = false, max_open = false;
};

/// The whole schema in declaration order. Not real-time safe.
std::vector<SchemaEntry> config_schema();

}  // namespace proxguard
