#include "sources/freenect_source.hpp"

#include <sys/time.h>

#include <chrono>
#include <cstdlib>  // std::aligned_alloc
#include <string>

#include "proxguard/core/error.hpp"

namespace proxguard::daemon {

namespace {
constexpr int kWidth = 640;
constexpr int kHeight = 480;
}  // namespace

const char* source_status_name(SourceStatus s) noexcept {
  switch (s) {
    case SourceStatus::kFrame:
      return "frame";
    case SourceStatus::kDropped:
      return "dropped";
    case SourceStatus::kBadFrame:
      return "bad-frame";
    case SourceStatus::kTimeout:
      return "timeout";
    case SourceStatus::kEnd:
      return "end";
    case SourceStatus::kError:
      return "error";
  }
  return "unknown";
}

FreenectSource::FreenectSource(int device_index) : device_index_(device_index) {
  // fakenect hands the callback a pointer into our buffer; it must stay valid and be aligned.
  scratch_ = static_cast<std::uint16_t*>(std::aligned_alloc(64, kWidth * kHeight * sizeof(std::uint16_t)));
  if (scratch_ == nullptr) throw Error("freenect: cannot allocate the scratch depth buffer");
}

FreenectSource::~FreenectSource() {
  close();
  std::free(scratch_);
}

void FreenectSource::depth_callback(freenect_device* dev, void* depth, std::uint32_t timestamp) {
  auto* self = static_cast<FreenectSource*>(freenect_get_user(dev));
  self->completed_ = static_cast<std::uint16_t*>(depth);
  self->completed_ts_ = timestamp;
  self->got_frame_ = true;
  // The next frame goes into the spare buffer the capture thread offered (glview's pattern);
  // without one, keep writing into the scratch buffer and the completed frame is dropped later.
  std::uint16_t* next = self->pending_spare_ != nullptr ? self->pending_spare_ : self->scratch_;
  if (next != self->current_) {
    freenect_set_depth_buffer(dev, next);
    self->current_ = next;
  }
  self->pending_spare_ = nullptr;
}

void FreenectSource::open() {
  if (freenect_init(&ctx_, nullptr) < 0 || ctx_ == nullptr) {
    ctx_ = nullptr;
    throw Error("freenect: freenect_init failed (libusb not usable?)");
  }
  freenect_select_subdevices(ctx_, FREENECT_DEVICE_CAMERA);
  const int n = freenect_num_devices(ctx_);
  if (n <= device_index_) {
    close();
    throw Error("freenect: sensor.freenect.device = " + std::to_string(device_index_) + ": only " +
                std::to_string(n) + " Kinect device(s) found");
  }
  if (freenect_open_device(ctx_, &dev_, device_index_) < 0) {
    dev_ = nullptr;
    close();
    throw Error("freenect: cannot open device " + std::to_string(device_index_) +
                " (permissions? group plugdev)");
  }
  freenect_set_user(dev_, this);
  freenect_set_depth_callback(dev_, &FreenectSource::depth_callback);
  // The only mode fakenect 0.5.3 replays: 11-bit raw disparity at 640x480 (others abort).
  const freenect_frame_mode mode = freenect_find_depth_mode(FREENECT_RESOLUTION_MEDIUM, FREENECT_DEPTH_11BIT);
  if (freenect_set_depth_mode(dev_, mode) < 0) {
    close();
    throw Error("freenect: cannot select FREENECT_DEPTH_11BIT at 640x480");
  }
  // After a reconnect keep the buffer of the previous connection: it is a pool frame the capture
  // thread handed over, and dropping it would shrink the pool by one at every reconnect.
  if (current_ == nullptr) current_ = scratch_;
  freenect_set_depth_buffer(dev_, current_);
  if (freenect_start_depth(dev_) < 0) {
    close();
    throw Error("freenect: freenect_start_depth failed");
  }
}

void FreenectSource::close() {
  if (dev_ != nullptr) {
    freenect_stop_depth(dev_);
    freenect_close_device(dev_);
    dev_ = nullptr;
  }
  if (ctx_ != nullptr) {
    freenect_shutdown(ctx_);
    ctx_ = nullptr;
  }
}

void FreenectSource::start() { open(); }

SourceStatus FreenectSource::next(std::uint16_t* spare, std::uint16_t** filled, FrameMeta& meta,
                                  int timeout_ms) {
  if (ctx_ == nullptr) return SourceStatus::kError;
  // Still writing into the scratch buffer (right after open(), or the pool was empty at the last
  // frame): switch to the offered pool buffer now, so the next frame is not dropped.
  if (current_ == scratch_ && spare != nullptr) {
    freenect_set_depth_buffer(dev_, spare);
    current_ = spare;
    spare = nullptr;
  }
  // After a timeout the capture thread offers the same buffer again: it is already current.
  if (spare == current_) spare = nullptr;
  pending_spare_ = spare;
  got_frame_ = false;
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::milliseconds(timeout_ms);
  while (!got_frame_) {
    const auto left =
        std::chrono::duration_cast<std::chrono::microseconds>(deadline - std::chrono::steady_clock::now());
    if (left.count() <= 0) return SourceStatus::kTimeout;
    timeval tv{};
    tv.tv_sec = static_cast<time_t>(left.count() / 1000000);
    tv.tv_usec = static_cast<suseconds_t>(left.count() % 1000000);
    // Blocks in libusb (or fakenect's sleep) until the next transfer: the capture thread's wait.
    const int rc = freenect_process_events_timeout(ctx_, &tv);
    if (rc < 0) {
      // The device is gone: libusb reports an unplugged Kinect this way, and Debian's fakenect
      // returns -1 once its recording is exhausted (a device that never comes back: reopening
      // succeeds, but it delivers nothing). The capture thread reconnects with back-off.
      if (got_frame_) break;
      return SourceStatus::kError;
    }
  }
  meta.device_timestamp = completed_ts_;
  if (completed_ == scratch_) return SourceStatus::kDropped;
  *filled = completed_;
  return SourceStatus::kFrame;
}

bool FreenectSource::reconnect() {
  close();
  try {
    open();
    return true;
  } catch (const Error&) {
    close();
    return false;
  }
}

void FreenectSource::stop() { close(); }

}  // namespace proxguard::daemon
