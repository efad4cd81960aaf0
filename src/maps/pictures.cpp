#include "maps/pictures.h"

#include <fmt/format.h>

#include <cmath>

#include "base/error.h"

namespace posemap::maps {
namespace {

constexpr Rgb kInk{34, 34, 34};
constexpr Rgb kMuted{110, 110, 110};
constexpr Rgb kWhite{255, 255, 255};
constexpr Rgb kPaper{250, 250, 248};

// Round tick positions covering [lo, hi] (about `n` of them).
std::vector<double> nice_ticks(double lo, double hi, int n = 5) {
  std::vector<double> t;
  if (!(hi > lo)) return {lo};
  double raw = (hi - lo) / n;
  double mag = std::pow(10.0, std::floor(std::log10(raw)));
  double step = mag;
  for (double m : {1.0, 2.0, 2.5, 5.0, 10.0})
    if (m * mag >= raw) {
      step = m * mag;
      break;
    }
  for (double v = std::ceil(lo / step) * step; v <= hi + 1e-9 * step; v += step)
    t.push_back(std::abs(v) < 1e-12 * step ? 0.0 : v);
  return t;
}

std::string tick_label(double v) {
  if (std::abs(v) >= 10000 || (std::abs(v) < 0.01 && v != 0)) return fmt::format("{:.2g}", v);
  std::string s = fmt::format("{:.2f}", v);
  while (s.find('.') != std::string::npos && (s.back() == '0' || s.back() == '.')) {
    bool dot = s.back() == '.';
    s.pop_back();
    if (dot) break;
  }
  return s == "-0" ? "0" : s;
}

Rgb heat(double h, double lo, double hi) {
  return colormap_viridis(hi > lo ? (h - lo) / (hi - lo) : 0.5);
}

// Grey of a level: L1 darkest, LB brightest, kept off pure black/white so
// markers stay visible.
Rgb level_grey(int level, int levels) {
  double t = levels > 1 ? (level - 1.0) / (levels - 1.0) : 1.0;
  return colormap_gray(0.06 + 0.9 * t);
}

void centred_text(Image& img, int cx, int y, const std::string& s, Rgb c, int scale) {
  img.text(cx - Image::text_width(s, scale) / 2, y, s, c, scale);
}

// Shortens a title to fit `width` pixels.
std::string fit(std::string s, int width, int scale) {
  if (Image::text_width(s, scale) <= width) return s;
  while (s.size() > 4 && Image::text_width(s + "...", scale) > width) s.pop_back();
  return s + "...";
}

void draw_colorbar(Image& img, int x, int y, int w, int h, double lo, double hi, const std::string& label,
                   int scale) {
  for (int py = 0; py < h; ++py) {
    Rgb c = colormap_viridis(1.0 - (py + 0.5) / h);
    for (int px = 0; px < w; ++px) img.set(x + px, y + py, c);
  }
  img.rect_outline(x - 1, y - 1, x + w + 1, y + h + 1, kInk);
  for (double v : nice_ticks(lo, hi, 5)) {
    int py = y + static_cast<int>(std::lround((hi - v) / (hi - lo) * (h - 1)));
    img.line(x + w, py, x + w + 4, py, kInk);
    img.text(x + w + 7, py - Image::text_height(scale) / 2, tick_label(v), kInk, scale);
  }
  img.text(x, y - Image::text_height(scale) - 6, label, kInk, scale);
}

// Clip legend (colour swatch + name), one per line; returns the height used.
int draw_legend(Image& img, const model::PoseModel& model, int x, int y, int max_width, int scale) {
  int line = Image::text_height(scale) + 6;
  int yy = y;
  for (size_t s = 0; s < model.segments().size(); ++s) {
    Rgb c = palette_color(static_cast<int>(s));
    img.disc(x + 6, yy + line / 2 - 2, 5, kInk);
    img.disc(x + 6, yy + line / 2 - 2, 4, c);
    img.text(x + 16, yy + 1, fit(model.segments()[s].name, max_width - 16, scale), kInk, scale);
    yy += line;
  }
  return yy - y;
}

std::string level_word(int level, int levels) {
  if (levels != 5) return {};
  static const char* kWords[] = {"very different", "different", "slightly different", "similar",
                                 "very similar"};
  return kWords[level - 1];
}

// The level key of a pose map: B swatches from dark (different) to bright (similar).
void draw_level_key(Image& img, int x, int y, int levels, int scale, bool words) {
  int box = 10 * scale;
  int line = std::max(box, Image::text_height(scale)) + 4;
  for (int l = 1; l <= levels; ++l) {
    int yy = y + (levels - l) * line;
    img.fill_rect(x, yy, x + box, yy + box, level_grey(l, levels));
    img.rect_outline(x, yy, x + box, yy + box, kInk);
    std::string label = fmt::format("L{}", l);
    std::string w = words ? level_word(l, levels) : std::string();
    if (!w.empty()) label += " " + w;
    img.text(x + box + 5, yy + (box - Image::text_height(scale)) / 2 + 1, label, kInk, scale);
  }
}

void draw_map_cells(const PlotFrame& f, Image& img, const PoseMaps& maps, int part, bool bands) {
  const auto& b = maps.b[static_cast<size_t>(part)];
  int levels = maps.levels;
  if (bands)
    f.draw_field(img, maps.grid.size, b.data(),
                 [levels](double v) { return level_grey(level_of(v, levels), levels); });
  else
    f.draw_field(img, maps.grid.size, b.data(), [](double v) { return colormap_gray(v / 255.0); });
}

}  // namespace

// ---- PlotFrame ------------------------------------------------------------

Eigen::Vector2d PlotFrame::to_pixel(const Eigen::Vector2d& x) const {
  double u = (x.x() - box.x0) / (box.x1 - box.x0);
  double v = (x.y() - box.y0) / (box.y1 - box.y0);
  return {left + u * width, top + (1.0 - v) * height};
}

void PlotFrame::draw_cells(Image& image, int grid, const std::vector<Rgb>& colours) const {
  if (static_cast<int>(colours.size()) != grid * grid) fail("draw_cells: {} colours for a {}×{} grid", colours.size(), grid, grid);
  for (int py = 0; py < height; ++py) {
    int iy = std::clamp(static_cast<int>((1.0 - (py + 0.5) / height) * grid), 0, grid - 1);
    for (int px = 0; px < width; ++px) {
      int ix = std::clamp(static_cast<int>((px + 0.5) / width * grid), 0, grid - 1);
      image.set(left + px, top + py, colours[static_cast<size_t>(iy * grid + ix)]);
    }
  }
}

void PlotFrame::draw_training_points(Image& image, const model::PoseModel& model, double radius) const {
  const Eigen::MatrixXd& X = model.latent();
  if (X.cols() < 2) return;
  for (size_t s = 0; s < model.segments().size(); ++s) {
    const motion::Segment& seg = model.segments()[s];
    Rgb c = palette_color(static_cast<int>(s));
    for (int i = seg.first_row + 1; i < seg.first_row + seg.rows; ++i) {
      Eigen::Vector2d a = to_pixel(X.row(i - 1).head<2>().transpose());
      Eigen::Vector2d b = to_pixel(X.row(i).head<2>().transpose());
      image.line(a.x(), a.y(), b.x(), b.y(), kInk, 2.6);
      image.line(a.x(), a.y(), b.x(), b.y(), c, 1.2);
    }
  }
  for (size_t s = 0; s < model.segments().size(); ++s) {
    const motion::Segment& seg = model.segments()[s];
    Rgb c = palette_color(static_cast<int>(s));
    for (int i = seg.first_row; i < seg.first_row + seg.rows; ++i) {
      Eigen::Vector2d p = to_pixel(X.row(i).head<2>().transpose());
      image.disc(p.x(), p.y(), radius + 1.0, kInk);
      image.disc(p.x(), p.y(), radius, c);
    }
  }
}

void PlotFrame::draw_path(Image& image, const Eigen::MatrixXd& path, Rgb colour, double thickness) const {
  for (Eigen::Index i = 1; i < path.rows(); ++i) {
    Eigen::Vector2d a = to_pixel(path.row(i - 1).head<2>().transpose());
    Eigen::Vector2d b = to_pixel(path.row(i).head<2>().transpose());
    image.line(a.x(), a.y(), b.x(), b.y(), kWhite, thickness + 2.0);
  }
  for (Eigen::Index i = 1; i < path.rows(); ++i) {
    Eigen::Vector2d a = to_pixel(path.row(i - 1).head<2>().transpose());
    Eigen::Vector2d b = to_pixel(path.row(i).head<2>().transpose());
    image.line(a.x(), a.y(), b.x(), b.y(), colour, thickness);
  }
}

void PlotFrame::draw_marker(Image& image, const Eigen::Vector2d& x, Rgb colour, double radius) const {
  Eigen::Vector2d p = to_pixel(x);
  image.circle(p.x(), p.y(), radius + 1.5, kWhite, 2.0);
  image.circle(p.x(), p.y(), radius, colour, 2.5);
  image.circle(p.x(), p.y(), radius - 2.0, kInk, 1.0);
  image.disc(p.x(), p.y(), 1.5, colour);
}

void PlotFrame::draw_axes(Image& image, int scale) const {
  image.rect_outline(left - 1, top - 1, left + width + 1, top + height + 1, kInk);
  int th = Image::text_height(scale);
  for (double v : nice_ticks(box.x0, box.x1, 5)) {
    double px = left + (v - box.x0) / (box.x1 - box.x0) * width;
    image.line(px, top + height, px, top + height + 4, kInk);
    centred_text(image, static_cast<int>(px), top + height + 6, tick_label(v), kMuted, scale);
  }
  for (double v : nice_ticks(box.y0, box.y1, 5)) {
    double py = top + (1.0 - (v - box.y0) / (box.y1 - box.y0)) * height;
    image.line(left - 4, py, left, py, kInk);
    std::string s = tick_label(v);
    image.text(left - 7 - Image::text_width(s, scale), static_cast<int>(py) - th / 2, s, kMuted, scale);
  }
}

// ---- latent picture -----------------------------------------------------

Image render_latent_picture(const model::PoseModel& model, const LatentField& field,
                            const LatentPictureOptions& o) {
  if (o.size < 64 || o.size > 8192) fail("the picture size must be between 64 and 8192 pixels (got {})", o.size);
  const int scale = o.size >= 480 ? 2 : 1;
  const int th = Image::text_height(scale);
  int legend_w = 0;
  if (o.legend)
    for (const auto& s : model.segments())
      legend_w = std::max(legend_w, Image::text_width(s.name, scale) + 28);
  legend_w = std::min(legend_w, 260 * scale);
  const int left = 16 + Image::text_width("-0.00", scale) + 10;
  const int top = 20 + 2 * th;
  int tick_w = Image::text_width("h(x)", scale);
  for (double v : nice_ticks(field.min, field.max, 5)) tick_w = std::max(tick_w, Image::text_width(tick_label(v), scale));
  const int bar_w = o.colorbar ? 9 * scale + 7 + tick_w + 24 : 0;
  const int W = left + o.size + 24 + bar_w + legend_w + 16;
  const int H = top + o.size + th + 40;
  Image img(W, H, kPaper);
  PlotFrame f{field.grid.box, left, top, o.size, o.size};
  f.draw_field(img, field.grid.size, field.height.data(),
               [&](double h) { return heat(h, field.min, field.max); });
  if (o.points) f.draw_training_points(img, model, scale == 2 ? 3.0 : 2.2);
  f.draw_axes(img, scale);
  img.text(left, 12, o.title, kInk, scale);
  centred_text(img, left + o.size / 2, top + o.size + th + 14, "latent x1", kMuted, scale);
  img.text(left - Image::text_width("x2", scale) - 7, top - th - 6, "x2", kMuted, scale);
  int x = left + o.size + 24;
  if (o.colorbar) {
    draw_colorbar(img, x, top + th + 8, 9 * scale, o.size - th - 8, field.min, field.max, "h(x)", scale);
    x += bar_w;
  }
  if (o.legend) draw_legend(img, model, x, top + th + 8, legend_w, scale);
  return img;
}

// ---- pose maps ------------------------------------------------------------

Image render_pose_map(const model::PoseModel& model, const PoseMaps& maps, int part,
                      const MapPictureOptions& o) {
  if (part < 0 || part >= kPartCount) fail("no body part {}", part);
  if (o.size < 64 || o.size > 8192) fail("the picture size must be between 64 and 8192 pixels (got {})", o.size);
  const int scale = o.size >= 360 ? 2 : 1;
  const int th = Image::text_height(scale);
  const int key_w = Image::text_width("L5 slightly different", scale) + 14 * scale + 20;
  const int left = 16 + Image::text_width("-0.00", scale) + 10;
  const int top = 20 + 2 * th + 4;
  const int W = left + o.size + 20 + key_w;
  const int H = top + o.size + th + 30;
  Image img(W, H, kPaper);
  PlotFrame f{maps.grid.box, left, top, o.size, o.size};
  draw_map_cells(f, img, maps, part, o.bands);
  if (o.points) f.draw_training_points(img, model, scale == 2 ? 2.6 : 2.0);
  if (o.base_marker && maps.base.latent) f.draw_marker(img, *maps.base.latent, Rgb{220, 30, 60}, 7);
  f.draw_axes(img, scale);
  std::string title = o.title.empty() ? std::string(part_title(part)) : o.title;
  img.text(left, 10, fit(title, W - left - 10, scale), kInk, scale);
  img.text(left, 14 + th, fit("dark = different, bright = similar to " + maps.base.description,
                              W - left - 10, 1),
           kMuted, 1);
  draw_level_key(img, left + o.size + 20, top + 4, maps.levels, scale, true);
  return img;
}

Image render_overview(const model::PoseModel& model, const PoseMaps& maps, const LatentField& field,
                      const OverviewOptions& o) {
  const int P = o.panel;
  if (P < 96 || P > 4096) fail("the panel size must be between 96 and 4096 pixels (got {})", P);
  const int scale = P >= 300 ? 2 : 1;
  const int th = Image::text_height(scale);
  const int pad = 28;
  const int head = 2 * th + 40;
  const int cell_w = P + 2 * pad, cell_h = P + th + 2 * pad;
  const int W = 3 * cell_w + pad;
  // Legend items (clips, the base pose, the levels) in order, wrapped onto
  // as many lines as the sheet's width needs (a library has many clips).
  struct Item {
    int kind;  // 0 clip, 1 base pose, 2 level
    int index;
    int width;
  };
  std::vector<Item> items;
  for (size_t s = 0; s < model.segments().size(); ++s)
    items.push_back({0, static_cast<int>(s), Image::text_width(model.segments()[s].name, scale) + 44});
  if (maps.base.latent) items.push_back({1, 0, Image::text_width("base pose", scale) + 44});
  for (int l = 1; l <= maps.levels; ++l) items.push_back({2, l, th + 4 + Image::text_width("L5", scale) + 14});
  const int x0 = pad + pad / 2, line_h = th + 10;
  std::vector<std::pair<int, int>> at;  // x, line of each item
  int lx = x0, lines = 1;
  for (const Item& it : items) {
    if (lx > x0 && lx + it.width > W - pad) {
      lx = x0;
      ++lines;
    }
    at.emplace_back(lx, lines - 1);
    lx += it.width;
  }
  const int legend_h = lines * line_h + 6;
  const int H = head + 2 * cell_h + legend_h + 12;
  Image img(W, H, kPaper);
  std::string title = o.title.empty()
                          ? fmt::format("Pose maps: similarity to {} ({} levels, {}x{} grid)",
                                        maps.base.description, maps.levels, maps.grid.size, maps.grid.size)
                          : o.title;
  img.text(pad, 14, fit(title, W - 2 * pad, scale), kInk, scale);
  img.text(pad, 22 + th,
           fmt::format("Latent picture: h(x), yellow = confident. Maps: dark = different, bright = similar; "
                       "heading {}.",
                       maps.keep_heading ? "kept" : "removed"),
           kMuted, scale == 2 ? 1 : 1);
  for (int panel = 0; panel < 6; ++panel) {
    int col = panel % 3, row = panel / 3;
    int left = pad + col * cell_w + pad / 2, top = head + row * cell_h + th + 12;
    PlotFrame f{maps.grid.box, left, top, P, P};
    std::string name;
    if (panel == 0) {
      f.draw_field(img, field.grid.size, field.height.data(),
                   [&](double h) { return heat(h, field.min, field.max); });
      name = "Latent space h(x)";
      // Slim colour bar along the right edge of the panel.
      int bx = left + P + 4;
      for (int py = 0; py < P; ++py) {
        Rgb c = colormap_viridis(1.0 - (py + 0.5) / P);
        for (int px = 0; px < 6; ++px) img.set(bx + px, top + py, c);
      }
    } else {
      int part = panel - 1;
      draw_map_cells(f, img, maps, part, true);
      name = std::string(part_title(part));
    }
    if (o.points) f.draw_training_points(img, model, scale == 2 ? 2.4 : 1.8);
    if (maps.base.latent) f.draw_marker(img, *maps.base.latent, Rgb{220, 30, 60}, scale == 2 ? 7 : 5);
    img.rect_outline(left - 1, top - 1, left + P + 1, top + P + 1, kInk);
    img.text(left, top - th - 10, name, kInk, scale);
  }
  // Legend: clips, the base pose and the levels, as laid out above.
  for (size_t i = 0; i < items.size(); ++i) {
    const Item& it = items[i];
    const int x = at[i].first, ly = head + 2 * cell_h + 4 + at[i].second * line_h;
    if (it.kind == 0) {
      Rgb c = palette_color(it.index);
      img.disc(x + 6, ly + th / 2, 6, kInk);
      img.disc(x + 6, ly + th / 2, 5, c);
      img.text(x + 18, ly, fit(model.segments()[static_cast<size_t>(it.index)].name, W - pad - x - 18, scale), kInk,
               scale);
    } else if (it.kind == 1) {
      img.circle(x + 6, ly + th / 2, 6, Rgb{220, 30, 60}, 2.5);
      img.text(x + 18, ly, "base pose", kInk, scale);
    } else {
      img.fill_rect(x, ly, x + th, ly + th, level_grey(it.index, maps.levels));
      img.rect_outline(x, ly, x + th, ly + th, kInk);
      img.text(x + th + 4, ly, fmt::format("L{}", it.index), kInk, scale);
    }
  }
  return img;
}

Image render_mask(const model::PoseModel& model, const LatentField& field,
                  const std::vector<std::uint8_t>& mask, const std::vector<Eigen::Vector2d>& candidates,
                  int size, const std::string& title) {
  if (static_cast<int>(mask.size()) != field.grid.cells())
    fail("the mask has {} cells; the grid has {}", mask.size(), field.grid.cells());
  if (size < 64 || size > 8192) fail("the picture size must be between 64 and 8192 pixels (got {})", size);
  const int scale = size >= 360 ? 2 : 1;
  const int th = Image::text_height(scale);
  const int left = 16 + Image::text_width("-0.00", scale) + 10, top = 20 + 2 * th;
  Image img(left + size + 24, top + size + th + 30, kPaper);
  PlotFrame f{field.grid.box, left, top, size, size};
  std::vector<double> inside(mask.size());
  for (size_t i = 0; i < mask.size(); ++i) inside[i] = mask[i] ? 1.0 : 0.0;
  std::vector<double> h(field.height.data(), field.height.data() + field.height.size());
  // Region bright orange over a dimmed latent picture.
  for (int py = 0; py < size; ++py) {
    for (int px = 0; px < size; ++px) {
      double gx = (px + 0.5) / size * field.grid.size, gy = (1.0 - (py + 0.5) / size) * field.grid.size;
      int ix = std::clamp(static_cast<int>(gx), 0, field.grid.size - 1);
      int iy = std::clamp(static_cast<int>(gy), 0, field.grid.size - 1);
      size_t c = static_cast<size_t>(iy * field.grid.size + ix);
      Rgb base = heat(h[c], field.min, field.max);
      Rgb dim{static_cast<std::uint8_t>(base.r / 3 + 40), static_cast<std::uint8_t>(base.g / 3 + 40),
              static_cast<std::uint8_t>(base.b / 3 + 40)};
      img.set(left + px, top + py, inside[c] > 0 ? Rgb{255, 170, 40} : dim);
    }
  }
  f.draw_training_points(img, model, scale == 2 ? 2.2 : 1.6);
  for (size_t k = 0; k < candidates.size() && k < 9; ++k) {
    f.draw_marker(img, candidates[k], Rgb{220, 30, 60}, 7);
    Eigen::Vector2d p = f.to_pixel(candidates[k]);
    img.text(static_cast<int>(p.x()) + 10, static_cast<int>(p.y()) - th - 2, fmt::format("{}", k + 1),
             kWhite, scale);
  }
  f.draw_axes(img, scale);
  img.text(left, 10, fit(title.empty() ? std::string("Query answer (orange)") : title, size, scale), kInk, scale);
  return img;
}

}  // namespace posemap::maps
