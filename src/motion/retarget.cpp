#include "motion/retarget.h"

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>

#include "base/atomic_file.h"
#include "base/error.h"
#include "base/json_fields.h"
#include "motion/fk.h"

namespace posemap::motion {
namespace {

std::string channel_list(const Joint& j) {
  std::string s;
  for (Channel c : j.channels) s += (s.empty() ? "" : " ") + std::string(channel_name(c));
  return s.empty() ? std::string("none") : s;
}

std::string name_of(const Skeleton& s, int j) {
  return j < 0 ? std::string("none (a root)") : fmt::format("'{}'", s.joints[static_cast<size_t>(j)].name);
}

bool varies(const FrameMatrix& f, int col) {
  auto c = f.col(col);
  return c.size() > 0 && c.maxCoeff() - c.minCoeff() > 1e-9 * std::max(1.0, c.cwiseAbs().maxCoeff());
}

bool has_varying_position(const Joint& j, const FrameMatrix& f) {
  for (size_t k = 0; k < j.channels.size(); ++k)
    if (is_position(j.channels[k]) && varies(f, j.first_channel + static_cast<int>(k))) return true;
  return false;
}

// The joint that carries the body's travel: the first with moving position
// channels, descending while it has one child that moves too (a Bandai
// joint_Root with the sway in Hips), as the encoding does.
int moving_root(const Skeleton& s, const FrameMatrix& f) {
  int root = -1;
  for (size_t j = 0; j < s.joints.size() && root < 0; ++j)
    if (has_varying_position(s.joints[j], f)) root = static_cast<int>(j);
  while (root >= 0) {
    const int only = s.only_child(root);
    if (only < 0 || !has_varying_position(s.joints[static_cast<size_t>(only)], f)) break;
    root = only;
  }
  return root < 0 ? 0 : root;
}

}  // namespace

JointMap load_joint_map(const std::filesystem::path& path) {
  const nlohmann::json j = json_fields::read_json_file(path);
  if (!j.is_object()) fail("{}: expected an object {{\"clip joint name\": \"reference joint name\", ...}}", path.string());
  JointMap map;
  for (const auto& [key, value] : j.items()) {
    if (!value.is_string()) fail("{}: entry '{}' must be a joint name (a string)", path.string(), key);
    map[key] = value.get<std::string>();
  }
  return map;
}

std::string match_skeleton(const Skeleton& ref, const Skeleton& clip, const JointMap& map, JointMatch& match) {
  match = {};
  const size_t n = clip.joints.size();
  match.to_reference.assign(n, -1);
  std::vector<char> used(ref.joints.size(), 0);
  bool identical = n == ref.joints.size();
  for (size_t i = 0; i < n; ++i) {
    const Joint& cj = clip.joints[i];
    const int want_parent = cj.parent < 0 ? -1 : match.to_reference[static_cast<size_t>(cj.parent)];
    auto mapped = map.find(cj.name);
    const std::string& want = mapped != map.end() ? mapped->second : cj.name;
    int r = -1;
    if (cj.end_site && mapped == map.end()) {
      // End Sites are named after their joint: match them by parent, in order.
      for (size_t k = 0; k < ref.joints.size() && r < 0; ++k)
        if (!used[k] && ref.joints[k].end_site && ref.joints[k].parent == want_parent) r = static_cast<int>(k);
    } else {
      r = ref.find(want);
      if (r >= 0 && used[static_cast<size_t>(r)]) r = -1;
      if (mapped != map.end() && r < 0)
        return fmt::format("the joint map renames '{}' to '{}', which the reference skeleton {}", cj.name, want,
                           ref.find(want) < 0 ? "lacks" : "already matched to another joint");
      if (r >= 0 && mapped != map.end() && want != cj.name) match.by_map.emplace_back(cj.name, want);
    }
    if (r < 0 && i < ref.joints.size() && !used[i]) {
      // Same place in the tree: same index, parent and kind.
      const Joint& rj = ref.joints[i];
      if (rj.end_site == cj.end_site && rj.parent == want_parent) {
        r = static_cast<int>(i);
        if (!cj.end_site) match.by_place.emplace_back(cj.name, rj.name);
      }
    }
    if (r < 0) {
      if (i >= ref.joints.size())
        return fmt::format("it has {} joints instead of {}; the first extra one is '{}'", n, ref.joints.size(),
                           cj.name);
      return fmt::format("joint {} '{}' has no counterpart: the reference has no joint of that name, and its "
                         "joint {} {} sits elsewhere in the tree (parent {} instead of {})",
                         i, cj.name, i, name_of(ref, static_cast<int>(i)), name_of(ref, ref.joints[i].parent),
                         want_parent < 0 ? std::string("none (a root)") : name_of(ref, want_parent));
    }
    const Joint& rj = ref.joints[static_cast<size_t>(r)];
    if (rj.parent != want_parent)
      return fmt::format("joint '{}' has parent {} but the reference's {} has parent {}", cj.name,
                         name_of(clip, cj.parent), name_of(ref, r), name_of(ref, rj.parent));
    if (rj.end_site != cj.end_site)
      return fmt::format("joint '{}' is {}an End Site here but {}in the reference", cj.name, cj.end_site ? "" : "not ",
                         rj.end_site ? "" : "not ");
    if (rj.channels != cj.channels)
      return fmt::format("joint '{}' has channels [{}] instead of [{}]", cj.name, channel_list(cj), channel_list(rj));
    used[static_cast<size_t>(r)] = 1;
    match.to_reference[i] = r;
    if (r != static_cast<int>(i) || rj.name != cj.name) identical = false;
    // Offsets written by different tools differ in the last digits.
    for (int k = 0; k < 3; ++k)
      if (std::abs(rj.offset[k] - cj.offset[k]) > 1e-6 * std::max(1.0, std::abs(rj.offset[k]))) identical = false;
  }
  if (n < ref.joints.size()) {
    for (size_t k = 0; k < ref.joints.size(); ++k)
      if (!used[k])
        return fmt::format("it has {} joints instead of {}; joint '{}' is missing", n, ref.joints.size(),
                           ref.joints[k].name);
  }
  if (ref.position_reading != clip.position_reading)
    return fmt::format("its position channels are read as {} instead of {}",
                       clip.position_reading == PositionReading::Add ? "add" : "replace",
                       ref.position_reading == PositionReading::Add ? "add" : "replace");
  match.identical = identical;
  return {};
}

double leg_length(const Skeleton& s, const FrameMatrix& frames) {
  if (frames.rows() == 0) return 0.0;
  const int root = moving_root(s, frames);
  // The body: the moving root and the joints below it, not a still joint
  // above it (Bandai's joint_Root stays at the origin while Hips walks 4.5 m
  // away from it in dataset-1_walk_old_001; counted, its distance took the
  // up axis and the leg length, and that clip was scaled by 24.6).
  const std::vector<int> body = s.subtree(root);
  const Eigen::Index step = std::max<Eigen::Index>(1, frames.rows() / 200);
  std::vector<std::vector<Eigen::Vector3d>> poses;
  WorldPose pose;
  Eigen::Vector3d extent = Eigen::Vector3d::Zero();
  for (Eigen::Index r = 0; r < frames.rows(); r += step) {
    forward_kinematics(s, frames.row(r).data(), pose);
    Eigen::Vector3d lo = pose.position[static_cast<size_t>(root)], hi = lo;
    for (int j : body) {
      lo = lo.cwiseMin(pose.position[static_cast<size_t>(j)]);
      hi = hi.cwiseMax(pose.position[static_cast<size_t>(j)]);
    }
    extent += hi - lo;
    poses.push_back(pose.position);
  }
  int up = 0;
  extent.maxCoeff(&up);
  std::vector<double> legs;
  for (const auto& p : poses) {
    double lowest = p[static_cast<size_t>(root)][up];
    for (int j : body) lowest = std::min(lowest, p[static_cast<size_t>(j)][up]);
    legs.push_back(p[static_cast<size_t>(root)][up] - lowest);
  }
  std::nth_element(legs.begin(), legs.begin() + static_cast<std::ptrdiff_t>(legs.size() / 2), legs.end());
  return legs[legs.size() / 2];
}

Clip retarget_clip(const Clip& clip, const Skeleton& ref, const JointMatch& match, RetargetReport* report) {
  Clip out;
  out.name = clip.name;
  out.source_path = clip.source_path;
  out.frame_time = clip.frame_time;
  out.skeleton = ref;
  const bool replace = ref.position_reading == PositionReading::Replace;
  auto build = [&](double scale) {
    out.frames.resize(clip.frames.rows(), ref.channel_count);
    for (size_t i = 0; i < clip.skeleton.joints.size(); ++i) {
      const Joint& cj = clip.skeleton.joints[i];
      const Joint& rj = ref.joints[static_cast<size_t>(match.to_reference[i])];
      for (size_t k = 0; k < cj.channels.size(); ++k) {
        auto src = clip.frames.col(cj.first_channel + static_cast<int>(k));
        auto dst = out.frames.col(rj.first_channel + static_cast<int>(k));
        if (is_rotation(cj.channels[k])) {
          dst = src;
        } else {
          int a = channel_axis(cj.channels[k]);
          if (replace)
            dst = (rj.offset[a] + scale * (src.array() - cj.offset[a])).matrix();
          else
            dst = scale * src;
        }
      }
    }
  };
  build(1.0);
  const double leg_ref = leg_length(ref, out.frames);
  const double leg_clip = leg_length(clip.skeleton, clip.frames);
  const double scale = leg_clip > 0 && leg_ref > 0 ? leg_ref / leg_clip : 1.0;
  build(scale);
  if (report) {
    *report = {};
    report->scale = scale;
    report->leg_clip = leg_clip;
    report->leg_reference = leg_ref;
    double worst = -1;
    for (size_t i = 0; i < clip.skeleton.joints.size(); ++i) {
      const Joint& cj = clip.skeleton.joints[i];
      const Joint& rj = ref.joints[static_cast<size_t>(match.to_reference[i])];
      double d = (rj.offset - cj.offset).norm();
      if (d <= 1e-6 * std::max(1.0, rj.offset.norm())) continue;
      ++report->offsets_changed;
      if (d > worst) {
        worst = d;
        report->largest_change = fmt::format("'{}' {:.4g} → {:.4g}", cj.name, cj.offset.norm(), rj.offset.norm());
      }
    }
  }
  return out;
}

}  // namespace posemap::motion
