// fakenect-format recordings: writer output byte for byte, the INDEX.txt parser (each
// malformed-line rule with file:line), the CSV writer, the real openiss-table dump, and a replay
// of a synthetic recording through Debian's real fakenect library.
#include "proxguard/perception/recording.hpp"

#include <gtest/gtest.h>

#include <cstdio>
#include <fstream>
#include <sstream>

#include "proxguard/core/error.hpp"
#include "support/test_support.hpp"

namespace rec = proxguard::recording;
using proxguard::test::TempDir;

namespace {

std::string slurp(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// Synthetic 11-bit frame k: distinct per pixel and per frame, includes 2047 (no reading).
std::vector<std::uint16_t> pattern(int k) {
  std::vector<std::uint16_t> f(640 * 480);
  for (int y = 0; y < 480; ++y) {
    for (int x = 0; x < 640; ++x) {
      f[static_cast<std::size_t>(y * 640 + x)] = static_cast<std::uint16_t>((x + 7 * y + 131 * k) % 2048);
    }
  }
  return f;
}

std::uint64_t fnv1a(const std::vector<std::uint16_t>& f) {
  std::uint64_t h = 1469598103934665603ULL;
  for (std::uint16_t s : f) {
    h = (h ^ (s & 0xffU)) * 1099511628211ULL;  // little-endian byte order
    h = (h ^ (s >> 8U)) * 1099511628211ULL;
  }
  return h;
}

std::string index_error(const std::string& text) {
  std::istringstream in(text);
  try {
    (void)rec::parse_index(in, "rec/INDEX.txt");
  } catch (const proxguard::InputError& e) {
    return e.what();
  }
  return "no error";
}

}  // namespace

TEST(Recording, DepthFileNameMatchesFakenectRecord) {
  EXPECT_EQ(rec::depth_file_name(1513096835.219278, 2320228015U), "d-1513096835.219278-2320228015.pgm");
  EXPECT_EQ(rec::depth_file_name(12.5, 0), "d-12.500000-0.pgm");
}

TEST(Recording, WriterProducesFakenectBytes) {
  TempDir dir;
  const auto out = dir.path() / "rec";
  {
    rec::FakenectWriter w(out);
    std::vector<std::uint16_t> tiny = {0x0102, 0x07ff, 0, 966};
    w.write_depth(tiny, 2, 2, 100.25, 7);
    w.write_depth(tiny, 2, 2, 100.5, 8);
    EXPECT_EQ(w.frames(), 2U);
    EXPECT_THROW(w.write_depth(tiny, 3, 2, 101.0, 9), proxguard::InputError);
  }
  EXPECT_EQ(slurp(out / "INDEX.txt"), "d-100.250000-7.pgm\nd-100.500000-8.pgm\n");
  EXPECT_EQ(slurp(out / "d-100.250000-7.pgm"),
            std::string("P5 2 2 65535\n\x02\x01\xff\x07\x00\x00\xc6\x03", 21));
  std::vector<std::uint16_t> back;
  EXPECT_EQ(rec::read_depth_pgm(out / "d-100.500000-8.pgm", back), std::make_pair(2, 2));
  EXPECT_EQ(back, (std::vector<std::uint16_t>{0x0102, 0x07ff, 0, 966}));
  EXPECT_THROW(rec::FakenectWriter{out}, proxguard::InputError);  // never overwrites a recording
}

TEST(Recording, IndexParserAcceptsFakenectRecordOutput) {
  std::istringstream in(
      "r-1513096835.217482-2321038574.ppm\nd-1513096835.219278-2320228015.pgm\n\n"
      "a-1513096835.222145-2320228015.dump\r\nd-1513096835.246917-2322230170-extra.pgm\n");
  const auto e = rec::parse_index(in);
  ASSERT_EQ(e.size(), 4U);
  EXPECT_EQ(e[1].type, 'd');
  EXPECT_DOUBLE_EQ(e[1].wall_time_s, 1513096835.219278);
  EXPECT_EQ(e[1].timestamp, 2320228015U);
  EXPECT_EQ(e[1].file, "d-1513096835.219278-2320228015.pgm");
  EXPECT_EQ(e[2].file, "a-1513096835.222145-2320228015.dump");  // CR stripped
  EXPECT_EQ(e[2].line, 4);
  EXPECT_EQ(e[3].timestamp, 2322230170U);
}

TEST(Recording, IndexParserRejectsMalformedLinesWithFileAndLine) {
  EXPECT_EQ(
      index_error("d-1.0-2.pgm\nx-1.0-2.pgm\n"),
      "rec/INDEX.txt:2: 'x-1.0-2.pgm': entries start with d- (depth), r- (colour) or a- (accelerometer)");
  EXPECT_EQ(index_error("d1.0-2.pgm"), "rec/INDEX.txt:1: 'd1.0-2.pgm': expected '-' after the type letter");
  EXPECT_EQ(index_error("d-../x-1-2.pgm"),
            "rec/INDEX.txt:1: 'd-../x-1-2.pgm': file names must not contain '/'");
  EXPECT_EQ(index_error("d-abc-2.pgm"),
            "rec/INDEX.txt:1: 'd-abc-2.pgm': expected <type>-<wall time, seconds>-<device timestamp>");
  EXPECT_EQ(index_error("d--1.0-2.pgm"),
            "rec/INDEX.txt:1: 'd--1.0-2.pgm': expected <type>-<wall time, seconds>-<device timestamp>");
  EXPECT_EQ(index_error("d-1.5.pgm"), "rec/INDEX.txt:1: 'd-1.5.pgm': expected '-' after the wall time");
  EXPECT_EQ(index_error("d-1.5-4294967296.pgm"),
            "rec/INDEX.txt:1: 'd-1.5-4294967296.pgm': device timestamp must be an unsigned 32-bit integer");
  EXPECT_EQ(index_error("d-1.5-x.pgm"),
            "rec/INDEX.txt:1: 'd-1.5-x.pgm': device timestamp must be an unsigned 32-bit integer");
  EXPECT_EQ(
      index_error("d-1.5-12"),
      "rec/INDEX.txt:1: 'd-1.5-12': expected '.' or '-' and the file extension after the device timestamp");
  EXPECT_EQ(index_error("d-2.0-1.pgm\nd-1.0-2.pgm"),
            "rec/INDEX.txt:2: 'd-1.0-2.pgm': wall times must not decrease");
  TempDir dir;
  try {
    (void)rec::parse_index_file(dir.path());
    FAIL();
  } catch (const proxguard::InputError& e) {
    EXPECT_NE(std::string(e.what()).find("INDEX.txt: cannot open"), std::string::npos);
  }
}

TEST(Recording, PgmReaderRejectsBadFiles) {
  TempDir dir;
  std::vector<std::uint16_t> out;
  std::ofstream(dir.path() / "a.pgm", std::ios::binary) << "P2 2 2 65535\n";
  try {
    rec::read_depth_pgm(dir.path() / "a.pgm", out);
    FAIL();
  } catch (const proxguard::InputError& e) {
    EXPECT_EQ(std::string(e.what()), (dir.path() / "a.pgm").string() +
                                         ": not a binary PGM (expected `P5 <width> <height> <maxval>`)");
  }
  std::ofstream(dir.path() / "b.pgm", std::ios::binary) << "P5 2 2 255\n1234";
  try {
    rec::read_depth_pgm(dir.path() / "b.pgm", out);
    FAIL();
  } catch (const proxguard::InputError& e) {
    EXPECT_EQ(std::string(e.what()), (dir.path() / "b.pgm").string() +
                                         ": PGM maxval 255: need 16-bit samples (256..65535), as "
                                         "fakenect-record writes (P5 640 480 65535)");
  }
  std::ofstream(dir.path() / "c.pgm", std::ios::binary) << "P5 2 2 65535\n123";
  try {
    rec::read_depth_pgm(dir.path() / "c.pgm", out);
    FAIL();
  } catch (const proxguard::InputError& e) {
    EXPECT_EQ(std::string(e.what()),
              (dir.path() / "c.pgm").string() +
                  ": PGM 2x2 needs 8 bytes of 16-bit samples after the header, file has 3 (truncated)");
  }
  EXPECT_THROW(rec::read_depth_pgm(dir.path() / "none.pgm", out), proxguard::InputError);
}

TEST(Recording, CsvRowsHaveTheHeaderColumns) {
  TempDir dir;
  const auto file = dir.path() / "frames.csv";
  {
    rec::FrameCsvWriter w(file, 2);
    const double meas[] = {0.1, -0.25}, cmd[] = {0.125, -0.5};
    w.write({7, 100.25, 99, proxguard::ctl::Mode::kCap, meas, cmd, 4100.5, 2000, 300, 812});
    w.write({8, 100.5, 100, proxguard::ctl::Mode::kHold, meas, cmd, 1, 2, 3, 90, 0.125, 0.5, 1.5, 0.0});
    const double three[] = {1, 2, 3};
    EXPECT_THROW(w.write({8, 100.5, 100, proxguard::ctl::Mode::kCap, three, cmd, 1, 1, 1, 0}),
                 proxguard::InputError);
  }
  EXPECT_EQ(
      slurp(file),
      "frame,wall_time_s,device_timestamp,mode,q_meas_0,q_meas_1,q_cmd_0,q_cmd_1,latency_us,perception_us,"
      "control_us,obstacle_points,min_distance_m,tilt_rad,closing_speed_m_s,ssm_scale\n"
      "7,100.250000,99,cap,0.1,-0.25,0.125,-0.5,4100.5,2000,300,812,inf,0,0,1\n"
      "8,100.500000,100,hold,0.1,-0.25,0.125,-0.5,1,2,3,90,0.125,0.5,1.5,0\n");
  EXPECT_THROW(rec::FrameCsvWriter(file, 2), proxguard::InputError);
  EXPECT_THROW(rec::FrameCsvWriter(dir.path() / "x.csv", 0), proxguard::InputError);
}

TEST(Recording, ParsesTheRealOpenissDump) {
  PROXGUARD_REQUIRE_DATA(dir, "kinect/openiss-table/INDEX.txt");
  const auto entries = rec::parse_index_file(dir.parent_path());
  int depth = 0;
  for (const auto& e : entries) depth += e.type == 'd' ? 1 : 0;
  ASSERT_GT(depth, 0);
  const auto first =
      std::find_if(entries.begin(), entries.end(), [](const auto& e) { return e.type == 'd'; });
  std::vector<std::uint16_t> samples;
  EXPECT_EQ(rec::read_depth_pgm(dir.parent_path() / first->file, samples), std::make_pair(640, 480));
  EXPECT_EQ(samples[0], 966);                          // bytes c6 03 after the header
  for (std::uint16_t s : samples) ASSERT_LE(s, 2047);  // 11-bit disparity
}

TEST(Recording, ReplaysThroughDebiansFakenect) {
  const std::filesystem::path fakenect = "/usr/lib/x86_64-linux-gnu/fakenect/libfreenect.so.0.5";
  if (!std::filesystem::exists(fakenect))
    GTEST_SKIP() << fakenect << " not installed (package libfreenect0.5)";
  TempDir dir;
  const auto out = dir.path() / "rec";
  constexpr int kFrames = 5;
  std::vector<std::uint64_t> hashes;
  {
    rec::FakenectWriter w(out);
    for (int k = 0; k < kFrames; ++k) {
      const auto f = pattern(k);
      hashes.push_back(fnv1a(f));
      // 2 ms apart: fakenect sleeps the recorded gaps.
      w.write_depth(f, 640, 480, 1700000000.0 + 0.002 * k, 1000U + 2000000U * static_cast<std::uint32_t>(k));
    }
  }
  const std::string cmd = "LD_LIBRARY_PATH=" + fakenect.parent_path().string() +
                          " FAKENECT_PATH=" + out.string() + " " + PROXGUARD_FAKENECT_PROBE + " 100";
  FILE* p = ::popen(cmd.c_str(), "r");
  ASSERT_NE(p, nullptr);
  std::vector<std::string> frames;
  std::string end;
  char line[256];
  while (std::fgets(line, sizeof(line), p) != nullptr) {
    const std::string s(line);
    if (s.rfind("frame ", 0) == 0) frames.push_back(s.substr(0, s.size() - 1));
    if (s.rfind("end ", 0) == 0) end = s;
  }
  EXPECT_EQ(::pclose(p), 0);
  ASSERT_EQ(frames.size(), static_cast<std::size_t>(kFrames));
  for (int k = 0; k < kFrames; ++k) {
    const auto f = pattern(k);
    char want[128];
    std::snprintf(want, sizeof(want), "frame %u %016llx %u %u", 1000U + 2000000U * static_cast<unsigned>(k),
                  static_cast<unsigned long long>(hashes[static_cast<std::size_t>(k)]), f.front(), f.back());
    EXPECT_EQ(frames[static_cast<std::size_t>(k)], want);
  }
  EXPECT_EQ(end, "end 5\n");  // fakenect 0.5.3 returns -1 after the last INDEX line
}
