// Edits of a generated motion for its download: a frame
// range kept (trim: in and out frames), and "in place", the motion root's
// travel over the ground removed (its ground-plane position channels held
// at the first kept frame's values; its height and every rotation stay).
#pragma once

#include <vector>

#include "motion/skeleton.h"
#include "synth/synth.h"

namespace posemap::app {

struct DownloadEdit {
  int in = 0;             // first frame kept (0-based)
  int out = -1;           // last frame kept, inclusive; -1: the last
  bool in_place = false;  // remove the root's ground travel
  int up_axis = 1;        // the vertical axis (0 x, 1 y, 2 z): kept moving
};

// The motion root: the first joint with a position channel on a ground axis
// (the hips, or Bandai's joint_Root's child); -1 when there is none.
int travelling_joint(const motion::Skeleton& skeleton, int up_axis);

// Throws Error naming the range when in/out are outside the clip or out < in.
motion::Clip edit_for_download(const motion::Clip& clip, const DownloadEdit& edit);

// Holds (the studio's timeline): key k's frame repeated for round(hold[k] /
// frame time) frames after it, so its pose, the root included, stays still
// that long; the frames after it, the keys', jumps' and spans' frame numbers
// move on by as many.  The metrics and retiming figures stay those of the
// motion before its holds.  Returns the frames added per key.
std::vector<int> apply_holds(synth::SynthResult& r, const std::vector<double>& hold_seconds);

}  // namespace posemap::app
