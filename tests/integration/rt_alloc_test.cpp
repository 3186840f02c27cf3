// The real-time path allocates nothing: the real Pipeline (sim source, sensor.sim.rate 0 = frames
// as fast as the loop allows) runs in-process against a real proxguard-pxi-sim child process;
// after a warm-up of 100 processed frames the heap hooks are armed for at least 1000 more
// processed frames, and the capture, classify, control and link threads must have made
// 0 allocations and 0 frees in that window.
//
// Method. This executable replaces every allocation entry point of the process:
//   - malloc, calloc, realloc, free, aligned_alloc, posix_memalign, memalign, valloc (forwarding
//     to glibc's __libc_* implementations, so no dlsym(RTLD_NEXT) bootstrap problem), and
//   - every form of operator new / operator delete (plain, [], nothrow, sized, align_val_t),
//     which call the same counting functions (counted once, not again in malloc).
// While armed (a global atomic flag), an allocation or free is counted in the calling thread's
// slot of a fixed global table (kSlots entries, no allocation): a thread claims a free slot on
// its first counted call with a compare-exchange of 0 -> its kernel tid (lock-free) and caches
// the slot index in a constant-initialised thread_local int (static TLS in the executable: no
// allocation to reach it). The first kTraces allocations of each slot also store a backtrace()
// into the slot's fixed buffer (backtrace() is called once before arming so that its lazy
// loading of libgcc_s is not counted; a thread_local guard keeps the hook from re-entering).
// After disarming, while the pipeline threads still run, each slot's tid is mapped to its thread
// name through /proc/self/task/<tid>/comm (Pipeline::thread_setup names them). On a failure the
// stored backtraces are printed with backtrace_symbols_fd (no allocation; -rdynamic gives names;
// `addr2line -e rt_alloc_test` resolves the rest).
// Under AddressSanitizer/ThreadSanitizer (which own malloc) the hooks are compiled out: the
// pipeline still runs the same frames (so TSan/ASan watch its threads) but nothing is counted
// and the allocation assertions are skipped (reported in the output).
#include <execinfo.h>
#include <malloc.h>
#include <signal.h>
#include <spawn.h>
#include <sys/syscall.h>
#include <sys/wait.h>
#include <unistd.h>

#include <array>
#include <atomic>
#include <chrono>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <functional>
#include <new>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

#include "support/sanitizer_detect.hpp"

#if PROXGUARD_TEST_MALLOC_INTERPOSED
#define PROXGUARD_RT_ALLOC_HOOKS 0
#else
#define PROXGUARD_RT_ALLOC_HOOKS 1
#endif

namespace alloc_hooks {

constexpr int kSlots = 256;
constexpr int kTraces = 4;
constexpr int kTraceDepth = 32;

struct Slot {
  std::atomic<int> tid{0};
  std::atomic<std::uint64_t> allocs{0};
  std::atomic<std::uint64_t> frees{0};
  std::atomic<int> traces{0};
  std::array<std::array<void*, kTraceDepth>, kTraces> trace{};
  std::array<int, kTraces> depth{};
};

std::atomic<bool> g_armed{false};
std::atomic<std::uint64_t> g_overflow{0};  // counted calls of threads that found no free slot
std::array<Slot, kSlots> g_slots;
constinit thread_local int t_slot = -1;
constinit thread_local bool t_in_hook = false;

inline Slot* my_slot() {
  if (t_slot >= 0) return &g_slots[static_cast<std::size_t>(t_slot)];
  const int tid = static_cast<int>(syscall(SYS_gettid));
  for (int i = 0; i < kSlots; ++i) {
    int expected = 0;
    auto& s = g_slots[static_cast<std::size_t>(i)];
    if (s.tid.load(std::memory_order_relaxed) == tid ||
        s.tid.compare_exchange_strong(expected, tid, std::memory_order_acq_rel)) {
      t_slot = i;
      return &s;
    }
  }
  return nullptr;
}

inline void count(bool is_alloc) {
  if (!g_armed.load(std::memory_order_relaxed) || t_in_hook) return;
  t_in_hook = true;
  Slot* s = my_slot();
  if (s == nullptr) {
    g_overflow.fetch_add(1, std::memory_order_relaxed);
  } else if (is_alloc) {
    s->allocs.fetch_add(1, std::memory_order_relaxed);
    const int k = s->traces.fetch_add(1, std::memory_order_relaxed);
    if (k < kTraces) {
      s->depth[static_cast<std::size_t>(k)] =
          backtrace(s->trace[static_cast<std::size_t>(k)].data(), kTraceDepth);
    }
  } else {
    s->frees.fetch_add(1, std::memory_order_relaxed);
  }
  t_in_hook = false;
}

void reset() {
  for (auto& s : g_slots) {
    s.allocs = 0;
    s.frees = 0;
    s.traces = 0;
  }
  g_overflow = 0;
}

}  // namespace alloc_hooks

