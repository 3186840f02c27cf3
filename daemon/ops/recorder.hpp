// `record start DIR`: depth frames and per-frame controller data go from the real-time pipeline
// through preallocated slots and lock-free queues to a writer thread that writes a
// fakenect-format folder (INDEX.txt, d-*.pgm) plus frames.csv (proxguard/perception/recording.hpp).
// When the disk is slow and no slot is free, the frame is dropped from the recording and
// counted; control never waits.
#pragma once

#include <array>
#include <atomic>
#include <cstdint>
#include <filesystem>
#include <limits>
#include <memory>
#include <mutex>
#include <span>
#include <string>
#include <thread>
#include <vector>

#include <boost/lockfree/spsc_queue.hpp>

#include "proxguard/core/mode.hpp"
#include "proxguard/core/types.hpp"
#include "proxguard/perception/recording.hpp"

namespace proxguard::daemon {

/// What the pipeline hands over with each depth frame (fixed size, no allocation).
struct RecordedFrame {
  std::uint64_t frame = 0;
  double wall_time_s = 0.0;
  std::uint32_t device_timestamp = 0;
  ctl::Mode mode = ctl::Mode::kNormal;
  std::array<double, kMaxJoints> measured_rad{}, commanded_rad{};  ///< first `joints` are used
  double latency_us = 0.0, perception_us = 0.0, control_us = 0.0;
  std::uint64_t obstacle_points = 0;
  double min_distance_m = std::numeric_limits<double>::infinity();  ///< +inf: no obstacle
  double tilt_rad = 0.0;                                            ///< of the commanded target
  double closing_speed_m_s = 0.0;  ///< of the closest obstacle (recording::FrameRecord)
  double ssm_scale = 1.0;          ///< the speed-and-separation supervisor's scale
};

struct RecorderOptions {
  int width = recording::kKinectWidth, height = recording::kKinectHeight;
  int joints = 6;         ///< columns in frames.csv (1..kMaxJoints)
  std::size_t slots = 8;  ///< frames that may wait for the disk
};

class Recorder {
 public:
  /// Creates DIR, INDEX.txt and frames.csv and preallocates the slots. Throws InputError
  /// (existing recording, unwritable folder, bad options). Not real-time safe. The writer
  /// thread starts with start().
  Recorder(const std::filesystem::path& dir, RecorderOptions options);
  ~Recorder();  ///< stop()
  Recorder(const Recorder&) = delete;
  Recorder& operator=(const Recorder&) = delete;

  void start();  ///< launch the writer thread. Not real-time safe.

  /// Hand one frame to the writer: copies `depth` (width*height samples) into a free slot.
  /// Real-time safe: wait-free, no allocation, no system call. Returns false (and counts a
  /// drop) when no slot is free, the size is wrong or the recorder is stopping. Call from one
  /// thread only (single producer).
  bool submit(std::span<const std::uint16_t> depth, const RecordedFrame& meta) noexcept;

  struct Stats {
    std::uint64_t written = 0, dropped = 0;
    std::string error;  ///< first write error (the recording stops growing after it)
  };
  /// Stop accepting frames, write the queued ones, join the writer. Idempotent. Not real-time
  /// safe. The pipeline must have stopped calling submit() first (e.g. the socket thread clears
  /// the pipeline's atomic Recorder pointer and waits one frame before calling stop()).
  Stats stop();

  [[nodiscard]] std::uint64_t written() const { return written_.load(std::memory_order_relaxed); }
  [[nodiscard]] std::uint64_t dropped() const { return dropped_.load(std::memory_order_relaxed); }
  [[nodiscard]] const std::filesystem::path& dir() const { return dir_; }
  /// True once a write failed (full disk, I/O error): the recording is incomplete. Any thread.
  [[nodiscard]] bool failed() const noexcept { return failed_.load(std::memory_order_acquire); }
  /// The first write error, empty when none. Not real-time safe (copies under a lock).
  [[nodiscard]] std::string error() const;

 private:
  struct Slot {
    std::vector<std::uint16_t> depth;
    RecordedFrame meta;
  };
  void run();
  void write(const Slot& slot);

  std::filesystem::path dir_;
  RecorderOptions options_;
  recording::FakenectWriter fakenect_;
  recording::FrameCsvWriter csv_;
  std::vector<Slot> slots_;
  boost::lockfree::spsc_queue<std::uint32_t> free_, filled_;  // free: writer -> pipeline
  std::atomic<bool> accepting_{true}, stop_{false};
  std::atomic<std::uint64_t> written_{0}, dropped_{0};
  std::atomic<bool> failed_{false};
  mutable std::mutex error_mutex_;
  std::string error_;
  std::thread thread_;
};

}  // namespace proxguard::daemon
