#include "base/npy.h"

#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <fstream>
#include <limits>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "base/atomic_file.h"
#include "base/error.h"

namespace posemap::npy {
namespace {

// Reads exactly n bytes (short only at the end of the file: Error).
void read_exactly(int fd, const std::string& path, char* out, std::size_t n) {
  while (n > 0) {
    const ssize_t got = ::read(fd, out, n);
    if (got < 0 && (errno == EINTR || errno == EAGAIN)) continue;
    if (got < 0) fail("cannot read {}: {}", path, std::strerror(errno));
    if (got == 0) fail("{}: the file ends before its data does (cut short?)", path);
    out += got;
    n -= static_cast<std::size_t>(got);
  }
}

struct Header {
  bool fortran = false;
  long long rows = 0, cols = 0;
  std::uintmax_t data_offset = 0;
};

// The header's Python dict, e.g. {'descr': '<f8', 'fortran_order': False, 'shape': (3, 4), }.
// Where the value of 'key' starts in a .npy header dict ("{'descr': '<f8',
// ...}"), or npos.  Parsed by hand: <regex> draws false -Wmaybe-uninitialized
// errors from g++ 12 in the sanitizer build.
std::size_t value_of(const std::string& dict, std::string_view key) {
  const std::string quoted = "'" + std::string(key) + "'";
  std::size_t at = dict.find(quoted);
  if (at == std::string::npos) return at;
  at += quoted.size();
  while (at < dict.size() && std::isspace(static_cast<unsigned char>(dict[at]))) ++at;
  if (at >= dict.size() || dict[at] != ':') return std::string::npos;
  ++at;
  while (at < dict.size() && std::isspace(static_cast<unsigned char>(dict[at]))) ++at;
  return at;
}

// The text between `open` at `at` and the next `close`, or nullopt.
std::optional<std::string> enclosed(const std::string& dict, std::size_t at, char open, char close) {
  if (at == std::string::npos || at >= dict.size() || dict[at] != open) return std::nullopt;
  const std::size_t end = dict.find(close, at + 1);
  if (end == std::string::npos) return std::nullopt;
  return dict.substr(at + 1, end - at - 1);
}

std::string trimmed(std::string_view t) {
  while (!t.empty() && std::isspace(static_cast<unsigned char>(t.front()))) t.remove_prefix(1);
  while (!t.empty() && std::isspace(static_cast<unsigned char>(t.back()))) t.remove_suffix(1);
  return std::string(t);
}

Header parse_header(const std::string& dict, const std::string& path) {
  Header h;
  const std::optional<std::string> descr = enclosed(dict, value_of(dict, "descr"), '\'', '\'');
  if (!descr) fail("{}: a .npy header without 'descr'", path);
  if (*descr != "<f8" && *descr != "=f8")
    fail("{}: holds '{}' numbers; --matrix reads float64 ('<f8', little-endian): save it with "
         "numpy.save(path, a.astype('<f8'))", path, *descr);
  const std::size_t fo = value_of(dict, "fortran_order");
  if (fo != std::string::npos && dict.compare(fo, 4, "True") == 0) h.fortran = true;
  else if (fo != std::string::npos && dict.compare(fo, 5, "False") == 0) h.fortran = false;
  else fail("{}: a .npy header without 'fortran_order'", path);
  const std::optional<std::string> shape = enclosed(dict, value_of(dict, "shape"), '(', ')');
  if (!shape) fail("{}: a .npy header without 'shape'", path);
  // "(R, C)": numbers of 1-18 digits separated by commas (a trailing comma allowed).
  std::vector<long long> dims;
  bool bad = false;
  std::size_t from = 0;
  while (from <= shape->size()) {
    std::size_t comma = shape->find(',', from);
    if (comma == std::string::npos) comma = shape->size();
    const std::string item = trimmed(std::string_view(*shape).substr(from, comma - from));
    if (!item.empty()) {
      if (item.size() > 18 || !std::all_of(item.begin(), item.end(), [](char c) { return c >= '0' && c <= '9'; }))
        bad = true;
      else
        dims.push_back(std::stoll(item));
    } else if (comma < shape->size()) {
      bad = true;  // ",," or a leading comma
    }
    from = comma + 1;
  }
  if (bad || dims.size() != 2)
    fail("{}: an array of shape ({}); --matrix reads a 2-D array (rows × columns)", path, *shape);
  h.rows = dims[0];
  h.cols = dims[1];
  if (h.rows < 1 || h.cols < 1) fail("{}: an empty array ({} × {}); no numbers to train on", path, h.rows, h.cols);
  return h;
}

Header read_header(int fd, const std::string& path, std::uintmax_t size) {
  char pre[12];
  if (size < 10) fail("{}: too short for a .npy file ({} bytes)", path, size);
  read_exactly(fd, path, pre, 8);
  if (std::memcmp(pre, "\x93NUMPY", 6) != 0) fail("{}: not a .npy file (no \\x93NUMPY at its start)", path);
  const int major = static_cast<unsigned char>(pre[6]);
  if (major < 1 || major > 3) fail("{}: .npy format version {} (this posemap reads 1 to 3)", path, major);
  const int len_bytes = major == 1 ? 2 : 4;
  read_exactly(fd, path, pre + 8, static_cast<std::size_t>(len_bytes));
  std::uintmax_t len = 0;
  for (int k = len_bytes - 1; k >= 0; --k) len = (len << 8) | static_cast<unsigned char>(pre[8 + k]);
  if (8 + len_bytes + len > size || len > (1u << 20)) fail("{}: a .npy header longer than the file", path);
  std::string dict(len, '\0');
  read_exactly(fd, path, dict.data(), dict.size());
  Header h = parse_header(dict, path);
  h.data_offset = 8 + static_cast<std::uintmax_t>(len_bytes) + len;
  return h;
}

}  // namespace

bool looks_like_npy(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  char magic[6] = {};
  return in.read(magic, 6) && std::memcmp(magic, "\x93NUMPY", 6) == 0;
}

Eigen::MatrixXd read_matrix(const std::filesystem::path& path, const std::function<void(long long, long long)>& check) {
  const std::string name = path.string();
  std::uintmax_t size = 0;
  // No byte cap: the rows are known (and checked) before anything is allocated.
  const int fd = open_input(path, size, std::numeric_limits<std::uintmax_t>::max());
  Eigen::MatrixXd out;
  try {
    const Header h = read_header(fd, name, size);
    const double bytes = 8.0 * static_cast<double>(h.rows) * static_cast<double>(h.cols);
    if (bytes != static_cast<double>(size - h.data_offset))
      fail("{}: {} bytes of data for a {} × {} float64 array of {:.0f} bytes (cut short, or not what numpy.save wrote)",
           name, size - h.data_offset, h.rows, h.cols, bytes);
    check(h.rows, h.cols);
    out.resize(h.rows, h.cols);
    if (h.fortran) {
      read_exactly(fd, name, reinterpret_cast<char*>(out.data()), static_cast<std::size_t>(out.size()) * 8);
    } else {
      // Row-major: blocks of rows (about 8 MiB), each scattered into its columns.
      const Eigen::Index block = std::max<Eigen::Index>(1, (Eigen::Index{1} << 20) / h.cols);
      Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> buf;
      for (Eigen::Index r0 = 0; r0 < h.rows; r0 += block) {
        const Eigen::Index n = std::min<Eigen::Index>(block, h.rows - r0);
        buf.resize(n, h.cols);
        read_exactly(fd, name, reinterpret_cast<char*>(buf.data()), static_cast<std::size_t>(buf.size()) * 8);
        out.middleRows(r0, n) = buf;
      }
    }
  } catch (...) {
    ::close(fd);
    throw;
  }
  ::close(fd);
  // As the text reader: NaN or inf is no data.
  for (Eigen::Index c = 0; c < out.cols(); ++c)
    for (Eigen::Index r = 0; r < out.rows(); ++r)
      if (!std::isfinite(out(r, c)))
        fail("{}: row {} column {} holds {}, not a finite number", name, r + 1, c + 1, out(r, c));
  return out;
}

}  // namespace posemap::npy
