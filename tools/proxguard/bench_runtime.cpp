// Benchmark cases of the control step, the SPSC rings and an in-process pipeline.
// See docs/performance.md for the figures and how they were measured.
//   control-step  one Controller::step for SS-Arm I (7 joints, two cylinders) in cap mode with
//                 both cylinders seeing an obstacle: repulsive term (eqs. 2-3), preparatory term
//                 (eqs. 4-5), limits, task-constraint projection (eqs. 6-8). Extra key
//                 "allocations_per_iter": heap allocations counted (tests/support/alloc_counter.hpp
//                 interposes malloc in this executable) over one timed batch, divided by the
//                 iterations.
//   control-step-ssm  the same step with what the daemon adds for speed and separation
//                 monitoring (ssm.hpp): the obstacle-motion filter and the protective-stop
//                 check before the step, the speed scaling's assessment after it (still
//                 obstacles, measured speeds, no fixed margins: never stopped, seldom slowed;
//                 extra keys "ssm_stopped", "ssm_scaled_steps").
//   spsc          proxguard::SpscRing<Payload64> (capacity 1024): one iteration = 4096 items
//                 pushed by the benchmark thread and popped by a consumer thread; extra keys
//                 "items_per_iter", "ns_per_item".
//   boost-spsc    the same with boost::lockfree::spsc_queue<Payload64> (runtime capacity 1024).
//                 Both ring cases pin producer and consumer to two different CPUs when the
//                 process may use at least 2 (JSON "pinned", "producer_cpu", "consumer_cpu",
//                 or "pin_note" when unpinned); run them with --interleave to alternate their
//                 repetitions in one run.
//   spsc-1t, boost-spsc-1t  single thread, 16 x (256 pushes, 256 pops) per iteration: the
//                 repeatable instruction count of one push + pop under callgrind.
//   pipeline      640x480 Kinect frames through capture (copy into a pool slot, this thread) ->
//                 decode + classify (SIMD, thread 2) -> control step (thread 3), connected by
//                 SpscRing<uint32_t> rings (pool of 2 frames: free / ready indices) and an
//                 SpscRing of summaries; one iteration = one frame admitted. Latency = capture
//                 start to control step done, per frame; extra keys latency_ns_p50/p99/p999/max
//                 and "latency_frames" (frames in the timed repetitions).
// Waiting threads spin with std::this_thread::yield() (2 shared cores: a pure spin would starve
// the other stage).
#include <pthread.h>
#include <sched.h>

#include <algorithm>
#include <atomic>
#include <boost/lockfree/spsc_queue.hpp>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "../../tests/support/alloc_counter.hpp"
#include "bench.hpp"
#include "proxguard/config/config.hpp"
#include "proxguard/control/controller.hpp"
#include "proxguard/control/ssm.hpp"
#include "proxguard/core/error.hpp"
#include "proxguard/model/robot.hpp"
#include "proxguard/perception/camera.hpp"
#include "proxguard/perception/classify.hpp"
#include "proxguard/perception/force_law.hpp"
#include "proxguard/rt/spsc_ring.hpp"

#ifndef PROXGUARD_SOURCE_CONFIG_DIR
#define PROXGUARD_SOURCE_CONFIG_DIR "config"
#endif

