#include "base/atomic_file.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <chrono>
#include <charconv>
#include <csignal>
#include <cstdlib>
#include <cstdio>
#include <cstring>
#include <mutex>
#include <random>
#include <set>
#include <string>
#include <utility>

#include "base/error.h"
#include "base/interrupt.h"

namespace posemap {

namespace {

std::mutex g_inputs_mutex;
bool g_tracking = false;
std::set<std::pair<dev_t, ino_t>> g_inputs;

void note_input(const struct stat& st) {
  std::lock_guard lock(g_inputs_mutex);
  if (g_tracking) g_inputs.insert({st.st_dev, st.st_ino});
}

bool is_input(const struct stat& st) {
  std::lock_guard lock(g_inputs_mutex);
  return g_tracking && g_inputs.count({st.st_dev, st.st_ino}) > 0;
}

const char* kind_of(mode_t m) {
  if (S_ISLNK(m)) return "a symbolic link";
  if (S_ISDIR(m)) return "a folder";
  if (S_ISFIFO(m)) return "a FIFO (named pipe)";
  if (S_ISCHR(m) || S_ISBLK(m)) return "a device";
  if (S_ISSOCK(m)) return "a socket";
  return "not a regular file";
}

void write_all(int fd, std::string_view content, const std::filesystem::path& path, const std::string& tmp) {
  size_t done = 0;
  while (done < content.size()) {
    ssize_t n = ::write(fd, content.data() + done, content.size() - done);
    if (n < 0) {
      if (errno == EINTR) continue;
      int e = errno;
      ::close(fd);
      if (!tmp.empty()) ::unlink(tmp.c_str());
      fail("cannot write {}: {}", path.string(), std::strerror(e));
    }
    done += static_cast<size_t>(n);
  }
}

void write_stdout(std::string_view content) {
  std::fflush(stdout);
  write_all(STDOUT_FILENO, content, "standard output", {});
}

std::string random_suffix() {
  static thread_local std::mt19937_64 rng{std::random_device{}()};
  static const char* chars = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789";
  std::string s(6, 'x');
  for (auto& c : s) c = chars[rng() % 62];
  return s;
}

// Our own temporaries' names: `STEM.PID.XXXXXX` (STEM = `.NAME.tmp`).
std::string temp_stem(const std::string& dir, const std::filesystem::path& target) {
  return dir + "/." + target.filename().string() + ".tmp." + std::to_string(::getpid()) + ".";
}

// The PID in `rest` = "PID.XXXXXX" (0: not of that form).
long pid_of(std::string_view rest) {
  const auto dot = rest.find('.');
  if (dot == std::string_view::npos || dot == 0) return 0;
  long pid = 0;
  auto [p, err] = std::from_chars(rest.data(), rest.data() + dot, pid);
  if (err != std::errc() || p != rest.data() + dot || pid <= 0) return 0;
  return pid;
}

bool process_gone(long pid) { return ::kill(static_cast<pid_t>(pid), 0) != 0 && errno == ESRCH; }

// Removes the temporary files a SIGKILLed write of `target` left in `dir`
// (killed between linkat and rename, or during a named temporary's write):
// `.NAME.tmp.PID.XXXXXX` whose process is gone or that is older than an
// hour (a PID reused since), and the older `.NAME.tmpXXXXXX` form when older
// than an hour.  Regular files of exactly those names only.
void sweep_stale_files(const std::string& dir, const std::filesystem::path& target) {
  const std::string prefix = "." + target.filename().string() + ".tmp";
  const auto now = std::filesystem::file_time_type::clock::now();
  std::error_code ec;
  for (const auto& e : std::filesystem::directory_iterator(dir, ec)) {
    const std::string n = e.path().filename().string();
    if (!n.starts_with(prefix) || !e.is_regular_file(ec) || e.is_symlink(ec)) continue;
    const std::string_view rest = std::string_view(n).substr(prefix.size());
    const bool ours_new = rest.starts_with('.') && pid_of(rest.substr(1)) > 0;
    const bool ours_old = rest.size() == 6 && std::all_of(rest.begin(), rest.end(), [](char c) {
      return std::isalnum(static_cast<unsigned char>(c)) != 0;
    });
    if (!ours_new && !ours_old) continue;
    const auto mtime = e.last_write_time(ec);
    const bool old = !ec && now - mtime > std::chrono::hours(1);
    if (old || (ours_new && process_gone(pid_of(rest.substr(1))))) ::unlink(e.path().c_str());
  }
}

}  // namespace

void set_input_tracking(bool on) {
  std::lock_guard lock(g_inputs_mutex);
  g_tracking = on;
  if (!on) g_inputs.clear();
}

void forget_input(const std::filesystem::path& path) {
  struct stat st{};
  if (::stat(path.c_str(), &st) != 0) return;
  std::lock_guard lock(g_inputs_mutex);
  g_inputs.erase({st.st_dev, st.st_ino});
}

void check_output_path(const std::filesystem::path& path, std::string_view option) {
  if (is_stdout_path(path)) return;
  struct stat st{};
  if (::lstat(path.c_str(), &st) != 0) return;  // a new file
  if (!S_ISREG(st.st_mode)) {
    fail("{} {}: it is {}; posemap writes only regular files (it would replace it){}", option, path.string(),
         kind_of(st.st_mode),
         S_ISLNK(st.st_mode) ? " — give the path the link points to"
                             : (S_ISDIR(st.st_mode) ? "" : " — use -o - to write to standard output"));
  }
  if (is_input(st)) fail("{} {}: that is an input of this command; give another output path", option, path.string());
}

void check_output_writable(const std::filesystem::path& path, std::string_view option) {
  if (is_stdout_path(path)) return;
  check_output_path(path, option);
  const std::filesystem::path dir = path.parent_path().empty() ? std::filesystem::path(".") : path.parent_path();
  struct stat st{};
  if (::stat(dir.c_str(), &st) != 0) {
    const int e = errno;
    if (e == ENOENT) fail("{} {}: folder {} does not exist", option, path.string(), dir.string());
    if (e == ENOTDIR) fail("{} {}: {} is not a folder (a part of it is a file)", option, path.string(), dir.string());
    fail("{} {}: cannot use folder {}: {}", option, path.string(), dir.string(), std::strerror(e));
  }
  if (!S_ISDIR(st.st_mode))
    fail("{} {}: {} is {}, not a folder", option, path.string(), dir.string(),
         S_ISREG(st.st_mode) ? "a file" : kind_of(st.st_mode));
  // A file made and dropped there: the permission bits do not tell (root, a
  // read-only mount, a full disk, ACLs); trying does.
  int fd = ::open(dir.c_str(), O_TMPFILE | O_WRONLY | O_CLOEXEC, 0600);
  int e = fd >= 0 ? 0 : errno;
  if (fd < 0 && (e == EOPNOTSUPP || e == EISDIR || e == EINVAL)) {  // no O_TMPFILE here: a named one
    const std::string stem = temp_stem(dir.string(), path);
    SignalHold hold;
    for (int attempt = 0; attempt < 100; ++attempt) {
      const std::string tmp = stem + random_suffix();
      fd = ::open(tmp.c_str(), O_CREAT | O_EXCL | O_WRONLY | O_CLOEXEC, 0600);
      e = fd >= 0 ? 0 : errno;
      if (fd >= 0) ::unlink(tmp.c_str());
      if (e != EEXIST) break;
    }
  }
  if (fd < 0) fail("{} {}: cannot write into folder {}: {}", option, path.string(), dir.string(), std::strerror(e));
  ::close(fd);
}

void write_file_atomic(const std::filesystem::path& path, std::string_view content) {
  if (is_stdout_path(path)) {
    write_stdout(content);
    return;
  }
  check_output_path(path, "cannot write");
  std::filesystem::path dir = path.parent_path();
  if (!dir.empty() && !std::filesystem::is_directory(dir)) {
    fail("cannot write {}: folder {} does not exist", path.string(), dir.string());
  }
  const std::string dir_s = (dir.empty() ? std::filesystem::path(".") : dir).string();
  sweep_stale_files(dir_s, path);
  const std::string stem = temp_stem(dir_s, path);
  // The mode (issue 25): a file replaced keeps its permission bits; a new one
  // gets 0666 less the umask, as any program's output (the kernel applies the
  // umask to the 0666 given to open).
  struct stat old{};
  const bool replacing = ::stat(path.c_str(), &old) == 0 && S_ISREG(old.st_mode);
  auto keep_mode = [&](int fd) {
    if (replacing) ::fchmod(fd, old.st_mode & 07777 & ~mode_t{S_ISUID | S_ISGID});
  };

  // An unnamed file first (O_TMPFILE): a write killed even by SIGKILL leaves
  // nothing behind.  It gets a temporary name only for the moment of the
  // rename.
  int fd = ::open(dir_s.c_str(), O_TMPFILE | O_WRONLY | O_CLOEXEC, 0666);
  if (fd >= 0) {
    write_all(fd, content, path, {});
    keep_mode(fd);
    const std::string proc = "/proc/self/fd/" + std::to_string(fd);
    std::string tmp;
    TempRegistration reg;
    for (int attempt = 0; attempt < 100; ++attempt) {
      tmp = stem + random_suffix();
      reg = TempRegistration(tmp);
      if (::linkat(AT_FDCWD, proc.c_str(), AT_FDCWD, tmp.c_str(), AT_SYMLINK_FOLLOW) == 0) break;
      int e = errno;
      reg.release();
      tmp.clear();
      if (e != EEXIST) break;  // no /proc, say: fall back below
    }
    if (!tmp.empty()) {
      if (::close(fd) != 0) {
        int e = errno;
        ::unlink(tmp.c_str());
        fail("cannot write {}: {}", path.string(), std::strerror(e));
      }
      if (::rename(tmp.c_str(), path.c_str()) != 0) {
        int e = errno;
        ::unlink(tmp.c_str());
        fail("cannot write {}: {}", path.string(), std::strerror(e));
      }
      return;
    }
    ::close(fd);
  }

  // A named temporary (not mkstemp: its 0600 would hide the umask).
  std::string tmpl;
  TempRegistration reg;
  {
    SignalHold hold;  // no signal between creating the file and registering it
    int e = 0;
    for (int attempt = 0; attempt < 100; ++attempt) {
      tmpl = stem + random_suffix();
      fd = ::open(tmpl.c_str(), O_CREAT | O_EXCL | O_WRONLY | O_CLOEXEC, 0666);
      e = errno;
      if (fd >= 0 || e != EEXIST) break;
    }
    if (fd < 0) fail("cannot write {}: {}", path.string(), std::strerror(e));
    reg = TempRegistration(tmpl);
  }
  write_all(fd, content, path, tmpl);
  keep_mode(fd);
  if (::close(fd) != 0) {
    int e = errno;
    ::unlink(tmpl.c_str());
    fail("cannot write {}: {}", path.string(), std::strerror(e));
  }
  if (::rename(tmpl.c_str(), path.c_str()) != 0) {
    int e = errno;
    ::unlink(tmpl.c_str());
    fail("cannot write {}: {}", path.string(), std::strerror(e));
  }
}

int open_input(const std::filesystem::path& path, std::uintmax_t& size, std::uintmax_t max_bytes) {
  // O_NONBLOCK: opening a FIFO must not wait for a writer; it is refused below.
  int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC | O_NONBLOCK);
  if (fd < 0) fail("cannot open {}: {}", path.string(), std::strerror(errno));
  struct stat st{};
  if (::fstat(fd, &st) != 0) {
    int e = errno;
    ::close(fd);
    fail("cannot read {}: {}", path.string(), std::strerror(e));
  }
  if (S_ISDIR(st.st_mode)) {
    ::close(fd);
    fail("{}: is a folder, not a file", path.string());
  }
  if (!S_ISREG(st.st_mode)) {
    ::close(fd);
    fail("{}: is {}; posemap reads regular files only", path.string(), kind_of(st.st_mode));
  }
  if (static_cast<std::uintmax_t>(st.st_size) > max_bytes) {
    ::close(fd);
    fail("{}: {} bytes; posemap reads files of at most {} bytes (1 GiB)", path.string(), st.st_size, max_bytes);
  }
  note_input(st);
  size = static_cast<std::uintmax_t>(st.st_size);
  return fd;
}

