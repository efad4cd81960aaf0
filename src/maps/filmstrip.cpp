#include "maps/filmstrip.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

#include "base/error.h"
#include "motion/fk.h"

namespace posemap::maps {

View parse_view(const std::string& text) {
  if (text == "side") return View::Side;
  if (text == "front") return View::Front;
  if (text == "top") return View::Top;
  fail("unknown view '{}' (expected side, front or top)", text);
}

Rgb part_colour(int part) {
  switch (part) {
    case kRightLeg: return {213, 94, 0};
    case kLeftLeg: return {0, 114, 178};
    case kRightArm: return {230, 159, 0};
    case kLeftArm: return {86, 180, 233};
    default: return {60, 60, 60};
  }
}

Image render_poses(const motion::Skeleton& s, const motion::FrameMatrix& poses, const Parts& parts,
                   const motion::Figure& fig, const FilmstripOptions& o) {
  if (poses.rows() == 0) fail("no poses to draw");
  if (poses.cols() != s.channel_count)
    fail("a pose has {} values but the skeleton has {} channels", poses.cols(), s.channel_count);
  const int n = static_cast<int>(poses.rows());
  const int up = fig.up_axis;
  std::vector<std::vector<Eigen::Vector3d>> pos(static_cast<size_t>(n));
  motion::WorldPose wp;
  Eigen::Vector3d lateral = Eigen::Vector3d::Zero();
  for (int f = 0; f < n; ++f) {
    motion::forward_kinematics(s, poses.row(f).data(), wp);
    pos[static_cast<size_t>(f)] = wp.position;
    if (fig.legs.size() == 2) lateral += wp.position[static_cast<size_t>(fig.legs[1].hip)] - wp.position[static_cast<size_t>(fig.legs[0].hip)];
  }
  // Screen axes: horizontal h and vertical v (world directions).
  Eigen::Vector3d upv = Eigen::Vector3d::Unit(up);
  lateral[up] = 0;
  if (lateral.norm() < 1e-12) lateral = Eigen::Vector3d::Unit((up + 1) % 3);
  lateral.normalize();
  Eigen::Vector3d forward = upv.cross(lateral).normalized();
  Eigen::Vector3d h, v;
  switch (o.view) {
    case View::Side: h = forward, v = upv; break;
    case View::Front: h = -lateral, v = upv; break;
    case View::Top: h = -lateral, v = forward; break;
  }
  double floor = std::numeric_limits<double>::infinity();
  if (o.floor) floor = *o.floor;
  else
    for (const auto& p : pos)
      for (const auto& l : fig.legs)
        for (int j : l.foot) floor = std::min(floor, p[static_cast<size_t>(j)][up]);
  if (!std::isfinite(floor)) {
    floor = std::numeric_limits<double>::infinity();
    for (const auto& p : pos)
      for (const auto& q : p) floor = std::min(floor, q[up]);
  }
  // The figure is the motion root's subtree: joints above it (Bandai's
  // joint_Root, left at the world origin) would frame the whole floor.
  const auto root = static_cast<size_t>(fig.root);
  std::vector<bool> in_figure(s.joints.size(), false);
  for (size_t j = 0; j < s.joints.size(); ++j)
    in_figure[j] = j == root || (s.joints[j].parent >= 0 && in_figure[static_cast<size_t>(s.joints[j].parent)]);
  // One scale for every cell: the largest extent of any pose about its root.
  double ext_h = 1e-9, top = floor, bottom = floor;
  for (const auto& p : pos)
    for (size_t j = 0; j < p.size(); ++j) {
      if (!in_figure[j]) continue;
      const Eigen::Vector3d& q = p[j];
      ext_h = std::max(ext_h, std::abs((q - p[root]).dot(h)));
      double y = o.view == View::Top ? (q - p[root]).dot(v) : q[up];
      top = std::max(top, y);
      bottom = std::min(bottom, y);
    }
  if (o.view == View::Top) {
    top = std::max(top, ext_h);
    bottom = std::min(bottom, -ext_h);
  }
  const int ch = std::max(60, o.cell), cw = std::max(40, static_cast<int>(0.6 * ch));
  const int th = Image::text_height(1);
  const int label_h = o.labels.empty() ? 0 : th + 6;
  const double span = std::max({top - bottom, 2 * ext_h * ch / cw, 1e-9});
  const double scale = (ch - 16 - label_h) / span;
  const int cols = std::clamp(o.columns, 1, n), rows = (n + cols - 1) / cols;
  const int title_h = o.title.empty() ? 0 : 2 * Image::text_height(2);
  Image img(cols * cw + 8, rows * ch + title_h + 8, Rgb{255, 255, 255});
  if (!o.title.empty()) img.text(6, 6, o.title, Rgb{34, 34, 34}, 2);
  for (int f = 0; f < n; ++f) {
    const auto& p = pos[static_cast<size_t>(f)];
    int cx0 = 4 + (f % cols) * cw, cy0 = title_h + 4 + (f / cols) * ch;
    img.rect_outline(cx0, cy0, cx0 + cw, cy0 + ch, Rgb{225, 225, 225});
    double ox = cx0 + cw * 0.5, oy = cy0 + 8 + (top - bottom) * scale;  // screen y of `bottom`
    if (o.view == View::Top) oy = cy0 + 8 + top * scale;
    auto screen = [&](const Eigen::Vector3d& q) {
      double x = ox + (q - p[root]).dot(h) * scale;
      double y = o.view == View::Top ? oy - (q - p[root]).dot(v) * scale : oy - (q[up] - bottom) * scale;
      return Eigen::Vector2d(x, y);
    };
    if (o.view != View::Top) {
      double fy = oy - (floor - bottom) * scale;
      img.line(cx0 + 4, fy, cx0 + cw - 4, fy, Rgb{170, 170, 170}, 1.5);
    }
    for (size_t j = 0; j < s.joints.size(); ++j) {
      int par = s.joints[j].parent;
      if (par < 0 || !in_figure[static_cast<size_t>(par)] || (p[j] - p[static_cast<size_t>(par)]).norm() < 1e-9) continue;
      Eigen::Vector2d a = screen(p[static_cast<size_t>(par)]), b = screen(p[j]);
      int part = j < parts.part_of_joint.size() ? parts.part_of_joint[j] : kBody;
      img.line(a.x(), a.y(), b.x(), b.y(), part_colour(part), 2.2);
    }
    for (size_t l = 0; l < fig.legs.size() && l < o.contact.size(); ++l) {
      if (static_cast<size_t>(f) >= o.contact[l].size() || !o.contact[l][static_cast<size_t>(f)]) continue;
      Eigen::Vector2d a = screen(p[static_cast<size_t>(fig.legs[l].ankle)]);
      img.disc(a.x(), a.y(), 4.0, Rgb{0, 158, 115});
    }
    if (static_cast<size_t>(f) < o.labels.size())
      img.text(cx0 + 4, cy0 + ch - th - 4, o.labels[static_cast<size_t>(f)], Rgb{34, 34, 34}, 1);
  }
  return img;
}

}  // namespace posemap::maps
