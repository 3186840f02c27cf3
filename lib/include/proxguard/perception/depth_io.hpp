// Depth files (offline tools, replay, tests) and the classification outputs (PNG, PLY).
// Nothing here is real-time safe: every function allocates and may throw InputError, whose
// message names the file and the rule that failed.
#pragma once

#include <array>
#include <cstdint>
#include <filesystem>
#include <span>
#include <string_view>
#include <vector>

#include "proxguard/config/config.hpp"
#include "proxguard/perception/proximity.hpp"

namespace proxguard {

/// How to read a depth file: kAuto = by content (PGM -> Kinect 11-bit raw, PNG -> millimetres).
enum class DepthFileFormat { kAuto, kKinect11, kMillimetre, kTum };

/// "auto", "kinect11", "mm", "tum"; throws InputError naming `what` (e.g. "--format").
[[nodiscard]] DepthFileFormat parse_depth_file_format(std::string_view text,
                                                      std::string_view what = "--format");

/// A 16-bit depth image as stored in the file, with the interpretation of its samples.
struct DepthImage {
  int width = 0;
  int height = 0;
  DepthFormat format = DepthFormat::kKinect11;
  std::vector<std::uint16_t> samples;  ///< row-major, host order
};

/// Read a fakenect/NYU raw PGM (header `P5 <w> <h> <maxval>` with maxval > 255, one whitespace,
/// then exactly w*h LITTLE-endian 16-bit samples, as fakenect-record writes them; the header is
/// parsed, unlike fakenect) or a 16-bit greyscale PNG (libpng; millimetres, or 1/5000 m with
/// kTum). Throws InputError for unreadable, unknown, truncated or oversized files.
[[nodiscard]] DepthImage read_depth_file(const std::filesystem::path& file,
                                         DepthFileFormat format = DepthFileFormat::kAuto);

/// Read a fakenect raw PGM only (the PGM rules of read_depth_file; samples as kKinect11). The
/// one PGM parser: recording::read_depth_pgm calls it. Throws InputError "<file>: <rule>" for
/// an unreadable file, a file that is not a binary PGM (P5), a bad header, a size outside
/// 1..16384, a maxval outside 256..65535, or a sample count that does not match the header.
/// Not real-time safe (file I/O, allocates).
[[nodiscard]] DepthImage read_raw_pgm(const std::filesystem::path& file);

/// Write an 8-bit RGB PNG (rgb: 3 * width * height bytes, row-major). Throws InputError.
void write_png_rgb8(const std::filesystem::path& file, int width, int height,
                    std::span<const std::uint8_t> rgb);

/// Write a 16-bit greyscale PNG (host-order samples). Throws InputError. (Tests, recordings.)
void write_png_gray16(const std::filesystem::path& file, int width, int height,
                      std::span<const std::uint16_t> samples);

/// Write the fakenect raw PGM layout (little-endian samples). Throws InputError.
void write_raw_pgm(const std::filesystem::path& file, int width, int height,
                   std::span<const std::uint16_t> samples);

/// Write the classification PLY: binary_little_endian 1.0, one vertex per pixel in row-major
/// order, properties `float x, float y, float z` (robot base frame, metres, NaN where invalid),
/// `uchar label` (Label value: 0 ignored, 1 manipulator, 2 obstacle, 3 invalid), `uchar
/// cylinder` (deciding cylinder, 255 = none). xyz holds 3 floats per pixel. Throws InputError.
void write_classification_ply(const std::filesystem::path& file, int width, int height,
                              std::span<const float> xyz, std::span<const Label> labels,
                              std::span<const std::uint8_t> cylinders);

/// Figure 7's colour of one pixel: obstacle red (230, 0, 0), manipulator of cylinder 0 green
/// (0, 200, 0), cylinder 1 blue (0, 80, 255), cylinder 2 yellow (230, 200, 0), cylinder 3
/// magenta (200, 0, 200), the body capsules alone (kBodyCapsule) cyan (0, 200, 200), ignored
/// grey (128, 128, 128), invalid black. Real-time safe.
[[nodiscard]] std::array<std::uint8_t, 3> label_colour(Label label, std::uint8_t cylinder) noexcept;

/// Figure 7's colours (label_colour) of every pixel. rgb: 3 bytes per pixel.
void colour_labels(std::span<const Label> labels, std::span<const std::uint8_t> cylinders,
                   std::span<std::uint8_t> rgb);

}  // namespace proxguard
