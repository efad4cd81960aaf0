// A clip as binary glTF 2.0 (.glb; `posemap export`, the studio's glTF
// download): one node per joint (End Sites included) with the rest pose's
// translations, the joints as a skin, an animation with a rotation channel
// per joint and a translation channel per joint whose translation moves
// (the root), and a mesh of bone shapes (an octahedron per bone, rigid on
// its parent joint) so any viewer shows the figure.  Positions stay in the
// file's units and axes; times are frame × frame time.
//
// Written directly rather than with tinygltf: a GLB is a 12-byte header, a
// JSON chunk and a binary chunk; writing it takes a page of code, and
// tinygltf (not installed by default) would compile its 7,000-line
// implementation, with image decoders the export never uses, into the
// program.  Local transforms come from posemap's own FK (world rotations
// and positions, made local to the parent), so any viewer's FK of the file
// gives the joint positions `posemap fk` gives for the BVH.
#pragma once

#include <filesystem>
#include <string>

#include "motion/skeleton.h"

namespace posemap::app {

std::string clip_to_glb(const motion::Clip& clip);

// True for a path ending in .glb (any case): commands that write a clip
// (export, synth) write binary glTF there.
bool is_glb_path(const std::filesystem::path& path);

}  // namespace posemap::app