#if PROXGUARD_RT_ALLOC_HOOKS
extern "C" {
void* __libc_malloc(std::size_t size);
void* __libc_calloc(std::size_t n, std::size_t size);
void* __libc_realloc(void* p, std::size_t size);
void* __libc_memalign(std::size_t alignment, std::size_t size);
void* __libc_valloc(std::size_t size);
void __libc_free(void* p);

void* malloc(std::size_t size) noexcept {
  alloc_hooks::count(true);
  return __libc_malloc(size);
}
void* calloc(std::size_t n, std::size_t size) noexcept {
  alloc_hooks::count(true);
  return __libc_calloc(n, size);
}
void* realloc(void* p, std::size_t size) noexcept {
  alloc_hooks::count(true);
  return __libc_realloc(p, size);
}
void free(void* p) noexcept {
  if (p != nullptr) alloc_hooks::count(false);
  __libc_free(p);
}
void* memalign(std::size_t alignment, std::size_t size) noexcept {
  alloc_hooks::count(true);
  return __libc_memalign(alignment, size);
}
void* aligned_alloc(std::size_t alignment, std::size_t size) noexcept {
  alloc_hooks::count(true);
  return __libc_memalign(alignment, size);
}
void* valloc(std::size_t size) noexcept {
  alloc_hooks::count(true);
  return __libc_valloc(size);
}
int posix_memalign(void** out, std::size_t alignment, std::size_t size) noexcept {
  alloc_hooks::count(true);
  void* p = __libc_memalign(alignment, size);
  if (p == nullptr) return 12;  // ENOMEM
  *out = p;
  return 0;
}
}

namespace {
void* counted_new(std::size_t size, std::size_t alignment) {
  alloc_hooks::count(true);
  if (size == 0) size = 1;
  void* p = alignment > alignof(std::max_align_t) ? __libc_memalign(alignment, size) : __libc_malloc(size);
  if (p == nullptr) throw std::bad_alloc();
  return p;
}
void counted_delete(void* p) noexcept {
  if (p == nullptr) return;
  alloc_hooks::count(false);
  __libc_free(p);
}
}  // namespace

