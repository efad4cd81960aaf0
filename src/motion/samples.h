// Built-in sample motions, generated procedurally so posemap runs on a fresh
// clone with no motion-capture data: a walk, a jump down from a ledge and a
// ladder climb (the paper's three clips), on an 18-joint, 57-channel skeleton
// modelled on the misc/sprint.bvh rig (root X/Y/Z position + 18 × 3 Euler
// angles, ZXY order), in centimetres, Y up, facing +Z, 30 frames/s.
// Deterministic: the same numbers on every run and machine.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "motion/skeleton.h"

namespace posemap::motion {

Skeleton sample_skeleton();

Clip sample_walk();          // "walk": 3 gait cycles, feet planted, arms swing opposite
Clip sample_jump_down();     // "jump_down": stand on a 60 cm ledge, crouch, leap, land, recover
Clip sample_climb_ladder();  // "climb_ladder": hand over hand and foot on rung, 120 cm up

// The three clips in this order: walk, jump_down, climb_ladder.
std::vector<Clip> sample_clips();

// File names under samples/ ("walk.bvh", ...), in the order of sample_clips().
std::vector<std::string> sample_file_names();

// The committed samples: reads DIR/<name>.bvh for each sample; when `dir` is
// empty or a file is missing, that clip is generated in memory instead.
// `generated` (optional) receives how many were generated.
std::vector<Clip> load_samples(const std::filesystem::path& dir, int* generated = nullptr);

}  // namespace posemap::motion
