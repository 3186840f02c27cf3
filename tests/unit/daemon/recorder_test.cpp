// Recorder: frames handed over by the pipeline end up as a fakenect folder + frames.csv; with
// no free slot a frame is dropped and counted, never waited for; write errors are reported.
#include "ops/recorder.hpp"

#include <gtest/gtest.h>

#include <fstream>
#include <sstream>

#include "proxguard/core/error.hpp"
#include "support/test_support.hpp"

using proxguard::daemon::RecordedFrame;
using proxguard::daemon::Recorder;
using proxguard::daemon::RecorderOptions;
namespace rec = proxguard::recording;

namespace {

RecordedFrame meta(std::uint64_t k) {
  RecordedFrame m;
  m.frame = k;
  m.wall_time_s = 1000.0 + 0.033 * static_cast<double>(k);
  m.device_timestamp = static_cast<std::uint32_t>(k * 1000);
  m.mode = k % 2 == 0 ? proxguard::ctl::Mode::kNormal : proxguard::ctl::Mode::kCap;
  m.measured_rad[0] = 0.5 * static_cast<double>(k);
  m.measured_rad[1] = -1.0;
  m.commanded_rad[0] = 0.25;
  m.commanded_rad[1] = static_cast<double>(k);
  m.latency_us = 100.0 * static_cast<double>(k);
  return m;
}

std::vector<std::string> lines(const std::filesystem::path& p) {
  std::ifstream in(p);
  std::vector<std::string> out;
  for (std::string l; std::getline(in, l);) out.push_back(l);
  return out;
}

}  // namespace

TEST(Recorder, WritesEverySubmittedFrame) {
  proxguard::test::TempDir dir;
  const auto out = dir.path() / "rec";
  RecorderOptions o{4, 3, 2, 4};
  Recorder r(out, o);
  r.start();
  std::vector<std::uint16_t> depth(12);
  for (std::uint64_t k = 0; k < 3; ++k) {
    for (std::size_t i = 0; i < depth.size(); ++i) depth[i] = static_cast<std::uint16_t>(k * 100 + i);
    ASSERT_TRUE(r.submit(depth, meta(k)));
  }
  const auto stats = r.stop();
  EXPECT_EQ(stats.written, 3U);
  EXPECT_EQ(stats.dropped, 0U);
  EXPECT_EQ(stats.error, "");
  const auto index = rec::parse_index_file(out);
  ASSERT_EQ(index.size(), 3U);
  EXPECT_EQ(index[2].timestamp, 2000U);
  std::vector<std::uint16_t> back;
  EXPECT_EQ(rec::read_depth_pgm(out / index[2].file, back), std::make_pair(4, 3));
  EXPECT_EQ(back[5], 205);
  const auto csv = lines(out / "frames.csv");
  ASSERT_EQ(csv.size(), 4U);
  EXPECT_EQ(csv[2], "1,1000.033000,1000,cap,0.5,-1,0.25,1,100,0,0,0,inf,0,0,1");
  EXPECT_FALSE(r.submit(depth, meta(9)));  // stopped
}

TEST(Recorder, DropsAndCountsWhenNoSlotIsFree) {
  proxguard::test::TempDir dir;
  Recorder r(dir.path() / "rec", RecorderOptions{2, 2, 1, 2});
  std::vector<std::uint16_t> depth(4, 7);
  // Writer not started yet: the two slots fill up, the rest is dropped at once.
  int accepted = 0;
  for (std::uint64_t k = 0; k < 5; ++k) accepted += r.submit(depth, meta(k)) ? 1 : 0;
  EXPECT_EQ(accepted, 2);
  EXPECT_EQ(r.dropped(), 3U);
  EXPECT_FALSE(r.submit(std::vector<std::uint16_t>(3), meta(5)));  // wrong size counts as a drop
  r.start();
  const auto stats = r.stop();
  EXPECT_EQ(stats.written, 2U);
  EXPECT_EQ(stats.dropped, 4U);
  EXPECT_EQ(rec::parse_index_file(dir.path() / "rec").size(), 2U);
}

TEST(Recorder, RefusesAnExistingRecordingAndBadOptions) {
  proxguard::test::TempDir dir;
  { Recorder r(dir.path() / "rec", RecorderOptions{2, 2, 1, 2}); }
  EXPECT_THROW(Recorder(dir.path() / "rec", RecorderOptions{2, 2, 1, 2}), proxguard::InputError);
  EXPECT_THROW(Recorder(dir.path() / "b", RecorderOptions{2, 2, 1, 0}), proxguard::InputError);
  EXPECT_THROW(Recorder(dir.path() / "c", RecorderOptions{2, 2, 0, 2}), proxguard::InputError);
}

TEST(Recorder, ReportsTheFirstWriteError) {
  proxguard::test::TempDir dir;
  const auto out = dir.path() / "rec";
  Recorder r(out, RecorderOptions{2, 2, 1, 4});
  std::vector<std::uint16_t> depth(4, 1);
  ASSERT_TRUE(r.submit(depth, meta(0)));
  // A directory where the second frame's PGM should go makes its write fail.
  std::filesystem::create_directories(out /
                                      rec::depth_file_name(meta(1).wall_time_s, meta(1).device_timestamp));
  ASSERT_TRUE(r.submit(depth, meta(1)));
  ASSERT_TRUE(r.submit(depth, meta(2)));
  r.start();
  const auto stats = r.stop();
  EXPECT_EQ(stats.written, 1U);
  EXPECT_EQ(stats.dropped, 2U);
  EXPECT_NE(stats.error.find("write failed"), std::string::npos) << stats.error;
}
