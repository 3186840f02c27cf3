// Config loading and validation. The schema (every key: type, unit, rule, run-time flag,
// documentation) is the table in make_schema() below; defaults are the initialisers in
// config.hpp. Not real-time safe.
#include "proxguard/config/config.hpp"

#include <arpa/inet.h>
#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <deque>
#include <filesystem>
#include <functional>
#include <limits>
#include <map>
#include <optional>
#include <sstream>
#include <string_view>

#include "proxguard/config/yaml_reader.hpp"
#include "proxguard/core/error.hpp"

namespace proxguard {

Iso3 Pose::isometry() const {
  Iso3 t = Iso3::Identity();
  // Fixed-axis roll-pitch-yaw: rotate about base x by roll, then base y by pitch, then base z by yaw.
  t.linear() = (Eigen::AngleAxisd(rpy.z(), Vec3::UnitZ()) * Eigen::AngleAxisd(rpy.y(), Vec3::UnitY()) *
                Eigen::AngleAxisd(rpy.x(), Vec3::UnitX()))
                   .toRotationMatrix();
  t.translation() = xyz;
  return t;
}

namespace {

struct Context;

struct Field {
  std::string key;
  std::string type;  // for docs: real, int, bool, string, path, paths, enum(a|b), vec3, list
  std::string unit;
  std::string rule;  // human-readable rule
  bool runtime = false;
  std::string doc;
  std::function<void(Config&, const yaml::Node&, Context&)> read;
  std::function<std::string(const Config&)> show;
  double min = -HUGE_VAL, max = HUGE_VAL;
  bool min_open = false, max_open = false;
};

struct Context {
  std::filesystem::path base_dir;
  std::string file_label;                    // the config file as shown in messages
  std::map<std::string, yaml::Node> source;  // key -> the node its value was read from
  std::vector<std::string> errors;
  // The fields of the named sensors of this load (lookup()); a deque keeps their addresses.
  std::deque<Field> dynamic;
  std::map<std::string, const Field*> dynamic_index;
  std::vector<std::string> sensor_names;  // named sensors in the order first seen (file, then layers)
  bool too_many_sensors = false;          // a (kMaxSensors + 1)-th name was seen (one error)
};

std::string fmt_double(double v) {
  std::ostringstream os;
  os.precision(10);
  os << v;
  return os.str();
}

/// A YAML double-quoted scalar that reads back as `s`: '"' and '\' escaped, control bytes as
/// \n, \t, \r or \xNN (a raw line break inside quotes would fold into a space).
std::string yaml_quoted(const std::string& s) {
  std::string q = "\"";
  for (const char ch : s) {
    const auto c = static_cast<unsigned char>(ch);
    if (ch == '"' || ch == '\\') {
      q += '\\';
      q += ch;
    } else if (ch == '\n') {
      q += "\\n";
    } else if (ch == '\t') {
      q += "\\t";
    } else if (ch == '\r') {
      q += "\\r";
    } else if (c < 0x20 || c == 0x7F) {
      static constexpr char kHex[] = "0123456789abcdef";
      q += "\\x";
      q += kHex[c >> 4];
      q += kHex[c & 0xF];
    } else {
      q += ch;
    }
  }
  return q + "\"";
}

using DoubleRef = std::function<double&(Config&)>;
using IntRef = std::function<int&(Config&)>;

/// A real number with a closed/open range rule.
using Range = yaml::Bounds;

Range between(double lo, double hi) { return yaml::between(lo, hi); }

Field real(std::string key, std::string unit, Range range, bool runtime, std::string doc, DoubleRef ref) {
  Field f;
  f.key = std::move(key);
  f.type = "real";
  f.unit = std::move(unit);
  f.rule = "must be " + range.text();
  f.runtime = runtime;
  f.doc = std::move(doc);
  f.read = [ref, range](Config& c, const yaml::Node& n, Context&) { ref(c) = n.number(range); };
  f.show = [ref](const Config& c) { return fmt_double(ref(const_cast<Config&>(c))); };
  f.min = range.lo;
  f.max = range.hi;
  f.min_open = range.lo_open;
  f.max_open = range.hi_open;
  return f;
}

Field integer(std::string key, std::string unit, long lo, long hi, bool runtime, std::string doc,
              IntRef ref) {
  Field f;
  f.key = std::move(key);
  f.type = "int";
  f.unit = std::move(unit);
  f.rule = "must be an integer >= " + std::to_string(lo) + " and <= " + std::to_string(hi);
  f.runtime = runtime;
  f.doc = std::move(doc);
  f.read = [ref, lo, hi](Config& c, const yaml::Node& n, Context&) { ref(c) = n.integer(lo, hi); };
  f.show = [ref](const Config& c) { return std::to_string(ref(const_cast<Config&>(c))); };
  f.min = static_cast<double>(lo);
  f.max = static_cast<double>(hi);
  return f;
}

Field boolean(std::string key, bool runtime, std::string doc, std::function<bool&(Config&)> ref) {
  Field f;
  f.key = std::move(key);
  f.type = "bool";
  f.rule = "must be true or false";
  f.runtime = runtime;
  f.doc = std::move(doc);
  f.read = [ref](Config& c, const yaml::Node& n, Context&) { ref(c) = n.boolean(); };
  f.show = [ref](const Config& c) {
    return ref(const_cast<Config&>(c)) ? std::string("true") : std::string("false");
  };
  return f;
}

Field string(std::string key, bool nonempty, bool runtime, std::string doc,
             std::function<std::string&(Config&)> ref) {
  Field f;
  f.key = std::move(key);
  f.type = "string";
  f.rule = nonempty ? "must be a non-empty string" : "must be a string";
  f.runtime = runtime;
  f.doc = std::move(doc);
  f.read = [ref, nonempty](Config& c, const yaml::Node& n, Context&) {
    ref(c) = nonempty ? n.nonempty_text() : n.text();
  };
  f.show = [ref](const Config& c) { return yaml_quoted(ref(const_cast<Config&>(c))); };
  return f;
}

/// An IPv4 or IPv6 address literal (no host names: the daemon resolves nothing at start).
Field address(std::string key, std::string doc, std::function<std::string&(Config&)> ref) {
  Field f;
  f.key = std::move(key);
  f.type = "string";
  f.rule = "must be an IPv4 or IPv6 address (e.g. 127.0.0.1, ::1, 0.0.0.0)";
  f.runtime = false;
  f.doc = std::move(doc);
  f.read = [ref, rule = f.rule](Config& c, const yaml::Node& n, Context&) {
    const std::string text = n.nonempty_text();
    in6_addr buf{};
    if (inet_pton(AF_INET, text.c_str(), &buf) != 1 && inet_pton(AF_INET6, text.c_str(), &buf) != 1)
      n.fail(rule);
    ref(c) = text;
  };
  f.show = [ref](const Config& c) { return yaml_quoted(ref(const_cast<Config&>(c))); };
  return f;
}

Field path(std::string key, bool runtime, std::string doc,
           std::function<std::filesystem::path&(Config&)> ref) {
  Field f;
  f.key = std::move(key);
  f.type = "path";
  f.rule = "must be a path (relative paths resolve against the config file's folder)";
  f.runtime = runtime;
  f.doc = std::move(doc);
  f.read = [ref](Config& c, const yaml::Node& n, Context& ctx) {
    std::filesystem::path p = n.text();
    if (!p.empty() && p.is_relative()) p = (ctx.base_dir / p).lexically_normal();
    ref(c) = p;
  };
  f.show = [ref](const Config& c) { return yaml_quoted(ref(const_cast<Config&>(c)).string()); };
  return f;
}

Field path_list(std::string key, bool runtime, std::string doc,
                std::function<std::vector<std::filesystem::path>&(Config&)> ref) {
  Field f;
  f.key = std::move(key);
  f.type = "paths";
  f.rule = "must be a list of paths (relative paths resolve against the config file's folder)";
  f.runtime = runtime;
  f.doc = std::move(doc);
  f.read = [ref](Config& c, const yaml::Node& n, Context& ctx) {
    std::vector<std::filesystem::path> out;
    for (const yaml::Node& item : n.items(0, std::numeric_limits<std::size_t>::max(), "paths")) {
      std::filesystem::path p = item.nonempty_text();
      if (p.is_relative()) p = (ctx.base_dir / p).lexically_normal();
      out.push_back(p);
    }
    ref(c) = out;
  };
  f.show = [ref](const Config& c) {
    std::string s = "[";
    const auto& v = ref(const_cast<Config&>(c));
    for (std::size_t i = 0; i < v.size(); ++i) s += (i ? ", " : "") + yaml_quoted(v[i].string());
    return s + "]";
  };
  return f;
}

template <class E>
Field enumeration(std::string key, std::vector<std::pair<std::string, E>> names, bool runtime,
                  std::string doc, std::function<E&(Config&)> ref) {
  Field f;
  f.key = std::move(key);
  std::string choices;
  for (const auto& [n, v] : names) choices += (choices.empty() ? "" : ", ") + n;
  f.type = "enum";
  f.rule = "must be one of: " + choices;
  f.runtime = runtime;
  f.doc = std::move(doc);
  std::vector<std::string> spellings;
  for (const auto& [n, v] : names) spellings.push_back(n);
  f.read = [ref, names, spellings](Config& c, const yaml::Node& n, Context&) {
    ref(c) = names[n.choice(spellings)].second;
  };
  f.show = [ref, names](const Config& c) {
    for (const auto& [name, v] : names) {
      if (v == ref(const_cast<Config&>(c))) return name;
    }
    return std::string("?");
  };
  return f;
}

std::string show_list(const double* v, std::size_t n) {
  std::string s = "[";
  for (std::size_t i = 0; i < n; ++i) s += (i ? ", " : "") + fmt_double(v[i]);
  return s + "]";
}

Field vec3(std::string key, std::string unit, double abs_max, bool runtime, std::string doc,
           std::function<Vec3&(Config&)> ref) {
  Field f;
  f.key = std::move(key);
  f.type = "vec3";
  f.unit = std::move(unit);
  f.rule = "must be a list of 3 finite numbers with |v| <= " + fmt_double(abs_max);
  f.runtime = runtime;
  f.doc = std::move(doc);
  f.read = [ref, abs_max](Config& c, const yaml::Node& n, Context&) {
    const auto items = n.items(3, 3, "numbers");
    Vec3 v;
    for (Eigen::Index i = 0; i < 3; ++i)
      v(i) = items[static_cast<std::size_t>(i)].number(yaml::between(-abs_max, abs_max));
    ref(c) = v;
  };
  f.show = [ref](const Config& c) {
    const Vec3& v = ref(const_cast<Config&>(c));
    return show_list(v.data(), 3);
  };
  return f;
}

Field joint_list(std::string key, std::string unit, bool runtime, std::string doc,
                 std::function<std::vector<double>&(Config&)> ref) {
  Field f;
  f.key = std::move(key);
  f.type = "list";
  f.unit = std::move(unit);
  f.rule = "must be a list of at most " + std::to_string(kMaxJoints) + " finite numbers";
  f.runtime = runtime;
  f.doc = std::move(doc);
  f.read = [ref](Config& c, const yaml::Node& n, Context&) {
    ref(c) = n.numbers(0, static_cast<std::size_t>(kMaxJoints));
  };
  f.show = [ref](const Config& c) {
    const auto& v = ref(const_cast<Config&>(c));
    return show_list(v.data(), v.size());
  };
  return f;
}

#define PG_REF(expr) \
  [](Config & c) -> auto& { return c.expr; }

void add_thread(std::vector<Field>& s, const std::string& name, ThreadConfig RealtimeConfig::*member) {
  s.push_back(integer("realtime." + name + ".cpu", "", -1, 1023, false,
                      "CPU the " + name + " thread is pinned to (-1: no affinity)",
                      [member](Config& c) -> int& { return (c.realtime.*member).cpu; }));
  s.push_back(integer("realtime." + name + ".priority", "", 0, 99, false,
                      "SCHED_FIFO priority of the " + name + " thread (0: SCHED_OTHER)",
                      [member](Config& c) -> int& { return (c.realtime.*member).priority; }));
}

/// A sensor name: 1-32 characters of A-Z a-z 0-9 _ -, the first a letter or digit (it names
/// metrics labels and recording folders).
bool valid_sensor_name(std::string_view n) {
  if (n.empty() || n.size() > 32) return false;
  for (std::size_t i = 0; i < n.size(); ++i) {
    const char ch = n[i];
    const bool alnum = (ch >= 'a' && ch <= 'z') || (ch >= 'A' && ch <= 'Z') || (ch >= '0' && ch <= '9');
    if (!alnum && (i == 0 || (ch != '_' && ch != '-'))) return false;
  }
  return true;
}

constexpr const char* kSensorNameRule =
    "must be 1-32 characters of A-Z a-z 0-9 _ -, the first a letter or digit";

#define PG_SREF(expr) \
  [s](Config & c) -> auto& { return s(c).expr; }

/// The keys of one sensor under the prefix `p` ("sensor" or "sensors.<name>"); `s` picks the
/// sensor in a Config. `named`: the name is part of the key, so `<p>.name` must repeat it.
void add_sensor_fields(std::vector<Field>& v, const std::string& p, std::function<SensorConfig&(Config&)> s,
                       const std::string& named = "") {
  {
    Field f = string(p + ".name", true, false,
                     "names the sensor in status, metrics, messages and recordings (unique within sensors:)",
                     PG_SREF(name));
    f.rule = kSensorNameRule;
    f.read = [s, named](Config& c, const yaml::Node& n, Context&) {
      const std::string text = n.nonempty_text();
      if (!valid_sensor_name(text)) n.fail(kSensorNameRule);
      if (!named.empty() && text != named) n.fail("must be the name in its key (" + named + ")");
      s(c).name = text;
    };
    v.push_back(std::move(f));
  }
  v.push_back(enumeration<SensorSource>(
      p + ".source",
      {{"freenect", SensorSource::kFreenect}, {"replay", SensorSource::kReplay}, {"sim", SensorSource::kSim}},
      false, "where depth frames come from", PG_SREF(source)));
  v.push_back(vec3(p + ".pose.xyz", "m", 100.0, false, "sensor optical frame origin in the robot base frame",
                   PG_SREF(pose.xyz)));
  v.push_back(vec3(p + ".pose.rpy", "rad", 2.0 * M_PI, false,
                   "sensor optical frame orientation in the base frame, fixed-axis roll-pitch-yaw (optical "
                   "frame: x right, y down, z along the view)",
                   PG_SREF(pose.rpy)));
  v.push_back(enumeration<CameraModelKind>(
      p + ".camera.model", {{"paper", CameraModelKind::kPaper}, {"pinhole", CameraModelKind::kPinhole}},
      false, "paper: x = d u/w tan(phi_max) (Section 2.1); pinhole: fx fy cx cy", PG_SREF(camera.model)));
  v.push_back(real(p + ".camera.fov_h_deg", "deg", {0.0, 180.0, true, true}, false,
                   "paper model: full horizontal field of view (Kinect v1: 57)", PG_SREF(camera.fov_h_deg)));
  v.push_back(real(p + ".camera.fov_v_deg", "deg", {0.0, 180.0, true, true}, false,
                   "paper model: full vertical field of view (Kinect v1: 43)", PG_SREF(camera.fov_v_deg)));
  v.push_back(real(p + ".camera.fx", "px", {0.0, 10000.0, true, false}, false,
                   "pinhole focal length x at 640x480", PG_SREF(camera.fx)));
  v.push_back(real(p + ".camera.fy", "px", {0.0, 10000.0, true, false}, false,
                   "pinhole focal length y at 640x480", PG_SREF(camera.fy)));
  v.push_back(real(p + ".camera.cx", "px", between(0.0, 640.0), false, "pinhole principal point x at 640x480",
                   PG_SREF(camera.cx)));
  v.push_back(real(p + ".camera.cy", "px", between(0.0, 480.0), false, "pinhole principal point y at 640x480",
                   PG_SREF(camera.cy)));
  v.push_back(enumeration<DepthFormat>(
      p + ".format",
      {{"kinect11", DepthFormat::kKinect11}, {"mm", DepthFormat::kMillimetre}, {"tum", DepthFormat::kTum}},
      false, "depth encoding of the source", PG_SREF(format)));
  v.push_back(real(p + ".fps", "Hz", between(1.0, 120.0), false,
                   "nominal frame rate (stall detection, sim source)", PG_SREF(fps)));
  v.push_back(path(p + ".replay.path", false, "replay source: fakenect dump folder (INDEX.txt) or PNG folder",
                   PG_SREF(replay_path)));
  v.push_back(real(p + ".replay.rate", "", between(0.0, 100.0), false,
                   "replay speed factor: 1 recorded timing, 0 as fast as possible", PG_SREF(replay_rate)));
  v.push_back(
      boolean(p + ".replay.loop", false, "replay source: start over at the end", PG_SREF(replay_loop)));
  v.push_back(path(p + ".sim.scenario", false,
                   "sim source: scenario YAML (default scenarios/paper-demo.yaml)", PG_SREF(sim_scenario)));
  v.push_back(boolean(p + ".sim.loop", false, "sim source: loop the scenario", PG_SREF(sim_loop)));
  v.push_back(real(p + ".sim.rate", "", between(0.0, 100.0), false,
                   "sim source: pace frames at fps * rate in wall time; 0 = as fast as possible (soak)",
                   PG_SREF(sim_rate)));
  v.push_back(real(p + ".sim.noise_m", "m", between(0.0, 0.1), false,
                   "sim source: Gaussian depth noise sigma", PG_SREF(sim_noise_m)));
  v.push_back(integer(p + ".freenect.device", "", 0, 15, false, "freenect source: device index",
                      PG_SREF(freenect_device)));
}

#undef PG_SREF

const std::vector<Field>& schema() {
  static const std::vector<Field> s = [] {
    std::vector<Field> v;
    // --- perception (Section 2) ---
    v.push_back(
        real("perception.kshp", "", between(1.0, 3.0), true,
             "sensing height parameter Kshp: each cylinder's band is 0 < z < Kshp * l_k (Section 2.3; >= 1 "
             "covers the whole link, above 3 the band reaches far past the next joint)",
             PG_REF(perception.kshp)));
    v.push_back(real("perception.sensing_range_m", "m", {0.0, 4.0, true, false}, true,
                     "sensing range SR, measured from the cylinder axis; must exceed every cylinder radius",
                     PG_REF(perception.sensing_range_m)));
    v.push_back(enumeration<Classification>(
        "perception.classification", {{"union", Classification::kUnion}, {"paper", Classification::kPaper}},
        false, "union: any-cylinder semantics; paper: Table 1 stage by stage",
        PG_REF(perception.classification)));
    v.push_back(boolean("perception.decimate", false,
                        "640x480 -> 320x240, nearest depth of each 2x2 block wins",
                        PG_REF(perception.decimate)));
    v.push_back(real("perception.min_depth_m", "m", {0.0, 10.0, true, false}, false,
                     "valid range gating: nearest valid depth", PG_REF(perception.min_depth_m)));
    v.push_back(real("perception.max_depth_m", "m", between(0.0, 10.0), false,
                     "valid range gating: farthest valid depth", PG_REF(perception.max_depth_m)));
    v.push_back(integer("perception.min_obstacle_points", "points", 0, 50, true,
                        "speckle rejection: fewer obstacle points per cylinder count as none (a 10 x 10 cm "
                        "obstacle at 4 m covers about 54 points of the 320 x 240 image)",
                        PG_REF(perception.min_obstacle_points)));
    v.push_back(real("perception.min_obstacle_area_m2", "m^2", between(0.0, 0.01), true,
                     "speckle rejection: smaller obstacle area per cylinder counts as none (at most a "
                     "10 x 10 cm patch)",
                     PG_REF(perception.min_obstacle_area_m2)));
    v.push_back(boolean("perception.self_filter", false,
                        "self-filter: a point inside a padded body capsule of the robot file is manipulator "
                        "whatever the cylinders say, and pushes nothing",
                        PG_REF(perception.self_filter)));
    v.push_back(real("perception.self_padding_m", "m", between(0.0, 0.2), false,
                     "self-filter: added to every body capsule's radius (covers depth noise, calibration "
                     "and joint-state lag)",
                     PG_REF(perception.self_padding_m)));
    v.push_back(enumeration<Occlusion>(
        "perception.occlusion", {{"ignore", Occlusion::kIgnore}, {"conservative", Occlusion::kConservative}},
        false,
        "space behind a measured surface: ignore = free (the paper); conservative = the first "
        "perception.occlusion_depth_m behind a surface that is not the arm may be occupied and pushes "
        "(union classification only; docs/perception.md, Occlusion)",
        PG_REF(perception.occlusion)));
    v.push_back(real("perception.occlusion_depth_m", "m", between(0.0, 1.0), false,
                     "occlusion: depth behind a measured surface that may be occupied (0.3: about the "
                     "depth of an adult torso; a surface farther than this in front of a sensing volume "
                     "hides it without pushing)",
                     PG_REF(perception.occlusion_depth_m)));
    // --- sensor ---
    add_sensor_fields(v, "sensor", [](Config& c) -> SensorConfig& { return c.sensors.front(); });
    // --- robot ---
    v.push_back(path("robot.description", false,
                     "robot YAML (DH chain, limits, cylinders) or URDF (a name ending in .urdf)",
                     PG_REF(robot.description)));
    v.push_back(joint_list("robot.home", "rad", false, "home joint angles; empty: the robot file's home",
                           PG_REF(robot.home)));
    v.push_back(path("robot.overlay", false,
                     "URDF only: overlay YAML (home, accelerations, cylinders, preparatory, tool); empty: "
                     "<urdf stem>.overlay.yaml next to the URDF when it exists",
                     PG_REF(robot.overlay)));
    v.push_back(string("robot.base_link", false, false,
                       "URDF only: first link of the chain (the robot base frame); empty: the root link",
                       PG_REF(robot.base_link)));
    v.push_back(string("robot.tip_link", false, false,
                       "URDF only: last link of the chain (the overlay's flange pose is relative to it); "
                       "empty: the end of the longest chain (most movable joints)",
                       PG_REF(robot.tip_link)));
    v.push_back(path_list("robot.package_paths", false,
                          "URDF only: roots of package://NAME/rest mesh names (tried as <root>/NAME/rest, "
                          "then <root>/rest); empty: the URDF's folder, then its parent",
                          PG_REF(robot.package_paths)));
    // --- controller (Sections 3, 4) ---
    v.push_back(real("controller.repulsive_gain_m_per_n", "m/N", between(0.0, 1000.0), true,
                     "dx_i = gain * f_i (eq. 3)", PG_REF(control.repulsive_gain_m_per_n)));
    v.push_back(real("controller.max_displacement_m", "m", {0.0, 0.1, true, false}, true,
                     "clamp of |dx_i| per cycle", PG_REF(control.max_displacement_m)));
    v.push_back(real("controller.repulsive_min_area_m2", "m^2", between(0.0, 1.0), true,
                     "f_i (eq. 3) is scaled as if the obstacle points covered at least this area (0 = off)",
                     PG_REF(control.repulsive_min_area_m2)));
    v.push_back(real("controller.dls_damping_max", "", between(0.0, 1.0), false,
                     "damped least squares: lambda at sigma_min = 0", PG_REF(control.dls_damping_max)));
    v.push_back(real("controller.dls_sigma_threshold", "", {0.0, 1.0, true, false}, false,
                     "damping starts below this singular value", PG_REF(control.dls_sigma_threshold)));
    v.push_back(real("controller.preparatory_gain", "", between(0.0, 1.0), true,
                     "fraction of theta (eq. 4) applied per cycle (eq. 5)",
                     PG_REF(control.preparatory_gain)));
    v.push_back(real("controller.preparatory_rate_max_rad_s", "rad/s", {0.0, 10.0, true, false}, true,
                     "rate limit of the preparatory term", PG_REF(control.preparatory_rate_max_rad_s)));
    v.push_back(boolean("controller.task_constraint", false, "keep the tool z axis upright (eqs. 6-8)",
                        PG_REF(control.task_constraint)));
    v.push_back(real("controller.constraint_epsilon", "", {0.0, 0.1, true, false}, false,
                     "projection tolerance on the tilt error", PG_REF(control.constraint_epsilon)));
    v.push_back(integer("controller.constraint_max_iterations", "", 1, 100, false,
                        "Newton-Raphson iteration bound", PG_REF(control.constraint_max_iterations)));
    v.push_back(real("controller.attraction_gain", "", between(0.0, 1.0), true,
                     "normal mode: fraction of the error to the nominal pose per cycle",
                     PG_REF(control.attraction_gain)));
    v.push_back(integer("controller.cap_enter_frames", "frames", 1, 1000, true,
                        "frames with obstacles before entering cap", PG_REF(control.cap_enter_frames)));
    v.push_back(integer("controller.cap_leave_frames", "frames", 1, 10000, true,
                        "frames without obstacles before leaving cap", PG_REF(control.cap_leave_frames)));
    v.push_back(real("controller.obstacle_memory_distance_m", "m", between(0.0, 1.0), true,
                     "an obstacle last seen closer than this to a cylinder surface is remembered when it "
                     "disappears",
                     PG_REF(control.obstacle_memory_distance_m)));
    v.push_back(integer("controller.obstacle_memory_frames", "frames", 0, 10000, true,
                        "frames cap mode goes on with the last summary after a close obstacle disappeared",
                        PG_REF(control.obstacle_memory_frames)));
    v.push_back(real("controller.position_margin_rad", "rad", between(0.0, 0.5), false,
                     "margin inside the joint position limits", PG_REF(control.position_margin_rad)));
    v.push_back(enumeration<PreparatoryJoints>(
        "controller.preparatory_joints",
        {{"cylinder", PreparatoryJoints::kCylinder}, {"vsj", PreparatoryJoints::kVsj}}, true,
        "preparatory term (eq. 5): cylinder = the smallest step of the joints that move the cylinder "
        "cancelling theta; "
        "vsj = the paper's literal single-joint form",
        PG_REF(control.preparatory_joints)));
    v.push_back(real("controller.preparatory_min_sensitivity", "rad/rad", between(0.0, 1.0), true,
                     "no preparatory step when |d theta' / dq| is below this",
                     PG_REF(control.preparatory_min_sensitivity)));
    v.push_back(boolean("controller.interpolation_safe_limits", false,
                        "limit commands so the PXI's Hermite interpolation stays within the joint limits",
                        PG_REF(control.interpolation_safe_limits)));
    v.push_back(enumeration<RepulsionMode>(
        "controller.repulsion", {{"static", RepulsionMode::kStatic}, {"velocity", RepulsionMode::kVelocity}},
        true,
        "repulsive step (eq. 3): static = the paper's; velocity = multiplied by min(1 + v T / SR, "
        "repulsion_max_gain), v the obstacle's closing speed",
        PG_REF(control.repulsion)));
    v.push_back(
        real("controller.repulsion_lookahead_s", "s", between(0.0, 5.0), true,
             "T of the velocity-aware repulsion: the step grows by the closing speed's travel in T over SR",
             PG_REF(control.repulsion_lookahead_s)));
    v.push_back(real("controller.repulsion_max_gain", "", between(1.0, 10.0), true,
                     "largest factor of the velocity-aware repulsion", PG_REF(control.repulsion_max_gain)));
    v.push_back(enumeration<TrajectoryMode>(
        "controller.trajectory", {{"hermite", TrajectoryMode::kHermite}, {"c2", TrajectoryMode::kC2}}, false,
        "PXI interpolation: hermite (stable) or c2 (the paper's, unstable)", PG_REF(control.trajectory)));
    // --- speed and separation monitoring (ISO/TS 15066 5.5.4; docs/control.md) ---
    v.push_back(boolean("ssm.enabled", false,
                        "speed-and-separation supervisor after the controller: speed scaling below the "
                        "protective separation distance S_p, protective stop (hold, reason ssm) below S_p "
                        "at rest",
                        PG_REF(ssm.enabled)));
    v.push_back(enumeration<HumanSpeed>(
        "ssm.human_speed", {{"measured", HumanSpeed::kMeasured}, {"standard", HumanSpeed::kStandard}}, false,
        "v_h of S_h: measured = each cylinder's filtered closing speed minus the arm's own; standard = "
        "ISO 13855's 1.6 m/s (2.0 m/s closer than 0.5 m)",
        PG_REF(ssm.human_speed)));
    v.push_back(real("ssm.intrusion_distance_m", "m", between(0.0, 1.0), false,
                     "C: how far a body part can reach before it is detected (ISO 13855 from the detection "
                     "capability)",
                     PG_REF(ssm.intrusion_distance_m)));
    v.push_back(real("ssm.sensor_uncertainty_m", "m", between(0.0, 1.0), false,
                     "Z_d: position uncertainty of the measured obstacle", PG_REF(ssm.sensor_uncertainty_m)));
    v.push_back(real("ssm.robot_uncertainty_m", "m", between(0.0, 1.0), false,
                     "Z_r: position uncertainty of the arm", PG_REF(ssm.robot_uncertainty_m)));
    v.push_back(real("ssm.sensor_latency_s", "s", between(0.0, 1.0), false,
                     "part of T_r: from the exposure of a frame to its host receipt",
                     PG_REF(ssm.sensor_latency_s)));
    v.push_back(real("ssm.min_processing_s", "s", between(0.0, 1.0), false,
                     "part of T_r: floor of the measured receipt -> sent p99.9 (used until it is measured)",
                     PG_REF(ssm.min_processing_s)));
    v.push_back(real("ssm.resume_margin_m", "m", between(0.0, 1.0), false,
                     "a protective stop ends when every separation exceeds its stop distance by this",
                     PG_REF(ssm.resume_margin_m)));
    v.push_back(
        boolean("ssm.retreat", false,
                "a surface moving away from its closest obstacle is not slowed, and a protective stop "
                "lets such a command go; false: every motion is limited and a stop holds",
                PG_REF(ssm.retreat)));
    v.push_back(real("ssm.motion_alpha", "", {0.0, 1.0, true, false}, false,
                     "alpha-beta filter of each cylinder's separation: position gain",
                     PG_REF(ssm.motion_alpha)));
    v.push_back(real("ssm.motion_beta", "", {0.0, 2.0, true, false}, false,
                     "alpha-beta filter: rate gain (stable for 0 < beta < 4 - 2 alpha)",
                     PG_REF(ssm.motion_beta)));
    // --- link to the PXI ---
    v.push_back(string("link.pxi.host", true, false, "PXI address (the PXI listens)", PG_REF(link.pxi_host)));
    v.push_back(integer("link.pxi.port", "", 1, 65535, false, "PXI TCP port", PG_REF(link.pxi_port)));
    v.push_back(real("link.connect_timeout_s", "s", {0.0, 60.0, true, false}, false, "TCP connect timeout",
                     PG_REF(link.connect_timeout_s)));
    v.push_back(real("link.reconnect_min_s", "s", {0.0, 60.0, true, false}, false,
                     "first reconnection back-off", PG_REF(link.reconnect_min_s)));
    v.push_back(real("link.reconnect_max_s", "s", {0.0, 60.0, true, false}, false,
                     "largest reconnection back-off", PG_REF(link.reconnect_max_s)));
    v.push_back(real("link.heartbeat_period_s", "s", {0.0, 5.0, true, false}, false, "heartbeat period",
                     PG_REF(link.heartbeat_period_s)));
    v.push_back(real("link.heartbeat_timeout_s", "s", {0.0, 10.0, true, false}, false,
                     "peer silent this long = link down", PG_REF(link.heartbeat_timeout_s)));
    v.push_back(real("link.pxi_rate_hz", "Hz", between(10.0, 20000.0), false,
                     "PXI interpolation rate (simulator)", PG_REF(link.pxi_rate_hz)));
    v.push_back(real("link.pxi_state_rate_hz", "Hz", between(1.0, 2000.0), false,
                     "joint-state stream rate (simulator)", PG_REF(link.pxi_state_rate_hz)));
    // --- real-time ---
    v.push_back(enumeration<RealtimePolicy>(
        "realtime.policy", {{"enforce", RealtimePolicy::kEnforce}, {"warn", RealtimePolicy::kWarn}}, false,
        "enforce: any real-time set-up failure is fatal; warn: log once and go on", PG_REF(realtime.policy)));
    v.push_back(boolean("realtime.lock_memory", false, "mlockall(MCL_CURRENT | MCL_FUTURE) at start",
                        PG_REF(realtime.lock_memory)));
    add_thread(v, "capture", &RealtimeConfig::capture);
    add_thread(v, "classify", &RealtimeConfig::classify);
    add_thread(v, "control", &RealtimeConfig::control);
    add_thread(v, "link", &RealtimeConfig::link);
    add_thread(v, "monitor", &RealtimeConfig::monitor);
    v.push_back(integer("realtime.frame_pool_size", "frames", 2, 64, false,
                        "preallocated depth frames in the pool", PG_REF(realtime.frame_pool_size)));
    // --- deadline monitor ---
    v.push_back(real("monitor.budget_ms", "ms", between(1.0, 1000.0), false,
                     "deadline from host receipt to command written to the socket",
                     PG_REF(monitor.budget_ms)));
    v.push_back(integer("monitor.hold_after_consecutive_misses", "frames", 1, 1000, false,
                        "K: consecutive deadline misses that command hold",
                        PG_REF(monitor.hold_after_consecutive_misses)));
    v.push_back(real("monitor.stall_frames", "frame periods", {0.0, 30.0, true, false}, false,
                     "no frame for this long = sensor stall (hold)", PG_REF(monitor.stall_frames)));
    v.push_back(integer("monitor.min_sensors", "sensors", 0, kMaxSensors, false,
                        "sensors that must be delivering frames for the arm to move (the others may "
                        "stall: their sensing is dropped from the fusion); 0 = every configured sensor",
                        PG_REF(monitor.min_sensors)));
    v.push_back(integer("monitor.history", "cycles", 8, 100000, false,
                        "cycle records kept in the black-box ring", PG_REF(monitor.history)));
    v.push_back(real("monitor.max_tracking_error_rad", "rad", between(0.01, 3.14159), false,
                     "largest difference commanded - measured (absolute, any joint) for two control "
                     "cycles in a row before hold (reason tracking)",
                     PG_REF(monitor.max_tracking_error_rad)));
    v.push_back(real("monitor.max_state_age_ms", "ms", between(1.0, 1000.0), false,
                     "newest PXI joint state older than this (or its sequence not advancing) = "
                     "stale: hold (reason state-stale); heartbeats do not count",
                     PG_REF(monitor.max_state_age_ms)));
    // --- control socket ---
    v.push_back(path("control.socket", false, "Unix socket of the status/control protocol",
                     PG_REF(control_socket.socket)));
    v.push_back(path("control.overrides_file", false,
                     "where `proxguardctl set --persist` writes (default overrides.yaml next to the config "
                     "file); read after the config file (and the sim scenario) at start and on reload",
                     PG_REF(control_socket.overrides_file)));
    v.push_back(string("control.group", false, false,
                       "group allowed to send changing requests (root always is)",
                       PG_REF(control_socket.group)));
    v.push_back(integer("control.max_request_bytes", "bytes", 64, 1048576, false,
                        "larger requests are refused", PG_REF(control_socket.max_request_bytes)));
    v.push_back(integer("control.max_clients", "clients", 1, 1024, false,
                        "connections served at once; one more closes the client idle the longest",
                        PG_REF(control_socket.max_clients)));
    v.push_back(real("control.idle_timeout_s", "s", between(0.1, 3600.0), false,
                     "a client that sends no complete request for this long is closed",
                     PG_REF(control_socket.idle_timeout_s)));
    // --- logging, metrics ---
    v.push_back(enumeration<std::string>("logging.level",
                                         {{"trace", "trace"},
                                          {"debug", "debug"},
                                          {"info", "info"},
                                          {"warn", "warn"},
                                          {"error", "error"},
                                          {"critical", "critical"},
                                          {"off", "off"}},
                                         true, "log level (overridden by --log-level)",
                                         PG_REF(logging.level)));
    v.push_back(
        boolean("metrics.enabled", false, "serve Prometheus metrics on 127.0.0.1", PG_REF(metrics.enabled)));
    v.push_back(
        integer("metrics.port", "", 1, 65535, false, "metrics port (loopback only)", PG_REF(metrics.port)));
    v.push_back(boolean("metrics.required", false,
                        "true: a metrics port that cannot be bound fails the start; false: warn, run without "
                        "metrics",
                        PG_REF(metrics.required)));
    v.push_back(integer("metrics.max_connections", "connections", 1, 1024, false,
                        "metrics connections open at once (more wait in the listen queue)",
                        PG_REF(metrics.max_connections)));
    v.push_back(real("metrics.idle_timeout_s", "s", between(0.1, 60.0), false,
                     "a metrics connection that has not sent its request or read the answer within this "
                     "is closed",
                     PG_REF(metrics.idle_timeout_s)));
    // --- live view ---
    v.push_back(boolean("view.enabled", false, "serve the live 3D view (HTTP + WebSocket, read-only)",
                        PG_REF(view.enabled)));
    v.push_back(address("view.address",
                        "view server address: 127.0.0.1 (loopback), ::1, or an interface's "
                        "address to let other machines look (0.0.0.0: every interface)",
                        PG_REF(view.address)));
    v.push_back(integer("view.port", "", 1, 65535, false, "view server TCP port", PG_REF(view.port)));
    v.push_back(boolean("view.required", false,
                        "true: a view address/port that cannot be bound fails the start; false: warn, run "
                        "without the view",
                        PG_REF(view.required)));
    v.push_back(real("view.rate_hz", "Hz", between(1.0, 30.0), false,
                     "frames sent to the browsers per second (each one is a snapshot of the classify "
                     "thread; at most one per sensor frame)",
                     PG_REF(view.rate_hz)));
    v.push_back(integer("view.max_points", "points", 1000, 307200, false,
                        "points per frame sent (the valid pixels decimated by a regular stride)",
                        PG_REF(view.max_points)));
    v.push_back(integer("view.max_connections", "connections", 1, 1024, false,
                        "HTTP and WebSocket connections open at once (more wait in the listen queue)",
                        PG_REF(view.max_connections)));
    v.push_back(integer("view.max_message_bytes", "bytes", 64, 1048576, false,
                        "a WebSocket message from a browser larger than this closes its connection (the "
                        "page sends none)",
                        PG_REF(view.max_message_bytes)));
    v.push_back(real("view.idle_timeout_s", "s", between(0.1, 60.0), false,
                     "an HTTP request not sent or an answer not read within this is closed",
                     PG_REF(view.idle_timeout_s)));
    v.push_back(path("view.three_dir", false,
                     "three.js folder (three.min.js, examples/js/controls/OrbitControls.js): Debian's "
                     "libjs-three",
                     PG_REF(view.three_dir)));
    return v;
  }();
  return s;
}

#undef PG_REF

const Field* find_static(const std::string& key) {
  for (const auto& f : schema()) {
    if (f.key == key) return &f;
  }
  return nullptr;
}

constexpr std::string_view kSensorsPrefix = "sensors.";

/// "sensors.<name>.<rest>" split into name and rest (rest may be empty: "sensors.<name>").
bool split_sensor_key(const std::string& key, std::string& name, std::string& rest) {
  if (key.compare(0, kSensorsPrefix.size(), kSensorsPrefix) != 0) return false;
  const std::size_t from = kSensorsPrefix.size();
  const std::size_t dot = key.find('.', from);
  name = key.substr(from, dot == std::string::npos ? std::string::npos : dot - from);
  rest = dot == std::string::npos ? std::string() : key.substr(dot + 1);
  return true;
}

/// The schema row that describes `key`: a static key, or for "sensors.<name>.<rest>" the row of
/// "sensor.<rest>" (type, rule and run-time flag are the same). For properties only: reading a
/// named sensor's value needs lookup().
const Field* find_field(const std::string& key) {
  std::string name, rest;
  if (split_sensor_key(key, name, rest)) {
    return valid_sensor_name(name) && !rest.empty() ? find_static("sensor." + rest) : nullptr;
  }
  return find_static(key);
}

/// Registers the named sensor `name` (valid) in this load: its fields are made once and live in
/// the context. False, with one error for the whole load, when it would be the
/// (kMaxSensors + 1)-th name (so a hostile file cannot make fields without bound).
bool register_sensor(const std::string& name, const std::string& key, const yaml::Node* where, Context& ctx) {
  if (std::find(ctx.sensor_names.begin(), ctx.sensor_names.end(), name) != ctx.sensor_names.end())
    return true;
  if (ctx.sensor_names.size() >= static_cast<std::size_t>(kMaxSensors)) {
    if (!ctx.too_many_sensors) {
      const std::string rule = "sensors: at most " + std::to_string(kMaxSensors) + " sensors (" + name +
                               " would be the " + std::to_string(kMaxSensors + 1) + "th)";
      ctx.errors.push_back(where != nullptr ? where->key_message(rule)
                                            : yaml::message(ctx.file_label, key, rule));
    }
    ctx.too_many_sensors = true;
    return false;
  }
  ctx.sensor_names.push_back(name);
  std::vector<Field> fields;
  add_sensor_fields(
      fields, std::string(kSensorsPrefix) + name,
      [name](Config& c) -> SensorConfig& {
        for (auto& sc : c.sensors) {
          if (sc.name == name) return sc;
        }
        // load_tree() creates every named sensor before reading; not reached.
        c.sensors.push_back(SensorConfig{});
        c.sensors.back().name = name;
        return c.sensors.back();
      },
      name);
  for (auto& f : fields) {
    ctx.dynamic.push_back(std::move(f));
    ctx.dynamic_index.emplace(ctx.dynamic.back().key, &ctx.dynamic.back());
  }
  return true;
}

/// The field of `key` for reading it in this load: a static key, or a key of a named sensor
/// (registering the sensor). nullptr for an unknown key or a sensor past the limit.
const Field* lookup(const std::string& key, Context& ctx, const yaml::Node* where = nullptr) {
  std::string name, rest;
  if (!split_sensor_key(key, name, rest)) return find_static(key);
  if (rest.empty() || !valid_sensor_name(name) || !register_sensor(name, key, where, ctx)) return nullptr;
  auto it = ctx.dynamic_index.find(key);
  return it == ctx.dynamic_index.end() ? nullptr : it->second;
}

bool is_section(const std::string& prefix) {
  std::string name, rest;
  if (prefix == "sensors") return true;
  if (split_sensor_key(prefix, name, rest)) {
    return valid_sensor_name(name) && (rest.empty() || is_section("sensor." + rest));
  }
  for (const auto& f : schema()) {
    if (f.key.size() > prefix.size() && f.key.compare(0, prefix.size(), prefix) == 0 &&
        f.key[prefix.size()] == '.') {
      return true;
    }
  }
  return false;
}

/// Read one value; a failure is collected, not thrown, so one run reports every bad key.
void read_field(const Field& f, Config& cfg, const yaml::Node& value, Context& ctx) {
  try {
    f.read(cfg, value, ctx);
    ctx.source.insert_or_assign(f.key, value);
  } catch (const ConfigError& e) {
    ctx.errors.emplace_back(e.what());
  }
}

struct Entry {
  const Field* field = nullptr;
  yaml::Node node;
};

void collect(const yaml::Node& node, std::vector<Entry>& out, Context& ctx, bool runtime_only,
             const std::string& prefix = "");

/// The list form of `sensors:`: each item is a map with a `name`; its keys become
/// `sensors.<name>.<key>`.
void collect_sensor_list(const yaml::Node& list, std::vector<Entry>& out, Context& ctx, bool runtime_only) {
  std::vector<yaml::Node> items;
  try {
    items = list.items(1, static_cast<std::size_t>(kMaxSensors), "sensors");
  } catch (const ConfigError& e) {
    ctx.errors.emplace_back(e.what());
    return;
  }
  std::map<std::string, std::string> seen;  // name -> the key of the item that has it
  for (const yaml::Node& item : items) {
    try {
      const yaml::Node name_node = item.at("name");
      const std::string name = name_node.nonempty_text();
      if (!valid_sensor_name(name)) name_node.fail(kSensorNameRule);
      if (auto [it, fresh] = seen.emplace(name, item.key()); !fresh)
        name_node.fail("must be unique within sensors (" + it->second + " has it too)");
      collect(item, out, ctx, runtime_only, std::string(kSensorsPrefix) + name);
    } catch (const ConfigError& e) {
      ctx.errors.emplace_back(e.what());
    }
  }
}

/// Collect the leaves of a map: every leaf must be a schema key (a run-time key when
/// `runtime_only`), every map a section. Keys may be nested or dotted ("controller.gain: 1").
/// `prefix` (not empty) replaces the node's own key as the dotted path of its members (the
/// items of the `sensors:` list).
void collect(const yaml::Node& node, std::vector<Entry>& out, Context& ctx, bool runtime_only,
             const std::string& prefix) {
  std::vector<std::pair<std::string, yaml::Node>> members;
  try {
    members = node.entries();
  } catch (const ConfigError& e) {
    ctx.errors.emplace_back(e.what());
    return;
  }
  for (const auto& [name, value] : members) {
    const std::string key = prefix.empty() ? value.key() : prefix + "." + name;
    std::string sensor, rest;
    const bool sensor_key = split_sensor_key(key, sensor, rest);
    if (key == "sensors" && value.is_list()) {
      collect_sensor_list(value, out, ctx, runtime_only);
    } else if (key == "sensors" && (!value.is_map() || value.size() == 0)) {
      ctx.errors.push_back(value.message(
          "must be a non-empty list of sensors (maps, each with a name) or a map of sensor names"));
    } else if (sensor_key && !valid_sensor_name(sensor)) {
      ctx.errors.push_back(value.key_message("sensor name " + std::string(kSensorNameRule)));
    } else if (sensor_key && !register_sensor(sensor, key, &value, ctx)) {
      // Past the sensor limit: reported once (register_sensor), its keys are not read.
    } else if (const Field* f = lookup(key, ctx, &value)) {
      if (runtime_only && !f->runtime) {
        ctx.errors.push_back(value.key_message(
            "not a run-time key (an overrides file holds only values of `proxguardctl set --persist`; "
            "put it in the config file)"));
      } else {
        out.push_back({f, value});
      }
    } else if (is_section(key)) {
      collect(value, out, ctx, runtime_only, prefix.empty() ? "" : key);
    } else {
      ctx.errors.push_back(value.key_message("unknown key"));
    }
  }
}

std::string error_text(const std::vector<std::string>& errors) {
  std::string all;
  for (const auto& e : errors) all += (all.empty() ? "" : "\n") + e;
  return all;
}

/// A rule over several keys, reported at the node `key` was read from (or the file's name when
/// it is a default).
void cross_fail(Context& ctx, const std::string& key, const std::string& shown, const std::string& rule) {
  if (auto it = ctx.source.find(key); it != ctx.source.end()) {
    ctx.errors.push_back(it->second.message(rule));
  } else {
    ctx.errors.push_back(yaml::message(ctx.file_label, key, rule, shown));
  }
}

void cross_checks(const Config& c, Context& ctx) {
  if (!(c.ssm.motion_beta < 4.0 - 2.0 * c.ssm.motion_alpha)) {
    cross_fail(ctx, "ssm.motion_beta", fmt_double(c.ssm.motion_beta),
               "must be < 4 - 2 * ssm.motion_alpha (" + fmt_double(4.0 - 2.0 * c.ssm.motion_alpha) +
                   "): otherwise the alpha-beta filter is unstable");
  }
  if (!(c.perception.min_depth_m < c.perception.max_depth_m)) {
    cross_fail(ctx, "perception.min_depth_m", fmt_double(c.perception.min_depth_m),
               "must be < perception.max_depth_m (" + fmt_double(c.perception.max_depth_m) + ")");
  }
  if (c.perception.occlusion == Occlusion::kConservative &&
      c.perception.classification == Classification::kPaper) {
    cross_fail(ctx, "perception.occlusion", "conservative",
               "needs perception.classification: union (the paper's Table 1 stages have no hidden "
               "points); set perception.occlusion: ignore to classify as the paper does");
  }
  if (c.perception.sensing_range_m > c.perception.max_depth_m) {
    cross_fail(ctx, "perception.sensing_range_m", fmt_double(c.perception.sensing_range_m),
               "must be <= perception.max_depth_m (" + fmt_double(c.perception.max_depth_m) + ")");
  }
  if (c.link.reconnect_min_s > c.link.reconnect_max_s) {
    cross_fail(ctx, "link.reconnect_min_s", fmt_double(c.link.reconnect_min_s),
               "must be <= link.reconnect_max_s (" + fmt_double(c.link.reconnect_max_s) + ")");
  }
  if (c.link.heartbeat_timeout_s <= c.link.heartbeat_period_s) {
    cross_fail(ctx, "link.heartbeat_timeout_s", fmt_double(c.link.heartbeat_timeout_s),
               "must be > link.heartbeat_period_s (" + fmt_double(c.link.heartbeat_period_s) + ")");
  }
  if (c.monitor.min_sensors > static_cast<int>(c.sensors.size())) {
    cross_fail(ctx, "monitor.min_sensors", std::to_string(c.monitor.min_sensors),
               "must be <= the number of configured sensors (" + std::to_string(c.sensors.size()) +
                   "); 0 means every sensor");
  }
  for (std::size_t i = 0; i < c.sensors.size(); ++i) {
    const SensorConfig& sc = c.sensors[i];
    const std::string k = c.sensor_key(i);
    if (sc.source == SensorSource::kReplay && sc.replay_path.empty()) {
      cross_fail(ctx, k + ".replay.path", "\"\"", "must be set when " + k + ".source is replay");
    }
  }
}

/// Named sensors: every name seen in this load (`sensors:` items and keys, in the order first
/// seen: the file's, then the later layers'), each with the defaults; they replace the one
/// default sensor. A `sensor.*` key beside them is an error (one form or the other).
void make_named_sensors(Config& cfg, const std::vector<const Entry*>& entries, Context& ctx) {
  if (ctx.sensor_names.empty()) return;
  for (const Entry* e : entries) {
    if (e->field->key.compare(0, 7, "sensor.") == 0) {
      ctx.errors.push_back(e->node.message(
          "a sensor: key beside sensors: (give one sensor as sensor: or every sensor under sensors:)"));
      break;
    }
  }
  const SensorConfig defaults = cfg.sensors.front();
  cfg.sensors.clear();
  for (const auto& n : ctx.sensor_names) {
    cfg.sensors.push_back(defaults);
    cfg.sensors.back().name = n;
  }
  cfg.sensor_list = true;
}

struct Layer {
  ValueOrigin origin = ValueOrigin::kConfigFile;
  std::vector<Entry> entries;
};

/// The entries of one layer. A missing file of a file layer gives no entries.
Layer layer_entries(const ConfigLayer& l, Context& ctx, Config& cfg) {
  Layer out;
  out.origin = l.origin;
  const bool runtime_only = l.origin == ValueOrigin::kOverridesFile;
  if (!l.file.empty()) {
    std::error_code ec;
    if (!std::filesystem::exists(l.file, ec)) return out;
    const yaml::Node root = yaml::load_file(l.file, std::string(origin_name(l.origin)));
    if (l.origin == ValueOrigin::kOverridesFile) cfg.overrides_loaded = l.file;
    if (!root.is_null()) collect(root, out.entries, ctx, runtime_only);
  }
  for (const auto& o : l.values) {
    const std::string label = o.where.empty() ? "--set " + o.key + "=" + o.value : o.where;
    const Field* f = lookup(o.key, ctx);
    if (f == nullptr && ctx.too_many_sensors) throw ConfigError(error_text(ctx.errors));
    if (f == nullptr) throw ConfigError(yaml::message(label, o.key, "unknown key"));
    if (runtime_only && !f->runtime) throw ConfigError(yaml::message(label, o.key, "not a run-time key"));
    out.entries.push_back({f, yaml::parse(o.value, label, o.key, false)});
  }
  return out;
}

Config load_tree(const std::optional<yaml::Node>& root, const std::filesystem::path& file,
                 const std::filesystem::path& base_dir, const std::vector<ConfigLayer>& extra) {
  Context ctx;
  ctx.base_dir = base_dir;
  ctx.file_label = file.empty() ? std::string("<defaults>") : file.string();
  Config cfg;
  cfg.source = file;
  // Defaults that depend on where the config lives.
  cfg.robot.description = (base_dir / "robots/ss-arm-1.yaml").lexically_normal();
  cfg.sensor().sim_scenario = (base_dir / "scenarios/paper-demo.yaml").lexically_normal();
  cfg.control_socket.overrides_file = (base_dir / "overrides.yaml").lexically_normal();
  std::vector<Layer> layers;
  layers.push_back({ValueOrigin::kConfigFile, {}});
  if (root && !root->is_null()) collect(*root, layers.back().entries, ctx, false);
  for (const auto& l : extra) layers.push_back(layer_entries(l, ctx, cfg));
  // The last layer (and within it the last entry) that gives a key wins; only it is read, so a
  // --set can replace a file's bad value.
  struct Winner {
    std::size_t layer = 0, index = 0;
    std::string replaced;
  };
  std::map<const Field*, Winner> winners;
  std::vector<const Entry*> in_order;  // every entry, layer by layer
  for (std::size_t li = 0; li < layers.size(); ++li) {
    for (std::size_t ei = 0; ei < layers[li].entries.size(); ++ei) {
      const Entry& e = layers[li].entries[ei];
      in_order.push_back(&e);
      auto [it, fresh] = winners.try_emplace(e.field, Winner{li, ei, {}});
      if (!fresh) {
        const Entry& previous = layers[it->second.layer].entries[it->second.index];
        // One file giving a key twice (a nested and a dotted spelling, a list item and a
        // pasted line) is an error: which one the operator meant is not known.
        const bool from_file =
            layers[li].origin == ValueOrigin::kConfigFile || layers[li].origin == ValueOrigin::kOverridesFile;
        if (from_file && it->second.layer == li) {
          ctx.errors.push_back(e.node.key_message(e.field->key + " given twice in this file (also at " +
                                                  previous.node.where() + ")"));
        }
        it->second = Winner{li, ei, previous.node.where()};
      }
    }
  }
  make_named_sensors(cfg, in_order, ctx);
  for (std::size_t li = 0; li < layers.size(); ++li) {
    for (std::size_t ei = 0; ei < layers[li].entries.size(); ++ei) {
      const Entry& e = layers[li].entries[ei];
      const Winner& w = winners.at(e.field);
      if (w.layer != li || w.index != ei) continue;
      const std::size_t before = ctx.errors.size();
      read_field(*e.field, cfg, e.node, ctx);
      if (ctx.errors.size() == before)
        cfg.sources[e.field->key] = ValueSource{layers[li].origin, e.node.where(), e.node.flow(), w.replaced};
    }
  }
  if (ctx.errors.empty()) cross_checks(cfg, ctx);
  if (!ctx.errors.empty()) throw ConfigError(error_text(ctx.errors));
  return cfg;
}

}  // namespace

const char* origin_name(ValueOrigin origin) {
  switch (origin) {
    case ValueOrigin::kDefault:
      return "default";
    case ValueOrigin::kConfigFile:
      return "config file";
    case ValueOrigin::kScenario:
      return "scenario";
    case ValueOrigin::kOverridesFile:
      return "overrides file";
    case ValueOrigin::kCommandLine:
      return "--set";
  }
  return "?";
}

std::string Config::sensor_key(std::size_t i) const {
  return sensor_list ? std::string(kSensorsPrefix) + sensors.at(i).name : std::string("sensor");
}

std::string Config::where(const std::string& key) const {
  if (auto it = sources.find(key); it != sources.end()) return it->second.where;
  return source.empty() ? std::string("<defaults>") : source.string();
}

Override parse_override(const std::string& arg) {
  const auto eq = arg.find('=');
  if (eq == std::string::npos || eq == 0) {
    throw ConfigError("--set " + arg + ": expected KEY=VALUE (VALUE is parsed as YAML)");
  }
  return {arg.substr(0, eq), arg.substr(eq + 1)};
}

Config load_config_layers(const std::filesystem::path& file, const std::vector<ConfigLayer>& layers) {
  const yaml::Node root = yaml::load_file(file, "config file");
  const auto base = std::filesystem::absolute(file).parent_path();
  return load_tree(root, file, base, layers);
}

Config load_config(const std::filesystem::path& file, const std::vector<Override>& overrides) {
  return load_config_layers(file, {ConfigLayer{ValueOrigin::kCommandLine, {}, overrides}});
}

Config default_config(const std::filesystem::path& base_dir, const std::vector<Override>& overrides) {
  return load_tree(std::nullopt, {}, std::filesystem::absolute(base_dir),
                   {ConfigLayer{ValueOrigin::kCommandLine, {}, overrides}});
}

std::string dump_config(const Config& config, bool with_sources) {
  std::ostringstream os;
  os << "# effective proxguard configuration";
  if (!config.source.empty()) os << " (from " << config.source.string() << ")";
  os << "\n# key: value  # unit; rule; [runtime] = may change while the daemon runs\n";
  std::string section;
  const auto line = [&](const Field& f) {
    os << f.key << ": " << f.show(config) << "  # " << (f.unit.empty() ? "" : f.unit + "; ") << f.rule
       << (f.runtime ? " [runtime]" : "");
    if (with_sources) {
      const auto it = config.sources.find(f.key);
      if (it == config.sources.end()) {
        os << " (default)";
      } else {
        os << " (" << origin_name(it->second.origin) << " " << it->second.where << ")";
      }
    }
    os << "\n";
  };
  for (const auto& f : schema()) {
    const std::string top = f.key.substr(0, f.key.find('.'));
    const bool sensor_key = top == "sensor";
    if (top != section) {
      section = top;
      os << "\n";
      if (sensor_key && config.sensor_list) {
        // Every sensor of the list under its name, in the list's order.
        for (std::size_t i = 0; i < config.sensors.size(); ++i) {
          const std::string name = config.sensors[i].name;
          std::vector<Field> fields;
          add_sensor_fields(
              fields, config.sensor_key(i), [i](Config& c) -> SensorConfig& { return c.sensors.at(i); },
              name);
          if (i > 0) os << "\n";
          for (const auto& nf : fields) line(nf);
        }
      }
    }
    if (sensor_key && config.sensor_list) continue;
    line(f);
  }
  return os.str();
}

bool is_runtime_key(const std::string& dotted_key) {
  const Field* f = find_field(dotted_key);
  return f != nullptr && f->runtime;
}

std::vector<SchemaEntry> config_schema() {
  std::vector<SchemaEntry> out;
  // Relative defaults ("robots/ss-arm-1.yaml"): they resolve against the config file's folder.
  const Config defaults = load_tree(std::nullopt, {}, {}, {});
  for (const auto& f : schema())
    out.push_back({f.key, f.type, f.unit, f.show(defaults), f.rule, f.runtime, f.doc, f.min, f.max,
                   f.min_open, f.max_open});
  return out;
}

std::vector<Override> read_overrides_file(const std::filesystem::path& file) {
  std::error_code ec;
  if (!std::filesystem::exists(file, ec)) return {};
  const yaml::Node root = yaml::load_file(file, "overrides file");
  if (root.is_null()) return {};
  Context ctx;
  std::vector<Entry> entries;
  collect(root, entries, ctx, true);
  if (!ctx.errors.empty()) throw ConfigError(error_text(ctx.errors));
  std::vector<Override> out;
  for (const auto& e : entries) out.push_back({e.field->key, e.node.flow(), e.node.where()});
  return out;
}

namespace {

[[noreturn]] void io_fail(const std::string& what) { throw Error(what + ": " + std::strerror(errno)); }

void write_all(int fd, const std::string& text, const std::string& name) {
  std::size_t done = 0;
  while (done < text.size()) {
    const ssize_t n = ::write(fd, text.data() + done, text.size() - done);
    if (n < 0) {
      if (errno == EINTR) continue;
      io_fail(name + ": cannot write");
    }
    done += static_cast<std::size_t>(n);
  }
}

}  // namespace

void write_overrides_file(const std::filesystem::path& file, const std::vector<Override>& values,
                          const std::function<void(const std::filesystem::path&)>& validate) {
  std::string text =
      "# proxguard overrides: values changed with `proxguardctl set --persist`, applied over the\n"
      "# config file (and the sim scenario) at start and on reload; --set on the command line wins.\n"
      "# Written by proxguardd (temporary file, fsync, rename); run-time keys only. Delete a line\n"
      "# to fall back to the config file's value.\n";
  for (const auto& o : values) {
    const std::string label = "--set " + o.key + "=" + o.value;
    const Field* f = find_field(o.key);
    if (f == nullptr) throw ConfigError(yaml::message(label, o.key, "unknown key"));
    if (!f->runtime) throw ConfigError(yaml::message(label, o.key, "not a run-time key"));
    const std::string flow = yaml::parse(o.value, label, o.key, false).flow();
    if (flow.empty() || flow.find_first_of("\r\n") != std::string::npos)
      throw ConfigError(yaml::message(label, o.key, "must be a single-line YAML value"));
    text += o.key + ": " + flow + "\n";
  }
  const std::filesystem::path dir =
      file.parent_path().empty() ? std::filesystem::path(".") : file.parent_path();
  std::string tmp = (dir / ("." + file.filename().string() + ".XXXXXX")).string();
  const int fd = ::mkstemp(tmp.data());
  if (fd < 0) io_fail(dir.string() + ": cannot create a temporary file for " + file.filename().string());
  const auto discard = [&] { ::unlink(tmp.c_str()); };
  try {
    if (::fchmod(fd, 0644) != 0) io_fail(tmp + ": cannot set its mode");
    write_all(fd, text, tmp);
    if (::fsync(fd) != 0) io_fail(tmp + ": fsync failed");
  } catch (...) {
    ::close(fd);
    discard();
    throw;
  }
  if (::close(fd) != 0) {
    discard();
    io_fail(tmp + ": close failed");
  }
  try {
    if (validate) validate(tmp);
  } catch (const ConfigError& e) {
    discard();
    // Name the file as it would be written, not the temporary one.
    std::string m = e.what();
    for (auto pos = m.find(tmp); pos != std::string::npos; pos = m.find(tmp, pos + file.string().size()))
      m.replace(pos, tmp.size(), file.string());
    throw ConfigError(m);
  } catch (...) {
    discard();
    throw;
  }
  if (::rename(tmp.c_str(), file.c_str()) != 0) {
    const int err = errno;
    discard();
    errno = err;
    io_fail(file.string() + ": cannot rename " + tmp + " over it");
  }
  const int dfd = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (dfd < 0) io_fail(dir.string() + ": cannot open the folder to fsync it");
  const int rc = ::fsync(dfd);
  const int err = errno;
  ::close(dfd);
  errno = err;
  if (rc != 0) io_fail(dir.string() + ": fsync of the folder failed");
}

}  // namespace proxguard
