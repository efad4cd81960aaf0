// What `posemap train` reads (cmd_train.cpp): a numeric matrix (--matrix),
// streamed with a memory estimate from its first rows, and BVH clips given
// as files or folders.
#pragma once

#include <Eigen/Core>

#include <functional>
#include <string>
#include <vector>

#include "motion/bvh.h"

namespace posemap::app {

// Whitespace- or comma-separated numbers, one row per line; blank lines and
// lines starting with '#' are skipped.  The file is read in blocks, never
// whole: once its first rows are read, `check(rows, cols)` is called with
// the rows the file's size implies (it throws Error when training them would
// not fit), before the rest is read.  Throws Error naming the file and line.
// A NumPy .npy file (2-D float64, C or Fortran order; base/npy.h) is read
// as such, told by its first bytes, its rows checked from its header.
Eigen::MatrixXd read_matrix(const std::string& path, const std::function<void(long long, long long)>& check);

// The inputs: BVH files, and every .bvh under a folder (recursively, in path
// order).  A folder's entry that cannot be read (a FIFO, a device, a link
// loop), has another rig or frame rate than the first is skipped with a
// warning naming it; a file named on the command line must read.
std::vector<motion::Clip> read_clips(const std::vector<std::string>& inputs);

}  // namespace posemap::app
