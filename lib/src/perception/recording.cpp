// fakenect-format recordings (format: recording.hpp and docs/operations.md, "Recordings").
#include "proxguard/perception/recording.hpp"

#include <cerrno>
#include <charconv>
#include <cinttypes>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <sstream>
#include <utility>

#include "proxguard/core/error.hpp"
#include "proxguard/core/types.hpp"
#include "proxguard/perception/depth_io.hpp"

namespace proxguard::recording {

std::string depth_file_name(double wall_time_s, std::uint32_t timestamp) {
  char buf[96];
  std::snprintf(buf, sizeof(buf), "d-%f-%" PRIu32 ".pgm", wall_time_s, timestamp);
  return buf;
}

namespace {

[[noreturn]] void bad_line(const std::string& name, int line, const std::string& text,
                           const std::string& rule) {
  throw InputError(name + ":" + std::to_string(line) + ": '" + text + "': " + rule);
}

}  // namespace

std::vector<IndexEntry> parse_index(std::istream& in, const std::string& name) {
  std::vector<IndexEntry> out;
  std::string text;
  int line = 0;
  double last_time = -1.0;
  while (std::getline(in, text)) {
    ++line;
    if (!text.empty() && text.back() == '\r') text.pop_back();
    if (text.empty()) continue;
    IndexEntry e;
    e.line = line;
    e.file = text;
    e.type = text[0];
    if (e.type != 'd' && e.type != 'r' && e.type != 'a') {
      bad_line(name, line, text, "entries start with d- (depth), r- (colour) or a- (accelerometer)");
    }
    if (text.size() < 2 || text[1] != '-') bad_line(name, line, text, "expected '-' after the type letter");
    if (text.find('/') != std::string::npos || text.find('\0') != std::string::npos) {
      bad_line(name, line, text, "file names must not contain '/'");
    }
    // Wall time: digits with an optional fraction.
    const char* p = text.c_str() + 2;
    char* end = nullptr;
    errno = 0;
    e.wall_time_s = std::strtod(p, &end);
    if (end == p || errno != 0 || !std::isfinite(e.wall_time_s) || e.wall_time_s < 0.0 || !std::isdigit(*p)) {
      bad_line(name, line, text, "expected <type>-<wall time, seconds>-<device timestamp>");
    }
    if (*end != '-') bad_line(name, line, text, "expected '-' after the wall time");
    const char* ts = end + 1;
    std::uint64_t stamp = 0;
    const auto r = std::from_chars(ts, text.c_str() + text.size(), stamp);
    if (r.ec != std::errc() || r.ptr == ts || stamp > 0xffffffffULL) {
      bad_line(name, line, text, "device timestamp must be an unsigned 32-bit integer");
    }
    if (r.ptr == text.c_str() + text.size() || (*r.ptr != '.' && *r.ptr != '-')) {
      bad_line(name, line, text, "expected '.' or '-' and the file extension after the device timestamp");
    }
    e.timestamp = static_cast<std::uint32_t>(stamp);
    if (e.wall_time_s < last_time) bad_line(name, line, text, "wall times must not decrease");
    last_time = e.wall_time_s;
    out.push_back(std::move(e));
  }
  return out;
}

std::vector<IndexEntry> parse_index_file(const std::filesystem::path& dir) {
  const auto path = dir / "INDEX.txt";
  std::ifstream in(path);
  if (!in) throw InputError(path.string() + ": cannot open (not a fakenect recording?)");
  return parse_index(in, path.string());
}

std::pair<int, int> read_depth_pgm(const std::filesystem::path& file, std::vector<std::uint16_t>& out) {
  DepthImage img = read_raw_pgm(file);
  out = std::move(img.samples);
  return {img.width, img.height};
}

FakenectWriter::FakenectWriter(const std::filesystem::path& dir) : dir_(dir) {
  std::error_code ec;
  std::filesystem::create_directories(dir_, ec);
  if (ec) throw InputError(dir_.string() + ": cannot create the recording folder: " + ec.message());
  const auto index = dir_ / "INDEX.txt";
  if (std::filesystem::exists(index))
    throw InputError(index.string() + ": exists; will not overwrite a recording");
  index_.open(index, std::ios::out | std::ios::trunc);
  if (!index_) throw InputError(index.string() + ": cannot create");
}

void FakenectWriter::write_depth(std::span<const std::uint16_t> samples, int width, int height,
                                 double wall_time_s, std::uint32_t timestamp) {
  if (width <= 0 || height <= 0 ||
      samples.size() != static_cast<std::size_t>(width) * static_cast<std::size_t>(height)) {
    throw InputError("recording " + dir_.string() + ": frame of " + std::to_string(samples.size()) +
                     " samples does not match " + std::to_string(width) + "x" + std::to_string(height));
  }
  const std::string header = "P5 " + std::to_string(width) + " " + std::to_string(height) + " 65535\n";
  scratch_.resize(header.size() + samples.size() * 2);
  std::memcpy(scratch_.data(), header.data(), header.size());
  char* p = scratch_.data() + header.size();
  for (const std::uint16_t s : samples) {  // little-endian, as fakenect memcpy()s it on x86
    *p++ = static_cast<char>(s & 0xff);
    *p++ = static_cast<char>(s >> 8);
  }
  const std::string name = depth_file_name(wall_time_s, timestamp);
  const auto path = dir_ / name;
  {
    std::ofstream f(path, std::ios::binary | std::ios::trunc);
    f.write(scratch_.data(), static_cast<std::streamsize>(scratch_.size()));
    f.close();
    if (!f) throw InputError(path.string() + ": write failed");
  }
  index_ << name << '\n';
  index_.flush();
  if (!index_) throw InputError((dir_ / "INDEX.txt").string() + ": write failed");
  ++frames_;
}

FrameCsvWriter::FrameCsvWriter(const std::filesystem::path& file, int joints) : file_(file), joints_(joints) {
  if (joints < 1 || joints > kMaxJoints) {
    throw InputError(file.string() + ": joints = " + std::to_string(joints) + ": must be in [1, " +
                     std::to_string(kMaxJoints) + "]");
  }
  if (std::filesystem::exists(file))
    throw InputError(file.string() + ": exists; will not overwrite a recording");
  out_.open(file, std::ios::out | std::ios::trunc);
  if (!out_) throw InputError(file.string() + ": cannot create");
  out_ << "frame,wall_time_s,device_timestamp,mode";
  for (const char* prefix : {"q_meas_", "q_cmd_"}) {
    for (int i = 0; i < joints; ++i) out_ << ',' << prefix << i;
  }
  out_ << ",latency_us,perception_us,control_us,obstacle_points,min_distance_m,tilt_rad,closing_speed_m_s,"
          "ssm_scale\n";
  out_.flush();
}

void FrameCsvWriter::write(const FrameRecord& r) {
  const auto n = static_cast<std::size_t>(joints_);
  if (r.measured_rad.size() != n || r.commanded_rad.size() != n) {
    throw InputError(file_.string() + ": frame " + std::to_string(r.frame) + " has " +
                     std::to_string(r.measured_rad.size()) + " measured and " +
                     std::to_string(r.commanded_rad.size()) + " commanded joints, expected " +
                     std::to_string(joints_));
  }
  char buf[64];
  auto num = [&](double v) {
    std::snprintf(buf, sizeof(buf), "%.9g", v);
    out_ << ',' << buf;
  };
  std::snprintf(buf, sizeof(buf), "%.6f", r.wall_time_s);
  out_ << r.frame << ',' << buf << ',' << r.device_timestamp << ',' << ctl::mode_name(r.mode);
  for (double q : r.measured_rad) num(q);
  for (double q : r.commanded_rad) num(q);
  num(r.latency_us);
  num(r.perception_us);
  num(r.control_us);
  out_ << ',' << r.obstacle_points;
  num(r.min_distance_m);
  num(r.tilt_rad);
  num(r.closing_speed_m_s);
  num(r.ssm_scale);
  out_ << '\n';
  out_.flush();
  if (!out_) throw InputError(file_.string() + ": write failed");
}

}  // namespace proxguard::recording
