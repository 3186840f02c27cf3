// The `freenect` source: libfreenect's C API, 11-bit depth at 640x480 (the only mode Debian's
// fakenect replays), our own depth buffers, disconnect detection and reconnection.
#pragma once

#include <libfreenect.h>

#include "sources/frame_source.hpp"

namespace proxguard::daemon {

class FreenectSource final : public FrameSource {
 public:
  explicit FreenectSource(int device_index);
  ~FreenectSource() override;
  FreenectSource(const FreenectSource&) = delete;
  FreenectSource& operator=(const FreenectSource&) = delete;

  void start() override;
  SourceStatus next(std::uint16_t* spare, std::uint16_t** filled, FrameMeta& meta, int timeout_ms) override;
  bool reconnect() override;
  void stop() override;
  [[nodiscard]] const char* name() const noexcept override { return "freenect"; }
  /// A Kinect that sends nothing for 15 timeouts (2 frame periods each, about 1 s) is treated as
  /// unplugged: libusb does not always report a vanished device as an error.
  [[nodiscard]] int lost_after_timeouts() const noexcept override { return 15; }

 private:
  static void depth_callback(freenect_device* dev, void* depth, std::uint32_t timestamp);
  void open();
  void close();

  int device_index_;
  freenect_context* ctx_ = nullptr;
  freenect_device* dev_ = nullptr;
  std::uint16_t* current_ = nullptr;  ///< buffer libfreenect writes the next frame into
  std::uint16_t* scratch_ = nullptr;  ///< used when the pool had no spare buffer
  // Set by the callback (same thread: libfreenect calls it from freenect_process_events).
  std::uint16_t* completed_ = nullptr;
  std::uint32_t completed_ts_ = 0;
  bool got_frame_ = false;
  std::uint16_t* pending_spare_ = nullptr;
};

}  // namespace proxguard::daemon