std::string read_file(const std::filesystem::path& path) {
  std::uintmax_t size = 0;
  const int fd = open_input(path, size);
  std::string out;
  out.reserve(static_cast<size_t>(size));
  char buf[1 << 16];
  for (;;) {
    ssize_t n = ::read(fd, buf, sizeof buf);
    if (n < 0) {
      if (errno == EINTR || errno == EAGAIN) continue;
      int e = errno;
      ::close(fd);
      fail("cannot read {}: {}", path.string(), std::strerror(e));
    }
    if (n == 0) break;
    out.append(buf, static_cast<size_t>(n));
    if (out.size() > kMaxInputBytes) {  // grew while being read
      ::close(fd);
      fail("{}: more than {} bytes; posemap reads files of at most 1 GiB", path.string(), kMaxInputBytes);
    }
  }
  ::close(fd);
  return out;
}

}  // namespace posemap

namespace posemap {

namespace {

std::function<void(const char*)>& fault_hook() {
  static std::function<void(const char*)> hook;
  return hook;
}

void fault_point(const char* step) {
  if (fault_hook()) fault_hook()(step);
}

// Unlinks every entry of `folder` that is not a folder, then the folder; a
// sub-folder (never ours) is left, and the folder with it.
void remove_flat_folder(const std::filesystem::path& folder) {
  std::error_code ec;
  for (const auto& e : std::filesystem::directory_iterator(folder, ec))
    if (e.is_symlink(ec) || !e.is_directory(ec)) ::unlink(e.path().c_str());
  ::rmdir(folder.c_str());
}

// Removes `prefix<PID>.*` folders in `parent` whose process is gone (kill(pid,
// 0) says ESRCH): what a SIGKILLed run of the same command left (before its
// swap: the new set and hard links of the other files; after it: the old
// set and the other files' first links, whose twins are in place).  A folder
// of a live process, or one not named so, is never touched.
void sweep_orphans(const std::filesystem::path& parent, const std::string& prefix) {
  std::error_code ec;
  for (const auto& e : std::filesystem::directory_iterator(parent, ec)) {
    const std::string n = e.path().filename().string();
    if (!n.starts_with(prefix) || !e.is_directory(ec) || e.is_symlink(ec)) continue;
    const long pid = pid_of(std::string_view(n).substr(prefix.size()));
    if (pid > 0 && process_gone(pid)) remove_flat_folder(e.path());
  }
}

// "a file" for a regular file (kind_of says what is not one).
const char* entry_kind(mode_t m) { return S_ISREG(m) ? "a file" : kind_of(m); }

// The first sub-folder of `dest` ("" when none): the swap carries files,
// links, FIFOs over as hard links, but a folder cannot be hard-linked.
std::string first_subfolder(const std::filesystem::path& dest) {
  std::error_code ec;
  for (const auto& e : std::filesystem::directory_iterator(dest, ec))
    if (!e.is_symlink(ec) && e.is_directory(ec)) return e.path().filename().string();
  return {};
}

void refuse_subfolder(const std::filesystem::path& dest) {
  const std::string sub = first_subfolder(dest);
  if (!sub.empty())
    fail("-o {}: it holds the folder '{}'; the set of outputs replaces the folder's files in one swap of the whole "
         "folder, which cannot carry a folder over; give an output folder of its own (for example -o {})",
         dest.string(), sub, (dest / "maps").string());
}

}  // namespace

void OutputFolder::set_fault_hook(std::function<void(const char*)> hook) { fault_hook() = std::move(hook); }

OutputFolder::OutputFolder(std::filesystem::path dest) : dest_(std::move(dest)) {
  if (dest_.empty()) fail("no output folder given");
  if (is_stdout_path(dest_))
    fail("-o -: this command writes a folder of files, which cannot go to standard output; give a folder name "
         "(./- for a folder named '-')");
  while (!dest_.empty() && !dest_.has_filename() && dest_.has_relative_path()) dest_ = dest_.parent_path();  // "out/"
  struct stat st{};
  const bool exists = ::lstat(dest_.c_str(), &st) == 0;
  if (exists) {
    if (S_ISLNK(st.st_mode)) fail("-o {}: it is a symbolic link; give the folder it points to", dest_.string());
    if (!S_ISDIR(st.st_mode))
      fail("-o {}: it exists and is {}, not a folder; give a folder name", dest_.string(), entry_kind(st.st_mode));
    refuse_subfolder(dest_);
  }
  std::filesystem::path parent = dest_.parent_path();
  if (parent.empty()) parent = ".";
  SignalHold hold;  // no signal between creating a folder and registering it
  // The missing parents, outermost first: made one by one so that a failed
  // run removes exactly those again (issue 25).
  std::vector<std::filesystem::path> missing;
  for (std::filesystem::path p = parent; !p.empty(); p = p.parent_path()) {
    struct stat ps{};
    if (::lstat(p.c_str(), &ps) == 0) break;
    missing.insert(missing.begin(), p);
    if (p == p.parent_path()) break;
  }
  auto undo = [&] {
    for (auto it = made_.rbegin(); it != made_.rend(); ++it) ::rmdir(it->c_str());
  };
  for (const auto& p : missing) {
    if (::mkdir(p.c_str(), 0777) != 0 && errno != EEXIST) {
      const int e = errno;
      undo();
      fail("cannot create folder '{}': {}", p.string(), std::strerror(e));
    }
    made_.push_back(p);
    regs_.emplace_back(p.string());
  }
  // `.NAME.tmp.PID.XXXXXX`: a folder a SIGKILL left behind names its owner,
  // so a later run can tell it is nobody's and sweep it.
  const std::string prefix = "." + dest_.filename().string() + ".tmp.";
  sweep_orphans(parent, prefix);
  const std::string stem = (parent / (prefix + std::to_string(::getpid()) + ".")).string();
  // Not mkdtemp (0700): a new folder gets 0777 less the umask, one that
  // replaces a folder keeps that folder's mode.
  std::string tmpl;
  int e = 0;
  for (int attempt = 0; attempt < 100; ++attempt) {
    tmpl = stem + random_suffix();
    if (::mkdir(tmpl.c_str(), 0777) == 0) break;
    e = errno;
    tmpl.clear();
    if (e != EEXIST) break;
  }
  if (tmpl.empty()) {
    undo();
    fail("cannot create a folder beside {}: {}", dest_.string(), std::strerror(e));
  }
  if (exists) ::chmod(tmpl.c_str(), st.st_mode & 07777);
  tmp_ = tmpl;
  regs_.emplace_back(tmp_.string());
}

OutputFolder::~OutputFolder() {
  if (!committed_) {
    std::error_code ec;
    std::filesystem::remove_all(tmp_, ec);
    for (auto it = made_.rbegin(); it != made_.rend(); ++it) ::rmdir(it->c_str());
  }
}

void OutputFolder::check_names(const std::vector<std::string>& names) const {
  for (const auto& n : names) {
    struct stat st{};
    if (::lstat((dest_ / n).c_str(), &st) == 0 && is_input(st))
      fail("-o {}: its {} is an input of this command (the same file), which the new {} would replace; give "
           "another output folder, or move the input out of it",
           dest_.string(), n, n);
  }
}

std::filesystem::path OutputFolder::file(const std::string& name) {
  check_names({name});
  names_.push_back(name);
  std::filesystem::path p = tmp_ / name;
  regs_.emplace_back(p.string());
  return p;
}

void OutputFolder::commit() {
  auto fail_errno = [&](const char* what) {
    fail("cannot {} {}: {}", what, dest_.string(), std::strerror(errno));
  };
  auto ours = [&](const std::string& n) { return std::find(names_.begin(), names_.end(), n) != names_.end(); };
  auto release = [&] {
    committed_ = true;
    for (auto& r : regs_) r.release();
  };
  struct stat st{};
  if (::lstat(dest_.c_str(), &st) != 0) {
    fault_point("before-swap");
    SignalHold hold;
    if (::rename(tmp_.c_str(), dest_.c_str()) != 0) fail_errno("create");
    release();
    fault_point("after-swap");
    return;
  }
  // The folder's other entries go into the new set as hard links (the same
  // files, not copies), so that one swap replaces the whole folder.
  refuse_subfolder(dest_);
  std::vector<std::string> carried;
  std::error_code ec;
  for (const auto& e : std::filesystem::directory_iterator(dest_, ec)) {
    const std::string n = e.path().filename().string();
    if (ours(n)) continue;
    if (::linkat(AT_FDCWD, e.path().c_str(), AT_FDCWD, (tmp_ / n).c_str(), 0) != 0)
      fail("cannot carry {} over into the new set of {}: {}; give an output folder of its own", e.path().string(),
           dest_.string(), std::strerror(errno));
    carried.push_back(n);
  }
  if (ec) fail("cannot read folder {}: {}", dest_.string(), ec.message());
  fault_point("before-swap");
  std::filesystem::path old = tmp_;  // where the old folder goes
  {
    SignalHold hold;
    if (::renameat2(AT_FDCWD, tmp_.c_str(), AT_FDCWD, dest_.c_str(), RENAME_EXCHANGE) != 0) {
      if (errno != EINVAL && errno != ENOSYS && errno != EOPNOTSUPP) fail_errno("replace");
      // No RENAME_EXCHANGE on this filesystem: two renames.  A kill between
      // them leaves no `dest` and the old folder as `.NAME.old.PID.*`, which
      // no sweep removes (it holds the only links of the other files).
      const std::string name = dest_.filename().string(), tmp_name = tmp_.filename().string();
      old = tmp_.parent_path() / ("." + name + ".old." + tmp_name.substr(name.size() + 6));  // the PID.XXXXXX
      if (::rename(dest_.c_str(), old.c_str()) != 0) fail_errno("replace");
      if (::rename(tmp_.c_str(), dest_.c_str()) != 0) {
        const int e = errno;
        ::rename(old.c_str(), dest_.c_str());  // the old folder back
        errno = e;
        fail_errno("replace");
      }
    }
    release();
  }
  fault_point("after-swap");
  // `old` holds the old set and the other entries' first links (their twins
  // are in place); an entry that appeared there since the scan goes back.
  for (const auto& e : std::filesystem::directory_iterator(old, ec)) {
    const std::string n = e.path().filename().string();
    if (ours(n) || std::find(carried.begin(), carried.end(), n) != carried.end())
      ::unlink(e.path().c_str());
    else
      ::renameat2(AT_FDCWD, e.path().c_str(), AT_FDCWD, (dest_ / n).c_str(), RENAME_NOREPLACE);
  }
  ::rmdir(old.c_str());
}

}  // namespace posemap
