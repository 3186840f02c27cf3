// Recordings in the format of libfreenect's fakenect-record (INDEX.txt, d-<wall s>-<dev ts>.pgm
// with the raw 11-bit depth as little-endian 16-bit samples; r-/a- entries optional), so that
// Debian's fakenect library and proxguard's replay source both play them back, plus a
// per-frame CSV of what the controller did.
// Real-time safety: nothing here is real-time safe; the daemon's recording writer thread calls
// the writers and the replay source's set-up calls the readers.
// Folder layout: docs/operations.md, "Recordings".
#pragma once

#include <cstdint>
#include <filesystem>
#include <fstream>
#include <istream>
#include <limits>
#include <span>
#include <string>
#include <vector>

#include "proxguard/core/mode.hpp"

namespace proxguard::recording {

inline constexpr int kKinectWidth = 640;
inline constexpr int kKinectHeight = 480;

/// One INDEX.txt entry.
struct IndexEntry {
  char type = 'd';              ///< 'd' depth, 'r' colour, 'a' accelerometer
  double wall_time_s = 0.0;     ///< host wall-clock time of the recording
  std::uint32_t timestamp = 0;  ///< device timestamp (Kinect 60 MHz clock)
  std::string file;             ///< name relative to the folder
  int line = 0;                 ///< 1-based line in INDEX.txt
};

/// The fakenect depth file name for a frame: "d-%f-%u.pgm" as fakenect-record prints it.
std::string depth_file_name(double wall_time_s, std::uint32_t timestamp);

/// Parse INDEX.txt. Empty lines are skipped; anything else must be `<d|r|a>-<seconds>-<uint>`
/// followed by '.' or '-' and the rest of the name, without '/' (no escaping the folder), with
/// wall times not decreasing. Throws InputError "INDEX.txt:LINE: ..." naming the rule.
std::vector<IndexEntry> parse_index(std::istream& in, const std::string& name = "INDEX.txt");
/// parse_index of DIR/INDEX.txt; errors name the full path.
std::vector<IndexEntry> parse_index_file(const std::filesystem::path& dir);

/// Read a fakenect depth PGM ("P5 W H 65535\n", little-endian 16-bit samples) into `out`
/// (resized to W*H); returns {W, H}. read_raw_pgm (depth_io.hpp) parses it: throws InputError
/// "<file>: <rule>". Not real-time safe (file I/O, allocates).
std::pair<int, int> read_depth_pgm(const std::filesystem::path& file, std::vector<std::uint16_t>& out);

/// Writes a fakenect-format folder: frames as d-*.pgm, each appended to INDEX.txt and flushed,
/// so a recording cut short by a crash still replays up to its last complete frame.
class FakenectWriter {
 public:
  /// Creates `dir` (and parents) and INDEX.txt. Throws InputError when the folder already holds
  /// an INDEX.txt (never overwrite a recording) or cannot be written.
  explicit FakenectWriter(const std::filesystem::path& dir);

  /// Write one depth frame: `samples` is row-major `width * height`. The file is written
  /// completely before its INDEX.txt line. Throws InputError on I/O failure or a size mismatch.
  void write_depth(std::span<const std::uint16_t> samples, int width, int height, double wall_time_s,
                   std::uint32_t timestamp);

  [[nodiscard]] std::uint64_t frames() const { return frames_; }
  [[nodiscard]] const std::filesystem::path& dir() const { return dir_; }

 private:
  std::filesystem::path dir_;
  std::ofstream index_;
  std::vector<char> scratch_;  ///< header + samples, reused across frames
  std::uint64_t frames_ = 0;
};

/// One CSV row: what happened to one frame.
struct FrameRecord {
  std::uint64_t frame = 0;
  double wall_time_s = 0.0;
  std::uint32_t device_timestamp = 0;
  ctl::Mode mode = ctl::Mode::kNormal;
  std::span<const double> measured_rad;   ///< joint angles from the PXI
  std::span<const double> commanded_rad;  ///< joint targets sent
  double latency_us = 0.0;                ///< host receipt -> command written
  double perception_us = 0.0;             ///< decode + classify
  double control_us = 0.0;                ///< controller step
  std::uint64_t obstacle_points = 0;
  /// Smallest obstacle distance to a cylinder surface in the frame, metres (+inf: none; "inf").
  double min_distance_m = std::numeric_limits<double>::infinity();
  double tilt_rad = 0.0;  ///< tilt of the tool (glass) axis of the commanded joint target
  /// Closing speed of the closest obstacle (that of the cylinder with the smallest separation;
  /// control/ssm.hpp), m/s, > 0 approaching; 0 without an obstacle.
  double closing_speed_m_s = 0.0;
  double ssm_scale = 1.0;  ///< speed scale of the speed-and-separation supervisor (0: stopped)
};

/// frames.csv next to INDEX.txt. Header:
/// frame,wall_time_s,device_timestamp,mode,q_meas_0..q_meas_{n-1},q_cmd_0..q_cmd_{n-1},
/// latency_us,perception_us,control_us,obstacle_points,min_distance_m,tilt_rad,closing_speed_m_s,
/// ssm_scale
class FrameCsvWriter {
 public:
  /// `joints`: the number of joints (1..kMaxJoints). Throws InputError when the file exists or
  /// cannot be created.
  FrameCsvWriter(const std::filesystem::path& file, int joints);
  /// Append one row (flushed). Throws InputError when a joint span has the wrong size or I/O fails.
  void write(const FrameRecord& r);

 private:
  std::filesystem::path file_;
  std::ofstream out_;
  int joints_;
};

}  // namespace proxguard::recording
