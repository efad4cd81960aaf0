#include "base/image.h"

#include <algorithm>
#include <array>
#include <cmath>

#include "base/atomic_file.h"
#include "base/error.h"

// The stb headers are third-party C; keep our warning flags off them.
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wall"
#pragma GCC diagnostic ignored "-Wextra"
#pragma GCC diagnostic ignored "-Wpedantic"
#pragma GCC diagnostic ignored "-Wconversion"
#pragma GCC diagnostic ignored "-Wsign-compare"
#pragma GCC diagnostic ignored "-Wmissing-field-initializers"
#pragma GCC diagnostic ignored "-Wunused-parameter"
#pragma GCC diagnostic ignored "-Wunused-function"
#if defined(__clang__)
#pragma GCC diagnostic ignored "-Wunknown-warning-option"
#endif
#pragma GCC diagnostic ignored "-Wimplicit-fallthrough"
#pragma GCC diagnostic ignored "-Wdouble-promotion"
#define STB_IMAGE_WRITE_IMPLEMENTATION
#define STB_IMAGE_WRITE_STATIC
#include <stb/stb_image_write.h>
#define STB_IMAGE_IMPLEMENTATION
#define STB_IMAGE_STATIC
#define STBI_ONLY_PNG
#include <stb/stb_image.h>
#include <stb/stb_easy_font.h>
#pragma GCC diagnostic pop

