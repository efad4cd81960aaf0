// A dataset: several clips on one skeleton, trimmed and subsampled, stacked
// into one frame matrix with the segment boundaries kept (method.md §2).
#pragma once

#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "motion/retarget.h"
#include "motion/skeleton.h"

namespace posemap::motion {

// Frames [begin, end) of a clip, 0-based after any T-pose frame is dropped;
// a negative number counts from the end (-1: the last frame), as in
// Python's slices; no end: to the end.
struct ClipSelection {
  int begin = 0;
  std::optional<int> end;
};

// "A:B", the frame-range text of every command (`--frames`): either side
// may be empty, negatives count from the end.  Throws Error naming the text.
ClipSelection parse_frame_range(std::string_view text);
// [first, last) of `s` within `count` frames; throws Error naming `what`
// when it is empty or outside them.
std::pair<int, int> resolve_frame_range(const ClipSelection& s, int count, std::string_view what);

struct DatasetOptions {
  int every = 1;                      // keep every K-th frame
  bool drop_tpose = true;             // drop a detected T-pose first frame
  std::vector<std::optional<ClipSelection>> selections;  // per clip, by index
  // The skeleton every clip is retargeted to (motion/retarget.h); none: the
  // first clip's.  `reference_name` names it in messages.
  std::optional<Skeleton> reference;
  std::string reference_name;
  JointMap joint_map;  // clip joint names → reference names (--joint-map)
};

struct Segment {
  std::string name;       // clip name (file stem)
  int first_row = 0;      // first row in Dataset::frames
  int rows = 0;
  int source_first_frame = 0;  // frame index in the clip file of the first row
  int step = 1;                // frames of the source between two rows
};

struct Dataset {
  Skeleton skeleton;
  double frame_time = 1.0 / 30.0;  // of the rows: the clips' frame time × every
  std::vector<Segment> segments;
  FrameMatrix frames;  // all rows of all segments, in order
  // What was retargeted or matched, one sentence per clip that needed it.
  std::vector<std::string> notes;

  int rows() const { return static_cast<int>(frames.rows()); }
};

// Clips of other performers (other OFFSETs, joint names matched by place or
// by the joint map) are retargeted onto the reference (see retarget.h) and
// say so in Dataset::notes.  Throws posemap::Error naming the first
// difference of a skeleton that cannot be matched.
Dataset build_dataset(const std::vector<Clip>& clips, const DatasetOptions& options = {});

}  // namespace posemap::motion
