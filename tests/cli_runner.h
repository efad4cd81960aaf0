// Runs the built posemap CLI for the tests of the application layer.
#pragma once

#include <sys/wait.h>

#include <cstdio>
#include <string>

#include "test_support.h"

namespace posemap::testing {

struct CliResult {
  int code = -1;        // exit status; -1 when the process did not exit normally
  std::string output;   // stdout, and stderr too unless dropped
};

// Single-quoted for /bin/sh.
inline std::string shell_quote(const std::string& s) {
  std::string q = "'";
  for (char c : s) q += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return q + "'";
}

// `posemap ARGS` (ARGS already quoted as needed); stderr merged into the
// output unless `merge` is false, then dropped.
inline CliResult run_cli(const std::string& args, bool merge = true) {
  std::string cmd = shell_quote(posemap_binary().string()) + " " + args + (merge ? " 2>&1" : " 2>/dev/null");
  CliResult r;
  FILE* p = popen(cmd.c_str(), "r");
  if (!p) return r;
  char buf[4096];
  size_t n;
  while ((n = fread(buf, 1, sizeof buf, p)) > 0) r.output.append(buf, n);
  int status = pclose(p);
  r.code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return r;
}

// The short names the CLI tests use: shq("a b") is 'a b', run("train ...").
inline std::string shq(const std::string& s) { return shell_quote(s); }
inline CliResult run(const std::string& args, bool merge = true) { return run_cli(args, merge); }

}  // namespace posemap::testing
