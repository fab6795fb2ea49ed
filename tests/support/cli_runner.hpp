#pragma once
// Running a command line (the CLI under test) in sh and capturing what it prints: shared by the
// apps tests.
#include <sys/wait.h>

#include <chrono>
#include <cstdlib>
#include <string>

#include "test_support.hpp"

namespace unfurl::test {

/// How a command ended and what it printed.
struct RunResult {
  int code = -1;  ///< exit code, or -1 when a signal ended the shell
  std::string out, err;
  double seconds = 0.0;  ///< wall time of the whole run
};

/// `s` in single quotes for sh.
inline std::string shellQuote(const std::string& s) {
  std::string q = "'";
  for (char c : s) q += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return q + "'";
}

/// Runs `prefix; exec program arguments` in sh (the prefix sets limits, e.g. ulimit; none when empty)
/// with stdin from /dev/null, stderr captured and stdout captured, or sent to `stdoutTo` (a shell
/// word, not read back) when that is given.
inline RunResult runCommand(const std::string& program, const std::string& arguments, const std::string& prefix = "",
                            const std::string& stdoutTo = "") {
  TempDir io;
  const std::string out = stdoutTo.empty() ? shellQuote((io / "out").string()) : stdoutTo;
  const std::string command = (prefix.empty() ? "" : prefix + "; ") + "exec " + program + " " + arguments + " >" + out +
                              " 2>" + shellQuote((io / "err").string()) + " </dev/null";
  const auto t0 = std::chrono::steady_clock::now();
  const int status = std::system(command.c_str());
  RunResult r;
  r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  r.code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  if (stdoutTo.empty()) r.out = readFile(io / "out");
  r.err = readFile(io / "err");
  return r;
}

}  // namespace unfurl::test