namespace proxguard::tool {

namespace {

using Clock = std::chrono::steady_clock;

std::int64_t now_ns() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(Clock::now().time_since_epoch()).count();
}

/// The robot of the control benchmarks: $PROXGUARD_BENCH_ROBOT or the source tree's SS-Arm I.
RobotModel bench_robot() {
  const char* env = std::getenv("PROXGUARD_BENCH_ROBOT");
  return load_robot(env != nullptr ? std::string(env)
                                   : std::string(PROXGUARD_SOURCE_CONFIG_DIR) + "/robots/ss-arm-1.yaml");
}

/// The paper-demo pose (forearm horizontal, glass upright).
JointVec bench_pose(const RobotModel& robot) {
  JointVec q = robot.home;
  const double demo[] = {0.0, 0.4, 0.0, -1.2, 0.0, -0.029204, 0.0};
  if (robot.num_joints == 7) {
    for (int j = 0; j < 7; ++j) q[j] = demo[j];
  }
  return q;
}

/// Both cylinders see an obstacle 0.12 m from their surface, sideways (+y of the base).
ProximitySummary cap_summary(const RobotModel& robot, const JointVec& q) {
  LinkFrames frames;
  forward_kinematics(robot, q, frames);
  ProximitySummary s;
  s.num_cylinders = robot.num_cylinders;
  for (int c = 0; c < robot.num_cylinders; ++c) {
    const auto& spec = robot.cylinders[static_cast<std::size_t>(c)];
    const Iso3 f = cylinder_frame(robot, frames, c);
    const Vec3 app = f * Vec3(0.0, 0.0, 0.5 * spec.length_m);
    auto& p = s.cylinders[static_cast<std::size_t>(c)];
    p.obstacle_points = 300;
    p.manipulator_points = 2000;
    p.obstacle_area_m2 = 0.01;
    p.min_distance_m = 0.12;
    p.obstacle_centroid = app + Vec3(0.0, spec.radius_m + 0.12, 0.05);
    p.min_point = p.obstacle_centroid;
    p.force = Vec3(0.0, -1e-4, 0.0);  // tiny: the arm barely drifts over the benchmark
    p.force_magnitude_sum = 1e-4;
    p.application_point = app;
  }
  s.obstacle_points = 300 * robot.num_cylinders;
  s.valid_points = 640 * 480;
  return s;
}

/// The supervisor of control-step-ssm: measured speeds of the still obstacles (0 once the
/// filter has a rate), no fixed margins, so the arm is never stopped and every step is assessed
/// (the stop check and the scale of the command; the command itself is seldom slowed).
SsmConfig bench_ssm_config(bool enabled) {
  SsmConfig c;
  c.enabled = enabled;
  c.human_speed = HumanSpeed::kMeasured;
  c.intrusion_distance_m = 0.0;
  c.sensor_uncertainty_m = 0.0;
  c.robot_uncertainty_m = 0.0;
  return c;
}

struct ControlBenchState {
  RobotModel robot;
  Controller controller;
  ProximitySummary summary;
  JointVec q;
  ControllerOutput out;
  long allocations = 0;
  long counted_iterations = 0;
  bool with_ssm = false;
  long scaled_steps = 0;
  SsmSupervisor ssm;
  ObstacleMotionFilter motion{0.5, 1.0 / 6.0};
  SsmAssessment assessment;
  JointVec q_before, v_before;
  explicit ControlBenchState(const ControlConfig& cc, bool ssm_on = false)
      : robot(bench_robot()),
        controller(robot, cc),
        summary(),
        q(bench_pose(robot)),
        with_ssm(ssm_on),
        ssm(robot, bench_ssm_config(ssm_on)) {
    controller.reset(q);
    q = controller.last_command();
    summary = cap_summary(robot, q);
    for (int i = 0; i < 2 * cc.cap_enter_frames + 1; ++i) step();
    if (out.mode != ControllerMode::kCap)
      throw InputError("bench control-step: controller did not enter cap mode");
  }
  void step() {
    constexpr double kDt = 1.0 / 30.0;
    if (!with_ssm) {
      (void)controller.step(summary, q, kDt, out);
    } else {
      // The daemon's order (daemon/pipeline/pipeline.cpp): motion and stop, step, scaling.
      constexpr double kReaction = 0.033 + 0.002 + kDt;
      motion.update(summary, kDt);
      (void)ssm.update_stop(summary, motion, controller.last_command(), controller.last_velocity(), kReaction,
                            assessment);
      q_before = controller.last_command();
      v_before = controller.last_velocity();
      (void)controller.step(summary, q, kDt, out);
      const double s =
          ssm.scale_for(summary, motion, q_before, v_before, out.q_command, kDt, kReaction, assessment);
      if (s < 1.0) {
        controller.scale_command(s, kDt, out);  // 0 when held
        ++scaled_steps;
      }
    }
    q = out.q_command;  // the PXI follows the command exactly
  }
};

ControlConfig bench_control_config() {
  ControlConfig cc;
  cc.task_constraint = true;
  return cc;
}

BenchCase control_step_case(bool with_ssm) {
  BenchCase c;
  c.name = with_ssm ? "control-step-ssm" : "control-step";
  c.setup_reported = [with_ssm]() {
    auto state = std::make_shared<ControlBenchState>(bench_control_config(), with_ssm);
    BenchBody b;
    b.run = [state]() { state->step(); };
    b.batch = [state](long iterations) {
      // One extra counted batch (not timed): allocations of `iterations` steps.
      test::AllocationScope scope;
      for (long i = 0; i < iterations; ++i) state->step();
      state->allocations = scope.count();
      state->counted_iterations = iterations;
    };
    b.report = [state](nlohmann::json& row) {
      row["allocations_per_iter"] = test::kAllocCounterAvailable && state->counted_iterations > 0
                                        ? nlohmann::json(static_cast<double>(state->allocations) /
                                                         static_cast<double>(state->counted_iterations))
                                        : nlohmann::json(nullptr);
      row["mode"] = to_string(state->out.mode);
      if (state->with_ssm) {
        row["ssm_stopped"] = state->ssm.stopped();
        row["ssm_scaled_steps"] = state->scaled_steps;
      }
    };
    return b;
  };
  return c;
}

struct Payload64 {
  std::uint64_t words[8];
};
static_assert(sizeof(Payload64) == 64);

constexpr long kItemsPerIter = 4096;
constexpr std::size_t kRingCapacity = 1024;

/// CPU pinning of the two ring threads: the producer (the benchmark thread) on the first CPU of
/// the process's affinity set, the consumer on the second; with fewer than 2 CPUs both run
/// unpinned (reported in the JSON row).
struct RingPinning {
  bool pinned = false;
  int producer_cpu = -1;
  int consumer_cpu = -1;
  std::string note;
  cpu_set_t saved{};  ///< the benchmark thread's affinity before pinning (restored afterwards)
};

/// The CPUs the benchmark thread may use, as first seen (before any ring case pinned it: with
/// --interleave a second ring case is set up while the first one's pinning is in force).
const cpu_set_t* initial_affinity() {
  static const struct Initial {
    cpu_set_t set{};
    bool ok = false;
    Initial() {
      CPU_ZERO(&set);
      ok = pthread_getaffinity_np(pthread_self(), sizeof(set), &set) == 0;
    }
  } initial;
  return initial.ok ? &initial.set : nullptr;
}

RingPinning plan_pinning() {
  RingPinning p;
  const cpu_set_t* first = initial_affinity();
  if (first == nullptr) {
    p.note = "pthread_getaffinity_np failed: unpinned";
    return p;
  }
  const cpu_set_t set = *first;
  std::vector<int> cpus;
  for (int i = 0; i < CPU_SETSIZE; ++i) {
    if (CPU_ISSET(i, &set)) cpus.push_back(i);
  }
  if (cpus.size() < 2) {
    p.note = "fewer than 2 CPUs available: unpinned";
    return p;
  }
  if (pthread_getaffinity_np(pthread_self(), sizeof(p.saved), &p.saved) != 0) {
    p.note = "pthread_getaffinity_np failed: unpinned";
    return p;
  }
  p.producer_cpu = cpus[0];
  p.consumer_cpu = cpus[1];
  p.pinned = true;
  return p;
}

bool pin_this_thread(int cpu) {
  cpu_set_t set;
  CPU_ZERO(&set);
  CPU_SET(cpu, &set);
  return pthread_setaffinity_np(pthread_self(), sizeof(set), &set) == 0;
}

/// Busy-wait step: with each thread on its own CPU, `spins` pause instructions between yields
/// (the other side is running and answers within ~100 ns); unpinned (possibly one CPU for
/// both), yield at once: a pure spin would starve the other side for a whole time slice.
inline void ring_wait(bool pinned, int& spins) {
  if (pinned && ++spins < 256) {
#if defined(__x86_64__) || defined(__i386__)
    __builtin_ia32_pause();
#endif
    return;
  }
  spins = 0;
  std::this_thread::yield();
}

/// Two-thread ring benchmark: this thread pushes, a consumer thread pops; `Ring` adapts both.
/// Pinned to two CPUs when available (RingPinning). Between iterations the consumer sleeps on
/// an atomic wait (so a ring case set up next to another, `--interleave`, does not steal CPU
/// while the other is timed); within an iteration both sides spin.
template <typename Ring>
struct RingBenchState {
  Ring ring;
  RingPinning pin;
  std::atomic<long> target{0};  ///< items the producer will have pushed at the end of this iteration
  std::atomic<long> consumed{0};
  std::atomic<bool> stop{false};
  std::atomic<bool> consumer_pinned{false};
  std::uint64_t checksum = 0;
  long produced = 0;
  std::thread consumer;
  RingBenchState() : ring(kRingCapacity), pin(plan_pinning()) {
    consumer = std::thread([this]() {
      if (pin.pinned) consumer_pinned = pin_this_thread(pin.consumer_cpu);
      Payload64 p{};
      long n = 0;
      int spins = 0;
      std::uint64_t sum = 0;
      for (;;) {
        const long t = target.load(std::memory_order_acquire);
        if (stop.load(std::memory_order_acquire)) break;
        if (n >= t) {
          target.wait(t, std::memory_order_acquire);  // idle until the next iteration (or stop)
          continue;
        }
        int got = 0;
        while (pop(ring, p)) {
          sum += p.words[0];
          ++got;
        }
        if (got == 0) {
          ring_wait(pin.pinned, spins);
          continue;
        }
        spins = 0;
        n += got;
        consumed.store(n, std::memory_order_release);
      }
      checksum = sum;
    });
    if (pin.pinned && !pin_this_thread(pin.producer_cpu)) {
      pin.pinned = false;
      pin.note = "pthread_setaffinity_np failed: unpinned";
    }
  }
  ~RingBenchState() {
    stop.store(true, std::memory_order_release);
    target.fetch_add(1, std::memory_order_acq_rel);
    target.notify_all();
    consumer.join();
    if (pin.producer_cpu >= 0) (void)pthread_setaffinity_np(pthread_self(), sizeof(pin.saved), &pin.saved);
  }
  RingBenchState(const RingBenchState&) = delete;
  RingBenchState& operator=(const RingBenchState&) = delete;
  void run() {
    const bool spin_pinned = pin.pinned && consumer_pinned.load(std::memory_order_relaxed);
    target.store(produced + kItemsPerIter, std::memory_order_release);
    target.notify_one();
    Payload64 p{};
    int spins = 0;
    for (long i = 0; i < kItemsPerIter; ++i) {
      p.words[0] = static_cast<std::uint64_t>(produced + i);
      while (!push(ring, p)) ring_wait(spin_pinned, spins);
    }
    produced += kItemsPerIter;
    while (consumed.load(std::memory_order_acquire) < produced) ring_wait(spin_pinned, spins);
  }
  static bool push(SpscRing<Payload64>& r, const Payload64& p) { return r.try_push(p); }
  static bool pop(SpscRing<Payload64>& r, Payload64& p) { return r.try_pop(p); }
  static bool push(boost::lockfree::spsc_queue<Payload64>& r, const Payload64& p) { return r.push(p); }
  static bool pop(boost::lockfree::spsc_queue<Payload64>& r, Payload64& p) { return r.pop(p); }
};

template <typename Ring>
BenchCase ring_case(const char* name) {
  BenchCase c;
  c.name = name;
  c.setup_reported = []() {
    auto state = std::make_shared<RingBenchState<Ring>>();
    BenchBody b;
    b.run = [state]() { state->run(); };
    b.report = [state](nlohmann::json& row) {
      row["items_per_iter"] = kItemsPerIter;
      row["ns_per_item"] = row["ns_per_iter"].get<double>() / static_cast<double>(kItemsPerIter);
      const bool pinned = state->pin.pinned && state->consumer_pinned.load();
      row["pinned"] = pinned;
      if (pinned) {
        row["producer_cpu"] = state->pin.producer_cpu;
        row["consumer_cpu"] = state->pin.consumer_cpu;
      } else {
        row["pin_note"] =
            state->pin.note.empty() ? std::string("consumer could not be pinned") : state->pin.note;
      }
    };
    return b;
  };
  return c;
}

/// Single-thread ring loop for instruction counts (valgrind --tool=callgrind): one iteration =
/// 16 rounds of 256 pushes then 256 pops (4096 items through the ring, never full or empty
/// mid-round). The same code for both rings; `ring_1t_iteration` is the function to read in
/// callgrind_annotate.
template <typename Ring>
[[gnu::noinline]] std::uint64_t ring_1t_iteration(Ring& ring, std::uint64_t seed) {
  Payload64 p{};
  std::uint64_t sum = 0;
  for (int round = 0; round < 16; ++round) {
    for (int i = 0; i < 256; ++i) {
      p.words[0] = seed + static_cast<std::uint64_t>(i);
      (void)RingBenchState<Ring>::push(ring, p);
    }
    for (int i = 0; i < 256; ++i) {
      (void)RingBenchState<Ring>::pop(ring, p);
      sum += p.words[0];
    }
  }
  return sum;
}

template <typename Ring>
BenchCase ring_1t_case(const char* name) {
  BenchCase c;
  c.name = name;
  c.setup_reported = []() {
    struct State {
      Ring ring{kRingCapacity};
      std::uint64_t sum = 0;
    };
    auto state = std::make_shared<State>();
    BenchBody b;
    b.run = [state]() { state->sum += ring_1t_iteration(state->ring, state->sum); };
    b.report = [](nlohmann::json& row) {
      row["items_per_iter"] = kItemsPerIter;
      row["ns_per_item"] = row["ns_per_iter"].get<double>() / static_cast<double>(kItemsPerIter);
    };
    return b;
  };
  return c;
}

/// A synthetic 640x480 Kinect frame: a wall at 2 m with a sphere-like bump in front of the arm
/// (enough obstacle pixels near the cylinders for cap mode); the classify case's cell is in
/// bench_classify.cpp, this one is simpler on purpose (the pipeline measures the plumbing too).
std::vector<std::uint16_t> pipeline_frame(const Camera& cam) {
  std::vector<std::uint16_t> raw(640 * 480);
  for (int r = 0; r < 480; ++r) {
    for (int c = 0; c < 640; ++c) {
      const auto i = static_cast<std::size_t>(r) * 640 + static_cast<std::size_t>(c);
      const double x = static_cast<double>(cam.ray_x()[i]), y = static_cast<double>(cam.ray_y()[i]);
      double t = 2.0;
      const double d2 = (x - 0.05) * (x - 0.05) + (y - 0.0) * (y - 0.0);
      if (d2 < 0.04) t = 1.2 + 2.0 * d2;
      raw[i] = static_cast<std::uint16_t>(std::lround((std::atan(t / 0.1236) - 1.1863) * 2842.5));
    }
  }
  return raw;
}

constexpr int kPoolFrames = 2;

struct PipelineState {
  RobotModel robot;
  Camera camera;
  Classifier classifier;
  ForceTable table;
  Controller controller;
  std::vector<std::uint16_t> source;
  std::vector<std::vector<std::uint16_t>> pool;
  std::vector<std::int64_t> t_capture;  ///< per pool slot
  std::vector<CylinderPose> cylinders;
  std::vector<BodyCapsulePose> bodies;  ///< the self-filter's capsules (on by default, as the daemon)
  SpscRing<std::uint32_t> free_ring{4}, ready_ring{4};
  struct Summary {
    ProximitySummary summary;
    std::int64_t t_capture_ns;
  };
  SpscRing<Summary> summary_ring{4};
  std::vector<std::int64_t> latency_ns;
  std::atomic<long> latency_count{0};
  std::atomic<long> admitted{0};
  std::atomic<bool> stop{false};
  std::thread classify_thread, control_thread;

