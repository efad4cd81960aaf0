// Output files appear whole or not at all: write to a temporary file beside
// the target, then rename over it.  A failed command leaves no partial output.
// Outputs are checked first (issue 14): posemap never writes onto a device,
// FIFO, socket, symbolic link or folder, nor onto a file the same command
// read; "-" means standard output.  Inputs must be regular files of at most
// kMaxInputBytes.
#pragma once

#include <cstdint>
#include <filesystem>
#include <functional>
#include <string>
#include <string_view>
#include <vector>

#include "base/interrupt.h"

namespace posemap {

// Largest file read_file() accepts (a BVH of 1 GiB is far beyond any capture).
inline constexpr std::uintmax_t kMaxInputBytes = std::uintmax_t{1} << 30;

// Writes `content` to `path` atomically ("-": to standard output); throws
// posemap::Error naming the path on failure or when check_output_path fails.
// A new file gets mode 0666 less the umask; a file replaced keeps its
// permission bits (a 0600 model stays 0600).  The temporary is named
// `.NAME.tmp.PID.XXXXXX`; one such file a SIGKILL left behind (its process
// gone, or older than an hour) is removed when NAME is written again.
void write_file_atomic(const std::filesystem::path& path, std::string_view content);

// Opens a file for reading with read_file()'s checks (a regular file of at
// most kMaxInputBytes, remembered as an input); returns the descriptor (the
// caller closes it) and sets `size`.  For readers that stream a large file
// rather than hold its text (train --matrix); one that knows what it will
// allocate before it reads (a .npy matrix) may allow more bytes.
int open_input(const std::filesystem::path& path, std::uintmax_t& size, std::uintmax_t max_bytes = kMaxInputBytes);

// Reads a whole regular file; throws posemap::Error naming the path on
// failure, for a non-regular file (/dev/zero, a FIFO) or one over
// kMaxInputBytes.
std::string read_file(const std::filesystem::path& path);

// Throws posemap::Error when `path` exists and is not a regular file (a
// device, FIFO, socket, symbolic link or folder) or is a file read_file()
// has read while input tracking is on.  "-" (standard output) passes.
// Commands call it before long work so a bad -o fails at once.
void check_output_path(const std::filesystem::path& path, std::string_view option = "-o");

// check_output_path, and the folder `path` goes into exists and a file can be
// made there now (one is created and dropped: permission bits alone do not
// tell, for root or on a read-only mount).  For a command that works long
// before it writes (train), so a missing or read-only folder fails at once.
void check_output_writable(const std::filesystem::path& path, std::string_view option = "-o");

// Input tracking: while on, read_file() remembers each file it read (device
// and inode), and writes onto them are refused.  main() turns it on for the
// command-line tools; the server, which may save over a file it read, not.
void set_input_tracking(bool on);
// Drops one file from the inputs (train --resume MODEL -o MODEL goes on in place).
void forget_input(const std::filesystem::path& path);

// True for "-", the conventional name of standard output.
inline bool is_stdout_path(const std::filesystem::path& path) { return path == "-"; }

}  // namespace posemap

namespace posemap {

// A whole set of outputs (the PNGs and JSON of `maps`) written into a hidden
// temporary folder beside `dest` and swapped in by commit(), so an
// interrupted or failing command leaves `dest` as it was: never a part of
// the set, never a mix of old and new files, never a new empty folder.
// The temporary folder is removed on every exit path the program controls
// (an exception, Ctrl-C, SIGTERM); only SIGKILL can leave a
// `.NAME.tmp.PID.*` folder behind, and the next run for the same `dest`
// removes it once that process is gone.  "-" is refused (a folder cannot go
// to standard output).  A new folder gets 0777 less the umask; one replacing
// a folder keeps that folder's mode.  The parent folders it had to make are
// removed again when the command fails.
class OutputFolder {
 public:
  // Throws Error when `dest` exists and is not a folder (or is a symbolic
  // link) or holds a sub-folder (which the swap could not carry over), or
  // when the temporary folder cannot be made.
  explicit OutputFolder(std::filesystem::path dest);
  ~OutputFolder();
  OutputFolder(const OutputFolder&) = delete;
  OutputFolder& operator=(const OutputFolder&) = delete;

  // Where to write output `name` now (inside the temporary folder).
  std::filesystem::path file(const std::string& name);
  // Where `name` will be after commit() (for messages).
  std::filesystem::path final_path(const std::string& name) const { return dest_ / name; }
  // Throws Error when writing `names` would replace a file this command read
  // (the same file by device and inode, whatever its name: `maps` given
  // DIR/maps.json as its model or its --parts).  Call it once the inputs are
  // read and before the long work; file() checks each name again.
  void check_names(const std::vector<std::string>& names) const;
  // Swaps the set in: a new `dest` is one rename; an existing folder is
  // exchanged with the new one in one atomic rename (renameat2
  // RENAME_EXCHANGE), its other files carried over as hard links made in the
  // new folder beforehand, and the old set removed.  A SIGKILL at any point
  // leaves `dest` with the old set or the new one, never a mix.
  void commit();

  // Tests only: called with "before-swap" and "after-swap" inside commit(),
  // so a test can kill the process there.
  static void set_fault_hook(std::function<void(const char* step)> hook);

 private:
  std::filesystem::path dest_, tmp_;
  std::vector<std::filesystem::path> made_;  // parent folders made by this run, outermost first
  std::vector<std::string> names_;
  std::vector<TempRegistration> regs_;  // for Ctrl-C / SIGTERM
  bool committed_ = false;
};

}  // namespace posemap
