// The annotated label image of `proxguard classify --out-png` (docs/perception.md): the label
// colours of Figure 7 scaled up, each cylinder's outline and sensing band projected into the
// image, and a legend beside it. Not real-time safe (allocates); the tool's output only.
#pragma once

#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "proxguard/core/types.hpp"
#include "proxguard/perception/camera.hpp"

namespace proxguard::tool {

/// One cylinder to outline, in the sensor frame.
struct CylinderOutline {
  std::string name;
  Iso3 sensor_from_cylinder = Iso3::Identity();     ///< z = axis, origin = axis start
  double radius_m = 0.0, length_m = 0.0;            ///< the cylinder (r_k, l_k)
  double band_radius_m = 0.0, band_length_m = 0.0;  ///< the sensing band (SR, Kshp l_k)
};

struct RgbCanvas {
  int width = 0, height = 0;
  std::vector<std::uint8_t> rgb;  ///< 3 bytes per pixel, row-major
};

/// `labels_rgb` (camera.width() x camera.height(), colour_labels()) scaled by `scale`, the
/// outlines drawn over it (the cylinder in a lighter shade of its label colour, the band in a
/// darker one; segments behind the sensor are left out) and a legend panel on the right naming
/// every colour. `title` is printed above the legend (e.g. the frame and its minimum distance).
RgbCanvas annotated_label_image(std::span<const std::uint8_t> labels_rgb, const Camera& camera,
                                const std::vector<CylinderOutline>& cylinders, const std::string& title,
                                int scale = 2);

/// Draw `text` (5 x 7 pixel glyphs: a-z, A-Z as lower case, 0-9, space and . , : ; ( ) - _ / = + % < >;
/// other characters as '?') with its top left corner at (x, y), each glyph pixel `size` pixels.
void draw_text(RgbCanvas& canvas, int x, int y, const std::string& text, const std::uint8_t colour[3],
               int size = 1);

}  // namespace proxguard::tool