namespace posemap {

Image::Image(int width, int height, Rgb fill) : width_(width), height_(height) {
  if (width <= 0 || height <= 0 || width > 32768 || height > 32768)
    fail("image size {}x{} is out of range (1..32768 per side)", width, height);
  rgb_.resize(static_cast<size_t>(width) * static_cast<size_t>(height) * 3);
  for (size_t i = 0; i < rgb_.size(); i += 3) {
    rgb_[i] = fill.r;
    rgb_[i + 1] = fill.g;
    rgb_[i + 2] = fill.b;
  }
}

Rgb Image::get(int x, int y) const {
  if (x < 0 || y < 0 || x >= width_ || y >= height_) return {};
  size_t i = (static_cast<size_t>(y) * static_cast<size_t>(width_) + static_cast<size_t>(x)) * 3;
  return {rgb_[i], rgb_[i + 1], rgb_[i + 2]};
}

void Image::set(int x, int y, Rgb c) {
  if (x < 0 || y < 0 || x >= width_ || y >= height_) return;
  size_t i = (static_cast<size_t>(y) * static_cast<size_t>(width_) + static_cast<size_t>(x)) * 3;
  rgb_[i] = c.r;
  rgb_[i + 1] = c.g;
  rgb_[i + 2] = c.b;
}

void Image::blend(int x, int y, Rgb c, double alpha) {
  if (x < 0 || y < 0 || x >= width_ || y >= height_) return;
  alpha = std::clamp(alpha, 0.0, 1.0);
  Rgb o = get(x, y);
  auto mix = [alpha](std::uint8_t a, std::uint8_t b) {
    return static_cast<std::uint8_t>(std::lround(a * (1.0 - alpha) + b * alpha));
  };
  set(x, y, {mix(o.r, c.r), mix(o.g, c.g), mix(o.b, c.b)});
}

void Image::fill_rect(int x0, int y0, int x1, int y1, Rgb c) {
  x0 = std::max(x0, 0);
  y0 = std::max(y0, 0);
  x1 = std::min(x1, width_);
  y1 = std::min(y1, height_);
  for (int y = y0; y < y1; ++y)
    for (int x = x0; x < x1; ++x) set(x, y, c);
}

void Image::rect_outline(int x0, int y0, int x1, int y1, Rgb c, int t) {
  fill_rect(x0, y0, x1, y0 + t, c);
  fill_rect(x0, y1 - t, x1, y1, c);
  fill_rect(x0, y0, x0 + t, y1, c);
  fill_rect(x1 - t, y0, x1, y1, c);
}

void Image::line(double x0, double y0, double x1, double y1, Rgb c, double thickness) {
  // Anti-aliased thick segment: coverage from the distance to the segment.
  double r = std::max(thickness, 0.5) / 2.0;
  int xa = static_cast<int>(std::floor(std::min(x0, x1) - r - 1));
  int xb = static_cast<int>(std::ceil(std::max(x0, x1) + r + 1));
  int ya = static_cast<int>(std::floor(std::min(y0, y1) - r - 1));
  int yb = static_cast<int>(std::ceil(std::max(y0, y1) + r + 1));
  xa = std::max(xa, 0);
  ya = std::max(ya, 0);
  xb = std::min(xb, width_ - 1);
  yb = std::min(yb, height_ - 1);
  double dx = x1 - x0, dy = y1 - y0, len2 = dx * dx + dy * dy;
  for (int y = ya; y <= yb; ++y) {
    for (int x = xa; x <= xb; ++x) {
      double px = x + 0.5 - x0, py = y + 0.5 - y0;
      double t = len2 > 0 ? std::clamp((px * dx + py * dy) / len2, 0.0, 1.0) : 0.0;
      double ex = px - t * dx, ey = py - t * dy;
      double d = std::sqrt(ex * ex + ey * ey);
      double cov = std::clamp(r + 0.5 - d, 0.0, 1.0);
      if (cov > 0) blend(x, y, c, cov);
    }
  }
}

void Image::disc(double cx, double cy, double radius, Rgb c) {
  int xa = std::max(0, static_cast<int>(std::floor(cx - radius - 1)));
  int xb = std::min(width_ - 1, static_cast<int>(std::ceil(cx + radius + 1)));
  int ya = std::max(0, static_cast<int>(std::floor(cy - radius - 1)));
  int yb = std::min(height_ - 1, static_cast<int>(std::ceil(cy + radius + 1)));
  for (int y = ya; y <= yb; ++y)
    for (int x = xa; x <= xb; ++x) {
      double d = std::hypot(x + 0.5 - cx, y + 0.5 - cy);
      double cov = std::clamp(radius + 0.5 - d, 0.0, 1.0);
      if (cov > 0) blend(x, y, c, cov);
    }
}

void Image::circle(double cx, double cy, double radius, Rgb c, double thickness) {
  int xa = std::max(0, static_cast<int>(std::floor(cx - radius - thickness - 1)));
  int xb = std::min(width_ - 1, static_cast<int>(std::ceil(cx + radius + thickness + 1)));
  int ya = std::max(0, static_cast<int>(std::floor(cy - radius - thickness - 1)));
  int yb = std::min(height_ - 1, static_cast<int>(std::ceil(cy + radius + thickness + 1)));
  for (int y = ya; y <= yb; ++y)
    for (int x = xa; x <= xb; ++x) {
      double d = std::abs(std::hypot(x + 0.5 - cx, y + 0.5 - cy) - radius);
      double cov = std::clamp(thickness / 2.0 + 0.5 - d, 0.0, 1.0);
      if (cov > 0) blend(x, y, c, cov);
    }
}

void Image::text(int x, int y, std::string_view s, Rgb c, int scale) {
  std::string str(s);
  // stb_easy_font emits axis-aligned quads (4 vertices of 16 bytes each).
  // A glyph can take up to ~16 quads of 64 bytes (the ~270 bytes/char of
  // stb_easy_font is an average): size for the worst case.
  std::vector<char> buf(str.size() * 1024 + 64);
  int quads = stb_easy_font_print(0, 0, str.data(), nullptr, buf.data(), static_cast<int>(buf.size()));
  for (int q = 0; q < quads; ++q) {
    const float* v0 = reinterpret_cast<const float*>(buf.data() + static_cast<size_t>(q) * 64);
    const float* v2 = reinterpret_cast<const float*>(buf.data() + static_cast<size_t>(q) * 64 + 32);
    int qx0 = x + static_cast<int>(std::lround(v0[0] * scale));
    int qy0 = y + static_cast<int>(std::lround(v0[1] * scale));
    int qx1 = x + static_cast<int>(std::lround(v2[0] * scale));
    int qy1 = y + static_cast<int>(std::lround(v2[1] * scale));
    fill_rect(qx0, qy0, qx1, qy1, c);
  }
}

int Image::text_width(std::string_view s, int scale) {
  std::string str(s);
  return stb_easy_font_width(str.data()) * scale;
}

int Image::text_height(int scale) { return 8 * scale; }

void Image::paste(const Image& src, int x, int y) {
  for (int sy = 0; sy < src.height(); ++sy)
    for (int sx = 0; sx < src.width(); ++sx) set(x + sx, y + sy, src.get(sx, sy));
}

Image Image::scaled(int width, int height) const {
  Image out(width, height);
  for (int y = 0; y < height; ++y)
    for (int x = 0; x < width; ++x)
      out.set(x, y, get(static_cast<int>(static_cast<long>(x) * width_ / width),
                        static_cast<int>(static_cast<long>(y) * height_ / height)));
  return out;
}

std::string Image::encode_png() const {
  if (width_ <= 0 || height_ <= 0) fail("cannot encode an empty image as PNG");
  std::string out;
  auto sink = [](void* ctx, void* data, int size) {
    static_cast<std::string*>(ctx)->append(static_cast<const char*>(data), static_cast<size_t>(size));
  };
  if (stbi_write_png_to_func(sink, &out, width_, height_, 3, rgb_.data(), width_ * 3) == 0)
    fail("PNG encoding failed");
  return out;
}

void Image::write_png(const std::filesystem::path& path) const { write_file_atomic(path, encode_png()); }

Image decode_png(std::string_view bytes, const std::string& name) {
  int w = 0, h = 0, n = 0;
  unsigned char* data = stbi_load_from_memory(reinterpret_cast<const unsigned char*>(bytes.data()),
                                              static_cast<int>(bytes.size()), &w, &h, &n, 3);
  if (data == nullptr) fail("{}: not a readable PNG ({})", name, stbi_failure_reason());
  Image img(w, h);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      const unsigned char* p = data + (static_cast<size_t>(y) * static_cast<size_t>(w) + static_cast<size_t>(x)) * 3;
      img.set(x, y, {p[0], p[1], p[2]});
    }
  stbi_image_free(data);
  return img;
}

