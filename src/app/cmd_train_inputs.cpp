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
#include "motion/retarget.h"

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

// Why a folder's .bvh entry is no file to read ("" when it is one).
std::string not_a_clip(const std::filesystem::path& p) {
  struct stat st{};
  if (::stat(p.c_str(), &st) != 0) {
    if (errno == ELOOP) return "a symbolic link loop";
    if (errno == ENOENT) return "a symbolic link to nothing";
    return std::strerror(errno);
  }
  if (S_ISREG(st.st_mode)) return {};
  if (S_ISFIFO(st.st_mode)) return "a FIFO (named pipe), not a file";
  if (S_ISCHR(st.st_mode) || S_ISBLK(st.st_mode)) return "a device, not a file";
  if (S_ISSOCK(st.st_mode)) return "a socket, not a file";
  return "not a regular file";
}

}  // namespace

Eigen::MatrixXd read_matrix(const std::string& path, const std::function<void(long long, long long)>& check) {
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
  std::vector<motion::Clip> clips;
  int skipped = 0;
  auto skip = [&](const std::filesystem::path& p, const std::string& why) {
    ++skipped;
    print_note("skipped ", p.string() + ": " + why);
  };
  for (const std::string& in : inputs) {
    std::error_code ec;
    if (!std::filesystem::is_directory(in, ec)) {
      clips.push_back(motion::read_bvh(in));
      continue;
    }
    std::vector<std::filesystem::path> files;
    for (auto it = std::filesystem::recursive_directory_iterator(
             in, std::filesystem::directory_options::skip_permission_denied, ec);
         !ec && it != std::filesystem::recursive_directory_iterator(); it.increment(ec)) {
      std::string ext = it->path().extension().string();
      for (char& c : ext) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
      if (ext != ".bvh") continue;
      std::error_code dir_ec;
      if (!it->is_symlink(dir_ec) && it->is_directory(dir_ec)) continue;  // a folder named *.bvh: listed inside
      // Said, not passed over (issue 25): a FIFO, device or link loop named *.bvh.
      if (const std::string why = not_a_clip(it->path()); !why.empty())
        skip(it->path(), why);
      else
        files.push_back(it->path());
    }
    if (ec) fail("{}: cannot list the folder: {}", in, ec.message());
    std::sort(files.begin(), files.end());
    if (files.empty()) fail("{}: no .bvh files in the folder", in);
    for (const auto& f : files) {
      motion::Clip clip;
      try {
        clip = motion::read_bvh(f);
      } catch (const Error& e) {
        skip(f, fmt::format("unreadable ({})", e.what()));
        continue;
      }
      if (!clips.empty()) {
        // Other performers on the same rig are retargeted later (build_dataset);
        // only clips that cannot be matched at all are another rig.
        motion::JointMatch match;
        std::string diff = motion::match_skeleton(clips.front().skeleton, clip.skeleton, {}, match);
        if (!diff.empty()) {
          skip(f, fmt::format("another rig than {} ({})", clips.front().name, diff));
          continue;
        }
        double a = clips.front().frame_time, b = clip.frame_time;
        if (std::abs(a - b) > 1e-4 * std::max(std::abs(a), std::abs(b))) {
          skip(f, fmt::format("frame time {} s, not the {} s of {}", b, a, clips.front().name));
          continue;
        }
      }
      clips.push_back(std::move(clip));
    }
  }
  if (skipped > 0) print_note("", fmt::format("{} clip(s) skipped, {} used", skipped, clips.size()));
  if (clips.empty()) fail("no clip could be used");
  return clips;
}

}  // namespace posemap::app
