// Depth file readers (fakenect raw PGM, 16-bit PNG) and the PNG/PLY writers of the tools.
#include "proxguard/perception/depth_io.hpp"

#include <png.h>

#include <array>
#include <cctype>
#include <csetjmp>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <iterator>
#include <memory>
#include <string>

#include "proxguard/core/error.hpp"

namespace proxguard {

namespace {

std::string q(const std::filesystem::path& p) { return p.string(); }

std::vector<unsigned char> read_all(const std::filesystem::path& file) {
  std::ifstream in(file, std::ios::binary);
  if (!in) throw InputError(q(file) + ": cannot open for reading");
  std::vector<unsigned char> bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  if (in.bad()) throw InputError(q(file) + ": read error");
  return bytes;
}

DepthFormat sample_format(DepthFileFormat f, DepthFormat automatic) {
  switch (f) {
    case DepthFileFormat::kKinect11:
      return DepthFormat::kKinect11;
    case DepthFileFormat::kMillimetre:
      return DepthFormat::kMillimetre;
    case DepthFileFormat::kTum:
      return DepthFormat::kTum;
    case DepthFileFormat::kAuto:
      break;
  }
  return automatic;
}

bool is_binary_pgm(const std::vector<unsigned char>& bytes) {
  return bytes.size() >= 3 && bytes[0] == 'P' && bytes[1] == '5' && std::isspace(bytes[2]) != 0;
}

DepthImage read_pgm(const std::filesystem::path& file, const std::vector<unsigned char>& bytes,
                    DepthFileFormat f) {
  std::size_t pos = 2;  // after "P5"
  auto field = [&](const char* name) -> long {
    // whitespace and '#' comments between header fields
    for (;;) {
      while (pos < bytes.size() && std::isspace(bytes[pos]) != 0) ++pos;
      if (pos < bytes.size() && bytes[pos] == '#') {
        while (pos < bytes.size() && bytes[pos] != '\n') ++pos;
        continue;
      }
      break;
    }
    long v = 0;
    std::size_t digits = 0;
    while (pos < bytes.size() && std::isdigit(bytes[pos]) != 0 && digits < 9) {
      v = v * 10 + (bytes[pos] - '0');
      ++pos;
      ++digits;
    }
    if (digits == 0 || (pos < bytes.size() && std::isspace(bytes[pos]) == 0)) {
      throw InputError(q(file) + ": PGM header: " + name +
                       " is not a decimal number (expected `P5 <width> <height> <maxval>`)");
    }
    return v;
  };
  const long w = field("width");
  const long h = field("height");
  const long maxval = field("maxval");
  if (w <= 0 || h <= 0 || w > 16384 || h > 16384) {
    throw InputError(q(file) + ": PGM size " + std::to_string(w) + "x" + std::to_string(h) +
                     ": must be 1..16384");
  }
  if (maxval < 256 || maxval > 65535) {
    throw InputError(q(file) + ": PGM maxval " + std::to_string(maxval) +
                     ": need 16-bit samples (256..65535), as fakenect-record writes (P5 640 480 65535)");
  }
  ++pos;  // the single whitespace after maxval
  const std::size_t n = static_cast<std::size_t>(w) * static_cast<std::size_t>(h);
  const std::size_t have = bytes.size() - pos;
  if (have != 2 * n) {
    throw InputError(q(file) + ": PGM " + std::to_string(w) + "x" + std::to_string(h) + " needs " +
                     std::to_string(2 * n) + " bytes of 16-bit samples after the header, file has " +
                     std::to_string(have) + (have < 2 * n ? " (truncated)" : " (trailing bytes)"));
  }
  DepthImage img;
  img.width = static_cast<int>(w);
  img.height = static_cast<int>(h);
  img.format = sample_format(f, DepthFormat::kKinect11);
  img.samples.resize(n);
  for (std::size_t i = 0; i < n; ++i) {
    // fakenect writes the recording machine's order: little-endian (not the PGM standard's big-endian).
    img.samples[i] = static_cast<std::uint16_t>(bytes[pos + 2 * i] | (bytes[pos + 2 * i + 1] << 8));
  }
  return img;
}

struct PngMemReader {
  const std::vector<unsigned char>* bytes;
  std::size_t pos;
};

void png_mem_read(png_structp png, png_bytep out, png_size_t len) {
  auto* r = static_cast<PngMemReader*>(png_get_io_ptr(png));
  if (r->pos + len > r->bytes->size()) png_error(png, "truncated PNG data");
  std::memcpy(out, r->bytes->data() + r->pos, len);
  r->pos += len;
}

struct PngError {
  std::array<char, 256> message{};
};

void png_error_fn(png_structp png, png_const_charp msg) {
  auto* e = static_cast<PngError*>(png_get_error_ptr(png));
  std::snprintf(e->message.data(), e->message.size(), "%s", msg);
  png_longjmp(png, 1);
}

void png_warn_fn(png_structp /*png*/, png_const_charp /*msg*/) {}

DepthImage read_png(const std::filesystem::path& file, const std::vector<unsigned char>& bytes,
                    DepthFileFormat f) {
  PngError err;
  png_structp png = png_create_read_struct(PNG_LIBPNG_VER_STRING, &err, png_error_fn, png_warn_fn);
  if (png == nullptr) throw InputError(q(file) + ": libpng initialisation failed");
  png_infop info = png_create_info_struct(png);
  PngMemReader reader{&bytes, 0};
  DepthImage img;
  img.format = sample_format(f, DepthFormat::kMillimetre);
  std::vector<png_bytep> rows;
  // Everything with a destructor lives outside this setjmp scope.
  std::string failure;
  if (setjmp(png_jmpbuf(png)) != 0) {
    failure = err.message.data();
  } else {
    png_set_read_fn(png, &reader, png_mem_read);
    png_read_info(png, info);
    const png_uint_32 w = png_get_image_width(png, info);
    const png_uint_32 h = png_get_image_height(png, info);
    const int depth = png_get_bit_depth(png, info);
    const int type = png_get_color_type(png, info);
    if (depth != 16 || type != PNG_COLOR_TYPE_GRAY) {
      failure = "PNG is " + std::to_string(depth) + "-bit colour type " + std::to_string(type) +
                ": a depth PNG must be 16-bit greyscale";
    } else if (w == 0 || h == 0 || w > 16384 || h > 16384) {
      failure = "PNG size out of range 1..16384";
    } else {
      png_set_swap(png);  // host (little-endian) order
      img.width = static_cast<int>(w);
      img.height = static_cast<int>(h);
      img.samples.resize(static_cast<std::size_t>(w) * h);
      rows.resize(h);
      for (png_uint_32 r = 0; r < h; ++r) {
        rows[r] = reinterpret_cast<png_bytep>(img.samples.data() + static_cast<std::size_t>(r) * w);
      }
      png_read_image(png, rows.data());
      png_read_end(png, nullptr);
    }
  }
  png_destroy_read_struct(&png, &info, nullptr);
  if (!failure.empty()) throw InputError(q(file) + ": " + failure);
  return img;
}

struct FileCloser {
  void operator()(std::FILE* f) const { std::fclose(f); }
};

template <int BitDepth, int ColourType, class T>
void write_png(const std::filesystem::path& file, int width, int height, const T* data, int channels) {
  std::unique_ptr<std::FILE, FileCloser> fp(std::fopen(file.c_str(), "wb"));
  if (!fp) throw InputError(q(file) + ": cannot open for writing");
  PngError err;
  png_structp png = png_create_write_struct(PNG_LIBPNG_VER_STRING, &err, png_error_fn, png_warn_fn);
  if (png == nullptr) throw InputError(q(file) + ": libpng initialisation failed");
  png_infop info = png_create_info_struct(png);
  std::vector<png_bytep> rows(static_cast<std::size_t>(height));
  for (int r = 0; r < height; ++r) {
    rows[static_cast<std::size_t>(r)] = reinterpret_cast<png_bytep>(
        const_cast<T*>(data + static_cast<std::size_t>(r) * static_cast<std::size_t>(width) *
                                  static_cast<std::size_t>(channels)));
  }
  volatile bool failed = false;
  if (setjmp(png_jmpbuf(png)) != 0) {
    failed = true;
  } else {
    png_init_io(png, fp.get());
    png_set_IHDR(png, info, static_cast<png_uint_32>(width), static_cast<png_uint_32>(height), BitDepth,
                 ColourType, PNG_INTERLACE_NONE, PNG_COMPRESSION_TYPE_DEFAULT, PNG_FILTER_TYPE_DEFAULT);
    png_write_info(png, info);
    if (BitDepth == 16) png_set_swap(png);
    png_write_image(png, rows.data());
    png_write_end(png, nullptr);
  }
  png_destroy_write_struct(&png, &info);
  if (failed) throw InputError(q(file) + ": PNG write failed: " + err.message.data());
  if (std::fflush(fp.get()) != 0) throw InputError(q(file) + ": write error");
}

void check_size(const std::filesystem::path& file, int width, int height, std::size_t have,
                std::size_t per_pixel) {
  if (width <= 0 || height <= 0 ||
      have != static_cast<std::size_t>(width) * static_cast<std::size_t>(height) * per_pixel) {
    throw InputError(
        q(file) + ": " + std::to_string(width) + "x" + std::to_string(height) + " image needs " +
        std::to_string(static_cast<std::size_t>(width) * static_cast<std::size_t>(height) * per_pixel) +
        " values, got " + std::to_string(have));
  }
}

}  // namespace

DepthFileFormat parse_depth_file_format(std::string_view text, std::string_view what) {
  if (text == "auto") return DepthFileFormat::kAuto;
  if (text == "kinect11") return DepthFileFormat::kKinect11;
  if (text == "mm") return DepthFileFormat::kMillimetre;
  if (text == "tum") return DepthFileFormat::kTum;
  throw InputError(std::string(what) + " " + std::string(text) +
                   ": unknown depth format (auto, kinect11, mm, tum)");
}

DepthImage read_depth_file(const std::filesystem::path& file, DepthFileFormat format) {
  const std::vector<unsigned char> bytes = read_all(file);
  static constexpr std::array<unsigned char, 8> kPngMagic{0x89, 'P', 'N', 'G', '\r', '\n', 0x1A, '\n'};
  if (bytes.size() >= 8 && std::memcmp(bytes.data(), kPngMagic.data(), 8) == 0)
    return read_png(file, bytes, format);
  if (is_binary_pgm(bytes)) return read_pgm(file, bytes, format);
  throw InputError(q(file) + ": unknown depth file: neither a binary PGM (P5) nor a PNG");
}

DepthImage read_raw_pgm(const std::filesystem::path& file) {
  const std::vector<unsigned char> bytes = read_all(file);
  if (!is_binary_pgm(bytes))
    throw InputError(q(file) + ": not a binary PGM (expected `P5 <width> <height> <maxval>`)");
  return read_pgm(file, bytes, DepthFileFormat::kKinect11);
}

void write_png_rgb8(const std::filesystem::path& file, int width, int height,
                    std::span<const std::uint8_t> rgb) {
  check_size(file, width, height, rgb.size(), 3);
  write_png<8, PNG_COLOR_TYPE_RGB>(file, width, height, rgb.data(), 3);
}

void write_png_gray16(const std::filesystem::path& file, int width, int height,
                      std::span<const std::uint16_t> samples) {
  check_size(file, width, height, samples.size(), 1);
  write_png<16, PNG_COLOR_TYPE_GRAY>(file, width, height, samples.data(), 1);
}

void write_raw_pgm(const std::filesystem::path& file, int width, int height,
                   std::span<const std::uint16_t> samples) {
  check_size(file, width, height, samples.size(), 1);
  std::ofstream out(file, std::ios::binary);
  if (!out) throw InputError(q(file) + ": cannot open for writing");
  out << "P5 " << width << ' ' << height << " 65535\n";
  std::vector<char> buf(2 * samples.size());
  for (std::size_t i = 0; i < samples.size(); ++i) {
    buf[2 * i] = static_cast<char>(samples[i] & 0xFF);
    buf[2 * i + 1] = static_cast<char>(samples[i] >> 8);
  }
  out.write(buf.data(), static_cast<std::streamsize>(buf.size()));
  if (!out) throw InputError(q(file) + ": write error");
}

void write_classification_ply(const std::filesystem::path& file, int width, int height,
                              std::span<const float> xyz, std::span<const Label> labels,
                              std::span<const std::uint8_t> cylinders) {
  check_size(file, width, height, xyz.size(), 3);
  check_size(file, width, height, labels.size(), 1);
  check_size(file, width, height, cylinders.size(), 1);
  std::ofstream out(file, std::ios::binary);
  if (!out) throw InputError(q(file) + ": cannot open for writing");
  const std::size_t n = labels.size();
  out << "ply\nformat binary_little_endian 1.0\ncomment proxguard classify: robot base frame, metres; label "
         "0 "
         "ignored 1 manipulator 2 obstacle 3 invalid; cylinder 255 = none\n"
      << "obj_info width " << width << " height " << height << "\n"
      << "element vertex " << n << "\nproperty float x\nproperty float y\nproperty float z\n"
      << "property uchar label\nproperty uchar cylinder\nend_header\n";
  std::vector<char> buf(n * 14);
  for (std::size_t i = 0; i < n; ++i) {
    char* p = buf.data() + 14 * i;
    std::memcpy(p, &xyz[3 * i], 12);  // x86-64: float is IEEE little-endian
    p[12] = static_cast<char>(labels[i]);
    p[13] = static_cast<char>(cylinders[i]);
  }
  out.write(buf.data(), static_cast<std::streamsize>(buf.size()));
  if (!out) throw InputError(q(file) + ": write error");
}

std::array<std::uint8_t, 3> label_colour(Label label, std::uint8_t cylinder) noexcept {
  static constexpr std::array<std::array<std::uint8_t, 3>, kMaxCylinders> kCyl{
      {{0, 200, 0}, {0, 80, 255}, {230, 200, 0}, {200, 0, 200}}};
  switch (label) {
    case Label::kObstacle:
      return {230, 0, 0};
    case Label::kManipulator:
      return cylinder < kMaxCylinders   ? kCyl[cylinder]
             : cylinder == kBodyCapsule ? std::array<std::uint8_t, 3>{0, 200, 200}  // self-filter
                                        : std::array<std::uint8_t, 3>{0, 200, 0};
    case Label::kIgnored:
      return {128, 128, 128};
    case Label::kInvalid:
      break;
  }
  return {0, 0, 0};
}

void colour_labels(std::span<const Label> labels, std::span<const std::uint8_t> cylinders,
                   std::span<std::uint8_t> rgb) {
  const std::size_t n = std::min(labels.size(), std::min(cylinders.size(), rgb.size() / 3));
  for (std::size_t i = 0; i < n; ++i) {
    const auto c = label_colour(labels[i], cylinders[i]);
    std::memcpy(&rgb[3 * i], c.data(), 3);
  }
}

}  // namespace proxguard
