// `proxguard view --config F (--depth FRAME --joints q1,...,qn | --replay DIR) [--address A]
// [--port N] [--seconds S] [--set K=V ...]`: the live view's page (docs/view.md) for one depth
// frame or a recording (a `proxguardctl record` folder: INDEX.txt, d-*.pgm, frames.csv with the
// measured joints and modes), so that a sensor pose and the cylinder model can be checked before
// anything moves. Classifies with the config's perception keys, as `proxguard classify` does.
// Serves until SIGINT / SIGTERM (or --seconds).
#include <signal.h>
#include <time.h>

#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <exception>
#include <filesystem>
#include <fstream>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include "cli.hpp"
#include "commands.hpp"
#include "ops/view_frame.hpp"
#include "ops/view_server.hpp"
#include "proxguard/config/config.hpp"
#include "proxguard/core/error.hpp"
#include "proxguard/model/robot.hpp"
#include "proxguard/perception/camera.hpp"
#include "proxguard/perception/classify.hpp"
#include "proxguard/perception/depth_io.hpp"
#include "proxguard/perception/force_law.hpp"
#include "proxguard/perception/recording.hpp"
#include "tool_support.hpp"

namespace proxguard::tool {

namespace {

struct ViewOptions {
  std::string config_file, depth_file, joints_text, replay_dir, address = "127.0.0.1";
  int port = 9734;
  double seconds = 0.0;
  DepthFileFormat format = DepthFileFormat::kAuto;
  std::vector<Override> overrides;
};

/// One recorded frame: its depth file, time, mode and measured joints.
struct ReplayFrame {
  std::filesystem::path file;
  double t_s = 0.0;
  std::string mode = "normal";
  JointVec q;
};

/// Classifies frames as the daemon's classify thread does (cylinders and body capsules at the
/// frame's joint state) into a ViewFrame.
class FrameClassifier {
 public:
  FrameClassifier(const Config& cfg, RobotModel robot) : cfg_(cfg), robot_(std::move(robot)) {
    table_.build(SigmoidForceLaw{1.0, cfg.perception.sensing_range_m, 6.0}, cfg.perception.sensing_range_m);
  }

  void classify(const DepthImage& img, const JointVec& q, const std::string& what, daemon::ViewFrame& f) {
    if (img.width != cfg_.sensor().width || img.height != cfg_.sensor().height) {
      throw InputError(what + ": image is " + std::to_string(img.width) + "x" + std::to_string(img.height) +
                       " but sensor.width x sensor.height is " + std::to_string(cfg_.sensor().width) + "x" +
                       std::to_string(cfg_.sensor().height));
    }
    if (!classifier_) {
      camera_ =
          std::make_unique<Camera>(cfg_.sensor().camera, img.width, img.height, cfg_.perception.decimate);
      classifier_ =
          std::make_unique<Classifier>(*camera_, img.width, img.height, cfg_.perception.decimate, img.format,
                                       DepthGate::from(cfg_.perception), robot_.num_cylinders);
    }
    const Iso3 base_from_sensor = cfg_.sensor().pose.isometry();
    LinkFrames frames;
    forward_kinematics(robot_, q, frames);
    std::vector<CylinderPose> cylinders(static_cast<std::size_t>(robot_.num_cylinders));
    for (int k = 0; k < robot_.num_cylinders; ++k) {
      const auto& spec = robot_.cylinders[static_cast<std::size_t>(k)];
      cylinders[static_cast<std::size_t>(k)] = CylinderPose{
          cylinder_frame(robot_, frames, k).inverse() * base_from_sensor, spec.radius_m, spec.length_m};
    }
    std::array<BodyCapsulePose, kMaxBodyCapsules> bodies;
    const int num_bodies = cfg_.perception.self_filter
                               ? pose_body_capsules(robot_, frames, base_from_sensor.inverse(), bodies)
                               : 0;
    ProximitySummary summary;
    const ClassifyStatus st = classifier_->classify(
        img.samples, base_from_sensor, cylinders,
        std::span<const BodyCapsulePose>(bodies.data(), static_cast<std::size_t>(num_bodies)), table_,
        ClassifyParams::from(cfg_.perception), summary, ClassifyImpl::kSimd);
    if (st != ClassifyStatus::kOk) throw InputError(what + ": the classification failed");
    f.width = classifier_->width();
    f.height = classifier_->height();
    f.xyz.resize(3 * classifier_->pixels());
    classifier_->base_points(base_from_sensor, f.xyz);
    const auto labels = classifier_->labels();
    const auto deciding = classifier_->deciding_cylinder();
    f.labels.assign(labels.begin(), labels.end());
    f.cylinder.assign(deciding.begin(), deciding.end());
    daemon::pose_view_robot(robot_, q, summary, f);
    f.min_distance_m = std::numeric_limits<double>::infinity();
    for (const auto& c : f.cylinders) f.min_distance_m = std::min(f.min_distance_m, c.min_distance_m);
    f.kshp = cfg_.perception.kshp;
    f.sensing_range_m = cfg_.perception.sensing_range_m;
    f.task_constraint = cfg_.control.task_constraint;
    f.have_state = true;
    daemon::set_view_sensor(cfg_, f);
  }

