// Recording writer thread (see recorder.hpp).
#include "ops/recorder.hpp"

#include <chrono>
#include <cstring>
#include <exception>

#include "proxguard/core/error.hpp"

#include <spdlog/spdlog.h>

namespace proxguard::daemon {

namespace {
RecorderOptions checked(RecorderOptions o) {
  if (o.width <= 0 || o.height <= 0 || o.slots < 1 || o.slots > 1024) {
    throw InputError("recorder: width, height must be > 0 and slots in [1, 1024]");
  }
  return o;
}
}  // namespace

Recorder::Recorder(const std::filesystem::path& dir, RecorderOptions options)
    : dir_(dir),
      options_(checked(options)),
      fakenect_(dir),
      csv_(dir / "frames.csv", options.joints),
      slots_(options.slots),
      free_(options.slots),
      filled_(options.slots) {
  for (std::size_t i = 0; i < slots_.size(); ++i) {
    slots_[i].depth.resize(static_cast<std::size_t>(options_.width) *
                           static_cast<std::size_t>(options_.height));
    free_.push(static_cast<std::uint32_t>(i));
  }
}

Recorder::~Recorder() { stop(); }

void Recorder::start() {
  if (!thread_.joinable() && !stop_.load()) thread_ = std::thread([this] { run(); });
}

bool Recorder::submit(std::span<const std::uint16_t> depth, const RecordedFrame& meta) noexcept {
  std::uint32_t i = 0;
  if (!accepting_.load(std::memory_order_acquire) || depth.size() != slots_[0].depth.size() ||
      !free_.pop(i)) {
    dropped_.fetch_add(1, std::memory_order_relaxed);
    return false;
  }
  Slot& s = slots_[i];
  std::memcpy(s.depth.data(), depth.data(), depth.size_bytes());
  s.meta = meta;
  filled_.push(i);  // cannot fail: at most `slots` indices exist
  return true;
}

void Recorder::write(const Slot& slot) {
  const auto& m = slot.meta;
  const auto n = static_cast<std::size_t>(options_.joints);
  fakenect_.write_depth(slot.depth, options_.width, options_.height, m.wall_time_s, m.device_timestamp);
  csv_.write({m.frame, m.wall_time_s, m.device_timestamp, m.mode, std::span(m.measured_rad.data(), n),
              std::span(m.commanded_rad.data(), n), m.latency_us, m.perception_us, m.control_us,
              m.obstacle_points, m.min_distance_m, m.tilt_rad, m.closing_speed_m_s, m.ssm_scale});
}

void Recorder::run() {
  bool failed = false;
  for (;;) {
    std::uint32_t i = 0;
    bool any = false;
    while (filled_.pop(i)) {
      any = true;
      if (!failed) {
        try {
          write(slots_[i]);
          written_.fetch_add(1, std::memory_order_relaxed);
        } catch (const std::exception& e) {
          failed = true;
          {
            const std::lock_guard lock(error_mutex_);
            error_ = e.what();
          }
          failed_.store(true, std::memory_order_release);
          // The writer thread is not real-time: it may log at once.
          spdlog::error("recording {} failed: {}; later frames are dropped", dir_.string(), e.what());
        }
      }
      if (failed) dropped_.fetch_add(1, std::memory_order_relaxed);
      free_.push(i);
    }
    if (!any) {
      if (stop_.load(std::memory_order_acquire)) break;
      // Polling keeps the pipeline side free of system calls (no futex wake per frame).
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
  }
}

std::string Recorder::error() const {
  const std::lock_guard lock(error_mutex_);
  return error_;
}

Recorder::Stats Recorder::stop() {
  accepting_.store(false, std::memory_order_release);
  if (!stop_.exchange(true) && !thread_.joinable()) {
    thread_ = std::thread([this] { run(); });  // never started: still write what is queued
  }
  if (thread_.joinable()) thread_.join();
  const std::lock_guard lock(error_mutex_);
  return {written_.load(), dropped_.load(), error_};
}

}  // namespace proxguard::daemon
