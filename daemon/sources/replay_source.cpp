#include "sources/replay_source.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <time.h>
#include <unistd.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstring>

#include "proxguard/core/error.hpp"
#include "proxguard/perception/depth.hpp"
#include "proxguard/perception/depth_io.hpp"
#include "proxguard/perception/recording.hpp"

namespace proxguard::daemon {

namespace {
constexpr int kWidth = 640;
constexpr int kHeight = 480;
constexpr std::size_t kPixels = static_cast<std::size_t>(kWidth) * kHeight;

std::int64_t now_ns() {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}

/// Millimetres -> Kinect 11-bit raw disparity (inverse of the OpenKinect tan fit), so PNG
/// sequences go through the same decoding as the Kinect.
std::uint16_t mm_to_raw(double metres) {
  if (!(metres > 0.0)) return kKinectNoReading;
  const double raw = (std::atan(metres / 0.1236) - 1.1863) * 2842.5;
  if (!(raw >= 0.0) || raw >= 2047.0) return kKinectNoReading;
  return static_cast<std::uint16_t>(std::lround(raw));
}
}  // namespace

ReplaySource::ReplaySource(const std::filesystem::path& dir, double rate, bool loop)
    : dir_(dir), rate_(rate), loop_(loop), scratch_(kPixels), header_(64) {
  if (!std::filesystem::is_directory(dir)) {
    throw InputError("sensor.replay.path = " + dir.string() + ": not a folder");
  }
  if (std::filesystem::exists(dir / "INDEX.txt")) {
    for (const auto& e : recording::parse_index_file(dir)) {
      if (e.type != 'd') continue;
      paths_.push_back((dir / e.file).string());
      times_s_.push_back(e.wall_time_s);
      timestamps_.push_back(e.timestamp);
    }
    if (paths_.empty()) throw InputError((dir / "INDEX.txt").string() + ": no depth frames (d-*.pgm lines)");
    return;
  }
  std::vector<std::filesystem::path> pngs;
  for (const auto& f : std::filesystem::directory_iterator(dir)) {
    if (f.path().extension() == ".png") pngs.push_back(f.path());
  }
  std::sort(pngs.begin(), pngs.end());
  if (pngs.empty())
    throw InputError("sensor.replay.path = " + dir.string() + ": no INDEX.txt and no *.png files");
  if (pngs.size() > kMaxPngFrames) {
    throw InputError("sensor.replay.path = " + dir.string() + ": " + std::to_string(pngs.size()) +
                     " PNG files: at most " + std::to_string(kMaxPngFrames) +
                     " are replayed (decoded at start)");
  }
  for (const auto& p : pngs) {
    const DepthImage img = read_depth_file(p);
    if (img.width != kWidth || img.height != kHeight) {
      throw InputError(p.string() + ": " + std::to_string(img.width) + "x" + std::to_string(img.height) +
                       ": replay needs 640x480");
    }
    const double scale = img.format == DepthFormat::kTum ? 1.0 / 5000.0 : 1.0 / 1000.0;
    std::vector<std::uint16_t> raw(kPixels);
    for (std::size_t i = 0; i < kPixels; ++i) raw[i] = mm_to_raw(img.samples[i] * scale);
    png_.push_back(std::move(raw));
    times_s_.push_back(static_cast<double>(png_.size() - 1) / 30.0);
    timestamps_.push_back(static_cast<std::uint32_t>(png_.size() - 1));
  }
}

void ReplaySource::start() {
  next_ = 0;
  ended_ = false;
  t0_ns_ = now_ns();
  time0_s_ = times_s_.front();
}

bool ReplaySource::reconnect() {
  start();
  return true;
}

bool ReplaySource::read_pgm_into(const std::string& path, std::uint16_t* out) noexcept {
  // O_NONBLOCK: opening a FIFO (or a device) must not block capture; only a regular file of at
  // least a header and the samples is read.
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC | O_NONBLOCK);
  if (fd < 0) return false;
  struct stat st {};
  if (::fstat(fd, &st) != 0 || !S_ISREG(st.st_mode) ||
      st.st_size < static_cast<off_t>(kPixels * sizeof(std::uint16_t))) {
    ::close(fd);
    return false;
  }
  // Header: "P5 W H MAX" then one whitespace character; samples follow.
  const ssize_t n = ::pread(fd, header_.data(), header_.size(), 0);
  bool ok = n > 3 && header_[0] == 'P' && header_[1] == '5';
  std::size_t pos = 2;
  int fields[3] = {0, 0, 0};
  for (int f = 0; ok && f < 3; ++f) {
    while (pos < static_cast<std::size_t>(n) && std::isspace(static_cast<unsigned char>(header_[pos]))) ++pos;
    int v = 0;
    bool digits = false;
    while (pos < static_cast<std::size_t>(n) && std::isdigit(static_cast<unsigned char>(header_[pos]))) {
      v = v * 10 + (header_[pos] - '0');
      digits = true;
      ++pos;
    }
    ok = digits;
    fields[f] = v;
  }
  ok = ok && fields[0] == kWidth && fields[1] == kHeight && fields[2] > 255 &&
       pos < static_cast<std::size_t>(n);
  if (ok) {
    const auto offset = static_cast<off_t>(pos + 1);
    const auto bytes = static_cast<ssize_t>(kPixels * sizeof(std::uint16_t));
    ok = ::pread(fd, out, static_cast<std::size_t>(bytes), offset) == bytes;
    // fakenect dumps are little-endian (the recording x86 machine's order), as is this host.
    static_assert(__BYTE_ORDER__ == __ORDER_LITTLE_ENDIAN__, "replay assumes a little-endian host");
  }
  ::close(fd);
  return ok;
}

SourceStatus ReplaySource::next(std::uint16_t* spare, std::uint16_t** filled, FrameMeta& meta,
                                int timeout_ms) {
  if (ended_) return SourceStatus::kEnd;
  if (next_ >= frames()) {
    if (!loop_) {
      ended_ = true;
      return SourceStatus::kEnd;
    }
    next_ = 0;
    t0_ns_ = now_ns();
  }
  if (rate_ > 0.0) {
    const double offset_s = (times_s_[next_] - time0_s_) / rate_;
    const std::int64_t due = t0_ns_ + static_cast<std::int64_t>(offset_s * 1e9);
    const std::int64_t wait = due - now_ns();
    if (wait > static_cast<std::int64_t>(timeout_ms) * 1'000'000) {
      timespec ts{static_cast<time_t>(timeout_ms / 1000), static_cast<long>(timeout_ms % 1000) * 1'000'000};
      nanosleep(&ts, nullptr);
      return SourceStatus::kTimeout;
    }
    if (wait > 0) {
      timespec ts{static_cast<time_t>(due / 1'000'000'000), static_cast<long>(due % 1'000'000'000)};
      while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr) == EINTR) {
      }
    }
  }
  std::uint16_t* out = spare != nullptr ? spare : scratch_.data();
  bool ok = true;
  if (!paths_.empty()) {
    ok = read_pgm_into(paths_[next_], out);
  } else {
    std::memcpy(out, png_[next_].data(), kPixels * sizeof(std::uint16_t));
  }
  meta.device_timestamp = timestamps_[next_];
  ++next_;
  if (!ok) return SourceStatus::kBadFrame;
  if (spare == nullptr) return SourceStatus::kDropped;
  *filled = out;
  return SourceStatus::kFrame;
}

}  // namespace proxguard::daemon