  PipelineState()
      : robot(bench_robot()),
        camera(CameraConfig{}, 640, 480, false),
        classifier(camera, 640, 480, false, DepthFormat::kKinect11, DepthGate{}, robot.num_cylinders),
        controller(robot, bench_control_config()),
        source(pipeline_frame(camera)),
        pool(kPoolFrames, std::vector<std::uint16_t>(640 * 480)),
        t_capture(kPoolFrames, 0),
        cylinders(static_cast<std::size_t>(robot.num_cylinders)),
        latency_ns(1 << 20, 0) {
    table.build(SigmoidForceLaw{1.0, 0.45, 6.0}, 0.45);
    const JointVec q = bench_pose(robot);
    controller.reset(q);
    LinkFrames frames;
    forward_kinematics(robot, q, frames);
    // Sensor 1.5 m in front of the arm looking at it: base_from_sensor maps sensor z to base -x.
    Iso3 base_from_sensor = Iso3::Identity();
    base_from_sensor.linear() << 0, 0, -1, 1, 0, 0, 0, -1, 0;
    base_from_sensor.translation() = Vec3(1.5, 0.0, 0.6);
    sensor_ = base_from_sensor;
    for (int c = 0; c < robot.num_cylinders; ++c) {
      const auto& spec = robot.cylinders[static_cast<std::size_t>(c)];
      cylinders[static_cast<std::size_t>(c)] = CylinderPose{
          cylinder_frame(robot, frames, c).inverse() * base_from_sensor, spec.radius_m, spec.length_m};
    }
    bodies.resize(static_cast<std::size_t>(robot.num_capsules));
    (void)pose_body_capsules(robot, frames, base_from_sensor.inverse(), bodies);
    for (std::uint32_t i = 0; i < kPoolFrames; ++i) (void)free_ring.try_push(i);
    classify_thread = std::thread([this]() { classify_loop(); });
    control_thread = std::thread([this]() { control_loop(); });
  }
  ~PipelineState() {
    drain();
    stop = true;
    classify_thread.join();
    control_thread.join();
  }
  PipelineState(const PipelineState&) = delete;
  PipelineState& operator=(const PipelineState&) = delete;

