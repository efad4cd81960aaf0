// What works on a whole clip (motion/bvh.h): writing it as BVH text that
// reads back exactly (and atomically to a file), and the T-pose check.
#include "motion/bvh.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <iterator>
#include <string>
#include <vector>

#include "base/atomic_file.h"

namespace posemap::motion {

namespace {

void append_number(std::string& out, double v) {
  if (v == 0.0) v = 0.0;  // no "-0"
  fmt::format_to(std::back_inserter(out), "{}", v);  // shortest text that reads back exactly
}

}  // namespace

std::string format_bvh(const Clip& clip) {
  const Skeleton& sk = clip.skeleton;
  std::string out;
  out.reserve(static_cast<size_t>(clip.frames.size()) * 10 + sk.joints.size() * 80 + 64);
  out += "HIERARCHY\n";
  std::vector<int> open;  // joints whose '}' is still to be written
  auto indent = [&](size_t depth) { out.append(depth, '\t'); };
  auto close_to = [&](int parent) {
    while (!open.empty() && open.back() != parent) {
      open.pop_back();
      indent(open.size());
      out += "}\n";
    }
  };
  for (size_t i = 0; i < sk.joints.size(); ++i) {
    const Joint& j = sk.joints[i];
    close_to(j.parent);
    if (j.parent < 0) close_to(-2);  // a new ROOT closes everything
    indent(open.size());
    if (j.end_site)
      out += "End Site\n";
    else
      out += fmt::format("{} {}\n", j.parent < 0 ? "ROOT" : "JOINT", j.name);
    indent(open.size());
    out += "{\n";
    open.push_back(static_cast<int>(i));
    indent(open.size());
    out += "OFFSET";
    for (int k = 0; k < 3; ++k) {
      out += ' ';
      append_number(out, j.offset[k]);
    }
    out += '\n';
    if (!j.end_site) {
      indent(open.size());
      out += fmt::format("CHANNELS {}", j.channels.size());
      for (Channel c : j.channels) {
        out += ' ';
        out += channel_name(c);
      }
      out += '\n';
    }
  }
  close_to(-2);
  out += fmt::format("MOTION\nFrames: {}\nFrame Time: {:.10g}\n", clip.frame_count(), clip.frame_time);
  for (Eigen::Index f = 0; f < clip.frames.rows(); ++f) {
    for (Eigen::Index c = 0; c < clip.frames.cols(); ++c) {
      if (c) out += ' ';
      append_number(out, clip.frames(f, c));
    }
    out += '\n';
  }
  return out;
}

void write_bvh(const std::filesystem::path& path, const Clip& clip) {
  write_file_atomic(path, format_bvh(clip));
}

bool first_frame_is_tpose(const Clip& clip) {
  if (clip.frame_count() < 2) return false;
  int rotations = 0, nonzero0 = 0, nonzero1 = 0;
  double max_change = 0;
  for (const Joint& j : clip.skeleton.joints)
    for (size_t c = 0; c < j.channels.size(); ++c) {
      if (!is_rotation(j.channels[c])) continue;
      auto col = static_cast<Eigen::Index>(j.first_channel) + static_cast<Eigen::Index>(c);
      double a = clip.frames(0, col), b = clip.frames(1, col);
      ++rotations;
      if (std::abs(a) > 1e-6) ++nonzero0;
      if (std::abs(b) > 1e-6) ++nonzero1;
      max_change = std::max(max_change, std::abs(a - b));
    }
  if (rotations < 6) return false;
  // A reference pose: nearly every rotation exactly zero (a few clavicle/thumb
  // values allowed), while the next frame is a real, different pose.
  return nonzero0 * 5 <= rotations && nonzero1 >= 2 * nonzero0 + 3 && max_change > 5.0;
}

}  // namespace posemap::motion
