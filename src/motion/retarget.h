// Retargeting clips of several performers onto one reference skeleton
// (docs/formats.md, "Several performers"): the same tree and channels, other
// OFFSETs (bone lengths) and possibly other joint names.
//
// Joints are matched to the reference's by name (after an optional joint map
// from the clip's names to the reference's), else by their place in the tree
// (same index, same parent, same kind) when the name is unknown to the
// reference: CMU releases name one finger joint `LFingers` or
// `LeftHandIndex1`.  Channels must be the same per matched joint; a different
// tree is refused naming the first difference.
//
// The frames keep every rotation value; translations are scaled by the ratio
// of leg lengths s = ℓ_ref / ℓ_clip (the root's height above its lowest
// joint, median over the frames), so a shorter performer's stride becomes the
// reference's and feet stay on the ground:
//   Add:     t' = s·t
//   Replace: t' = o_ref + s·(t − o_clip)      (o: the joint's OFFSET)
#pragma once

#include <filesystem>
#include <map>
#include <string>
#include <vector>

#include "motion/skeleton.h"

namespace posemap::motion {

// Clip joint name → reference joint name.
using JointMap = std::map<std::string, std::string>;

// A JSON object {"clip name": "reference name", ...}; throws Error naming the
// file and entry.
JointMap load_joint_map(const std::filesystem::path& path);

struct JointMatch {
  std::vector<int> to_reference;                          // clip joint → reference joint
  std::vector<std::pair<std::string, std::string>> by_place;  // (clip name, reference name), not End Sites
  std::vector<std::pair<std::string, std::string>> by_map;    // renamed through the joint map
  bool identical = false;  // same names, order and OFFSETs: nothing to do
};

// Empty when `clip` can be put on `reference` (and `match` says how);
// otherwise the first difference in words.
std::string match_skeleton(const Skeleton& reference, const Skeleton& clip, const JointMap& map,
                           JointMatch& match);

struct RetargetReport {
  int offsets_changed = 0;
  std::string largest_change;  // "'LeftLeg' 7.1 → 7.6" (bone length)
  double scale = 1.0;          // s
  double leg_clip = 0.0, leg_reference = 0.0;
};

// `clip` on `reference` by `match` (from match_skeleton).  The clip keeps
// its name, path and frame time.
Clip retarget_clip(const Clip& clip, const Skeleton& reference, const JointMatch& match,
                   RetargetReport* report = nullptr);

// The root's height above the lowest joint, median over (up to 200 of) the
// frames, along the axis the body extends most: the leg length the
// translations are scaled by.
double leg_length(const Skeleton& skeleton, const FrameMatrix& frames);

}  // namespace posemap::motion
