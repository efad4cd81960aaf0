#include "base/progress.h"

#include <fmt/format.h>
#include <unistd.h>

#include <cstdio>

namespace posemap {

namespace {
std::string format_seconds(double s) {
  if (s < 60) return fmt::format("{:.1f}s", s);
  int m = static_cast<int>(s / 60);
  return fmt::format("{}m{:02d}s", m, static_cast<int>(s - 60 * m));
}
}  // namespace

Progress::Progress(std::string label, long total, bool enabled)
    : label_(std::move(label)),
      total_(total),
      enabled_(enabled),
      tty_(::isatty(STDERR_FILENO) != 0),
      start_(std::chrono::steady_clock::now()),
      last_print_(start_ - std::chrono::hours(1)) {}

Progress::~Progress() {
  if (!finished_) finish();
}

double Progress::elapsed_seconds() const {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
}

void Progress::update(long done, const std::string& detail) {
  if (!enabled_) return;
  auto now = std::chrono::steady_clock::now();
  double since = std::chrono::duration<double>(now - last_print_).count();
  bool last = total_ > 0 && done >= total_;
  if (since < (tty_ ? 0.1 : 2.0) && !last) return;
  last_print_ = now;
  double el = elapsed_seconds();
  std::string line = label_;
  if (total_ > 0) {
    line += fmt::format(" {}/{}", done, total_);
    if (done > 0) line += fmt::format(" elapsed {} remaining {}", format_seconds(el),
                                      format_seconds(el / static_cast<double>(done) *
                                                     static_cast<double>(total_ - done)));
  } else {
    line += fmt::format(" {} elapsed {}", done, format_seconds(el));
  }
  if (!detail.empty()) line += "  " + detail;
  if (tty_) {
    std::fprintf(stderr, "\r\033[K%s", line.c_str());
  } else {
    std::fprintf(stderr, "%s\n", line.c_str());
  }
  std::fflush(stderr);
}

void Progress::finish(const std::string& message) {
  if (finished_) return;
  finished_ = true;
  if (!enabled_) return;
  if (tty_) std::fprintf(stderr, "\r\033[K");
  if (!message.empty()) std::fprintf(stderr, "%s\n", message.c_str());
  std::fflush(stderr);
}

}  // namespace posemap
