// The `replay` source: a fakenect dump folder (INDEX.txt + d-<time>-<timestamp>.pgm) or a
// folder of 16-bit PNG depth images, at the recorded timing times a rate factor, or as fast as
// possible (sensor.replay.rate: 0), optionally looping.
//
// fakenect dumps are read frame by frame straight into the pool buffer (open/read into the
// buffer: no allocation; file names are built at start). PNG folders are decoded at start
// (libpng allocates) and copied into the pool buffer per frame; they are meant for short
// sequences (at most kMaxPngFrames).
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "sources/frame_source.hpp"

namespace proxguard::daemon {

class ReplaySource final : public FrameSource {
 public:
  static constexpr std::size_t kMaxPngFrames = 2000;

  /// Reads the index (or lists the PNGs). Throws InputError naming the folder or file.
  ReplaySource(const std::filesystem::path& dir, double rate, bool loop);

  void start() override;
  SourceStatus next(std::uint16_t* spare, std::uint16_t** filled, FrameMeta& meta, int timeout_ms) override;
  bool reconnect() override;
  void stop() override {}
  [[nodiscard]] const char* name() const noexcept override { return "replay"; }

  /// Number of depth frames in one pass.
  [[nodiscard]] std::size_t frames() const noexcept { return paths_.empty() ? png_.size() : paths_.size(); }

 private:
  bool read_pgm_into(const std::string& path, std::uint16_t* out) noexcept;

  std::filesystem::path dir_;
  double rate_;
  bool loop_;
  std::vector<std::string> paths_;               ///< fakenect: full paths of the depth files
  std::vector<double> times_s_;                  ///< recorded wall times
  std::vector<std::uint32_t> timestamps_;        ///< device timestamps
  std::vector<std::vector<std::uint16_t>> png_;  ///< PNG folder, decoded at start (raw 11-bit)
  std::vector<std::uint16_t> scratch_;           ///< used when no spare buffer is offered
  std::vector<char> header_;                     ///< PGM header scratch
  std::size_t next_ = 0;
  std::int64_t t0_ns_ = 0;  ///< host time of frame 0 of this pass
  double time0_s_ = 0.0;
  bool ended_ = false;
};

}  // namespace proxguard::daemon
