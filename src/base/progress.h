// A progress line for long work: one updating line on a terminal, plain lines
// (at most one every `plain_interval` seconds) when stderr is not a terminal.
#pragma once

#include <chrono>
#include <string>

namespace posemap {

class Progress {
 public:
  // `total` <= 0 means unknown; then no remaining time is shown.
  Progress(std::string label, long total, bool enabled = true);
  ~Progress();
  // Shows `done` of total with a free-form detail ("objective -1234.5 |g| 0.3").
  void update(long done, const std::string& detail = {});
  // Ends the line (on a terminal) and prints a closing message if given.
  void finish(const std::string& message = {});
  double elapsed_seconds() const;

 private:
  std::string label_;
  long total_;
  bool enabled_;
  bool tty_;
  bool finished_ = false;
  std::chrono::steady_clock::time_point start_;
  std::chrono::steady_clock::time_point last_print_;
};

}  // namespace posemap