  [[nodiscard]] const RobotModel& robot() const { return robot_; }

 private:
  Config cfg_;
  RobotModel robot_;
  ForceTable table_;
  std::unique_ptr<Camera> camera_;
  std::unique_ptr<Classifier> classifier_;
};

std::vector<std::string> split_csv(const std::string& line) {
  std::vector<std::string> out;
  std::stringstream s(line);
  for (std::string cell; std::getline(s, cell, ',');) out.push_back(cell);
  return out;
}

/// The depth frames of DIR/INDEX.txt with the joints and modes of DIR/frames.csv (row k is the
/// k-th depth frame). Without frames.csv: the robot's home and mode "normal".
std::vector<ReplayFrame> read_replay(const std::filesystem::path& dir, const RobotModel& robot) {
  std::vector<ReplayFrame> out;
  for (const auto& e : recording::parse_index_file(dir)) {
    if (e.type != 'd') continue;
    ReplayFrame r;
    r.file = dir / e.file;
    r.t_s = e.wall_time_s;
    r.q = robot.home;
    out.push_back(r);
  }
  if (out.empty()) throw InputError((dir / "INDEX.txt").string() + ": no depth frames");
  const auto csv = dir / "frames.csv";
  std::ifstream in(csv);
  if (!in) return out;
  std::string line;
  std::getline(in, line);
  const auto header = split_csv(line);
  int mode_col = -1, q0 = -1;
  for (std::size_t i = 0; i < header.size(); ++i) {
    if (header[i] == "mode") mode_col = static_cast<int>(i);
    if (header[i] == "q_meas_0") q0 = static_cast<int>(i);
  }
  for (std::size_t k = 0; k < out.size() && std::getline(in, line); ++k) {
    const auto cells = split_csv(line);
    if (mode_col >= 0 && static_cast<std::size_t>(mode_col) < cells.size())
      out[k].mode = cells[static_cast<std::size_t>(mode_col)];
    if (q0 < 0 || cells.size() < static_cast<std::size_t>(q0 + robot.num_joints)) continue;
    for (int j = 0; j < robot.num_joints; ++j) {
      const std::string& c = cells[static_cast<std::size_t>(q0 + j)];
      char* end = nullptr;
      const double v = std::strtod(c.c_str(), &end);
      if (end == c.c_str() || !std::isfinite(v)) {
        throw InputError(csv.string() + ": row " + std::to_string(k + 2) + ": q_meas_" + std::to_string(j) +
                         ": must be a finite number (got " + c + ")");
      }
      out[k].q[j] = v;
    }
  }
  return out;
}

int run_view(const ViewOptions& o) {
  if (o.depth_file.empty() == o.replay_dir.empty())
    throw cli::UsageError("give exactly one of --depth and --replay");
  if (!o.depth_file.empty() && o.joints_text.empty()) throw cli::UsageError("--depth needs --joints");
  if (!o.replay_dir.empty() && !o.joints_text.empty())
    throw cli::UsageError("--joints goes with --depth (a recording has its own joints)");
  const Config cfg = load_config(o.config_file, o.overrides);
  FrameClassifier fc(cfg, load_robot(cfg));
  const RobotModel& robot = fc.robot();

  std::vector<ReplayFrame> frames;
  if (!o.depth_file.empty()) {
    const std::vector<double> q_list = parse_number_list("--joints", o.joints_text);
    if (static_cast<int>(q_list.size()) != robot.num_joints) {
      throw InputError("--joints " + o.joints_text + ": " + std::to_string(q_list.size()) +
                       " values, robot " + robot.name + " has " + std::to_string(robot.num_joints) +
                       " joints");
    }
    ReplayFrame r;
    r.file = o.depth_file;
    r.mode = "offline";
    r.q = JointVec(robot.num_joints);
    for (int j = 0; j < robot.num_joints; ++j) r.q[j] = q_list[static_cast<std::size_t>(j)];
    frames.push_back(r);
  } else {
    frames = read_replay(o.replay_dir, robot);
  }
  // A frame is read and classified when it is shown (the view-feed thread; one frame in
  // memory, however long the recording). Before serving, every file must exist and the first one
  // must classify, so that a wrong path or a wrong image size fails here, naming the file; a file
  // that fails later is reported once and the previous frame stays.
  for (const auto& f : frames) {
    if (!std::filesystem::is_regular_file(f.file)) throw InputError(f.file.string() + ": no such file");
  }
  std::size_t shown = frames.size();  // the index in `view` (none yet)
  daemon::ViewFrame view;
  const auto show = [&](std::size_t k) {
    if (k == shown) return;
    const DepthImage img = read_depth_file(frames[k].file, o.format);
    fc.classify(img, frames[k].q, frames[k].file.string(), view);
    view.frame = k + 1;
    view.mode = frames[k].mode;
    view.hold_reason = "none";
    view.source = o.depth_file.empty() ? "replay" : "frame";
    view.fps = cfg.sensor().fps;
    shown = k;
  };
  show(0);
  std::vector<bool> reported(frames.size(), false);

  daemon::ViewServerOptions vo;
  vo.address = o.address;
  vo.port = static_cast<std::uint16_t>(o.port);
  vo.rate_hz = std::min(cfg.view.rate_hz, cfg.sensor().fps);
  vo.max_points = cfg.view.max_points;
  vo.max_connections = cfg.view.max_connections;
  vo.max_message_bytes = static_cast<std::size_t>(cfg.view.max_message_bytes);
  vo.three_dir = cfg.view.three_dir;
  const auto start = std::chrono::steady_clock::now();
  const double t0 = frames.front().t_s;
  const double span = frames.back().t_s - t0 + 1.0 / cfg.sensor().fps;
  // A recording plays at its recorded pace and loops; a single frame is sent again and again.
  daemon::ViewServer server(vo, [&](daemon::ViewFrame& f) {
    const double now = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    std::size_t k = 0;
    if (frames.size() > 1) {
      const double t = t0 + std::fmod(now, span);
      while (k + 1 < frames.size() && frames[k + 1].t_s <= t) ++k;
    }
    try {
      show(k);
    } catch (const std::exception& e) {
      if (!reported[k]) std::fprintf(stderr, "proxguard view: %s (the previous frame stays)\n", e.what());
      reported[k] = true;
    }
    f = view;
    f.time_s = now;
    return true;
  });
  if (!server.missing_files().empty()) {
    std::fprintf(stderr, "proxguard view: cannot read %s (view.three_dir; Debian package libjs-three)\n",
                 server.missing_files().c_str());
  }
  sigset_t set;
  sigemptyset(&set);
  sigaddset(&set, SIGINT);
  sigaddset(&set, SIGTERM);
  pthread_sigmask(SIG_BLOCK, &set, nullptr);  // before the server's threads start: they inherit it
  server.start();
  std::printf("%zu frame%s; view on %s (Ctrl-C to stop)\n", frames.size(), frames.size() == 1 ? "" : "s",
              server.url().c_str());
  std::fflush(stdout);
  for (;;) {
    timespec timeout{0, 100'000'000};
    const int sig = sigtimedwait(&set, nullptr, &timeout);
    if (sig == SIGINT || sig == SIGTERM) break;
    const double now = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    if (o.seconds > 0.0 && now >= o.seconds) break;
  }
  server.stop();
  return 0;
}

}  // namespace

Command add_view_command(CLI::App& parent) {
  auto o = std::make_shared<ViewOptions>();
  CLI::App* app = parent.add_subcommand(
      "view", "serve the live view's page for one depth frame or a recording (docs/view.md)");
  cli::add_config(*app, o->config_file)->required();
  app->add_option("--depth", o->depth_file, "one depth frame (PGM or PNG)")->type_name("FILE");
  app->add_option("--joints", o->joints_text, "joint angles of --depth in rad, comma-separated")
      ->type_name("q1,...,qn");
  app->add_option("--replay", o->replay_dir, "a recording folder (INDEX.txt, frames.csv)")->type_name("DIR");
  add_depth_format(*app, o->format);
  app->add_option("--address", o->address, "address to serve on (default 127.0.0.1)")->type_name("ADDR");
  app->add_option("--port", o->port, "TCP port (default 9734; 0: any free port)")
      ->type_name("N")
      ->check(CLI::Range(0, 65535));
  app->add_option("--seconds", o->seconds, "stop after this long (default: until SIGINT/SIGTERM)")
      ->type_name("S")
      ->check(CLI::NonNegativeNumber);
  cli::add_set(*app, o->overrides);
  return {app, [o] { return run_view(*o); }};
}

}  // namespace proxguard::tool
