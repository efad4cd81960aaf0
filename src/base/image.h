// A small RGB raster for the pictures posemap writes (latent picture, pose
// maps, overview sheets, masks): primitives, text (stb_easy_font), colour
// maps and PNG input/output (stb_image, stb_image_write), nothing more.
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

namespace posemap {

struct Rgb {
  std::uint8_t r = 0, g = 0, b = 0;
  bool operator==(const Rgb&) const = default;
};

class Image {
 public:
  Image() = default;
  Image(int width, int height, Rgb fill = {255, 255, 255});

  int width() const { return width_; }
  int height() const { return height_; }
  Rgb get(int x, int y) const;
  void set(int x, int y, Rgb c);                 // ignored outside the image
  void blend(int x, int y, Rgb c, double alpha);  // alpha in [0, 1]

  void fill_rect(int x0, int y0, int x1, int y1, Rgb c);  // inclusive-exclusive, clipped
  void rect_outline(int x0, int y0, int x1, int y1, Rgb c, int thickness = 1);
  void line(double x0, double y0, double x1, double y1, Rgb c, double thickness = 1.0);
  void disc(double cx, double cy, double radius, Rgb c);
  void circle(double cx, double cy, double radius, Rgb c, double thickness = 1.0);
  // Text with its top-left corner at (x, y); `scale` 1 is about 7 px tall.
  void text(int x, int y, std::string_view s, Rgb c, int scale = 1);
  static int text_width(std::string_view s, int scale = 1);
  static int text_height(int scale = 1);
  // Copies `src` with its top-left corner at (x, y), clipped.
  void paste(const Image& src, int x, int y);
  // Nearest-neighbour resize (pose maps are grids; no smoothing wanted).
  Image scaled(int width, int height) const;

  std::string encode_png() const;
  void write_png(const std::filesystem::path& path) const;  // atomic; throws Error

  const std::vector<std::uint8_t>& pixels() const { return rgb_; }  // row-major RGB

 private:
  int width_ = 0, height_ = 0;
  std::vector<std::uint8_t> rgb_;
};

// Decodes a PNG (for tests and for reading masks back); throws Error.
Image decode_png(std::string_view bytes, const std::string& name);

// Colour maps over t in [0, 1] (clamped).
Rgb colormap_viridis(double t);
Rgb colormap_gray(double t);
// A categorical palette for clips: distinct, colour-blind-friendly (Okabe-Ito first).
Rgb palette_color(int index);

}  // namespace posemap