  /// Capture stage (the benchmark thread): one frame into a free pool slot.
  void run() {
    std::uint32_t slot = 0;
    while (!free_ring.try_pop(slot)) std::this_thread::yield();
    t_capture[slot] = now_ns();
    std::memcpy(pool[slot].data(), source.data(), source.size() * sizeof(std::uint16_t));
    while (!ready_ring.try_push(slot)) std::this_thread::yield();
    admitted.fetch_add(1, std::memory_order_relaxed);
  }
  void drain() {
    while (latency_count.load(std::memory_order_acquire) < admitted.load(std::memory_order_relaxed))
      std::this_thread::yield();
  }
  void classify_loop() {
    ClassifyParams params;
    Summary out;
    while (!stop.load(std::memory_order_relaxed)) {
      std::uint32_t slot = 0;
      if (!ready_ring.try_pop(slot)) {
        std::this_thread::yield();
        continue;
      }
      out.t_capture_ns = t_capture[slot];
      // As the daemon: summary only (no snapshot is ever pending here).
      (void)classifier.classify(pool[slot], sensor_, cylinders, bodies, table, params, out.summary,
                                ClassifyImpl::kSimd, PixelOutputs::kSummaryOnly);
      (void)free_ring.try_push(slot);  // never full: at most kPoolFrames indices exist
      while (!summary_ring.try_push(out)) std::this_thread::yield();
    }
  }
  void control_loop() {
    ControllerOutput out;
    JointVec q = controller.last_command();
    while (!stop.load(std::memory_order_relaxed)) {
      Summary s;
      if (!summary_ring.try_pop(s)) {
        std::this_thread::yield();
        continue;
      }
      (void)controller.step(s.summary, q, 1.0 / 30.0, out);
      q = out.q_command;
      const long n = latency_count.load(std::memory_order_relaxed);
      latency_ns[static_cast<std::size_t>(n) % latency_ns.size()] = now_ns() - s.t_capture_ns;
      latency_count.store(n + 1, std::memory_order_release);
    }
  }
  long timed_start = 0;
  Iso3 sensor_ = Iso3::Identity();
};

BenchCase pipeline_case() {
  BenchCase c;
  c.name = "pipeline";
  c.pixels = 640.0 * 480.0;
  c.setup_reported = []() {
    auto state = std::make_shared<PipelineState>();
    BenchBody b;
    b.run = [state]() { state->run(); };
    b.begin_timed = [state]() {
      state->drain();
      state->timed_start = state->latency_count.load();
    };
    b.report = [state](nlohmann::json& row) {
      state->drain();
      const long end = state->latency_count.load();
      const long n = std::min<long>(end - state->timed_start, static_cast<long>(state->latency_ns.size()));
      std::vector<std::int64_t> v;
      v.reserve(static_cast<std::size_t>(n));
      for (long i = end - n; i < end; ++i)
        v.push_back(state->latency_ns[static_cast<std::size_t>(i) % state->latency_ns.size()]);
      std::sort(v.begin(), v.end());
      auto pct = [&v](double p) -> nlohmann::json {
        if (v.empty()) return nullptr;
        auto rank = static_cast<std::size_t>(std::ceil(p / 100.0 * static_cast<double>(v.size())));
        rank = std::clamp<std::size_t>(rank, 1, v.size());
        return v[rank - 1];
      };
      row["latency_frames"] = v.size();
      row["latency_ns_p50"] = pct(50.0);
      row["latency_ns_p99"] = pct(99.0);
      row["latency_ns_p999"] = pct(99.9);
      row["latency_ns_max"] = v.empty() ? nlohmann::json(nullptr) : nlohmann::json(v.back());
    };
    return b;
  };
  return c;
}

}  // namespace

std::vector<BenchCase> runtime_bench_cases(const std::string& /*simd_target*/) {
  return {control_step_case(false),
          control_step_case(true),
          ring_case<SpscRing<Payload64>>("spsc"),
          ring_case<boost::lockfree::spsc_queue<Payload64>>("boost-spsc"),
          ring_1t_case<SpscRing<Payload64>>("spsc-1t"),
          ring_1t_case<boost::lockfree::spsc_queue<Payload64>>("boost-spsc-1t"),
          pipeline_case()};
}

}  // namespace proxguard::tool
