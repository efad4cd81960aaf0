// Clips that train together, read from files and folders: every .bvh under a
// folder (recursively, in path order), kept when it has the first clip's rig
// and frame time.  `posemap train`, the quality bench and its tests read
// their training clips through here.
#pragma once

#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include "motion/bvh.h"

namespace posemap::motion {

// Told of each folder entry left out, and why ("another rig than walk (...)",
// "a FIFO (named pipe), not a file", "unreadable (...)").
using SkipNote = std::function<void(const std::filesystem::path& file, const std::string& why)>;

// Files are read as given (a bad one throws Error); a folder's .bvh entries
// that are no regular file, do not read, or have another rig or frame time
// than the first clip are skipped and told to `skip`.  Throws Error for a
// folder without .bvh files, one that cannot be listed, or when no clip is
// left.
std::vector<Clip> read_training_clips(const std::vector<std::filesystem::path>& inputs, const SkipNote& skip);

}  // namespace posemap::motion
