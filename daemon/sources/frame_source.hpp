// Sensor sources (`sensor.source`): freenect (libfreenect C API), replay (fakenect dumps or PNG
// folders) and sim (the scenario renderer). Every source delivers Kinect v1 11-bit raw depth at
// 640x480 into buffers of the frame pool; no source allocates after start().
#pragma once

#include <cstdint>
#include <memory>
#include <string>

#include "proxguard/config/config.hpp"
#include "proxguard/rt/latest_value.hpp"

namespace proxguard {
struct MeasuredJointState;
}

namespace proxguard::daemon {

enum class SourceStatus {
  kFrame,     ///< a frame is in *filled
  kDropped,   ///< a frame arrived but there was no spare buffer; it was discarded (counted)
  kBadFrame,  ///< a frame arrived but could not be read (corrupt file); skipped and counted
  kTimeout,   ///< nothing within the timeout (the monitor decides whether that is a stall)
  kEnd,       ///< the recording ended (replay without loop): nothing more will come
  kError,     ///< the device failed or disappeared; call reconnect() (with back-off)
};

const char* source_status_name(SourceStatus s) noexcept;

/// Frame timing and identity as the sensor reported it.
struct FrameMeta {
  std::uint64_t device_timestamp = 0;
};

class FrameSource {
 public:
  virtual ~FrameSource() = default;

  /// Open the device or files. Not real-time safe; throws Error with a clear message.
  virtual void start() = 0;

  /// Wait for the next frame, at most timeout_ms. `spare` is a free pool buffer the source may
  /// fill or keep (freenect keeps it as the buffer for the next frame); nullptr when the pool is
  /// empty. On kFrame, *filled is the pool buffer holding the frame. Blocks only while waiting
  /// for the frame; no allocation. Capture-thread only.
  virtual SourceStatus next(std::uint16_t* spare, std::uint16_t** filled, FrameMeta& meta,
                            int timeout_ms) = 0;

  /// Try to reopen after kError (back-off is the caller's). Not real-time safe.
  virtual bool reconnect() = 0;

  /// Release the device (called from the capture thread before it exits).
  virtual void stop() = 0;

  [[nodiscard]] virtual const char* name() const noexcept = 0;

  /// Consecutive kTimeout results after which the capture thread treats the device as lost and
  /// reconnects (0: never; a paused recording is a stall, not a lost device). Real-time safe.
  [[nodiscard]] virtual int lost_after_timeouts() const noexcept { return 0; }

  /// The measured joint state (the sim source draws the arm there). Default: unused.
  virtual void attach_joint_state(const LatestValue<MeasuredJointState>* /*state*/) noexcept {}
};

}  // namespace proxguard::daemon
