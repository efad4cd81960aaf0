#include "motion/dataset.h"

#include <fmt/format.h>

#include <charconv>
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

}  // namespace

Dataset build_dataset(const std::vector<Clip>& clips, const DatasetOptions& options) {
  if (clips.empty()) fail("a dataset needs at least one clip");
  if (options.every < 1) fail("dataset option 'every' must be at least 1 (got {})", options.every);
  if (options.selections.size() > clips.size())
    fail("{} frame ranges given for {} clips", options.selections.size(), clips.size());

  const Clip& first = clips.front();
  const Skeleton& reference = options.reference ? *options.reference : first.skeleton;
  const std::string ref_label =
      options.reference ? fmt::format("the reference skeleton{}", options.reference_name.empty() ? std::string()
                                                                     : fmt::format(" ({})", options.reference_name))
                        : fmt::format("the skeleton of {}", clip_label(first, 0));
  Dataset data;
  // Clips on the reference: the given ones where nothing differs, else retargeted copies.
  std::vector<Clip> retargeted(clips.size());
  std::vector<const Clip*> on_ref(clips.size());
  for (size_t i = 0; i < clips.size(); ++i) {
    on_ref[i] = &clips[i];
    if (!options.reference && i == 0) continue;
    JointMatch match;
    std::string diff = match_skeleton(reference, clips[i].skeleton, options.joint_map, match);
    if (!diff.empty()) {
      if (options.reference)
        fail("{} cannot be put on {}: {}", clip_label(clips[i], i), ref_label, diff);
      fail("{} does not share the skeleton of {}: {}", clip_label(clips[i], i), clip_label(first, 0), diff);
    }
    if (match.identical) continue;
    RetargetReport rep;
    retargeted[i] = retarget_clip(clips[i], reference, match, &rep);
    on_ref[i] = &retargeted[i];
    std::string note = fmt::format("{} retargeted to {}", clip_label(clips[i], i), ref_label);
    std::vector<std::string> what;
    if (rep.offsets_changed > 0)
      what.push_back(fmt::format("{} OFFSETs differ (largest: {})", rep.offsets_changed, rep.largest_change));
    if (std::abs(rep.scale - 1.0) > 1e-9)
      what.push_back(fmt::format("rotations kept, translations scaled by {:.4f} (leg length {:.4g} → {:.4g})",
                                 rep.scale, rep.leg_clip, rep.leg_reference));
    auto names = [](const std::vector<std::pair<std::string, std::string>>& v) {
      std::string out;
      for (size_t k = 0; k < v.size() && k < 6; ++k)
        out += fmt::format("{}{} → {}", out.empty() ? "" : ", ", v[k].first, v[k].second);
      if (v.size() > 6) out += fmt::format(" and {} more", v.size() - 6);
      return out;
    };
    if (!match.by_place.empty())
      what.push_back(fmt::format("{} joints of other names matched by their place in the tree and channels: {}",
                                 match.by_place.size(), names(match.by_place)));
    if (!match.by_map.empty())
      what.push_back(fmt::format("{} joints renamed by the joint map: {}", match.by_map.size(), names(match.by_map)));
    if (what.empty()) what.push_back("joints reordered");
    for (const auto& w : what) note += "; " + w;
    data.notes.push_back(std::move(note));
  }
  for (size_t i = 1; i < clips.size(); ++i) {
    // Rows of one dataset are equally spaced in time; mixing rates would make
    // every velocity and tempo wrong.
    double a = first.frame_time, b = clips[i].frame_time;
    if (std::abs(a - b) > 1e-4 * std::max(std::abs(a), std::abs(b)))
      fail("{} has frame time {} s but {} has {} s; resample the clips to one rate first", clip_label(clips[i], i), b,
           clip_label(first, 0), a);
  }

  data.skeleton = reference;
  data.frame_time = first.frame_time * options.every;
  int total = 0;
  std::vector<std::pair<int, int>> picked;  // (first source frame, rows) per clip
  for (size_t i = 0; i < clips.size(); ++i) {
    const Clip& clip = *on_ref[i];
    if (clip.frames.cols() != clip.skeleton.channel_count)
      fail("{} has {} values per frame but its skeleton declares {} channels", clip_label(clip, i),
           clip.frames.cols(), clip.skeleton.channel_count);
    int skip = (options.drop_tpose && clip.frame_count() > 1 && first_frame_is_tpose(clip)) ? 1 : 0;
    int available = clip.frame_count() - skip;
    if (available <= 0) fail("{} has no frames{}", clip_label(clip, i), skip ? " besides its T-pose frame" : "");
    ClipSelection sel;
    if (i < options.selections.size() && options.selections[i]) sel = *options.selections[i];
    const auto [begin, end] = resolve_frame_range(
        sel, available, clip_label(clip, i) + (skip ? " (after dropping the T-pose first frame)" : ""));
    int rows = (end - begin + options.every - 1) / options.every;
    picked.emplace_back(skip + begin, rows);
    total += rows;
  }

  data.frames.resize(total, reference.channel_count);
  int row = 0;
  for (size_t i = 0; i < clips.size(); ++i) {
    auto [src, rows] = picked[i];
    Segment seg;
    seg.name = clips[i].name;
    seg.first_row = row;
    seg.rows = rows;
    seg.source_first_frame = src;
    seg.step = options.every;
    for (int r = 0; r < rows; ++r) data.frames.row(row + r) = on_ref[i]->frames.row(src + r * options.every);
    row += rows;
    data.segments.push_back(std::move(seg));
  }
  return data;
}

ClipSelection parse_frame_range(std::string_view text) {
  const std::size_t colon = text.find(':');
  if (colon == std::string_view::npos || text.find(':', colon + 1) != std::string_view::npos)
    fail("frame range '{}': expected A:B (first frame, end frame excluded; either may be empty, negative counts "
         "from the end)",
         text);
  const auto number = [&](std::string_view s) {
    int v = 0;
    const auto [p, ec] = std::from_chars(s.data(), s.data() + s.size(), v);
    if (ec != std::errc() || p != s.data() + s.size())
      fail("frame range '{}': '{}' is not a whole number", text, s);
    return v;
  };
  ClipSelection s;
  if (colon > 0) s.begin = number(text.substr(0, colon));
  if (colon + 1 < text.size()) s.end = number(text.substr(colon + 1));
  return s;
}

std::pair<int, int> resolve_frame_range(const ClipSelection& s, int count, std::string_view what) {
  const long long first = s.begin < 0 ? static_cast<long long>(count) + s.begin : s.begin;
  const long long last = !s.end ? count : *s.end < 0 ? static_cast<long long>(count) + *s.end : *s.end;
  if (first < 0 || first >= count || last <= first || last > count)
    fail("{}: frame range {}:{} is empty or outside its {} frames (0 to {})", what, s.begin,
         s.end ? std::to_string(*s.end) : std::string(), count, count - 1);
  return {static_cast<int>(first), static_cast<int>(last)};
}

}  // namespace posemap::motion
