#pragma once
// What the benchmarks share: a monotonic clock in seconds, this process's peak RSS, and the test
// tree's loopback HTTP server (tests/volume/zarr_http_server.py) started on a folder.
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <string>

namespace unfurl::bench {

inline double now() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

/// This process's peak resident set (VmHWM), MB.
inline double peakRssMb() {
  std::ifstream status("/proc/self/status");
  std::string line;
  while (std::getline(status, line)) {
    if (line.rfind("VmHWM:", 0) == 0) return std::stod(line.substr(6)) / 1024.0;
  }
  return 0.0;
}

/// The loopback server serving `root` (with `option`, e.g. "--latency=0.01"); port 0 if it did not
/// start. Stopped by the destructor.
struct LoopbackServer {
  pid_t pid = -1;
  int in = -1, port = 0;
  LoopbackServer(const std::string& script, const std::filesystem::path& root, const std::string& option = "") {
    int a[2], b[2];
    if (pipe(a) != 0 || pipe(b) != 0) return;
    pid = fork();
    if (pid == 0) {
      dup2(a[0], 0);
      dup2(b[1], 1);
      close(a[1]);
      close(b[0]);
      if (option.empty())
        execl("/usr/bin/python3", "python3", script.c_str(), root.c_str(), (char*)nullptr);
      else
        execl("/usr/bin/python3", "python3", script.c_str(), root.c_str(), option.c_str(), (char*)nullptr);
      _exit(127);
    }
    close(a[0]);
    close(b[1]);
    in = a[1];
    std::string line;
    char c;
    while (read(b[0], &c, 1) == 1 && c != '\n') line += c;
    close(b[0]);
    if (line.rfind("PORT ", 0) == 0) port = std::stoi(line.substr(5));
  }
  LoopbackServer(const LoopbackServer&) = delete;
  LoopbackServer& operator=(const LoopbackServer&) = delete;
  ~LoopbackServer() {
    if (in >= 0) close(in);
    if (pid > 0) kill(pid, SIGTERM), waitpid(pid, nullptr, 0);
  }
};

}  // namespace unfurl::bench