void* operator new(std::size_t size) { return counted_new(size, 0); }
void* operator new[](std::size_t size) { return counted_new(size, 0); }
void* operator new(std::size_t size, const std::nothrow_t&) noexcept {
  try {
    return counted_new(size, 0);
  } catch (...) {
    return nullptr;
  }
}
void* operator new[](std::size_t size, const std::nothrow_t&) noexcept {
  try {
    return counted_new(size, 0);
  } catch (...) {
    return nullptr;
  }
}
void* operator new(std::size_t size, std::align_val_t a) {
  return counted_new(size, static_cast<std::size_t>(a));
}
void* operator new[](std::size_t size, std::align_val_t a) {
  return counted_new(size, static_cast<std::size_t>(a));
}
void* operator new(std::size_t size, std::align_val_t a, const std::nothrow_t&) noexcept {
  try {
    return counted_new(size, static_cast<std::size_t>(a));
  } catch (...) {
    return nullptr;
  }
}
void* operator new[](std::size_t size, std::align_val_t a, const std::nothrow_t&) noexcept {
  try {
    return counted_new(size, static_cast<std::size_t>(a));
  } catch (...) {
    return nullptr;
  }
}
void operator delete(void* p) noexcept { counted_delete(p); }
void operator delete[](void* p) noexcept { counted_delete(p); }
void operator delete(void* p, std::size_t) noexcept { counted_delete(p); }
void operator delete[](void* p, std::size_t) noexcept { counted_delete(p); }
void operator delete(void* p, const std::nothrow_t&) noexcept { counted_delete(p); }
void operator delete[](void* p, const std::nothrow_t&) noexcept { counted_delete(p); }
void operator delete(void* p, std::align_val_t) noexcept { counted_delete(p); }
void operator delete[](void* p, std::align_val_t) noexcept { counted_delete(p); }
void operator delete(void* p, std::size_t, std::align_val_t) noexcept { counted_delete(p); }
void operator delete[](void* p, std::size_t, std::align_val_t) noexcept { counted_delete(p); }
void operator delete(void* p, std::align_val_t, const std::nothrow_t&) noexcept { counted_delete(p); }
void operator delete[](void* p, std::align_val_t, const std::nothrow_t&) noexcept { counted_delete(p); }
#endif  // PROXGUARD_RT_ALLOC_HOOKS

#include "ops/view_server.hpp"
#include "pipeline/pipeline.hpp"
#include "pipeline/view_feed.hpp"
#include "proxguard/model/robot.hpp"
#include "proxguard/sim/effective_config.hpp"
#include "sources/sources.hpp"
#include "support/pxi_sim_process.hpp"
#include "support/test_support.hpp"
#include "support/web_client.hpp"

extern char** environ;

