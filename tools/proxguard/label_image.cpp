// The annotated label image (see label_image.hpp).
#include "label_image.hpp"

#include <algorithm>
#include <array>
#include <cctype>
#include <cmath>
#include <cstring>

#include "proxguard/model/robot.hpp"
#include "proxguard/perception/depth_io.hpp"
#include "proxguard/perception/proximity.hpp"

namespace proxguard::tool {

namespace {

struct Glyph {
  char c;
  std::array<const char*, 7> rows;  ///< 5 columns each, '#' = ink
};

// A 5 x 7 font, drawn here so that the picture can be checked by eye.
constexpr Glyph kFont[] = {
    {'a', {".....", ".....", ".###.", "....#", ".####", "#...#", ".####"}},
    {'b', {"#....", "#....", "#.##.", "##..#", "#...#", "#...#", "####."}},
    {'c', {".....", ".....", ".###.", "#....", "#....", "#...#", ".###."}},
    {'d', {"....#", "....#", ".##.#", "#..##", "#...#", "#...#", ".####"}},
    {'e', {".....", ".....", ".###.", "#...#", "#####", "#....", ".###."}},
    {'f', {"..##.", ".#..#", ".#...", "###..", ".#...", ".#...", ".#..."}},
    {'g', {".....", ".####", "#...#", "#...#", ".####", "....#", ".###."}},
    {'h', {"#....", "#....", "#.##.", "##..#", "#...#", "#...#", "#...#"}},
    {'i', {"..#..", ".....", ".##..", "..#..", "..#..", "..#..", ".###."}},
    {'j', {"...#.", ".....", "..##.", "...#.", "...#.", "#..#.", ".##.."}},
    {'k', {"#....", "#....", "#..#.", "#.#..", "##...", "#.#..", "#..#."}},
    {'l', {".##..", "..#..", "..#..", "..#..", "..#..", "..#..", ".###."}},
    {'m', {".....", ".....", "##.#.", "#.#.#", "#.#.#", "#...#", "#...#"}},
    {'n', {".....", ".....", "#.##.", "##..#", "#...#", "#...#", "#...#"}},
    {'o', {".....", ".....", ".###.", "#...#", "#...#", "#...#", ".###."}},
    {'p', {".....", ".....", "####.", "#...#", "####.", "#....", "#...."}},
    {'q', {".....", ".....", ".##.#", "#..##", ".####", "....#", "....#"}},
    {'r', {".....", ".....", "#.##.", "##..#", "#....", "#....", "#...."}},
    {'s', {".....", ".....", ".###.", "#....", ".###.", "....#", "####."}},
    {'t', {".#...", ".#...", "###..", ".#...", ".#...", ".#..#", "..##."}},
    {'u', {".....", ".....", "#...#", "#...#", "#...#", "#..##", ".##.#"}},
    {'v', {".....", ".....", "#...#", "#...#", "#...#", ".#.#.", "..#.."}},
    {'w', {".....", ".....", "#...#", "#...#", "#.#.#", "#.#.#", ".#.#."}},
    {'x', {".....", ".....", "#...#", ".#.#.", "..#..", ".#.#.", "#...#"}},
    {'y', {".....", ".....", "#...#", "#...#", ".####", "....#", ".###."}},
    {'z', {".....", ".....", "#####", "...#.", "..#..", ".#...", "#####"}},
    {'0', {".###.", "#...#", "#..##", "#.#.#", "##..#", "#...#", ".###."}},
    {'1', {"..#..", ".##..", "..#..", "..#..", "..#..", "..#..", ".###."}},
    {'2', {".###.", "#...#", "....#", "...#.", "..#..", ".#...", "#####"}},
    {'3', {"#####", "...#.", "..#..", "...#.", "....#", "#...#", ".###."}},
    {'4', {"...#.", "..##.", ".#.#.", "#..#.", "#####", "...#.", "...#."}},
    {'5', {"#####", "#....", "####.", "....#", "....#", "#...#", ".###."}},
    {'6', {"..##.", ".#...", "#....", "####.", "#...#", "#...#", ".###."}},
    {'7', {"#####", "....#", "...#.", "..#..", ".#...", ".#...", ".#..."}},
    {'8', {".###.", "#...#", "#...#", ".###.", "#...#", "#...#", ".###."}},
    {'9', {".###.", "#...#", "#...#", ".####", "....#", "...#.", ".##.."}},
    {' ', {".....", ".....", ".....", ".....", ".....", ".....", "....."}},
    {'.', {".....", ".....", ".....", ".....", ".....", ".##..", ".##.."}},
    {',', {".....", ".....", ".....", ".....", ".##..", "..#..", ".#..."}},
    {':', {".....", ".##..", ".##..", ".....", ".##..", ".##..", "....."}},
    {';', {".....", ".##..", ".##..", ".....", ".##..", "..#..", ".#..."}},
    {'(', {"...#.", "..#..", ".#...", ".#...", ".#...", "..#..", "...#."}},
    {')', {".#...", "..#..", "...#.", "...#.", "...#.", "..#..", ".#..."}},
    {'-', {".....", ".....", ".....", "#####", ".....", ".....", "....."}},
    {'_', {".....", ".....", ".....", ".....", ".....", ".....", "#####"}},
    {'/', {".....", "....#", "...#.", "..#..", ".#...", "#....", "....."}},
    {'=', {".....", ".....", "#####", ".....", "#####", ".....", "....."}},
    {'+', {".....", "..#..", "..#..", "#####", "..#..", "..#..", "....."}},
    {'%', {"##...", "##..#", "...#.", "..#..", ".#...", "#..##", "...##"}},
    {'<', {"...#.", "..#..", ".#...", "#....", ".#...", "..#..", "...#."}},
    {'>', {".#...", "..#..", "...#.", "....#", "...#.", "..#..", ".#..."}},
    {'?', {".###.", "#...#", "....#", "...#.", "..#..", ".....", "..#.."}},
};

const Glyph& glyph(char ch) {
  const char c = static_cast<char>(std::tolower(static_cast<unsigned char>(ch)));
  for (const auto& g : kFont) {
    if (g.c == c) return g;
  }
  return kFont[sizeof(kFont) / sizeof(kFont[0]) - 1];  // '?'
}

void put(RgbCanvas& c, int x, int y, const std::uint8_t colour[3]) {
  if (x < 0 || y < 0 || x >= c.width || y >= c.height) return;
  std::memcpy(&c.rgb[3 * (static_cast<std::size_t>(y) * static_cast<std::size_t>(c.width) +
                          static_cast<std::size_t>(x))],
              colour, 3);
}

void fill(RgbCanvas& c, int x0, int y0, int w, int h, const std::uint8_t colour[3]) {
  for (int y = y0; y < y0 + h; ++y) {
    for (int x = x0; x < x0 + w; ++x) put(c, x, y, colour);
  }
}

/// A 2-pixel line from (x0, y0) to (x1, y1), clipped to the image area [0, w) x [0, h).
void line(RgbCanvas& c, double x0, double y0, double x1, double y1, int w, int h,
          const std::uint8_t colour[3]) {
  const double len = std::max(std::abs(x1 - x0), std::abs(y1 - y0));
  const int steps = static_cast<int>(std::ceil(len)) + 1;
  if (steps > 100000) return;  // a point projected from just in front of the sensor
  for (int i = 0; i <= steps; ++i) {
    const double t = static_cast<double>(i) / steps;
    const int x = static_cast<int>(std::lround(x0 + t * (x1 - x0)));
    const int y = static_cast<int>(std::lround(y0 + t * (y1 - y0)));
    for (int dy = 0; dy < 2; ++dy) {
      for (int dx = 0; dx < 2; ++dx) {
        if (x + dx < w && y + dy < h) put(c, x + dx, y + dy, colour);
      }
    }
  }
}

/// A wireframe of radius r over 0..length along the cylinder axis (two rings, 8 generators).
void wireframe(RgbCanvas& c, const Camera& cam, const Iso3& sensor_from_cyl, double r, double length,
               int scale, int w, int h, const std::uint8_t colour[3]) {
  constexpr int kSegments = 32;
  const auto project = [&](const Vec3& p_cyl, double& u, double& v) {
    const Vec3 p = sensor_from_cyl * p_cyl;
    if (p.z() < 0.05) return false;
    u = (cam.fx() * p.x() / p.z() + cam.cx() + 0.5) * scale;
    v = (cam.fy() * p.y() / p.z() + cam.cy() + 0.5) * scale;
    return true;
  };
  const auto seg = [&](const Vec3& a, const Vec3& b) {
    double ua = 0, va = 0, ub = 0, vb = 0;
    if (project(a, ua, va) && project(b, ub, vb)) line(c, ua, va, ub, vb, w, h, colour);
  };
  constexpr double kTwoPi = 6.283185307179586;
  for (const double z : {0.0, length}) {
    for (int i = 0; i < kSegments; ++i) {
      const double a0 = kTwoPi * i / kSegments, a1 = kTwoPi * (i + 1) / kSegments;
      seg(Vec3(r * std::cos(a0), r * std::sin(a0), z), Vec3(r * std::cos(a1), r * std::sin(a1), z));
    }
  }
  for (int i = 0; i < 8; ++i) {
    const double a = kTwoPi * i / 8;
    seg(Vec3(r * std::cos(a), r * std::sin(a), 0.0), Vec3(r * std::cos(a), r * std::sin(a), length));
  }
}

std::array<std::uint8_t, 3> shade(const std::array<std::uint8_t, 3>& c, double towards, double f) {
  std::array<std::uint8_t, 3> o{};
  for (std::size_t k = 0; k < 3; ++k)
    o[k] = static_cast<std::uint8_t>(std::lround(c[k] + (towards - c[k]) * f));
  return o;
}

}  // namespace

void draw_text(RgbCanvas& canvas, int x, int y, const std::string& text, const std::uint8_t colour[3],
               int size) {
  for (std::size_t i = 0; i < text.size(); ++i) {
    const Glyph& g = glyph(text[i]);
    const int gx = x + static_cast<int>(i) * 6 * size;
    for (int r = 0; r < 7; ++r) {
      for (int col = 0; col < 5; ++col) {
        if (g.rows[static_cast<std::size_t>(r)][col] == '#')
          fill(canvas, gx + col * size, y + r * size, size, size, colour);
      }
    }
  }
}

RgbCanvas annotated_label_image(std::span<const std::uint8_t> labels_rgb, const Camera& camera,
                                const std::vector<CylinderOutline>& cylinders, const std::string& title,
                                int scale) {
  constexpr int kLegendWidth = 230;
  const int iw = camera.width() * scale;
  const int ih = camera.height() * scale;
  RgbCanvas c;
  c.width = iw + kLegendWidth;
  c.height = std::max(ih, 60 + 18 * (6 + 2 * static_cast<int>(cylinders.size())));
  c.rgb.assign(3 * static_cast<std::size_t>(c.width) * static_cast<std::size_t>(c.height), 24);
  for (int y = 0; y < ih; ++y) {
    for (int x = 0; x < iw; ++x) {
      const std::size_t src =
          3 * (static_cast<std::size_t>(y / scale) * static_cast<std::size_t>(camera.width()) +
               static_cast<std::size_t>(x / scale));
      if (src + 2 < labels_rgb.size()) put(c, x, y, &labels_rgb[src]);
    }
  }
  // Outlines: the cylinder a lighter shade of its label colour, the sensing band a darker one.
  for (std::size_t k = 0; k < cylinders.size(); ++k) {
    const auto& cyl = cylinders[k];
    const auto base = label_colour(Label::kManipulator, static_cast<std::uint8_t>(k));
    const auto light = shade(base, 255.0, 0.5);
    const auto dark = shade(base, 0.0, 0.45);
    wireframe(c, camera, cyl.sensor_from_cylinder, cyl.band_radius_m, cyl.band_length_m, scale, iw, ih,
              dark.data());
    wireframe(c, camera, cyl.sensor_from_cylinder, cyl.radius_m, cyl.length_m, scale, iw, ih, light.data());
  }
  // Legend.
  const std::uint8_t white[3] = {230, 230, 230};
  const int lx = iw + 12;
  int ly = 10;
  draw_text(c, lx, ly, title, white);
  ly += 22;
  const auto entry = [&](const std::array<std::uint8_t, 3>& colour, const std::string& text) {
    fill(c, lx, ly, 12, 12, colour.data());
    draw_text(c, lx + 18, ly + 3, text, white);
    ly += 18;
  };
  entry(label_colour(Label::kObstacle, 255), "obstacle");
  for (std::size_t k = 0; k < cylinders.size(); ++k) {
    entry(label_colour(Label::kManipulator, static_cast<std::uint8_t>(k)),
          "manipulator: " + cylinders[k].name);
  }
  entry(label_colour(Label::kManipulator, kBodyCapsule), "manipulator: body capsules");
  entry(label_colour(Label::kIgnored, 255), "ignored");
  entry(label_colour(Label::kInvalid, 255), "no depth");
  ly += 6;
  for (std::size_t k = 0; k < cylinders.size(); ++k) {
    const auto base = label_colour(Label::kManipulator, static_cast<std::uint8_t>(k));
    entry(shade(base, 255.0, 0.5), cylinders[k].name + ": cylinder r, l");
    entry(shade(base, 0.0, 0.45), cylinders[k].name + ": band sr, kshp l");
  }
  return c;
}

}  // namespace proxguard::tool
