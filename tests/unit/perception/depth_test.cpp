// Depth decoding and depth files: the tan fit, gating, nearest-wins decimation, the fakenect
// PGM and 16-bit PNG readers (including malformed files) and the real recordings.
#include "proxguard/perception/depth.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <random>

#include "proxguard/core/error.hpp"
#include "proxguard/perception/depth_io.hpp"
#include "support/test_support.hpp"

namespace proxguard {
namespace {

TEST(KinectRaw, TanFitHandComputed) {
  // 0.1236 * tan(800 / 2842.5 + 1.1863) = 0.1236 * tan(1.467742...) = 1.1950... m
  const double arg = 800.0 / 2842.5 + 1.1863;
  EXPECT_NEAR(kinect_raw_to_m(800), 0.1236 * std::sin(arg) / std::cos(arg), 1e-12);
  EXPECT_NEAR(kinect_raw_to_m(800), 1.1950, 5e-4);
  EXPECT_TRUE(std::isinf(kinect_raw_to_m(kKinectNoReading)));
  // Monotonic over the useful range; past raw ~1093 the fit goes negative (no depth).
  for (int raw = 1; raw < 1090; ++raw)
    EXPECT_GT(kinect_raw_to_m(static_cast<std::uint16_t>(raw)),
              kinect_raw_to_m(static_cast<std::uint16_t>(raw - 1)));
  EXPECT_LT(kinect_raw_to_m(1100), 0.0);
}

TEST(KinectRaw, LutGatesRange) {
  const KinectDepthLut lut(DepthGate{0.5F, 4.0F});
  int valid = 0;
  for (int raw = 0; raw < KinectDepthLut::kSize; ++raw) {
    const float d = lut(static_cast<std::uint16_t>(raw));
    const double ref = kinect_raw_to_m(static_cast<std::uint16_t>(raw));
    if (ref >= 0.5 && ref <= 4.0) {
      EXPECT_NEAR(d, ref, 1e-6 * ref) << raw;
      ++valid;
    } else {
      EXPECT_EQ(d, kInvalidDepth) << raw;
    }
  }
  EXPECT_GT(valid, 500);
  EXPECT_EQ(lut(2047), kInvalidDepth);
  EXPECT_EQ(lut(60000), kInvalidDepth);  // out-of-range samples read the 2047 entry
}

TEST(Decode, MillimetreAndTumScaleAndGate) {
  const std::uint16_t mm[4] = {0, 499, 1500, 4001};
  float out[4];
  const KinectDepthLut lut;
  decode_depth(mm, 4, 1, DepthFormat::kMillimetre, lut, DepthGate{0.5F, 4.0F}, false, out);
  EXPECT_EQ(out[0], kInvalidDepth);
  EXPECT_EQ(out[1], kInvalidDepth);
  EXPECT_FLOAT_EQ(out[2], 1.5F);
  EXPECT_EQ(out[3], kInvalidDepth);
  const std::uint16_t tum[2] = {0, 10000};
  decode_depth(tum, 2, 1, DepthFormat::kTum, lut, DepthGate{0.5F, 4.0F}, false, out);
  EXPECT_EQ(out[0], kInvalidDepth);
  EXPECT_FLOAT_EQ(out[1], 2.0F);
}

TEST(Decode, DecimationNearestValidWins) {
  // 4x2 mm frame -> 2x1: block 0 = {3000, 800, 0 (missing), 2000} -> 0.8;
  // block 1 = {0, 100 (too near: invalid), 5000 (too far), 0} -> invalid.
  const std::uint16_t mm[8] = {3000, 800, 0, 100, 0, 2000, 5000, 0};
  float out[2];
  decode_depth(mm, 4, 2, DepthFormat::kMillimetre, KinectDepthLut{}, DepthGate{0.5F, 4.0F}, true, out);
  EXPECT_FLOAT_EQ(out[0], 0.8F);
  EXPECT_EQ(out[1], kInvalidDepth);
  // Kinect raw: a near obstacle in one pixel of the block is never hidden.
  const std::uint16_t raw[4] = {2047, 900, 600, 2047};
  const KinectDepthLut lut;
  decode_depth(raw, 2, 2, DepthFormat::kKinect11, lut, DepthGate{0.5F, 4.0F}, true, out);
  EXPECT_FLOAT_EQ(out[0], lut(600));
}

TEST(Decode, MetresInput) {
  const float m[4] = {std::nanf(""), 0.0F, 1.25F, 3.0F};
  float out[1];
  decode_depth_m(m, 2, 2, DepthGate{0.5F, 4.0F}, true, out);
  EXPECT_FLOAT_EQ(out[0], 1.25F);
}

std::string slurp(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::string all(static_cast<std::size_t>(std::filesystem::file_size(p)), '\0');
  in.read(all.data(), static_cast<std::streamsize>(all.size()));
  return all;
}

class DepthFiles : public ::testing::Test {
 protected:
  test::TempDir tmp;
  std::filesystem::path write_bytes(const std::string& name, const std::string& bytes) {
    const auto p = tmp.path() / name;
    std::ofstream(p, std::ios::binary) << bytes;
    return p;
  }
};

TEST_F(DepthFiles, PgmRoundTripLittleEndian) {
  std::vector<std::uint16_t> s(6);
  for (std::size_t i = 0; i < s.size(); ++i) s[i] = static_cast<std::uint16_t>(0x0102 * (i + 1));
  const auto p = tmp.path() / "d.pgm";
  write_raw_pgm(p, 3, 2, s);
  const DepthImage img = read_depth_file(p);
  EXPECT_EQ(img.width, 3);
  EXPECT_EQ(img.height, 2);
  EXPECT_EQ(img.format, DepthFormat::kKinect11);
  EXPECT_EQ(img.samples, s);
  // Byte order: first sample 0x0102 is stored 02 01.
  const std::string all = slurp(p);
  const auto hdr = std::string("P5 3 2 65535\n");
  ASSERT_EQ(all.substr(0, hdr.size()), hdr);
  EXPECT_EQ(static_cast<unsigned char>(all[hdr.size()]), 0x02);
  EXPECT_EQ(read_depth_file(p, DepthFileFormat::kMillimetre).format, DepthFormat::kMillimetre);
}

TEST_F(DepthFiles, MalformedFilesNameFileAndRule) {
  const auto expect_error = [](const std::filesystem::path& p, const std::string& needle) {
    try {
      (void)read_depth_file(p);
      ADD_FAILURE() << p << " was accepted";
    } catch (const InputError& e) {
      const std::string msg = e.what();
      EXPECT_NE(msg.find(p.string()), std::string::npos) << msg;
      EXPECT_NE(msg.find(needle), std::string::npos) << msg;
    }
  };
  expect_error(write_bytes("trunc.pgm", "P5 4 2 65535\n" + std::string(15, '\0')), "truncated");
  expect_error(write_bytes("long.pgm", "P5 4 2 65535\n" + std::string(17, '\0')), "trailing");
  expect_error(write_bytes("eight.pgm", "P5 4 2 255\n" + std::string(8, '\0')), "maxval");
  expect_error(write_bytes("bad.pgm", "P5 x 2 65535\n"), "width");
  expect_error(write_bytes("text.txt", "hello world"), "unknown depth file");
  expect_error(tmp.path() / "missing.pgm", "cannot open");
  // A truncated PNG.
  std::vector<std::uint16_t> s(64 * 8, 1000);
  const auto png = tmp.path() / "ok.png";
  write_png_gray16(png, 64, 8, s);
  const std::string all = slurp(png);
  expect_error(write_bytes("trunc.png", all.substr(0, all.size() / 2)), "trunc.png");
  EXPECT_THROW((void)parse_depth_file_format("jpeg"), InputError);
}

TEST_F(DepthFiles, PngRoundTrip) {
  std::vector<std::uint16_t> s(5 * 3);
  std::mt19937 rng(7);
  for (auto& v : s) v = static_cast<std::uint16_t>(rng());
  const auto p = tmp.path() / "d.png";
  write_png_gray16(p, 5, 3, s);
  DepthImage img = read_depth_file(p);
  EXPECT_EQ(img.format, DepthFormat::kMillimetre);
  EXPECT_EQ(img.samples, s);
  img = read_depth_file(p, DepthFileFormat::kTum);
  EXPECT_EQ(img.format, DepthFormat::kTum);
}

TEST(RealData, NyuRawFrameDecodesPlausibly) {
  PROXGUARD_REQUIRE_DATA(file, "frames/nyu/NYU_depth.pgm");
  const DepthImage img = read_depth_file(file);
  ASSERT_EQ(img.width, 640);
  ASSERT_EQ(img.height, 480);
  const KinectDepthLut lut(DepthGate{0.3F, 10.0F});
  std::vector<float> m(img.samples.size());
  decode_depth(img.samples.data(), 640, 480, DepthFormat::kKinect11, lut, DepthGate{0.3F, 10.0F}, false,
               m.data());
  std::vector<float> valid;
  std::size_t open3d_agree = 0;
  for (std::size_t i = 0; i < m.size(); ++i) {
    if (m[i] < kInvalidDepth) {
      valid.push_back(m[i]);
      // Open3D converts NYU raw with 351.3 / (1092.5 - raw); the tan fit agrees within ~3% indoors.
      const double o3d = 351.3 / (1092.5 - img.samples[i]);
      if (std::abs(static_cast<double>(m[i]) - o3d) < 0.03 * o3d + 0.01) ++open3d_agree;
    }
  }
  ASSERT_GT(valid.size(), m.size() / 2);
  std::sort(valid.begin(), valid.end());
  const float median = valid[valid.size() / 2];
  EXPECT_GT(median, 1.0F);  // an indoor room
  EXPECT_LT(median, 5.0F);
  EXPECT_GT(valid.front(), 0.3F);
  EXPECT_GT(open3d_agree, valid.size() * 9 / 10);
}

TEST(RealData, OpenissTablePeopleAtHalfToNineTenthsMetre) {
  const auto dir = test::data_file("kinect/openiss-table");
  if (dir.empty()) GTEST_SKIP() << "real data kinect/openiss-table not found under " << test::data_dir();
  int frames = 0;
  for (const auto& e : std::filesystem::directory_iterator(dir)) {
    const auto name = e.path().filename().string();
    if (name.rfind("d-", 0) != 0 || e.path().extension() != ".pgm") continue;
    const DepthImage img = read_depth_file(e.path());
    ASSERT_EQ(img.width, 640) << name;
    ASSERT_EQ(img.height, 480) << name;
    const KinectDepthLut lut(DepthGate{0.4F, 10.0F});
    std::vector<float> m(img.samples.size());
    decode_depth(img.samples.data(), 640, 480, DepthFormat::kKinect11, lut, DepthGate{0.4F, 10.0F}, false,
                 m.data());
    std::size_t valid = 0, people = 0;
    for (const float d : m) {
      if (d < kInvalidDepth) {
        ++valid;
        if (d >= 0.5F && d <= 0.9F) ++people;
      }
    }
    EXPECT_GT(valid, m.size() / 3) << name;
    // A sizeable part of the scene (people at the table) lies 0.5 to 0.9 m from the sensor.
    EXPECT_GT(people, valid / 10) << name;
    ++frames;
  }
  EXPECT_EQ(frames, 12);
}

TEST(RealData, TumPngDecodesInPublishedRange) {
  PROXGUARD_REQUIRE_DATA(file, "frames/tum-office/TUM_depth.png");
  const DepthImage img = read_depth_file(file, DepthFileFormat::kTum);
  ASSERT_EQ(img.width, 640);
  ASSERT_EQ(img.height, 480);
  std::vector<float> m(img.samples.size());
  decode_depth(img.samples.data(), 640, 480, DepthFormat::kTum, KinectDepthLut{}, DepthGate{0.1F, 20.0F},
               false, m.data());
  float lo = 1e9F, hi = 0.0F;
  for (const float d : m) {
    if (d < kInvalidDepth) {
      lo = std::min(lo, d);
      hi = std::max(hi, d);
    }
  }
  EXPECT_NEAR(lo, 1.46F, 0.01F);  // README: 1.46 to 9.33 m
  EXPECT_NEAR(hi, 9.33F, 0.01F);
}

}  // namespace
}  // namespace proxguard
