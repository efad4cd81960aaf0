// Foot lock and floor clamp on a clip: while a foot is in
// contact its ankle stays where the contact began (ground-plane position; the
// height as the clip has it), with smooth blends in and out of each lock; no
// foot point goes below the floor.  Each leg is moved by an analytic
// two-bone IK (hip and knee rotations; the ankle keeps its world orientation,
// so the whole foot follows the ankle), and only when a leg cannot reach is
// the root lifted.  Rotations change, OFFSETs and the skeleton stay: the
// result is a BVH on the same skeleton.
#pragma once

#include <Eigen/Core>

#include <vector>

#include "motion/metrics.h"
#include "motion/skeleton.h"

namespace posemap::motion {

// Hip at `hip`, knee at `knee`, ankle at `ankle`; the new knee and ankle
// positions that put the ankle at `target` (or as close as the bone lengths
// allow), with the knee on the side of the hip-target line where it is,
// pulled by a tenth of the leg's length towards `pole` (a direction from the
// hip-ankle line to the knee), so a nearly straight knee bends towards the
// pole and never flips with the sign of a tiny offset.  The knee stays at
// kMaxKneeDegrees or below unless it started straighter.  Returns false when
// the target is out of reach (the ankle then stops short of it on the line
// from the hip).
// The knee's largest angle (180° = straight) the IK bends it to, unless the
// pose it starts from is straighter.
inline constexpr double kMaxKneeDegrees = 175.0;

bool two_bone_ik(const Eigen::Vector3d& hip, const Eigen::Vector3d& knee, const Eigen::Vector3d& ankle,
                 const Eigen::Vector3d& target, const Eigen::Vector3d& pole, Eigen::Vector3d& new_knee,
                 Eigen::Vector3d& new_ankle);

struct FootLockOptions {
  bool lock = true;            // lock feet in contact
  bool clamp = true;           // no foot point below the floor
  // The frames the clamp applies to (empty: every frame).  A clip whose
  // captured floor is not flat (a jump down from a box) keeps its played
  // frames as captured and is clamped only where it was blended.
  std::vector<bool> clamp_frames;
  double blend_seconds = 0.15; // shortest blend in and out of a lock
  // Frames whose pose the lock must leave as it is (a synthesis's keys,
  // method.md §6.5 "Keys keep their pose"): a lock that holds a foot across
  // one of them holds it where the key has it, and every correction fades to
  // zero there at no more than one leg length per second.  Sorted or not.
  std::vector<int> pinned;
};

struct FootLockReport {
  int locked_frames = 0;              // frame × leg pairs with a lock weight of 1
  int unreachable = 0;                // frame × leg pairs where the IK stopped short
  double root_lift_max = 0.0;         // units the root was lifted, max
  std::vector<double> frame_change;   // per frame: largest joint displacement (units)
};

// The root's ground-plane travel taken from the feet in contact (method.md
// §6.5): from each frame to the next where some foot is in contact at both,
// the root is shifted so those feet's ankles keep their ground-plane
// position (their mean step is taken off the root); elsewhere the root keeps
// its own travel.  Only the root's position channels change.  Returns the
// largest shift (units) from the clip's own root path.
double anchor_root_to_contacts(Clip& clip, const Figure& figure, const std::vector<std::vector<bool>>& contact);

// contact[leg][frame] (legs as in `figure`).  Throws Error when a leg joint
// lacks three rotation channels.
FootLockReport apply_foot_lock(Clip& clip, const Figure& figure, double floor,
                               const std::vector<std::vector<bool>>& contact, const FootLockOptions& options = {});

}  // namespace posemap::motion
