// The inputs of `posemap train`: a numeric matrix and BVH clips.
#include "app/cmd_train_inputs.h"

#include <fmt/format.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <string_view>

#include "app/cli_options.h"
#include "base/atomic_file.h"
#include "base/error.h"
#include "base/npy.h"
#include "motion/clip_folder.h"

namespace posemap::app {

namespace {

// Rows read before the size of the whole is estimated.
constexpr long long kSampleRows = 64;
// A text line longer than this is no matrix row (it would be read whole).
constexpr std::size_t kMaxLineBytes = std::size_t{16} << 20;

// One line's numbers into `row` (cleared); false for a blank or '#' line.
bool parse_row(std::string& line, const std::string& path, long long line_no, std::vector<double>& row) {
  row.clear();
  for (char& c : line)
    if (c == ',' || c == '\t' || c == ';' || c == '\r') c = ' ';
  auto first = line.find_first_not_of(' ');
  if (first == std::string::npos || line[first] == '#') return false;
  std::size_t pos = first;
  while (pos < line.size()) {
    auto end = line.find(' ', pos);
    if (end == std::string::npos) end = line.size();
    std::string_view tok(line.data() + pos, end - pos);
    if (!tok.empty()) {
      double v = 0;
      auto [p, ec] = std::from_chars(tok.data(), tok.data() + tok.size(), v);
      if (ec != std::errc() || p != tok.data() + tok.size() || !std::isfinite(v))
        fail("{}:{}: '{}' is not a finite number", path, line_no, tok);
      row.push_back(v);
    }
    pos = end + 1;
  }
  return true;
}


}  // namespace

Eigen::MatrixXd read_matrix(const std::string& path, const std::function<void(long long, long long)>& check) {
  // NumPy's binary form, told by its first bytes (base/npy.h); a .npy name
  // without them is refused rather than read as text.
  if (npy::looks_like_npy(path)) return npy::read_matrix(path, check);
  if (std::filesystem::path(path).extension() == ".npy" && std::filesystem::is_regular_file(path))
    fail("{}: not a .npy file (it does not start with \\x93NUMPY); --matrix reads numpy.save's files or text", path);
  std::uintmax_t size = 0;
  const int fd = open_input(path, size);
  std::vector<double> values, row;  // row-major
  long long rows = 0, line_no = 0, cols = 0;
  std::uintmax_t consumed = 0;
  bool checked = false;
  std::string line, pending;
  char buf[1 << 16];
  auto take_line = [&](std::string& l) {
    ++line_no;
    if (!parse_row(l, path, line_no, row)) return;
    if (rows > 0 && static_cast<long long>(row.size()) != cols)
      fail("{}:{}: {} values, but the first row has {}", path, line_no, row.size(), cols);
    cols = static_cast<long long>(row.size());
    values.insert(values.end(), row.begin(), row.end());
    ++rows;
    if (!checked && rows == kSampleRows) {
      // The whole file's rows at the bytes per row seen so far.
      const double per_row = static_cast<double>(consumed) / static_cast<double>(rows);
      const auto estimate = static_cast<long long>(std::ceil(static_cast<double>(size) / std::max(per_row, 1.0)));
      check(estimate, cols);
      checked = true;
      values.reserve(static_cast<std::size_t>(std::min<double>(1.05 * static_cast<double>(estimate),
                                                                 static_cast<double>(size) / 2)) *
                     static_cast<std::size_t>(cols));
    }
  };
  try {
    for (;;) {
      const ssize_t n = ::read(fd, buf, sizeof buf);
      if (n < 0) {
        if (errno == EINTR || errno == EAGAIN) continue;
        fail("cannot read {}: {}", path, std::strerror(errno));
      }
      if (n == 0) break;
      std::string_view chunk(buf, static_cast<std::size_t>(n));
      for (std::size_t nl; (nl = chunk.find('\n')) != std::string_view::npos; chunk.remove_prefix(nl + 1)) {
        pending.append(chunk.substr(0, nl));
        consumed += pending.size() + 1;
        line.swap(pending);
        pending.clear();
        take_line(line);
      }
      pending.append(chunk);
      if (pending.size() > kMaxLineBytes)
        fail("{}:{}: a line of more than {} MiB; a matrix has one row per line", path, line_no + 1,
             kMaxLineBytes >> 20);
    }
    if (!pending.empty()) {
      consumed += pending.size();
      take_line(pending);
    }
  } catch (...) {
    ::close(fd);
    throw;
  }
  ::close(fd);
  if (rows == 0) fail("{}: no numbers found", path);
  if (!checked) check(rows, cols);
  return Eigen::Map<const Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>>(values.data(), rows,
                                                                                                   cols);
}

std::vector<motion::Clip> read_clips(const std::vector<std::string>& inputs) {
  int skipped = 0;
  std::vector<motion::Clip> clips = motion::read_training_clips(
      {inputs.begin(), inputs.end()}, [&](const std::filesystem::path& p, const std::string& why) {
        ++skipped;
        print_note("skipped ", p.string() + ": " + why);
      });
  if (skipped > 0) print_note("", fmt::format("{} clip(s) skipped, {} used", skipped, clips.size()));
  return clips;
}

}  // namespace posemap::app
