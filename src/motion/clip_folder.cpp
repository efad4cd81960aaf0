#include "motion/clip_folder.h"

#include <fmt/format.h>
#include <sys/stat.h>

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <cmath>
#include <cstring>

#include "base/error.h"
#include "motion/retarget.h"

namespace posemap::motion {
namespace {

namespace fs = std::filesystem;

// Why a folder's .bvh entry is no file to read ("" when it is one): a FIFO,
// device or link loop named *.bvh is said, not passed over.
std::string not_a_clip(const fs::path& p) {
  struct stat st {};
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

std::vector<fs::path> bvh_files(const fs::path& folder, const SkipNote& skip) {
  std::error_code ec;
  std::vector<fs::path> files;
  for (auto it = fs::recursive_directory_iterator(folder, fs::directory_options::skip_permission_denied, ec);
       !ec && it != fs::recursive_directory_iterator(); it.increment(ec)) {
    std::string ext = it->path().extension().string();
    for (char& c : ext) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
    if (ext != ".bvh") continue;
    std::error_code dir_ec;
    if (!it->is_symlink(dir_ec) && it->is_directory(dir_ec)) continue;  // a folder named *.bvh: listed inside
    if (const std::string why = not_a_clip(it->path()); !why.empty())
      skip(it->path(), why);
    else
      files.push_back(it->path());
  }
  if (ec) fail("{}: cannot list the folder: {}", folder.string(), ec.message());
  std::sort(files.begin(), files.end());
  if (files.empty()) fail("{}: no .bvh files in the folder", folder.string());
  return files;
}

// Why `clip` cannot train with `first` ("" when it can): other performers on
// the same rig are retargeted later (build_dataset); only a rig that cannot
// be matched at all, or another frame time, is refused.
std::string misfit(const Clip& first, const Clip& clip) {
  JointMatch match;
  if (const std::string diff = match_skeleton(first.skeleton, clip.skeleton, {}, match); !diff.empty())
    return fmt::format("another rig than {} ({})", first.name, diff);
  const double a = first.frame_time, b = clip.frame_time;
  if (std::abs(a - b) > 1e-4 * std::max(std::abs(a), std::abs(b)))
    return fmt::format("frame time {} s, not the {} s of {}", b, a, first.name);
  return {};
}

}  // namespace

std::vector<Clip> read_training_clips(const std::vector<fs::path>& inputs, const SkipNote& skip) {
  std::vector<Clip> clips;
  for (const fs::path& in : inputs) {
    std::error_code ec;
    if (!fs::is_directory(in, ec)) {
      clips.push_back(read_bvh(in));
      continue;
    }
    for (const fs::path& f : bvh_files(in, skip)) {
      Clip clip;
      try {
        clip = read_bvh(f);
      } catch (const Error& e) {
        skip(f, fmt::format("unreadable ({})", e.what()));
        continue;
      }
      if (!clips.empty()) {
        if (const std::string why = misfit(clips.front(), clip); !why.empty()) {
          skip(f, why);
          continue;
        }
      }
      clips.push_back(std::move(clip));
    }
  }
  if (clips.empty()) {
    std::string names;
    for (const fs::path& in : inputs) names += (names.empty() ? "" : ", ") + in.string();
    fail("no clip could be used (of {})", names);
  }
  return clips;
}

}  // namespace posemap::motion
