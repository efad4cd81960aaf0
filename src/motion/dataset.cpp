#include "motion/dataset.h"

#include <fmt/format.h>

#include <cmath>
#include <string>

#include "base/error.h"
#include "motion/bvh.h"

namespace posemap::motion {
namespace {

std::string clip_label(const Clip& clip, size_t index) {
  std::string label = fmt::format("clip {} '{}'", index, clip.name);
  if (!clip.source_path.empty() && clip.source_path != clip.name) label += fmt::format(" ({})", clip.source_path);
  return label;
}

std::string channel_list(const Joint& j) {
  std::string s;
  for (Channel c : j.channels) {
    if (!s.empty()) s += ' ';
    s += channel_name(c);
  }
  return s.empty() ? std::string("none") : s;
}

std::string joint_label(const Skeleton& s, int index) {
  if (index < 0) return "none (a root)";
  return fmt::format("'{}'", s.joints[static_cast<size_t>(index)].name);
}

// Empty when the skeletons match; otherwise the first difference in words.
std::string first_difference(const Skeleton& a, const Skeleton& b) {
  size_t n = std::min(a.joints.size(), b.joints.size());
  for (size_t i = 0; i < n; ++i) {
    const Joint& ja = a.joints[i];
    const Joint& jb = b.joints[i];
    if (ja.name != jb.name)
      return fmt::format("joint {} is named '{}' instead of '{}'", i, jb.name, ja.name);
    if (ja.end_site != jb.end_site)
      return fmt::format("joint {} '{}' is {}an End Site here but {}in the first clip", i, ja.name,
                         jb.end_site ? "" : "not ", ja.end_site ? "" : "not ");
    if (ja.parent != jb.parent)
      return fmt::format("joint '{}' has parent {} instead of {}", ja.name, joint_label(b, jb.parent),
                         joint_label(a, ja.parent));
    if (ja.channels != jb.channels)
      return fmt::format("joint '{}' has channels [{}] instead of [{}]", ja.name, channel_list(jb),
                         channel_list(ja));
    // Offsets written to text by different tools differ in the last digits;
    // anything beyond that is a different skeleton.
    for (int k = 0; k < 3; ++k) {
      double tol = 1e-6 * std::max(1.0, std::abs(ja.offset[k]));
      if (std::abs(ja.offset[k] - jb.offset[k]) > tol)
        return fmt::format("joint '{}' has OFFSET {} {} {} instead of {} {} {}", ja.name, jb.offset.x(),
                           jb.offset.y(), jb.offset.z(), ja.offset.x(), ja.offset.y(), ja.offset.z());
    }
  }
  if (a.joints.size() != b.joints.size()) {
    if (b.joints.size() > n)
      return fmt::format("it has {} joints instead of {}; the first extra one is '{}'", b.joints.size(),
                         a.joints.size(), b.joints[n].name);
    return fmt::format("it has {} joints instead of {}; joint '{}' is missing", b.joints.size(), a.joints.size(),
                       a.joints[n].name);
  }
  if (a.position_reading != b.position_reading)
    return fmt::format("its position channels are read as {} instead of {}",
                       b.position_reading == PositionReading::Add ? "add" : "replace",
                       a.position_reading == PositionReading::Add ? "add" : "replace");
  return {};
}

}  // namespace

std::string skeleton_difference(const Skeleton& a, const Skeleton& b) { return first_difference(a, b); }

Dataset build_dataset(const std::vector<Clip>& clips, const DatasetOptions& options) {
  if (clips.empty()) fail("a dataset needs at least one clip");
  if (options.every < 1) fail("dataset option 'every' must be at least 1 (got {})", options.every);
  if (options.selections.size() > clips.size())
    fail("{} frame ranges given for {} clips", options.selections.size(), clips.size());

  const Clip& first = clips.front();
  for (size_t i = 1; i < clips.size(); ++i) {
    std::string diff = first_difference(first.skeleton, clips[i].skeleton);
    if (!diff.empty())
      fail("{} does not share the skeleton of {}: {}", clip_label(clips[i], i), clip_label(first, 0), diff);
    // Rows of one dataset are equally spaced in time; mixing rates would make
    // every velocity and tempo wrong.
    double a = first.frame_time, b = clips[i].frame_time;
    if (std::abs(a - b) > 1e-4 * std::max(std::abs(a), std::abs(b)))
      fail("{} has frame time {} s but {} has {} s; resample the clips to one rate first", clip_label(clips[i], i), b,
           clip_label(first, 0), a);
  }

  Dataset data;
  data.skeleton = first.skeleton;
  data.frame_time = first.frame_time * options.every;
  int total = 0;
  std::vector<std::pair<int, int>> picked;  // (first source frame, rows) per clip
  for (size_t i = 0; i < clips.size(); ++i) {
    const Clip& clip = clips[i];
    if (clip.frames.cols() != clip.skeleton.channel_count)
      fail("{} has {} values per frame but its skeleton declares {} channels", clip_label(clip, i),
           clip.frames.cols(), clip.skeleton.channel_count);
    int skip = (options.drop_tpose && clip.frame_count() > 1 && first_frame_is_tpose(clip)) ? 1 : 0;
    int available = clip.frame_count() - skip;
    if (available <= 0) fail("{} has no frames{}", clip_label(clip, i), skip ? " besides its T-pose frame" : "");
    ClipSelection sel;
    if (i < options.selections.size() && options.selections[i]) sel = *options.selections[i];
    int end = sel.end < 0 ? available : sel.end;
    if (sel.begin < 0 || sel.begin >= available || end <= sel.begin || end > available)
      fail("{}: frame range {}:{} is outside its {} frames{}", clip_label(clip, i), sel.begin, end, available,
           skip ? " (after dropping the T-pose first frame)" : "");
    int rows = (end - sel.begin + options.every - 1) / options.every;
    picked.emplace_back(skip + sel.begin, rows);
    total += rows;
  }

  data.frames.resize(total, first.skeleton.channel_count);
  int row = 0;
  for (size_t i = 0; i < clips.size(); ++i) {
    auto [src, rows] = picked[i];
    Segment seg;
    seg.name = clips[i].name;
    seg.first_row = row;
    seg.rows = rows;
    seg.source_first_frame = src;
    seg.step = options.every;
    for (int r = 0; r < rows; ++r) data.frames.row(row + r) = clips[i].frames.row(src + r * options.every);
    row += rows;
    data.segments.push_back(std::move(seg));
  }
  return data;
}

}  // namespace posemap::motion
