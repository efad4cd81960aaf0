// A NumPy .npy file of one 2-D float64 matrix (`posemap train --matrix
// FILE.npy`): what numpy.save writes, little-endian, C or Fortran order,
// format versions 1 to 3.  Read in blocks straight into the matrix, with no
// 1 GiB input cap: its rows are known from the header before any is read.
#pragma once

#include <Eigen/Core>

#include <filesystem>
#include <functional>

namespace posemap::npy {

// True when the file starts as a .npy file does ("\x93NUMPY").
bool looks_like_npy(const std::filesystem::path& path);

// The matrix; `check(rows, cols)` is called once the header is read, before
// the data is (it throws Error when training them would not fit).  Throws
// Error naming the file for anything else: another dtype ("<f4", ">f8",
// objects), a shape that is not 2-D, a cut file, or a number that is not
// finite (its row and column named).
Eigen::MatrixXd read_matrix(const std::filesystem::path& path, const std::function<void(long long, long long)>& check);

}  // namespace posemap::npy