namespace proxguard {
namespace {

using namespace std::chrono_literals;

std::string thread_name(int tid) {
  std::ifstream in("/proc/self/task/" + std::to_string(tid) + "/comm");
  std::string name;
  std::getline(in, name);
  return name.empty() ? "(exited)" : name;
}

/// The armed run; with_view: a ViewServer fed by the pipeline's snapshot path (as proxguardd
/// runs it with view.enabled) and a WebSocket client reading its frames throughout;
/// two_sensors: config/proxguard-two-sensors.yaml (two sim sensors, two capture threads, the
/// fusion in the control thread).
void run_armed(bool with_view, bool two_sensors = false) {
  test::TempDir dir;
  test::SimProcess pxi(dir, 0);
  ASSERT_GT(pxi.port(), 0) << "proxguard-pxi-sim did not report its port";
  std::vector<Override> sets = {{"realtime.policy", "warn"},
                                {"realtime.lock_memory", "false"},
                                {"control.socket", (dir.path() / "ctl.sock").string()},
                                {"link.pxi.host", "127.0.0.1"},
                                {"link.pxi.port", std::to_string(pxi.port())},
                                // Frames run flat out on both CPUs: the default 0.3 s
                                // heartbeat timeout can expire while the simulator
                                // waits for a CPU, and a reconnect (a fault path,
                                // which allocates) is not the steady state measured.
                                {"link.heartbeat_timeout_s", "5"}};
  if (two_sensors) {
    sets.push_back({"sensors.front.sim.rate", "0"});
    sets.push_back({"sensors.side.sim.rate", "0"});
  } else {
    sets.push_back({"sensor.source", "sim"});
    sets.push_back({"sensor.sim.rate", "0"});
  }
  const Config cfg = load_effective_config(
      test::source_dir() / (two_sensors ? "config/proxguard-two-sensors.yaml" : "config/proxguard.yaml"),
      sets);
  const RobotModel robot = load_robot(cfg);
  daemon::Pipeline pipeline(cfg, robot, daemon::make_sources(cfg, robot));
  (void)pipeline.start();  // realtime.policy warn: priorities/affinity may be refused here
  std::unique_ptr<daemon::ViewServer> view;
  daemon::Snapshot view_scratch;
  std::atomic<bool> reader_stop{false};
  std::atomic<int> view_messages{0};
  std::thread reader;
  struct StopView {  // also on an early return (failed assertion): no joinable thread left
    std::unique_ptr<daemon::ViewServer>& view;
    std::atomic<bool>& stop;
    std::thread& reader;
    ~StopView() {
      stop.store(true);
      if (view) view->stop();
      if (reader.joinable()) reader.join();
    }
  } stop_view{view, reader_stop, reader};
  if (with_view) {
    daemon::ViewServerOptions vo;
    vo.rate_hz = 15.0;
    view = std::make_unique<daemon::ViewServer>(
        vo, [&](daemon::ViewFrame& f) { return daemon::fill_view_frame(pipeline, view_scratch, f); });
    view->start();
    reader = std::thread([&, port = view->port()] {
      test::WsClient ws;
      if (!ws.connect(port, "/ws", 10s)) return;
      std::string payload;
      bool text = false;
      while (!reader_stop.load() && ws.read(payload, text, 5s)) view_messages.fetch_add(1);
    });
  }

  // Warm-up: the link connected and 100 frames through to the controller.
  const auto& stats = pipeline.stats();
  ASSERT_TRUE(
      test::wait_for([&] { return pipeline.link_connected() && stats.processed.load() >= 100; }, 120s))
      << "no warm-up: processed " << stats.processed.load() << ", link connected "
      << pipeline.link_connected();
  void* probe[4];
  (void)backtrace(probe, 4);  // loads libgcc_s now, outside the armed window
  const std::uint64_t connects_at = pipeline.link_counters().connects;
  alloc_hooks::reset();
  const std::uint64_t armed_at = stats.processed.load();
  alloc_hooks::g_armed.store(true);
  // Self-check of the hooks: one allocation on this (main) thread must be counted.
  void* (*volatile checked_malloc)(std::size_t) = std::malloc;
  std::free(checked_malloc(16));
  const int main_tid = static_cast<int>(syscall(SYS_gettid));
  const int messages_at = view_messages.load();
  const bool enough = test::wait_for([&] { return stats.processed.load() >= armed_at + 1000; }, 600s);
  alloc_hooks::g_armed.store(false);
  const int view_armed = view_messages.load() - messages_at;
  const std::uint64_t frames = stats.processed.load() - armed_at;

  // Map slots to thread names while the pipeline threads still run.
  struct Row {
    std::string name;
    int slot;
    std::uint64_t allocs, frees;
  };
  std::vector<Row> rows;
  rows.reserve(alloc_hooks::kSlots);
  for (int i = 0; i < alloc_hooks::kSlots; ++i) {
    const auto& s = alloc_hooks::g_slots[static_cast<std::size_t>(i)];
    const int tid = s.tid.load();
    if (tid == 0) continue;
    rows.push_back({thread_name(tid), i, s.allocs.load(), s.frees.load()});
  }
  const bool link_ok = pipeline.link_connected();
  const PxiLinkCounters link_end = pipeline.link_counters();
  if (view) {
    reader_stop.store(true);
    view->stop();  // closes the client's connection: the reader's read fails at once
    reader.join();
  }
  pipeline.stop();
  if (with_view) {
    // Each frame is two messages at up to 15 Hz while the frames run as fast as they can.
    EXPECT_GT(view_armed, 10) << "the view client received too few messages in the armed window";
    std::printf("view open during the armed window: %d WebSocket messages received\n", view_armed);
  }

  ASSERT_TRUE(enough) << "only " << frames << " frames in the armed window";
  EXPECT_TRUE(link_ok) << "the PXI link dropped during the armed window";
  ASSERT_EQ(link_end.connects, connects_at)
      << "the PXI link reconnected during the armed window (heartbeat timeouts "
      << link_end.heartbeat_timeouts << ", io errors " << link_end.io_errors
      << "): the window did not measure the steady state";
  if (!PROXGUARD_RT_ALLOC_HOOKS) {
    std::printf("allocation hooks are off under sanitizers (they own malloc): %llu frames run, not counted\n",
                static_cast<unsigned long long>(frames));
    return;
  }
  EXPECT_EQ(alloc_hooks::g_overflow.load(), 0u) << "more threads than slots";
  std::printf("armed window: %llu frames processed\n", static_cast<unsigned long long>(frames));
  bool main_counted = false;
  for (const auto& s : alloc_hooks::g_slots) {
    if (s.tid.load() == main_tid && s.allocs.load() >= 1 && s.frees.load() >= 1) main_counted = true;
  }
  EXPECT_TRUE(main_counted) << "the hooks did not count the main thread's malloc/free: they are not live";
  int seen = 0;
  for (const auto& r : rows) {
    std::printf("  thread %-16s allocations %8llu frees %8llu\n", r.name.c_str(),
                static_cast<unsigned long long>(r.allocs), static_cast<unsigned long long>(r.frees));
    const bool rt =
        r.name.rfind("capture", 0) == 0 || r.name == "classify" || r.name == "control" || r.name == "link";
    if (!rt) continue;
    ++seen;
    EXPECT_EQ(r.allocs, 0u) << "thread " << r.name << " allocated on the real-time path";
    EXPECT_EQ(r.frees, 0u) << "thread " << r.name << " freed on the real-time path";
    if (r.allocs != 0) {
      const auto& s = alloc_hooks::g_slots[static_cast<std::size_t>(r.slot)];
      for (int k = 0; k < alloc_hooks::kTraces && k < s.traces.load(); ++k) {
        std::fprintf(stderr, "--- allocation %d on %s:\n", k, r.name.c_str());
        backtrace_symbols_fd(s.trace[static_cast<std::size_t>(k)].data(),
                             s.depth[static_cast<std::size_t>(k)], 2);
      }
    }
  }
  // A thread that made no counted call has no slot: that is the success case, so `seen` may be
  // below 4 (5 with two capture threads); the threads are alive (frames flowed through all of them).
  EXPECT_LE(seen, two_sensors ? 5 : 4);
}

// Under sanitizers the hooks are off and the case with the view open runs the same pipeline
// (and the view's threads besides): skipped there to keep the sanitizer stages short.
TEST(RtAlloc, CaptureClassifyControlLinkAllocateNothingAfterWarmUp) {
  if (!PROXGUARD_RT_ALLOC_HOOKS)
    GTEST_SKIP() << "allocation hooks are off under sanitizers; the view case runs this pipeline";
  run_armed(false);
}

// The live view reads the snapshot path: with a browser-like client open, the real-time threads
// still allocate nothing (the view's own threads, "view" and "view-feed", do, and are not checked).
TEST(RtAlloc, CaptureClassifyControlLinkAllocateNothingWithTheViewOpen) { run_armed(true); }

// Two sensors: both capture threads, the round-robin classification and the fusion allocate
// nothing either.
// Under sanitizers the hooks are off and the two-sensor pipeline's threads run under TSan in
// daemon_two_sensors_test: skipped there to keep the sanitizer stages short.
TEST(RtAlloc, TwoSensorsCaptureClassifyFuseAllocateNothing) {
  if (!PROXGUARD_RT_ALLOC_HOOKS) GTEST_SKIP() << "allocation hooks are off under sanitizers";
  run_armed(false, true);
}

}  // namespace
}  // namespace proxguard