namespace {
Rgb lerp_table(const std::array<Rgb, 9>& table, double t) {
  if (!(t >= 0)) t = 0;  // also catches NaN
  if (t > 1) t = 1;
  double f = t * (table.size() - 1);
  size_t i = std::min(static_cast<size_t>(f), table.size() - 2);
  double u = f - static_cast<double>(i);
  auto mix = [u](std::uint8_t a, std::uint8_t b) {
    return static_cast<std::uint8_t>(std::lround(a + (b - a) * u));
  };
  return {mix(table[i].r, table[i + 1].r), mix(table[i].g, table[i + 1].g), mix(table[i].b, table[i + 1].b)};
}
}  // namespace

Rgb colormap_viridis(double t) {
  // viridis sampled at 9 evenly spaced points (matplotlib's table).
  static const std::array<Rgb, 9> kTable = {{{68, 1, 84},
                                             {71, 44, 122},
                                             {59, 81, 139},
                                             {44, 113, 142},
                                             {33, 144, 141},
                                             {39, 173, 129},
                                             {92, 200, 99},
                                             {170, 220, 50},
                                             {253, 231, 37}}};
  return lerp_table(kTable, t);
}

Rgb colormap_gray(double t) {
  if (!(t >= 0)) t = 0;
  if (t > 1) t = 1;
  auto v = static_cast<std::uint8_t>(std::lround(t * 255.0));
  return {v, v, v};
}

Rgb palette_color(int index) {
  // Okabe-Ito, then a few extra distinct colours.
  static const std::array<Rgb, 12> kPalette = {{{230, 159, 0},
                                                {86, 180, 233},
                                                {0, 158, 115},
                                                {240, 228, 66},
                                                {0, 114, 178},
                                                {213, 94, 0},
                                                {204, 121, 167},
                                                {255, 255, 255},
                                                {148, 103, 189},
                                                {140, 86, 75},
                                                {188, 189, 34},
                                                {23, 190, 207}}};
  if (index < 0) index = -index;
  return kPalette[static_cast<size_t>(index) % kPalette.size()];
}

}  // namespace posemap
